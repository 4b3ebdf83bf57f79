"""Benchmark: one step of the variational solid in 2-D planar geometry with its hand-unrolled
loops (`meshfree.formulations.variational`) against the generic loops of
`meshfree.formulations._solid_loops` specialised for D = 2, the ones 1-D and 3-D scenes use, on
the same plastic block striking a mirrored anvil (7 449 particles, test 7's spacing). Each is
warmed up for 20 steps, then timed over ``--steps`` steps, alternated ``--repeats`` times in one
process; prints ms per step and the ratio.

    python benchmarks/solid_loops_2d.py [--steps 300] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time as clock

import numpy as np

import meshfree as mf
from meshfree.formulations import VariationalSolid
from meshfree.formulations.variational import planar_loops
from meshfree.setups import box_lattice


def _block(generic: bool):
    material = mf.materials.JohnsonCook.low_strength_4340_steel()
    points, volumes, _ = box_lattice([0.0, 0.0], [7.6e-3, 38e-3], 0.2e-3)
    velocity = np.zeros_like(points)
    velocity[:, 1] = -181.0
    simulation = mf.Simulation(
        initial={"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
                 "smoothing_length": 0.3e-3, **material.internal_fields},
        geometry=mf.geometry.Planar(dimension=2), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=material, formulation=VariationalSolid(),
        boundaries=[mf.boundaries.RigidAnvil(axis=1, position=0.0, mirror=True)])
    if generic:
        simulation.workspace.loops = planar_loops(2)
        simulation.workspace.prepare(simulation.state)
    simulation.run(1.0, max_steps=20, progress=False)
    return simulation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    runs = {"hand-unrolled": _block(False), "generic (D = 2)": _block(True)}
    times = {name: [] for name in runs}
    for _ in range(arguments.repeats):
        for name, simulation in runs.items():
            start = clock.perf_counter()
            simulation.run(1.0, max_steps=simulation.state.step + arguments.steps, progress=False)
            times[name].append((clock.perf_counter() - start) / arguments.steps * 1e3)
    for name, values in times.items():
        print(f"{name}: {', '.join(f'{value:.3f}' for value in values)} ms per step")
    ratios = [generic / unrolled for unrolled, generic in zip(*times.values())]
    print(f"generic / hand-unrolled: {', '.join(f'{ratio:.2f}' for ratio in ratios)}")


if __name__ == "__main__":
    main()
