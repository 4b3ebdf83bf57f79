"""A Taylor impact over several processes: test 7's rod in 3-D (a quarter rod on two planes of
symmetry), composed in Python, with a material of your own (`taylor_impact.PerfectlyPlastic`),
run by `meshfree.parallel.DistributedRun`. Every process builds the same simulation; the run
is shared among them and gives one process's answers bit for bit (docs/parallel.md). Run:

    mpiexec -n 2 python examples/solid/taylor_parallel.py     # two processes
    python examples/solid/taylor_parallel.py                  # one: the same answer

(`pip install 'meshfree[mpi]'` installs mpi4py and MPICH.)
"""

import runpy
import time
from pathlib import Path

import numpy as np

import meshfree as mf
from meshfree.parallel import DistributedRun, world
from meshfree.problems.taylor.solid import measures, scene_document
from meshfree.scenes import build_scene

HERE = Path(__file__).resolve().parent
PerfectlyPlastic = runpy.run_path(str(HERE / "taylor_impact.py"))["PerfectlyPlastic"]


def build(*, particles=8, end_time=20e-6, material=None):
    """The quarter rod of `examples/scenes/taylor_test7_3d.toml` at ``particles`` along the radius,
    with ``material`` (default: a perfectly plastic steel of yield stress 1 GPa) in place of
    the scene's 4340 steel."""
    document = scene_document(HERE.parent / "scenes" / "taylor_test7_3d.toml", particles=particles, end_time=end_time)
    # A scene's body takes a material object in place of its material file.
    del document["body"]["material_file"]
    document["body"]["material"] = material or PerfectlyPlastic(
        eos=mf.eos.LinearBulk(bulk_modulus=169.1e9, reference_density=7830.0), shear_modulus=82.9e9,
        yield_stress=1e9, specific_heat=460.0)
    return build_scene(document, name="taylor_test7_3d.toml with a material of your own").simulation


def main(*, particles=8, end_time=20e-6, communicator=None):
    """Run the rod over the processes of ``communicator`` (default: those of mpiexec); returns
    the whole simulation (on every process) and the wall time of the run."""
    simulation = build(particles=particles, end_time=end_time)
    initial = np.array(simulation.state.position)
    communicator = communicator or world()
    start = time.perf_counter()
    DistributedRun(simulation, communicator).run(end_time, progress=communicator.rank == 0)
    wall = time.perf_counter() - start
    if communicator.rank == 0:
        shape = measures(simulation.state.position, initial)
        energy = simulation.energy_account()
        print(f"{communicator.size} process(es): {simulation.state.particle_count} particles, {simulation.state.step} "
              f"steps to {1e6 * simulation.state.time:.1f} us in {wall:.1f} s; length {shape['final_length_mm']:.3f} mm, "
              f"face diameter {shape['impact_face_diameter_mm']:.3f} mm, energy error {100 * energy['error']:+.3f} %")
    return simulation, wall


if __name__ == "__main__":
    main()
