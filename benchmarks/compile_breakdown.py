"""Benchmark: where a first run's compilation goes, function by function.

A fresh interpreter with empty numba and meshfree caches (``NUMBA_CACHE_DIR`` and
``MESHFREE_CACHE_DIR`` pointed at a new temporary directory: a newcomer's first run) runs a
short Taylor impact (`meshfree.problems.taylor.run`, 5 radial particles, 1 us), listening
to numba's compilations (`meshfree.compilation.CompilationMeter`); prints the wall time, the
compilation time and the slowest functions to compile, outermost compilations only.

    python benchmarks/compile_breakdown.py [--top 15]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

SNIPPET = """
import json, time
from meshfree.compilation import CompilationMeter

start = time.perf_counter()
with CompilationMeter() as meter:
    from meshfree.problems import taylor
    taylor.run(radial_particles=5, end_time=1e-6, progress=False)
print(json.dumps({"wall": time.perf_counter() - start, "rows": sorted(meter.compiled, reverse=True)}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--top", type=int, default=15)
    arguments = parser.parse_args()
    import json

    with tempfile.TemporaryDirectory() as cache:
        environment = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(cache, "numba"),
                           MESHFREE_CACHE_DIR=os.path.join(cache, "meshfree"))
        done = subprocess.run([sys.executable, "-c", SNIPPET], env=environment, capture_output=True, text=True,
                              check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    rows = result["rows"]
    print(f"first run: {result['wall']:.1f} s, of which {sum(seconds for seconds, _ in rows):.1f} s compiling "
          f"{len(rows)} functions\n\n| seconds | function |\n| --- | --- |")
    for seconds, name in rows[: arguments.top]:
        print(f"| {seconds:.1f} | `{name}` |")


if __name__ == "__main__":
    main()
