"""The reference configuration of the variational solid (`meshfree.formulations.variational`):
its mirror planes, its particle cloud with the mirror images, and the pair structure that the
compiled loops of a step walk.

A mirror plane ``x_axis = position`` puts, for every particle within one support of it, an
image at ``x_axis -> 2 position - x_axis``; scalars are even across it and the velocity's
component along ``axis`` is odd. Particles on the plane are their own images. Two planes
with different axes may be given (the symmetry axis ``R = 0`` of an axisymmetric body and a
rigid anvil ``Z = Z_0``); a particle near both has an image across each and one across both.
Up to three planes with different axes may be given (in 3-D, two planes of symmetry of a
quarter rod and an anvil). The pairs of a row are stored in parts, each contiguous, one per
set of planes crossed, numbered by the bits of the planes in the set:

    0: direct neighbours,  1: images across plane 0,  2: images across plane 1,  3: across both,
    4: across plane 2,  5: across planes 0 and 2,  6: across planes 1 and 2,  7: across all three,

four parts for up to two planes and eight for three (`part_count`), with
``row_bounds[i, p] .. row_bounds[i, p + 1]`` the pairs of part ``p`` of row ``i``, so
that a loop knows a pair's kind without reading a flag. An image across plane ``a`` has the
position ``sign * x + shift`` and the velocity ``sign * v`` of its source, with the part's
``sign`` (+-1 per coordinate) and ``shift`` (``2 position`` along the flipped axis, else 0).

The images across a plane that asks for it (``MirrorPlane.covered``) are used only by the
owners that lie over the plane's contact region (a rigid anvil's particles in contact): an
owner uses them where the particle of the layer on the plane nearest to it along the plane is
in contact. Elsewhere the plane is not there (a free surface), so a face that has left the
anvil is not held to it by its images.
"""

from __future__ import annotations

import numba
import numpy as np
from attrs import field, frozen

from ..basis import IllConditionedMomentMatrix
from ..boundaries import MirrorPlane
from ..neighbors import NeighborList, find_neighbors

__all__ = ["MirrorPlane", "PARTS", "MAX_PLANES", "part_count", "part_tables", "reference_pairs",
           "HOURGLASS_REGULARISATION", "BlockPairs", "PAIR_ARRAYS", "row_blocks"]

#: Pair parts of a row with up to two planes: direct, images across plane 0, across plane 1,
#: across both.
PARTS = 4
#: The most mirror planes a reference takes (one per axis of 3-D space).
MAX_PLANES = 3
#: The structure's arrays of one entry per pair (the bounds have one row per particle), which
#: processes that share the pairs hold in blocks (`BlockPairs`).
PAIR_ARRAYS = ("neighbour", "pair_weights", "transpose_owner", "transpose_weights")


def part_count(planes) -> int:
    """The parts of a row for these planes (module docstring): 4 for up to two, 8 for three."""
    if len(planes) > MAX_PLANES:
        raise ValueError(f"a reference takes at most {MAX_PLANES} mirror planes, got {len(planes)}")
    return PARTS if len(planes) <= 2 else 2 ** len(planes)


def _crossed(part, count):
    """The indices of the planes that part ``part`` crosses (its bits, below ``count``)."""
    return [index for index in range(count) if part >> index & 1]

#: Passes of the detachment of particles too stiff (`reference_pairs`) at one update.
STIFFNESS_PASSES = 3

#: The hourglass weights are w_ij / (|X_ij|^2 + HOURGLASS_REGULARISATION h_i^2).
HOURGLASS_REGULARISATION = 0.01


def part_tables(planes, dim) -> tuple[np.ndarray, np.ndarray]:
    """(sign, shift), each (`part_count`, dim): the image of a source x in part p is
    ``sign[p] * x + shift[p]``, its velocity ``sign[p] * v``. A part that crosses a plane
    absent from ``planes`` is unused (it keeps the identity)."""
    parts = part_count(planes)
    sign = np.ones((parts, dim))
    shift = np.zeros((parts, dim))
    for part in range(1, parts):
        for index in _crossed(part, parts.bit_length() - 1):
            if index < len(planes):
                plane = planes[index]
                sign[part, plane.axis] = -1.0
                shift[part, plane.axis] = 2.0 * plane.position
    return sign, shift


