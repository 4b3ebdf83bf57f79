"""Measures of a Taylor run and the run itself: final length, impact-face diameter,
undeformed length, peaks, the energy account, the stop and the drift of every measure.

Particles are followed by identity: the impact face is the set of particles that started on
it, the mantle those that started on the outer surface, so the measures stay valid after the
rod has rebounded from the anvil.
"""

from __future__ import annotations

import time as clock

import numpy as np

from ...accounts import accounts
from ...callbacks import AllOf, History, KineticEnergyBelow, PlasticWorkSettled, Snapshots
from ...formulations import VariationalSolid
from ...setups import rod_lattice
from ...tangential import Coulomb
from .scene import build, house_lewis

__all__ = ["RodIdentity", "AnvilImpulse", "MeasureWindow", "undeformed_length", "undeformed_length_plastic",
           "measures", "intact", "run", "centre_lift", "tail_velocity_drop", "plastic_work_check",
           "temperature_split", "WINDOW_MEASURES",
           "reference_update_report",
           "HISTORY_COLUMNS"]

#: Radial strain of the mantle below which the rod counts as undeformed (paper, section 5).
UNDEFORMED_STRAIN = 0.002
#: The run stops when the plastic work has settled and the kinetic energy is below this
#: fraction of the initial energy.
KINETIC_FRACTION = 0.02
#: After the stop, the run goes on this long [s]; the measures are averaged over this window.
DRIFT_TIME = 5e-6
#: How many times the measures are taken over the window after the stop (besides at the stop).
WINDOW_SAMPLES = 20
#: The measures averaged over the window, each with its half range as its uncertainty.
WINDOW_MEASURES = ("final_length_mm", "impact_face_diameter_mm", "face_particle_diameter_mm", "undeformed_length_mm",
                   "undeformed_length_plastic_mm")


class RodIdentity:
    """Which particles form the impact face, the mantle, the axis and the layer above the face,
    from the initial lattice."""

    def __init__(self, initial_position, spacing_axial):
        r0, z0 = initial_position[:, 0], initial_position[:, 1]
        radius = float(r0.max())
        tolerance = 1e-6 * spacing_axial
        self.initial_position = initial_position.copy()
        self.radius = radius
        self.spacing = spacing_axial
        self.face = np.flatnonzero(z0 <= z0.min() + tolerance)
        self.mantle = np.flatnonzero(r0 >= radius - tolerance)
        axis = np.flatnonzero(r0 <= tolerance)
        self.tail = int(axis[np.argmax(z0[axis])])
        self.centre = int(axis[np.argmin(z0[axis])])
        #: Particles that started one spacing or more above the impact face.
        self.above_face = z0 >= z0.min() + spacing_axial * (1.0 - 1e-6)
        #: Particles that started in the lower half of the rod: the deformed end is theirs.
        self.impact_half = z0 <= 0.5 * (z0.min() + z0.max())


def undeformed_length(identity: RodIdentity, position) -> float:
    """Length from the free end down to where the mantle's nominal radial strain
    ``(R - R_0) / R_0`` first reaches 0.2 % (the paper's section 5), interpolated linearly
    between the two mantle particles that bracket the crossing."""
    order = _mantle_from_the_free_end(identity)
    return _length_to_crossing(position, order, np.abs(position[order, 0] / identity.radius - 1.0),
                               UNDEFORMED_STRAIN)


def _mantle_from_the_free_end(identity: RodIdentity) -> np.ndarray:
    mantle = identity.mantle
    return mantle[np.argsort(-identity.initial_position[mantle, 1])]


def _length_to_crossing(position, order, strain, threshold) -> float:
    """Length from the first particle of ``order`` (the free end) down to where ``strain``
    along it first reaches ``threshold``, interpolated linearly between the two particles
    that bracket the crossing."""
    top = position[order[0], 1]
    beyond = np.flatnonzero(strain >= threshold)
    if beyond.size == 0:
        return float(top - position[order[-1], 1])
    k = int(beyond[0])
    if k == 0:
        return 0.0
    below, above = strain[k - 1], strain[k]
    fraction = (threshold - below) / (above - below)
    z = position[order[k - 1], 1] + fraction * (position[order[k], 1] - position[order[k - 1], 1])
    return float(top - z)


