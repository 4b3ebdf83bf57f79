"""A solid piston driving a shock into a gas, in planar 1-D strain
(``examples/scenes/gas_piston_1d.toml``, docs/gas-piston.md): a solid body and a gas body
(`meshfree.materials.LagrangianGas`) in one scene, meeting through a Hertz contact. The plateau
behind the shock in the gas is compared with the exact solution of the piston problem.

**The piston problem.** A piston that moves at constant speed u into an ideal gas at rest
(density rho_0, pressure P_0, sound speed c_0 = sqrt(gamma P_0 / rho_0)) drives a single shock
ahead of it, behind which the gas moves with the piston. The jump conditions of mass, momentum
and energy across a shock of speed U_s (Rankine-Hugoniot; e.g. Courant & Friedrichs 1948,
Supersonic Flow and Shock Waves, chapter III) with the gas moving at u behind it give

    U_s = a + sqrt(a^2 + c_0^2),   a = (gamma + 1) u / 4,
    rho = rho_0 U_s / (U_s - u),   P = P_0 + rho_0 U_s u                          (`piston_shock`)

(the positive root of rho_0 U_s^2 - rho_0 (gamma + 1) u U_s / 2 - gamma P_0 = 0, which the
momentum balance and the ideal gas's Hugoniot give together). The steel piston of the scene is
not rigid: the gas's pressure slows it by about 0.1 % over the run, and the comparison takes
its initial speed, so that bias is part of what it measures.
"""

from __future__ import annotations

import math
import time as clock

import numpy as np

__all__ = ["piston_shock", "run", "WINDOW_FRACTIONS"]

#: The stretch of the shocked gas that `run` measures, as fractions of the distance from the
#: piston's face to the exact shock position at the end time: past the contact's start-up and
#: short of the shock's own width.
WINDOW_FRACTIONS = (0.25, 0.75)


def piston_shock(speed: float, density: float, pressure: float, gamma: float) -> dict:
    """The shock that a piston at ``speed`` [m/s] drives into an ideal gas of ``gamma`` at rest
    at ``density`` [kg/m^3] and ``pressure`` [Pa] (module docstring): its speed, and the
    density, pressure and specific internal energy P / ((gamma - 1) rho) behind it."""
    for name, value in (("speed", speed), ("density", density), ("pressure", pressure)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"piston_shock: {name} must be positive and finite, got {value!r}")
    if not gamma > 1.0:
        raise ValueError(f"piston_shock: gamma must exceed 1, got {gamma!r}")
    a = 0.25 * (gamma + 1.0) * speed
    shock_speed = a + math.sqrt(a * a + gamma * pressure / density)
    behind_density = density * shock_speed / (shock_speed - speed)
    behind_pressure = pressure + density * shock_speed * speed
    return {"shock_speed": shock_speed, "density": behind_density, "pressure": behind_pressure,
            "specific_energy": behind_pressure / ((gamma - 1.0) * behind_density)}


def run(scene_path, *, spacing: float | None = None, overrides=None) -> dict:
    """Run the piston scene at ``scene_path`` (``examples/scenes/gas_piston_1d.toml``: a solid
    piston, body 0, ending half a spacing before X = 0, and a gas at rest, body 1, from half a
    spacing after it) to its end time, with both bodies at ``spacing`` [m] if given, and
    measure the gas behind the shock against `piston_shock` over `WINDOW_FRACTIONS`.
    ``overrides`` (dotted key -> value, as ``meshfree run --set``) change the scene further."""
    from ..scenes import load_scene

    extra, overrides = overrides, {}
    if spacing is not None:
        scene = load_scene(scene_path)
        (piston_lower,), (gas_upper,) = scene.source["bodies"][0]["lower"], scene.source["bodies"][1]["upper"]
        old = scene.source["bodies"][0]["spacing"]
        overrides = {"bodies.0.spacing": spacing, "bodies.1.spacing": spacing,
                     "bodies.0.lower": [piston_lower + 0.5 * old - 0.5 * spacing], "bodies.0.upper": [-0.5 * spacing],
                     "bodies.1.lower": [0.5 * spacing], "bodies.1.upper": [gas_upper + 0.5 * old - 0.5 * spacing]}
    scene = load_scene(scene_path, overrides={**overrides, **dict(extra or {})})
    simulation = scene.simulation
    state = simulation.state
    gas_material = simulation.material.materials[1]
    in_gas = state.body == 1
    speed = float(state.velocity[state.body == 0, 0][0])
    density = float(state.density[in_gas][0])
    pressure = float(state.pressure[in_gas][0])
    exact = piston_shock(speed, density, pressure, gas_material.eos.gamma)
    gas_energy_before = float(np.dot(state.mass[in_gas], state.specific_energy[in_gas]))
    start = clock.perf_counter()
    simulation.run(scene.end_time, progress=False)
    wall = clock.perf_counter() - start
    account = simulation.energy_account()
    # What the piston gave the gas: the gas's kinetic and internal energy gained [J].
    work_on_gas = float(0.5 * np.dot(state.mass[in_gas], state.velocity[in_gas, 0] ** 2)
                        + np.dot(state.mass[in_gas], state.specific_energy[in_gas]) - gas_energy_before)
    x = state.position[:, 0]
    face = float(x[state.body == 0].max())
    front = exact["shock_speed"] * state.time
    lower, upper = (face + fraction * (front - face) for fraction in WINDOW_FRACTIONS)
    window = in_gas & (x >= lower) & (x <= upper)
    if not window.any():
        raise ValueError(f"no gas particle between {lower} and {upper} m")
    pressures = state.pressure[window]
    # The shock: the farthest gas particle at more than the mean of the two sides' pressures.
    shocked = in_gas & (state.pressure > 0.5 * (pressure + exact["pressure"]))
    shock_position = float(x[shocked].max()) if shocked.any() else float("nan")
    return {
        "piston_speed": speed, "exact": exact, "window": (lower, upper), "window_particles": int(window.sum()),
        "pressure": {"mean": float(pressures.mean()), "lowest": float(pressures.min()),
                     "highest": float(pressures.max())},
        "pressure_relative_to_exact": float(pressures.mean()) / exact["pressure"] - 1.0,
        "density_relative_to_exact": float(state.density[window].mean()) / exact["density"] - 1.0,
        "gas_speed_relative_to_piston": float(state.velocity[window, 0].mean()) / speed - 1.0,
        "shock_position": shock_position, "exact_shock_position": front,
        "shock_position_relative_to_exact": shock_position / front - 1.0,
        "final_piston_speed": float(state.velocity[state.body == 0, 0].mean()),
        "energy_error": float(account["error"]), "energy_error_joules": float(account["total"] - account["initial"]),
        "work_on_gas": work_on_gas, "particles": int(state.particle_count),
        "steps": int(state.step), "wall_seconds": wall, "position": np.array(x), "pressure_field": np.array(state.pressure),
        "body": np.array(state.body),
    }
