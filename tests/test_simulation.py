"""Composition: the configuration check before step 0, field allocation, instability."""

from __future__ import annotations

import math

import numpy as np
import pytest
from attrs import frozen

import meshfree as mf
from meshfree.simulation import ConfigurationError, SimulationUnstable


def _gas_scene(**overrides):
    n = 41
    x = np.linspace(-1.0, 1.0, n)
    spacing = x[1] - x[0]
    geometry = mf.geometry.Planar(dimension=1)
    volumes = geometry.lattice_volumes(x[:, None], spacing, [-1.0], [1.0])
    density = 1.0 + 1e-3 * np.exp(-((x / 0.3) ** 2))
    initial = {
        "position": x[:, None],
        "velocity": np.zeros((n, 1)),
        "mass": volumes * density,
        "density": density,
        "specific_energy": density ** 0.4 / 0.4,
        "smoothing_length": 1.5 * spacing,
    }
    keywords = dict(
        initial=initial,
        geometry=geometry,
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=1.4)),
    )
    keywords.update(overrides)
    return keywords


def test_a_gas_scene_carries_exactly_the_fields_it_needs():
    simulation = mf.Simulation(**_gas_scene())
    assert simulation.state.names == {
        "position", "velocity", "acceleration", "mass", "density", "pressure", "sound_speed",
        "specific_energy", "smoothing_length",
    }


def test_missing_initial_field_names_the_reader_and_the_field():
    scene = _gas_scene()
    del scene["initial"]["specific_energy"]
    with pytest.raises(ConfigurationError, match=r"IdealGas \(material\) and UpdatedLagrangian \(formulation\) read\(s\) 'specific_energy'"):
        mf.Simulation(**scene)


def test_field_set_but_used_by_nothing_is_refused():
    scene = _gas_scene()
    scene["initial"]["temperature"] = 293.0
    with pytest.raises(ConfigurationError, match="sets 'temperature', which no component of this scene uses"):
        mf.Simulation(**scene)


def test_heat_conduction_without_the_energy_equation_is_refused():
    with pytest.raises(ValueError, match="heat_conduction conducts specific energy; it needs energy=True"):
        mf.balance.BalanceLaws(energy=False, heat_conduction=mf.dissipation.ArtificialHeatConduction())


@frozen
class ThreeDimensionalOnly(mf.kernels.CubicSpline):
    dimensions = (3,)


def test_kernel_geometry_mismatch_fails_before_step_zero():
    scene = _gas_scene(basis=mf.basis.MSPH(kernel=ThreeDimensionalOnly()))
    with pytest.raises(ConfigurationError, match=r"kernel ThreeDimensionalOnly is valid in dimensions \(3,\), but Planar is 1-D"):
        mf.Simulation(**scene)


def test_positions_of_the_wrong_dimension_are_named():
    scene = _gas_scene(geometry=mf.geometry.Planar(dimension=2))
    with pytest.raises(ConfigurationError, match=r"Planar geometry is 2-D but initial positions have shape \(41, 1\)"):
        mf.Simulation(**scene)


def test_non_positive_initial_density_is_named():
    scene = _gas_scene()
    scene["initial"]["density"] = np.where(np.arange(41) == 5, 0.0, 1.0)
    with pytest.raises(ConfigurationError, match="initial density must be positive; particle 5 has 0.0"):
        mf.Simulation(**scene)


def test_acoustic_pulse_travels_at_the_sound_speed_and_mass_is_exact():
    """A small Gaussian density pulse splits into two travelling at c = sqrt(gamma P / rho)."""
    n = 401
    x = np.linspace(-1.0, 1.0, n)
    spacing = x[1] - x[0]
    gamma = 1.4
    density = 1.0 + 1e-3 * np.exp(-((x / 0.1) ** 2))
    geometry = mf.geometry.Planar(dimension=1)
    volumes = geometry.lattice_volumes(x[:, None], spacing, [-1.0], [1.0])
    simulation = mf.Simulation(
        initial={
            "position": x[:, None], "velocity": np.zeros((n, 1)), "mass": volumes * density, "density": density,
            "specific_energy": density ** (gamma - 1) / (gamma - 1), "smoothing_length": 1.5 * spacing,
        },
        geometry=geometry,
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=gamma)),
    )
    end = 0.3
    simulation.run(end, progress=False)
    state = simulation.state
    right = n // 2 + np.argmax(state.density[n // 2:])
    assert state.position[right, 0] == pytest.approx(math.sqrt(gamma) * end, abs=2 * spacing)
    assert state.density[right] - 1.0 == pytest.approx(0.5e-3, rel=0.1)
    assert simulation.totals()["mass"] == simulation.initial_totals["mass"]
    energy = lambda t: t["kinetic_energy"] + t["internal_energy"]
    assert energy(simulation.totals()) == pytest.approx(energy(simulation.initial_totals), rel=1e-6)


