"""The part of a variational solid (`meshfree.formulations.variational`) that one process
holds: its particles and halo (`meshfree.parallel.halo`), cut from the whole body's workspace
at a reference update, with the rows and transposed rows of the whole body's pairs in their
order, so that the step's sums are the whole body's.
"""

from __future__ import annotations

import attrs
import numpy as np
from attrs import define

from ..formulations.variational import SolidWorkspace
from ..materials import Kinematics
from ..particles import ParticleState
from ..simulation import ConfigurationError
from .halo import Halo, _row_pairs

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
                    constraint_impulse: np.ndarray) -> LocalSolidWorkspace:
    """The workspace of a part (module docstring): the per-particle fields at its particles,
    the rows of layers 0 and 1 and the transposed rows of layer 0 from the whole body's pairs
    (those of the others empty), and the accounts this process keeps (what its own particles'
    contact conditions removed)."""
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
    rows, pairs = _cut_rows(whole.row_bounds, particles[:halo.full_rows], particles.size)
    neighbour = local[whole.neighbour[pairs]]
    transpose_bounds, transposed = _cut_rows(whole.transpose_bounds, particles[:halo.owned_count], particles.size)
    transpose_owner = local[whole.transpose_owner[transposed]]
    if (neighbour < 0).any() or (transpose_owner < 0).any() or (transpose_owner >= halo.full_rows).any():
        raise HaloTooThin(f"a row of this process's part names a particle outside its {halo.halo_count}-particle "
                          f"halo: the halo is thinner than the pairs")
    # (np.take along the pairs gives a C-ordered copy at once: ``weights[:, pairs]`` is laid out
    # pair-major and took a second copy, 102 ms against 29 ms a cut on the 23 023-particle rod)
    workspace = LocalSolidWorkspace(
        **values, row_bounds=rows, neighbour=neighbour.astype(np.uint32),
        pair_weights=np.take(whole.pair_weights, pairs, axis=1), transpose_bounds=transpose_bounds,
        transpose_owner=transpose_owner.astype(np.uint32),
        transpose_weights=np.take(whole.transpose_weights, transposed, axis=1),
        owned_count=halo.owned_count, communicator=communicator,
    )
    dim = workspace.deformation_gradient.shape[1]
    full = workspace.velocity_gradient
    workspace.kinematics = Kinematics(velocity_gradient=full[:, :dim, :dim], full_velocity_gradient=full,
                                      divergence=workspace.divergence, on_axis=workspace.on_axis)
    return workspace


def _cut_rows(bounds, rows, count) -> tuple[np.ndarray, np.ndarray]:
    """(bounds, pairs): the row bounds of a part whose first ``rows.size`` particles keep the
    whole body's rows ``rows`` (the others none), and the whole body's pair index of each of
    its pairs, row after row in the whole's order."""
    kept = bounds[rows].astype(np.int64)
    lengths = kept[:, -1] - kept[:, 0]
    starts = np.concatenate([[0], np.cumsum(lengths)])
    cut = np.empty((count, bounds.shape[1]), dtype=np.uint64)
    cut[:rows.size] = (kept - kept[:, :1] + starts[:-1, None]).astype(np.uint64)
    cut[rows.size:] = np.uint64(starts[-1])
    return cut, _row_pairs(kept, lengths)
