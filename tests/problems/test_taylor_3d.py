"""Test 7 in 3-D: the quarter rod of examples/scenes/taylor_test7_3d.toml against the
axisymmetric rod of examples/scenes/taylor_test7.toml at the same spacing (docs/taylor-3d.md).

What these cannot detect: an error that the 3-D and the axisymmetric runs share (the material,
the anvil's friction, the variational formulation itself: they are the same code but for the
loops and the mirror planes); the validation suite compares test 7 with the experiment."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from meshfree.problems.taylor.solid import measures, run_scene

SCENES = Path(__file__).resolve().parents[2] / "examples" / "scenes"


def _document(name, particles, end_time=None):
    path = SCENES / name
    with path.open("rb") as handle:
        document = tomllib.load(handle)
    document["body"]["particles"] = particles
    document["body"]["material_file"] = str((path.parent / document["body"]["material_file"]).resolve())
    document.pop("output", None)
    if end_time is not None:
        document["end_time"] = end_time
        document.pop("stop", None)
    return document


def test_the_measures_of_a_3d_rod_are_those_of_its_radius_and_axis():
    """A rod turned into (X, Y, Z) by an angle gives the (R, Z) measures of its meridian."""
    rng = np.random.default_rng(0)
    meridian = np.column_stack([rng.uniform(0.0, 5e-3, 200), rng.uniform(0.0, 30e-3, 200)])
    angle = rng.uniform(0.0, 0.5 * np.pi, 200)
    solid = np.column_stack([meridian[:, 0] * np.cos(angle), meridian[:, 0] * np.sin(angle), meridian[:, 1]])
    planar, turned = measures(meridian, meridian), measures(solid, solid)
    assert turned["final_length_mm"] == pytest.approx(planar["final_length_mm"], rel=1e-12)
    assert turned["impact_face_diameter_mm"] == pytest.approx(planar["impact_face_diameter_mm"], rel=1e-12)
    assert turned["impact_face_diameter_mean_mm"] <= turned["impact_face_diameter_mm"]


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
