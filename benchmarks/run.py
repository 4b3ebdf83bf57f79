"""The benchmark suite: every figure of this checkout beside the same figure of an earlier
commit, measured in the same run.

    python benchmarks/run.py [--baseline REV] [--quick] [--no-baseline] [--output DIR]

The earlier commit (default ``BASELINE``, the last one before the compiled step) is checked
out in a temporary git worktree; each case (`benchmarks/cases.py`) runs in a fresh
interpreter that imports meshfree from one checkout or the other, one at a time, so the two
never share the machine. Writes ``results.json``, ``results.md`` (the tables) and
``scaling.png`` (cost per step against particles, log-log, with the fitted slopes) to
``--output`` (default ``benchmarks/``). ``--quick`` runs a reduced set (scaling to 2e4
particles, test 7 to 10 us) in a few minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: The last commit before the compiled step (issue 10 of the project's tracker).
BASELINE = "da97b75"
#: Radial particles of the scaling study: 950 to 977 000 particles.
SCALING = (10, 14, 20, 32, 45, 64, 100, 141, 200, 320)
QUICK_SCALING = (10, 20, 45)


def _cases(quick: bool) -> list[tuple[str, tuple[str, ...]]]:
    cases = [("basis", ("1",)), ("basis", ("2",)), ("basis", ("3",)), ("neighbors", ("2",)), ("neighbors", ("3",)),
             ("noh_step", ("800",)), ("taylor_step", ("20",)), ("noh_run", ("800",)),
             ("taylor_run", ("10e-6",) if quick else ("100e-6",))]
    cases += [("taylor_step", (str(n),)) for n in (QUICK_SCALING if quick else SCALING) if n != 20]
    return cases


def _run_case(source: Path, name: str, arguments: tuple[str, ...], environment: dict | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(source), **(environment or {}))
    completed = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "cases.py"), name, *arguments],
                               env=env, capture_output=True, text=True, timeout=3600, cwd=source.parent)
    if completed.returncode != 0:
        return {"error": completed.stderr.strip().splitlines()[-1] if completed.stderr.strip() else "failed"}
    return json.loads(completed.stdout.strip().splitlines()[-1])


COMPILE_SNIPPET = """
import time
start = time.perf_counter()
from meshfree.problems import taylor
simulation = taylor.build()
simulation.run(1.0, max_steps=5, progress=False)
print(time.perf_counter() - start)
"""


def _compile_times(source: Path) -> dict:
    """Import, build test 7 and take 5 steps, with an empty numba cache and then warm."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(source), NUMBA_CACHE_DIR=cache)
        times = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", COMPILE_SNIPPET], env=env, capture_output=True, text=True,
                                 check=True, cwd=source.parent)
            times.append(float(out.stdout.strip().splitlines()[-1]))
    return {"cold_seconds": times[0], "warm_seconds": times[1]}


