"""Conservative smoothing (eq. 3.23)."""

from __future__ import annotations

import numpy as np
import pytest

import meshfree as mf
from meshfree.derivatives import Derivatives, mirrored_cloud
from meshfree.particles import ParticleState


def _state_and_derivatives(seed=0):
    rng = np.random.default_rng(seed)
    points, volumes, spacing = mf.verification.jittered_lattice(12, 2, seed=seed)
    n = points.shape[0]
    state = ParticleState.allocate(
        {"position", "mass", "density", "velocity", "specific_energy", "smoothing_length"}, particle_count=n, dim=2
    )
    state.fill({"position": points, "density": 1.0 + 0.1 * rng.random(n), "velocity": rng.standard_normal((n, 2)),
                "specific_energy": 1.0, "smoothing_length": 1.5 * spacing})
    state.mass[:] = volumes * state.density
    cloud = mirrored_cloud(points, state.mass / state.density, state.smoothing_length, radial_axis=None, reach=0.0,
                           on_axis=np.zeros(n, dtype=bool))
    return state, Derivatives(mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()), cloud)


def _brute_force_shepard_average(values, positions, volumes, smoothing_length):
    """sum_j f_j W_ij V_j / sum_j W_ij V_j over every pair, with the revised Gauss shape of
    eq. 2.8 written out, w(q) = exp(-q**2) - exp(-4) for q = r / h < 2 (its normalisation
    cancels): an oracle that shares no code with the smoother or the basis."""
    distance = np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=2)
    q = distance / smoothing_length[:, None]
    weights = np.where(q < 2.0, np.exp(-q**2) - np.exp(-4.0), 0.0) * volumes[None, :]
    return weights @ values / weights.sum(axis=1)


def test_smoothing_relaxes_toward_the_kernel_average_by_a_cs():
    state, derivatives = _state_and_derivatives()
    before = state.density.copy()
    average = _brute_force_shepard_average(before, state.position, state.mass / state.density, state.smoothing_length)
    mf.smoothers.ConservativeSmoothing(coefficient=0.3, fields=("density",)).apply(state, derivatives)
    np.testing.assert_allclose(state.density, before + 0.3 * (average - before), rtol=1e-12)
    assert np.ptp(state.density) < np.ptp(before)


def test_energy_conserving_variant_conserves_total_energy_and_only_heats():
    state, derivatives = _state_and_derivatives(1)
    energy_before = state.specific_energy.copy()
    total = lambda: float((state.mass * (0.5 * (state.velocity**2).sum(axis=1) + state.specific_energy)).sum())
    before = total()
    mf.smoothers.ConservativeSmoothing(coefficient=0.5, conserve_energy=True).apply(state, derivatives)
    assert total() == pytest.approx(before, rel=1e-13)
    assert np.all(state.specific_energy >= energy_before)
    assert state.specific_energy.max() > energy_before.max()


def test_coefficient_outside_the_papers_range_is_refused():
    with pytest.raises(ValueError, match=r"a_cs must be in \(0, 0.5\], got 0.7"):
        mf.smoothers.ConservativeSmoothing(coefficient=0.7)
    with pytest.raises(ValueError, match="do not include 'velocity'"):
        mf.smoothers.ConservativeSmoothing(coefficient=0.3, fields=("density",), conserve_energy=True)
