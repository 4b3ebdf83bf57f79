"""The Taylor impact scene: lattice, configuration, and a reduced run with real assertions."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from meshfree.cli import main
from meshfree.problems import taylor


def test_paper_lattice_has_20_by_191_particles_and_exact_mass():
    points, volumes, spacings = taylor.rod_lattice(3.7975e-3, 37.97e-3, 20)
    assert points.shape == (3820, 2)
    assert spacings[0] == pytest.approx(0.199868e-3, rel=1e-5) and spacings[1] == pytest.approx(0.199842e-3, rel=1e-5)
    assert volumes.sum() == pytest.approx(math.pi * 3.7975e-3**2 * 37.97e-3, rel=1e-12)


def test_table_and_reference_data_are_read():
    assert sorted(taylor.TEST_TABLE) == list(range(1, 13))
    assert taylor.TEST_TABLE[7]["impact_speed_m_s"] == 181.0
    assert taylor.TEST7_REFERENCE["final_length"]["experiment"] == "34.6"


def test_a_solid_scene_carries_stress_and_no_energy_equation():
    simulation = taylor.build(radial_particles=5)
    names = simulation.state.names
    assert {"deviatoric_stress", "plastic_strain", "temperature", "in_contact"} <= names
    assert "specific_energy" not in names


def test_undeformed_length_of_an_undeformed_rod_is_the_whole_rod():
    points, _, _ = taylor.rod_lattice(1.0, 10.0, 5)
    assert taylor.undeformed_length(points, points, 1.0) == pytest.approx(10.0)
    bulged = points.copy()
    bulged[(points[:, 1] < 3.0) & (points[:, 0] == 1.0), 0] *= 1.01
    assert taylor.undeformed_length(points, bulged, 1.0) < 7.5


def test_reduced_taylor_run(tmp_path):
    """A coarse rod (6 radial particles) for 12 us: the face spreads, the rod shortens at
    about the impact speed until the tail wave returns, the tail keeps its speed until the
    elastic wave reaches it (L / C_e = 6.4 us), mass is exact and the plastic work all
    became heat."""
    assert main(["taylor", "--radial-particles", "6", "--end-time", "12e-6", "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert 36.0 < summary["final_length_mm"] < 37.6
    assert 3.9 < summary["max_impact_face_radius_mm"] < 5.0
    assert 0.1 < summary["max_effective_plastic_strain"] < 1.5
    assert 300.0 < summary["max_temperature_K"] < 700.0
    assert 5.0 < summary["tail_velocity_drop_us"] < 7.5
    assert summary["mass_end_kg"] == summary["mass_start_kg"]
    energy = summary["energy"]
    assert energy["heat_J"] == pytest.approx(energy["plastic_work_J"], rel=1e-9)
    assert energy["kinetic_J"] + energy["elastic_J"] + energy["plastic_work_J"] < 1.05 * energy["initial_kinetic_J"]
    history = np.loadtxt(tmp_path / "history.csv", delimiter=",", skiprows=1)
    assert history.shape[1] == 5 and history[-1, 0] == pytest.approx(12.0, rel=1e-6)
    assert (tmp_path / "histories.png").exists()


@pytest.mark.validation
def test_taylor_test_7_with_the_paper_settings(tmp_path):
    """Test 7, 20 x 191 particles, h = 1.5 D, a_cs = 0.3, until the deformation has finished."""
    assert main(["taylor", "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["final_length_mm"] == pytest.approx(34.6, rel=0.02)
    assert summary["max_impact_face_radius_mm"] == pytest.approx(4.75, rel=0.08)
    assert 5.5 < summary["tail_velocity_drop_us"] < 7.0