def undeformed_length_plastic(identity: RodIdentity, position, plastic_strain) -> float:
    """Length from the free end down to where the mantle's effective plastic strain first
    reaches twice `UNDEFORMED_STRAIN` (the plastic radial strain of 0.2 % in a plastically
    incompressible uniaxial compression), interpolated as `undeformed_length`. Unlike the
    radial strain, it does not move with the elastic ringing of the rod after the impact."""
    order = _mantle_from_the_free_end(identity)
    return _length_to_crossing(position, order, plastic_strain[order], 2.0 * UNDEFORMED_STRAIN)


def intact(simulation) -> np.ndarray:
    """The particles that are still the rod: not detached from the basis (`SolidWorkspace`'s
    ``attached``) and, where the material fails, not failed. The fragments beside them are
    left out of the measures of the rod."""
    kept = np.array(getattr(simulation.workspace, "attached", np.ones(simulation.state.particle_count, dtype=bool)))
    if "damage" in simulation.state:
        kept &= simulation.state.damage < 1.0
    return kept


def _impact_end_radius_mm(simulation, identity, rod=None) -> float:
    """The largest radius of the deformed end [mm]: over the particles still the rod that
    started in its lower half (the mushroom, with any rim that has rolled onto the anvil);
    NaN when none is."""
    rod = intact(simulation) if rod is None else rod
    chosen = rod & identity.impact_half
    return float(simulation.state.position[chosen, 0].max() * 1e3) if chosen.any() else float("nan")


def measures(simulation, identity: RodIdentity) -> dict:
    """The end-of-run measures of the rod, in mm (and peaks above the face layer), over the
    particles that are still the rod (`intact`): the final length; the impact-face diameter,
    the largest diameter of the deformed end (`_impact_end_radius_mm`, as a caliper measures
    a recovered rod), and beside it the diameter of the particles that started on the face
    (smaller where friction holds the face and the mantle rolls over onto the anvil); the
    undeformed length by the radial strain (the paper's) and by the plastic strain."""
    state = simulation.state
    position = state.position
    above = identity.above_face
    rod = intact(simulation)
    face = identity.face[rod[identity.face]]
    end_radius = _impact_end_radius_mm(simulation, identity, rod)
    result = {
        "final_length_mm": float(np.ptp(position[rod, 1]) * 1e3),
        "impact_face_diameter_mm": 2.0 * end_radius if np.isfinite(end_radius) else None,
        "face_particle_diameter_mm": float(2e3 * position[face, 0].max()) if face.size else None,
        "undeformed_length_mm": undeformed_length(identity, position) * 1e3,
    }
    if "plastic_strain" in state:
        result["undeformed_length_plastic_mm"] = undeformed_length_plastic(identity, position,
                                                                           state.plastic_strain) * 1e3
    if "plastic_strain" in state:
        strain = state.plastic_strain
        peak = int(np.argmax(strain))
        peak_above = int(np.flatnonzero(above)[np.argmax(strain[above])])
        result.update({
            "max_effective_plastic_strain": float(strain[peak]),
            "max_effective_plastic_strain_at_mm": [float(v) for v in position[peak] * 1e3],
            "max_effective_plastic_strain_above_face": float(strain[peak_above]),
            "max_effective_plastic_strain_above_face_at_mm": [float(v) for v in position[peak_above] * 1e3],
        })
    if "temperature" in state:
        result["max_temperature_K"] = float(state.temperature.max())
        result["max_temperature_above_face_K"] = float(state.temperature[above].max())
    return result


HISTORY_COLUMNS = ("time_us", "length_mm", "impact_face_radius_mm", "tail_velocity_m_s", "impact_centre_lift_mm")