def test_unstable_run_stops_naming_step_time_particle_and_keeps_the_last_good_state(tmp_path):
    """Cold gas driven onto the axis with no viscosity: particle 1 crosses the axis."""
    from meshfree.problems import noh

    simulation = noh.build(particles=60, artificial_viscosity=None, failure_directory=tmp_path)
    with pytest.raises(SimulationUnstable, match=r"unstable at step \d+, t = [0-9.e-]+: particle 1, position") as caught:
        simulation.run(0.6, progress=False)
    error = caught.value
    saved = mf.particles.ParticleState.load(error.saved_to)
    assert saved.step == error.step - 1
    assert np.all(saved.position[:, 0] >= 0.0)


def test_end_time_must_lie_ahead():
    simulation = mf.Simulation(**_gas_scene())
    with pytest.raises(ValueError, match="end_time must be a finite time after t = 0.0, got -1.0"):
        simulation.run(-1.0, progress=False)


def _radial_expansion(**balance):
    n = 41
    radius = np.linspace(0.0, 1.0, n)
    spacing = radius[1] - radius[0]
    geometry = mf.geometry.CylindricalRadial()
    volumes = geometry.lattice_volumes(radius[:, None], spacing, [0.0], [1.0])
    return dict(
        initial={
            "position": radius[:, None], "velocity": 0.5 * radius[:, None], "mass": volumes,
            "density": np.ones(n), "specific_energy": np.zeros(n), "smoothing_length": 1.5 * spacing,
        },
        geometry=geometry,
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=mf.materials.IdealGas(),
        formulation=mf.formulations.TotalLagrangian(balance=mf.balance.BalanceLaws(**balance)),
        boundaries=[mf.boundaries.SymmetryAxis(mirror=True)],
    )


def test_total_lagrangian_density_follows_the_motion_exactly():
    """Cold gas in homologous expansion U_R = R/2: no force, R = R_0 (1 + t/2), and the
    density from the motion is rho_0 / (1 + t/2)**2 at every particle, the axis included,
    with the smoothing length stretched by 1 + t/2."""
    simulation = mf.Simulation(**_radial_expansion(artificial_viscosity=mf.dissipation.CompressionViscosity()))
    simulation.run(0.4, progress=False)
    stretch = 1.0 + 0.5 * simulation.state.time
    np.testing.assert_allclose(simulation.state.density, 1.0 / stretch**2, rtol=1e-9)
    np.testing.assert_allclose(simulation.state.smoothing_length, 1.5 / 40 * stretch, rtol=1e-9)
    np.testing.assert_allclose(simulation.state.position[:, 0], np.linspace(0.0, 1.0, 41) * stretch, rtol=1e-12)
    assert simulation.totals()["mass"] == simulation.initial_totals["mass"]


def test_total_lagrangian_refuses_a_pairwise_viscosity_and_density_smoothing():
    scene = _radial_expansion(artificial_viscosity=mf.dissipation.MonaghanViscosity())
    scene["smoother"] = mf.smoothers.ConservativeSmoothing(coefficient=0.3)
    with pytest.raises(ConfigurationError) as caught:
        mf.Simulation(**scene)
    message = str(caught.value)
    assert "MonaghanViscosity (balance) sums over the current neighbour pairs" in message
    assert "ConservativeSmoothing (smoother) changes 'density'" in message


