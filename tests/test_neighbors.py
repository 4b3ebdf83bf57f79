"""The compiled cell list against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meshfree.neighbors import find_neighbors


@settings(max_examples=60)
@given(
    dim=st.integers(1, 3),
    n=st.integers(1, 300),
    seed=st.integers(0, 2**32 - 1),
    spread=st.floats(0.1, 50.0),
    variable=st.booleans(),
)
def test_cell_list_matches_brute_force(dim, n, seed, spread, variable):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, spread, (n, dim))
    radius = rng.uniform(0.5, 2.0, n) if variable else 1.3
    found = find_neighbors(points, radius)
    distance = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    expected = distance < np.broadcast_to(radius, (n,))[:, None]
    assert found.offsets[0] == 0 and found.offsets[-1] == found.pair_count
    for i in range(n):
        row = found.indices[found.offsets[i]:found.offsets[i + 1]]
        assert len(set(row.tolist())) == row.size, "no pair may be listed twice"
        assert sorted(row.tolist()) == np.flatnonzero(expected[i]).tolist()


def test_every_particle_is_its_own_neighbour_and_owners_line_up():
    points = np.random.default_rng(1).uniform(0, 3, (50, 2))
    found = find_neighbors(points, 0.7)
    owners = found.owners()
    assert np.all(np.isin(np.arange(50), found.indices[owners == found.indices]))
    assert found.counts.sum() == found.pair_count


def test_sparse_cloud_coarsens_the_grid_and_stays_correct():
    """Two clusters far apart: a grid of search-radius cells would have 10**12 cells."""
    rng = np.random.default_rng(2)
    points = np.vstack([rng.uniform(0, 1, (20, 3)), rng.uniform(0, 1, (20, 3)) + 1e4])
    found = find_neighbors(points, 0.5)
    distance = np.linalg.norm(points[:, None] - points[None], axis=-1)
    assert found.pair_count == int((distance < 0.5).sum())


def test_bad_radius_names_the_particle():
    with pytest.raises(ValueError, match="particle 2 has -1.0"):
        find_neighbors(np.zeros((3, 2)), np.array([1.0, 1.0, -1.0]))


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1), step=st.floats(0.0, 0.2))
def test_reused_neighbour_list_always_holds_every_true_pair(seed, step):
    from meshfree.neighbors import NeighborCache

    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 10.0, (150, 2))
    cache = NeighborCache(skin=0.2)
    for _ in range(6):
        listed = cache.neighbors(points, 1.0)
        true = find_neighbors(points, 1.0)
        for i in range(150):
            row = set(listed.indices[listed.offsets[i]:listed.offsets[i + 1]].tolist())
            assert set(true.indices[true.offsets[i]:true.offsets[i + 1]].tolist()) <= row
        points = points + rng.uniform(-step, step, points.shape)
    assert 1 <= cache.builds <= 6
    assert NeighborCache(skin=0.2).neighbors(points, 1.0) is not None


def test_changed_cloud_composition_forces_a_rebuild():
    from meshfree.neighbors import NeighborCache

    cache = NeighborCache(skin=0.5)
    points = np.random.default_rng(0).uniform(0, 3, (40, 2))
    cache.neighbors(points, 1.0, key=b"a")
    cache.neighbors(points, 1.0, key=b"a")
    assert cache.builds == 1
    cache.neighbors(points, 1.0, key=b"b")
    assert cache.builds == 2


@settings(max_examples=40)
@given(n=st.integers(1, 200), seed=st.integers(0, 2**32 - 1), data=st.data())
def test_a_range_of_rows_is_the_whole_searchs_rows_in_their_order(n, seed, data):
    """The search of a range of rows (what each process of a shared reference update makes)
    gives those rows of the whole cloud's search, in the same order, and no others."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 5.0, (n, 3))
    radius = rng.uniform(0.5, 2.0, n)
    first = data.draw(st.integers(0, n))
    stop = data.draw(st.integers(first, n))
    whole, part = find_neighbors(points, radius), find_neighbors(points, radius, rows=(first, stop))
    assert part.particle_count == n
    for i in range(n):
        row = part.indices[part.offsets[i]:part.offsets[i + 1]]
        expected = whole.indices[whole.offsets[i]:whole.offsets[i + 1]] if first <= i < stop else []
        np.testing.assert_array_equal(row, expected)


@pytest.mark.parametrize("rows", [(2, 1), (-1, 3), (0, 11)])
def test_a_range_of_rows_outside_the_cloud_is_refused(rows):
    with pytest.raises(ValueError, match=r"rows must be a range .* 0 <= first <= stop <= 10, got"):
        find_neighbors(np.zeros((10, 2)), 1.0, rows=rows)