def _probes(identity):
    return {
        "time_us": lambda s: s.state.time * 1e6,
        "length_mm": lambda s: np.ptp(s.state.position[:, 1]) * 1e3,
        "impact_face_radius_mm": lambda s: _impact_end_radius_mm(s, identity),
        "tail_velocity_m_s": lambda s: s.integrator.synchronised_velocity(s.state)[identity.tail, 1],
        "impact_centre_lift_mm": lambda s: s.state.position[identity.centre, 1] * 1e3 - identity.initial_position[identity.centre, 1] * 1e3,
    }


def centre_lift(history: History) -> dict:
    """When and how high the impact-face centre first leaves the anvil (the paper's Fig. 2):
    the highest lift between the first lift-off and the first re-contact (not the rod's
    rebound at the end, which lifts the whole face)."""
    data = history.array()
    lift = data[:, 4]
    above = np.flatnonzero(lift > 1e-6)
    if above.size == 0:
        return {"impact_centre_max_lift_mm": 0.0, "impact_centre_lift_off_us": None, "impact_centre_recontact_us": None}
    first = above[0]
    after = np.flatnonzero((np.arange(lift.size) > first) & (lift <= 1e-6))
    episode = lift[first:after[0]] if after.size else lift[first:]
    return {
        "impact_centre_max_lift_mm": float(episode.max()),
        "impact_centre_lift_off_us": float(data[first, 0]),
        "impact_centre_recontact_us": float(data[after[0], 0]) if after.size else None,
    }


def tail_velocity_drop(history: History, fraction: float = 0.01) -> float | None:
    """First time the tail speed falls more than ``fraction`` below its initial value (the
    elastic wave reaching the free end, L / C_e = 6.3 us for test 7)."""
    data = history.array()
    speed = -data[:, 3]
    dropped = np.flatnonzero(speed < (1.0 - fraction) * speed[0])
    return float(data[dropped[0], 0]) if dropped.size else None


