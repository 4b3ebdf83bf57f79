"""Test 7 in 3-D: the quarter rod of examples/scenes/taylor_test7_3d.toml against the
axisymmetric rod of examples/scenes/taylor_test7.toml at the same spacing (docs/taylor-3d.md).

What these cannot detect: an error that the 3-D and the axisymmetric runs share (the material,
the anvil's friction, the variational formulation itself: they are the same code but for the
loops and the mirror planes); the validation suite compares test 7 with the experiment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from meshfree.problems.taylor.solid import measures, run_document, run_rod_on_rod, run_scene, scene_document

SCENES = Path(__file__).resolve().parents[2] / "examples" / "scenes"


def _document(name, particles, end_time=None):
    return scene_document(SCENES / name, particles=particles, end_time=end_time)


def test_the_measures_of_a_3d_rod_are_those_of_its_radius_and_axis():
    """A rod turned into (X, Y, Z) by an angle gives the (R, Z) measures of its meridian."""
    rng = np.random.default_rng(0)
    meridian = np.column_stack([rng.uniform(0.0, 5e-3, 200), rng.uniform(0.0, 30e-3, 200)])
    angle = rng.uniform(0.0, 0.5 * np.pi, 200)
    solid = np.column_stack([meridian[:, 0] * np.cos(angle), meridian[:, 0] * np.sin(angle), meridian[:, 1]])
    planar, turned = measures(meridian, meridian), measures(solid, solid)
    assert turned["final_length_mm"] == pytest.approx(planar["final_length_mm"], rel=1e-12)
    assert turned["impact_face_diameter_mm"] == pytest.approx(planar["impact_face_diameter_mm"], rel=1e-12)


def test_a_coarse_quarter_rod_follows_the_axisymmetric_rod_for_ten_microseconds():
    """The reduced variant of the validation below: 8 particles along the radius, 10 us. The
    rod's length agrees within 0.3 % (measured 0.02 %) and the face's largest diameter within
    5 % (measured +3.1 %: a coarse cubic lattice spreads more along its axes); the energy
    closes to 0.5 % (measured +0.04 %). A wrong image sign, a missing term of the 3-D gather
    or a wrong principal stretch changes the length by more (the rod would not be at rest, or
    would gain energy)."""
    solid = run_scene(_document("taylor_test7_3d.toml", 8, end_time=10e-6), "3-D")
    axisymmetric = run_scene(_document("taylor_test7.toml", 8, end_time=10e-6), "axisymmetric")
    shortening = 37.97 - axisymmetric["final_length_mm"]
    assert shortening > 1.0
    assert abs(solid["final_length_mm"] - axisymmetric["final_length_mm"]) < 0.003 * axisymmetric["final_length_mm"]
    assert solid["impact_face_diameter_mm"] == pytest.approx(axisymmetric["impact_face_diameter_mm"], rel=0.05)
    assert abs(solid["energy_error"]) < 5e-3


@pytest.mark.validation
def test_test_7_in_3d_agrees_with_the_axisymmetric_rod_at_the_same_spacing():
    """20 particles along the radius (57 682 in the quarter rod, about 9 minutes on 2 cores),
    to the scenes' stop criterion (about 39 us). Documented (docs/taylor-3d.md): L_f +0.03 %,
    largest D_f +1.2 %, energy error +0.024 %. Asserted: L_f within 0.5 %, the largest D_f within
    2 % (the issue's bound), the energy within 1 %."""
    solid = run_scene(_document("taylor_test7_3d.toml", 20), "3-D")
    axisymmetric = run_scene(_document("taylor_test7.toml", 20), "axisymmetric")
    assert solid["final_length_mm"] == pytest.approx(axisymmetric["final_length_mm"], rel=0.005)
    assert solid["impact_face_diameter_mm"] == pytest.approx(axisymmetric["impact_face_diameter_mm"], rel=0.02)
    assert abs(solid["energy_error"]) < 1e-2


def _rod_on_rod(particles, end_time=None):
    """The two rods, ``particles`` along a radius (2 particles - 1 across the diameter)."""
    return run_rod_on_rod(_document("rod_on_rod_3d.toml", 2 * particles - 1, end_time), "rod_on_rod_3d.toml")


def _smooth_anvil(particles, end_time=None):
    document = _document("taylor_test7_3d.toml", particles, end_time)
    document["boundaries"][2]["friction"] = 0.0
    return run_scene(document, "3-D, smooth anvil")


def test_a_coarse_rod_on_rod_impact_is_the_rod_on_a_smooth_anvil_for_ten_microseconds():
    """The reduced variant of the validation below: 5 particles along the radius, 10 us. Each
    rod's length within 0.5 % of the quarter rod's on a smooth mirrored anvil (measured
    -0.02 %), the two rods' within 0.1 % of each other, momentum zero to round-off, the energy
    (with the contact's) within 1 %, and the faces never cross. A contact force on one body
    alone, or none, fails these."""
    pair = _rod_on_rod(5, end_time=10e-6)
    anvil = _smooth_anvil(5, end_time=10e-6)
    upper, lower = pair["upper rod"]["final_length_mm"], pair["lower rod"]["final_length_mm"]
    assert 37.97 - upper > 1.0
    assert upper == pytest.approx(anvil["final_length_mm"], rel=0.005)
    assert lower == pytest.approx(upper, rel=0.001)
    # No particle of one rod has passed into the other: the contact keeps them apart by more
    # than a quarter of a spacing (R / 4 at 5 radial).
    assert pair["closest_approach_mm"] > 0.25 * 3.7975 / 4
    assert abs(pair["momentum_z"]) < 1e-12 * pair["momentum_scale"]
    assert abs(pair["energy"]["error"]) < 0.01 and pair["energy"]["body contact"] > 0.0


@pytest.mark.validation
def test_rod_on_rod_gives_the_length_of_test_7_on_a_smooth_anvil():
    """8 particles along the radius (21 158 in the two whole rods, about 2 minutes), to the stop
    criterion. Documented (docs/taylor-3d.md): L_f +0.78 % against the quarter rod on a smooth
    mirrored anvil at the same spacing, D_f -3.7 % (the particles of the two faces interlock:
    a particle contact is not smooth), energy error +0.007 %. Asserted: L_f within 1 % (the
    issue's bound), the energy within 1 %, momentum zero to round-off, the faces apart."""
    pair = _rod_on_rod(8)
    anvil = _smooth_anvil(8)
    assert pair["upper rod"]["final_length_mm"] == pytest.approx(anvil["final_length_mm"], rel=0.01)
    assert pair["lower rod"]["final_length_mm"] == pytest.approx(anvil["final_length_mm"], rel=0.01)
    assert abs(pair["energy"]["error"]) < 0.01
    assert pair["closest_approach_mm"] > 0.25 * 3.7975 / 7  # a quarter of a spacing
    assert abs(pair["momentum_z"]) < 1e-12 * pair["momentum_scale"]


def _oblique(particles, end_time=None):
    simulation, initial, _ = run_document(_document("oblique_impact_3d.toml", particles, end_time),
                                          "oblique_impact_3d.toml")
    return simulation, initial


def test_a_coarse_oblique_impact_deforms_the_side_that_strikes_first():
    """The reduced variant: 11 particles across the diameter, 15 us. The rim at X = R strikes
    first, so the plastic work lies on the +X side (its mass-weighted mean X is positive, by
    more than a tenth of the radius); no particle crosses the plane of symmetry Y = 0; the
    energy account closes within 1 %. A tilt of the wrong sense puts the work on the -X side;
    a symmetry plane that does not hold lets particles through it."""
    simulation, _ = _oblique(11, end_time=15e-6)
    state = simulation.state
    work = state.mass * state.plastic_work
    assert np.dot(work, state.position[:, 0]) / work.sum() > 0.1 * 3.7975e-3
    assert state.position[:, 1].min() >= -1e-12
    assert abs(simulation.energy_account()["error"]) < 0.01


@pytest.mark.validation
def test_the_oblique_impact_ends_with_its_energy_accounted():
    """19 particles across the diameter, to the scene's stop (the plastic work settled).
    Documented (docs/taylor-3d.md): 51.9 us, the energy error +0.013 %. Asserted: within 1 %,
    the stop reached before the end time, and the plane of symmetry held."""
    simulation, _ = _oblique(19)
    state = simulation.state
    assert state.time < 100e-6
    assert state.position[:, 1].min() >= -1e-12
    assert abs(simulation.energy_account()["error"]) < 0.01
