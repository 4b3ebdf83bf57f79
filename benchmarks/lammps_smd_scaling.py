"""Benchmark: strong scaling from 1 to 2 processes of LAMMPS SMD and of meshfree, side by side
on the same rod: test 7's whole rod in 3-D on a smooth anvil, the lattice and the two codes'
settings of `benchmarks/lammps_smd_taylor.py` (23 thousand particles at 19 across). Each
code runs a fixed number of steps from the impact (its own steps: LAMMPS's are about half as
long), on one process and then on ``mpiexec -n 2``, every process on one thread; prints and
writes (``--output``, JSON) the wall time per step and the efficiency T_1 / (2 T_2).

LAMMPS runs in a Python that has it and MPI (``--lammps-python``, e.g. a venv with ``pip install
lammps mpich``; its ``lib`` directory is put on ``LD_LIBRARY_PATH`` for libmpi).

    python benchmarks/lammps_smd_scaling.py --lammps-python /path/to/venv/bin/python
                                            [--steps 400] [--across 19] [--output benchmarks/lammps_smd_scaling.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


def lammps_worker(across: int, steps: int) -> None:
    from lammps import lammps
    from mpi4py import MPI

    from lammps_smd_taylor import RADIUS, lammps_input

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none"])
    lmp.commands_string(lammps_input(2.0 * RADIUS / (across - 1)))
    lmp.command("run 0")
    MPI.COMM_WORLD.Barrier()
    start = time.perf_counter()
    lmp.command(f"run {steps} pre no post no")
    MPI.COMM_WORLD.Barrier()
    wall = time.perf_counter() - start
    if MPI.COMM_WORLD.Get_rank() == 0:
        print(json.dumps({"wall_seconds": wall, "steps": steps, "atoms": int(lmp.get_natoms())}), flush=True)


def meshfree_worker(across: int, steps: int) -> None:
    from lammps_smd_taylor import RADIUS

    from meshfree.parallel import DistributedRun, world
    from meshfree.problems.taylor.solid import scene_document
    from meshfree.scenes import build_scene

    document = scene_document(ROOT / "examples" / "scenes" / "taylor_test7_3d.toml", particles=across, end_time=1.0)
    document["body"]["lower"] = [-RADIUS, -RADIUS, 0.0]
    document["boundaries"] = [table for table in document["boundaries"] if table["kind"] == "rigid_anvil"]
    document["boundaries"][0]["friction"] = 0.0
    simulation = build_scene(document, name="whole rod").simulation
    communicator = world()
    run = DistributedRun(simulation, communicator)
    start = time.perf_counter()
    run.run(1.0, max_steps=steps, progress=False)
    wall = time.perf_counter() - start
    if communicator.rank == 0:
        print(json.dumps({"wall_seconds": wall, "steps": steps, "particles": simulation.state.particle_count,
                          "reference_updates": run.partitions - 1, "update_seconds": run.update_seconds,
                          "exchange_seconds": run.exchange_seconds}), flush=True)


def _launch(python, code, processes, arguments, environment):
    command = [python, __file__, "--worker", code, "--across", str(arguments.across), "--steps", str(arguments.steps)]
    if processes > 1:
        command = [str(Path(python).parent / "mpiexec"), "-n", str(processes), *command]
    done = subprocess.run(command, capture_output=True, text=True, env=environment, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lammps-python", required=False)
    parser.add_argument("--across", type=int, default=19)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--output", type=Path)
    parser.add_argument("--worker", choices=("lammps", "meshfree"))
    arguments = parser.parse_args()
    if arguments.worker == "lammps":
        return lammps_worker(arguments.across, arguments.steps)
    if arguments.worker == "meshfree":
        return meshfree_worker(arguments.across, arguments.steps)
    environment = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    codes = {"meshfree": sys.executable}
    if arguments.lammps_python:
        lammps_environment = dict(environment)
        lib = str(Path(arguments.lammps_python).parents[1] / "lib")
        lammps_environment["LD_LIBRARY_PATH"] = lib + os.pathsep + os.environ.get("LD_LIBRARY_PATH", "")
        codes["LAMMPS SMD"] = arguments.lammps_python
    report = {"across": arguments.across, "steps": arguments.steps}
    for name, python in codes.items():
        runs = {}
        for processes in (1, 2):
            env = lammps_environment if name == "LAMMPS SMD" else environment
            runs[processes] = _launch(python, "lammps" if name == "LAMMPS SMD" else "meshfree", processes, arguments,
                                      env)
            print(f"{name} on {processes}: {runs[processes]}", flush=True)
        efficiency = runs[1]["wall_seconds"] / (2 * runs[2]["wall_seconds"])
        report[name] = {"one_process": runs[1], "two_processes": runs[2], "efficiency": efficiency,
                        "seconds_per_step_one": runs[1]["wall_seconds"] / arguments.steps}
        print(f"{name}: efficiency 1 -> 2 processes {efficiency:.3f}", flush=True)
    if arguments.output is not None:
        arguments.output.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