def run(*, end_time: float | None = None, maximum_time: float = 200e-6, progress: bool = True,
        history_every: int = 10, drift_time: float = DRIFT_TIME, simulation=None, checkpoint_every=None,
        checkpoint_directory=None, checkpoint_scene=None, restart=None, outputs=(), communicator=None, **scene):
    """Build (``scene`` are the keywords of `build`) and run one Taylor impact; ``simulation``
    is the scene already built from the same keywords, if the caller has it.

    ``checkpoint_every`` (simulated seconds), ``checkpoint_directory`` and ``checkpoint_scene``
    are those of `Simulation.run`; ``restart`` is a `meshfree.checkpoints.Checkpoint` of the
    same scene to continue from (with the histories and the stop criterion's memory), and the
    outputs are those of the uninterrupted run. With a ``communicator`` of several processes
    (`meshfree.parallel.world` under ``mpiexec``), each of which calls this with the same
    keywords, the run is shared among them (`meshfree.parallel.DistributedRun`); process 0
    writes the ``outputs``, and its summary is the one to report.

    Without ``end_time`` the run stops when the plastic work has settled (less than 0.1 %
    growth over 5 us) and the kinetic energy is below 2 % of the initial energy, at
    ``maximum_time`` at the latest; it then goes on for ``drift_time``, taking the measures
    `WINDOW_SAMPLES` times more: each measure of `WINDOW_MEASURES` is then their mean over the
    window, ``*_uncertainty_mm`` half their range, ``*_at_stop_mm`` the value at the stop and
    ``*_drift_mm`` the change from the stop to the window's end (`MeasureWindow`). With
    ``end_time`` it stops there, and the measures are those at that time.
    Returns (simulation, summary, history, snapshots).
    """
    if scene.get("rod") is None:
        test = scene.pop("test", None)
        scene["rod"] = house_lewis(7 if test is None else test)
    else:
        test = scene.pop("test", None)
        if test is not None:
            raise ValueError(f"give either rod= or test=, not both (got test={test!r})")
    rod = scene["rod"]
    if simulation is None:
        simulation = build(**scene)
    impulse = AnvilImpulse(simulation)
    spacing_axial = rod_lattice(rod.radius, rod.length, scene.get("radial_particles", 20))[2][1]  # the lattice's
    identity = RodIdentity(simulation.state.position, spacing_axial)
    history = History(simulation, _probes(identity), every=history_every)
    snapshots = Snapshots([15e-6, 30e-6], fields=("position", "plastic_strain", "temperature"))
    stop = None if end_time is not None else AllOf(PlasticWorkSettled(), KineticEnergyBelow(KINETIC_FRACTION))
    callbacks = [impulse, history, snapshots, *outputs]
    if restart is not None:
        simulation.restore(restart, callbacks=callbacks, stop_when=stop)
    runner, writer = simulation, True
    if communicator is not None and communicator.size > 1:
        from ...parallel import DistributedRun

        runner, writer = DistributedRun(simulation, communicator), communicator.rank == 0
        if not writer:
            callbacks = [impulse, history, snapshots]  # the outputs' files are process 0's
    if restart is None and writer:
        for output in outputs:
            output(simulation)  # the state at time 0
    first_step = simulation.state.step
    start = clock.perf_counter()
    runner.run(end_time if end_time is not None else maximum_time, progress="us" if progress is True else progress,
               callbacks=callbacks, stop_when=stop, checkpoint_every=checkpoint_every,
               checkpoint_directory=checkpoint_directory, checkpoint_scene=checkpoint_scene)
    wall = clock.perf_counter() - start
    for output in outputs if writer else ():
        if hasattr(output, "close"):
            output.close(simulation)
    history(simulation, force=True)
    state = simulation.state
    if stop is None:
        stop_reason = f"end time {end_time * 1e6:g} us reached"
    elif state.time >= maximum_time * (1 - 1e-12):
        stop_reason = f"maximum time {maximum_time * 1e6:g} us reached before the stop criterion ({stop.reason})"
    else:
        stop_reason = stop.reason
    at_stop = measures(simulation, identity)
    account = accounts(simulation)
    steps, stop_time = state.step, state.time
    summary = {
        "test": test,
        "rod": {"diameter_mm": rod.diameter * 1e3, "length_mm": rod.length * 1e3, "speed_m_s": rod.speed,
                "temperature_K": rod.temperature},
        "material": simulation.material.name,
        "basis": simulation.basis.name,
        "kernel": simulation.basis.kernel.name,
        "formulation": "variational" if isinstance(simulation.formulation, VariationalSolid) else "updated",
        "particles": state.particle_count,
        "steps": steps,
        "end_time_us": stop_time * 1e6,
        "stop_reason": stop_reason,
        "wall_seconds": wall,
        "particle_steps_per_second": state.particle_count * (steps - first_step) / wall,
        "restarted_from_step": None if restart is None else restart.step,
        "processes": 1 if communicator is None else communicator.size,
        **at_stop,
        **account,
        "anvil_friction": _anvil_friction(simulation),
    }
    if "flow_work" in state:  # at the stop, with the energy account
        summary["plastic_work_check"] = plastic_work_check(simulation)
        start = rod.temperature if rod.temperature is not None else simulation.material.room_temperature
        summary["temperature_split"] = temperature_split(simulation, identity, start)
    if drift_time > 0.0 and end_time is None:
        window = MeasureWindow(at_stop)
        for sample in range(1, WINDOW_SAMPLES + 1):
            runner.run(stop_time + drift_time * sample / WINDOW_SAMPLES, progress=False, callbacks=[impulse, history])
            window.add(measures(simulation, identity))
        summary.update(window.report())
        summary["drift_time_us"] = drift_time * 1e6
        summary["energy_error_after_drift"] = simulation.energy_account()["error"]
    summary.update(reference_update_report(simulation))
    if runner is not simulation:  # how the run was shared, to its last step (the drift's too)
        summary["parallel"] = runner.work_report()
    if "damage" in state:
        summary["failed_particles"] = int(np.count_nonzero(state.damage >= 1.0))
    summary.update(centre_lift(history))
    summary["tail_velocity_drop_us"] = tail_velocity_drop(history)
    radii = history.column("impact_face_radius_mm")
    summary["max_impact_face_radius_mm"] = float(np.nanmax(radii)) if np.isfinite(radii).any() else None
    summary["mass_kg"] = simulation.totals()["mass"]
    summary["axial_momentum"] = impulse.report(simulation)
    if 15e-6 in snapshots.taken:
        shot = snapshots.taken[15e-6]
        summary["max_temperature_15us_K"] = float(shot["temperature"].max())
        summary["max_temperature_15us_above_face_K"] = float(shot["temperature"][identity.above_face].max())
    return simulation, summary, history, snapshots


