"""One run of a variational solid over several processes (`meshfree.parallel`).

Every process builds the whole scene (the same `Simulation`, from the same scene file) and
holds the whole body's state, which is made exact (gathered, `DistributedRun.gather`) at the
reference updates, at the steps an observer reads it, at checkpoints and at the end: between
two updates each process steps its own part (`meshfree.parallel.partition`: a recursive
coordinate bisection of the reference positions) with a halo of its neighbours' particles
two layers deep (`meshfree.parallel.halo`), exchanged after every kick. The reference pairs
are held in blocks of the particle order, one a process (`DistributedRun.pairs`,
`meshfree.formulations.reference.BlockPairs`: the rows and transposed rows of its block), and
a part's rows are sent to it by the blocks that hold them (`meshfree.parallel.solid`); the
whole body's pair arrays are not held during a run, and are joined from the blocks at its
end. At an update the parts are gathered into the whole body's state, every process takes
the new reference arrays, each building the pairs of its block
(`meshfree.formulations.reference.reference_pairs`'s ``communicator``), and the body is cut
again, each particle weighed by its pairs in the new reference (its work a step,
`meshfree.parallel.partition.work_weights`) times its cost per pair; each process then takes
the force on the new basis on its own particles. Between updates, where the processes'
measured work drifts apart past a threshold, the costs are measured again and the body is
cut again the same way (`meshfree.parallel.partition.LoadBalance`). The step's sums are those
of one process, in the same order: a run on any number of processes gives one process's
answers bit for bit (the energy account's sums over the particles alone are added in another
order, to round-off).

What this leaves for later, measured in docs/parallel.md: the whole body's state is held on
every process (and its pairs, when the simulation is built and at the end of a run), and the
update's work on each particle's arrays (its new reference, the cut) is made on every process.
"""

from __future__ import annotations

import math
import os
import sys
import time as clock

import numba
import numpy as np

from ..basis import NonFiniteField
from ..boundaries import acts_on_parts
from ..formulations.reference import PAIR_ARRAYS, BlockPairs, row_block
from ..formulations.variational import SolidWorkspace
from ..integrators import CentralDifference, kinetic_energy
from ..simulation import (ConfigurationError, SimulationUnstable, _copy_checking_finite, _first_negative,
                          _progress_bar, _thread_pools, first_checkpoint, following_checkpoint)
from .communicator import Communicator, world
from .halo import HaloExchange, build_halo
from .partition import LoadBalance, imbalance, measured_costs, recursive_bisection, work_weights
from .solid import PARTICLE_FIELDS, local_state, local_workspace

__all__ = ["DistributedRun", "admission_problems"]


def admission_problems(simulation) -> list[str]:
    """What keeps ``simulation`` from running over several processes (empty: nothing)."""
    problems = []
    if not isinstance(simulation.workspace, SolidWorkspace):
        problems.append(f"the formulation {simulation.formulation.name} keeps no reference pairs to cut into parts; "
                        f"a parallel run takes the variational solid (variational_solid)")
        return problems
    if not isinstance(simulation.integrator, CentralDifference):
        problems.append(f"the integrator {simulation.integrator.name} is not the central-difference method, after "
                        f"whose kick the halo is exchanged")
    for index, boundary in enumerate(simulation.boundaries):
        if not acts_on_parts(boundary):
            problems.append(f"boundary {index} ({type(boundary).__name__}) does not declare particle_local (that it "
                            f"acts on each particle by its own fields alone) nor give its own on_part, so it cannot "
                            f"act on a part of the body")
    if simulation.workspace.positions_moved_by_boundaries:
        problems.append("a boundary moves positions, so F is summed over positions every step, which the halo's "
                        "outer layer (without rows) cannot do")
    return problems


