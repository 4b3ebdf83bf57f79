"""Benchmark: test 7's whole rod in 3-D, side by side with LAMMPS SMD (total-Lagrangian SPH,
``pair_style smd/tlsph``, Ganzenmueller 2015) on the same cubic lattice and material, each on a
smooth anvil, to 40 us. Prints and writes (``--output``, JSON) each code's L_f, D_f, steps,
wall time and wall time per particle-step.

The two runs share: the rod (37.97 mm x 7.595 mm, the lattice of spacing R / 9 cut to the
cylinder, 23 thousand particles, the end layers with half cells), the impact speed, the
density, elastic constants and Johnson-Cook constants of low-strength 4340 steel, and a smooth
anvil. They differ, by each code's own choices:

The rod of LAMMPS's lattice (one spacing along all three axes) is the whole number of spacings
nearest 37.97 mm (37.975 mm at 19 across); meshfree's fits 37.97 mm with the axial spacing.
LAMMPS runs as one process on one core; meshfree with its numba threads (``NUMBA_NUM_THREADS``,
recorded).

- meshfree: MSPH, the variational solid (hourglass 0.1, bulk viscosity), the mirrored rigid
  anvil, adiabatic heating feeding Johnson-Cook's thermal softening, h = 1.5 spacings;
- LAMMPS SMD: its corrected SPH gradient (``smd/tlsph``, kernel radius 2.01 spacings as its
  examples use, hourglass coefficient 10, artificial viscosity Q1 = 0.06), its linear EOS, its
  Johnson-Cook (``*JOHNSON_COOK``, at room temperature: no heating), the anvil as a fixed plate of
  particles in Hertz contact with the rod (``smd/hertz``), and its own time step
  (``smd/adjust_dt 0.1``).

LAMMPS runs in a Python that has it (``--lammps-python``; e.g. a venv with ``pip install lammps
mpich``, whose ``lib`` directory must be on ``LD_LIBRARY_PATH`` for libmpi); meshfree in this one.
Without ``--lammps-python`` only the meshfree side runs (e.g. with ``NUMBA_NUM_THREADS=1``, to
compare one core with one).

    python benchmarks/lammps_smd_taylor.py --lammps-python /path/to/venv/bin/python
                                           [--across 19] [--output benchmarks/lammps_smd_taylor.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time as clock
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RADIUS, LENGTH, SPEED, END_TIME = 3.7975e-3, 37.97e-3, 181.0, 40e-6
# Low-strength 4340 steel (meshfree.materials.JohnsonCook.low_strength_4340_steel).
DENSITY, BULK, SHEAR = 7830.0, 169.1e9, 82.9e9
JOHNSON_COOK = dict(A=792e6, B=510e6, n=0.26, C=0.014, epsdot0=1.0, Troom=293.0, Tmelt=1293.0, m=1.03)


def _rod_measures(position, initial) -> dict:
    from meshfree.problems.taylor.solid import measures

    return measures(position, initial)


def lammps_input(spacing: float) -> str:
    """The LAMMPS input of the rod on its anvil plate (module docstring)."""
    young = 9.0 * BULK * SHEAR / (3.0 * BULK + SHEAR)
    poisson = (3.0 * BULK - 2.0 * SHEAR) / (2.0 * (3.0 * BULK + SHEAR))
    jc = JOHNSON_COOK
    plate = 2.2 * RADIUS
    return f"""
dimension 3
units si
boundary sm sm sm
atom_style smd
atom_modify map array
comm_modify vel yes
neigh_modify every 10 delay 0 check yes
newton off
lattice sc {spacing}
region box block {-plate} {plate} {-plate} {plate} {-3.5 * spacing} {LENGTH + spacing} units box
create_box 2 box
region rod cylinder z 0 0 {RADIUS * (1 + 1e-9)} {-1e-9} {LENGTH + 0.5 * spacing} units box
create_atoms 1 region rod
region plate block {-plate} {plate} {-plate} {plate} {-2.5 * spacing} {-0.5 * spacing} units box
create_atoms 2 region plate
group rod type 1
group tlsph type 1
group plate type 2
region ends block EDGE EDGE EDGE EDGE {-0.1 * spacing} {0.1 * spacing} units box
region tops block EDGE EDGE EDGE EDGE {LENGTH - 0.6 * spacing} {LENGTH + 0.6 * spacing} units box
group face region ends
group top region tops
group endlayers union face top
group endrod intersect endlayers rod
group inner subtract rod endrod
set group inner volume {spacing ** 3}
set group endrod volume {0.5 * spacing ** 3}
set group plate volume {spacing ** 3}
set group all smd/mass/density {DENSITY}
set group all diameter {2.01 * spacing}
set group all smd/contact/radius {0.5 * spacing}
neighbor {1.01 * spacing} bin
velocity rod set 0 0 {-SPEED} sum no units box
pair_style hybrid/overlay smd/tlsph smd/hertz 1.0
pair_coeff 1 1 smd/tlsph *COMMON {DENSITY} {young} {poisson} 0.06 0.0 10.0 460.0 &
    *EOS_LINEAR &
    *JOHNSON_COOK {jc['A']} {jc['B']} {jc['n']} {jc['C']} {jc['epsdot0']} {jc['Troom']} {jc['Tmelt']} {jc['m']} &
    *END
