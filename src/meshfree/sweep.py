"""Parameter sweeps on dask.distributed: many runs, one results table.

A sweep is a list of runs, each a dict of keyword parameters for a task (a top-level function
``task(parameters) -> dict`` that workers can import). `run_sweep` executes them on a dask
cluster: a `LocalCluster` on this machine by default (two single-threaded worker processes on
the 2-core machine, no set-up), or an existing cluster at ``scheduler``; the results are the
same either way. Each finished run is written at once to ``output/runs/<name>.json``, so an
interrupted sweep resumes without redoing finished runs; a run that raises is recorded with
its error and the others go on.

- Records are written atomically (a temporary file, fsync'ed, renamed): a sweep killed while
  writing one leaves the earlier records whole. A record that cannot be read (damaged
  outside the sweep) is reported and its run done again.
- Each record carries the code version that made it (`meshfree.checkpoints.code_version`:
  the package version and a hash of its source). After a code change the old records are
  stale and their runs are done again, unless ``reuse_stale``.
- Failed runs are kept as they are, unless ``retry_failed``.
- With ``checkpoint_every`` a task that accepts checkpoints (``checkpoint_directory`` and
  ``checkpoint_every`` among its parameters, as `meshfree.problems.taylor.case` does) writes
  them under ``output/checkpoints/<name>``; a run interrupted with its sweep continues from
  its own newest checkpoint, and its checkpoints are removed once its record is written.

dask.distributed does the scheduling, worker management and fault handling that a campaign
outgrowing one machine needs; writing our own would serve users worse.

A sweep of any scene file is `scene_task` over `scene_runs`: the scene's path, its end time
and dotted overrides (`meshfree.scenes.apply_overrides`), one dict per run.

Examples
--------
>>> from meshfree.sweep import product
>>> product(test=[7, 8], a_cs=[0.2, 0.3])[:2]
[{'test': 7, 'a_cs': 0.2}, {'test': 7, 'a_cs': 0.3}]
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import sys
import traceback
from pathlib import Path
from typing import Callable, Sequence

from .checkpoints import code_version

__all__ = ["product", "run_name", "run_sweep", "load_results", "write_record", "scene_runs", "scene_task"]


def product(**ranges) -> list[dict]:
    """Every combination of the given parameter values, in order."""
    names = list(ranges)
    return [dict(zip(names, values)) for values in itertools.product(*(ranges[name] for name in names))]


def scene_runs(scene, *, end_time: float | None = None, **ranges) -> list[dict]:
    """The runs of a sweep of the scene file ``scene``: every combination of the dotted keys'
    values (``scene_runs("rod.toml", **{"formulation.hourglass.coefficient": [0.05, 0.1]})``),
    each a parameter dict of `scene_task`."""
    return [{"scene": str(scene), "end_time": end_time, "set": combination} for combination in product(**ranges)]


def scene_task(parameters: dict) -> dict:
    """One run of a scene sweep: the scene file ``parameters["scene"]`` with the dotted
    overrides ``parameters["set"]``, to its end time (``parameters["end_time"]`` or the
    scene's) or its stop criterion; returns the steps, the end time and the accounts."""
    from .accounts import accounts
    from .scenes import load_scene

    scene = load_scene(parameters["scene"], overrides=parameters.get("set") or {})
    end_time = parameters.get("end_time") or scene.end_time
    if end_time is None:
        raise ValueError(f"{parameters['scene']} sets no end_time; give end_time in the sweep's runs")
    simulation = scene.simulation
    simulation.run(end_time, progress=False, stop_when=scene.stop_when())
    return {"steps": int(simulation.state.step), "end_time": float(simulation.state.time), **accounts(simulation)}


def run_name(parameters: dict) -> str:
    """A file-safe name of one run from its parameters, e.g. ``a_cs=0.2,test=7`` (a nested
    mapping, such as a scene run's overrides, by its own keys and values)."""
    def shown(value):
        if isinstance(value, dict):
            return "{" + ",".join(f"{key}={shown(value[key])}" for key in sorted(value)) + "}"
        return str(value)

    return ",".join(f"{key}={shown(parameters[key])}" for key in sorted(parameters)).replace("/", "_")


def _guarded(task: Callable[[dict], dict], parameters: dict, threads: int | None = None, extra=None) -> dict:
    """Run one task; a failure becomes a record instead of an exception. ``extra`` are
    parameters that say how to run, not what (the checkpoints), kept out of the record."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    version = code_version()
    try:
        result = task({**parameters, **(extra or {})})
        return {"status": "finished", "parameters": parameters, "code_version": version, "result": result}
    except Exception as error:  # One failing run must not stop the sweep.
        return {
            "status": "failed",
            "parameters": parameters,
            "code_version": version,
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
        }


def load_results(output, report=None) -> dict[str, dict]:
    """The records already stored under ``output/runs``, by run name. A record that cannot be
    read is left out (and named through ``report(message)``)."""
    records = {}
    for path in sorted(Path(output, "runs").glob("*.json")):
        try:
            records[path.stem] = json.loads(path.read_text())
        except (OSError, ValueError) as error:
            if report is not None:
                report(f"record {path.name} cannot be read ({error}); its run is done again")
    return records


def write_record(path: Path, record: dict) -> None:
    """Write a record atomically: temporary file, flush, fsync, rename."""
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "w") as handle:
        handle.write(json.dumps(record, indent=2) + "\n")
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def run_sweep(
    task: Callable[[dict], dict],
    runs: Sequence[dict],
    *,
    output,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
    retry_failed: bool = False,
    reuse_stale: bool = False,
    checkpoint_every: float | None = None,
) -> list[dict]:
    """Run ``task`` for every parameter dict in ``runs``; return the records in run order.

    Finished runs found under ``output/runs`` by this code version are not run again (nor
    failed ones, unless ``retry_failed``; records of another code version are reused only with
    ``reuse_stale``). ``scheduler`` is the address of an existing dask scheduler; without it a
    `LocalCluster` of ``workers`` single-threaded processes is started and closed again.
    ``checkpoint_every`` (simulated seconds) is passed to tasks that take checkpoints
    (module docstring).
    """
    from distributed import Client, LocalCluster, as_completed

    runs = [dict(run) for run in runs]
    names = [run_name(run) for run in runs]
    if len(set(names)) != len(names):
        raise ValueError("two runs of the sweep have the same parameters")
    directory = Path(output, "runs")
    directory.mkdir(parents=True, exist_ok=True)
    stored = load_results(output, report=lambda message: _report(True, message))
    keep = {"finished"} if retry_failed else {"finished", "failed"}
    version = code_version()
    stale = [name for name in names if name in stored and stored[name].get("code_version") != version]
    if stale and not reuse_stale:
        _report(True, f"sweep: {len(stale)} stored records were made by another code version "
                      f"(not {version}); their runs are done again (reuse_stale keeps them)")

    def reusable(name):
        record = stored.get(name)
        return (record is not None and record.get("status") in keep
                and (reuse_stale or record.get("code_version") == version))

    pending = [(name, run) for name, run in zip(names, runs) if not reusable(name)]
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
            def extra(name):
                if checkpoint_every is None:
                    return None
                return {"checkpoint_directory": str(Path(output, "checkpoints", name)),
                        "checkpoint_every": checkpoint_every}

            futures = {
                client.submit(_guarded, task, run, threads, extra(name), key=f"meshfree-{name}", pure=False): name
                for name, run in pending
            }
            done = len(runs) - len(pending)
            for future in as_completed(futures):
                name = futures[future]
                record = future.result()
                write_record(directory / f"{name}.json", record)
                stored[name] = record
                if record["status"] == "finished":
                    shutil.rmtree(Path(output, "checkpoints", name), ignore_errors=True)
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
