"""Benchmark: the variational solid's two pair loops, the kinematics (F, Fdot, L and the
hourglass sums) and the force gather (weighted stress and the transposed sum), on a plastic
block pressed on a mirrored anvil at test 7's spacing and material:

- 2-D planar with the hand-unrolled loops of `meshfree.formulations.variational`;
- 2-D planar with the template `meshfree.formulations._solid_loops` specialised for D = 2;
- 3-D with the same template (the loops every 3-D scene runs).

Each block is first run 20 steps into its impact, then the loops alone are called
``--calls`` times on that fixed state, alternated ``--repeats`` times in one process, so that a
reference update inside the window cannot blur the comparison. With ``--against REV`` the
template as it was at git revision REV is specialised beside today's and timed on the same
blocks, which gives the ratio against a previous version measured in the same run; then
whole steps of the two 3-D blocks are alternated too (``--steps`` a window), the time a run
takes with each. The two versions differ by round-off at first (1e-18 m after 40 steps), then
by about 1e-7 m, reached in a jump rather than by steady growth, as when a discrete decision
(a contact or a release at the anvil) falls a step apart; so the script prints the two
blocks' reference updates and how far apart they end.

    python benchmarks/solid_loops.py [--calls 50] [--repeats 3] [--against REV [--steps 100]]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time as clock
from pathlib import Path

import numpy as np

import meshfree as mf
from meshfree.formulations import VariationalSolid
from meshfree.formulations.variational import planar_loops
from meshfree.setups import box_lattice
from meshfree.specialise import specialised

TEMPLATE = "src/meshfree/formulations/_solid_loops.py"


def _one():
    return 1


def _two():
    return 2


def _three():
    return 3


def _template_at(revision: str, directory: Path):
    """The template's loops at ``revision``, as a module importable from ``directory``. Up to
    fe6c0a4 the template took its dimension from a function ``dimension()``; since, from a
    constant ``DIMENSION``."""
    root = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "show", f"{revision}:{TEMPLATE}"], cwd=root, check=True, capture_output=True,
                            text=True).stdout
    name = f"solid_loops_at_{revision.replace('~', '_').replace('^', '_')}"
    (directory / f"{name}.py").write_text(source)
    if str(directory) not in sys.path:
        sys.path.insert(0, str(directory))
    if "dimension()" in source:
        functions = {1: _one, 2: _two, 3: _three}
        return lambda dim: specialised(name, (("dimension", functions[dim]),))
    return lambda dim: specialised(name, (("DIMENSION", dim),))


def _block(dim: int, loops):
    """A block of test 7's steel at 181 m/s, 20 steps into its impact on a mirrored anvil,
    run by ``loops`` (None: the hand-unrolled 2-D loops)."""
    material = mf.materials.JohnsonCook.low_strength_4340_steel()
    spacing = 0.2e-3
    upper = [7.6e-3, 38e-3] if dim == 2 else [3.8e-3, 3.8e-3, 12e-3]
    points, volumes, _ = box_lattice([0.0] * dim, upper, spacing)
    velocity = np.zeros_like(points)
    velocity[:, dim - 1] = -181.0
    simulation = mf.Simulation(
        initial={"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
                 "smoothing_length": 1.5 * spacing, **material.internal_fields},
        geometry=mf.geometry.Planar(dimension=dim), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=material, formulation=VariationalSolid(),
        boundaries=[mf.boundaries.RigidAnvil(axis=dim - 1, position=0.0, mirror=True)])
    if loops is not None:
        simulation.workspace.loops = loops
        simulation.workspace.prepare(simulation.state)
    simulation.run(1.0, max_steps=20, progress=False)
    return simulation


def _time_loops(simulation, calls: int) -> tuple[float, float]:
    """ms per call of the kinematics and of the force gather."""
    workspace, state = simulation.workspace, simulation.state
    out = np.empty_like(state.acceleration)
    start = clock.perf_counter()
    for _ in range(calls):
        workspace._kinematics(state, 0.0)
    middle = clock.perf_counter()
    for _ in range(calls):
        workspace.acceleration(state, out)
    end = clock.perf_counter()
    return (middle - start) / calls * 1e3, (end - middle) / calls * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--against", metavar="REV", help="also time the template at this git revision")
    parser.add_argument("--steps", type=int, default=100, help="whole steps per window with --against")
    arguments = parser.parse_args()
    runs = {"2-D hand-unrolled": _block(2, None), "2-D template": _block(2, planar_loops(2)),
            "3-D template": _block(3, planar_loops(3))}
    with tempfile.TemporaryDirectory() as directory:
        if arguments.against:
            previous = _template_at(arguments.against, Path(directory))
            runs[f"2-D template at {arguments.against}"] = _block(2, previous(2))
            runs[f"3-D template at {arguments.against}"] = _block(3, previous(3))
        print(", ".join(f"{name}: {run.state.position.shape[0]} particles" for name, run in runs.items()))
        times = {name: ([], []) for name in runs}
        for _ in range(arguments.repeats):
            for name, simulation in runs.items():
                kinematics, forces = _time_loops(simulation, arguments.calls)
                times[name][0].append(kinematics)
                times[name][1].append(forces)
        steps = {}
        if arguments.against:
            steps = {name: [] for name in ("3-D template", f"3-D template at {arguments.against}")}
            for _ in range(arguments.repeats):
                for name in steps:
                    simulation = runs[name]
                    start = clock.perf_counter()
                    simulation.run(1.0, max_steps=simulation.state.step + arguments.steps, progress=False)
                    steps[name].append((clock.perf_counter() - start) / arguments.steps * 1e3)

    def show(values):
        return ", ".join(f"{value:.3f}" for value in values)

    for name, (kinematics, forces) in times.items():
        print(f"{name}: kinematics {show(kinematics)} ms, forces {show(forces)} ms")

    def ratios(numerator, denominator):
        top, bottom = times[numerator], times[denominator]
        return (show(a / b for a, b in zip(top[0], bottom[0])), show(a / b for a, b in zip(top[1], bottom[1])))

    print("2-D template / hand-unrolled: kinematics %s, forces %s" % ratios("2-D template", "2-D hand-unrolled"))
    if arguments.against:
        for dim in (2, 3):
            name = f"{dim}-D template"
            print(f"{name} / at {arguments.against}: kinematics %s, forces %s"
                  % ratios(name, f"{name} at {arguments.against}"))
        (now, before), (now_steps, before_steps) = steps.keys(), steps.values()
        print(f"whole 3-D steps: {now} {show(now_steps)} ms, {before} {show(before_steps)} ms, ratio "
              f"{show(a / b for a, b in zip(now_steps, before_steps))}")
        state, previous_state = runs[now].state, runs[before].state
        print(f"after {state.step} steps the two 3-D blocks' positions differ by at most "
              f"{np.abs(state.position - previous_state.position).max():.3g} m; reference updates "
              f"{len(runs[now].workspace.reference_updates)} and {len(runs[before].workspace.reference_updates)}")


if __name__ == "__main__":
    main()