pair_coeff 1 2 smd/hertz {young}
pair_coeff 2 2 none
fix dtfix rod smd/adjust_dt 0.1
fix integration rod smd/integrate_tlsph
thermo 500
thermo_style custom step dt f_dtfix
"""


def run_lammps(spacing: float, output: Path) -> None:
    """Run the LAMMPS side (in a Python that has lammps) and save its positions to ``output``."""
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none"])
    lmp.commands_string(lammps_input(spacing))
    types = np.array(lmp.numpy.extract_atom("type")).copy()
    initial = np.array(lmp.numpy.extract_atom("x")).copy()
    steps, start = 0, clock.perf_counter()
    while lmp.extract_fix("dtfix", 0, 0) < END_TIME:
        lmp.command("run 200 pre no post no")
        steps += 200
    wall = clock.perf_counter() - start
    ids = np.array(lmp.numpy.extract_atom("id")).copy()
    initial_ids = np.arange(1, ids.size + 1)
    order = np.argsort(ids)
    np.savez(output, position=np.array(lmp.numpy.extract_atom("x"))[order], type=types[np.argsort(initial_ids)],
             initial=initial[np.argsort(initial_ids)], wall=wall, steps=steps, time=lmp.extract_fix("dtfix", 0, 0))


def run_meshfree(across: int) -> dict:
    from meshfree.problems.taylor.solid import run_scene, scene_document

    document = scene_document(ROOT / "examples" / "scenes" / "taylor_test7_3d.toml", particles=across,
                              end_time=END_TIME)
    document["body"]["lower"] = [-RADIUS, -RADIUS, 0.0]
    document["boundaries"] = [table for table in document["boundaries"] if table["kind"] == "rigid_anvil"]
    document["boundaries"][0]["friction"] = 0.0
    return run_scene(document, "taylor_test7_3d.toml, whole rod", progress=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lammps-python", help="a Python interpreter that can import lammps")
    parser.add_argument("--across", type=int, default=19, help="particles across the diameter (default 19)")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "lammps_smd_taylor.json")
    parser.add_argument("--lammps-only", type=Path, help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    spacing = 2.0 * RADIUS / (arguments.across - 1)
    if arguments.lammps_only is not None:
        run_lammps(spacing, arguments.lammps_only)
        return
    results = {}
    if arguments.lammps_python:
        results["LAMMPS SMD"] = _lammps_side(arguments)
    ours = run_meshfree(arguments.across)
    ours["seconds_per_particle_step"] = ours["wall_seconds"] / (ours["particles"] * ours["steps"])
    results["meshfree"] = {k: v for k, v in ours.items() if not k.endswith("position")}
    for name, result in results.items():
        print(f"{name}: {result['particles']} rod particles, {result['steps']} steps to {result['end_time_us']:.1f} us "
              f"in {result['wall_seconds']:.1f} s ({1e6 * result['seconds_per_particle_step']:.3f} us per "
              f"particle-step); L_f {result['final_length_mm']:.3f} mm, D_f {result['impact_face_diameter_mm']:.3f} mm")
    import numba

    arguments.output.write_text(json.dumps({"particles_across": arguments.across,
                                            "meshfree_threads": numba.get_num_threads(), "lammps_processes": 1,
                                            **results}, indent=2) + "\n")
    print(f"wrote {arguments.output}")


def _lammps_side(arguments) -> dict:
    """The LAMMPS run in its own interpreter, and its measures."""
    with tempfile.TemporaryDirectory() as scratch:
        saved = Path(scratch) / "lammps.npz"
        subprocess.run([arguments.lammps_python, __file__, "--lammps-only", str(saved), "--across",
                        str(arguments.across)], check=True, env=os.environ)
        data = np.load(saved)
        rod = data["type"] == 1
        lammps = {**_rod_measures(data["position"][rod], data["initial"][rod]), "particles": int(rod.sum()),
                  "steps": int(data["steps"]), "end_time_us": float(data["time"] * 1e6),
                  "wall_seconds": float(data["wall"])}
    lammps["seconds_per_particle_step"] = lammps["wall_seconds"] / (lammps["particles"] * lammps["steps"])
    return lammps


if __name__ == "__main__":
    sys.exit(main())