def _revision(path: Path) -> str:
    head = subprocess.run(["git", "-C", str(path), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    # Changes to the source only: the suite's own result files are not the code measured.
    dirty = subprocess.run(["git", "-C", str(path), "status", "--porcelain", "--untracked-files=no", "--", "src",
                            "plugins"], capture_output=True, text=True).stdout.strip()
    return head.stdout.strip() + ("+changes" if dirty else "")


def _key(name, arguments):
    return name if not arguments else f"{name}:{','.join(arguments)}"


def _ratio(new, old, figure):
    if not (isinstance(new, (int, float)) and isinstance(old, (int, float))) or not old:
        return None
    # Ratios are always "times better": old / new for times and memory, new / old for rates.
    return new / old if figure == "particle_steps_per_second" else old / new


def _scaling_fit(rows):
    n = np.array([row["particles"] for row in rows], dtype=float)
    seconds = np.array([row["step_seconds"] for row in rows], dtype=float)
    slope, intercept = np.polyfit(np.log(n), np.log(seconds), 1)
    memory = np.array([row["peak_rss_bytes"] for row in rows], dtype=float)
    bytes_per_particle = float(np.polyfit(n, memory, 1)[0]) if n.size > 1 else None
    return {"slope": float(slope), "bytes_per_particle": bytes_per_particle}


def _markdown(results) -> str:
    lines = ["# Benchmarks\n", f"This checkout `{results['current']}` against `{results['baseline']}`, "
             f"{results['machine']['processor']}, {results['machine']['threads']} threads, "
             f"measured {results['date']}. Ratios are how many times better this checkout is.\n"]
    lines.append("| case | figure | now | before | ratio |\n| --- | --- | --- | --- | --- |")
    for key, entry in results["cases"].items():
        if key.startswith("taylor_step:") and key != "taylor_step:20":
            continue
        for label, figures in entry["current"].items() if isinstance(entry["current"], dict) else []:
            before = entry.get("baseline", {}).get(label, {})
            for figure in ("build_seconds", "apply_seconds", "seconds", "step_seconds", "wall_seconds",
                           "particle_steps_per_second"):
                if figure in figures:
                    old = before.get(figure) if isinstance(before, dict) else None
                    ratio = _ratio(figures[figure], old, figure)
                    old_text = "-" if old is None else f"{old:.4g}"
                    ratio_text = "-" if ratio is None else f"{ratio:.2f}"
                    lines.append(f"| {key} {label} | {figure} | {figures[figure]:.4g} | {old_text} | {ratio_text} |")
    lines.append("\n## Scaling of the Taylor step\n")
    lines.append("| particles | s/step now | s/step before | ratio | peak RSS now [MB] | before [MB] |\n| --- | --- | --- | --- | --- | --- |")
    for now, before in zip(results["scaling"]["current"], results["scaling"].get("baseline") or [None] * 99):
        seconds, megabytes = now["step_seconds"], now["peak_rss_bytes"] / 2**20
        old = before["step_seconds"] if before else None
        old_text = "-" if old is None else f"{old:.4g}"
        ratio_text = "-" if old is None else f"{old / seconds:.2f}"
        old_memory = "-" if not before else f"{before['peak_rss_bytes'] / 2**20:.0f}"
        lines.append(f"| {now['particles']} | {seconds:.4g} | {old_text} | {ratio_text} | {megabytes:.0f} | {old_memory} |")
    for side in ("current", "baseline"):
        fit = results["scaling"].get(f"{side}_fit")
        if fit:
            lines.append(f"\n{side}: cost per step ~ particles^{fit['slope']:.3f}; "
                         f"{fit['bytes_per_particle']:.0f} bytes per particle (slope of peak RSS)")
    compile_times = results.get("compile", {})
    if compile_times:
        lines.append("\n## Compile time (import, build test 7, 5 steps)\n")
        lines.append("| | empty numba cache [s] | warm cache [s] |\n| --- | --- | --- |")
        for side, value in compile_times.items():
            lines.append(f"| {side} | {value['cold_seconds']:.2f} | {value['warm_seconds']:.2f} |")
    return "\n".join(lines) + "\n"


def _plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6, 4.5))
    for side, marker in (("current", "o"), ("baseline", "s")):
        rows = results["scaling"].get(side)
        if not rows:
            continue
        n = np.array([row["particles"] for row in rows], dtype=float)
        seconds = np.array([row["step_seconds"] for row in rows], dtype=float)
        fit = results["scaling"][f"{side}_fit"]
        label = f"{results[side]} (slope {fit['slope']:.2f})"
        axes.loglog(n, seconds, marker, label=label)
        axes.loglog(n, np.exp(np.polyval(np.polyfit(np.log(n), np.log(seconds), 1), np.log(n))), "-", lw=0.8)
    axes.set_xlabel("particles")
    axes.set_ylabel("seconds per step")
    axes.set_title("Taylor impact step (rod lattice refined)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default=BASELINE, help=f"commit to compare with (default {BASELINE})")
    parser.add_argument("--no-baseline", action="store_true", help="measure this checkout only")
    parser.add_argument("--quick", action="store_true", help="a reduced set in a few minutes")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks")
    arguments = parser.parse_args()

    import numba

    results = {"current": _revision(ROOT), "baseline": None if arguments.no_baseline else arguments.baseline,
               "date": time.strftime("%Y-%m-%d"),
               "machine": {"processor": platform.processor() or platform.machine(), "threads": numba.get_num_threads(),
                           "python": platform.python_version()},
               "cases": {}, "scaling": {}, "compile": {}}
    with tempfile.TemporaryDirectory() as scratch:
        sources = {"current": ROOT / "src"}
        if not arguments.no_baseline:
            worktree = Path(scratch) / "baseline"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(worktree), arguments.baseline],
                           check=True, capture_output=True)
            sources["baseline"] = worktree / "src"
        try:
            for name, case_arguments in _cases(arguments.quick):
                key = _key(name, case_arguments)
                entry = {}
                for side, source in sources.items():
                    print(f"{key:28s} {side:9s}", end=" ", flush=True)
                    start = time.perf_counter()
                    result = _run_case(source, name, case_arguments)
                    entry[side] = result if name in ("basis", "neighbors") else {"": result}
                    print(f"{time.perf_counter() - start:7.1f} s", result.get("error", ""), flush=True)
                results["cases"][key] = entry
            for side, source in sources.items():
                results["compile"][side] = _compile_times(source)
        finally:
            if "baseline" in sources:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(sources["baseline"].parent)],
                               capture_output=True)
    for side in sources:
        rows = [results["cases"][key][side][""] for key in results["cases"] if key.startswith("taylor_step:")]
        rows = sorted((row for row in rows if "error" not in row), key=lambda row: row["particles"])
        results["scaling"][side] = rows
        results["scaling"][f"{side}_fit"] = _scaling_fit(rows) if len(rows) > 1 else None
    arguments.output.mkdir(parents=True, exist_ok=True)
    (arguments.output / "results.json").write_text(json.dumps(results, indent=2))
    (arguments.output / "results.md").write_text(_markdown(results))
    _plot(results, arguments.output / "scaling.png")
    print((arguments.output / "results.md").read_text())


if __name__ == "__main__":
    main()
