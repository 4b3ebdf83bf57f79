"""The exact Noh solution and the measures of a run against it.

Exact solution at time t (cylindrical, gamma = 5/3; Noh 1987): behind the shock (R < t/3)
rho = 16, P = 16/3, U_R = 0, e = 1/2; ahead of it rho = 1 + t/R, P = 0, U_R = -1, e = 0.
"""

from __future__ import annotations

import math

import numpy as np

from ...accounts import accounts
from ...simulation import Simulation
from .scene import POST_SHOCK, ERROR_WINDOW

__all__ = ["exact_solution", "l1_error", "shock_radius", "profile", "analyse"]


def exact_solution(radius, time: float) -> dict[str, np.ndarray]:
    """Density, pressure, radial velocity and specific energy at ``radius`` and ``time``."""
    radius = np.asarray(radius, dtype=float)
    if time < 0.0 or np.any(radius < 0.0):
        raise ValueError(f"need time >= 0 and radius >= 0, got time={time!r}, min radius={radius.min()!r}")
    behind = radius < time / 3.0
    with np.errstate(divide="ignore"):
        ahead_density = 1.0 + time / np.where(radius > 0.0, radius, np.inf)
    return {
        "density": np.where(behind, POST_SHOCK["density"], ahead_density),
        "pressure": np.where(behind, POST_SHOCK["pressure"], 0.0),
        "radial_velocity": np.where(behind, 0.0, -1.0),
        "specific_energy": np.where(behind, POST_SHOCK["specific_energy"], 0.0),
    }


#: The scene's default viscosity (docs/noh.md: without one nothing heats the gas on the axis).
def _window_weights(radius):
    """Half the distances to the neighbouring sorted radii (Spheral's Pnorm grid weights)."""
    order = np.argsort(radius)
    sorted_radius = radius[order]
    edges = np.concatenate([[sorted_radius[0]], 0.5 * (sorted_radius[1:] + sorted_radius[:-1]), [sorted_radius[-1]]])
    weights = np.empty_like(radius)
    weights[order] = np.diff(edges)
    return weights


def l1_error(radius, computed, exact, window=ERROR_WINDOW) -> float:
    """sum w |f - f_exact| / sum w over ``window`` (Spheral's L1 norm)."""
    inside = (radius > window[0]) & (radius < window[1])
    if not inside.any():
        raise ValueError(f"no particle lies in the error window {window}")
    weights = _window_weights(radius)[inside]
    return float((weights * np.abs(computed[inside] - exact[inside])).sum() / weights.sum())


def shock_radius(radius, density) -> float:
    """Outermost crossing of density 10, the midpoint of the exact jump from 4 to 16
    (1 + t/R_s = 4 ahead of the shock at any t), interpolated between particles."""
    order = np.argsort(radius)
    r, rho = radius[order], density[order]
    above = np.flatnonzero(rho >= 10.0)
    if above.size == 0 or above[-1] == r.size - 1:
        return math.nan
    k = above[-1]
    return float(r[k] + (10.0 - rho[k]) * (r[k + 1] - r[k]) / (rho[k + 1] - rho[k]))


def profile(simulation: Simulation) -> dict[str, np.ndarray]:
    state = simulation.state
    return {
        "radius": state.position[:, 0].copy(),
        "density": state.density.copy(),
        "pressure": state.pressure.copy(),
        "radial_velocity": simulation.integrator.synchronised_velocity(state)[:, 0].copy(),
        "specific_energy": state.specific_energy.copy(),
    }


def analyse(simulation: Simulation, wall_seconds: float) -> dict:
    """The summary of a finished run: L1 errors, shock radius, plateau density, totals."""
    state = simulation.state
    computed = profile(simulation)
    exact = exact_solution(computed["radius"], state.time)
    plateau = (computed["radius"] > 0.08) & (computed["radius"] < 0.17)
    totals, initial = simulation.totals(), simulation.initial_totals
    energy_start = initial["kinetic_energy"] + initial["internal_energy"]
    energy_end = totals["kinetic_energy"] + totals["internal_energy"]
    summary = {
        "time": state.time,
        "basis": simulation.basis.name,
        "kernel": simulation.basis.kernel.name,
        "particles": state.particle_count,
        "steps": state.step,
        "wall_seconds": wall_seconds,
        "shock_radius": shock_radius(computed["radius"], computed["density"]),
        "exact_shock_radius": state.time / 3.0,
        "plateau_mean_density": float(computed["density"][plateau].mean()) if plateau.any() else math.nan,
        "mass_start": initial["mass"],
        "mass_end": totals["mass"],
        "total_energy_start": energy_start,
        "total_energy_end": energy_end,
        "total_energy_relative_change": (energy_end - energy_start) / energy_start,
        **accounts(simulation),
    }
    for name in ("density", "pressure", "radial_velocity", "specific_energy"):
        summary[f"l1_{name}"] = l1_error(computed["radius"], computed[name], exact[name])
    return summary


