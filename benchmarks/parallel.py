"""Benchmark: one run over several processes (`meshfree.parallel`) against one process, on the
same scene to its stop criterion. Three ways, alternated ``--repeats`` times so that each
sees the same machine:

- one process on one thread (``NUMBA_NUM_THREADS=1``), the base of the strong scaling;
- one process on every core (numba's threads, the default);
- ``mpiexec -n R`` processes of one thread each (`DistributedRun`).

Prints and writes (``--output``, JSON) for each: the wall time of the run, the steps, the
particle-steps per second, and for the processes the time in the reference updates (made on
the whole body by every process, each building a block of the new pairs), in the halo
exchanges, in all the communicator's calls (waits included) and in its own steps' work (what
the partition weighs), the halo's particles and the numbers each process sends per step;
then the strong-scaling efficiency T(1 thread) / (R T(R processes)), and whether the final
fields are bit for bit those of one process.

    python benchmarks/parallel.py [--scene taylor_test7_3d] [--particles 10] [--ranks 2] [--repeats 2]
                                  [--no-rebalance]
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


def _build(scene_name: str, particles: int):
    from meshfree.problems.taylor.solid import scene_document
    from meshfree.scenes import build_scene

    document = scene_document(ROOT / "examples" / "scenes" / f"{scene_name}.toml", particles=particles)
    return build_scene(document, name=f"{scene_name}.toml")


def worker(scene_name: str, particles: int, mode: str, out: str, rebalance: bool = True) -> None:
    """One run (in this process, or in each of an MPI job's), its figures as a JSON line."""
    scene = _build(scene_name, particles)
    simulation, stop = scene.simulation, scene.stop_when()
    figures = {}
    if mode == "serial":
        from meshfree.formulations.variational import SolidWorkspace

        updating = SolidWorkspace.update_reference
        spent = [0.0]

        def timed(workspace, state):
            began = time.perf_counter()
            updating(workspace, state)
            spent[0] += time.perf_counter() - began

        SolidWorkspace.update_reference = timed  # the time of the updates alone, for the model
        start = time.perf_counter()
        simulation.run(scene.end_time, progress=False, stop_when=stop)
        wall = time.perf_counter() - start
        rank = 0
        figures = {"update_seconds_whole": spent[0], "updates": len(simulation.workspace.reference_updates)}
    else:
        from meshfree.parallel import DistributedRun, LoadBalance, world

        communicator = world()
        run = DistributedRun(simulation, communicator, load_balance=LoadBalance() if rebalance else None)
        start = time.perf_counter()
        run.run(scene.end_time, progress=False, stop_when=stop)
        wall = time.perf_counter() - start
        rank = communicator.rank
        figures = {"processes": communicator.size, "partitions": run.partitions,
                   "update_seconds": communicator.allgather(run.update_seconds),
                   "exchange_seconds": communicator.allgather(run.exchange_seconds),
                   "computing_seconds": communicator.allgather(run.computing_seconds),
                   "communicator_seconds": communicator.allgather(communicator.seconds),
                   "owned": communicator.allgather(run.halo.owned_count),
                   "halo": communicator.allgather(run.halo.halo_count),
                   "values_sent_per_step": communicator.allgather(run.workspace.exchange.values_per_step),
                   "gathers": run.gathers, "gather_seconds": communicator.allgather(run.gather_seconds),
                   "rebalances": run.rebalances, "rebalance_seconds": communicator.allgather(run.rebalance_seconds),
                   "balance_checks": run.balance_checks}
    if rank == 0:
        state = simulation.state
        np.savez(out, position=state.position, velocity=state.velocity, temperature=state.arrays["temperature"])
        print(json.dumps({"wall_seconds": wall, "steps": state.step, "particles": state.particle_count,
                          "particle_steps_per_second": state.particle_count * state.step / wall,
                          "stop": stop.reason if stop is not None else None, **figures}), flush=True)


def _launch(arguments, mode, threads, out):
    environment = dict(os.environ)
    command = [sys.executable, __file__, "--worker", mode, "--scene", arguments.scene, "--particles",
               str(arguments.particles), "--fields", out, *(["--no-rebalance"] if arguments.no_rebalance else [])]
    if threads is not None:
        environment["NUMBA_NUM_THREADS"] = str(threads)
    if mode == "parallel":
        command = [str(Path(sys.executable).parent / "mpiexec"), "-n", str(arguments.ranks), *command]
    done = subprocess.run(command, capture_output=True, text=True, env=environment, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="taylor_test7_3d")
    parser.add_argument("--particles", type=int, default=10)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--output", type=Path)
    parser.add_argument("--worker", choices=("serial", "parallel"))
    parser.add_argument("--fields")
    parser.add_argument("--no-rebalance", action="store_true",
                        help="cut the body at the reference updates alone (DistributedRun's load_balance=None)")
    arguments = parser.parse_args()
    if arguments.worker:
        worker(arguments.scene, arguments.particles, arguments.worker, arguments.fields,
               rebalance=not arguments.no_rebalance)
        return
    ways = {"one process, 1 thread": ("serial", 1), "one process, every core": ("serial", None),
            f"{arguments.ranks} processes, 1 thread each": ("parallel", 1)}
    results = {name: [] for name in ways}
    with tempfile.TemporaryDirectory() as scratch:
        fields = {}
        for repeat in range(arguments.repeats):
            for name, (mode, threads) in ways.items():
                out = str(Path(scratch) / f"{mode}-{threads}.npz")
                figures = _launch(arguments, mode, threads, out)
                results[name].append(figures)
                fields[name] = dict(np.load(out))
                print(f"{name}: {figures['steps']} steps, {figures['wall_seconds']:.1f} s, "
                      f"{figures['particle_steps_per_second']:.3g} particle-steps/s", flush=True)
        first = fields["one process, 1 thread"]
        same = {name: all(np.array_equal(first[key], values[key]) for key in first) for name, values in fields.items()}
    base = [r["wall_seconds"] for r in results["one process, 1 thread"]]
    parallel = [r["wall_seconds"] for r in results[f"{arguments.ranks} processes, 1 thread each"]]
    efficiency = [b / (arguments.ranks * p) for b, p in zip(base, parallel)]
    report = {"scene": arguments.scene, "particles_per_radius": arguments.particles, "ranks": arguments.ranks,
              "runs": results, "strong_scaling_efficiency": efficiency, "bitwise_equal_to_one_process": same}
    print(f"strong-scaling efficiency 1 -> {arguments.ranks} processes: "
          + ", ".join(f"{value:.3f}" for value in efficiency) + f"; bit for bit: {same}")
    if arguments.output is not None:
        arguments.output.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
