"""Benchmark: what a checkpoint costs, in time and disk, for test 7 and a 1e5-particle rod.

For each rod: the time to write one checkpoint (best of five) and to read and verify it, the
file size per particle, and for test 7 the wall time of the run to 100 us with and without a
checkpoint every 10 us.

    python benchmarks/checkpoint_cost.py [--no-run]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def _write_and_read(simulation, directory: Path) -> dict:
    from meshfree import checkpoints

    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        path = simulation.checkpoint(directory)
        best = min(best, time.perf_counter() - start)
    start = time.perf_counter()
    checkpoints.read(path)
    read = time.perf_counter() - start
    n = simulation.state.particle_count
    return {"particles": n, "write_s": best, "read_s": read, "bytes": path.stat().st_size,
            "bytes_per_particle": path.stat().st_size / n}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-run", action="store_true", help="skip the test-7 runs with and without checkpoints")
    arguments = parser.parse_args()
    from meshfree.problems import taylor

    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        print("| rod | particles | write one [ms] | read + verify [ms] | size [MB] | bytes/particle |")
        print("| --- | --- | --- | --- | --- | --- |")
        for label, radial in (("test 7", 20), ("1e5 particles", 102)):
            simulation = taylor.build(radial_particles=radial)
            simulation.run(0.05e-6, progress=False)
            cost = _write_and_read(simulation, scratch / label.replace(" ", "_"))
            print(f"| {label} | {cost['particles']} | {cost['write_s'] * 1e3:.1f} | {cost['read_s'] * 1e3:.1f} | "
                  f"{cost['bytes'] / 1e6:.2f} | {cost['bytes_per_particle']:.0f} |")
        if not arguments.no_run:
            walls = {}
            for every in (None, 10e-6):
                simulation = taylor.build()
                simulation.run(0.1e-6, progress=False)  # compile outside the timing
                start = time.perf_counter()
                simulation.run(100e-6, progress=False, checkpoint_every=every,
                               checkpoint_directory=scratch / "run" if every else None)
                walls[every] = time.perf_counter() - start
            extra = walls[10e-6] - walls[None]
            print(f"\ntest 7 to 100 us: {walls[None]:.2f} s without checkpoints, {walls[10e-6]:.2f} s with one every "
                  f"10 us (10 checkpoints): {extra:+.2f} s, {100 * extra / walls[None]:+.1f} %")


if __name__ == "__main__":
    main()
