"""The speed-accuracy trade: error against wall time over basis x resolution x smoothing ratio
(x kernel where it matters), on four problems with known answers, as a dask sweep
(`meshfree.sweep`, resumable like Table 1).

- ``derivatives``: gradient and Hessian of a smooth field on jittered 2-D clouds, maximum
  relative error (`meshfree.problems.derivatives`).
- ``elastic-bar``: a one-dimensional elastic wave against d'Alembert, relative L2 velocity
  error (`meshfree.problems.elastic_bar`).
- ``noh``: the L1 density error of the Noh problem at t = 0.6 (`meshfree.problems.noh`).
- ``taylor``: the relative error of the final length L_f and the impact-face diameter D_f of
  test 7, against the finest run of the sweep and against the experiment.

`tradeoff` writes ``tradeoff.csv`` (one row a run and error measure), ``tradeoff.png``
(error against wall time, log-log, one marker per basis, the Pareto front drawn) and
``summary.json`` (observed orders per basis, the Pareto-optimal configurations and the
cheapest configuration that reaches each error level). Every row carries the command that
reproduces it alone. docs/performance.md shows the results.

The wall time of a row is that of one run on one core (the sweep's workers are single-
threaded), so the rows of a sweep compare with each other; the problem's own command runs
on every core and is faster.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
from attrs import frozen

from ..sweep import run_sweep
from . import derivatives, elastic_bar, noh, taylor

__all__ = ["PROBLEMS", "COLUMNS", "runs_of", "rows_of", "tradeoff", "pareto_front", "observed_order"]

BASES = ("msph", "cspm", "sph")
KERNELS = ("revised_gaussian", "cubic_spline", "quintic_spline", "wendland_c4")
#: The settings the observed orders are measured at.
ORDER_SETTINGS = {"smoothing_ratio": 1.5, "kernel": "revised_gaussian"}
#: Error levels for which the cheapest configuration is named.
LEVELS = (0.1, 0.03, 0.01, 0.003, 0.001)

COLUMNS = ("problem", "basis", "kernel", "formulation", "particles", "smoothing_ratio", "wall_seconds",
           "error_name", "error", "resolution", "command")


@frozen
class _Problem:
    task: object
    resolution: str  # the run parameter that sets the spacing
    formulation: str
    errors: tuple[str, ...]


PROBLEMS = {
    "derivatives": _Problem(derivatives.case, "resolution", "none", ("gradient_error", "hessian_error")),
    "elastic-bar": _Problem(elastic_bar.case, "particles", "variational", ("velocity_l2_error",)),
    "noh": _Problem(noh.case, "particles", "total", ("l1_density",)),
    "taylor": _Problem(taylor.case, "radial_particles", "variational",
                       ("final_length_vs_finest", "face_diameter_vs_finest", "final_length_vs_experiment",
                        "face_diameter_vs_experiment")),
}

#: The finest Taylor run: every other run's "vs_finest" error is measured against it.
TAYLOR_FINEST = {"basis": "msph", "radial_particles": 40, "smoothing_ratio": 1.5, "formulation": "variational"}
TAYLOR_FINEST_QUICK = {"basis": "msph", "radial_particles": 10, "smoothing_ratio": 1.5, "formulation": "variational"}


def runs_of(problem: str, quick: bool = False) -> list[dict]:
    """The runs of a sweep: parameter dicts of the problem's task."""
    if problem not in PROBLEMS:
        raise ValueError(f"problem must be one of {sorted(PROBLEMS)}, got {problem!r}")
    if problem == "derivatives":
        if quick:
            return [{"basis": b, "kernel": "revised_gaussian", "resolution": n, "smoothing_ratio": 1.5}
                    for b in BASES for n in (10, 20, 40)]
        return [{"basis": b, "kernel": k, "resolution": n, "smoothing_ratio": x}
                for b in BASES for k in KERNELS for n in (10, 20, 40, 80) for x in (1.2, 1.5, 2.0)]
    if problem == "elastic-bar":
        if quick:
            return [{"basis": b, "particles": n, "smoothing_ratio": 1.5} for b in BASES for n in (51, 101)]
        return [{"basis": b, "particles": n, "smoothing_ratio": x}
                for b in BASES for n in (51, 101, 201, 401, 801) for x in (1.2, 1.5, 2.0)]
    if problem == "noh":
        if quick:
            return [{"basis": b, "particles": n, "smoothing_ratio": 1.5} for b in ("msph", "sph") for n in (50, 100)]
        return [{"basis": b, "particles": n, "smoothing_ratio": x}
                for b in BASES for n in (100, 200, 400, 800, 1600) for x in (1.5, 2.0)]
    if quick:
        grid = [{"basis": "msph", "radial_particles": n, "smoothing_ratio": 1.5, "formulation": "variational"}
                for n in (5, 7)] + [TAYLOR_FINEST_QUICK]
    else:
        grid = [{"basis": b, "radial_particles": n, "smoothing_ratio": x, "formulation": "variational"}
                for b in BASES for n in (10, 14, 20, 28) for x in (1.5, 2.0)]
        grid += [{"basis": "msph", "radial_particles": n, "smoothing_ratio": 1.5, "formulation": "updated"}
                 for n in (10, 14, 20)]
        grid.append(TAYLOR_FINEST)
    return [{"test": 7, **run} for run in grid]


