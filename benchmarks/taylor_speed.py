"""Benchmark: test 7 at the paper's resolution (20 x 191 particles) to 100 us.

Reports the wall time, particle-steps per second and where the time goes (cProfile, the
functions with the largest own time).

    python benchmarks/taylor_speed.py [--end-time 100e-6] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--end-time", type=float, default=100e-6)
    parser.add_argument("--profile", action="store_true", help="profile a 2 us stretch and print the top entries")
    arguments = parser.parse_args()

    from meshfree.problems import taylor

    simulation = taylor.build()
    simulation.run(0.1e-6, progress=False)  # compile outside the timing
    steps0 = simulation.state.step
    start = time.perf_counter()
    simulation.run(arguments.end_time, progress=False)
    wall = time.perf_counter() - start
    steps = simulation.state.step - steps0
    n = simulation.state.particle_count
    print(f"test 7, {n} particles, {steps} steps to {simulation.state.time * 1e6:.1f} us: {wall:.1f} s, "
          f"{wall / steps * 1e3:.2f} ms/step, {n * steps / wall:.3e} particle-steps/s")
    if arguments.profile:
        profiled = taylor.build()
        profiled.run(0.1e-6, progress=False)
        profiler = cProfile.Profile()
        profiler.enable()
        profiled.run(2.1e-6, progress=False)
        profiler.disable()
        pstats.Stats(profiler).sort_stats("tottime").print_stats(12)


if __name__ == "__main__":
    main()
