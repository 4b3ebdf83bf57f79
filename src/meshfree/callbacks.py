"""Callbacks any scene can pass to `Simulation.run`: time histories, snapshots and stop
criteria. A callback is called with the simulation after every step; a stop criterion
returns True to end the run and says why in ``reason``. Each keeps its memory in a checkpoint
through ``memory()`` and ``restore_memory(memory)`` (`meshfree.checkpoints`); a callback of a
user's own with memory of its own does the same."""

from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

__all__ = ["History", "Snapshots", "PlasticWorkSettled", "KineticEnergyBelow", "AllOf"]


class History:
    """Records named quantities, ``probes[name](simulation) -> float``, every ``every`` steps
    (and at the start)."""

    def __init__(self, simulation, probes: Mapping[str, Callable], every: int = 10):
        if not (isinstance(every, int) and every >= 1):
            raise ValueError(f"every must be a positive number of steps, got {every!r}")
        self.probes = dict(probes)
        self.columns = tuple(self.probes)
        self.every = every
        self.rows: list[tuple[float, ...]] = []
        self(simulation, force=True)

    def observes(self, state) -> bool:
        """Whether a call after this step records a row (a parallel run gathers the body for
        those steps alone, `meshfree.parallel.DistributedRun`)."""
        return state.step % self.every == 0

    def __call__(self, simulation, force: bool = False) -> None:
        if not force and simulation.state.step % self.every:
            return
        self.rows.append(tuple(float(probe(simulation)) for probe in self.probes.values()))

    def memory(self) -> dict:
        return {"rows": np.asarray(self.rows, dtype=float).reshape(len(self.rows), len(self.columns))}

    def restore_memory(self, memory) -> None:
        self.rows = [tuple(row) for row in np.asarray(memory["rows"]).tolist()]

    def array(self) -> np.ndarray:
        return np.asarray(self.rows)

    def column(self, name) -> np.ndarray:
        return self.array()[:, self.columns.index(name)]


class Snapshots:
    """Keeps copies of ``fields`` (and the time) at the given times."""

    def __init__(self, times_s, fields=("position",)):
        self.pending = sorted(times_s)
        self.fields = tuple(fields)
        self.taken: dict[float, dict[str, np.ndarray]] = {}

    def observes(self, state) -> bool:
        """Whether a call after this step takes a snapshot (`History.observes`)."""
        return bool(self.pending) and state.time >= self.pending[0] * (1 - 1e-9)

    def __call__(self, simulation) -> None:
        state = simulation.state
        while self.pending and state.time >= self.pending[0] * (1 - 1e-9):
            shot = {"time": state.time}
            shot.update({name: state.arrays[name].copy() for name in self.fields if name in state})
            self.taken[self.pending.pop(0)] = shot

    def memory(self) -> dict:
        return {"pending": list(self.pending), "taken": [[when, shot] for when, shot in self.taken.items()]}

    def restore_memory(self, memory) -> None:
        self.pending = [float(when) for when in memory["pending"]]
        self.taken = {float(when): dict(shot) for when, shot in memory["taken"]}


class PlasticWorkSettled:
    """True once the body's plastic work has grown by less than ``tolerance`` (relative) over
    the last ``window`` seconds: the deformation has finished. It reads the plastic work
    through ``simulation.body_total`` (`meshfree.simulation.Simulation.body_total`), so that a
    parallel run gives it the whole body's (`meshfree.parallel.PartOfBody`)."""

    def __init__(self, window: float = 5e-6, tolerance: float = 1e-3):
        self.window, self.tolerance = window, tolerance
        self.times: list[float] = []
        self.work: list[float] = []
        self.reason = ""

    def __call__(self, simulation) -> bool:
        state = simulation.state
        self.times.append(state.time)
        self.work.append(simulation.body_total("plastic_work"))
        if state.time < 2.0 * self.window or self.work[-1] <= 0.0:
            return False
        earlier = int(np.searchsorted(self.times, state.time - self.window))
        growth = (self.work[-1] - self.work[earlier]) / self.work[-1]
        self.reason = f"plastic work grew by {100 * growth:.3g} % over the last {self.window * 1e6:g} us"
        return growth <= self.tolerance

    def memory(self) -> dict:
        return {"times": np.asarray(self.times, dtype=float), "work": np.asarray(self.work, dtype=float),
                "reason": self.reason}

    def restore_memory(self, memory) -> None:
        self.times = np.asarray(memory["times"]).tolist()
        self.work = np.asarray(memory["work"]).tolist()
        self.reason = memory["reason"]


class KineticEnergyBelow:
    """True once the kinetic energy is below ``fraction`` of the initial total energy.
    ``completed`` is how far the kinetic energy has come from its initial share to
    ``fraction`` (0 to 1), for a progress bar."""

    def __init__(self, fraction: float = 0.02):
        if not 0.0 < fraction < 1.0:
            raise ValueError(f"fraction must be in (0, 1), got {fraction!r}")
        self.fraction = fraction
        self.reason = ""
        self.completed = 0.0

    def __call__(self, simulation) -> bool:
        kinetic = simulation.totals()["kinetic_energy"]
        share = kinetic / simulation.initial_totals["energy"]
        self.reason = f"kinetic energy {100 * share:.3g} % of the initial energy"
        initial = simulation.initial_totals.get("kinetic_energy", 0.0) / simulation.initial_totals["energy"]
        if initial > self.fraction:
            self.completed = min(max((initial - share) / (initial - self.fraction), 0.0), 1.0)
        return share < self.fraction

    def memory(self) -> dict:
        return {"reason": self.reason}

    def restore_memory(self, memory) -> None:
        self.reason = memory["reason"]


class AllOf:
    """True when every criterion is; ``reason`` joins theirs."""

    def __init__(self, *criteria):
        self.criteria = criteria
        self.reason = ""

    def __call__(self, simulation) -> bool:
        results = [criterion(simulation) for criterion in self.criteria]  # each keeps its own memory
        self.reason = " and ".join(c.reason for c in self.criteria)
        return all(results)

    @property
    def completed(self) -> float | None:
        """The least ``completed`` of the criteria that report one (None: none does)."""
        values = [c.completed for c in self.criteria if getattr(c, "completed", None) is not None]
        return min(values) if values else None

    def memory(self) -> dict:
        return {"reason": self.reason,
                "criteria": [c.memory() if hasattr(c, "memory") else None for c in self.criteria]}

    def restore_memory(self, memory) -> None:
        self.reason = memory["reason"]
        for criterion, remembered in zip(self.criteria, memory["criteria"]):
            if remembered is not None:
                criterion.restore_memory(remembered)
