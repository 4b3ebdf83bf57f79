"""Noh's implosion in cylindrical coordinates, composed in plain Python.

Follows Batra & Zhang (2008), section 4.1: an ideal gas (gamma = 5/3) moving toward the axis
at unit speed, 800 particles on 0 <= R <= 1, MSPH with the revised Gauss kernel, h = 1.5
spacings, conservative smoothing a_cs = 0.3, no artificial viscosity. Run:

    python examples/gas/noh_cylindrical.py

(`meshfree noh` runs the same scene with outputs and a figure.)
"""

import numpy as np

import meshfree as mf


def build(*, particles=800, kernel=None, basis=mf.basis.MSPH, a_cs=0.3, artificial_viscosity=None):
    # ------------------------------------------------------------------ Resolution
    radius = np.linspace(0.0, 1.0, particles)
    spacing = radius[1] - radius[0]
    # ------------------------------------------------------------------ Setup
    geometry = mf.geometry.CylindricalRadial()
    volumes = geometry.lattice_volumes(radius[:, None], spacing, [0.0], [1.0])  # tributary rings, sum pi
    initial = {
        "position": radius[:, None],
        "velocity": np.where(radius > 0.0, -1.0, 0.0)[:, None],
        "mass": 1.0 * volumes,
        "density": np.ones(particles),
        "specific_energy": np.zeros(particles),
        "smoothing_length": 1.5 * spacing,
    }
    # ------------------------------------------------------------------ Bodies
    gas = mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=5.0 / 3.0))
    # ------------------------------------------------------------------ Boundaries
    boundaries = [mf.boundaries.SymmetryAxis()]
    # ------------------------------------------------------------------ Simulation
    return mf.Simulation(
        initial=initial,
        geometry=geometry,
        basis=basis(kernel=kernel if kernel is not None else mf.kernels.RevisedGaussian()),
        material=gas,
        balance=mf.balance.BalanceLaws(artificial_viscosity=artificial_viscosity),
        boundaries=boundaries,
        smoother=mf.smoothers.ConservativeSmoothing(coefficient=a_cs, conserve_energy=True),
        time_step=mf.timestepping.CourantTimeStep(number=0.2),
    )


if __name__ == "__main__":
    build().run(0.6)