def _spherical_noh(particles):
    """Noh's implosion with spherical symmetry, composed from the same components as the
    cylindrical scene: exact post-shock density ((gamma + 1) / (gamma - 1))**3 = 64, shock at t/3."""
    radius = np.linspace(0.0, 1.0, particles)
    spacing = radius[1] - radius[0]
    geometry = mf.geometry.SphericalRadial()
    simulation = mf.Simulation(
        initial={
            "position": radius[:, None], "velocity": np.where(radius > 0.0, -1.0, 0.0)[:, None],
            "mass": geometry.lattice_volumes(radius[:, None], spacing, [0.0], [1.0]),
            "density": np.ones(particles), "specific_energy": np.zeros(particles),
            "smoothing_length": 1.5 * spacing,
        },
        geometry=geometry,
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=mf.materials.IdealGas(),
        formulation=mf.formulations.TotalLagrangian(
            balance=mf.balance.BalanceLaws(artificial_viscosity=mf.dissipation.CompressionViscosity())),
        boundaries=[mf.boundaries.SymmetryAxis(mirror=True)],
        smoother=mf.smoothers.ConservativeSmoothing(coefficient=0.3, fields=("velocity",), conserve_energy=True),
    )
    state = simulation.run(0.6, progress=False)
    r = state.position[:, 0]
    plateau = float(state.density[(r > 0.08) & (r < 0.17)].mean())
    order = np.argsort(r)
    # Outermost crossing of 40, midpoint of the exact jump from (1 + t/R_s)**2 = 16 to 64.
    shock = float(r[order][np.flatnonzero(state.density[order] >= 40.0)[-1]])
    return simulation, plateau, shock


def test_spherical_noh_converges_toward_the_exact_plateau():
    """The balance laws are written once for every geometry: the spherical implosion, which
    the paper does not run, comes out with its shock near 0.2 and a plateau density that
    approaches 64 as the particles double (200: 46.3, 400: 54.4)."""
    _, coarse_plateau, _ = _spherical_noh(200)
    simulation, plateau, shock = _spherical_noh(400)
    assert shock == pytest.approx(0.2, abs=0.02)
    assert plateau == pytest.approx(64.0, rel=0.2)
    assert abs(plateau - 64.0) < 0.75 * abs(coarse_plateau - 64.0)
    assert simulation.totals()["mass"] == simulation.initial_totals["mass"]


def test_energy_account_of_the_noh_gas_counts_the_smoothing_heat_once():
    """The Noh scene's smoothing deposits the kinetic energy it removes as internal energy: the
    account names no removal for it, and its total stays within 1 % of the initial energy."""
    from meshfree.problems import noh

    simulation = noh.build(particles=100)
    simulation.run(0.05, progress=False)
    account = simulation.energy_account()
    assert "removed by smoothing" not in account
    assert abs(account["error"]) < 0.01


@frozen(kw_only=True)
class _FailsAtStepThree(mf.materials.IdealGas):
    """An ideal gas whose sound speed at particle 5 turns infinite in the fourth step."""

    def update(self, state, kinematics, dt):
        super().update(state, kinematics, dt)
        if state.step == 3:
            state.sound_speed[5] = np.inf


def test_a_non_finite_value_in_any_field_is_caught_at_its_step(tmp_path):
    simulation = mf.Simulation(**_gas_scene(material=_FailsAtStepThree(eos=mf.eos.IdealGasEOS(gamma=1.4)),
                                            failure_directory=tmp_path))
    with pytest.raises(SimulationUnstable, match=r"unstable at step 4, .*particle 5, sound_speed: \[inf\] is not finite"):
        simulation.run(1.0, progress=False)
    saved = mf.particles.ParticleState.load(tmp_path / "last_good_state.npz")
    assert saved.step == 3 and np.all(np.isfinite(saved.sound_speed))


def test_the_progress_bar_shows_the_unit_the_step_and_the_rate_and_ends_at_100_percent_on_a_stop(capsys):
    from meshfree.problems import noh

    simulation = noh.build(particles=100)
    simulation.run(10.0, progress="ms", stop_when=lambda s: s.state.step >= 150)
    shown = capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]
    assert "100%" in shown and " ms simulated" in shown
    assert "of 1e+04 ms" in shown  # the end time, 10 s, in the unit asked for
    assert "step 128," in shown and "particle-steps/s" in shown  # the text of the last update
    with pytest.raises(ValueError, match=r"progress shows simulated time in one of \['ms', 'ns', 's', 'us'\]"):
        simulation.run(20.0, progress="minutes")