def _command(problem: str, run: dict) -> str:
    """The command that runs this configuration alone."""
    if problem == "derivatives":
        return (f"meshfree derivatives --basis {run['basis']} --kernel {run['kernel']} --resolution {run['resolution']} "
                f"--smoothing-ratio {run['smoothing_ratio']}")
    if problem == "elastic-bar":
        return (f"meshfree elastic-bar --basis {run['basis']} --particles {run['particles']} "
                f"--smoothing-ratio {run['smoothing_ratio']}")
    if problem == "noh":
        return f"meshfree noh --basis {run['basis']} --particles {run['particles']} --smoothing-ratio {run['smoothing_ratio']}"
    return (f"meshfree taylor --test {run['test']} --basis {run['basis']} --radial-particles {run['radial_particles']} "
            f"--smoothing-ratio {run['smoothing_ratio']} --formulation {run['formulation']}")


def rows_of(problem: str, runs: list[dict], records: list[dict]) -> list[dict]:
    """The rows of ``tradeoff.csv``: one per finished run and error measure."""
    spec = PROBLEMS[problem]
    finest = None
    if problem == "taylor":
        references = [TAYLOR_FINEST, TAYLOR_FINEST_QUICK]
        for reference in references:
            for run, record in zip(runs, records):
                if record["status"] == "finished" and all(run.get(k) == v for k, v in reference.items()):
                    if finest is None or run["radial_particles"] > finest[0]["radial_particles"]:
                        finest = (run, record["result"])
    rows = []
    for run, record in zip(runs, records):
        if record["status"] != "finished":
            continue
        result = record["result"]
        errors = {}
        if problem == "taylor":
            experiment = taylor.TEST_TABLE[run["test"]]
            for quantity, key, measured in (("final_length", "final_length_mm", "final_length_exp_mm"),
                                            ("face_diameter", "impact_face_diameter_mm", "impact_face_diameter_exp_mm")):
                errors[f"{quantity}_vs_experiment"] = abs(result[key] - experiment[measured]) / experiment[measured]
                if finest is not None and run is not finest[0]:
                    errors[f"{quantity}_vs_finest"] = abs(result[key] - finest[1][key]) / finest[1][key]
        else:
            errors = {name: result[name] for name in spec.errors}
        for name in spec.errors:
            if name not in errors:
                continue
            rows.append({
                "problem": problem, "basis": run["basis"], "kernel": run.get("kernel", "revised_gaussian"),
                "formulation": run.get("formulation", spec.formulation), "particles": result["particles"],
                "smoothing_ratio": run["smoothing_ratio"], "wall_seconds": result["wall_seconds"],
                "error_name": name, "error": float(errors[name]), "resolution": run[spec.resolution],
                "command": _command(problem, run),
            })
    return rows


