"""Noh's implosion in cylindrical coordinates (Noh 1987; Batra & Zhang 2008, section 4.1).

- `scene`: the gas, its components and `build`.
- `analysis`: the exact solution, the shock radius, the L1 errors and `analyse`.
- `report`: the text report, the profile file and the figure.
- `planar`: the planar Noh problem on the variational solid, a `LagrangianGas` body
  (`run_planar`; imported from its module, not here).
"""

from __future__ import annotations

import tempfile
import time as clock

from ...simulation import SimulationUnstable
from .analysis import analyse, exact_solution, l1_error, profile, shock_radius
from .report import figures_from, plot, text_report, write_outputs
from .scene import DEFAULT_VISCOSITY, ERROR_WINDOW, GAMMA, LAGRANGIAN, POST_SHOCK, build, preset_scene

__all__ = ["exact_solution", "build", "analyse", "shock_radius", "l1_error", "profile", "write_outputs", "plot", "figures_from",
           "text_report", "LAGRANGIAN", "GAMMA", "POST_SHOCK", "ERROR_WINDOW", "DEFAULT_VISCOSITY", "case",
           "preset_scene"]


def case(parameters: dict) -> dict:
    """One Noh run as a sweep task: ``parameters`` are keywords of `build` and ``end_time``
    (default 0.6). Returns the summary of `analyse` (JSON-serialisable). A run of 10
    particles with the same components goes first, untimed, so that the wall time is the
    run's own and not that of loading the compiled loops; it writes nothing where the run
    writes."""
    parameters = dict(parameters)
    end_time = parameters.pop("end_time", 0.6)
    # The warm-up's own fate (too few particles for the basis, say) says nothing about the
    # run; a state it leaves when it fails goes to a scratch directory, not over the user's.
    with tempfile.TemporaryDirectory() as scratch:
        try:
            build(**{**parameters, "particles": 10, "failure_directory": scratch}).run(end_time, progress=False)
        except (SimulationUnstable, ValueError):
            pass
    simulation = build(**parameters)
    start = clock.perf_counter()
    simulation.run(end_time, progress=False)
    return analyse(simulation, clock.perf_counter() - start)
