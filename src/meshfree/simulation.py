"""Composition of a simulation from components, its configuration check, and the run loop.

`Simulation` holds no physics: it allocates the particle fields that its components
declare, checks the whole configuration before step 0, has the formulation build its
`meshfree.formulations.Workspace` (which owns every per-step quantity), and runs the loop:
time step, integrator step through the workspace, health check, callbacks.

Examples
--------
See ``examples/gas/noh_cylindrical.py`` for a complete scene.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numba
import numpy as np
from attrs import define, field, validators
from threadpoolctl import ThreadpoolController

from .basis import BasisBuilder, IllConditionedMomentMatrix, NonFiniteField
from .bodies import combine_bodies
from .boundaries import Boundary
from .formulations import Formulation, UpdatedLagrangian, Workspace
from .geometry import Geometry
from .integrators import CentralDifference, Integrator
from .materials import Material
from .particles import FIELD_KINDS, ParticleState
from .smoothers import Smoother
from .timestepping import CourantTimeStep

__all__ = ["Simulation", "ConfigurationError", "SimulationUnstable"]


class ConfigurationError(ValueError):
    """The composed simulation is incomplete or inconsistent; found before step 0."""


class SimulationUnstable(RuntimeError):
    """The run produced a non-physical state. ``step``, ``time``, ``particle`` and ``field``
    say where; ``saved_to`` is the file holding the last good state."""

    def __init__(self, step, time, particle, field_name, detail, saved_to, good_step=None):
        self.step, self.time, self.particle, self.field, self.saved_to = step, time, particle, field_name, saved_to
        self.detail = detail
        self.good_step = step - 1 if good_step is None else good_step
        super().__init__(
            f"unstable at step {step}, t = {time:.6g}: particle {particle}, {field_name}: {detail}. "
            f"Last good state (step {self.good_step}) saved to {saved_to}"
        )


class _CollapsedTimeStep(Exception):
    def __init__(self, dt):
        self.dt = dt


def _tuple_of(kind):
    return validators.deep_iterable(validators.instance_of(kind), validators.instance_of(tuple))


@define(kw_only=True)
class Simulation:
    """A scene: initial particle fields and the components that advance them.

    Parameters
    ----------
    initial : mapping of field name to array (or scalar, broadcast): every field that is
        advanced in time or read without being computed (position, velocity, mass, density,
        smoothing length, and specific energy when the energy equation is carried). With a
        total-Lagrangian formulation the initial positions, density and smoothing length are
        the reference ones, from which density and smoothing length follow at every step.
    geometry, basis, material : the coordinates, the basis builder and the constitutive model.
    bodies : instead of ``initial`` and ``material``, several `meshfree.bodies.Body` (each
        with its name, material and initial fields), held body after body in one state with
        their index in the field ``body``; the formulation must keep bodies apart (its
        ``accepts`` names ``body``), and they meet through a contact between bodies
        (`meshfree.contacts.BodyContact`).
    formulation : how the step is made (`meshfree.formulations`); default
        ``UpdatedLagrangian()``, the paper's scheme with mass, momentum and energy balance.
    boundaries : boundary conditions, applied in order.
    smoother : optional end-of-step smoother (the paper's conservative smoothing).

    integrator : default the central-difference method.
    time_step : default ``CourantTimeStep(number=0.2)`` (eq. 3.22).

    failure_directory : where the last good state is written if the run goes unstable.
    minimum_dt_ratio : a step shorter than this fraction (default 1e-2) of the first step
        stops the run as unstable: a collapsing time step is how a blow-up shows while values
        are still finite and the energy account still closes (a particle ejected from the
        body at many times the impact speed, its smoothing length shrinking). Correct runs
        stay far above it: the smallest step of Noh-800 is 0.29 of its first, of test 7 0.40,
        of House-Lewis test 4 (302 m/s) 0.155 (docs/stability.md).
    maximum_energy_gain : the run stops as unstable when its energy account
        (`energy_account`) shows more than this fraction of the initial energy made from
        nothing, ``total / initial - 1 > maximum_energy_gain``; checked every
        ``energy_check_every`` steps, None for no check. A scheme that conserves energy gains
        none but round-off and time-integration error (1 % is the limit a summary accepts,
        `meshfree.accounts`); a growing instability gains without bound, often long before any
        value is infinite or the time step collapses. The state kept on disk is that of the last
        check passed.
    """

    initial: Mapping[str, object] | None = None
    geometry: Geometry = field(validator=validators.instance_of(Geometry))
    basis: BasisBuilder = field(validator=validators.instance_of(BasisBuilder))
    material: Material | None = field(default=None, validator=validators.optional(validators.instance_of(Material)))
    #: Several bodies instead of ``initial`` and ``material`` (`meshfree.bodies`).
    bodies: tuple = field(default=(), converter=tuple)
    formulation: Formulation = field(factory=UpdatedLagrangian, validator=validators.instance_of(Formulation))
    boundaries: tuple = field(default=(), converter=tuple, validator=_tuple_of(Boundary))
    smoother: Smoother | None = field(default=None, validator=validators.optional(validators.instance_of(Smoother)))
    integrator: Integrator = field(factory=CentralDifference, validator=validators.instance_of(Integrator))
    time_step: CourantTimeStep = field(factory=CourantTimeStep, validator=validators.instance_of(CourantTimeStep))
    failure_directory: Path = field(default=Path("."), converter=Path)
    #: The run is declared unstable when dt falls below this fraction of the first step's dt.
    minimum_dt_ratio: float = field(default=1e-2, converter=float, validator=[validators.gt(0.0), validators.lt(1.0)])
    #: The run is declared unstable when it has made more than this fraction of its initial energy.
    maximum_energy_gain: float | None = field(
        default=0.1, validator=validators.optional([validators.instance_of((int, float)), validators.gt(0.0)]))
    energy_check_every: int = field(default=50, validator=[validators.instance_of(int), validators.gt(0)])
    state: ParticleState = field(init=False)
    #: The formulation's per-run state: basis, kinematics of the current step, buffers.
    workspace: Workspace = field(init=False, repr=False)
    #: `totals()` at time 0, for conservation accounts.
    initial_totals: dict = field(init=False, factory=dict)
    _first_dt: float | None = field(init=False, default=None, repr=False)

    def __attrs_post_init__(self):
        if self.bodies:
            if self.initial is not None or self.material is not None:
                raise ConfigurationError("give either bodies=[...] or initial= and material=, not both")
            try:
                self.initial, self.material = combine_bodies(self.bodies)
            except ValueError as error:
                raise ConfigurationError(str(error)) from None
        elif self.initial is None or self.material is None:
            missing = [name for name in ("initial", "material") if getattr(self, name) is None]
            raise ConfigurationError(f"a Simulation needs {' and '.join(missing)} (or bodies=[...])")
        self.state = self._allocate_checked()
        self.material.initialise(self.state)
        self.workspace = self.formulation.workspace(
            self.state, geometry=self.geometry, basis=self.basis, material=self.material,
            boundaries=self.boundaries, smoother=self.smoother,
        )
        self.workspace.acceleration(self.state, self.state.acceleration)
        self.initial_totals = self.totals()
        self.initial_totals["energy"] = float(sum(self._energy_terms().values()))

    # ------------------------------------------------------------------ configuration
    def components(self) -> list[tuple[str, object]]:
        """(role, component) pairs, in the order they act."""
        roles = [("material", self.material), ("formulation", self.formulation)]
        roles += [(f"boundary {k}", b) for k, b in enumerate(self.boundaries)]
        if self.smoother is not None:
            roles.append(("smoother", self.smoother))
        roles.append(("time step", self.time_step))
        return roles

    def _allocate_checked(self) -> ParticleState:
        problems: list[str] = []
        computed = set(self.material.writes) | set(self.formulation.writes) | set(self.formulation.provides)
        for boundary in self.boundaries:
            computed |= set(boundary.provides)
        readers: dict[str, list[str]] = {}
        given = set(self.initial)
        for role, component in self.components():
            # ``accepts``: fields a component uses where the initial state gives them.
            used = set(component.reads) | set(getattr(component, "evolves", ())) | (set(getattr(component, "accepts", ())) & given)
            for name in sorted(used):
                readers.setdefault(name, []).append(f"{type(component).__name__} ({role})")
        readers.setdefault("position", []).append(f"{self.basis.name} (basis)")
        needed = set(readers) - computed
        if "body" in given and np.unique(np.asarray(self.initial["body"])).size > 1 and \
                "body" not in getattr(self.formulation, "accepts", ()):
            problems.append(f"the scene has several bodies, but {self.formulation.name} does not keep bodies apart "
                            f"(its neighbours would join them); use a formulation that does (variational_solid)")
        for name in sorted(needed - given):
            problems.append(
                f"{' and '.join(readers[name])} read(s) {name!r}, which no component computes "
                f"and the initial state does not set"
            )
        twice = sorted(set(self.material.evolves) & set(self.formulation.evolves))
        for name in twice:
            hint = f" (for a gas under {self.formulation.name}: ideal_gas)" if name == "specific_energy" else ""
            problems.append(f"{self.material.name} (material) and {self.formulation.name} (formulation) both advance "
                            f"{name!r} in time: it would be advanced twice a step; use a material that leaves it to "
                            f"the formulation{hint}")
        problems += self.formulation.hook_problems(self.boundaries)
        problems += self.formulation.check(material=self.material, boundaries=self.boundaries,
                                           smoother=self.smoother, geometry=self.geometry)
        unused = given - set(readers) - computed
        for name in sorted(unused):
            problems.append(f"the initial state sets {name!r}, which no component of this scene uses")
        for name in sorted(set(readers) | computed | given):
            if name not in FIELD_KINDS:
                problems.append(f"field {name!r} is not registered (meshfree.particles.register_field)")

        positions = np.asarray(self.initial.get("position", np.empty((0, 0))), dtype=float)
        dim = self.geometry.dim
        if positions.ndim != 2 or positions.shape[1] != dim:
            problems.append(f"{self.geometry.name} geometry is {dim}-D but initial positions have shape {positions.shape}")
        for index, boundary in enumerate(self.boundaries):
            axis = getattr(boundary, "axis", None)
            if isinstance(axis, int) and axis >= dim:
                problems.append(f"boundary {index} ({type(boundary).__name__}) acts along axis {axis}, but "
                                f"{self.geometry.name} geometry has only axes 0-{dim - 1}")
            unfit = boundary.check_geometry(self.geometry)
            if unfit:
                problems.append(f"boundary {index} ({type(boundary).__name__}): {unfit}")
        kernel = self.basis.kernel
        if dim not in kernel.dimensions:
            problems.append(f"kernel {kernel.name} is valid in dimensions {kernel.dimensions}, but {self.geometry.name} is {dim}-D")
        if problems:
            raise ConfigurationError("simulation is not consistent:\n  - " + "\n  - ".join(problems))

        try:
            self.geometry.check_points(positions)
        except ValueError as error:
            raise ConfigurationError(str(error)) from None
        state = ParticleState.allocate(set(readers) | computed, particle_count=positions.shape[0], dim=dim)
        state.fill({name: self.initial[name] for name in given})
        for name in ("mass", "density", "smoothing_length"):
            values = state.arrays.get(name)
            if values is not None and not np.all(np.isfinite(values) & (values > 0.0)):
                bad = int(np.flatnonzero(~(np.isfinite(values) & (values > 0.0)))[0])
                raise ConfigurationError(f"initial {name} must be positive; particle {bad} has {float(values[bad])}")
        return state

    # ------------------------------------------------------------------ running
    def totals(self) -> dict[str, float]:
        """Mass, kinetic and internal energy of the particles (velocity synchronised with the
        positions)."""
        state = self.state
        totals = {"mass": float(state.mass.sum()), "kinetic_energy": self.kinetic_energy()}
        if "specific_energy" in state:
            totals["internal_energy"] = float(np.dot(state.mass, state.specific_energy))
        return totals

    def kinetic_energy(self) -> float:
        """Kinetic energy [J], with the velocity synchronised with the positions."""
        return self.integrator.kinetic_energy(self.state)

    def summed(self, value):
        """The sum over the processes that hold the body of ``value``, a sum over this
        process's particles: here the value itself (one process holds the body;
        `meshfree.parallel.PartOfBody` sums it over the processes of a parallel run)."""
        return value

    def body_total(self, name: str) -> float:
        """The body's total of the specific field ``name`` (per unit mass): sum m f, e.g. the
        plastic work [J] of ``plastic_work``. A stop criterion reads totals through this and
        `totals`, so that in a parallel run (`meshfree.parallel`) it reads the whole body's."""
        return float(np.dot(self.state.mass, self.state.arrays[name]))

    def energy_account(self) -> dict[str, float]:
        """Every energy term [J]: ``kinetic`` (velocity synchronised with the positions), the
        material's terms (e.g. ``elastic``, ``plastic_work``), the formulation's (the heat of
        its stabilisation, ``hourglass_heat`` and ``viscous_heat``, or the kinetic energy
        removed by constraints, contact resets and smoothing, ``removed by ...``) and the
        boundaries' stored energy (``contact``); ``initial`` is the total at time 0, ``total``
        the sum now and ``error`` = total / initial - 1."""
        terms = self._energy_terms()
        initial = self.initial_totals.get("energy")
        total = float(sum(terms.values()))
        return {"initial": initial, **terms, "total": total, "error": total / initial - 1.0 if initial else None}

    def _energy_terms(self) -> dict[str, float]:
        state = self.state
        terms = {"kinetic": self.kinetic_energy()}
        terms.update(self.material.energy_terms(state))
        terms.update(self.workspace.energy_terms(state))
        for boundary in self.boundaries:
            for name, value in boundary.energy_terms(state).items():
                terms[name] = terms.get(name, 0.0) + value
        return terms

    def _first_problem(self, state, flat=None, spare=None):
        """The first non-finite or non-physical value, or None. With ``spare`` (a `copy` of
        the state) the state is copied into it in the same pass as the finiteness check."""
        if spare is not None and state.storage is not None and spare.storage is not None:
            finite = _copy_checking_finite(state.storage, spare.storage)
            spare.time, spare.step, spare.last_dt = state.time, state.step, state.last_dt
        else:
            finite = _all_finite(_flat_views(state) if flat is None else flat)
            if spare is not None:
                state.copy_to(spare)
        if not finite:
            found = self._non_finite(state)
            if found is not None:
                return found
        return self._non_physical(state)

    def _non_finite(self, state):
        for name in sorted(state.arrays):
            values = state.arrays[name].reshape(state.particle_count, -1)
            bad = ~np.isfinite(values).all(axis=1)
            if bad.any():
                particle = int(np.flatnonzero(bad)[0])
                return particle, name, f"{values[particle].tolist()} is not finite"
        return None

    def _non_physical(self, state):
        axis = self.geometry.radial_axis
        if axis is not None:
            particle = _first_negative(state.position[:, axis])
            if particle >= 0:
                return particle, "position", f"radius {float(state.position[particle, axis])} crossed the axis"
        found = self.workspace.problem(state)
        if found is not None:
            return found
        particle = _first_negative(state.density, strict=False)
        if particle >= 0:
            return particle, "density", f"{float(state.density[particle])} is not positive"
        return None

    def _energy_check_on(self) -> bool:
        return self.maximum_energy_gain is not None and bool(self.initial_totals.get("energy"))

    def _energy_gain(self, state):
        """(particle, "energy", cause) when the account has gained more than allowed, else None;
        the particle named is the fastest one, where a blow-up shows first."""
        error = self.energy_account()["error"]
        if error is not None and not error > self.maximum_energy_gain:
            return None
        particle = int(np.argmax(np.einsum("ij,ij->i", state.velocity, state.velocity)))
        speed = float(np.linalg.norm(state.velocity[particle]))
        return (particle, "energy", f"the energy account has gained {100 * error:.4g} % of the initial energy, beyond "
                f"the {100 * self.maximum_energy_gain:g} % allowed (maximum_energy_gain); |U| = {speed:.3g} there, "
                f"the fastest particle")

    def run(
        self,
        end_time: float,
        *,
        max_steps: int | None = None,
        progress: bool | str = True,
        callbacks: Sequence[Callable[["Simulation"], None]] = (),
        stop_when: Callable[["Simulation"], bool] | None = None,
        checkpoint_every: float | None = None,
        checkpoint_directory=None,
        checkpoint_scene: Mapping | None = None,
        keep_checkpoints: int = 3,
    ) -> ParticleState:
        """Advance to ``end_time`` (or ``max_steps`` steps, or until ``stop_when(simulation)``
        is true after a step). ``callbacks`` are called after each step with the simulation.
        ``progress`` shows a bar on stderr, with simulated time in seconds, or in the unit it
        names (``"ms"``, ``"us"``, ``"ns"``). Returns the state.

        With ``checkpoint_every`` (simulated seconds) a checkpoint is written to
        ``checkpoint_directory`` each time the time passes a multiple of it
        (`meshfree.checkpoints`), with ``checkpoint_scene`` (a JSON-able mapping of the scene's
        parameters) to check a restart against; the newest ``keep_checkpoints`` are kept.
        `restore` continues from one."""
        state, workspace = self.state, self.workspace
        next_checkpoint = first_checkpoint(state.time, end_time, checkpoint_every, checkpoint_directory,
                                           keep_checkpoints)
        workspace.begin_run(state)  # before the copies: it may change the state (positions moved by hand)
        bar = _progress_bar(progress, state.time, end_time, state.particle_count, state.step, stop_when)
        finished = stopping = False
        # Two copies: each step is copied into the spare one while it is checked, and the two
        # change roles when the step is good; the last good state is never overwritten.
        last_good, spare = state.copy(), state.copy()
        energy_checked = state.copy() if self._energy_check_on() else None  # the last state that passed the check
        fields = _flat_views(state)  # made once: the health check runs over them
        taken = 0
        # The step's loops are numba's, on every core. A BLAS call of numpy between them (a
        # dot product in a callback or an energy account) would start OpenBLAS's own threads,
        # which keep spinning on the same cores after the call and stall every parallel loop
        # that follows: seven times slower on a 36 661-particle rod. BLAS runs on one thread
        # while the simulation runs.
        blas = _thread_pools().limit(limits=1, user_api="blas")
        try:
            while state.time < end_time * (1.0 - 1e-12) and (max_steps is None or taken < max_steps):
                stable_dt = self.time_step(state, workspace.divergence, workspace.stable_length)
                if self._first_dt is None:
                    self._first_dt = stable_dt
                dt = min(stable_dt, end_time - state.time)
                try:
                    if stable_dt < self.minimum_dt_ratio * self._first_dt:
                        raise _CollapsedTimeStep(stable_dt)
                    self.integrator.step(state, workspace, dt)
                    workspace.after_step(state)
                    problem = self._first_problem(state, fields, spare)
                except IllConditionedMomentMatrix as error:
                    problem = (int(error.particles[0]), "moment matrix", str(error).splitlines()[1].strip())
                except NonFiniteField as error:
                    problem = (error.particle, "a field entering a derivative", str(error))
                except _CollapsedTimeStep as error:
                    # The particle that set the step: by the length the time step used.
                    signal = state.sound_speed + np.linalg.norm(state.velocity, axis=1)
                    length = state.smoothing_length if workspace.stable_length is None else workspace.stable_length
                    particle = int(np.argmax(signal / length))
                    problem = (particle, "time step", f"dt = {error.dt:.3g} is below {self.minimum_dt_ratio:g} of the first "
                               f"step's {self._first_dt:.3g} (c + |U| = {float(signal[particle]):.3g} there)")
                good = last_good
                if problem is None and energy_checked is not None and state.step % self.energy_check_every == 0:
                    problem = self._energy_gain(state)
                    if problem is None:
                        state.copy_to(energy_checked)
                    else:
                        good = energy_checked
                if problem is not None:
                    saved = good.save(self.failure_directory / "last_good_state.npz")
                    raise SimulationUnstable(state.step, state.time, *problem, saved, good_step=good.step)
                last_good, spare = spare, last_good
                taken += 1
                for callback in callbacks:
                    callback(self)
                if bar is not None:
                    bar.update(dt, state.step)
                stopping = stop_when is not None and stop_when(self)
                # A step shortened to land on end_time belongs to this run's end only: no
                # checkpoint there, so that every checkpoint lies on the trajectory of any
                # longer run of the same scene.
                if (next_checkpoint is not None and state.time >= next_checkpoint * (1.0 - 1e-12) and not stopping
                        and dt == stable_dt):
                    self.checkpoint(checkpoint_directory, callbacks=callbacks, stop_when=stop_when,
                                    scene=checkpoint_scene, keep=keep_checkpoints)
                    next_checkpoint = following_checkpoint(state.time, checkpoint_every)
                if stopping:
                    break
            finished = stopping or not state.time < end_time * (1.0 - 1e-12)
        finally:
            workspace.end_run(state)
            blas.restore_original_limits()
            if bar is not None:
                bar.close(finished)
        return state


    # ------------------------------------------------------------------ checkpoints
    def _memory(self, callbacks, stop_when) -> dict:
        observers = list(callbacks) + ([stop_when] if stop_when is not None else [])
        return {
            "integrator": self.integrator.memory(self.state),
            "first_dt": self._first_dt,
            "workspace": self.workspace.memory(),
            "observers": [{"type": type(observer).__qualname__,
                           "memory": observer.memory() if hasattr(observer, "memory") else None}
                          for observer in observers],
        }

    def checkpoint(self, directory, *, callbacks=(), stop_when=None, scene=None, keep: int = 3) -> Path:
        """Write a checkpoint of this simulation now (`meshfree.checkpoints`), with the memory of
        ``callbacks`` and ``stop_when`` that have one (``memory()``); returns its path."""
        from . import checkpoints

        state = self.state
        return checkpoints.write(directory, fields=state.arrays, time=state.time, step=state.step,
                                 memory=self._memory(callbacks, stop_when), scene=dict(scene or {}), keep=keep)

    def restore(self, checkpoint, *, callbacks=(), stop_when=None) -> None:
        """Continue from ``checkpoint`` (a `meshfree.checkpoints.Checkpoint`, read and verified
        by the caller): this simulation must be built from the same scene, and ``callbacks``
        and ``stop_when`` must be the same kinds, in the same order, as those of the run that
        wrote it. The run that follows is the one the original run would have taken."""
        from .checkpoints import CheckpointMismatch

        state = self.state
        if set(checkpoint.fields) != set(state.arrays):
            raise CheckpointMismatch(f"{checkpoint.path} holds the fields {sorted(checkpoint.fields)}; this scene has "
                                     f"{sorted(state.arrays)}")
        for name, values in checkpoint.fields.items():
            if values.shape != state.arrays[name].shape:
                raise CheckpointMismatch(f"{checkpoint.path}: field {name!r} has shape {values.shape}; this scene's is "
                                         f"{state.arrays[name].shape}")
        memory = checkpoint.memory
        observers = list(callbacks) + ([stop_when] if stop_when is not None else [])
        kinds = [type(observer).__qualname__ for observer in observers]
        stored = [entry["type"] for entry in memory["observers"]]
        if kinds != stored:
            raise CheckpointMismatch(f"{checkpoint.path} was written with the callbacks {stored}; this run has {kinds}")
        for name, values in checkpoint.fields.items():
            state.arrays[name][...] = values
        state.time, state.step = checkpoint.time, checkpoint.step
        self.integrator.restore_memory(state, memory["integrator"])
        self._first_dt = memory["first_dt"]
        self.workspace.restore_memory(state, memory["workspace"])
        for observer, entry in zip(observers, memory["observers"]):
            if entry["memory"] is not None:
                observer.restore_memory(entry["memory"])


