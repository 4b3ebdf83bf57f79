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
    with pytest.raises(ValueError, match="no basis named .fem.; installed: cspm, msph, sph"):
        noh.build(basis="fem")
    with pytest.raises(ValueError, match="particles must be at least 10, got 3"):
        noh.build(particles=3)


def _run(tmp_path, *options):
    assert main(["noh", *options, "--output", str(tmp_path), "--quiet"]) == 0
    return json.loads((tmp_path / "summary.json").read_text())


def test_reduced_noh_run(tmp_path):
    """200 particles to t = 0.6 with the defaults (total-Lagrangian MSPH, compression
    viscosity, conservative smoothing): the shock within 0.015 of t/3, the plateau within
    12 % of 16, the gas ahead of the shock moving at -1, mass exact, total energy within 1 %."""
    summary = _run(tmp_path, "--particles", "200")
    assert summary["status"] == "finished" and summary["steps"] > 0
    assert summary["shock_radius"] == pytest.approx(0.2, abs=0.015)
    assert summary["plateau_mean_density"] == pytest.approx(16.0, rel=0.12)
    assert summary["l1_radial_velocity"] < 0.1
    assert summary["mass_end"] == summary["mass_start"]
    assert abs(summary["total_energy_relative_change"]) < 0.01
    header = (tmp_path / "profile.csv").read_text().splitlines()[0]
    assert header == "radius,density,pressure,radial_velocity,specific_energy"
    assert (tmp_path / "noh.png").stat().st_size > 20_000


def test_l1_density_error_falls_with_resolution(tmp_path):
    """Observed order of the L1 density error from 100 to 200 particles: at least 0.7
    (first order is what a shock allows)."""
    coarse = _run(tmp_path / "100", "--particles", "100")["l1_density"]
    fine = _run(tmp_path / "200", "--particles", "200")["l1_density"]
    order = np.log2(coarse / fine)
    print(f"L1 density {coarse:.4f} -> {fine:.4f}: observed order {order:.2f}")
    assert order > 0.7


def test_energy_error_is_the_time_discretisation(tmp_path):
    """Halving the Courant number (0.2 -> 0.1, 200 particles) shrinks the total-energy error
    at an observed order of at least 0.6 in dt: the loss comes from the explicit update."""
    coarse = abs(_run(tmp_path / "c2", "--particles", "200", "--cfl", "0.2")["total_energy_relative_change"])
    fine = abs(_run(tmp_path / "c1", "--particles", "200", "--cfl", "0.1")["total_energy_relative_change"])
    order = np.log2(coarse / fine)
    print(f"energy error {coarse:.2e} -> {fine:.2e}: observed order in dt {order:.2f}")
    assert order > 0.6


def test_paper_configuration_reports_where_it_goes_unstable(tmp_path):
    """The paper's printed configuration (no viscosity): nothing heats the gas on the axis,
    so the particle next to it crosses within a few steps; the command says so and keeps the
    last good state."""
    assert main(["noh", "--particles", "100", "--viscosity", "none", "--output", str(tmp_path), "--quiet"]) == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "unstable" and summary["particle"] == 1
    assert "crossed the axis" in summary["message"]
    assert (tmp_path / "last_good_state.npz").exists()


@pytest.mark.parametrize(
    "option, message",
    [(["--a-cs", "0.9"], "a_cs must be in (0, 0.5], got 0.9"), (["--cfl", "2"], "C_cfl must be in (0, 1], got 2.0"),
     (["--particles", "3"], "particles must be at least 10, got 3")],
)
def test_bad_option_values_are_named_without_a_traceback(tmp_path, capsys, option, message):
    with pytest.raises(SystemExit) as caught:
        main(["noh", *option, "--output", str(tmp_path), "--quiet"])
    assert caught.value.code == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error


def test_pairwise_viscosity_with_the_total_lagrangian_basis_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as caught:
        main(["noh", "--particles", "50", "--viscosity", "monaghan", "--output", str(tmp_path), "--quiet"])
    assert caught.value.code == 2
    assert "MonaghanViscosity (balance) sums over the current neighbour pairs" in capsys.readouterr().err


