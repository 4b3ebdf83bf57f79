"""Neighbour search: a compiled cell list, linear in the number of particles.

``find_neighbors(points, radius)`` returns, for every particle ``i``, the particles ``j``
(``i`` itself included) with ``|x_j - x_i| < radius_i``: a gather search, as the basis
builders evaluate ``W(x_i - x_j, h_i)`` with the smoothing length of the field point.
The result is in compressed-row form, ordered deterministically (by cell, then by index).
"""

from __future__ import annotations

import numba
import numpy as np
from attrs import field, frozen

__all__ = ["NeighborList", "find_neighbors"]

# A grid with more cells than this many per particle is coarsened: empty cells cost memory and
# time in the counting sort, and a coarser grid only adds distance checks.
_MAX_CELLS_PER_PARTICLE = 8


@frozen(kw_only=True)
class NeighborList:
    """Neighbours in compressed-row form: those of particle ``i`` are
    ``indices[offsets[i]:offsets[i + 1]]``."""

    offsets: np.ndarray = field(repr=lambda a: f"array(shape={a.shape})")
    indices: np.ndarray = field(repr=lambda a: f"array(shape={a.shape})")

    @property
    def counts(self) -> np.ndarray:
        """Number of neighbours of each particle, itself included."""
        return np.diff(self.offsets)

    @property
    def particle_count(self) -> int:
        return self.offsets.size - 1

    @property
    def pair_count(self) -> int:
        return self.indices.size

    def owners(self) -> np.ndarray:
        """The particle ``i`` of every stored pair ``(i, j)``."""
        return np.repeat(np.arange(self.particle_count), self.counts)


