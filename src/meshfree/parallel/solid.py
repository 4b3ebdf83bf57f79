"""The part of a variational solid (`meshfree.formulations.variational`) that one process
holds: its particles and halo (`meshfree.parallel.halo`), cut from the whole body's workspace
at a reference update, with the rows and transposed rows of the whole body's pairs in their
order, so that the step's sums are the whole body's. The rows are sent to it by the processes
whose blocks of the pairs hold them (`meshfree.formulations.reference.BlockPairs`).
"""

from __future__ import annotations

import attrs
import numba
import numpy as np
from attrs import define

from ..formulations.reference import BlockPairs, row_blocks
from ..formulations.variational import SolidWorkspace
from ..materials import Kinematics
from ..particles import ParticleState
from ..simulation import ConfigurationError
from .communicator import SingleProcess
from .halo import Halo

__all__ = ["LocalSolidWorkspace", "local_workspace", "local_state", "PARTICLE_FIELDS", "PAIR_FIELDS"]

#: The fields of `SolidWorkspace` with one entry per particle (first axis), which a part of
#: the body takes for its particles and gives back to the whole at a gather.
PARTICLE_FIELDS = (
    "on_axis", "reference_position", "reference_volume", "reference_density", "reference_smoothing_length",
    "initial_smoothing_length", "attached", "operator_stiffness", "stable_length_reference",
    "hourglass_reference_moment", "hourglass_reference_sum", "deformation_gradient", "inverse_deformation",
    "deformation_rate", "hoop_stretch", "volume_ratio", "velocity_gradient", "divergence", "stable_length",
    "hourglass_moment", "hourglass_sum", "hourglass_power", "hourglass_scale", "owner_record", "hoop_force",
    "viscous_pressure", "heat", "folded", "previous_deformation", "previous_hoop_stretch", "mirrored_contact",
    "position_between_runs", "body",
)
#: The fields of the pair structure, cut row by row (module docstring).
PAIR_FIELDS = ("row_bounds", "neighbour", "pair_weights", "transpose_bounds", "transpose_owner", "transpose_weights")
#: Fields made afresh for a part (buffers made at first use, the kinematics' views).
_REMADE = ("friction_step_heat", "friction_impulse", "kinematics")


class HaloTooThin(RuntimeError):
    """A kept row names a particle the process does not hold (a halo thinner than its pairs)."""


@define(kw_only=True, eq=False)
class LocalSolidWorkspace(SolidWorkspace):
    """A `SolidWorkspace` of a part of the body: its own particles first (``owned_count``),
    then its halo. The boundaries act on its own particles alone (`boundary_view`), the halo's
    state comes from the processes that own it after every kick (`constrain_velocity`), the
    decisions of a step (a reference update, a change of contact) are taken over all the
    processes, and a reference update is left to the run (`meshfree.parallel.run`), which
    makes it on the whole body and cuts the parts again."""

    owned_count: int = 0
    communicator: object = None
    #: The halo exchange of this part's state (`meshfree.parallel.halo.HaloExchange`).
    exchange: object = None
    #: Set by a step whose end updates the reference; the run makes the update.
    update_requested: bool = False

    #: The view of its own particles of the state last asked for (`boundary_view`).
    _view: tuple | None = None

    def boundary_view(self, state):
        count = self.owned_count
        if self._view is None or self._view[0] is not state:
            view = ParticleState(arrays={name: values[:count] for name, values in state.arrays.items()},
                                 dim=state.dim)
            self._view = (state, view, self.on_axis[:count])
        _, view, on_axis = self._view
        view.time, view.step, view.last_dt = state.time, state.step, state.last_dt
        return view, on_axis

    def constrain_velocity(self, state, kick=0.0) -> None:
        super().constrain_velocity(state, kick)
        # Before the drift: the halo's positions and velocities (and every other field) are
        # its owners', so that this step's kinematics of layers 0 and 1 are the whole body's.
        self.exchange(self.communicator)

    def least_of_all(self, value):
        return self.communicator.least(value)

    def any_of_all(self, flag):
        return self.communicator.any(flag)

    def update_reference(self, state) -> None:
        self.update_requested = True

    def problem(self, state):
        count = self.owned_count
        if self.folded_count and (self.folded[:count] & self.attached[:count]).any():
            particle = int(np.flatnonzero(self.folded[:count] & self.attached[:count])[0])
            return particle, "deformation gradient", "det F <= 0: the particles around it have changed order"
        return None

    def energy_terms(self, state):
        count = self.owned_count
        terms = {name: float(np.dot(state.mass[:count], state.arrays[name][:count]))
                 for name in ("hourglass_heat", "viscous_heat")}
        terms.update({f"removed by {name}": value for name, value in self.removed_energy.items()})
        return terms


