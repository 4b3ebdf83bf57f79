"""Benchmark: building basis operators and applying them to six fields.

Measures, for each builder, the time to build the operators of the paper's 20 x 191 rod
lattice (spacing 0.19987 mm, h = 1.5 spacings, 2-D) and to apply them to six fields (every
derivative the builder gives), reported in particle-evaluations per second; then the scaling
of MSPH with the number of particles up to 10**6, and the neighbour search against scipy's
cKDTree.

    python benchmarks/basis_build.py                      # this checkout
    python benchmarks/basis_build.py --against OLD/src    # and a previous version, same run

With ``--against`` the same measurements run in a subprocess importing meshfree from the
given source directory, and the ratio new / old is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np


def _best_time(function, repeats):
    function()  # compile and warm up outside the timing
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def measure(repeats: int, largest: int) -> dict:
    import meshfree as mf
    from scipy.spatial import cKDTree

    kernel = mf.kernels.RevisedGaussian()
    points, volumes, spacing = mf.verification.rod_lattice()
    fields = np.random.default_rng(0).standard_normal((points.shape[0], 6))
    results = {"version": mf.__version__, "rod": {}, "scaling": [], "neighbors": []}

    for builder in (mf.basis.MSPH(kernel=kernel), mf.basis.CSPM(kernel=kernel), mf.basis.SPH(kernel=kernel)):
        def build_and_apply():
            ops = builder.operators(points, volumes, 1.5 * spacing)
            for name in ops.derivatives:
                getattr(ops, name)(fields)

        build = _best_time(lambda: builder.operators(points, volumes, 1.5 * spacing), repeats)
        total = _best_time(build_and_apply, repeats)
        results["rod"][builder.name] = {
            "particles": int(points.shape[0]),
            "build_ms": build * 1e3,
            "build_and_apply_ms": total * 1e3,
            "particles_per_second": points.shape[0] / total,
        }

    msph = mf.basis.MSPH(kernel=kernel)
    n = 1000
    while n <= largest:
        side = int(round(np.sqrt(n)))
        cloud, vols, dx = mf.verification.jittered_lattice(side - 1, 2, seed=1)
        data = np.random.default_rng(1).standard_normal((cloud.shape[0], 6))

        def build_and_apply():
            ops = msph.operators(cloud, vols, 1.5 * dx)
            for name in ops.derivatives:
                getattr(ops, name)(data)

        reps = max(1, min(repeats, int(2e6 / cloud.shape[0])))
        total = _best_time(build_and_apply, reps)
        cells = _best_time(lambda: mf.neighbors.find_neighbors(cloud, 3.0 * dx), reps)
        tree = _best_time(lambda: cKDTree(cloud).query_ball_point(cloud, 3.0 * dx, workers=-1, return_sorted=False), reps)
        results["scaling"].append(
            {"particles": int(cloud.shape[0]), "seconds": total, "microseconds_per_particle": total / cloud.shape[0] * 1e6}
        )
        results["neighbors"].append({"particles": int(cloud.shape[0]), "cell_list_s": cells, "ckdtree_s": tree})
        n *= 10
    return results


def report(results: dict, old: dict | None) -> None:
    print(f"meshfree {results['version']}: paper rod lattice, 20 x 191 = 3820 particles, h = 1.5 spacings, 2-D")
    print(f"  {'basis':<6}{'build ms':>10}{'build+6 fields ms':>20}{'particles/s':>14}" + ("   vs previous" if old else ""))
    for name, row in results["rod"].items():
        line = f"  {name:<6}{row['build_ms']:10.2f}{row['build_and_apply_ms']:20.2f}{row['particles_per_second']:14.3e}"
        if old:
            line += f"   x{row['particles_per_second'] / old['rod'][name]['particles_per_second']:.2f}"
        print(line)
    print("\nMSPH scaling (build + six fields, jittered 2-D lattice):")
    for row in results["scaling"]:
        print(f"  n = {row['particles']:>8}   {row['seconds']:9.4f} s   {row['microseconds_per_particle']:7.3f} us/particle")
    print("\nNeighbour search, radius 3 spacings:")
    for row in results["neighbors"]:
        print(f"  n = {row['particles']:>8}   cell list {row['cell_list_s']:9.4f} s   cKDTree {row['ckdtree_s']:9.4f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--largest", type=int, default=1_000_000, help="largest particle count of the scaling run")
    parser.add_argument("--against", metavar="SRC", help="source directory of a previous meshfree to compare with")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    results = measure(arguments.repeats, arguments.largest)
    if arguments.json:
        print(json.dumps(results))
        return
    old = None
    if arguments.against:
        environment = dict(os.environ, PYTHONPATH=os.path.abspath(arguments.against))
        command = [sys.executable, __file__, "--json", "--repeats", str(arguments.repeats), "--largest", "1000"]
        old = json.loads(subprocess.run(command, env=environment, capture_output=True, text=True, check=True).stdout)
    report(results, old)


if __name__ == "__main__":
    main()
