"""The contract of a formulation: how the basis, the balance laws and the boundaries make one
step, and the per-step state that the step passes along.

A `Formulation` is a frozen value object: its parameters, the fields it reads and writes, and
the checks of a scene it is composed into. ``workspace(...)`` builds its `Workspace`, which
owns everything that lives from step to step (the mirrored cloud, the neighbour cache, the
reference basis, the kinematics of the current step and the buffers reused by the compiled
loops). The integrator drives the workspace through the system interface below; `Simulation`
holds none of it.

The system interface, in the order the central-difference step calls it:

1. ``constrain_velocity(state, kick)``: the boundaries' essential velocity conditions, after a
   kick of length ``kick`` (the velocity's time step, which friction needs);
2. ``prepare(state, dt)``: kinematics at the new positions (basis, density, smoothing length),
   which the drift moved by ``dt`` times the velocity (``dt=None``: positions set otherwise,
   e.g. at time 0);
3. ``first_order_rates(state)``: rates of the fields integrated to first order;
4. ``update_material(state, dt)``: the constitutive update;
5. ``acceleration(state, out)``: dU/dt at the end of the step, into ``out``;
6. ``after_step(state)``: smoothing and the boundaries' end-of-step changes.

`Simulation.run` calls ``begin_run(state)`` before its first step and ``end_run(state)``
after its last, so that a workspace can take in what was changed by hand between two runs.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np
from attrs import frozen

__all__ = ["Formulation", "Workspace"]


@frozen(kw_only=True)
class Formulation(abc.ABC):
    """How a scene's fields are advanced: subclasses declare ``reads``, ``writes``,
    ``evolves`` and ``provides`` (fields set at time 0 without an initial value) and build a
    `Workspace`."""

    provides = frozenset()
    #: The boundary hooks (`meshfree.boundaries.BOUNDARY_HOOKS`) this formulation's workspace
    #: calls; a boundary that needs another is refused by `hook_problems`.
    calls_hooks: ClassVar[frozenset[str]] = frozenset()

    @property
    def name(self) -> str:
        return type(self).__name__

    def hook_problems(self, boundaries) -> list[str]:
        """One sentence per boundary that needs a hook this formulation does not call, naming
        the boundary and the hooks (`Simulation` refuses the scene before its first step)."""
        problems = []
        for index, boundary in enumerate(boundaries):
            missing = sorted(set(boundary.needs_hooks) - set(self.calls_hooks))
            if missing:
                problems.append(f"boundary {index} ({type(boundary).__name__}) needs {', '.join(missing)}, which "
                                f"{self.name} does not call: its condition would not be applied"
                                + self.hook_hint(boundary))
        return problems

    def hook_hint(self, boundary) -> str:
        """What to use instead of a refused ``boundary`` (default: nothing)."""
        return ""

    @property
    @abc.abstractmethod
    def reads(self) -> frozenset[str]: ...

    @property
    @abc.abstractmethod
    def writes(self) -> frozenset[str]: ...

    @property
    @abc.abstractmethod
    def evolves(self) -> frozenset[str]: ...

    def check(self, *, material, boundaries, smoother, geometry) -> list[str]:
        """What in the composed scene this formulation cannot work with (default: nothing)."""
        return []

    @abc.abstractmethod
    def workspace(self, state, *, geometry, basis, material, boundaries, smoother) -> "Workspace":
        """The per-run state of this formulation, set up at time 0."""


class Workspace(abc.ABC):
    """The state a formulation keeps between steps and the system interface of the module
    docstring. ``divergence`` is div U of the current step (for the time-step control),
    ``on_axis`` the particles on a symmetry axis, ``derivatives`` the current derivative
    operators where the formulation has them (None otherwise), ``stable_length`` the length
    the time step's signal may cross where the formulation sets one (None: the smoothing
    length)."""

    divergence: np.ndarray
    on_axis: np.ndarray
    derivatives = None
    #: The length a signal may cross in a step, per particle (the time step's), or None for
    #: the smoothing length.
    stable_length = None
    #: Why this workspace runs a slower path than the scene could take, because of a
    #: component without a compiled kernel (None: it does not); the summary warns of it.
    slower_path = None
    #: The net force [N] of the boundaries at the last evaluation of the acceleration (what
    #: their ``add_acceleration`` returned, `add_boundary_accelerations`), or None before it.
    boundary_force = None

    def add_boundary_accelerations(self, state, out) -> None:
        """Each boundary's force over mass added to ``out`` (``add_acceleration``, over the
        workspace's ``boundaries``), and their net force kept in `boundary_force`, so that a
        diagnostic reads the force the step applied instead of evaluating the boundaries again."""
        if self.boundary_force is None or self.boundary_force.size != out.shape[1]:
            self.boundary_force = np.zeros(out.shape[1])
        self.boundary_force[...] = 0.0
        state, _ = self.boundary_view(state)
        out = out[:state.particle_count]
        for boundary in self.boundaries:
            force = boundary.add_acceleration(state, out)
            if force is not None:
                self.boundary_force += force

    def boundary_view(self, state):
        """(state, on_axis) of the particles the boundaries act on: here all of them. A
        process that holds a part of the body with a halo of its neighbours' particles
        (`meshfree.parallel`) gives its own particles alone, so that a boundary acts on each
        particle once and its accounts count each once."""
        return state, self.on_axis

    @abc.abstractmethod
    def constrain_velocity(self, state, kick: float = 0.0) -> None: ...

    @abc.abstractmethod
    def prepare(self, state, dt=None) -> None: ...

    def first_order_rates(self, state) -> dict:
        return {}

    @abc.abstractmethod
    def update_material(self, state, dt: float) -> None: ...

    @abc.abstractmethod
    def acceleration(self, state, out: np.ndarray) -> None: ...

    @abc.abstractmethod
    def after_step(self, state) -> None: ...

    def begin_run(self, state) -> None:
        """Before the first step of a `Simulation.run` (default: nothing)."""

    def end_run(self, state) -> None:
        """After the last step of a `Simulation.run`, however it ended (default: nothing)."""

    def problem(self, state):
        """(particle, field, detail) of the first non-physical value that only this
        formulation can see (e.g. a folded deformation gradient), or None."""
        return None

    def energy_terms(self, state) -> dict[str, float]:
        """Energy this formulation dissipated or removed [J], by name (default: none)."""
        return {}

    def memory(self) -> dict:
        """What a checkpoint must keep for the next step to be the one an uninterrupted run
        takes (`meshfree.checkpoints`): here div U of the last step (the time-step control
        reads it) and the axis flags; subclasses add their own."""
        return {"divergence": np.array(self.divergence), "on_axis": np.array(self.on_axis)}

    def restore_memory(self, state, memory) -> None:
        """Continue from a checkpoint: the kinematics at the restored state, then the memory."""
        self.prepare(state)
        self.divergence[...] = memory["divergence"]
        self.on_axis[...] = memory["on_axis"]
