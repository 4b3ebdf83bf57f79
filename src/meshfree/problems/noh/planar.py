"""The planar Noh problem on the variational solid: a `meshfree.materials.LagrangianGas` body
(docs/gas-piston.md, "The planar Noh problem").

A cold ideal gas (gamma = 5/3, density 1, zero energy) on 0 <= X <= 1 moves at unit speed
toward a wall at X = 0, held by a plane of symmetry (`meshfree.boundaries.SymmetryPlane`). A
shock runs out from the wall at speed 1/3; the jump conditions give behind it (X < t/3) the
density (gamma + 1) / (gamma - 1) = 4, the specific energy 1/2 (the kinetic energy it stops),
the pressure 4/3 and no velocity, and ahead of it density 1 and velocity -1 (Noh 1987, J.
Comput. Phys. 72:78, the planar case). Every component is a default of the variational solid
(its hourglass and bulk viscosities) except two settings that docs/gas-piston.md gives the
reasons for: no reference updates, and h = 1.6 spacings. The particles sit at the centres of
equal cells, the first half a cell from the wall (a particle on the plane, with its half cell,
unbalances a pressure near it: docs/gas-piston.md).
"""

from __future__ import annotations

import time as clock

import numpy as np

__all__ = ["exact_density", "build_planar", "run_planar", "GAMMA", "SMOOTHING_RATIO"]

GAMMA = 5.0 / 3.0
SMOOTHING_RATIO = 1.6


def exact_density(position, time: float) -> np.ndarray:
    """The exact density at ``position`` [-] and ``time`` (module docstring)."""
    position = np.asarray(position, dtype=float)
    if time < 0.0:
        raise ValueError(f"exact_density: time must be >= 0, got {time!r}")
    return np.where(position < time / 3.0, (GAMMA + 1.0) / (GAMMA - 1.0), 1.0)


def build_planar(particles: int):
    """The planar Noh problem's `meshfree.Simulation` with ``particles`` cells on [0, 1]
    (module docstring)."""
    import meshfree as mf
    from meshfree.formulations import VariationalSolid

    if not (isinstance(particles, int) and particles >= 20):
        raise ValueError(f"the planar Noh problem takes an integer of at least 20 particles, got {particles!r}")
    spacing = 1.0 / particles
    position = ((np.arange(particles) + 0.5) * spacing)[:, None]
    initial = {"position": position, "velocity": np.full((particles, 1), -1.0), "mass": np.full(particles, spacing),
               "density": 1.0, "smoothing_length": SMOOTHING_RATIO * spacing, "specific_energy": 0.0,
               "deposited_heat": 0.0}
    return mf.Simulation(
        initial=initial, material=mf.materials.LagrangianGas(eos=mf.eos.IdealGasEOS(gamma=GAMMA)),
        geometry=mf.geometry.Planar(dimension=1), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        formulation=VariationalSolid(reference_update=None), boundaries=[mf.boundaries.SymmetryPlane(axis=0)])


def run_planar(particles: int, end_time: float = 0.6) -> dict:
    """Run the planar Noh problem with ``particles`` cells on [0, 1] to ``end_time`` and
    measure it: the L1 error of the density (weighted by the particles' volumes, over the
    whole gas), the mean and spread of the plateau (0.05 < X < 0.8 t/3, past the wall's
    heating error), the shock position (where the density crosses 2.5, the mean of the two
    sides, interpolated between particles), the energy account's error, and whether the
    particles are still in order and inside the wall."""
    simulation = build_planar(particles)
    start = clock.perf_counter()
    simulation.run(end_time, progress=False)
    wall = clock.perf_counter() - start
    state = simulation.state
    x, density = state.position[:, 0], state.density
    volume = state.mass / density
    l1 = float(np.sum(volume * np.abs(density - exact_density(x, end_time))) / np.sum(volume))
    plateau = (x > 0.05) & (x < 0.8 * end_time / 3.0)
    order = np.argsort(x)
    sorted_x, sorted_density = x[order], density[order]
    last = int(np.flatnonzero(sorted_density > 2.5)[-1])
    shock = float(sorted_x[last] + (2.5 - sorted_density[last]) * (sorted_x[last + 1] - sorted_x[last])
                  / (sorted_density[last + 1] - sorted_density[last]))
    return {"particles": particles, "steps": int(state.step), "wall_seconds": wall, "density_l1": l1,
            "plateau_mean": float(density[plateau].mean()), "plateau_spread": float(density[plateau].std()),
            "shock_position": shock, "exact_shock_position": end_time / 3.0,
            "energy_error": float(simulation.energy_account()["error"]),
            "in_order": bool(np.all(np.diff(x) > 0.0)), "least_position": float(x.min())}
