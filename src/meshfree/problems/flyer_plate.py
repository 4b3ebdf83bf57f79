"""A flyer plate of one metal on a target of another, in planar 1-D strain
(``examples/scenes/flyer_plate_1d.toml``, docs/flyer-plate.md): the stress of the plane shock
transmitted into the target against the impedance-match solution of the two materials.

**The impedance match** (e.g. Meyers, Dynamic Behavior of Materials, 1994, section 5.3). A
plane shock into material at rest moving the material at speed u satisfies, with the shock
speed U_s, mass and momentum balance (Rankine-Hugoniot)

    eta = 1 - rho_0 / rho = u / U_s,        sigma = rho_0 U_s u = rho_0 u^2 / eta,

where sigma is the compressive stress along the motion. Behind it the material's own law gives
sigma: the pressure of its Mie-Grueneisen EOS without the thermal term
(`meshfree.eos.MieGruneisen`, restated here from its constants, not called),

    P(eta) = rho_0 c_0^2 eta (1 - Gamma_0 eta / 2) / (1 - s eta)^2,

plus, for an elastic-perfectly plastic solid in uniaxial strain on its plastic branch, two
thirds of its yield stress: sigma = P + 2 Y_0 / 3. The two equations give eta, then sigma, for
each u (`shock_stress`). At the interface the stress and the velocity are continuous: a flyer
at speed V on a target at rest meets it at the u that solves

    sigma_target(u) = sigma_flyer(V - u)                                   (`impedance_match`)

This is a single shock in each plate: the elastic precursor that runs ahead of the plastic
shock (at the Hugoniot elastic limit, about 1.4 GPa in the steel) is left out, and its effect
on the plateau is part of what a comparison measures. ``hydrodynamic=True`` gives the
solution without strength and with the linear Hugoniot sigma = rho_0 (c_0 + s u) u (the
Gamma_0 = 0 limit), for reference.
"""

from __future__ import annotations

import time as clock

import numpy as np
from scipy.optimize import brentq

__all__ = ["shock_stress", "impedance_match", "HugoniotMaterial", "plateau", "run", "WINDOW"]

#: The stretch of the target behind the shock that `run` measures [m]: past its first 1 mm (the
#: contact's start-up) and short of where the shock is at the scene's end time (5.6 mm).
WINDOW = (1e-3, 4e-3)


class HugoniotMaterial:
    """The constants of the impedance match (module docstring): rho_0 [kg/m^3], c_0 [m/s], s,
    Gamma_0 and the yield stress Y_0 [Pa]. ``from_solid`` reads them from a
    `meshfree.materials.Solid` on a Mie-Grueneisen EOS with a constant flow stress."""

    def __init__(self, density, sound_speed, slope, gamma, yield_stress):
        self.density, self.sound_speed, self.slope, self.gamma, self.yield_stress = (
            float(density), float(sound_speed), float(slope), float(gamma), float(yield_stress))

    @classmethod
    def from_solid(cls, material):
        eos, strength = material.eos, material.strength
        if getattr(strength, "hardening_modulus", None) != 0.0:
            raise ValueError(f"the impedance match takes a constant flow stress (linear_hardening with "
                             f"hardening_modulus = 0); {material.name} has {strength!r}")
        return cls(eos.reference_density, eos.bulk_sound_speed, eos.hugoniot_slope, eos.gruneisen_gamma,
                   strength.yield_stress)


def shock_stress(material: HugoniotMaterial, speed: float, *, hydrodynamic: bool = False) -> float:
    """The compressive stress [Pa] behind a plane shock that moves ``material`` at ``speed``
    [m/s] from rest (module docstring)."""
    if speed <= 0.0:
        return 0.0
    rho, c, s = material.density, material.sound_speed, material.slope
    if hydrodynamic:
        return rho * (c + s * speed) * speed
    strength = 2.0 * material.yield_stress / 3.0

    def balance(eta):
        law = rho * c * c * eta * (1.0 - 0.5 * material.gamma * eta) / (1.0 - s * eta) ** 2 + strength
        return law - rho * speed * speed / eta

    limit = (1.0 - 1e-12) / s if s > 0.0 else 1.0 - 1e-12
    eta = brentq(balance, 1e-12, limit, xtol=1e-15, rtol=1e-14)
    return rho * speed * speed / eta


