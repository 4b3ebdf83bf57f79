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
from meshfree.parallel import LoadBalance
from meshfree.parallel.partition import imbalance, measured_costs, work_weights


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


def _work(owner, weights, time_per_weight, parts):
    return np.bincount(owner, weights=weights * time_per_weight, minlength=parts)


def test_a_part_measured_twice_as_slow_per_pair_is_cut_to_even_work():
    """100 equal particles in a row, cut 50/50; the right part took twice the left's time per
    weight (2 s against 1 s). Its particles' costs become 4/3, the left's 2/3, and the cut on
    them gives each part the same modelled work (1.5 s) to one particle."""
    points = np.linspace(0.0, 1.0, 100)[:, None]
    weights = np.ones(100)
    owner = recursive_bisection(points, 2, weights)
    costs = measured_costs(np.ones(100), weights, owner, [1.0, 2.0])
    np.testing.assert_allclose(costs[owner == 0], 2.0 / 3.0)
    np.testing.assert_allclose(costs[owner == 1], 4.0 / 3.0)
    again = recursive_bisection(points, 2, weights * costs)
    work = _work(again, weights, np.where(owner == 1, 2.0 / 50.0, 1.0 / 50.0), 2)
    assert abs(work[0] - work[1]) <= 2.0 / 50.0 + 1e-12, work


@given(partitions(), st.integers(0, 2**32 - 1))
def test_costs_measured_per_part_balance_the_work_they_model(case, seed):
    """Each part's particles take that part's time per weight (drawn at random, 1 to 8 times
    the others'); after the costs are measured again and the body cut on them, the modelled
    imbalance is below the one measured, or within what the bisection's granularity allows
    (a particle's work for each cut level). It cannot detect work that does not follow the
    particles (a step's fixed costs), which `LoadBalance.decide` answers for at run time."""
    points, parts = case
    if parts < 2:
        return
    rng = np.random.default_rng(seed)
    weights = rng.uniform(0.5, 2.0, points.shape[0])
    owner = recursive_bisection(points, parts, weights)
    per_part = rng.uniform(1.0, 8.0, parts)
    true = per_part[owner]
    before = _work(owner, weights, true, parts)
    costs = measured_costs(np.ones(points.shape[0]), weights, owner, before)
    after = _work(recursive_bisection(points, parts, weights * costs), weights, true, parts)
    granularity = math.ceil(math.log2(parts)) * float((weights * true).max()) / after.mean()
    assert imbalance(after) <= max(imbalance(before), granularity) + 1e-12


def test_costs_are_kept_where_no_work_was_measured():
    owner = np.array([0, 0, 1, 1])
    costs = np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(measured_costs(costs, np.ones(4), owner, [0.0, 0.0]), costs)
    np.testing.assert_array_equal(measured_costs(costs, np.ones(4), owner, [0.0, 2.0])[:2], costs[:2])


@pytest.mark.parametrize("measured, trial, balancing, expected", [
    (0.05, None, True, "kept"),      # below the threshold
    (0.20, None, True, "cut"),       # past it
    (0.20, None, False, "kept"),     # past it, but a cut was undone in this run
    (0.08, 0.20, True, "kept"),      # the last cut lowered the imbalance: kept, whatever the threshold
    (0.15, 0.20, True, "kept"),
    (0.20, 0.20, True, "undone"),    # it did not lower it
    (0.30, 0.20, True, "undone"),
])
def test_a_check_cuts_past_the_threshold_and_undoes_a_cut_that_did_not_help(measured, trial, balancing, expected):
    assert LoadBalance(threshold=0.1).decide(measured, trial, balancing) == expected


def test_imbalance_is_the_busiest_over_the_mean():
    assert imbalance([1.0, 3.0]) == pytest.approx(0.5)
    assert imbalance([2.0, 2.0, 2.0]) == 0.0
    assert imbalance([0.0, 0.0]) == 0.0


@pytest.mark.parametrize("options, message", [
    ({"threshold": 0.0}, "threshold must be a finite number > 0 (a fraction of the mean work, e.g. 0.1), got 0.0"),
    ({"threshold": -0.1}, "got -0.1"),
    ({"threshold": float("nan")}, "got nan"),
    ({"threshold": True}, "got True"),
    ({"threshold": "0.1"}, "got '0.1'"),
    ({"every": 0}, "every must be an integer >= 1 (steps), got 0"),
    ({"every": 2.5}, "got 2.5"),
])
def test_a_bad_load_balance_is_refused_naming_the_value(options, message):
    with pytest.raises(ValueError) as error:
        LoadBalance(**options)
    assert message in str(error.value)