def pareto_front(rows: list[dict]) -> list[dict]:
    """The rows that no other row beats in both wall time and error: sorted by wall time,
    each has a smaller error than every cheaper one."""
    front, best = [], math.inf
    for row in sorted(rows, key=lambda r: (r["wall_seconds"], r["error"])):
        if row["error"] < best:
            front.append(row)
            best = row["error"]
    return front


def observed_order(rows: list[dict], problem: str) -> dict | None:
    """The least-squares slope of log(error) against log(spacing) over the rows of one basis at `ORDER_SETTINGS` and the default
    formulation; None with fewer than two resolutions."""
    spec = PROBLEMS[problem]
    chosen = [row for row in rows if row["smoothing_ratio"] == ORDER_SETTINGS["smoothing_ratio"]
              and row["kernel"] == ORDER_SETTINGS["kernel"] and row["formulation"] == spec.formulation
              and row["error"] > 0.0]
    if len({row["resolution"] for row in chosen}) < 2:
        return None
    resolution = np.array([row["resolution"] for row in chosen], dtype=float)
    # The spacing is 1/n on the derivatives' clouds, and (length)/(n - 1) on the lattices
    # that put a particle on both ends.
    spacing = 1.0 / resolution if problem == "derivatives" else 1.0 / (resolution - 1.0)
    error = np.array([row["error"] for row in chosen])
    order = np.polyfit(np.log(spacing), np.log(error), 1)[0]
    return {"order": float(order), "resolutions": sorted(int(r) for r in resolution),
            "errors": [float(e) for _, e in sorted(zip(resolution, error))]}


def _configuration(row: dict) -> dict:
    return {key: row[key] for key in ("basis", "kernel", "formulation", "particles", "smoothing_ratio", "resolution",
                                      "wall_seconds", "error", "command")}


#: The errors by which a run's own checks end it: the configuration gives no answer.
_OUTCOMES = ("SimulationUnstable", "IllConditionedMomentMatrix", "ReferenceNotAtRest")


def summarise(problem: str, rows: list[dict], failed: list[dict], unfinished: list[dict] = ()) -> dict:
    """summary.json: per error measure, the observed order of each basis, the Pareto front
    and the cheapest configuration reaching each of `LEVELS`; the runs that gave no answer
    (``unfinished``, with the check that stopped them) and those that failed otherwise."""
    summary = {"problem": problem, "runs": len({row["command"] for row in rows}) + len(failed) + len(unfinished),
               "unfinished": list(unfinished), "failed": failed, "errors": {}}
    for name in PROBLEMS[problem].errors:
        chosen = [row for row in rows if row["error_name"] == name]
        if not chosen:
            continue
        # An error against the experiment does not vanish under refinement: no order.
        orders = ({} if name.endswith("_vs_experiment") else
                  {basis: observed_order([row for row in chosen if row["basis"] == basis], problem)
                   for basis in sorted({row["basis"] for row in chosen})})
        cheapest = {}
        for level in LEVELS:
            reaching = [row for row in chosen if row["error"] <= level]
            cheapest[f"{level:g}"] = (_configuration(min(reaching, key=lambda r: r["wall_seconds"]))
                                      if reaching else None)
        best = {basis: _configuration(min((row for row in chosen if row["basis"] == basis), key=lambda r: r["error"]))
                for basis in sorted({row["basis"] for row in chosen})}
        summary["errors"][name] = {
            "observed_order": orders,
            "pareto_front": [_configuration(row) for row in pareto_front(chosen)],
            "cheapest_reaching": cheapest,
            "smallest_error_per_basis": best,
        }
    return summary