def local_state(whole: ParticleState, halo: Halo) -> ParticleState:
    """The state of a part: the whole body's fields at ``halo.particles``, and its clock."""
    state = ParticleState.allocate(whole.arrays, particle_count=halo.particles.size, dim=whole.dim)
    for name, values in whole.arrays.items():
        state.arrays[name][...] = values[halo.particles]
    state.time, state.step, state.last_dt = whole.time, whole.step, whole.last_dt
    return state


def local_workspace(whole: SolidWorkspace, halo: Halo, communicator, *, removed_energy: dict,
                    constraint_impulse: np.ndarray, pairs: BlockPairs | None = None) -> LocalSolidWorkspace:
    """The workspace of a part (module docstring): the per-particle fields at its particles,
    the rows of layers 0 and 1 and the transposed rows of layer 0 from the whole body's pairs
    (those of the others empty), and the accounts this process keeps (what its own particles'
    contact conditions removed). The pairs come from every process's block (``pairs``, this
    process's, `_pairs_of`; collective), or, with None, from the whole body's own (one
    process)."""
    particles = halo.particles
    local = np.full(whole.real_count, -1, dtype=np.int64)
    local[particles] = np.arange(particles.size)
    values = {}
    for item in attrs.fields(SolidWorkspace):
        name = item.name
        value = getattr(whole, name)
        if name in PARTICLE_FIELDS:
            values[name] = None if value is None else value[particles]
        elif name in _REMADE or name in PAIR_FIELDS:
            continue
        elif isinstance(value, (list, dict, np.ndarray)):
            values[name] = type(value)(value) if not isinstance(value, np.ndarray) else value.copy()
        else:
            values[name] = value
    boundaries = tuple(boundary.on_part(communicator, particles[:halo.owned_count]) for boundary in whole.boundaries)
    refused = [f"boundary {index} ({type(boundary).__name__})" for index, (boundary, on_part)
               in enumerate(zip(whole.boundaries, boundaries)) if on_part is None]
    if refused:
        raise ConfigurationError(f"{', '.join(refused)}: its on_part gave None, so it cannot act on a part of the body")
    values.update(real_count=int(particles.size), removed_energy=dict(removed_energy),
                  constraint_impulse=np.array(constraint_impulse, dtype=np.float64), boundaries=boundaries)
    if pairs is None:
        pairs, communicator_of_pairs = BlockPairs.of_whole(whole, 0, whole.real_count), SingleProcess()
    else:
        communicator_of_pairs = communicator
    rows, neighbour, pair_weights, transpose_bounds, transpose_owner, transpose_weights = _pairs_of(
        pairs, communicator_of_pairs, whole.real_count, particles[:halo.full_rows], particles[:halo.owned_count],
        particles.size)
    neighbour, transpose_owner = local[neighbour], local[transpose_owner]
    if (neighbour < 0).any() or (transpose_owner < 0).any() or (transpose_owner >= halo.full_rows).any():
        raise HaloTooThin(f"a row of this process's part names a particle outside its {halo.halo_count}-particle "
                          f"halo: the halo is thinner than the pairs")
    workspace = LocalSolidWorkspace(
        **values, row_bounds=rows, neighbour=neighbour.astype(np.uint32), pair_weights=pair_weights,
        transpose_bounds=transpose_bounds, transpose_owner=transpose_owner.astype(np.uint32),
        transpose_weights=transpose_weights, owned_count=halo.owned_count, communicator=communicator,
    )
    dim = workspace.deformation_gradient.shape[1]
    full = workspace.velocity_gradient
    workspace.kinematics = Kinematics(velocity_gradient=full[:, :dim, :dim], full_velocity_gradient=full,
                                      divergence=workspace.divergence, on_axis=workspace.on_axis)
    return workspace


def _pairs_of(block: BlockPairs, communicator, whole_count: int, rows: np.ndarray, transposed: np.ndarray,
              count: int) -> tuple:
    """(row_bounds, neighbour, pair_weights, transpose_bounds, transpose_owner,
    transpose_weights) of a part of ``count`` particles whose first ``rows.size`` keep their
    rows and first ``transposed.size`` their transposed rows (``rows`` and ``transposed``: their
    indices in the whole body, the particles named so too), from the blocks that hold them:
    each process asks every block for the particles it needs (one `Communicator.alltoall`)
    and is sent their pairs, in its order (`Communicator.alltoall_columns`)."""
    starts = np.array([first for first, _ in row_blocks(whole_count, communicator.size)])
    # (the block of a particle: the last that starts at or before it, past the empty ones)
    row_block, transposed_block = (np.searchsorted(starts, ids, side="right") - 1 for ids in (rows, transposed))
    asked = communicator.alltoall([(rows[row_block == q], transposed[transposed_block == q])
                                   for q in range(communicator.size)])
    return (*_sent_rows(block.row_bounds, block.first, [item[0] for item in asked], block.neighbour,
                        block.pair_weights, row_block, count, communicator),
            *_sent_rows(block.transpose_bounds, block.first, [item[1] for item in asked], block.transpose_owner,
                        block.transpose_weights, transposed_block, count, communicator))


