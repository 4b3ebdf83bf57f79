"""The runs the parallel tests compare, built the same in the test process (one process) and
in each process of an MPI job (``mpiexec -n N python cases.py CASE OUT.npz [rebalance]``, which
runs the case over the processes and writes the whole body's fields from process 0; with
``rebalance``, the body is cut again every 20 steps on the work measured since the last cut,
whatever its imbalance)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

SCENES = Path(__file__).resolve().parents[2] / "examples" / "scenes"

#: name -> (end time [s], builder keywords)
CASES = {
    # Test 7, 6 radial particles, to 20 us: 560 steps, 4 reference updates, the anvil's
    # contact, friction and images.
    "test7": 20e-6,
    # Test 7 in 3-D (a quarter rod on two planes of symmetry and the anvil), 6 radial, to 10 us.
    "test7_3d": 10e-6,
    # The planar Noh problem on a LagrangianGas (its own energy balance), 400 particles, to
    # t = 0.3: 1 900 steps.
    "noh_planar": 0.3,
    # The gas piston (docs/gas-piston.md): two bodies, a steel piston and air, meeting through
    # the contact between bodies; the scene's 5 mm spacing (341 particles), to 0.3 ms.
    "gas_piston": 0.3e-3,
    # The rod-on-rod test in 3-D (two bodies through the contact between bodies, cut at their
    # interface), 5 particles across each rod, to 30 us.
    "rod_on_rod": 30e-6,
}


def build(case: str):
    if case == "noh_planar":
        from meshfree.problems.noh.planar import build_planar

        return build_planar(400)
    if case == "test7":
        from meshfree.problems import taylor

        return taylor.build(radial_particles=6)
    if case == "gas_piston":
        from meshfree.scenes import load_scene

        return load_scene(SCENES / "gas_piston_1d.toml").simulation
    from meshfree.problems.taylor.solid import scene_document
    from meshfree.scenes import build_scene

    name, particles = {"test7_3d": ("taylor_test7_3d.toml", 6), "rod_on_rod": ("rod_on_rod_3d.toml", 5)}[case]
    document = scene_document(SCENES / name, particles=particles, end_time=CASES[case])
    return build_scene(document, name=name).simulation


#: The workspace's arrays compared besides the state's fields: the reference's pairs (which a
#: run over processes holds in blocks and joins at its end) and the updates' energy jumps.
WORKSPACE_FIELDS = ("deformation_gradient", "row_bounds", "neighbour", "pair_weights", "transpose_bounds",
                    "transpose_owner", "transpose_weights", "operator_stiffness", "reference_energy_jump")


def fields(simulation) -> dict[str, np.ndarray]:
    """The state's fields and the workspace's `WORKSPACE_FIELDS`."""
    workspace = simulation.workspace
    return {**simulation.state.arrays, **{name: np.asarray(getattr(workspace, name)) for name in WORKSPACE_FIELDS}}


if __name__ == "__main__":
    from meshfree.parallel import DistributedRun, LoadBalance, world

    class EveryCheck(LoadBalance):
        """Cuts the body again at every check, on the costs measured again."""

        def decide(self, measured, trial, balancing):
            return "cut"

    case, out = sys.argv[1], sys.argv[2]
    balance = EveryCheck(every=20) if sys.argv[3:] == ["rebalance"] else LoadBalance()
    communicator = world()
    simulation = build(case)
    run = DistributedRun(simulation, communicator, load_balance=balance)
    run.run(CASES[case], progress=False)
    account = run.energy_account()
    if communicator.rank == 0:
        np.savez(out, **fields(simulation), energy_error=account["error"], partitions=run.partitions,
                 processes=communicator.size, rebalances=run.rebalances)
