"""Generic callbacks: histories, snapshots and stop criteria, on a stand-in simulation."""

from __future__ import annotations

import numpy as np
import pytest

from meshfree.callbacks import AllOf, History, KineticEnergyBelow, PlasticWorkSettled, Snapshots
from meshfree.particles import ParticleState


class _Simulation:
    def __init__(self):
        self.state = ParticleState.allocate({"position", "velocity", "mass", "plastic_work"}, particle_count=2, dim=2)
        self.state.mass[...] = 1.0
        self.initial_totals = {"energy": 100.0}

    def totals(self):
        return {"kinetic_energy": float(0.5 * (self.state.mass * (self.state.velocity**2).sum(axis=1)).sum())}

    def body_total(self, name):  # (the totals a stop criterion reads, as `Simulation` gives them)
        return float(np.dot(self.state.mass, self.state.arrays[name]))

    def advance(self, dt, work_rate, speed):
        self.state.time += dt
        self.state.step += 1
        self.state.plastic_work[...] += work_rate * dt
        self.state.velocity[:, 0] = speed


def test_history_records_every_few_steps_and_snapshots_at_their_times():
    simulation = _Simulation()
    history = History(simulation, {"time": lambda s: s.state.time, "x": lambda s: s.state.position[0, 0]}, every=2)
    shots = Snapshots([0.25, 0.5], fields=("position",))
    for _ in range(6):
        simulation.advance(0.1, 0.0, 0.0)
        simulation.state.position[0, 0] += 1.0
        history(simulation)
        shots(simulation)
    np.testing.assert_allclose(history.column("time"), [0.0, 0.2, 0.4, 0.6])
    np.testing.assert_allclose(history.column("x"), [0.0, 2.0, 4.0, 6.0])
    assert sorted(shots.taken) == [0.25, 0.5]
    assert shots.taken[0.25]["time"] == pytest.approx(0.3) and shots.taken[0.25]["position"][0, 0] == 3.0
    with pytest.raises(ValueError, match="every must be a positive number of steps, got 0"):
        History(simulation, {}, every=0)


def test_stop_needs_settled_work_and_low_kinetic_energy():
    simulation = _Simulation()
    stop = AllOf(PlasticWorkSettled(window=1.0, tolerance=1e-3), KineticEnergyBelow(0.02))
    fired = None
    for step in range(60):
        rate = 10.0 if step < 20 else 0.0  # deformation ends at t = 2
        speed = 10.0 if step < 40 else 1.0  # the kinetic energy falls below 2 % at t = 4
        simulation.advance(0.1, rate, speed)
        if stop(simulation):
            fired = simulation.state.time
            break
    assert fired == pytest.approx(4.1)
    assert "plastic work grew by 0 %" in stop.reason and "kinetic energy 1 % of the initial energy" in stop.reason
    with pytest.raises(ValueError, match="fraction must be in"):
        KineticEnergyBelow(1.5)
