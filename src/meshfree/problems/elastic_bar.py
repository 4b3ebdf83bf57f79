"""A one-dimensional elastic wave in a bar, against d'Alembert's solution: the solid case with
an exact answer.

A strip of 4340 steel, 100 mm long and four spacings wide, is held in uniaxial strain
(`meshfree.boundaries.UniaxialStrain`: no lateral motion) with free ends. It starts
unstressed with the smooth axial velocity pulse

    v_0(Y) = A exp(-((Y - L/2) / w)^2),   A = 1 m/s, w = 8 mm,

far below yield (the stress of each half pulse is rho c A / 2 = 23 MPa). The linear wave
equation u_tt = c^2 u_YY, with the longitudinal speed of uniaxial strain c = sqrt((K + 4 mu /
3) / rho_0) (the sound speed of `meshfree.materials.J2Plasticity`), then has d'Alembert's
solution for zero initial strain (the general solution of the one-dimensional wave equation):

    v(Y, t) = (v_0(Y - c t) + v_0(Y + c t)) / 2,

two half pulses running apart. The run ends at t = 0.3 L / c, before either reaches an end.
The error is the relative L2 norm of the axial velocity over the particles, weighted by
their volumes, in the material coordinate Y (the displacements are 1e-6 of the pulse width):

    e = sqrt(sum V (v - v_exact)^2 / sum V v_exact^2).

The scheme is the default solid one, `meshfree.formulations.VariationalSolid` with its
hourglass and bulk viscosities, as `meshfree taylor` uses it.
"""

from __future__ import annotations

import tempfile
import time as clock

import numpy as np

from .. import plugins
from ..boundaries import UniaxialStrain
from ..dissipation import BulkViscosity, HourglassViscosity
from ..formulations import VariationalSolid
from ..geometry import Planar
from ..materials import JohnsonCook, Material
from ..setups import box_lattice
from ..simulation import Simulation, SimulationUnstable
from ..timestepping import CourantTimeStep

__all__ = ["LENGTH", "PULSE_WIDTH", "AMPLITUDE", "END_FRACTION", "wave_speed", "initial_velocity", "exact_velocity",
           "build", "run", "case"]

LENGTH = 0.1  # L [m]
PULSE_WIDTH = 8e-3  # w [m]
AMPLITUDE = 1.0  # A [m/s]
#: The run ends at this fraction of L / c: the half pulses are then 0.3 L from the centre.
END_FRACTION = 0.3
#: The strip is this many spacings wide.
WIDTH_SPACINGS = 4


def wave_speed(material: Material) -> float:
    """c = sqrt((K + 4 mu / 3) / rho_0), the longitudinal speed in uniaxial strain."""
    eos = material.eos
    return float(np.sqrt((eos.bulk_modulus + 4.0 * material.shear_modulus / 3.0) / eos.reference_density))


def initial_velocity(y) -> np.ndarray:
    """v_0(Y), the pulse at time 0 (module docstring)."""
    return AMPLITUDE * np.exp(-(((np.asarray(y) - 0.5 * LENGTH) / PULSE_WIDTH) ** 2))


def exact_velocity(y, time: float, speed: float) -> np.ndarray:
    """d'Alembert's solution (v_0(Y - c t) + v_0(Y + c t)) / 2."""
    y = np.asarray(y)
    return 0.5 * (initial_velocity(y - speed * time) + initial_velocity(y + speed * time))


def build(*, particles: int = 201, smoothing_ratio: float = 1.5, basis: str = "msph", kernel=None,
          material: Material | None = None, courant_number: float = 0.2, hourglass: float = 0.1,
          failure_directory=".") -> Simulation:
    """The bar with ``particles`` along its length (spacing L / (particles - 1)), h =
    ``smoothing_ratio`` spacings, the registered ``basis`` and ``kernel``, and the variational
    solid with hourglass coefficient ``hourglass``."""
    if not (isinstance(particles, (int, np.integer)) and particles >= 11):
        raise ValueError(f"particles must be an integer of at least 11, got {particles!r}")
    if not (np.isfinite(smoothing_ratio) and smoothing_ratio > 0.0):
        raise ValueError(f"smoothing_ratio (h / spacing) must be positive, got {smoothing_ratio!r}")
    material = material if material is not None else JohnsonCook.low_strength_4340_steel()
    builder = plugins.lookup("basis", basis)
    kernel = "revised_gaussian" if kernel is None else kernel
    if isinstance(kernel, str):
        kernel = plugins.lookup("kernel", kernel)()
    spacing = LENGTH / (particles - 1)
    points, volumes, _ = box_lattice([0.0, 0.0], [WIDTH_SPACINGS * spacing, LENGTH], spacing)
    density = material.eos.reference_density
    velocity = np.zeros_like(points)
    velocity[:, 1] = initial_velocity(points[:, 1])
    initial = {"position": points, "velocity": velocity, "mass": density * volumes,
               "density": np.full(points.shape[0], density), "smoothing_length": smoothing_ratio * spacing,
               **material.internal_fields}
    return Simulation(
        initial=initial, geometry=Planar(dimension=2), basis=builder(kernel=kernel), material=material,
        formulation=VariationalSolid(hourglass=HourglassViscosity(coefficient=hourglass) if hourglass > 0.0 else None,
                                     bulk_viscosity=BulkViscosity()),
        boundaries=[UniaxialStrain(axis=0)], time_step=CourantTimeStep(number=courant_number),
        failure_directory=failure_directory,
    )


def run(*, progress: bool = False, simulation: Simulation | None = None, **scene) -> tuple[Simulation, dict]:
    """Build (``scene`` are the keywords of `build`) and run the bar to 0.3 L / c; return
    the simulation and its summary (the velocity error, the cost and the energy account)."""
    if simulation is None:
        simulation = build(**scene)
    speed = wave_speed(simulation.material)
    reference = simulation.state.position[:, 1].copy()
    volume = simulation.state.mass / simulation.state.density
    end_time = END_FRACTION * LENGTH / speed
    start = clock.perf_counter()
    simulation.run(end_time, progress="us" if progress is True else progress)
    wall = clock.perf_counter() - start
    state = simulation.state
    velocity = simulation.integrator.synchronised_velocity(state)[:, 1]
    exact = exact_velocity(reference, state.time, speed)
    error = float(np.sqrt(np.sum(volume * (velocity - exact) ** 2) / np.sum(volume * exact**2)))
    return simulation, {
        "particles": state.particle_count,
        "steps": state.step,
        "end_time_us": state.time * 1e6,
        "wave_speed_m_s": speed,
        "velocity_l2_error": error,
        "wall_seconds": wall,
        "particle_steps_per_second": state.particle_count * state.step / wall,
        "energy_error": simulation.energy_account()["error"],
        "max_plastic_strain": float(state.plastic_strain.max()),
    }


def case(parameters: dict) -> dict:
    """One bar run as a sweep task: ``parameters`` are keywords of `build`. A run of the
    coarsest bar with the same components goes first, untimed, so that the wall time is the
    run's own and not that of loading the compiled loops; it writes nothing where the run
    writes."""
    # The warm-up's own fate (too few particles for the basis, say) says nothing about the
    # run; a state it leaves when it fails goes to a scratch directory, not over the user's.
    with tempfile.TemporaryDirectory() as scratch:
        try:
            run(**{**parameters, "particles": 11, "failure_directory": scratch})
        except (SimulationUnstable, ValueError):
            pass
    return run(**parameters)[1]
