"""The report of a Noh run: text, profile file and figure."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ...simulation import Simulation
from .analysis import exact_solution, profile

__all__ = ["write_outputs", "plot", "text_report"]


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


def figures_from(directory, formats=("png", "pdf")) -> list[Path]:
    """The Noh profiles of a finished run in ``directory`` (`profile.csv`, the time from
    `summary.json`) against the exact solution, in each of ``formats``, under
    ``directory/figures``."""
    directory = Path(directory)
    summary = json.loads((directory / "summary.json").read_text())
    if "time" not in summary:
        raise ValueError(f"{directory / 'summary.json'} is not the summary of a finished Noh run (no 'time')")
    with (directory / "profile.csv").open() as handle:
        rows = list(csv.reader(handle))
    computed = {name: np.array([float(row[k]) for row in rows[1:]]) for k, name in enumerate(rows[0])}
    figures = directory / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    return [plot(computed, summary["time"], figures / f"noh.{suffix}") for suffix in formats]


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


def text_report(summary: dict) -> str:
    """What `meshfree noh` prints: the run, the shock and plateau against the exact solution,
    the L1 errors, the energy and mass accounts."""
    names = ("density", "pressure", "radial_velocity", "specific_energy")
    warnings = [f"  warning: {warning}" for warning in summary.get("warnings", [])]
    return "\n".join([
        f"Noh, {summary['basis']}, {summary['particles']} particles, t = {summary['time']:.3g}, "
        f"{summary['steps']} steps, {summary['wall_seconds']:.1f} s",
        f"  shock radius {summary['shock_radius']:.4f} (exact {summary['exact_shock_radius']:.4f}); "
        f"mean density over 0.08 < R < 0.17: {summary['plateau_mean_density']:.3f} (exact 16)",
        "  L1 errors over 0.05 < R < 0.35: " + ", ".join(f"{name} {summary['l1_' + name]:.4f}" for name in names),
        f"  total energy {summary['total_energy_start']:.6f} -> {summary['total_energy_end']:.6f} "
        f"({100 * summary['total_energy_relative_change']:+.3f} %); mass {summary['mass_start']:.12f} -> "
        f"{summary['mass_end']:.12f}",
        *([f"  energy account error {100 * summary['energy_error']:+.3f} % (every term: summary.json)"]
          if "energy_error" in summary else []),
        *warnings,
    ])
