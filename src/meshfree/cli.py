"""The ``meshfree`` command.

- ``meshfree info``: version and every registered component, by kind, with its package.
- ``meshfree demo``: the basis functions at work: observed convergence orders of MSPH, CSPM
  and SPH on a smooth field, and the cost of building them on the paper's rod lattice.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__, plugins
from .basis import CSPM, MSPH, SPH
from .kernels import RevisedGaussian
from .verification import convergence_study, rod_lattice


def _info(arguments) -> int:
    print(f"meshfree {__version__}")
    for kind in sorted(plugins.GROUPS):
        group = plugins.GROUPS[kind][0]
        entries = plugins.registrations(kind)
        print(f"\n{kind} ({group}): {len(entries)} registered")
        for name in sorted(entries):
            entry = entries[name]
            print(f"  {name:<20} {entry.component.__module__}.{entry.component.__qualname__:<30} [{entry.distribution}]")
    return 0


def _demo(arguments) -> int:
    kernel = RevisedGaussian()
    builders = [MSPH(kernel=kernel), CSPM(kernel=kernel), SPH(kernel=kernel)]
    resolutions = tuple(arguments.resolutions)
    print(f"Observed convergence on f = sin(2x + y) exp(y/2), jittered lattices, h = 1.5 spacings, {arguments.dim}-D\n")
    studies = []
    for builder in builders:
        study = convergence_study(builder, dim=arguments.dim, resolutions=resolutions)
        studies.append(study)
        print(study.table(), end="\n\n")

    points, volumes, spacing = rod_lattice()
    fields = np.random.default_rng(0).standard_normal((points.shape[0], 6))
    print(f"Cost on the paper's 20 x 191 rod lattice (h = 1.5 spacings), build + six fields:")
    for builder in builders:
        builder.operators(points, volumes, 1.5 * spacing)  # compile outside the timing
        best = np.inf
        for _ in range(arguments.repeats):
            start = time.perf_counter()
            ops = builder.operators(points, volumes, 1.5 * spacing)
            for name in ops.derivatives:
                getattr(ops, name)(fields)
            best = min(best, time.perf_counter() - start)
        print(f"  {builder.name:<5} {best * 1e3:8.2f} ms   {points.shape[0] / best:10.3e} particles/s")

    if arguments.output is not None:
        path = _plot_convergence(studies, Path(arguments.output))
        print(f"\nFigure: {path}")
    return 0


def _plot_convergence(studies, output: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    output.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharex=True)
    for axis, derivative in zip(axes, ("value", "gradient", "hessian")):
        for study in studies:
            if derivative in study.errors:
                axis.loglog(
                    study.resolutions,
                    study.errors[derivative],
                    "o-",
                    label=f"{study.basis} (order {study.observed_order[derivative]:.2f})",
                )
        axis.set_title(derivative)
        axis.set_xlabel("particles per unit length n")
        axis.grid(True, which="both", alpha=0.3)
        axis.legend(fontsize=8)
    axes[0].set_ylabel("maximum error")
    figure.tight_layout()
    path = output / "convergence.png"
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="meshfree", description="Meshless particle methods: MSPH, CSPM, SPH.")
    parser.add_argument("--version", action="version", version=f"meshfree {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    info = commands.add_parser("info", help="version and registered components")
    info.set_defaults(run=_info)
    demo = commands.add_parser("demo", help="convergence orders and cost of the basis functions")
    demo.add_argument("--dim", type=int, choices=(1, 2, 3), default=2)
    demo.add_argument("--resolutions", type=int, nargs="+", default=[10, 20, 40, 80], metavar="N")
    demo.add_argument("--repeats", type=int, default=10, help="timing repeats (the best is shown)")
    demo.add_argument("--output", default=None, metavar="DIR", help="write convergence.png here")
    demo.set_defaults(run=_demo)
    return parser


def main(argv=None) -> int:
    arguments = build_parser().parse_args(argv)
    return arguments.run(arguments)


if __name__ == "__main__":
    sys.exit(main())
