"""Benchmark: the cylindrical Noh problem, total- against updated-Lagrangian MSPH.

Both formulations run the same scene (compression viscosity, mirror particles, conservative
smoothing, `meshfree.problems.noh.build`) for the same stretch of simulated time, measured
in the same process. The total-Lagrangian form builds its basis once; the updated form
rebuilds neighbours and moment matrices every step (and needs the compression limit on dt to
survive the implosion). Reports particle-steps per second and their ratio.

    python benchmarks/noh_speed.py [--particles 800] [--end-time 0.1] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time


def _timed(lagrangian: str, particles: int, end_time: float, repeats: int) -> tuple[float, int]:
    from meshfree.problems import noh

    best, steps = float("inf"), 0
    for _ in range(repeats):
        simulation = noh.build(particles=particles, lagrangian=lagrangian,
                               compression_number=0.1 if lagrangian == "updated" else None)
        simulation.run(1e-4, progress=False)  # compile and build outside the timing
        first = simulation.state.step
        start = time.perf_counter()
        simulation.run(end_time, progress=False)
        wall = time.perf_counter() - start
        if wall < best:
            best, steps = wall, simulation.state.step - first
    return best, steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, default=800)
    parser.add_argument("--end-time", type=float, default=0.1)
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats (the best is shown)")
    arguments = parser.parse_args()

    rates = {}
    for lagrangian in ("total", "updated"):
        wall, steps = _timed(lagrangian, arguments.particles, arguments.end_time, arguments.repeats)
        rates[lagrangian] = arguments.particles * steps / wall
        print(f"{lagrangian:>7}-Lagrangian: {steps} steps to t = {arguments.end_time:g} in {wall:.2f} s, "
              f"{wall / steps * 1e3:.3f} ms/step, {rates[lagrangian]:.3e} particle-steps/s")
    print(f"total / updated: x{rates['total'] / rates['updated']:.2f} particle-steps per second")


if __name__ == "__main__":
    main()