def test_updated_lagrangian_variant_runs(tmp_path):
    """The updated-Lagrangian form (basis rebuilt every step, continuity-equation density)
    stays available and runs; docs/noh.md reports how far its shock lags."""
    summary = _run(tmp_path, "--particles", "100", "--end-time", "0.1", "--lagrangian", "updated",
                   "--compression-number", "0.1")
    assert summary["status"] == "finished"
    assert summary["mass_end"] == summary["mass_start"]


@pytest.mark.validation
def test_paper_noh_run_against_the_exact_solution(tmp_path):
    """800 particles to t = 0.6 with the defaults (issue criteria): shock within 0.01 of
    0.2, mean density over 0.08 < R < 0.17 within 8 % of 16; the three bases side by side."""
    summaries = {basis: _run(tmp_path / basis, "--basis", basis) for basis in ("msph", "cspm", "sph")}
    for summary in summaries.values():
        for key in ("l1_density", "l1_pressure", "l1_radial_velocity", "l1_specific_energy",
                    "shock_radius", "particles", "steps", "wall_seconds"):
            assert key in summary
    msph = summaries["msph"]
    assert msph["particles"] == 800
    assert msph["shock_radius"] == pytest.approx(0.2, abs=0.01)
    assert msph["plateau_mean_density"] == pytest.approx(16.0, rel=0.08)
    assert msph["mass_end"] == msph["mass_start"]
    assert abs(msph["total_energy_relative_change"]) < 0.01
    # The higher-order basis is the more accurate one.
    assert msph["l1_density"] < summaries["cspm"]["l1_density"] < summaries["sph"]["l1_density"]


def test_a_sweep_case_whose_warm_up_fails_writes_nothing_where_it_runs(tmp_path, monkeypatch):
    """`noh.case` warms the compiled loops with a 10-particle run of the same components;
    this jittered cloud (jitter 0.2, seed 2) is stable at 800 particles but not at 10. The
    warm-up's last good state must not land in the working directory, over a user's own."""
    from meshfree.simulation import SimulationUnstable

    with pytest.raises(SimulationUnstable):
        noh.build(particles=10, jitter=0.2, seed=2, failure_directory=tmp_path / "probe").run(0.6, progress=False)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    result = noh.case({"particles": 800, "jitter": 0.2, "seed": 2})
    assert result["time"] == pytest.approx(0.6, rel=1e-12)
    assert list(work.iterdir()) == []


# ---------------------------------------------------------------------- planar, on a LagrangianGas
def test_the_planar_noh_problem_on_a_lagrangian_gas_meets_the_exact_shock():
    """The reduced variant of the convergence test below: 200 particles. The density's L1 error
    below 0.2 (measured 0.168), the plateau within 1 % of 4 (-0.51 %), the shock within 3 % of
    t/3 (+2.4 %) and the energy account within 1 % (+0.60 %). A gas whose energy were not
    advanced, or advanced at the wrong pressure, would have no plateau of 4 at the jump's
    energy: the exact density follows from the jump conditions alone, not from the code."""
    from meshfree.problems.noh.planar import run_planar

    result = run_planar(200)
    assert result["density_l1"] < 0.2
    assert abs(result["plateau_mean"] / 4.0 - 1.0) < 0.01
    assert abs(result["shock_position"] / result["exact_shock_position"] - 1.0) < 0.03
    assert abs(result["energy_error"]) < 0.01


@pytest.mark.validation
def test_the_planar_noh_problem_converges_at_first_order():
    """100, 200, 400 and 800 particles: the density's L1 error falls at an observed order of
    0.7-1.1 between each two (measured 0.86, 0.91, 0.84: a shock is captured at first order),
    and at 800 the plateau is within 0.5 % of 4 (-0.34 %) and the shock within 1.5 % of t/3
    (+0.9 %). What it cannot detect: the particles nearest the wall change order (the first
    shocked, in the wall's heating error; the plateau's window starts at X = 0.05), which
    nothing here asserts against."""
    import math

    from meshfree.problems.noh.planar import run_planar

    results = [run_planar(particles) for particles in (100, 200, 400, 800)]
    for coarse, fine in zip(results, results[1:]):
        order = math.log(coarse["density_l1"] / fine["density_l1"]) / math.log(fine["particles"] / coarse["particles"])
        assert 0.7 < order < 1.1, order
    finest = results[-1]
    assert abs(finest["plateau_mean"] / 4.0 - 1.0) < 0.005
    assert abs(finest["shock_position"] / finest["exact_shock_position"] - 1.0) < 0.015