def _sent_rows(bounds, first, asked, names, weights, block_of_row, count, communicator) -> tuple:
    """(bounds, names, weights) of a part's rows: this block (``bounds`` from its ``first``,
    its pairs' ``names`` and ``weights``) sends each process the rows it ``asked`` for, and
    this process's rows are those sent to it, each from the block ``block_of_row`` holds it;
    its own block's rows are copied from it, not sent."""
    rank = communicator.rank
    kept = [bounds[particles - first].astype(np.int64) for particles in asked]
    lengths = [rows[:, -1] - rows[:, 0] for rows in kept]
    counts = [0 if q == rank else int(lengths[q].sum()) for q in range(len(kept))]
    others = [q for q in range(len(kept)) if q != rank]
    send_names, send_weights = _copied_runs(
        np.concatenate([kept[q][:, 0] for q in others] or [np.empty(0, np.int64)]),
        np.concatenate([lengths[q] for q in others] or [np.empty(0, np.int64)]), names, weights)
    sent_bounds = communicator.alltoall([rows - rows[:, :1] for rows in kept])
    got_names, _ = communicator.alltoall_columns(send_names, counts)
    got_weights, _ = communicator.alltoall_columns(send_weights, counts)
    # The rows came one block after another, each block's in this part's order: where each
    # starts in what was received, or for this block's own, in the block.
    bounds = np.concatenate(sent_bounds)
    own = np.repeat(np.arange(len(sent_bounds)) == rank, [rows.shape[0] for rows in sent_bounds])
    received = np.where(own, 0, bounds[:, -1])
    starts = np.concatenate([[0], np.cumsum(received)[:-1]])
    starts[own] = kept[rank][:, 0]
    order = np.argsort(block_of_row, kind="stable")
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    here = bounds[position]
    cut = np.empty((count, bounds.shape[1]), dtype=np.uint64)
    offsets = np.concatenate([[0], np.cumsum(here[:, -1])])
    cut[:position.size] = (here + offsets[:-1, None]).astype(np.uint64)
    cut[position.size:] = np.uint64(offsets[-1])
    return (cut, *_copied_runs(starts[position], here[:, -1], got_names, got_weights, own[position], names,
                               weights))


def _copied_runs(starts, lengths, names, weights, from_second=None, second_names=None, second_weights=None):
    """(names, weights) of the runs of pairs ``starts[j]`` to ``starts[j] + lengths[j]``, one
    after another, each of ``names`` and ``weights``, or where ``from_second[j]``, of
    ``second_names`` and ``second_weights`` (a compiled copy: numpy's take of the same pairs
    took twice as long)."""
    total = int(lengths.sum())
    out_names, out_weights = np.empty(total, dtype=names.dtype), np.empty((weights.shape[0], total))
    if from_second is None:
        from_second, second_names, second_weights = np.zeros(len(starts), dtype=np.bool_), names, weights
    _copy_runs(np.ascontiguousarray(starts, dtype=np.int64), np.ascontiguousarray(lengths, dtype=np.int64),
               np.ascontiguousarray(from_second), names, weights, second_names, second_weights, out_names,
               out_weights)
    return out_names, out_weights


@numba.njit(cache=True)
def _copy_runs(starts, lengths, from_second, names, weights, second_names, second_weights, out_names, out_weights):
    slot = 0
    for j in range(starts.size):
        source = second_names if from_second[j] else names
        for p in range(starts[j], starts[j] + lengths[j]):
            out_names[slot] = source[p]
            slot += 1
    for r in range(weights.shape[0]):  # (row by row: the weights are laid out pair after pair in each)
        slot = 0
        for j in range(starts.size):
            if from_second[j]:
                for p in range(lengths[j]):
                    out_weights[r, slot + p] = second_weights[r, starts[j] + p]
            else:
                for p in range(lengths[j]):
                    out_weights[r, slot + p] = weights[r, starts[j] + p]
            slot += lengths[j]