def _covered_owners(position, plane, spacing) -> np.ndarray:
    """Owners over the contact region of ``plane`` (module docstring): the nearest particle,
    along the plane, of the layer within half a spacing of it is in contact."""
    n = position.shape[0]
    if plane.covered is None:
        return np.ones(n, dtype=np.bool_)
    layer = np.flatnonzero(np.abs(position[:, plane.axis] - plane.position) < 0.5 * spacing)
    if layer.size == 0 or not plane.covered[layer].any():
        return np.zeros(n, dtype=np.bool_)
    tangential = [a for a in range(position.shape[1]) if a != plane.axis]
    owners = position[:, tangential]
    candidates = position[layer][:, tangential]
    nearest = np.empty(n, dtype=np.int64)
    _nearest(owners, candidates, nearest)
    return plane.covered[layer][nearest]


@numba.njit(cache=True, parallel=True)
def _nearest(points, candidates, out):
    """Index of the nearest candidate to each point (brute force: the layer on a plane is a
    few hundred particles at most)."""
    for i in numba.prange(points.shape[0]):
        best = np.inf
        for c in range(candidates.shape[0]):
            d = 0.0
            for a in range(points.shape[1]):
                e = points[i, a] - candidates[c, a]
                d += e * e
            if d < best:
                best = d
                out[i] = c


def _images(position, volume, smoothing_length, planes, reach, attached):
    """The mirror images of the attached particles: positions, volumes, smoothing lengths,
    source particle and part."""
    sign, shift = part_tables(planes, position.shape[1])
    near = [(np.abs(position[:, plane.axis] - plane.position) < reach) & ~plane.on_plane & attached for plane in planes]
    parts = []
    for part in range(1, 2 ** len(planes)):
        mask = attached.copy()
        for index in _crossed(part, len(planes)):
            mask &= near[index]
        parts.append((part, mask))
    sources, kinds = [], []
    for part, mask in parts:
        index = np.flatnonzero(mask)
        sources.append(index)
        kinds.append(np.full(index.size, part, dtype=np.int64))
    source = np.concatenate(sources) if sources else np.empty(0, dtype=np.int64)
    part = np.concatenate(kinds) if kinds else np.empty(0, dtype=np.int64)
    points = position[source] * sign[part] + shift[part]
    return points, volume[source], smoothing_length[source], source, part


def reference_pairs(position, volume, smoothing_length, geometry, basis, planes, *, attached=None,
                    detach=False, largest_stiffness=np.inf, body=None, communicator=None) -> dict:
    """The pair structure of a reference configuration (positions, ring volumes ``V = m /
    rho`` and smoothing lengths) with its mirror ``planes``: the basis gradients ``G_ik`` on
    the cloud with its images, the normalised hourglass weights with their reference moments,
    and the same pairs transposed for the force gather (`SolidWorkspace`'s fields of these
    names), ``attached``, the particles that have pairs, and ``operator_stiffness``
    (`_operator_stiffness`). The basis weights are the
    planar-equivalent volumes ``D**d`` of the local spacing ``D`` (`Geometry.particle_spacing`),
    so that ring volumes do not tilt supports.

    ``attached`` (default all) are the particles that take part; the others have no pairs and
    are no one's neighbour. ``body`` (default one body), the body index of each particle: a
    particle's neighbours (and their images) are of its own body alone, so that bodies meet
    only through their contacts (`meshfree.bodies`). With ``detach``, a particle whose support cannot carry the basis
    (`IllConditionedMomentMatrix`: too few neighbours, or all on a line, as at the rim of a
    face spread into a sheet one particle thick) is detached too, and the structure built
    again without it, until every attached particle has a basis; without ``detach`` the error
    is raised. A particle whose operator is stiffer than ``largest_stiffness`` (the largest
    ``h operator_stiffness`` allowed) is detached likewise: its basis exists, but its weights
    are so large that the forces it passes on are not those of the stress around it.

    ``communicator`` (default None: this process alone), the processes that build the
    structure together, each holding the whole cloud (`meshfree.parallel.communicator`, or
    any object with ``rank``, ``size``, ``allgather``, ``alltoall``, ``alltoall_columns`` and
    ``gather_columns``):
    each searches, builds the basis and orders the rows of one block of particles
    (`row_block`), and gets the transposed rows of that block from every block's rows
    (`_block_structure`). The pairs then stay in blocks, one a process (``pair_block``, a
    `BlockPairs`; ``neighbour``, ``pair_weights``, ``transpose_owner`` and
    ``transpose_weights`` are None), and each particle's arrays (its bounds, reference moments
    and operator stiffness) are the whole cloud's on every process. A row depends on its own
    neighbours alone and the search's grid is the whole cloud's, so the blocks joined
    (`BlockPairs.joined`) are the structure a single process builds, bit for bit; a support
    that cannot carry the basis is detached on every process alike."""
    attached = np.ones(position.shape[0], dtype=np.bool_) if attached is None else np.array(attached, dtype=np.bool_)
    passes = 0
    while True:
        try:
            pairs = _reference_pairs(position, volume, smoothing_length, geometry, basis, planes, attached, body,
                                     communicator)
        except IllConditionedMomentMatrix as error:
            if not detach:
                raise
            attached[np.asarray(error.particles, dtype=np.int64)] = False
            if not attached.any():
                raise
            continue
        stiff = attached & (smoothing_length * pairs["operator_stiffness"] > largest_stiffness)
        if not (detach and stiff.any()) or passes == STIFFNESS_PASSES:
            return pairs
        # Detaching a particle thins its neighbours' supports and can stiffen them in turn:
        # a few passes at most, after which the stable length limits their step.
        passes += 1
        attached &= ~stiff


