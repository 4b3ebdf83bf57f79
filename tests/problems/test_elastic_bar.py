"""The elastic wave in a bar against d'Alembert's solution."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from meshfree.cli import main
from meshfree.problems import elastic_bar


@given(y=st.floats(0.0, elastic_bar.LENGTH), time=st.floats(0.0, 10e-6))
def test_dalembert_solution_is_two_half_pulses_and_starts_as_the_pulse(y, time):
    speed = 5976.0
    exact = elastic_bar.exact_velocity(np.array([y]), time, speed)[0]
    if time == 0.0:
        assert exact == pytest.approx(elastic_bar.initial_velocity(y))
    # Each half pulse keeps half the amplitude along its characteristic.
    ahead = elastic_bar.exact_velocity(np.array([0.5 * elastic_bar.LENGTH + speed * time]), time, speed)[0]
    assert ahead >= 0.5 * elastic_bar.AMPLITUDE - 1e-12
    assert 0.0 <= exact <= elastic_bar.AMPLITUDE


def test_msph_converges_to_dalembert_at_an_observed_order_above_one_and_a_half():
    errors = []
    for particles in (101, 201, 401):
        summary = elastic_bar.case({"particles": particles})
        assert summary["max_plastic_strain"] == 0.0  # the pulse stays elastic
        assert abs(summary["energy_error"]) < 1e-3
        errors.append(summary["velocity_l2_error"])
    spacing = 1.0 / (np.array([101, 201, 401]) - 1.0)
    order = np.polyfit(np.log(spacing), np.log(errors), 1)[0]
    assert 1.5 < order < 2.5, (errors, order)
    assert errors[-1] < 0.015


def test_sph_is_refused_by_the_total_lagrangian_solid_because_its_reference_is_not_at_rest():
    # docs/performance.md: without first-order consistency the SPH gradient of the reference
    # positions is not the identity, so the unstressed bar would store elastic energy.
    from meshfree.formulations import ReferenceNotAtRest

    with pytest.raises(ReferenceNotAtRest, match=r"SPH cannot drive VariationalSolid: .* at particle \d+ .*not the "
                                                 r"identity \(\|F - I\| = [0-9.e-]+ > 1e-06\)"):
        elastic_bar.build(particles=101, basis="sph")
    for basis in ("msph", "cspm"):
        energy = elastic_bar.build(particles=101, basis=basis).energy_account()
        assert energy["elastic"] < 1e-12 * energy["kinetic"]


def test_the_command_writes_the_error_of_its_configuration(tmp_path, capsys):
    assert main(["elastic-bar", "--particles", "101", "--basis", "cspm", "--quiet", "--output", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    direct = elastic_bar.case({"particles": 101, "basis": "cspm"})
    assert summary["velocity_l2_error"] == pytest.approx(direct["velocity_l2_error"], rel=1e-9)
    assert "relative L2 error" in capsys.readouterr().out