@functools.cache
def first_checkpoint(time, end_time, checkpoint_every, checkpoint_directory, keep_checkpoints):
    """The time of a run's first checkpoint (None without ``checkpoint_every``), after checking
    the run's end time and checkpoint options (`Simulation.run`)."""
    if not (math.isfinite(end_time) and end_time > time):
        raise ValueError(f"end_time must be a finite time after t = {time}, got {end_time!r}")
    if checkpoint_every is None:
        return None
    if not (isinstance(checkpoint_every, (int, float)) and math.isfinite(checkpoint_every) and checkpoint_every > 0.0):
        raise ValueError(f"checkpoint_every must be a positive time in seconds, got {checkpoint_every!r}")
    if checkpoint_directory is None:
        raise ValueError("checkpoint_every needs a checkpoint_directory to write to")
    if not (isinstance(keep_checkpoints, int) and keep_checkpoints >= 1):
        raise ValueError(f"keep_checkpoints must be a positive number, got {keep_checkpoints!r}")
    return (math.floor(time / checkpoint_every) + 1) * checkpoint_every


def following_checkpoint(time, checkpoint_every):
    """The time of the checkpoint after one written at ``time``."""
    return (math.floor(time / checkpoint_every * (1.0 + 1e-12)) + 1) * checkpoint_every


