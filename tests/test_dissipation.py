"""Artificial viscosity: pairwise conservation, and a shock tube against its exact solution."""

from __future__ import annotations

import numpy as np
import pytest

import meshfree as mf
from meshfree.derivatives import Derivatives, mirrored_cloud
from meshfree.particles import ParticleState


def test_pairwise_viscosity_conserves_momentum_and_energy():
    rng = np.random.default_rng(3)
    points, volumes, spacing = mf.verification.jittered_lattice(14, 2, seed=3)
    n = points.shape[0]
    state = ParticleState.allocate(
        {"position", "velocity", "mass", "density", "sound_speed", "smoothing_length"}, particle_count=n, dim=2
    )
    geometry = mf.geometry.Planar(dimension=2)
    volumes = geometry.particle_spacing(points, volumes) ** 2
    state.fill({"position": points, "velocity": rng.standard_normal((n, 2)), "density": 1.0 + rng.random(n),
                "sound_speed": 1.0 + rng.random(n), "smoothing_length": 1.5 * spacing})
    state.mass[:] = state.density * volumes
    cloud = mirrored_cloud(points, volumes, state.smoothing_length, radial_axis=None, reach=0.0, on_axis=np.zeros(n, bool))
    derivatives = Derivatives(mf.basis.SPH(kernel=mf.kernels.CubicSpline()), cloud)
    acceleration, heating = mf.dissipation.MonaghanViscosity().rates(state, derivatives, geometry)
    force = state.mass[:, None] * acceleration
    assert np.abs(force.sum(axis=0)).max() < 1e-12 * np.abs(force).sum()
    power = (state.mass * ((state.velocity * acceleration).sum(axis=1) + heating)).sum()
    assert abs(power) < 1e-12 * np.abs(state.mass * heating).sum()
    assert np.all(heating >= -1e-15) and heating.max() > 0.0  # it only heats


def test_sod_shock_tube_with_msph_and_monaghan_viscosity():
    """Sod (1978) at t = 0.15: exact plateau rho = 0.2656 (post-shock), p = 0.3031, u = 0.9274,
    shock at x = 1.7522 t."""
    n = 400
    x = np.linspace(-0.5, 0.5, n)
    spacing = x[1] - x[0]
    density = np.where(x < 0.0, 1.0, 0.125)
    pressure = np.where(x < 0.0, 1.0, 0.1)
    gamma = 1.4
    geometry = mf.geometry.Planar(dimension=1)
    simulation = mf.Simulation(
        initial={
            "position": x[:, None], "velocity": np.zeros((n, 1)),
            "mass": geometry.lattice_volumes(x[:, None], spacing, [-0.5], [0.5]) * density,
            "density": density, "specific_energy": pressure / ((gamma - 1.0) * density), "smoothing_length": 1.5 * spacing,
        },
        geometry=geometry,
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=gamma)),
        formulation=mf.formulations.UpdatedLagrangian(
            balance=mf.balance.BalanceLaws(artificial_viscosity=mf.dissipation.MonaghanViscosity())),
    )
    simulation.run(0.15, progress=False)
    state = simulation.state
    position = state.position[:, 0]
    plateau = (position > 0.17) & (position < 0.24)
    assert state.density[plateau].mean() == pytest.approx(0.2656, rel=0.04)
    assert state.pressure[plateau].mean() == pytest.approx(0.3031, rel=0.04)
    assert state.velocity[plateau, 0].mean() == pytest.approx(0.9274, rel=0.04)
    ahead = position > 1.7522 * 0.15 + 0.03  # beyond the shock and a kernel support
    np.testing.assert_allclose(state.density[ahead], 0.125, rtol=1e-3)
    totals, initial = simulation.totals(), simulation.initial_totals
    energy = lambda t: t["kinetic_energy"] + t["internal_energy"]
    assert energy(totals) == pytest.approx(energy(initial), rel=0.01)


def test_artificial_heat_conduction_flattens_an_energy_bump():
    """de/dt from the conduction term is negative at an energy maximum and positive beside it."""
    n = 101
    x = np.linspace(-1.0, 1.0, n)
    spacing = x[1] - x[0]
    energy = 1.0 + np.exp(-((x / 0.2) ** 2))
    geometry = mf.geometry.Planar(dimension=1)
    simulation = mf.Simulation(
        initial={"position": x[:, None], "velocity": np.zeros((n, 1)), "mass": np.full(n, spacing), "density": np.ones(n),
                 "specific_energy": energy, "smoothing_length": 1.5 * spacing},
        geometry=geometry,
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=1.4)),
        formulation=mf.formulations.UpdatedLagrangian(
            balance=mf.balance.BalanceLaws(heat_conduction=mf.dissipation.ArtificialHeatConduction(alpha=1.0))),
    )
    rates = simulation.workspace.first_order_rates(simulation.state)
    conduction = rates["specific_energy"]  # the gas is at rest: only the conduction term acts
    centre = n // 2
    assert conduction[centre] < 0.0
    flank = np.argmin(np.abs(x - 0.35))
    assert conduction[flank] > 0.0


def _compression_state(velocity_gradient, density=2.0, sound_speed=3.0, h=0.1):
    n = velocity_gradient.shape[0]
    state = ParticleState.allocate({"density", "sound_speed", "smoothing_length"}, particle_count=n, dim=velocity_gradient.shape[1])
    state.fill({"density": density, "sound_speed": sound_speed, "smoothing_length": h})
    kinematics = mf.materials.Kinematics(velocity_gradient=velocity_gradient, full_velocity_gradient=None,
                                         divergence=np.trace(velocity_gradient, axis1=1, axis2=2), on_axis=None)
    return state, kinematics


def test_compression_viscosity_follows_the_strongest_compression_only():
    """q = rho h s (alpha c + beta h s) with s the largest compression rate; zero in expansion,
    in shear-free rotation and in a uniform flow converging onto an axis (dU_R/dR = 0)."""
    viscosity = mf.dissipation.CompressionViscosity(alpha=1.0, beta=2.0)
    rates = np.array([-4.0, 0.0, 5.0])[:, None, None]
    state, kinematics = _compression_state(rates)
    q = viscosity.viscous_pressure(state, kinematics)
    assert q[0] == pytest.approx(2.0 * 0.1 * 4.0 * (3.0 + 2.0 * 0.1 * 4.0))
    assert q[1] == 0.0 and q[2] == 0.0
    # 2-D: the compression along the principal direction of the symmetric part, whatever the frame.
    angle = 0.4
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    strain = rotation @ np.diag([-4.0, 1.0]) @ rotation.T
    spin = np.array([[0.0, 0.7], [-0.7, 0.0]])
    state2, kinematics2 = _compression_state(np.array([strain + spin]))
    assert viscosity.viscous_pressure(state2, kinematics2)[0] == pytest.approx(q[0])
