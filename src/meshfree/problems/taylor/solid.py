"""The Taylor rod in 3-D (docs/taylor-3d.md): its measures from the particles' positions, and
one run of a scene file beside the axisymmetric rod at the same spacing.

The rod's axis is the line X = Y = 0 along Z, the anvil the plane Z = 0, as in the scene
``examples/scenes/taylor_test7_3d.toml`` (a quarter of the rod, X, Y >= 0, with planes of
symmetry at X = 0 and Y = 0). The radius of a particle is ``hypot(X, Y)``.

The impact-face diameter of a 3-D rod depends on the direction it is measured in: a cubic
lattice spreads more along its axes than between them, and the rim of a rod cut from it is a
staircase. `measures` gives it both ways: the largest diameter (``impact_face_diameter_mm``,
over every direction, as the axisymmetric measure is over its one), and the mean over ten
directions 0-90 degrees of the largest radius in each (``impact_face_diameter_mean_mm``, as
a caliper turned round the rod would average it).
"""

from __future__ import annotations

import time as clock

import numpy as np

__all__ = ["measures", "DIRECTIONS", "scene_document", "run_document", "run_scene", "run_figures", "run_rod_on_rod"]

#: The directions [degrees from X] of the azimuthal mean of the face diameter, and the half
#: width of the sector of each.
DIRECTIONS = np.arange(0.0, 91.0, 10.0)
SECTOR = 5.0


def _radius_axial(position):
    if position.shape[1] == 3:
        return np.hypot(position[:, 0], position[:, 1]), position[:, 2]
    return position[:, 0], position[:, 1]


def measures(position, initial_position) -> dict:
    """L_f (the rod's extent along Z), the largest diameter of the end that started in the
    lower half of the rod and, in 3-D, its mean over `DIRECTIONS` (module docstring), in mm.
    ``position`` is (n, 3), or (n, 2) (R, Z) for an axisymmetric rod (whose two diameters are
    the same)."""
    radius, axial = _radius_axial(position)
    _, initial_axial = _radius_axial(initial_position)
    lower = initial_axial <= 0.5 * (initial_axial.min() + initial_axial.max())
    largest = float(2e3 * radius[lower].max())
    result = {"final_length_mm": float(1e3 * np.ptp(axial)), "impact_face_diameter_mm": largest,
              "impact_face_diameter_mean_mm": largest}
    if position.shape[1] == 3:
        angle = np.degrees(np.arctan2(position[:, 1], position[:, 0]))
        per_direction = []
        for direction in DIRECTIONS:
            chosen = lower & (np.abs(angle - direction) <= SECTOR)
            if chosen.any():
                per_direction.append(float(2e3 * radius[chosen].max()))
        result["impact_face_diameter_mean_mm"] = float(np.mean(per_direction))
        result["impact_face_diameter_by_direction_mm"] = per_direction
    return result


def run_scene(document: dict, name: str, *, progress: bool = False) -> dict:
    """Build the scene ``document`` (`meshfree.scenes.build_scene`), run it to its stop
    criterion (or its end time), and return its measures with the particle count, the steps,
    the wall time [s], particle-steps per second and the energy account's error."""
    simulation, initial, wall = run_document(document, name, progress=progress)
    state = simulation.state
    account = simulation.energy_account()
    return {
        **measures(state.position, initial), **run_figures(state, wall),
        "energy_error": float(account["error"]), "reference_updates": len(simulation.workspace.reference_updates),
        "final_position": state.position, "initial_position": initial,
    }


def scene_document(path, *, particles: int | None = None, end_time: float | None = None) -> dict:
    """The scene file at ``path`` as a mapping for an in-process run: each body's
    ``material_file`` made absolute (so that the mapping builds from any directory), its
    ``[output]`` dropped, ``particles`` (if given) set in every body, and with ``end_time`` (if
    given) that end time in place of the scene's stop criterion."""
    import tomllib
    from pathlib import Path

    path = Path(path)
    with path.open("rb") as handle:
        document = tomllib.load(handle)
    for body in document["bodies"] if "bodies" in document else [document["body"]]:
        if "material_file" in body:
            body["material_file"] = str((path.parent / body["material_file"]).resolve())
        if particles is not None:
            body["particles"] = particles
    document.pop("output", None)
    if end_time is not None:
        document["end_time"] = end_time
        document.pop("stop", None)
    return document


def run_document(document: dict, name: str, *, progress: bool = False):
    """Build the scene ``document`` (`meshfree.scenes.build_scene`) and run it to its stop
    criterion, or its end time; returns the simulation, the initial positions and the wall
    time of the run [s]."""
    from ...scenes import build_scene

    scene = build_scene(document, name=name)
    simulation = scene.simulation
    initial = np.array(simulation.state.position)
    start = clock.perf_counter()
    simulation.run(scene.end_time, progress=progress, stop_when=scene.stop_when())
    return simulation, initial, clock.perf_counter() - start


def run_figures(state, wall: float) -> dict:
    """The particle count, the steps, the end time [us], the wall time [s] and particle-steps
    per second of a run that took ``wall`` seconds to reach ``state``."""
    return {"particles": int(state.particle_count), "steps": int(state.step), "end_time_us": float(state.time * 1e6),
            "wall_seconds": wall, "particle_steps_per_second": state.particle_count * state.step / wall}


def run_rod_on_rod(document: dict, name: str, *, progress: bool = False) -> dict:
    """Build and run the rod-on-rod scene ``document`` (``examples/scenes/rod_on_rod_3d.toml``:
    body 0 above Z = 0 moving down, body 1 below moving up) to its stop criterion (or its end
    time); return each rod's measures (the lower one seen mirrored, so that its measures are
    those of a rod on Z = 0), the drift of the interface (the mean of the two faces' extreme
    Z), the closest approach of two particles of different rods (a fraction of a spacing where
    the contact holds them apart; near zero where one rod's particles have passed into the
    other), the momentum along Z against the sum of |m U_Z|, the energy account and the run's
    figures."""
    simulation, initial, wall = run_document(document, name, progress=progress)
    state = simulation.state
    upper, lower = state.body == 0, state.body == 1
    mirror = np.array([1.0, 1.0, -1.0])
    return {
        "upper rod": measures(state.position[upper], initial[upper]),
        "lower rod": measures(state.position[lower] * mirror, initial[lower] * mirror),
        "interface_drift_mm": float(1e3 * 0.5 * (state.position[upper, 2].min() + state.position[lower, 2].max())),
        "closest_approach_mm": _closest_approach(state.position[upper], state.position[lower]) * 1e3,
        "momentum_z": float((state.mass * state.velocity[:, 2]).sum()),
        "momentum_scale": float((state.mass * np.abs(state.velocity[:, 2])).sum()),
        "energy": simulation.energy_account(), **run_figures(state, wall),
        "final_position": state.position, "body": np.array(state.body),
    }


def _closest_approach(first, second) -> float:
    """The smallest distance [m] between a point of ``first`` and a point of ``second``."""
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(second).query(first)
    return float(distance.min())
