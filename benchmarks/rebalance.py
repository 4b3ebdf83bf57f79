"""Benchmark: a run over processes with and without the rebalance on the measured work
(`meshfree.parallel.LoadBalance`), on the same scene to its stop criterion, alternated
``--repeats`` times so that both see the same machine.

Prints and writes (``--output``, JSON) for each run: the wall time, each process's own work
(`DistributedRun.computing_seconds`) and its time in the communicator (waits included), the
imbalance of the work (the busiest over the mean, less one), the rebalances and the checks
that made or undid them, and whether the final fields are bit for bit those of the other way.

    python benchmarks/rebalance.py [--scene examples/scenes/gas_piston_1d.toml] [--ranks 2] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def worker(scene_path: str, rebalance: bool, out: str) -> None:
    """One run in each process of an MPI job; process 0 prints its figures as a JSON line."""
    from meshfree.parallel import DistributedRun, LoadBalance, world
    from meshfree.parallel.partition import imbalance
    from meshfree.scenes import load_scene

    scene = load_scene(Path(scene_path))
    simulation, stop = scene.simulation, scene.stop_when()
    communicator = world()
    run = DistributedRun(simulation, communicator, load_balance=LoadBalance() if rebalance else None)
    start = time.perf_counter()
    run.run(scene.end_time, progress=False, stop_when=stop)
    wall = time.perf_counter() - start
    computing = communicator.allgather(run.computing_seconds)
    waiting = communicator.allgather(communicator.seconds)
    owned = communicator.allgather(run.halo.owned_count)
    if communicator.rank == 0:
        state = simulation.state
        np.savez(out, **state.arrays)
        print(json.dumps({"wall_seconds": wall, "steps": state.step, "particles": state.particle_count,
                          "computing_seconds": computing, "imbalance": imbalance(computing),
                          "communicator_seconds": waiting, "owned": owned, "rebalances": run.rebalances,
                          "rebalance_seconds": run.rebalance_seconds,
                          "cuts": [check for check in run.balance_checks if check[2] != "kept"]}), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=ROOT / "examples" / "scenes" / "gas_piston_1d.toml")
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--output", type=Path)
    parser.add_argument("--worker", choices=("with", "without"))
    parser.add_argument("--fields")
    arguments = parser.parse_args()
    if arguments.worker:
        return worker(str(arguments.scene), arguments.worker == "with", arguments.fields)
    environment = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    runs = {"with": [], "without": []}
    with tempfile.TemporaryDirectory() as scratch:
        fields = {}
        for _ in range(arguments.repeats):
            for way in runs:
                out = str(Path(scratch) / f"{way}.npz")
                command = [str(Path(sys.executable).parent / "mpiexec"), "-n", str(arguments.ranks), sys.executable,
                           __file__, "--worker", way, "--scene", str(arguments.scene), "--fields", out]
                done = subprocess.run(command, capture_output=True, text=True, env=environment, check=True)
                figures = json.loads(done.stdout.strip().splitlines()[-1])
                runs[way].append(figures)
                fields[way] = dict(np.load(out))
                print(f"{way} the rebalance: {figures['wall_seconds']:.2f} s, own work "
                      f"{[round(value, 2) for value in figures['computing_seconds']]} s (imbalance "
                      f"{figures['imbalance']:.3f}), {figures['rebalances']} rebalances", flush=True)
        same = all(np.array_equal(values, fields["without"][name]) for name, values in fields["with"].items())
    report = {"scene": arguments.scene.name, "ranks": arguments.ranks, "runs": runs, "bitwise_equal": same}
    for way, figures in runs.items():
        print(f"{way}: mean wall {np.mean([f['wall_seconds'] for f in figures]):.2f} s, mean imbalance "
              f"{np.mean([f['imbalance'] for f in figures]):.3f}")
    print(f"final fields bit for bit the same: {same}")
    if arguments.output is not None:
        arguments.output.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
