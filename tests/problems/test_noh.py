"""The cylindrical Noh problem: exact solution, analysis, and the paper's run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from meshfree.cli import main
from meshfree.problems import noh


@given(time=st.floats(0.01, 2.0))
def test_exact_solution_jumps_and_conserves_mass(time):
    shock = time / 3.0
    inside = noh.exact_solution(np.array([0.5 * shock]), time)
    outside = noh.exact_solution(np.array([1.5 * shock]), time)
    assert inside["density"][0] == 16.0 and inside["pressure"][0] == pytest.approx(16 / 3)
    assert inside["radial_velocity"][0] == 0.0 and inside["specific_energy"][0] == 0.5
    assert outside["density"][0] == pytest.approx(1 + time / (1.5 * shock))
    assert outside["pressure"][0] == 0.0 and outside["radial_velocity"][0] == -1.0
    # The mass inside the shock came from radius shock + t: 16 pi R_s^2 = pi (R_s + t)^2.
    assert 16.0 * shock**2 == pytest.approx((shock + time) ** 2)
    # Rankine-Hugoniot: P = (gamma - 1) rho e behind the shock.
    assert inside["pressure"][0] == pytest.approx((noh.GAMMA - 1) * 16.0 * 0.5)


def test_shock_radius_and_l1_error_of_the_exact_profile():
    radius = np.linspace(0.0, 1.0, 2001)
    exact = noh.exact_solution(radius, 0.6)
    assert noh.shock_radius(radius, exact["density"]) == pytest.approx(0.2, abs=1e-3)
    assert noh.l1_error(radius, exact["density"], exact["density"]) == 0.0
    shifted = noh.exact_solution(radius, 0.63)["density"]
    assert noh.l1_error(radius, shifted, exact["density"]) > 0.1


def test_bad_problem_parameters_are_named():
    with pytest.raises(ValueError, match="basis must be one of"):
        noh.build(basis="fem")
    with pytest.raises(ValueError, match="particles must be at least 10, got 3"):
        noh.build(particles=3)


def test_reduced_noh_run_with_mirror_particles(tmp_path):
    """200 particles to t = 0.1 with mirror particles at the axis and the compression limit
    on the time step: the shock has left the axis at about the exact speed, the gas ahead of
    it is undisturbed, mass is exact and total energy is kept within 1 %."""
    assert main(["noh", "--particles", "200", "--end-time", "0.1", "--mirror", "--compression-number", "0.1",
                 "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert summary["shock_radius"] == pytest.approx(0.1 / 3, abs=0.015)
    assert summary["l1_radial_velocity"] < 0.01
    assert summary["mass_end"] == summary["mass_start"]
    assert abs(summary["total_energy_relative_change"]) < 0.01
    header = (tmp_path / "profile.csv").read_text().splitlines()[0]
    assert header == "radius,density,pressure,radial_velocity,specific_energy"
    assert (tmp_path / "noh.png").stat().st_size > 20_000


def test_paper_configuration_reports_where_it_goes_unstable(tmp_path):
    """The paper's settings (no mirror, no compression limit): the particle next to the axis
    crosses it within a few steps; the command says so and keeps the last good state."""
    assert main(["noh", "--particles", "100", "--output", str(tmp_path), "--quiet"]) == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "unstable" and summary["particle"] == 1
    assert (tmp_path / "last_good_state.npz").exists()
