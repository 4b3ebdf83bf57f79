"""Parameter sweeps on dask.distributed: many runs, one results table.

A sweep is a list of runs, each a dict of keyword parameters for a task (a top-level function
``task(parameters) -> dict`` that workers can import). `run_sweep` executes them on a dask
cluster: a `LocalCluster` on this machine by default (two single-threaded worker processes on
the 2-core machine, no set-up), or an existing cluster at ``scheduler``; the results are the
same either way. Each finished run is written at once to ``output/runs/<name>.json``, so an
interrupted sweep resumes without redoing finished runs; a run that raises is recorded with
its error and the others go on.

dask.distributed does the scheduling, worker management and fault handling that a campaign
outgrowing one machine needs; writing our own would serve users worse.

Examples
--------
>>> from meshfree.sweep import product
>>> product(test=[7, 8], a_cs=[0.2, 0.3])[:2]
[{'test': 7, 'a_cs': 0.2}, {'test': 7, 'a_cs': 0.3}]
"""

from __future__ import annotations

import itertools
import json
import sys
import traceback
from pathlib import Path
from typing import Callable, Sequence

__all__ = ["product", "run_name", "run_sweep", "load_results"]


def product(**ranges) -> list[dict]:
    """Every combination of the given parameter values, in order."""
    names = list(ranges)
    return [dict(zip(names, values)) for values in itertools.product(*(ranges[name] for name in names))]


def run_name(parameters: dict) -> str:
    """A file-safe name of one run from its parameters, e.g. ``a_cs=0.2,test=7``."""
    return ",".join(f"{key}={parameters[key]}" for key in sorted(parameters)).replace("/", "_")


def _guarded(task: Callable[[dict], dict], parameters: dict, threads: int | None = None) -> dict:
    """Run one task; a failure becomes a record instead of an exception."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        return {"status": "finished", "parameters": parameters, "result": task(dict(parameters))}
    except Exception as error:  # One failing run must not stop the sweep.
        return {
            "status": "failed",
            "parameters": parameters,
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
        }


def load_results(output) -> dict[str, dict]:
    """The records already stored under ``output/runs``, by run name."""
    records = {}
    for path in sorted(Path(output, "runs").glob("*.json")):
        records[path.stem] = json.loads(path.read_text())
    return records


def run_sweep(
    task: Callable[[dict], dict],
    runs: Sequence[dict],
    *,
    output,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
    retry_failed: bool = False,
) -> list[dict]:
    """Run ``task`` for every parameter dict in ``runs``; return the records in run order.

    Finished runs found under ``output/runs`` are not run again (nor failed ones, unless
    ``retry_failed``). ``scheduler`` is the address of an existing dask scheduler; without it a
    `LocalCluster` of ``workers`` single-threaded processes is started and closed again.
    """
    from distributed import Client, LocalCluster, as_completed

    runs = [dict(run) for run in runs]
    names = [run_name(run) for run in runs]
    if len(set(names)) != len(names):
        raise ValueError("two runs of the sweep have the same parameters")
    directory = Path(output, "runs")
    directory.mkdir(parents=True, exist_ok=True)
    stored = load_results(output)
    keep = {"finished"} if retry_failed else {"finished", "failed"}
    pending = [(name, run) for name, run in zip(names, runs) if stored.get(name, {}).get("status") not in keep]
    _report(progress, f"sweep: {len(runs)} runs, {len(runs) - len(pending)} already stored, {len(pending)} to run")
    if pending:
        cluster = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
            client = Client(cluster)
            # One numba thread per task: the local workers already share the cores.
            threads = 1
        else:
            client = Client(scheduler)
            threads = None
        try:
            futures = {
                client.submit(_guarded, task, run, threads, key=f"meshfree-{name}", pure=False): name
                for name, run in pending
            }
            done = len(runs) - len(pending)
            for future in as_completed(futures):
                name = futures[future]
                record = future.result()
                (directory / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
                stored[name] = record
                done += 1
                running = min(len(runs) - done, len(client.scheduler_info().get("workers", {})) or 1)
                _report(progress, f"  {name}: {record['status']}  (done {done}, running {running}, "
                                  f"left {len(runs) - done - running})")
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    return [stored[name] for name in names]


def _report(progress: bool, message: str) -> None:
    if progress:
        print(message, file=sys.stderr, flush=True)