def row_blocks(count: int, size: int) -> list[tuple[int, int]]:
    """(first, stop) of each of ``size`` processes' blocks of rows: ``count`` particles split
    into blocks of nearly equal size, in rank order."""
    return [(rank * count // size, (rank + 1) * count // size) for rank in range(size)]


def row_block(count: int, communicator=None) -> tuple[int, int]:
    """(first, stop): the particles whose rows this process builds (`row_blocks`; all of them
    alone)."""
    if communicator is None or communicator.size == 1:
        return 0, count
    return row_blocks(count, communicator.size)[communicator.rank]


def _reference_pairs(position, volume, smoothing_length, geometry, basis, planes, attached, body=None,
                     communicator=None) -> dict:
    n, dim = position.shape
    spacing = geometry.particle_spacing(position, volume)
    weights = spacing**dim
    reach = basis.kernel.support * float(smoothing_length.max())
    image_points, image_weights, image_h, source, part = _images(position, weights, smoothing_length, planes, reach,
                                                                 attached)
    points = np.concatenate([position, image_points])
    cloud_weights = np.concatenate([weights, image_weights])
    cloud_h = np.concatenate([smoothing_length, image_h])
    # Images across a covered plane only for the owners over its contact region.
    parts = part_count(planes)
    allowed = np.ones((n, parts), dtype=np.bool_)
    for index, plane in enumerate(planes):
        if plane.covered is not None:
            covered = _covered_owners(position, plane, spacing)
            for p in range(1, 2 ** len(planes)):
                if p >> index & 1:
                    allowed[:, p] &= covered
    allowed[~attached, :] = False
    keep = np.concatenate([attached, np.ones(source.size, dtype=np.bool_)])
    # The images have no rows (``support_only``): the search is for the particles alone, and
    # for this process's block of them.
    first, stop = row_block(n, communicator)
    shared = communicator is not None and communicator.size > 1
    found = find_neighbors(points, basis.kernel.support * cloud_h, rows=(first, stop))
    image_part = np.concatenate([np.zeros(n, dtype=np.int64), part])
    full_source = np.concatenate([np.arange(n, dtype=np.int64), source])
    point_body = np.zeros(points.shape[0]) if body is None else np.asarray(body, dtype=np.float64)[full_source]
    offsets, indices = _filtered_rows(found.offsets, found.indices, n, image_part, allowed, keep, point_body)
    neighbors = NeighborList(offsets=offsets, indices=indices)
    failed = None
    try:
        operators = basis.operators(points, cloud_weights, cloud_h, derivatives=("gradient",), neighbors=neighbors,
                                    support_only=source.size, targets=first + np.flatnonzero(attached[first:stop]))
    except IllConditionedMomentMatrix as error:
        if not shared:
            raise
        failed = error
    if shared:
        _raise_any_failure(failed, communicator, points)
    pairs = int(offsets[n])
    pair_weights = np.empty((2 * dim + 1, pairs))
    neighbour = np.empty(pairs, dtype=np.uint32)
    row_bounds = np.empty((n, parts + 1), dtype=np.uint64)
    reference_moment = np.zeros((n, dim, dim))
    reference_sum = np.zeros((n, dim))
    _order_reference_rows(
        points, cloud_weights, smoothing_length, offsets, indices, full_source, image_part,
        np.ascontiguousarray(operators.weights[:, :pairs]), np.ascontiguousarray(operators.pair_w[:pairs]),
        HOURGLASS_REGULARISATION, pair_weights, neighbour, row_bounds, reference_moment, reference_sum,
    )
    if shared:
        return _block_structure(communicator, (first, stop), volume, attached, row_bounds, neighbour, pair_weights,
                                reference_moment, reference_sum)
    transpose_bounds = np.empty((n, parts + 1), dtype=np.uint64)
    transpose_owner = np.empty(pairs, dtype=np.uint32)
    transpose_weights = np.empty((dim + 1, pairs))
    _transpose_pairs(row_bounds, neighbour, pair_weights, transpose_bounds, transpose_owner, transpose_weights)
    stiffness = np.zeros(n)
    _operator_stiffness(row_bounds, pair_weights, transpose_bounds, transpose_owner, transpose_weights, volume, stiffness)
    return dict(
        attached=attached, operator_stiffness=stiffness, row_bounds=row_bounds, neighbour=neighbour,
        pair_weights=pair_weights,
        hourglass_reference_moment=reference_moment, hourglass_reference_sum=reference_sum,
        transpose_bounds=transpose_bounds, transpose_owner=transpose_owner, transpose_weights=transpose_weights,
        pair_block=None,
    )


def _raise_any_failure(failed, communicator, points) -> None:
    """Raise, on every process, the supports that cannot carry the basis in any process's
    block (one `IllConditionedMomentMatrix` naming them all, as one process would)."""
    found = communicator.allgather(None if failed is None else
                                   (failed.basis_name, failed.max_condition, failed.particles,
                                    failed.neighbor_counts, failed.conditions))
    found = [item for item in found if item is not None]
    if found:
        raise IllConditionedMomentMatrix(found[0][0], np.concatenate([item[2] for item in found]),
                                         np.concatenate([item[3] for item in found]),
                                         np.concatenate([item[4] for item in found]), found[0][1], points)


def _block_structure(communicator, block, volume, attached, row_bounds, neighbour, pair_weights, reference_moment,
                     reference_sum) -> dict:
    """`reference_pairs`'s structure shared by the processes: this process's ``block`` of
    rows (``row_bounds`` of the whole cloud, empty outside the block, with its ``neighbour``
    and ``pair_weights``), its transposed rows gathered from every block, and each particle's
    arrays of the whole cloud. Block r's rows hold the owners of block r alone, and the blocks
    are in the owners' order: the transposed pairs of k from every block, in rank order, are
    k's whole transposed row, in its order (by part, each part by owner)."""
    first, stop = block
    n, parts = row_bounds.shape[0], row_bounds.shape[1] - 1
    dim = reference_sum.shape[1]
    # This block's rows transposed, for every particle k they name (by k, part, owner) ...
    by_neighbour = np.empty((n, parts + 1), dtype=np.uint64)
    owners = np.empty(neighbour.size, dtype=np.uint32)
    weights = np.empty((dim + 1, neighbour.size))
    _transpose_pairs(row_bounds, neighbour, pair_weights, by_neighbour, owners, weights)
    # ... sent to the process of k's block: one contiguous run of pairs a block, in block order.
    per_block = [np.diff(by_neighbour[start:end].astype(np.int64), axis=1)
                 for start, end in row_blocks(n, communicator.size)]
    sent = [int(block_counts.sum()) for block_counts in per_block]
    counts = np.stack(communicator.alltoall(per_block))
    received_owners, _ = communicator.alltoall_columns(owners, sent)
    received_weights, _ = communicator.alltoall_columns(weights, sent)
    block_transpose_bounds = np.empty((stop - first, parts + 1), dtype=np.uint64)
    transposed = int(counts.sum())
    transpose_owner = np.empty(transposed, dtype=np.uint32)
    transpose_weights = np.empty((dim + 1, transposed))
    _merge_transposes(np.ascontiguousarray(counts), received_owners, received_weights, block_transpose_bounds,
                      transpose_owner, transpose_weights)
    stiffness = np.zeros(stop - first)
    _block_stiffness(first, row_bounds, pair_weights, block_transpose_bounds, transpose_owner, transpose_weights,
                     volume, stiffness)
    pair_block = BlockPairs(first=first, stop=stop, row_bounds=np.ascontiguousarray(row_bounds[first:stop]),
                            neighbour=neighbour, pair_weights=pair_weights, transpose_bounds=block_transpose_bounds,
                            transpose_owner=transpose_owner, transpose_weights=transpose_weights)
    moment = communicator.gather_columns(reference_moment[first:stop].reshape(-1, dim * dim).T).T
    return dict(
        attached=attached, operator_stiffness=communicator.gather_columns(stiffness),
        row_bounds=_joined_bounds(communicator, pair_block.row_bounds, n), neighbour=None, pair_weights=None,
        hourglass_reference_moment=np.ascontiguousarray(moment.reshape(n, dim, dim)),
        hourglass_reference_sum=np.ascontiguousarray(communicator.gather_columns(reference_sum[first:stop].T).T),
        transpose_bounds=_joined_bounds(communicator, block_transpose_bounds, n), transpose_owner=None,
        transpose_weights=None, pair_block=pair_block,
    )


def _joined_bounds(communicator, bounds, n) -> np.ndarray:
    """The whole cloud's bounds of every block's ``bounds`` (each block's from 0, in rank
    order): each block's shifted by the pairs of those before it."""
    whole = np.ascontiguousarray(communicator.gather_columns(np.ascontiguousarray(bounds.T)).T)
    shift = 0
    for start, end in row_blocks(n, communicator.size):
        whole[start:end] += np.uint64(shift)
        shift = int(whole[end - 1, -1]) if end > start else shift  # (a block's last bound: its pairs)
    return whole


@frozen(kw_only=True)
class BlockPairs:
    """The reference pairs of the particles ``first`` to ``stop`` (one process's block,
    `row_blocks`), as processes that share the pairs hold them (`reference_pairs`): their rows
    and transposed rows, the whole cloud's in their order, each block's bounds counted from 0
    and the particles named by their index in the whole cloud."""

    first: int
    stop: int
    row_bounds: np.ndarray = field(repr=False)
    neighbour: np.ndarray = field(repr=False)
    pair_weights: np.ndarray = field(repr=False)
    transpose_bounds: np.ndarray = field(repr=False)
    transpose_owner: np.ndarray = field(repr=False)
    transpose_weights: np.ndarray = field(repr=False)

    @classmethod
    def of_whole(cls, pairs, first: int, stop: int) -> BlockPairs:
        """The block ``first`` to ``stop`` of a whole structure (an object with the pair fields
        of `reference_pairs`, such as a `meshfree.formulations.variational.SolidWorkspace`)."""
        def block(bounds, *arrays):
            # (copies, not views: a view would keep the whole array alive after the whole drops it)
            low, high = (int(bounds[first, 0]), int(bounds[stop - 1, -1])) if stop > first else (0, 0)
            return (bounds[first:stop] - np.uint64(low), *(np.array(a[..., low:high], order="C") for a in arrays))

        rows, neighbour, weights = block(pairs.row_bounds, pairs.neighbour, pairs.pair_weights)
        columns, owner, transposed = block(pairs.transpose_bounds, pairs.transpose_owner, pairs.transpose_weights)
        return cls(first=first, stop=stop, row_bounds=rows, neighbour=neighbour, pair_weights=weights,
                   transpose_bounds=columns, transpose_owner=owner, transpose_weights=transposed)

    def joined(self, communicator) -> dict:
        """The whole structure's ``neighbour``, ``pair_weights``, ``transpose_owner`` and
        ``transpose_weights``, from every process's block (collective)."""
        return {name: communicator.gather_columns(getattr(self, name)) for name in PAIR_ARRAYS}


@numba.njit(cache=True)
def _merge_transposes(counts, owners, weights, bounds, merged_owner, merged_weights):
    """The transposed rows of a block from every source block's (``counts[source, k, part]``
    pairs each, the sources' pairs one after the other, each source's by k and part): for each
    k and part, every source's pairs in source order."""
    sources, rows, parts = counts.shape
    next_pair = np.empty(sources, dtype=np.int64)
    position = 0
    for source in range(sources):
        next_pair[source] = position
        position += counts[source].sum()
    slot = 0
    for k in range(rows):
        for part in range(parts):
            bounds[k, part] = slot
            for source in range(sources):
                for _ in range(counts[source, k, part]):
                    t = next_pair[source]
                    next_pair[source] += 1
                    merged_owner[slot] = owners[t]
                    for r in range(weights.shape[0]):
                        merged_weights[r, slot] = weights[r, t]
                    slot += 1
        bounds[k, parts] = slot


@numba.njit(cache=True)
def _filtered_rows(offsets, indices, n, image_part, allowed, keep, body):
    """The first ``n`` rows of a neighbour list, without the pairs whose part the owner may not
    use (``allowed[i, part]``), without the points not kept (detached particles) and without
    the points of another body (``body`` per point of the cloud, an image's its source's)."""
    kept = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        count = 0
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            if allowed[i, image_part[j]] and keep[j] and body[j] == body[i]:
                count += 1
        kept[i + 1] = kept[i] + count
    out = np.empty(kept[n], dtype=indices.dtype)
    for i in range(n):
        slot = kept[i]
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            if allowed[i, image_part[j]] and keep[j] and body[j] == body[i]:
                out[slot] = j
                slot += 1
    # The mirror images have no rows of their own (``support_only``): empty ones.
    full = np.empty(offsets.size, dtype=np.int64)
    full[: n + 1] = kept
    full[n + 1:] = kept[n]
    return full, out


@numba.njit(cache=True, parallel=True)
def _order_reference_rows(points, volumes, smoothing_length, offsets, indices, source, image_part, gradient, kernel_w,
                          regularisation, pair_weights, neighbour, row_bounds, reference_moment, reference_sum):
    """Per row of the reference pairs, the pairs of each part together, in part order, each
    part in the neighbour list's order (module docstring). Writes the real particle of each
    pair, the rows of ``pair_weights`` (G_ik, then the hourglass weight ``w_ik = W_ik V_k /
    sum_k W_ik V_k / (|X_ik|^2 + regularisation h_i^2)`` and ``w_ik X_ik``) and the reference
    moments ``sum_k w_ik X_ik (x) X_ik`` and ``sum_k w_ik X_ik``. |X|^2 is regularised by a
    hundredth of h^2 (as the hourglass control of Ganzenmueller 2015 in LAMMPS SMD,
    pair_smd_tlsph.cpp), so that pairs which a deformed reference brings close together do not
    make the viscosity stiff beyond the time step."""
    n = row_bounds.shape[0]
    dim = points.shape[1]
    parts = row_bounds.shape[1] - 1
    for i in numba.prange(n):
        start, stop = offsets[i], offsets[i + 1]
        norm = 0.0
        counts = np.zeros(parts, dtype=np.int64)
        for p in range(start, stop):
            norm += kernel_w[p] * volumes[indices[p]]
            counts[image_part[indices[p]]] += 1
        slots = np.empty(parts, dtype=np.int64)
        slot = start
        for part in range(parts):
            row_bounds[i, part] = slot
            slots[part] = slot
            slot += counts[part]
        row_bounds[i, parts] = stop
        h2 = regularisation * smoothing_length[i] ** 2
        for p in range(start, stop):
            j = indices[p]
            part = image_part[j]
            q = slots[part]
            slots[part] += 1
            neighbour[q] = source[j]
            distance2 = 0.0
            for a in range(dim):
                d = points[j, a] - points[i, a]
                distance2 += d * d
            weight = kernel_w[p] * volumes[j] / norm / (distance2 + h2) if distance2 > 0.0 else 0.0
            for r in range(dim):
                pair_weights[r, q] = gradient[r, p]
            pair_weights[dim, q] = weight
            for a in range(dim):
                d = points[j, a] - points[i, a]
                pair_weights[dim + 1 + a, q] = weight * d
                reference_sum[i, a] += weight * d
                for b in range(dim):
                    reference_moment[i, a, b] += weight * d * (points[j, b] - points[i, b])


@numba.njit(cache=True)
def _transpose_pairs(row_bounds, neighbour, pair_weights, transpose_bounds, transpose_owner, transpose_weights):
    """The pairs ordered by their neighbour k (the rows of the force gather), in the same
    parts by the kind of image through which the owner sees k, each part by owner (a counting
    sort)."""
    n = row_bounds.shape[0]
    parts = row_bounds.shape[1] - 1
    count = np.zeros((n, parts), dtype=np.int64)
    for i in range(n):
        for part in range(parts):
            for p in range(row_bounds[i, part], row_bounds[i, part + 1]):
                count[neighbour[p], part] += 1
    slot = np.empty((n, parts), dtype=np.int64)
    start = 0
    for k in range(n):
        for part in range(parts):
            transpose_bounds[k, part] = start
            slot[k, part] = start
            start += count[k, part]
        transpose_bounds[k, parts] = start
    rows = transpose_weights.shape[0]
    for i in range(n):
        for part in range(parts):
            for p in range(row_bounds[i, part], row_bounds[i, part + 1]):
                k = neighbour[p]
                t = slot[k, part]
                slot[k, part] += 1
                transpose_owner[t] = i
                for r in range(rows):
                    transpose_weights[r, t] = pair_weights[r, p]


@numba.njit(cache=True, parallel=True)
def _operator_stiffness(row_bounds, pair_weights, transpose_bounds, transpose_owner, transpose_weights, volume, out):
    """Per particle k, the larger of the norms ``sum_j |G_kj|`` of its row of the gradient
    (how strongly its neighbours' motion strains it) and ``sum_i V_i |G_ik| / V_k`` of its
    column (how strongly their stress pushes it, per unit of its own volume) [1/m]. On a
    regular lattice both are about 2.2 / h; a support that can barely carry the basis (a
    sheet one particle thick, a neighbourhood thinned by erosion) has far larger weights, and
    the explicit step must shorten with them (`SolidWorkspace`'s ``stable_length``)."""
    for k in numba.prange(row_bounds.shape[0]):
        out[k] = _stiffness_of(k, k, row_bounds, pair_weights, transpose_bounds, transpose_owner, transpose_weights,
                               volume)


@numba.njit(cache=True, parallel=True)
def _block_stiffness(first, row_bounds, pair_weights, transpose_bounds, transpose_owner, transpose_weights, volume,
                     out):
    """`_operator_stiffness` of a block of particles from ``first`` on (`BlockPairs`: the
    whole cloud's ``row_bounds``, the block's transposed rows)."""
    for k in numba.prange(out.size):
        out[k] = _stiffness_of(first + k, k, row_bounds, pair_weights, transpose_bounds, transpose_owner,
                               transpose_weights, volume)


@numba.njit(cache=True)
def _stiffness_of(k, column_row, row_bounds, pair_weights, transpose_bounds, transpose_owner, transpose_weights,
                  volume):
    """`_operator_stiffness` of particle k, whose transposed row is ``column_row``."""
    parts = row_bounds.shape[1] - 1
    dim = transpose_weights.shape[0] - 1
    row = 0.0
    for p in range(row_bounds[k, 0], row_bounds[k, parts]):
        for a in range(dim):
            row += abs(pair_weights[a, p])
    column = 0.0
    for t in range(transpose_bounds[column_row, 0], transpose_bounds[column_row, parts]):
        g = 0.0
        for a in range(dim):
            g += abs(transpose_weights[a, t])
        column += volume[transpose_owner[t]] * g
    return max(row, column / volume[k])
