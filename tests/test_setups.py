"""Lattices of common bodies: particles on every surface and volumes that sum to the body's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from meshfree.setups import box_lattice, jitter, rod_lattice


def test_paper_lattice_has_20_by_191_particles_and_exact_mass():
    points, volumes, spacings = rod_lattice(3.7975e-3, 37.97e-3, 20)
    assert points.shape == (3820, 2)
    assert spacings[0] == pytest.approx(0.199868e-3, rel=1e-5) and spacings[1] == pytest.approx(0.199842e-3, rel=1e-5)
    assert volumes.sum() == pytest.approx(math.pi * 3.7975e-3**2 * 37.97e-3, rel=1e-12)


def test_box_lattice_fills_the_box():
    points, volumes, spacings = box_lattice([0.0, -1.0], [2.0, 1.0], 0.25)
    assert points.shape == (9 * 9, 2) and spacings == (0.25, 0.25)
    assert volumes.sum() == pytest.approx(4.0, rel=1e-12)


@pytest.mark.parametrize("arguments, message", [((1.0, 2.0, 2), "at least 3"), ((1.0, 2.0, 4.5), "integer"),
                                                 ((-1.0, 2.0, 5), "positive")])
def test_bad_rods_are_refused(arguments, message):
    with pytest.raises(ValueError, match=message):
        rod_lattice(*arguments)


@given(fraction=st.one_of(st.just(0.0), st.floats(1e-6, 0.49)), seed=st.integers(0, 2**32 - 1), radial=st.integers(3, 12))
def test_jitter_keeps_surface_particles_on_their_surface_and_moves_the_rest_less_than_asked(fraction, seed, radial):
    radius, length = 3.8e-3, 12e-3
    points, _, spacings = rod_lattice(radius, length, radial)
    moved = jitter(points, spacings, fraction, lower=[0.0, 0.0], upper=[radius, length], seed=seed)
    offset = moved - points
    assert np.all(np.abs(offset) <= fraction * np.asarray(spacings) + 1e-18)
    for axis, bound in ((0, 0.0), (0, radius), (1, 0.0), (1, length)):
        on = np.isclose(points[:, axis], bound, rtol=0.0, atol=1e-12)
        assert np.array_equal(moved[on, axis], points[on, axis])
    assert moved[:, 0].min() == 0.0 and moved[:, 0].max() == pytest.approx(radius)
    assert np.array_equal(moved, jitter(points, spacings, fraction, lower=[0.0, 0.0], upper=[radius, length], seed=seed))
    interior = ~np.isclose(points, [0.0, 0.0], atol=1e-12) & ~np.isclose(points, [radius, length], atol=1e-12)
    if fraction > 0.0 and interior.any():
        assert np.any(offset[interior] != 0.0)


@pytest.mark.parametrize("fraction", [-0.1, 0.5, float("nan")])
def test_jitter_refuses_a_fraction_outside_zero_to_a_half(fraction):
    points, _, spacings = box_lattice([0.0], [1.0], 0.1)
    with pytest.raises(ValueError, match=r"jitter must be a fraction of the spacing in \[0, 0.5\)"):
        jitter(points, spacings, fraction, lower=[0.0], upper=[1.0])
