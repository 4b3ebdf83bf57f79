"""Noh's implosion in cylindrical coordinates (Noh 1987; Batra & Zhang 2008, section 4.1).

- `scene`: the gas, its components and `build`.
- `analysis`: the exact solution, the shock radius, the L1 errors and `analyse`.
- `report`: the text report, the profile file and the figure.
"""

from __future__ import annotations

from .analysis import analyse, exact_solution, l1_error, profile, shock_radius
from .report import figures_from, plot, text_report, write_outputs
from .scene import DEFAULT_VISCOSITY, ERROR_WINDOW, GAMMA, LAGRANGIAN, POST_SHOCK, build

__all__ = ["exact_solution", "build", "analyse", "shock_radius", "l1_error", "profile", "write_outputs", "plot", "figures_from",
           "text_report", "LAGRANGIAN", "GAMMA", "POST_SHOCK", "ERROR_WINDOW", "DEFAULT_VISCOSITY"]
