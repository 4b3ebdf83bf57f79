"""Benchmark: the planar Noh problem on the variational solid, a LagrangianGas body
(`meshfree.problems.noh.planar`, docs/gas-piston.md). Prints, per resolution, the steps and
wall time, the density's L1 error with its observed order, the plateau (mean and spread), the
shock position and the energy account's error.

    python benchmarks/noh_planar.py [--particles 100 200 400 800]
"""

from __future__ import annotations

import argparse
import math

from meshfree.problems.noh.planar import run_planar


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, nargs="+", default=[100, 200, 400, 800])
    arguments = parser.parse_args()
    print("| particles | steps | wall [s] | density L1 | observed order | plateau (spread) | shock at (exact 0.2) | "
          "energy error | in order |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    previous = None
    for particles in arguments.particles:
        result = run_planar(particles)
        order = ""
        if previous is not None:
            rate = math.log(previous["density_l1"] / result["density_l1"]) / math.log(particles / previous["particles"])
            order = f"{rate:.2f}"
        print(f"| {particles} | {result['steps']} | {result['wall_seconds']:.2f} | {result['density_l1']:.4f} | {order} | "
              f"{result['plateau_mean']:.4f} ({result['plateau_spread']:.3f}) | {result['shock_position']:.4f} | "
              f"{100 * result['energy_error']:+.2f} % | {'yes' if result['in_order'] else 'no'} "
              f"(least X {result['least_position']:+.4f}) |")
        previous = result


if __name__ == "__main__":
    main()