def _share_cores(communicator) -> None:
    """The processes on one machine share its cores: each runs its loops on its share of
    them, unless NUMBA_NUM_THREADS says otherwise (two processes of two threads each on two
    cores ran a step 100 times slower, each thread spinning in wait for the other's core)."""
    if communicator.machine_size > 1 and "NUMBA_NUM_THREADS" not in os.environ:
        numba.set_num_threads(max(1, numba.config.NUMBA_NUM_THREADS // communicator.machine_size))


class DistributedRun:
    """Run ``simulation`` (built the same on every process) over the processes of
    ``communicator`` (default `world`): module docstring. ``partitions`` counts the cuts made
    (the first, one per reference update and one per rebalance). ``load_balance`` says when the
    body is cut again between updates, on the processes' measured work (`LoadBalance`; None:
    only at the updates)."""

    def __init__(self, simulation, communicator: Communicator | None = None, *,
                 load_balance: LoadBalance | None = LoadBalance()):
        problems = admission_problems(simulation)
        if problems:
            raise ConfigurationError("this simulation cannot run over several processes:\n  - "
                                     + "\n  - ".join(problems))
        if load_balance is not None and not isinstance(load_balance, LoadBalance):
            raise TypeError(f"load_balance must be a meshfree.parallel.LoadBalance or None, got {load_balance!r}")
        self.simulation = simulation
        self.communicator = world() if communicator is None else communicator
        self.load_balance = load_balance
        _share_cores(self.communicator)
        self.partitions = 0
        #: The cuts made between updates on the measured work (`LoadBalance`), and each check of
        #: the work: (step, `imbalance` of the processes' own work since the last cut, what it
        #: did: "kept" the parts, "cut" them again, or "undone" the last cut, `_balance`).
        self.rebalances, self.balance_checks = 0, []
        #: Each particle's cost per pair (`meshfree.parallel.partition.measured_costs`): ones
        #: until a rebalance; the same on every process.
        self.particle_costs = np.ones(simulation.workspace.real_count)
        # The last rebalance until the next check judges it (the imbalance that made it, the
        # costs before it), and whether rebalances are still made (`_balance`).
        self._trial, self._balancing = None, True
        #: Wall time [s] of the run in the whole body's reference updates (gather, update, cut).
        self.update_seconds = 0.0
        #: The gathers of the whole body made (updates, observers, checkpoints, the end) and
        #: their wall time [s].
        self.gathers, self.gather_seconds = 0, 0.0
        #: Wall time [s] of this process's steps without its time in the communicator: its own
        #: work, which the parts' weights balance (`_cut`).
        self.computing_seconds = 0.0
        #: Wall time [s] of the run in its rebalances (gather and cut).
        self.rebalance_seconds = 0.0
        #: This process's block of the reference pairs (`BlockPairs`): the parts' rows are cut
        #: from the blocks; during a run the whole body's pair arrays are not held (`run`).
        self.pairs = BlockPairs.of_whole(simulation.workspace, *row_block(simulation.workspace.real_count,
                                                                            self.communicator))
        self._cut()

    # ------------------------------------------------------------------ parts
    def _cut(self) -> None:
        """The parts of the whole body as it is now (at time 0, or just after an update), each
        particle weighed by its pairs (`work_weights`), so that the parts' steps take as long:
        the work of a step changes where the pairs change, at the updates, where the body is
        cut again; and between them where the measured work drifts apart (`_balance`), on
        each particle's measured cost per pair."""
        exchanged = self.exchange_seconds if self.partitions else 0.0  # (the run's, across its cuts)
        whole, communicator = self.simulation.workspace, self.communicator
        weights = work_weights(whole.row_bounds, whole.transpose_bounds) * self.particle_costs
        owner = recursive_bisection(whole.reference_position, communicator.size, weights)
        self._owner, self._weights = owner, weights
        self._computing_at_cut, self._step_at_cut = self.computing_seconds, self.simulation.state.step
        self.halo = build_halo(self.pairs, owner, communicator)
        self.state = local_state(self.simulation.state, self.halo)
        first = communicator.rank == 0  # the accounts so far are the whole's: one process carries them
        self.workspace = local_workspace(
            whole, self.halo, communicator,
            removed_energy=whole.removed_energy if first else {},
            constraint_impulse=whole.constraint_impulse if first else np.zeros_like(whole.constraint_impulse),
            pairs=self.pairs)
        if whole.boundary_force is not None:  # (a sum over the particles, as the accounts: process 0 holds it)
            force = whole.boundary_force
            self.workspace.boundary_force = force.copy() if first else np.zeros_like(force)
        self.workspace.exchange = HaloExchange(self.halo, self.state)
        self.workspace.exchange.seconds = exchanged
        self.partitions += 1

    def gather(self, workspace: bool = True) -> None:
        """Make the whole simulation's state exact: every process's own particles into the
        whole body on every process (one gather of packed rows), with their workspace fields
        and the accounts summed, or (``workspace=False``, for an observer) the state's fields
        alone."""
        began = clock.perf_counter()
        communicator, part, state = self.communicator, self.workspace, self.state
        count = self.halo.owned_count
        whole_state, whole = self.simulation.state, self.simulation.workspace
        names = [name for name in PARTICLE_FIELDS if getattr(part, name) is not None] if workspace else []
        columns = [self.halo.particles[:count, None].astype(np.float64)]
        columns += [values[:count].reshape(count, -1) for values in state.arrays.values()]
        columns += [np.asarray(getattr(part, name)[:count], dtype=np.float64).reshape(count, -1) for name in names]
        rows = communicator.gather_rows(np.concatenate(columns, axis=1))
        particles = rows[:, 0].astype(np.int64)
        column = 1
        targets = [(values, np.float64) for values in whole_state.arrays.values()]
        targets += [(getattr(whole, name), getattr(whole, name).dtype) for name in names]
        for target, dtype in targets:
            width = int(np.prod(target.shape[1:]))
            block = rows[:, column:column + width].reshape((-1, *target.shape[1:]))
            target[particles] = block if dtype == np.float64 else block.astype(dtype)
            column += width
        whole_state.time, whole_state.step, whole_state.last_dt = state.time, state.step, state.last_dt
        self.gathers += 1
        if not workspace:
            self.gather_seconds += clock.perf_counter() - began
            return
        removed = {}
        for removed_energy in communicator.allgather(part.removed_energy):
            for name, value in removed_energy.items():
                removed[name] = removed.get(name, 0.0) + value
        impulse = communicator.total(part.constraint_impulse)
        if communicator.any(part.boundary_force is not None):
            whole.boundary_force = communicator.total(
                part.boundary_force if part.boundary_force is not None else np.zeros(state.dim))
        whole.removed_energy, whole.constraint_impulse[...] = removed, impulse
        whole.contact_pending_since, whole.step_dt = part.contact_pending_since, part.step_dt
        whole.folded_count = int(communicator.total(float(part.folded_count)))
        whole.least_stretch = communicator.least(part.least_stretch)
        whole.position_between_runs[...] = whole_state.position
        # The accounts now live in the whole; the parts carry them again from here, process 0
        # the sums so far and the others none.
        part.removed_energy = {} if communicator.rank else dict(removed)
        part.constraint_impulse[...] = 0.0 if communicator.rank else impulse
        self.gather_seconds += clock.perf_counter() - began

    def _update_reference(self) -> None:
        """`SolidWorkspace.update_reference` over the processes: every process takes the whole
        body's new reference, each building one block of the new pairs
        (`meshfree.formulations.reference.reference_pairs`, ``pairs``), the body is cut again,
        and each process takes the force on the new basis on its own particles; the whole
        body's state is then gathered again, for the update's energy jump (the change of the
        kinetic energy, summed over the whole body in its order, as one process does)."""
        start = clock.perf_counter()
        self.gather()
        whole, state = self.simulation.workspace, self.simulation.state
        whole.update_communicator = self.communicator
        try:
            whole.take_reference(state)
        finally:
            whole.update_communicator = None
        if whole.pair_block is None:  # (one process: the whole body's pairs)
            whole.pair_block = BlockPairs.of_whole(whole, 0, whole.real_count)
            self._drop_whole_pairs()
        self.pairs, whole.pair_block = whole.pair_block, None
        self._trial = None  # (the new pairs change the work: the last rebalance is not judged)
        half_step = 0.5 * whole.step_dt
        before = kinetic_energy(state, half_step)
        self._cut()
        self.workspace.restart_on_reference(self.state)
        self.gather(workspace=False)
        whole.record_update(state, kinetic_energy(state, half_step) - before)
        self.update_seconds += clock.perf_counter() - start

    def _drop_whole_pairs(self) -> None:
        """The whole body's pair arrays are not held during a run: the blocks hold them."""
        for name in PAIR_ARRAYS:
            setattr(self.simulation.workspace, name, None)

    def _join_pairs(self) -> None:
        """The whole body's pair arrays from the blocks (collective), at the end of a run."""
        for name, value in self.pairs.joined(self.communicator).items():
            setattr(self.simulation.workspace, name, value)

    def _balance_due(self) -> bool:
        """Whether this step checks the work (the same on every process)."""
        balance, step = self.load_balance, self.state.step
        return (balance is not None and self.communicator.size > 1 and (self._balancing or self._trial is not None)
                and step % balance.every == 0 and step - self._step_at_cut >= balance.every)

    def _balance(self) -> bool:
        """Compare the processes' own work since the last cut and do what `LoadBalance.decide`
        says: cut the body again on the particles' costs measured again, or undo the last such
        cut (its costs restored, the body cut again, no rebalance after). Whether it cut."""
        start = clock.perf_counter()
        seconds = self.communicator.allgather(self.computing_seconds - self._computing_at_cut)
        measured = imbalance(seconds)
        trial, self._trial = self._trial, None
        action = self.load_balance.decide(measured, None if trial is None else trial[0], self._balancing)
        if action == "undone":
            self.particle_costs, self._balancing = trial[1], False
        elif action == "cut":
            self._trial = (measured, self.particle_costs)
            self.particle_costs = measured_costs(self.particle_costs, self._weights, self._owner, seconds)
        self.balance_checks.append((int(self.state.step), measured, action))
        if action == "kept":
            return False
        self.gather()
        self._cut()
        self.rebalances += 1
        self.rebalance_seconds += clock.perf_counter() - start
        return True

    def work_report(self) -> dict:
        """How the run was shared (collective: every process calls it, and gets the same):
        the cuts made (``partitions``, of which ``rebalances`` on the measured work), each
        process's own work [s] (`computing_seconds`, rank order), its `imbalance`, and each
        process's time in the communicator [s], waits included."""
        work = self.communicator.allgather(self.computing_seconds)
        return {"partitions": self.partitions, "rebalances": self.rebalances, "own_work_seconds": work,
                "imbalance": imbalance(work), "communicator_seconds": self.communicator.allgather(
                    self.communicator.seconds)}

    @property
    def exchange_seconds(self) -> float:
        """Wall time [s] of the run in halo exchanges (packing, sending, waiting, unpacking)."""
        return self.workspace.exchange.seconds

    # ------------------------------------------------------------------ the run
    def energy_account(self) -> dict[str, float]:
        """`Simulation.energy_account` of the whole body, its terms summed over the processes."""
        simulation, state, part = self.simulation, self.state, self.workspace
        view, _ = part.boundary_view(state)
        terms = {"kinetic": simulation.integrator.kinetic_energy(view)}
        terms.update(simulation.material.energy_terms(view))
        terms.update(part.energy_terms(state))
        for boundary in part.boundaries:  # (as they act on this process's part, `Boundary.on_part`)
            for name, value in boundary.energy_terms(view).items():
                terms[name] = terms.get(name, 0.0) + value
        total_terms: dict[str, float] = {}
        for rank_terms in self.communicator.allgather(terms):
            for name, value in rank_terms.items():
                total_terms[name] = total_terms.get(name, 0.0) + value
        initial = simulation.initial_totals.get("energy")
        total = float(sum(total_terms.values()))
        return {"initial": initial, **total_terms, "total": total, "error": total / initial - 1.0 if initial else None}

    def _problem(self, spare):
        """(particle of the whole body, field, detail) of this process's first non-finite or
        non-physical own particle, or None; the state is copied into ``spare`` in the same pass
        as its finiteness is checked (as `Simulation.run` does). A value that is not finite in
        the halo alone is not a problem: the halo's outer layer has no rows, and its values are
        its owner's after the next kick."""
        state, part = self.state, self.workspace
        view, _ = part.boundary_view(state)
        found = None
        if not _copy_checking_finite(state.storage, spare.storage):
            found = self.simulation._non_finite(view)
        spare.time, spare.step, spare.last_dt = state.time, state.step, state.last_dt
        axis = self.simulation.geometry.radial_axis
        if found is None and axis is not None:
            particle = _first_negative(view.position[:, axis])
            if particle >= 0:
                found = particle, "position", f"radius {float(view.position[particle, axis])} crossed the axis"
        if found is None:
            found = part.problem(state)
        if found is None:
            particle = _first_negative(view.density, strict=False)
            if particle >= 0:
                found = particle, "density", f"{float(view.density[particle])} is not positive"
        if found is None:
            return None
        particle, name, detail = found
        return int(self.halo.particles[particle]), name, detail

    def run(self, end_time: float, *, max_steps: int | None = None, progress: bool | str = True,
            callbacks=(), stop_when=None, checkpoint_every: float | None = None, checkpoint_directory=None,
            checkpoint_scene=None, keep_checkpoints: int = 3):
        """`Simulation.run` over the processes: advance to ``end_time`` (or ``max_steps``
        steps, or until ``stop_when`` is true after a step), then `gather`; returns the whole
        simulation's state.

        ``stop_when`` is given a `PartOfBody` (the whole body's totals, this process's
        particles), on every process, and so is each callback that declares ``reads_totals``
        (it reads the body through `Simulation.summed`, ``totals`` and ``body_total`` alone,
        e.g. `meshfree.problems.taylor.analysis.AnvilImpulse`). The other ``callbacks`` (each
        process's own: give a callback that writes files to process 0 alone) are given the
        whole simulation, gathered: after the steps a callback says it observes
        (``observes(state)``, e.g. `meshfree.callbacks.History`'s every n-th step: such a
        callback reads the state's fields, and the workspace's as of the last reference
        update), and after every step, with the workspace's fields too, for a callback that
        does not say. Checkpoints are written by process 0, of the whole body, with its
        callbacks' memory (`Simulation.checkpoint`): a restart on any number of processes
        restores them into the whole simulation and cuts it again. A run that goes unstable
        stops on every process with `SimulationUnstable`, naming the step, the time and the
        particle (its index in the whole body); the whole body's last good state is written by
        process 0."""
        simulation, communicator = self.simulation, self.communicator
        next_checkpoint = first_checkpoint(self.state.time, end_time, checkpoint_every, checkpoint_directory,
                                           keep_checkpoints)
        writer = communicator.rank == 0
        # A callback that reads the body's totals alone is given them after every step; the
        # others the whole body, gathered for the steps they observe.
        given = list(callbacks)  # (in their order, for a checkpoint's memory)
        totals_readers = [callback for callback in given if getattr(callback, "reads_totals", False)]
        callbacks = [callback for callback in given if not getattr(callback, "reads_totals", False)]
        observed = communicator.any(callbacks)
        body = PartOfBody(self)
        bar = _progress_bar(progress if writer else False, self.state.time, end_time, simulation.state.particle_count,
                            self.state.step, stop_when)
        last_good, spare = self.state.copy(), self.state.copy()
        energy_check = simulation._energy_check_on()
        energy_checked = None
        taken, finished, stopping = 0, False, False
        # BLAS on one thread while the run runs, as in `Simulation.run`: a dot product of more
        # than 10 000 numbers (a stop criterion's total of a part, every step) starts OpenBLAS's
        # threads, which spin on the cores after it and stall the compiled loops of this process
        # and of the others on the machine (the rod-on-rod scene on 2 processes took 188 and
        # 196 s so, 78 s with this limit).
        blas = _thread_pools().limit(limits=1, user_api="blas")
        self._drop_whole_pairs()
        try:
            while self.state.time < end_time * (1.0 - 1e-12) and (max_steps is None or taken < max_steps):
                state, part = self.state, self.workspace
                count = self.halo.owned_count
                began, waited = clock.perf_counter(), communicator.seconds
                view, _ = part.boundary_view(state)
                stable_dt = communicator.least(simulation.time_step(view, part.divergence[:count],
                                                                    part.stable_length[:count]))
                if simulation._first_dt is None:
                    simulation._first_dt = stable_dt
                dt = min(stable_dt, end_time - state.time)
                problem, good = None, last_good
                if stable_dt < simulation.minimum_dt_ratio * simulation._first_dt:
                    # The particle that set the step, by the length the time step used.
                    signal = view.sound_speed + np.linalg.norm(view.velocity, axis=1)
                    particle = int(np.argmax(signal / part.stable_length[:count]))
                    problem = (int(self.halo.particles[particle]), "time step",
                               f"dt = {stable_dt:.3g} is below {simulation.minimum_dt_ratio:g} of the first step's "
                               f"{simulation._first_dt:.3g} (c + |U| = {float(signal[particle]):.3g} there)")
                else:
                    try:
                        simulation.integrator.step(state, part, dt)
                        part.after_step(state)
                        problem = self._problem(spare)
                    except NonFiniteField as error:
                        problem = (int(self.halo.particles[error.particle]), "a field entering a derivative",
                                   str(error))
                self.computing_seconds += clock.perf_counter() - began - (communicator.seconds - waited)
                failed = communicator.any(problem is not None)
                if not failed and energy_check and state.step % simulation.energy_check_every == 0:
                    problem = self._energy_gain()
                    failed = problem is not None  # the same on every process (the account is summed)
                    if failed:
                        good = energy_checked if energy_checked is not None else last_good
                    else:
                        energy_checked = energy_checked or state.copy()
                        state.copy_to(energy_checked)
                if failed:
                    self._stop(problem, good)
                last_good, spare = spare, last_good
                if part.update_requested:
                    self._update_reference()
                    last_good, spare, energy_checked = self.state.copy(), self.state.copy(), None
                elif self._balance_due() and self._balance():
                    last_good, spare, energy_checked = self.state.copy(), self.state.copy(), None
                taken += 1
                if taken == 1:
                    # The work is compared from the end of a run's first step: that step may load
                    # or compile loops, on one process and not another.
                    self._computing_at_cut = self.computing_seconds
                for callback in totals_readers:
                    callback(body)
                if observed and communicator.any(any(_observes(callback, self.state) for callback in callbacks)):
                    self.gather(workspace=_need_workspace_fields(callbacks))
                    for callback in callbacks:
                        callback(simulation)
                if bar is not None:
                    bar.update(dt, self.state.step)
                stopping = stop_when is not None and stop_when(body)
                if (next_checkpoint is not None and self.state.time >= next_checkpoint * (1.0 - 1e-12)
                        and not stopping and dt == stable_dt):
                    self.gather()
                    if writer:
                        simulation.checkpoint(checkpoint_directory, callbacks=given, stop_when=stop_when,
                                              scene=checkpoint_scene, keep=keep_checkpoints)
                    next_checkpoint = following_checkpoint(self.state.time, checkpoint_every)
                if stopping:
                    break
            finished = stopping or not self.state.time < end_time * (1.0 - 1e-12)
        except SimulationUnstable:
            raise
        except BaseException as error:
            if communicator.size > 1:
                # The others would wait for this process at their next exchange: end them all.
                print(f"meshfree: process {communicator.rank} of {communicator.size} failed at step "
                      f"{self.state.step} (t = {self.state.time:.6g} s): {type(error).__name__}: {error}; ending the "
                      f"run on every process", file=sys.stderr, flush=True)
                communicator.abort(1)
            else:
                self._join_pairs()  # (one process: the whole body's pairs given back, as after a run)
            raise
        finally:
            blas.restore_original_limits()
            if bar is not None:
                bar.close(finished)
        self.gather()
        self._join_pairs()
        return simulation.state

    def _energy_gain(self):
        """`Simulation._energy_gain` of the whole body: (particle, "energy", cause), the
        fastest particle named, or None."""
        simulation = self.simulation
        error = self.energy_account()["error"]
        if error is not None and not error > simulation.maximum_energy_gain:
            return None
        view, _ = self.workspace.boundary_view(self.state)
        speeds = np.einsum("ij,ij->i", view.velocity, view.velocity)
        local = int(np.argmax(speeds))
        fastest = max(self.communicator.allgather((float(speeds[local]), int(self.halo.particles[local]))))
        return (fastest[1], "energy", f"the energy account has gained {100 * error:.4g} % of the initial energy, "
                f"beyond the {100 * simulation.maximum_energy_gain:g} % allowed (maximum_energy_gain); |U| = "
                f"{math.sqrt(fastest[0]):.3g} there, the fastest particle")

    def _stop(self, problem, last_good):
        """Every process stops: the first problem found (by rank), the whole's last good state
        on disk (written by process 0)."""
        reports = self.communicator.allgather(problem)
        rank, found = next((rank, found) for rank, found in enumerate(reports) if found is not None)
        step, time = self.state.step, self.state.time
        last_good.copy_to(self.state)
        self.gather()
        self._join_pairs()
        saved = self.simulation.failure_directory / "last_good_state.npz"
        if self.communicator.rank == 0:
            self.simulation.state.save(saved)
        particle, name, detail = found
        raise SimulationUnstable(step, time, particle, name, f"{detail} (on process {rank})", saved,
                                 good_step=last_good.step)


def _need_workspace_fields(callbacks) -> bool:
    """Whether the whole body's workspace fields must be gathered for ``callbacks``: not where
    each says which steps it observes (``observes``: it reads the state's fields, and the
    workspace's as of the last reference update, where the reference and the attached particles
    change), else yes."""
    return not all(getattr(callback, "observes", None) is not None for callback in callbacks)


def _observes(callback, state) -> bool:
    """Whether ``callback`` reads the body after this step: what its ``observes(state)``
    says, and always for a callback that does not say."""
    observes = getattr(callback, "observes", None)
    return True if observes is None else bool(observes(state))


class PartOfBody:
    """What a stop criterion of a parallel run is given in place of the simulation: this
    process's own particles as ``state``, and the whole body's totals (`Simulation.totals`,
    `Simulation.body_total`, `Simulation.energy_account`), summed over the processes in rank
    order, so that every process reads the same totals and takes the same decision."""

    def __init__(self, run: DistributedRun):
        self._run = run

    @property
    def state(self):
        return self._run.workspace.boundary_view(self._run.state)[0]

    @property
    def initial_totals(self) -> dict:
        return self._run.simulation.initial_totals

    @property
    def workspace(self):
        """This process's part of the workspace (its accounts are its own particles')."""
        return self._run.workspace

    @property
    def boundaries(self):
        return self._run.simulation.boundaries

    def summed(self, value):
        """The sum over the processes of ``value`` (a number or an array), in rank order."""
        return self._run.communicator.total(value)


    def kinetic_energy(self) -> float:
        return self.summed(self._run.simulation.integrator.kinetic_energy(self.state))

    def body_total(self, name: str) -> float:
        state = self.state
        return self.summed(np.dot(state.mass, state.arrays[name]))

    def totals(self) -> dict[str, float]:
        state = self.state
        totals = {"mass": self.summed(state.mass.sum()), "kinetic_energy": self.kinetic_energy()}
        if "specific_energy" in state:
            totals["internal_energy"] = self.body_total("specific_energy")
        return totals

    def energy_account(self) -> dict[str, float]:
        return self._run.energy_account()
