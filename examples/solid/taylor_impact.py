"""Taylor impact of a low-strength 4340 steel rod on a rigid, smooth anvil, composed in Python.

Follows Batra & Zhang (2008), section 4.2 (House-Lewis test 7): a 37.97 mm x 7.595 mm rod at
181 m/s, 20 x 191 particles on the axis and every surface, axisymmetric MSPH with the revised
Gauss kernel, h = 1.5 spacings, conservative smoothing a_cs = 0.3. Run:

    python examples/solid/taylor_impact.py

(`meshfree taylor` runs the same scene with its outputs, figures and the comparison table.)
"""

import numpy as np

import meshfree as mf
from meshfree.problems.taylor import rod_lattice


def build(*, radial_particles=20, kernel=None, a_cs=0.3, smoothing_ratio=1.5, speed=181.0):
    # ------------------------------------------------------------------ Resolution
    radius, length = 0.5 * 7.595e-3, 37.97e-3
    points, volumes, (spacing, _) = rod_lattice(radius, length, radial_particles)
    n = points.shape[0]
    # ------------------------------------------------------------------ Bodies
    steel = mf.materials.JohnsonCook.low_strength_4340_steel()
    density = steel.eos.reference_density
    initial = {
        "position": points,
        "velocity": np.column_stack([np.zeros(n), np.full(n, -speed)]),
        "mass": density * volumes,  # tributary ring volumes: the rod's mass exactly
        "density": np.full(n, density),
        "smoothing_length": smoothing_ratio * spacing,
        "deviatoric_stress": np.zeros((n, 3, 3)),  # stress free at impact
        "plastic_strain": np.zeros(n),
        "temperature": np.full(n, steel.room_temperature),
        "plastic_work": np.zeros(n),
    }
    # ------------------------------------------------------------------ Boundaries
    boundaries = [
        mf.boundaries.SymmetryAxis(mirror=True),
        mf.boundaries.RigidAnvil(axis=1, position=0.0),
        mf.boundaries.TractionFree(),
    ]
    # ------------------------------------------------------------------ Simulation
    return mf.Simulation(
        initial=initial,
        geometry=mf.geometry.Axisymmetric(),
        basis=mf.basis.MSPH(kernel=kernel if kernel is not None else mf.kernels.RevisedGaussian()),
        material=steel,
        balance=mf.balance.BalanceLaws(energy=False),  # the linear EOS needs no energy equation
        boundaries=boundaries,
        smoother=mf.smoothers.ConservativeSmoothing(coefficient=a_cs),
        time_step=mf.timestepping.CourantTimeStep(number=0.2),
    )


if __name__ == "__main__":
    simulation = build()
    simulation.run(40e-6)
    z = simulation.state.position[:, 1]
    print(f"length at 40 us: {1e3 * (z.max() - z.min()):.2f} mm")
