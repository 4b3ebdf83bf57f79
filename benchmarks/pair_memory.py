"""Benchmark: the memory of the reference pairs that the busiest process of a run over P
processes holds (`meshfree.parallel`), by the arrays' sizes: its block of the pairs and its
part's rows (`meshfree.formulations.reference.BlockPairs`, `meshfree.parallel.solid`), against
the whole body's pairs and its part's rows, which every process held before the pairs were
kept in blocks. On test 7's whole rod in 3-D of the LAMMPS comparison (23 thousand particles
at 19 across, `benchmarks/lammps_smd_taylor.py`), cut at time 0 as a run cuts it. Counts, in
one process, what each process of a run would hold; it does not measure a process's memory.

    python benchmarks/pair_memory.py [--across 19] [--processes 2,4,8]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

def _megabytes(holder) -> float:
    from meshfree.formulations.reference import PAIR_ARRAYS

    return sum(getattr(holder, name).nbytes for name in PAIR_ARRAYS) / 1e6


def main() -> None:
    from lammps_smd_taylor import RADIUS

    from meshfree.formulations.reference import BlockPairs, row_blocks
    from meshfree.parallel import SingleProcess, recursive_bisection
    from meshfree.parallel.halo import PairJoins, all_halos
    from meshfree.parallel.partition import work_weights
    from meshfree.parallel.solid import PARTICLE_FIELDS, local_workspace
    from meshfree.problems.taylor.solid import scene_document
    from meshfree.scenes import build_scene

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--across", type=int, default=19)
    parser.add_argument("--processes", default="2,4,8")
    arguments = parser.parse_args()
    document = scene_document(ROOT / "examples" / "scenes" / "taylor_test7_3d.toml", particles=arguments.across,
                              end_time=1.0)
    document["body"]["lower"] = [-RADIUS, -RADIUS, 0.0]
    document["boundaries"] = [table for table in document["boundaries"] if table["kind"] == "rigid_anvil"]
    simulation = build_scene(document, name="whole rod").simulation
    whole = simulation.workspace
    fields = sum(getattr(whole, name).nbytes for name in PARTICLE_FIELDS if getattr(whole, name) is not None)
    print(f"{whole.real_count} particles: the whole body's pairs {_megabytes(whole):.0f} MB, its state "
          f"{simulation.state.storage.nbytes / 1e6:.1f} MB and per-particle workspace fields {fields / 1e6:.1f} MB "
          f"(held by every process)")
    for processes in (int(p) for p in arguments.processes.split(",")):
        owner = recursive_bisection(whole.reference_position, processes,
                                    work_weights(whole.row_bounds, whole.transpose_bounds))
        halos = all_halos(PairJoins.of(whole), owner, processes)
        held = []
        for halo, (first, stop) in zip(halos, row_blocks(whole.real_count, processes)):
            part = local_workspace(whole, halo, SingleProcess(), removed_energy={},
                                   constraint_impulse=np.zeros_like(whole.constraint_impulse))
            held.append((_megabytes(BlockPairs.of_whole(whole, first, stop)), _megabytes(part)))
        block, part = max(held, key=sum)
        print(f"P = {processes}: the busiest process holds its block {block:.0f} MB and its part {part:.0f} MB, "
              f"{block + part:.0f} MB (the whole body's and its part: {_megabytes(whole) + part:.0f} MB)")


if __name__ == "__main__":
    main()