def _thread_pools() -> ThreadpoolController:
    """The process's native thread pools (BLAS, OpenMP), inspected once: numpy's BLAS is
    loaded with numpy, before any simulation runs."""
    return ThreadpoolController()


def _flat_views(state):
    if state.storage is not None:
        return (state.storage,)
    return tuple(values.reshape(-1) for values in state.arrays.values())


@numba.njit(cache=True, fastmath={"reassoc"})
def _all_finite(arrays):
    # x * 0 is 0 for a finite x and NaN otherwise; reassociation lets the sum vectorise
    # without dropping NaN semantics.
    total = 0.0
    for values in arrays:
        for k in range(values.size):
            total += values[k] * 0.0
    return total == 0.0


@numba.njit(cache=True, fastmath={"reassoc"})
def _copy_checking_finite(source, target):
    """target[:] = source, and whether every value is finite (`_all_finite`), in one pass
    over the block (one thread: the pass is bound by memory; split between the threads it
    measured no faster on test 7)."""
    total = 0.0
    for k in range(source.size):
        value = source[k]
        target[k] = value
        total += value * 0.0
    return total == 0.0


@numba.njit(cache=True)
def _first_negative(values, strict=True):
    """The first index where values < 0 (``strict``) or not > 0, else -1."""
    for i in range(values.size):
        if (values[i] < 0.0) if strict else not (values[i] > 0.0):
            return i
    return -1


