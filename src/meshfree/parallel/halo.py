"""The particles a process holds: its own, and a halo of its neighbours' two layers deep.

On the variational solid's reference pairs (`meshfree.formulations.reference`), the force on
a particle is the gather over the particles whose rows hold it, of their weighted stress; that
stress comes from their kinematics, which sum over their own rows. So a process that holds

- its own particles (layer 0), with their rows and their transposed rows,
- layer 1, every particle joined to layer 0 by a pair (either way), with its rows,
- layer 2, every particle joined to layer 1 by a pair, with no rows,

and that has, before each drift, the state of layers 1 and 2 from the processes that own
them, computes the kinematics, stress and weighted stress of layers 0 and 1 exactly as one
process holding the whole body would, and so the force on each of its own particles: in the
same sums, in the same order (rows and transposed rows are copied from the whole body's in
their order), so bit for bit. Layer 1's material update is made on both processes that hold
it, with the same data. The local order is layer 0, 1, 2, each by particle index, so that a
process's own particles are a prefix of its arrays (what its boundaries act on).
"""

from __future__ import annotations

import time as clock

import numba
import numpy as np
from attrs import field, frozen

__all__ = ["Halo", "PairJoins", "build_halo", "all_halos", "HaloExchange", "LAYERS"]

#: The layers of neighbours a process holds besides its own particles (module docstring).
LAYERS = 2


@frozen(kw_only=True)
class Halo:
    """The particles one process holds (module docstring): ``particles`` are their indices in
    the whole body in local order, the first ``owned_count`` its own and the first
    ``full_rows`` (its own and layer 1) those with their rows; ``send[q]`` the local indices of
    its own particles that process q holds in its halo, in q's order, and ``receive[q]`` the
    local indices of the halo particles that q owns."""

    particles: np.ndarray = field(repr=lambda a: f"array(shape={a.shape})")
    owned_count: int
    full_rows: int
    send: dict = field(repr=lambda d: f"{{{', '.join(f'{q}: {v.size}' for q, v in d.items())}}}")
    receive: dict = field(repr=lambda d: f"{{{', '.join(f'{q}: {v.size}' for q, v in d.items())}}}")

    @property
    def halo_count(self) -> int:
        return int(self.particles.size - self.owned_count)


@frozen
class PairJoins:
    """The particles joined by the reference pairs either way: k is joined to i where k is in
    i's row or i in k's (mirror images count as their source, since a row names an image by its
    source). ``joined(held)`` marks every particle joined to a held one, walking the rows and
    transposed rows of the held particles alone (a compiled loop: 2-6 ms on the 23 023-particle
    rod, where building the same relation as a sparse matrix took 85-107 ms a cut)."""

    row_bounds: np.ndarray = field(repr=False)
    neighbour: np.ndarray = field(repr=False)
    transpose_bounds: np.ndarray = field(repr=False)
    transpose_owner: np.ndarray = field(repr=False)

    @classmethod
    def of(cls, workspace) -> PairJoins:
        """The joins of a `meshfree.formulations.variational.SolidWorkspace`'s pairs."""
        return cls(workspace.row_bounds, workspace.neighbour, workspace.transpose_bounds, workspace.transpose_owner)

    @classmethod
    def of_block(cls, block) -> PairJoins:
        """The joins through one block's rows and transposed rows
        (`meshfree.formulations.reference.BlockPairs`): ``joined`` takes the held particles of
        the block (from its first) and marks particles of the whole body."""
        return cls(block.row_bounds, block.neighbour, block.transpose_bounds, block.transpose_owner)

    def joined(self, held: np.ndarray, count: int | None = None) -> np.ndarray:
        """The particles (of ``count``, default as many as ``held``) joined to a held one."""
        out = np.zeros(held.shape[0] if count is None else count, dtype=np.bool_)
        _mark_joined(self.row_bounds, self.neighbour, self.transpose_bounds, self.transpose_owner, held, out)
        return out


@numba.njit(cache=True)
def _mark_joined(row_bounds, neighbour, transpose_bounds, transpose_owner, held, out):
    last = row_bounds.shape[1] - 1
    for i in range(row_bounds.shape[0]):
        if held[i]:
            for p in range(row_bounds[i, 0], row_bounds[i, last]):
                out[neighbour[p]] = True
            for t in range(transpose_bounds[i, 0], transpose_bounds[i, last]):
                out[transpose_owner[t]] = True


def _layers(joins, owner, rank):
    """(particles, owned_count, full_rows, receive) of process ``rank`` (`Halo`), ``joins``
    giving the particles joined to a set of them (`PairJoins`, or any object with its
    ``joined``)."""
    owned = owner == rank
    layers = [owned]
    held = owned.copy()
    for _ in range(LAYERS):
        layer = joins.joined(held) & ~held
        layers.append(layer)
        held |= layer
    return _plan(layers, owner)