def test_a_run_cut_short_by_max_steps_does_not_claim_100_percent(capsys):
    from meshfree.problems import noh

    noh.build(particles=100).run(10.0, progress=True, max_steps=70)
    shown = capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]
    assert "100%" not in shown and " s simulated" in shown


def test_an_energy_account_that_gains_stops_the_run_and_keeps_the_last_checked_state(tmp_path):
    # A Courant number of 0.65 is beyond the variational solid's limit (docs/stability.md): the
    # rod gains energy from nothing within a few steps, long before any value is infinite.
    from meshfree.problems import taylor

    simulation = taylor.build(radial_particles=5, courant_number=0.65, failure_directory=tmp_path)
    with pytest.raises(SimulationUnstable, match=r"unstable at step 50, .*energy: the energy account has gained "
                                                 r"[0-9.e+]+ % of the initial energy, beyond the 10 % allowed") as caught:
        simulation.run(20e-6, progress=False)
    assert caught.value.field == "energy" and caught.value.good_step == 0
    assert "Last good state (step 0)" in str(caught.value)
    with np.load(caught.value.saved_to) as saved:
        assert int(saved["step"]) == 0
    # Without the check the same run goes on past step 50 (and fails otherwise, later).
    unchecked = taylor.build(radial_particles=5, courant_number=0.65, failure_directory=tmp_path)
    unchecked.maximum_energy_gain = None
    unchecked.run(20e-6, progress=False, max_steps=55)
    assert unchecked.state.step == 55 and unchecked.energy_account()["error"] > 0.1


def test_the_energy_check_needs_a_positive_gain_and_a_whole_number_of_steps():
    from meshfree.problems import taylor

    simulation = taylor.build(radial_particles=5)
    with pytest.raises(ValueError, match="maximum_energy_gain"):
        simulation.maximum_energy_gain = -0.1
    with pytest.raises(TypeError, match="energy_check_every"):
        simulation.energy_check_every = 2.5


def test_blas_runs_on_one_thread_while_the_simulation_runs():
    """numpy's BLAS threads would spin on the cores of the step's parallel loops after any
    dot product in a callback: run() holds BLAS to one thread and gives back the setting."""
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads():
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    seen = []
    simulation = mf.Simulation(**_gas_scene())
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        assert before and set(before) == {2}
        simulation.run(1.0, max_steps=3, progress=False, callbacks=[lambda s: seen.append(blas_threads())])
        assert len(seen) == 3 and all(threads == [1] * len(before) for threads in seen)
        assert blas_threads() == before


def test_one_integrator_drives_two_simulations_as_two_would():
    """The integrator is a value object (its memory, the last step's length, is the state's):
    one instance shared by two simulations, stepped in turn, gives each the answer it gets
    alone, to the bit; and a scene names it by its registered kind."""
    from meshfree.problems import noh
    from meshfree.scenes import build_scene

    shared = mf.integrators.CentralDifference()
    alone = noh.build(particles=100)
    first, second = (mf.Simulation(**{**_roles(noh.build(particles=100)), "integrator": shared}) for _ in range(2))
    for _ in range(20):
        for simulation in (first, second):
            simulation.run(1.0, max_steps=1, progress=False)
    alone.run(1.0, max_steps=20, progress=False)
    for simulation in (first, second):
        np.testing.assert_array_equal(simulation.state.storage, alone.state.storage)
        assert simulation.state.last_dt == alone.state.last_dt
    document = noh.preset_scene()
    document["integrator"] = {"kind": "central_difference"}
    assert build_scene(document).simulation.integrator == mf.integrators.CentralDifference()


def _roles(simulation) -> dict:
    return {"initial": dict(simulation.initial), "geometry": simulation.geometry, "basis": simulation.basis,
            "material": simulation.material, "formulation": simulation.formulation,
            "boundaries": simulation.boundaries, "smoother": simulation.smoother, "time_step": simulation.time_step}
