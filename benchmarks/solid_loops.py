"""Benchmark: the variational solid's loops on three scenes, against the solid as it was at
a git revision, alternated in one process:

- test 7 as the preset builds it (axisymmetric, 3 820 particles);
- a 2-D planar block of test 7's steel at 181 m/s on a mirrored anvil (7 449 particles);
- a 3-D block of the same (24 400 particles).

Each scene is first run ``--warm`` steps into its impact. Then the two pair loops, the
kinematics (F, Fdot, L, the hourglass sums) and the force (weighted stress and the gather
over the transposed pairs), are called ``--calls`` times on that fixed state (every array is
put back after), and whole steps are run in windows of ``--steps``; the versions are
alternated ``--repeats`` times. Prints ms per call and per step, and the ratios now / then,
one per alternation: their spread is the machine's noise (a ratio of two identical codes
spreads as widely).

``--against REV`` loads that revision's `meshfree/formulations/variational.py` and template
beside today's and builds each scene's workspace with its class; the rest of the package is
today's. That works for revisions whose workspace takes the arguments today's does
(fe6c0a4 and later).

    python benchmarks/solid_loops.py [--against a8829c0] [--repeats 5] [--calls 100] [--steps 100]

The versions' answers differ by round-off at first, if at all. A pair of particles that sits
on the edge of the kernel's support at a reference update is kept by one and dropped by the
other, so later they can differ by more; the script prints how far apart they end (0 m: the
same answers to the bit).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time as clock
from pathlib import Path

import attrs
import numpy as np

import meshfree as mf
from meshfree import specialise
from meshfree.formulations import VariationalSolid
from meshfree.problems import taylor
from meshfree.setups import box_lattice

ROOT = Path(__file__).resolve().parents[1]


def _previous_solid(revision: str, directory: Path):
    """``revision``'s variational module, its template bound in place of today's."""
    tag = revision.replace("~", "_").replace("^", "_")
    files = {}
    for name in ("variational", "_solid_loops"):
        source = subprocess.run(["git", "show", f"{revision}:src/meshfree/formulations/{name}.py"], cwd=ROOT,
                                check=True, capture_output=True, text=True).stdout
        # The revision's module takes its helpers from the revision's template, not today's.
        source = source.replace("from ._solid_loops import", f"from _solid_loops_at_{tag} import")
        files[name] = directory / f"{name}_at_{tag}.py"
        files[name].write_text(source)
    sys.path.insert(0, str(directory))
    template = f"_solid_loops_at_{tag}"
    module_name = f"meshfree.formulations._variational_at_{tag}"
    spec = importlib.util.spec_from_file_location(module_name, files["variational"])
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    # Its template loader names today's template; give it the revision's.
    module.specialised = lambda _name, kernels: specialise.specialised(template, kernels)
    return module


def _block(dim: int):
    material = mf.materials.JohnsonCook.low_strength_4340_steel()
    spacing = 0.2e-3
    upper = [7.6e-3, 38e-3] if dim == 2 else [3.8e-3, 3.8e-3, 12e-3]
    points, volumes, _ = box_lattice([0.0] * dim, upper, spacing)
    velocity = np.zeros_like(points)
    velocity[:, dim - 1] = -181.0
    return mf.Simulation(
        initial={"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
                 "smoothing_length": 1.5 * spacing, **material.internal_fields},
        geometry=mf.geometry.Planar(dimension=dim), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=material, formulation=VariationalSolid(),
        boundaries=[mf.boundaries.RigidAnvil(axis=dim - 1, position=0.0, mirror=True)])


SCENES = {"test 7 (axisymmetric)": taylor.build, "2-D planar block": lambda: _block(2),
          "3-D block": lambda: _block(3)}


def _run_by(module, simulation):
    """``simulation`` built afresh (`attrs.evolve`) with a formulation whose workspace is
    ``module``'s `SolidWorkspace` (None: ``simulation`` itself)."""
    if module is None:
        return simulation

    @attrs.frozen(kw_only=True)
    class SolidAtRevision(VariationalSolid):
        def workspace(self, state, *, geometry, basis, material, boundaries, smoother):
            return module.SolidWorkspace.build(self, state, geometry, basis, material, boundaries)

    solid = simulation.formulation
    formulation = SolidAtRevision(**{item.name: getattr(solid, item.name) for item in attrs.fields(type(solid))})
    return attrs.evolve(simulation, formulation=formulation)


def _time_loops(simulation, calls: int) -> tuple[float, float]:
    """ms per call of the kinematics and of the force; every array of the workspace and the
    state is put back afterwards, so the run goes on as if they had not been called."""
    workspace, state = simulation.workspace, simulation.state
    names = [item.name for item in attrs.fields(type(workspace))]
    saved = {name: getattr(workspace, name).copy() for name in names
             if isinstance(getattr(workspace, name), np.ndarray)}
    scalars = (workspace.folded_count, workspace.least_stretch)
    fields = {name: np.array(value) for name, value in state.arrays.items()}
    out = np.empty_like(state.acceleration)
    start = clock.perf_counter()
    for _ in range(calls):
        workspace._kinematics(state, 0.0)
    middle = clock.perf_counter()
    for _ in range(calls):
        workspace.acceleration(state, out)
    end = clock.perf_counter()
    for name, value in saved.items():
        getattr(workspace, name)[...] = value
    workspace.folded_count, workspace.least_stretch = scalars
    for name, value in fields.items():
        state.arrays[name][...] = value
    return (middle - start) / calls * 1e3, (end - middle) / calls * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--against", metavar="REV", default="a8829c0", help="the revision to compare with")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--calls", type=int, default=100)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--warm", type=int, default=20)
    arguments = parser.parse_args()

    def show(values):
        return ", ".join(f"{value:.3f}" for value in values)

    with tempfile.TemporaryDirectory() as directory:
        previous = _previous_solid(arguments.against, Path(directory))
        for scene, build in SCENES.items():
            versions = {"now": build(), f"at {arguments.against}": _run_by(previous, build())}
            for simulation in versions.values():
                simulation.run(1.0, max_steps=arguments.warm, progress=False)
            times = {name: {"kinematics": [], "force": [], "step": []} for name in versions}
            for _ in range(arguments.repeats):
                for name, simulation in versions.items():
                    kinematics, force = _time_loops(simulation, arguments.calls)
                    times[name]["kinematics"].append(kinematics)
                    times[name]["force"].append(force)
                    start = clock.perf_counter()
                    simulation.run(1.0, max_steps=arguments.steps, progress=False)
                    times[name]["step"].append((clock.perf_counter() - start) / arguments.steps * 1e3)
            now = versions["now"]
            print(f"{scene}: {now.state.particle_count} particles, {now.state.step} steps")
            for name, parts in times.items():
                print(f"  {name}: " + "; ".join(f"{part} {show(values)} ms" for part, values in parts.items()))
            for name in list(versions)[1:]:
                print(f"  now / {name}: " + "; ".join(
                    f"{part} {show(a / b for a, b in zip(times['now'][part], times[name][part]))}"
                    for part in times[name]))
                other = versions[name]
                print(f"    it ends {np.abs(other.state.position - now.state.position).max():.3g} m from now's, "
                      f"with {len(other.workspace.reference_updates)} reference updates to now's "
                      f"{len(now.workspace.reference_updates)}")


if __name__ == "__main__":
    main()