#: The time units a progress bar can show: name -> seconds per unit.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


class _ProgressBar:
    """Simulated time in a chosen unit, the step and the particle-step rate. Where the stop
    criterion reports how far it has come (``completed``, 0 to 1, e.g.
    `meshfree.callbacks.KineticEnergyBelow`), the bar counts to the criterion's end, not to the
    end time it may never reach; it ends at 100 % when a stop criterion ends the run. The bar
    is refreshed once a second and its text updated every 64 steps, so it costs the step
    nothing measurable."""

    def __init__(self, unit, start, end, particles, first_step, criterion=None):
        from tqdm import tqdm

        self.scale, self.unit = 1.0 / TIME_UNITS[unit], unit
        self.particles, self.first_step, self.pending, self.steps = particles, first_step, 0.0, 0
        self.time = start * self.scale
        self.criterion = criterion if getattr(criterion, "completed", None) is not None else None
        if self.criterion is not None:
            total, bar_format = 100.0, "{l_bar}{bar}| to the stop criterion{postfix} [{elapsed}<{remaining}]"
        else:
            total = (end - start) * self.scale
            bar_format = "{l_bar}{bar}| {n:.4g} of {total:.4g} " + unit + " simulated{postfix} [{elapsed}<{remaining}]"
        self.bar = tqdm(total=total, initial=0.0, file=sys.stderr, desc="meshfree", mininterval=1.0, leave=True,
                        bar_format=bar_format)

    def update(self, dt, step):
        self.pending += dt * self.scale
        self.time += dt * self.scale
        self.steps += 1
        if self.steps % 64 == 0:
            elapsed = self.bar.format_dict["elapsed"]
            rate = self.particles * (step - self.first_step) / elapsed if elapsed > 0 else 0.0
            if self.criterion is not None:
                self.bar.set_postfix_str(f"{self.time:.4g} {self.unit} simulated, step {step}, "
                                         f"{rate:.3g} particle-steps/s", refresh=False)
                self._advance(100.0 * self.criterion.completed)
            else:
                self.bar.set_postfix_str(f"step {step}, {rate:.3g} particle-steps/s", refresh=False)
                self._advance(self.bar.n + self.pending)
            self.pending = 0.0

    def _advance(self, to):
        if to > self.bar.n:
            self.bar.update(to - self.bar.n)

    def close(self, finished):
        if self.criterion is None:
            self._advance(self.bar.n + self.pending)
        if finished:  # the end time or the stop criterion: the run is complete
            self._advance(self.bar.total)
        self.bar.close()


def _progress_bar(progress, start, end, particles, first_step, criterion=None):
    if not progress:
        return None
    unit = "s" if progress is True else progress
    if unit not in TIME_UNITS:
        raise ValueError(f"progress shows simulated time in one of {sorted(TIME_UNITS)}, got {progress!r}")
    return _ProgressBar(unit, start, end, particles, first_step, criterion)