def tradeoff(problem: str, *, scheduler=None, output=None, quick=False, progress=True, sweep_options=None) -> dict:
    """Run the trade-off sweep of ``problem``; write tradeoff.csv, tradeoff.png and
    summary.json to ``output`` (default ``output/tradeoff-<problem>``). Returns the summary."""
    runs = runs_of(problem, quick)
    output = Path(output if output is not None else f"output/tradeoff-{problem}")
    records = run_sweep(PROBLEMS[problem].task, runs, output=output, scheduler=scheduler, progress=progress,
                        **(sweep_options or {}))
    rows = rows_of(problem, runs, records)
    unfinished = [{"parameters": run, "error": record.get("error", "")} for run, record in zip(runs, records)
                  if record["status"] != "finished"]
    # A refusal or an instability found by the run's own checks is a result of the sweep (the
    # configuration gives no answer); any other error is a failure of the sweep.
    failed = [entry for entry in unfinished if not entry["error"].startswith(_OUTCOMES)]
    unfinished = [entry for entry in unfinished if entry not in failed]
    output.mkdir(parents=True, exist_ok=True)
    write_csv(rows, output / "tradeoff.csv")
    summary = summarise(problem, rows, failed, unfinished)
    (output / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(problem, rows, output / "tradeoff.png")
    return summary


def write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def read_csv(path) -> list[dict]:
    """The rows of a tradeoff.csv, with numbers as numbers."""
    with Path(path).open() as handle:
        rows = list(csv.DictReader(handle))
    for row in rows:
        for key in ("particles", "resolution"):
            row[key] = int(row[key])
        for key in ("smoothing_ratio", "wall_seconds", "error"):
            row[key] = float(row[key])
    return rows


_MARKERS = {"msph": "o", "cspm": "s", "sph": "^"}
_COLOURS = {"msph": "tab:blue", "cspm": "tab:orange", "sph": "tab:green"}
_LABELS = {"gradient_error": "gradient, max relative error", "hessian_error": "Hessian, max relative error",
           "velocity_l2_error": "velocity, relative L2 error", "l1_density": "density, L1 error",
           "final_length_vs_finest": "L_f against the finest run", "face_diameter_vs_finest": "D_f against the finest run",
           "final_length_vs_experiment": "L_f against the experiment",
           "face_diameter_vs_experiment": "D_f against the experiment"}


def plot(problem: str, rows: list[dict], path: Path) -> Path:
    """Error against wall time, log-log, one panel per error measure, one marker per basis
    (filled at h = 1.5 spacings, open otherwise), the Pareto front as a line."""
    from .campaign import _pyplot

    plt = _pyplot()
    names = [name for name in PROBLEMS[problem].errors if any(row["error_name"] == name for row in rows)]
    columns = min(len(names), 2) or 1
    lines = math.ceil(len(names) / columns) or 1
    figure, axes = plt.subplots(lines, columns, figsize=(6.2 * columns, 4.6 * lines), squeeze=False)
    for axis in axes.flat[len(names):]:
        axis.set_visible(False)
    for axis, name in zip(axes.flat, names):
        chosen = [row for row in rows if row["error_name"] == name and row["error"] > 0.0]
        for basis in BASES:
            for formulation in sorted({row["formulation"] for row in chosen}):
                mine = [row for row in chosen if row["basis"] == basis and row["formulation"] == formulation]
                if not mine:
                    continue
                label = basis.upper() + ("" if formulation == PROBLEMS[problem].formulation else f" ({formulation})")
                filled = [row for row in mine if row["smoothing_ratio"] == 1.5]
                other = [row for row in mine if row["smoothing_ratio"] != 1.5]
                marker = _MARKERS.get(basis, "D") if formulation == PROBLEMS[problem].formulation else "x"
                colour = _COLOURS.get(basis, "k")
                if filled:
                    axis.loglog([r["wall_seconds"] for r in filled], [r["error"] for r in filled], marker,
                                linestyle="none", color=colour, label=f"{label}, h = 1.5 D")
                if other:
                    axis.loglog([r["wall_seconds"] for r in other], [r["error"] for r in other], marker,
                                linestyle="none", mfc="none", color=colour, label=f"{label}, other h")
        front = pareto_front(chosen)
        axis.loglog([r["wall_seconds"] for r in front], [r["error"] for r in front], "k-", lw=1.0, drawstyle="steps-post",
                    label="Pareto front")
        axis.set_xlabel("wall time of one run on one core [s]")
        axis.set_ylabel(_LABELS.get(name, name))
        axis.grid(True, which="both", alpha=0.3)
        axis.legend(fontsize=7)
    figure.suptitle(f"{problem}: error against cost")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
