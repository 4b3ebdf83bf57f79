"""Noh's implosion in cylindrical coordinates, composed in plain Python.

Follows Batra & Zhang (2008), section 4.1: an ideal gas (gamma = 5/3) moving toward the axis
at unit speed, 800 particles on 0 <= R <= 1, MSPH with the revised Gauss kernel, h = 1.5
spacings, conservative smoothing a_cs = 0.3. Like `meshfree noh`, it adds what the paper's
printed configuration lacks (docs/noh.md): the total-Lagrangian form (basis on the initial
positions, density from the motion), mirror particles at the axis, and a compression
viscosity. Run:

    python examples/gas/noh_cylindrical.py

(`meshfree noh` runs the same scene with outputs and a figure.)
"""

import numpy as np

import meshfree as mf


# A viscous pressure from the radial compression rate (docs/noh.md): without it nothing
# heats the cold gas on the axis.
VISCOSITY = mf.dissipation.CompressionViscosity(alpha=1.0, beta=2.0)


def build(*, particles=800, kernel=None, basis=mf.basis.MSPH, a_cs=0.3, artificial_viscosity=VISCOSITY):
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
    boundaries = [mf.boundaries.SymmetryAxis(mirror=True)]  # mirror images at -R for full supports
    # ------------------------------------------------------------------ Simulation
    return mf.Simulation(
        initial=initial,
        geometry=geometry,
        basis=basis(kernel=kernel if kernel is not None else mf.kernels.RevisedGaussian()),
        material=gas,
        # Basis on the initial positions; density rho_0 / J from the motion (exact mass).
        formulation=mf.formulations.TotalLagrangian(
            balance=mf.balance.BalanceLaws(artificial_viscosity=artificial_viscosity)),
        boundaries=boundaries,
        # The density follows from the positions, so only the velocity is smoothed; the kinetic
        # energy the smoothing removes becomes heat.
        smoother=mf.smoothers.ConservativeSmoothing(coefficient=a_cs, fields=("velocity",), conserve_energy=True),
        time_step=mf.timestepping.CourantTimeStep(number=0.2),
    )


if __name__ == "__main__":
    from meshfree.problems.noh import exact_solution

    simulation = build()
    state = simulation.run(0.6)
    radius = state.position[:, 0]
    plateau = (radius > 0.08) & (radius < 0.17)
    print(f"t = {state.time:.3g} after {state.step} steps; mean density over 0.08 < R < 0.17: "
          f"{state.density[plateau].mean():.3f} (exact {exact_solution(radius[plateau], state.time)['density'].mean():.0f})")