def find_neighbors(points, radius, *, rows: tuple[int, int] | None = None) -> NeighborList:
    """All ``j`` with ``|x_j - x_i| < radius_i``, for points of shape (n, d), d in 1..3.

    ``radius`` is a scalar or one value per particle. ``rows`` ``(first, stop)`` (default
    every point) are the points whose neighbours are found; the rows of the others are empty.
    The grid is the whole cloud's either way, so that a row found in a range is the row found
    in the whole, in the same order (what lets several processes share one search,
    `meshfree.formulations.reference`).
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (1, 2, 3) or points.shape[0] == 0:
        raise ValueError(f"points must have shape (n, d) with n >= 1 and d in 1..3, got {points.shape}")
    n, dim = points.shape
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
    if not np.all(np.isfinite(radius) & (radius > 0.0)):
        bad = int(np.flatnonzero(~(np.isfinite(radius) & (radius > 0.0)))[0])
        raise ValueError(f"search radius must be positive and finite; particle {bad} has {float(radius[bad])}")

    first, stop = (0, n) if rows is None else (int(rows[0]), int(rows[1]))
    if not 0 <= first <= stop <= n:
        raise ValueError(f"rows must be a range (first, stop) with 0 <= first <= stop <= {n}, got {rows!r}")
    lower = points.min(axis=0)
    extent = points.max(axis=0) - lower
    cell_size = float(radius.max())
    while True:
        cells_per_axis = np.floor(extent / cell_size).astype(np.int64) + 1
        if np.prod(cells_per_axis.astype(np.float64)) <= _MAX_CELLS_PER_PARTICLE * n + 27:
            break
        cell_size *= 2.0
    offsets, indices = _cell_list_search(points, radius, lower, cell_size, cells_per_axis, first, stop)
    return NeighborList(offsets=offsets, indices=indices)


@numba.njit(cache=True)
def _cell_of(point, lower, cell_size, cells_per_axis):
    """Integer cell coordinates of a point, clipped into the grid."""
    dim = point.size
    coordinates = np.empty(dim, dtype=np.int64)
    for axis in range(dim):
        c = int((point[axis] - lower[axis]) / cell_size)
        coordinates[axis] = min(max(c, 0), cells_per_axis[axis] - 1)
    return coordinates


@numba.njit(cache=True)
def _linear_cell(coordinates, cells_per_axis):
    key = 0
    for axis in range(coordinates.size):
        key = key * cells_per_axis[axis] + coordinates[axis]
    return key


@numba.njit(cache=True)
def _stencil(dim):
    """The 3**dim offsets (-1, 0, 1)**dim of a cell and its neighbour cells."""
    count = 3**dim
    offsets = np.empty((count, dim), dtype=np.int64)
    for s in range(count):
        rest = s
        for axis in range(dim - 1, -1, -1):
            offsets[s, axis] = rest % 3 - 1
            rest //= 3
    return offsets


@numba.njit(cache=True, parallel=True)
def _cell_list_search(points, radius, lower, cell_size, cells_per_axis, first, stop):
    n, dim = points.shape
    cell_count = 1
    for axis in range(dim):
        cell_count *= cells_per_axis[axis]

    # Counting sort of the particles by cell: O(n + cells).
    particle_cell = np.empty(n, dtype=np.int64)
    for i in numba.prange(n):
        particle_cell[i] = _linear_cell(_cell_of(points[i], lower, cell_size, cells_per_axis), cells_per_axis)
    cell_start = np.zeros(cell_count + 1, dtype=np.int64)
    for i in range(n):
        cell_start[particle_cell[i] + 1] += 1
    for c in range(cell_count):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    sorted_particles = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = particle_cell[i]
        sorted_particles[fill[c]] = i
        fill[c] += 1

    stencil = _stencil(dim)
    counts = np.zeros(n, dtype=np.int64)
    no_output = np.empty(0, dtype=np.int64)
    for i in numba.prange(first, stop):
        counts[i] = _scan(i, points, radius, lower, cell_size, cells_per_axis, cell_start,
                          sorted_particles, stencil, no_output, 0, False)
    offsets = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + counts[i]
    indices = np.empty(offsets[n], dtype=np.int64)
    for i in numba.prange(first, stop):
        _scan(i, points, radius, lower, cell_size, cells_per_axis, cell_start,
              sorted_particles, stencil, indices, offsets[i], True)
    return offsets, indices


@numba.njit(cache=True)
def _scan(i, points, radius, lower, cell_size, cells_per_axis, cell_start, sorted_particles,
          stencil, indices, first_slot, write):
    """Count (and, with ``write``, store from ``first_slot`` on) the neighbours of ``i``."""
    dim = points.shape[1]
    home = _cell_of(points[i], lower, cell_size, cells_per_axis)
    radius_squared = radius[i] * radius[i]
    found = 0
    neighbour_cell = np.empty(dim, dtype=np.int64)
    for s in range(stencil.shape[0]):
        inside = True
        for axis in range(dim):
            neighbour_cell[axis] = home[axis] + stencil[s, axis]
            if neighbour_cell[axis] < 0 or neighbour_cell[axis] >= cells_per_axis[axis]:
                inside = False
        if not inside:
            continue
        c = _linear_cell(neighbour_cell, cells_per_axis)
        for slot in range(cell_start[c], cell_start[c + 1]):
            j = sorted_particles[slot]
            distance_squared = 0.0
            for axis in range(dim):
                delta = points[j, axis] - points[i, axis]
                distance_squared += delta * delta
            if distance_squared < radius_squared:
                if write:
                    indices[first_slot + found] = j
                found += 1
    return found


class NeighborCache:
    """Neighbour lists reused over several steps (a Verlet list with a skin).

    The list is built with the radius enlarged by the factor ``1 + skin``; it stays valid while
    ``radius_now + 2 * (largest displacement since the build) <= (1 + skin) * radius_build``
    for every particle, since no pair can then have come within ``radius_now`` unseen. Pairs
    in the skin have a zero kernel and contribute nothing. ``key`` identifies the cloud's
    composition (e.g. which mirror particles it holds); a new key forces a rebuild.
    """

    def __init__(self, skin: float = 0.1):
        if not skin >= 0.0:
            raise ValueError(f"skin must be non-negative, got {skin!r}")
        self.skin = float(skin)
        self.builds = 0
        self._list: NeighborList | None = None
        self._points = self._radius = None
        self._key = None

    def neighbors(self, points, radius, key=b"") -> NeighborList:
        points = np.asarray(points, dtype=np.float64)
        radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (points.shape[0],))
        if self._list is not None and key == self._key and points.shape == self._points.shape:
            moved = float(np.sqrt(((points - self._points) ** 2).sum(axis=1)).max())
            if np.all(radius + 2.0 * moved <= (1.0 + self.skin) * self._radius):
                return self._list
        self._list = find_neighbors(points, (1.0 + self.skin) * radius)
        self._points, self._radius, self._key = points.copy(), radius.copy(), key
        self.builds += 1
        return self._list

    def memory(self) -> dict:
        """The current list and where it was built (for a checkpoint): a restarted run then
        rebuilds its lists at the same steps as the run it continues."""
        if self._list is None:
            return {"builds": self.builds}
        return {"builds": self.builds, "offsets": self._list.offsets, "indices": self._list.indices,
                "points": self._points, "radius": self._radius, "key": self._key.hex()}

    def restore_memory(self, memory) -> None:
        self.builds = int(memory["builds"])
        if "offsets" in memory:
            self._list = NeighborList(offsets=np.array(memory["offsets"]), indices=np.array(memory["indices"]))
            self._points, self._radius = np.array(memory["points"]), np.array(memory["radius"])
            self._key = bytes.fromhex(memory["key"])