class MeasureWindow:
    """The measures of `WINDOW_MEASURES` over the window after the stop: the samples at the
    stop and after it; `report` gives their mean (the measure), half their range (its
    uncertainty: the rod still rings elastically, so a single instant is not the answer),
    the value at the stop and the change from the stop to the last sample."""

    def __init__(self, at_stop: dict):
        self.at_stop = at_stop
        self.samples = [at_stop]

    def add(self, sample: dict) -> None:
        self.samples.append(sample)

    def report(self) -> dict:
        result = {}
        for name in WINDOW_MEASURES:
            values = [sample.get(name) for sample in self.samples]
            if name not in self.at_stop or any(value is None for value in values):
                continue
            values = np.array(values, dtype=float)
            stem = name.removesuffix("_mm")
            result[name] = float(values.mean())
            result[f"{stem}_uncertainty_mm"] = float(0.5 * np.ptp(values))
            result[f"{stem}_at_stop_mm"] = float(values[0])
            result[f"{stem}_drift_mm"] = float(values[-1] - values[0])
        return result


def plastic_work_check(simulation) -> dict:
    """The plastic work two ways (`J2Plasticity.plastic_work_accounts`): the remainder the
    energy account books and the flow stress's sum sigma_Y d eps_p, in J, with their gap
    as a fraction of the initial energy. Their gap is the rectangle rule's error, of first
    order in dt, where the material's reported plastic strain and stress agree with its
    return map; it is what the closed energy account cannot see (docs/taylor.md)."""
    accounts_of = simulation.material.plastic_work_accounts(simulation.state)
    initial = simulation.initial_totals["energy"]
    return {"remainder_J": accounts_of["remainder"], "flow_stress_J": accounts_of["flow_stress"],
            "gap_J": accounts_of["gap"], "gap_fraction_of_initial": accounts_of["gap"] / initial}


def temperature_split(simulation, identity: RodIdentity, start_temperature: float) -> dict:
    """At the hottest particle above the face layer: its temperature, the temperature its
    plastic work alone would give (room temperature plus beta w_p / C) and the shares of its
    rise that came from the stabilisers' heat (hourglass and bulk viscosity) and from the
    anvil's friction. The paper's temperatures (its Fig. 8) have no stabilisers: compare them
    with ``from_plastic_work_K``."""
    state, material = simulation.state, simulation.material
    above = np.flatnonzero(identity.above_face)
    hottest = int(above[np.argmax(state.temperature[above])])
    start = float(start_temperature)
    rise = float(state.temperature[hottest]) - start
    plastic = material.taylor_quinney * float(state.plastic_work[hottest]) / material.specific_heat
    stabilisers = sum(float(state.arrays[name][hottest]) for name in ("hourglass_heat", "viscous_heat")
                      if name in state) / material.specific_heat
    friction = float(state.friction_heat[hottest]) / material.specific_heat if "friction_heat" in state else 0.0
    return {"particle": hottest, "position_mm": [float(v) for v in state.position[hottest] * 1e3],
            "temperature_K": float(state.temperature[hottest]), "from_plastic_work_K": start + plastic,
            "stabilisation_share": stabilisers / rise if rise > 0.0 else 0.0,
            "friction_share": friction / rise if rise > 0.0 else 0.0}


