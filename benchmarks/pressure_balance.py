"""Benchmark: the variational solid's force of a uniform pressure on a gas at rest, which should
be zero (docs/gas-piston.md, "Two settings of this scene, and why"). 200 particles of air
(1.2 kg/m^3, 100 kPa, a LagrangianGas) on a 1-D line with a plane of symmetry at X = 0 and a
free end; prints the largest acceleration of the particles ten or more from either end, in
m/s^2 and in units of p / (rho dx), the acceleration of a pressure jump of p over a spacing dx:

- on a uniform lattice at h = 1.5 spacings (lattice neighbours on the edge of the revised
  Gaussian's support of 2 h) and at h = 1.6;
- on a reference whose spacing changes by 1.7 times (as across the gas piston's shock) over 1,
  4 and 16 cells, with h = 1.6 local spacings, as a reference update would build it.

    python benchmarks/pressure_balance.py
"""

from __future__ import annotations

import numpy as np

import meshfree as mf
from meshfree.formulations import VariationalSolid

PARTICLES = 200
SPACING = 0.005
DENSITY, PRESSURE, GAMMA = 1.2, 1e5, 1.4


def largest_interior_acceleration(spacings, smoothing_ratio) -> float:
    """The largest |a| [m/s^2] at rest of the particles ten or more from either end."""
    position = np.cumsum(spacings) - 0.5 * spacings
    initial = {"position": position[:, None], "velocity": np.zeros((spacings.size, 1)), "mass": DENSITY * spacings,
               "density": DENSITY, "smoothing_length": smoothing_ratio * spacings,
               "specific_energy": PRESSURE / ((GAMMA - 1.0) * DENSITY), "deposited_heat": 0.0}
    simulation = mf.Simulation(
        initial=initial, material=mf.materials.LagrangianGas(eos=mf.eos.IdealGasEOS(gamma=GAMMA)),
        geometry=mf.geometry.Planar(dimension=1), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        formulation=VariationalSolid(reference_update=None), boundaries=[mf.boundaries.SymmetryPlane(axis=0)])
    return float(np.abs(simulation.state.acceleration[10:-10, 0]).max())


def main() -> None:
    scale = PRESSURE / (DENSITY * SPACING)
    print("| reference | h / spacing | largest interior acceleration [m/s^2] | in p / (rho dx) |")
    print("| --- | --- | --- | --- |")
    uniform = np.full(PARTICLES, SPACING)
    for ratio in (1.5, 1.6):
        value = largest_interior_acceleration(uniform, ratio)
        print(f"| uniform | {ratio} | {value:.3g} | {value / scale:.2e} |")
    for width in (1, 4, 16):
        ramp = np.clip((np.arange(PARTICLES) - (PARTICLES // 2 - width / 2)) / width, 0.0, 1.0)
        graded = SPACING / 1.7 + (SPACING - SPACING / 1.7) * ramp
        value = largest_interior_acceleration(graded, 1.6)
        print(f"| spacing x 1.7 over {width} cells | 1.6 | {value:.3g} | {value / scale:.3f} |")


if __name__ == "__main__":
    main()
