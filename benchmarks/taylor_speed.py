"""Benchmark: test 7 at the paper's resolution (20 x 191 particles) to 100 us.

Reports the wall time and particle-steps per second; ``--parts`` adds where a step's time
goes: a second run in which every compiled loop of the step is timed around its call
(the timers cost about 1 us a call, which is counted in the Python glue), grouped by the
part of the step it does. ``--radial-particles`` refines or coarsens the rod; on a rod of
3 radial particles (63 particles) a step costs what it costs whatever the particle count:
the Python between the loops, numba's dispatch and the start of each parallel loop.

    python benchmarks/taylor_speed.py [--end-time 100e-6] [--parts] [--radial-particles 20]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict


def _solid_loops():
    """The variational solid's loops as test 7 runs them: the template specialised for
    axisymmetric geometry (`meshfree.formulations.variational.solid_loops`)."""
    from meshfree.formulations.variational import solid_loops

    return solid_loops(2, axisymmetric=True)


#: The compiled loops of a step: (module, or a function that returns the module, function or
#: Class.method, the part of the step it does).
LOOPS = (
    (_solid_loops, "kinematics", "kinematics: Fdot, F, L, rho, h, div U, hourglass sums"),
    (_solid_loops, "gather_forces", "force gather over the transposed pairs"),
    # The material's loop is specialised per combination of components (meshfree.specialise),
    # so the method that calls it is timed.
    ("meshfree.materials", "J2Plasticity.update_strength",
     "material: EOS, trial stress, flow stress, return, plastic work"),
    ("meshfree.simulation", "_copy_checking_finite", "health check while copying the state to the spare buffer"),
    (_solid_loops, "weighted_stress", "weighted Piola stress per particle"),
    ("meshfree.formulations.variational", "_dissipation", "bulk and hourglass viscosity and their heat"),
    ("meshfree.integrators", "_add_scaled", "kick and drift"),
    ("meshfree.materials", "_add_scaled", "heat into temperature"),
    ("meshfree.timestepping", "_smallest_crossing_time", "time step"),
    ("meshfree.boundaries", "_add_penalty_force", "boundaries: axis, anvil"),
    ("meshfree.boundaries", "_mark_below", "boundaries: axis, anvil"),
    ("meshfree.boundaries", "_zero_where", "boundaries: axis, anvil"),
    ("meshfree.simulation", "_first_negative", "positivity checks"),
)


def _timed_loops(totals):
    """Wrap every loop of `LOOPS` in its module so that its calls add to ``totals``."""
    import importlib

    def timed(function, part):
        def call(*arguments, **keywords):
            start = time.perf_counter()
            result = function(*arguments, **keywords)
            totals[part] += time.perf_counter() - start
            return result
        return call

    for module_name, name, part in LOOPS:
        owner, attribute = owner_of(module_name, name)
        setattr(owner, attribute, timed(getattr(owner, attribute), part))


def owner_of(module, name: str):
    """(the module or class that holds ``name``, its last part); ``module`` is a module's name
    or a function that returns the module."""
    import importlib

    owner = module() if callable(module) else importlib.import_module(module)
    *path, attribute = name.split(".")
    for part in path:
        owner = getattr(owner, part)
    return owner, attribute


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--end-time", type=float, default=100e-6)
    parser.add_argument("--parts", action="store_true", help="where a step's time goes")
    parser.add_argument("--radial-particles", type=int, default=20,
                        help="particles across the rod's radius (20: the paper's resolution)")
    arguments = parser.parse_args()

    from meshfree.problems import taylor

    simulation = taylor.build(radial_particles=arguments.radial_particles)
    simulation.run(0.1e-6, progress=False)  # compile outside the timing
    steps0 = simulation.state.step
    start = time.perf_counter()
    simulation.run(arguments.end_time, progress=False)
    wall = time.perf_counter() - start
    steps = simulation.state.step - steps0
    n = simulation.state.particle_count
    print(f"test 7, {arguments.radial_particles} radial particles, {n} particles, {steps} steps to {simulation.state.time * 1e6:.1f} us: {wall:.1f} s, "
          f"{wall / steps * 1e3:.3f} ms/step, {n * steps / wall:.3e} particle-steps/s")
    if arguments.parts:
        totals = defaultdict(float)
        _timed_loops(totals)
        profiled = taylor.build(radial_particles=arguments.radial_particles)
        profiled.run(0.1e-6, progress=False)
        totals.clear()
        first = profiled.state.step
        start = time.perf_counter()
        profiled.run(arguments.end_time, progress=False)
        whole = time.perf_counter() - start
        count = profiled.state.step - first
        totals["Python between the loops"] = whole - sum(totals.values())
        print(f"\nwhere a step goes, averaged over the {count} steps to {arguments.end_time * 1e6:g} us "
              f"(timed run: {whole / count * 1e6:.0f} us a step)\n")
        print("| part of a step | time [us] | share |\n| --- | --- | --- |")
        for part, seconds in sorted(totals.items(), key=lambda item: -item[1]):
            print(f"| {part} | {seconds / count * 1e6:.0f} | {100 * seconds / whole:.0f} % |")
        print(f"| whole step | {whole / count * 1e6:.0f} | |")


if __name__ == "__main__":
    main()