def impedance_match(flyer: HugoniotMaterial, target: HugoniotMaterial, speed: float, *,
                    hydrodynamic: bool = False) -> dict:
    """The interface state of a flyer at ``speed`` [m/s] on a target at rest: the particle speed
    of the target [m/s] and the stress [Pa] (module docstring)."""
    def mismatch(u):
        return (shock_stress(target, u, hydrodynamic=hydrodynamic)
                - shock_stress(flyer, speed - u, hydrodynamic=hydrodynamic))

    u = brentq(mismatch, 0.0, speed, xtol=1e-12, rtol=1e-14)
    return {"particle_speed": u, "stress": shock_stress(target, u, hydrodynamic=hydrodynamic)}


def plateau(position, stress, start, stop) -> dict:
    """The mean, the lowest and the highest of the compressive stress ``-stress`` [Pa] of the
    particles between ``start`` and ``stop`` [m] (a stretch of the plateau behind a shock)."""
    inside = (position >= start) & (position <= stop)
    if not inside.any():
        raise ValueError(f"no particle between {start} and {stop} m")
    values = -np.asarray(stress)[inside]
    return {"mean": float(values.mean()), "lowest": float(values.min()), "highest": float(values.max()),
            "particles": int(inside.sum())}


def run(scene_path, *, spacing: float | None = None) -> dict:
    """Run the flyer-plate scene at ``scene_path`` (``examples/scenes/flyer_plate_1d.toml``:
    a flyer, body 0, on a target, body 1, both starting half a spacing from X = 0) to its end
    time, with both plates at ``spacing`` [m] if given, and measure the stress plateau over
    `WINDOW` of the target and its particle speed against the impedance match."""
    from ..scenes import load_scene

    overrides = {}
    if spacing is not None:
        scene = load_scene(scene_path)
        (flyer_lower,), (target_upper,) = scene.source["bodies"][0]["lower"], scene.source["bodies"][1]["upper"]
        old = scene.source["bodies"][0]["spacing"]
        overrides = {"bodies.0.spacing": spacing, "bodies.1.spacing": spacing,
                     "bodies.0.lower": [flyer_lower + 0.5 * old - 0.5 * spacing], "bodies.0.upper": [-0.5 * spacing],
                     "bodies.1.lower": [0.5 * spacing], "bodies.1.upper": [target_upper - 0.5 * old + 0.5 * spacing]}
    scene = load_scene(scene_path, overrides=overrides)
    simulation = scene.simulation
    state = simulation.state
    speed = float(state.velocity[state.body == 0, 0][0])
    start = clock.perf_counter()
    simulation.run(scene.end_time, progress=False)
    wall = clock.perf_counter() - start
    flyer, target = (HugoniotMaterial.from_solid(material) for material in simulation.material.materials)
    match = impedance_match(flyer, target, speed)
    stress = state.deviatoric_stress[:, 0, 0] - state.pressure
    x = state.position[:, 0]
    in_target = state.body == 1
    measured = plateau(x[in_target], stress[in_target], *WINDOW)
    window = in_target & (x >= WINDOW[0]) & (x <= WINDOW[1])
    particle_speed = float(state.velocity[window, 0].mean())
    return {
        "impact_speed": speed, "match": match,
        "hydrodynamic_match": impedance_match(flyer, target, speed, hydrodynamic=True), "plateau": measured,
        "plateau_relative_to_match": measured["mean"] / match["stress"] - 1.0, "particle_speed": particle_speed,
        "particle_speed_relative_to_match": particle_speed / match["particle_speed"] - 1.0,
        "energy_error": float(simulation.energy_account()["error"]), "particles": int(state.particle_count),
        "steps": int(state.step), "wall_seconds": wall, "position": x, "stress": -stress, "body": np.array(state.body),
    }