def _shared_layers(block, owner, communicator):
    """`_layers` of this process where the pairs are held in blocks, one a process
    (`meshfree.formulations.reference.BlockPairs`): the particles joined to a held one are
    those joined through some block's rows and transposed rows, so each process marks, for
    every process, the particles joined to its held ones in this block, and sends them to it
    (one `Communicator.alltoall` a layer, and one allgather of each process's new layer for the
    next)."""
    n, size = owner.size, communicator.size
    joins = PairJoins.of_block(block)
    # Every process's held particles of this block (from its first).
    in_block = [owner[block.first:block.stop] == q for q in range(size)]
    layers = [owner == communicator.rank]
    held = layers[0].copy()
    for depth in range(LAYERS):
        joined = np.zeros(n, dtype=np.bool_)
        for found in communicator.alltoall([np.flatnonzero(joins.joined(mask, n)) for mask in in_block]):
            joined[found] = True
        layer = joined & ~held
        layers.append(layer)
        held |= layer
        if depth + 1 < LAYERS:
            for q, new in enumerate(communicator.allgather(np.flatnonzero(layer))):
                in_block[q][new[(new >= block.first) & (new < block.stop)] - block.first] = True
    return _plan(layers, owner)


def _plan(layers, owner):
    """(particles, owned_count, full_rows, receive) of a process's ``layers`` (masks of the
    whole body: its own particles, then each layer of its halo)."""
    particles = np.concatenate([np.flatnonzero(layer) for layer in layers])
    owned_count, full_rows = int(layers[0].sum()), int(layers[0].sum() + layers[1].sum())
    halo_owner = owner[particles[owned_count:]]
    receive = {int(q): owned_count + np.flatnonzero(halo_owner == q) for q in np.unique(halo_owner)}
    return particles, owned_count, full_rows, receive


def _send_plan(particles, requested):
    local = np.full(int(particles.max()) + 1 if particles.size else 0, -1, dtype=np.int64)
    local[particles] = np.arange(particles.size)
    return {q: local[ids] for q, ids in enumerate(requested) if ids.size}


def build_halo(block, owner, communicator) -> Halo:
    """This process's particles (module docstring) for the partition ``owner`` (the process of
    each particle of the whole body), from the pairs of its ``block`` and the others'
    (`_shared_layers`), and the plan of its halo exchange, agreed with the others (one
    `Communicator.alltoall` of the particles each needs from each)."""
    particles, owned_count, full_rows, receive = _shared_layers(block, owner, communicator)
    wanted = [particles[receive[q]] if q in receive else np.empty(0, dtype=np.int64)
              for q in range(communicator.size)]
    send = _send_plan(particles, communicator.alltoall(wanted))
    return Halo(particles=particles, owned_count=owned_count, full_rows=full_rows, send=send, receive=receive)


def all_halos(joins, owner, parts: int) -> list[Halo]:
    """Every process's `Halo` for the partition ``owner`` into ``parts``, made in one process
    (what `build_halo` makes on each, for a test or a look at a partition)."""
    layers = [_layers(joins, owner, rank) for rank in range(parts)]
    halos = []
    for rank, (particles, owned_count, full_rows, receive) in enumerate(layers):
        requested = [other[0][other[3][rank]] if rank in other[3] else np.empty(0, dtype=np.int64)
                     for other in layers]
        halos.append(Halo(particles=particles, owned_count=owned_count, full_rows=full_rows,
                          send=_send_plan(particles, requested), receive=receive))
    return halos


class HaloExchange:
    """The halo exchange of one state (`ParticleState` on one block of storage): every field of
    the halo particles, from the processes that own them, through buffers made once."""

    def __init__(self, halo: Halo, state):
        if state.storage is None:
            raise ValueError("a halo exchange needs a state on one block of storage (ParticleState.allocate)")
        self.halo, self.storage = halo, state.storage
        base = state.storage.ctypes.data
        arrays = list(state.arrays.values())
        self.starts = np.array([(array.ctypes.data - base) // array.itemsize for array in arrays], dtype=np.int64)
        self.widths = np.array([array[0].size if array.shape[0] else 0 for array in arrays], dtype=np.int64)
        width = int(self.widths.sum())
        #: Wall time [s] spent in this exchange so far.
        self.seconds = 0.0
        self.send = {q: np.empty((rows.size, width)) for q, rows in halo.send.items()}
        self.receive = {q: np.empty((rows.size, width)) for q, rows in halo.receive.items()}

    @property
    def values_per_step(self) -> int:
        """The numbers (float64) this process sends in one exchange."""
        return int(sum(buffer.size for buffer in self.send.values()))

    def __call__(self, communicator) -> None:
        start = clock.perf_counter()
        for q, rows in self.halo.send.items():
            _copy_rows(self.storage, self.starts, self.widths, rows, self.send[q], True)
        communicator.exchange(self.send, self.receive)
        for q, rows in self.halo.receive.items():
            _copy_rows(self.storage, self.starts, self.widths, rows, self.receive[q], False)
        self.seconds += clock.perf_counter() - start


@numba.njit(cache=True)
def _copy_rows(storage, starts, widths, rows, buffer, pack):
    """Every field of the particles ``rows`` into the rows of ``buffer`` (``pack``), or back
    from them: field ``f`` of particle ``i`` is ``storage[starts[f] + i widths[f]:][:widths[f]]``."""
    for j in range(rows.size):
        column = 0
        for f in range(starts.size):
            base = starts[f] + rows[j] * widths[f]
            for c in range(widths[f]):
                if pack:
                    buffer[j, column] = storage[base + c]
                else:
                    storage[base + c] = buffer[j, column]
                column += 1
