"""Benchmark: test 7 at the paper's resolution (20 x 191 particles) to 100 us.

Reports the wall time and particle-steps per second; ``--parts`` adds where a step's time
goes (cProfile over 1000 steps, own time grouped by the component that owns each function;
the profiler's own overhead falls mostly on the Python glue).

    python benchmarks/taylor_speed.py [--end-time 100e-6] [--parts]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

#: Which part of the step each function belongs to, by (module suffix, function) prefix.
PARTS = (
    ("kinematics (F, L, rho, h, hourglass sums)", ("variational.py", ("_kinematics", "_deformation_gradient"))),
    ("material (EOS, trial stress, flow stress, return)", ("materials.py", None)),
    ("material (EOS, trial stress, flow stress, return)", ("eos.py", None)),
    ("dissipation and weighted stress", ("variational.py", ("_dissipation", "_weighted_stress"))),
    ("force gather", ("variational.py", ("_gather_forces",))),
    ("boundaries (axis, anvil)", ("boundaries.py", None)),
    ("kick and drift", ("integrators.py", ("_add_scaled",))),
    ("time step", ("timestepping.py", ("_smallest_crossing_time",))),
    ("health check and last good state", ("simulation.py", ("_all_finite", "_first_negative"))),
    ("health check and last good state", ("particles.py", ("copy_to",))),
)


def _part(filename, function):
    for part, (module, functions) in PARTS:
        if filename.endswith(module) and (functions is None or function in functions):
            return part
    return "Python glue between the loops"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--end-time", type=float, default=100e-6)
    parser.add_argument("--parts", action="store_true", help="where a step's time goes")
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
          f"{wall / steps * 1e3:.3f} ms/step, {n * steps / wall:.3e} particle-steps/s")
    if arguments.parts:
        profiled = taylor.build()
        profiled.run(2e-6, progress=False)
        profiler = cProfile.Profile()
        profiler.enable()
        profiled.run(1.0, max_steps=1000, progress=False)
        profiler.disable()
        totals: dict[str, float] = {}
        for (filename, _, function), (_, _, own, _, _) in pstats.Stats(profiler).stats.items():
            part = _part(filename, function)
            totals[part] = totals.get(part, 0.0) + own
        whole = sum(totals.values())
        print("\n| part of a step | time [us] | share |\n| --- | --- | --- |")
        for part, seconds in sorted(totals.items(), key=lambda item: -item[1]):
            print(f"| {part} | {seconds / 1000 * 1e6:.0f} | {100 * seconds / whole:.0f} % |")
        print(f"| whole step (under the profiler) | {whole / 1000 * 1e6:.0f} | |")


if __name__ == "__main__":
    main()
