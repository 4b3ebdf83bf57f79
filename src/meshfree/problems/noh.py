"""Noh's implosion in cylindrical coordinates (Noh 1987; Batra & Zhang 2008, section 4.1).

An ideal gas (gamma = 5/3) at rest density 1, zero energy and pressure, moves toward the
axis at unit speed. A shock leaves the axis at speed 1/3.

Exact solution at time t (cylindrical, gamma = 5/3; ``spec/problems.md`` section 1):
behind the shock (R < t/3) rho = 16, P = 16/3, U_R = 0, e = 1/2; ahead of it
rho = 1 + t/R, P = 0, U_R = -1, e = 0.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from .. import basis as basis_module
from ..balance import BalanceLaws
from ..boundaries import SymmetryAxis
from ..dissipation import ArtificialHeatConduction, ArtificialViscosity, CompressionViscosity
from ..eos import IdealGasEOS
from ..geometry import CylindricalRadial
from ..kernels import RevisedGaussian
from ..materials import IdealGas
from ..simulation import Simulation
from ..smoothers import ConservativeSmoothing
from ..timestepping import CourantTimeStep

__all__ = ["exact_solution", "build", "analyse", "shock_radius", "l1_error", "BASES"]

GAMMA = 5.0 / 3.0
POST_SHOCK = {"density": 16.0, "pressure": 16.0 / 3.0, "radial_velocity": 0.0, "specific_energy": 0.5}
BASES = {"msph": basis_module.MSPH, "cspm": basis_module.CSPM, "sph": basis_module.SPH}
#: The error window of the Spheral Noh test at t = 0.6, which excludes the wall-heated core.
ERROR_WINDOW = (0.05, 0.35)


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
DEFAULT_VISCOSITY = CompressionViscosity(alpha=1.0, beta=2.0)


def build(
    *,
    particles: int = 800,
    basis: str = "msph",
    a_cs: float = 0.3,
    kernel=None,
    smoothing_ratio: float = 1.5,
    lagrangian: str = "total",
    artificial_viscosity: ArtificialViscosity | None = DEFAULT_VISCOSITY,
    mirror: bool = True,
    heat_conduction: ArtificialHeatConduction | None = None,
    courant_number: float = 0.2,
    compression_number: float | None = None,
    failure_directory=".",
) -> Simulation:
    """The Noh scene of the paper (section 4.1): ``particles`` uniformly spaced on
    0 <= R <= 1 (one on the axis), ring masses of the tributary annuli (exact total mass pi),
    revised Gauss kernel, h = 1.5 spacings, the chosen basis, conservative smoothing with
    coefficient ``a_cs`` that deposits the kinetic energy it removes as heat, C_cfl =
    ``courant_number`` (0.2, eq. 3.22).

    Defaults that the paper does not state (docs/noh.md says why each is needed):
    ``lagrangian="total"`` (the basis on the initial positions, density from the motion),
    mirror particles at the axis, and ``CompressionViscosity(alpha=1, beta=2)``; pass
    ``artificial_viscosity=None`` for the paper's printed configuration, in which nothing
    heats the cold gas on the axis. In the total-Lagrangian form the smoothing acts on the
    velocity only, since the density follows from the positions; in the updated form it acts
    on density and velocity, as in eq. 3.23. ``heat_conduction`` (off by default, as in the
    paper) is the remedy for wall heating the paper names.
    """
    if particles < 10:
        raise ValueError(f"particles must be at least 10, got {particles!r}")
    if basis not in BASES:
        raise ValueError(f"basis must be one of {sorted(BASES)}, got {basis!r}")
    if lagrangian not in ("total", "updated"):
        raise ValueError(f"lagrangian must be 'total' or 'updated', got {lagrangian!r}")
    kernel = kernel if kernel is not None else RevisedGaussian()
    geometry = CylindricalRadial()
    radius = np.linspace(0.0, 1.0, particles)
    spacing = radius[1] - radius[0]
    points = radius[:, None]
    volumes = geometry.lattice_volumes(points, spacing, [0.0], [1.0])
    velocity = np.where(radius > 0.0, -1.0, 0.0)[:, None]
    return Simulation(
        initial={
            "position": points,
            "velocity": velocity,
            "mass": 1.0 * volumes,
            "density": np.ones(particles),
            "specific_energy": np.zeros(particles),
            "smoothing_length": smoothing_ratio * spacing,
        },
        geometry=geometry,
        basis=BASES[basis](kernel=kernel),
        material=IdealGas(eos=IdealGasEOS(gamma=GAMMA)),
        balance=BalanceLaws(artificial_viscosity=artificial_viscosity, heat_conduction=heat_conduction, lagrangian=lagrangian),
        boundaries=[SymmetryAxis(mirror=mirror)],
        smoother=ConservativeSmoothing(
            coefficient=a_cs, conserve_energy=True,
            fields=("velocity",) if lagrangian == "total" else ("density", "velocity"),
        ),
        time_step=CourantTimeStep(number=courant_number, compression_number=compression_number),
        failure_directory=failure_directory,
    )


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
    }
    for name in ("density", "pressure", "radial_velocity", "specific_energy"):
        summary[f"l1_{name}"] = l1_error(computed["radius"], computed[name], exact[name])
    return summary


def write_outputs(simulation: Simulation, summary: dict, output: Path) -> list[Path]:
    """summary.json, profile.csv and noh.png (the paper's Fig. 1: computed against exact)."""
    output.mkdir(parents=True, exist_ok=True)
    summary_path = output / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    computed = profile(simulation)
    names = ["radius", "density", "pressure", "radial_velocity", "specific_energy"]
    profile_path = output / "profile.csv"
    with profile_path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        order = np.argsort(computed["radius"])
        for i in order:
            writer.writerow([f"{computed[name][i]:.10g}" for name in names])
    return [summary_path, profile_path, plot(computed, simulation.state.time, output / "noh.png")]


def plot(computed, time, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fine = np.linspace(1e-4, 1.0, 2000)
    exact = exact_solution(fine, time)
    figure, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    labels = {"density": "density", "pressure": "pressure", "radial_velocity": "radial velocity", "specific_energy": "specific energy"}
    for axis, name in zip(axes.ravel(), labels):
        axis.plot(fine, exact[name], "k-", lw=1.2, label="exact")
        axis.plot(computed["radius"], computed[name], "o", ms=2.5, mfc="none", color="tab:blue", label="computed")
        axis.set_ylabel(labels[name])
        axis.grid(alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("R")
    axes[0, 0].legend()
    for axis in axes[1]:
        axis.set_xlim(0.0, min(1.0, 1.25 * float(np.max(computed["radius"]))))
    figure.suptitle(f"Cylindrical Noh problem at t = {time:.3g}")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
