"""Benchmark: first-run compile time of meshfree's numba loops, cold and warm cache.

Runs ``import meshfree`` and one MSPH build plus application in a fresh interpreter, first
with an empty numba cache directory (a fresh install) and then again with the cache it left.

    python benchmarks/compile_time.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

SNIPPET = """
import time
start = time.perf_counter()
import numpy as np, meshfree as mf
imported = time.perf_counter()
points, volumes, spacing = mf.verification.jittered_lattice(20, 2)
for builder in (mf.basis.MSPH, mf.basis.CSPM, mf.basis.SPH):
    ops = builder(kernel=mf.kernels.RevisedGaussian()).operators(points, volumes, 1.5 * spacing)
    ops.gradient(points[:, 0])
done = time.perf_counter()
print(f"{imported - start:.3f} {done - imported:.3f}")
"""


def run(cache_dir: str) -> tuple[float, float]:
    environment = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", SNIPPET], env=environment, capture_output=True, text=True, check=True)
    imported, first_use = (float(x) for x in out.stdout.split())
    return imported, first_use


def main() -> None:
    with tempfile.TemporaryDirectory() as cache_dir:
        cold = run(cache_dir)
        warm = run(cache_dir)
    print("first use of the three builders (import, then first build + gradient):")
    print(f"  empty numba cache (fresh install): import {cold[0]:.2f} s, first use {cold[1]:.2f} s")
    print(f"  warm numba cache (later runs):     import {warm[0]:.2f} s, first use {warm[1]:.2f} s")


if __name__ == "__main__":
    main()
