"""The recursive coordinate bisection: every particle in one part, parts of balanced counts or
weights, each cut a plane across the longest extent, the weights of measured time, and bad
input refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from meshfree.parallel import recursive_bisection
from meshfree.parallel.partition import work_weights


@st.composite
def partitions(draw):
    dim = draw(st.integers(1, 3))
    count = draw(st.integers(1, 400))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    # Some clouds on a lattice (ties along the cut), some random; stretched along one axis.
    if draw(st.booleans()):
        points = rng.integers(0, 5, size=(count, dim)).astype(float)
    else:
        points = rng.random((count, dim))
    points[:, draw(st.integers(0, dim - 1))] *= draw(st.floats(1.0, 10.0))
    parts = draw(st.integers(1, min(count, 16)))
    return points, parts


@given(partitions())
def test_every_particle_is_in_one_part_and_the_counts_are_balanced(case):
    points, parts = case
    owner = recursive_bisection(points, parts)
    assert owner.shape == (points.shape[0],)
    counts = np.bincount(owner, minlength=parts)
    assert counts.size == parts and (counts >= 1).all()
    # Each cut splits its set in the ratio of the parts on either side, to one particle: the
    # counts differ by at most one per level of cuts.
    assert counts.max() - counts.min() <= max(1, math.ceil(math.log2(parts)))


@given(partitions())
def test_the_first_cut_is_a_plane_across_the_longest_extent(case):
    points, parts = case
    if parts < 2:
        return
    owner = recursive_bisection(points, parts)
    axis = int(np.argmax(points.max(axis=0) - points.min(axis=0)))
    lower = owner < parts // 2
    if lower.all() or not lower.any():
        raise AssertionError("the first cut left one side empty")
    # Every particle below the cut lies at or below every particle above it.
    assert points[lower, axis].max() <= points[~lower, axis].min()


@given(partitions(), st.integers(0, 2**32 - 1))
def test_a_weighted_cut_gives_each_side_its_share_of_the_weight_to_one_particle(case, seed):
    points, parts = case
    if parts < 2:
        return
    weights = np.random.default_rng(seed).uniform(0.1, 5.0, points.shape[0])
    owner = recursive_bisection(points, parts, weights)
    assert (np.bincount(owner, minlength=parts) >= 1).all()
    lower = owner < parts // 2
    share = weights.sum() * (parts // 2) / parts
    # The lower side holds its share but for one particle, unless keeping a particle for each
    # of its processes moved the cut.
    if parts // 2 < lower.sum() < points.shape[0] - (parts - parts // 2):
        assert abs(weights[lower].sum() - share) <= weights.max()


def test_particles_that_cost_more_make_their_part_smaller():
    """A row of 100 particles whose right half cost three times as much: the right part holds
    a third of them (33 at three against 50 at one and 17 at three)."""
    points = np.linspace(0.0, 1.0, 100)[:, None]
    owner = recursive_bisection(points, 2, np.where(points[:, 0] > 0.5, 3.0, 1.0))
    assert np.bincount(owner).tolist() == [67, 33]


def test_a_particle_weighs_its_row_and_its_transposed_row():
    row_bounds = np.array([[0, 3, 3, 3, 4], [4, 4, 4, 4, 4], [4, 6, 6, 6, 6]], dtype=np.uint64)
    transpose_bounds = np.array([[0, 1, 1, 1, 1], [1, 3, 3, 3, 5], [5, 6, 6, 6, 6]], dtype=np.uint64)
    np.testing.assert_array_equal(work_weights(row_bounds, transpose_bounds), [5.0, 4.0, 3.0])


@pytest.mark.parametrize("points, parts, message", [
    (np.zeros((4, 2)), 0, "parts must be an integer from 1 to the number of points (4), got 0"),
    (np.zeros((4, 2)), 5, "got 5"),
    (np.zeros((4, 2)), 2.0, "got 2.0"),
    (np.array([[0.0, 1.0], [np.nan, 0.0]]), 2, "point 1 is [nan, 0.0]"),
    (np.zeros(4), 2, "shape (n, d)"),
])
def test_bad_input_is_refused_naming_the_value(points, parts, message):
    with pytest.raises(ValueError) as error:
        recursive_bisection(points, parts)
    assert message in str(error.value)


@pytest.mark.parametrize("weights, message", [
    (np.ones(3), "weights must be 4 finite numbers >= 0 (one per point), not all 0; got an array of shape (3,)"),
    (np.array([1.0, -1.0, 1.0, 1.0]), "shape (4,) with -1.0"),
    (np.array([1.0, 1.0, np.inf, 1.0]), "with inf"),
    (np.zeros(4), "of zeros"),
])
def test_bad_weights_are_refused_naming_the_value(weights, message):
    with pytest.raises(ValueError) as error:
        recursive_bisection(np.random.default_rng(0).random((4, 2)), 2, weights)
    assert message in str(error.value)