def reference_update_report(simulation) -> dict:
    """``reference_updates``: how many times the variational solid updated its reference,
    when [us], and the kinetic energy those updates changed (`SolidWorkspace.update_reference`),
    in J and as a fraction of the initial energy, and ``detached_particles``, those whose
    support could no longer carry a basis (`SolidWorkspace.attached`); empty for another
    formulation."""
    updates = getattr(simulation.workspace, "reference_updates", None)
    if updates is None:
        return {}
    jump = float(simulation.workspace.reference_energy_jump)
    return {"reference_updates": {"count": len(updates), "times_us": [time * 1e6 for _, time, _ in updates],
                                  "energy_jump_J": jump,
                                  "energy_jump_fraction": jump / simulation.initial_totals["energy"]},
            "detached_particles": int(np.count_nonzero(~simulation.workspace.attached))}


def _anvil_friction(simulation):
    """The anvil's coefficient of friction (0 where it is smooth), its tangential law's name
    where that is not Coulomb's, or None without an anvil that takes one."""
    for boundary in simulation.boundaries:
        if hasattr(boundary, "friction_law"):
            law = boundary.friction_law
            return 0.0 if law is None else law.coefficient if isinstance(law, Coulomb) else repr(law)
    return None


class AnvilImpulse:
    """Callback summing the impulse of the anvil along Z, step by step, as the
    central-difference kicks apply it: the axial momentum of the half-step velocities must
    change by exactly that.

    With a penalty anvil the anvil's force is its springs', as the step applied them (the
    workspace's ``boundary_force``, what `PenaltyAnvil.add_acceleration` returned), and the
    check is that the internal forces sum to zero. With an anvil in contact by mirror images
    (`RigidAnvil` with ``mirror=True``, the default) the images and the contact carry the
    reaction inside the internal force: the anvil's force is then the net axial force on the
    body, plus the impulse of the contact's velocity resets (`SolidWorkspace`'s
    ``constraint_impulse``), so the check tests the time integration of the forces only.

    It reads the body's totals alone (``reads_totals``, through `Simulation.summed`), so that
    a parallel run calls it after every step without gathering the body."""

    reads_totals = True

    def __init__(self, simulation):
        state = simulation.state
        self.initial = float(np.dot(state.mass, state.velocity[:, 1]))
        self.impulse = 0.0
        self.mirrored = getattr(simulation.workspace, "mirrored_contact", None) is not None
        self._resets = self._reset_impulse(simulation)
        self.force = self._boundary_force(simulation)
        self.dt = None

    def _reset_impulse(self, simulation):
        impulse = getattr(simulation.workspace, "constraint_impulse", None)
        return simulation.summed(float(impulse[1])) if impulse is not None else 0.0

    def _boundary_force(self, simulation):
        if self.mirrored:
            state = simulation.state
            return simulation.summed(float(np.dot(state.mass, state.acceleration[:, 1])))
        force = simulation.workspace.boundary_force
        if force is None:
            raise RuntimeError("AnvilImpulse needs the acceleration of the first step evaluated: build it after the "
                               "Simulation (whose set-up evaluates it)")
        return simulation.summed(float(force[1]))

    def __call__(self, simulation):
        dt = simulation.state.last_dt
        # This step's kick applied the force of the previous step's end.
        kick = 0.5 * dt if self.dt is None else 0.5 * (self.dt + dt)
        resets = self._reset_impulse(simulation)
        self.impulse += kick * self.force + resets - self._resets
        self._resets = resets
        self.dt = dt
        self.force = self._boundary_force(simulation)

    def memory(self) -> dict:
        return {"initial": self.initial, "impulse": self.impulse, "force": self.force, "dt": self.dt,
                "resets": self._resets}

    def restore_memory(self, memory) -> None:
        self.initial, self.impulse, self.force, self.dt = (memory["initial"], memory["impulse"], memory["force"],
                                                            memory["dt"])
        self._resets = memory.get("resets", 0.0)

    def report(self, simulation) -> dict:
        state = simulation.state
        momentum = float((state.mass * state.velocity[:, 1]).sum())
        change = momentum - self.initial
        return {"initial_kg_m_s": self.initial, "change_kg_m_s": change, "anvil_impulse_kg_m_s": self.impulse,
                "relative_mismatch": (change - self.impulse) / abs(self.initial)}
