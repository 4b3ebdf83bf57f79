"""The Table 1 campaign and the parameter studies, reduced to short coarse runs."""

from __future__ import annotations

import json
import math

import pytest

from meshfree.problems import campaign


def test_reduced_table1_writes_every_output(tmp_path):
    settings = {"radial_particles": 4, "smoothing_ratio": 1.5}
    summary = campaign.table1(tests=(1, 5), settings=settings, end_time=3e-6, output=tmp_path, progress=False)
    assert summary["failed_tests"] == []
    assert summary["paper_max_error_final_length_pct"] == pytest.approx(100 * (9.6 - 9.2) / 9.2)
    for name in ("final_length", "undeformed_length", "impact_face_diameter"):
        assert math.isfinite(summary[f"max_error_{name}_pct"])
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    table = (tmp_path / "table1.md").read_text()
    assert "| 1 |" in table and "| 5 |" in table
    assert (tmp_path / "table1.csv").read_text().startswith("test,status,final_length_computed_mm")
    assert (tmp_path / "parity.png").stat().st_size > 10_000


def test_reduced_study_overlays_the_histories(tmp_path):
    rows = campaign.study("a-cs", values=[0.2, 0.4], radial_particles=4, end_time=3e-6, output=tmp_path, progress=False)
    assert [row["a_cs"] for row in rows] == [0.2, 0.4]
    assert all(row["status"] == "finished" for row in rows)
    assert (tmp_path / "study.png").exists() and "| 0.2 |" in (tmp_path / "study.md").read_text()
    with pytest.raises(ValueError, match="study must be one of"):
        campaign.study("kernel", output=tmp_path)


#: docs/taylor.md, Table 1 at the default settings: per test, the final length's and the face
#: diameter's error against the experiment [%], and L_u with its uncertainty over the window
#: after the stop [mm].
TABLE1_DOCUMENTED = {
    1: (-0.1, 5.6, 2.57, 0.29),
    2: (0.1, 6.4, 5.46, 0.86),
    3: (0.0, 7.1, 5.15, 0.99),
    4: (-0.4, 4.7, 4.9, 0.4),
    5: (-0.4, 6.4, 11.53, 0.66),
    6: (-0.5, 8.6, 10.77, 0.6),
    7: (-0.1, 8.5, 18.09, 0.51),
    8: (-0.6, 5.8, 18.0, 0.49),
    9: (0.0, 13.7, 16.58, 0.43),
    10: (-1.4, 16.6, 16.22, 0.41),
    11: (-0.5, 15.5, 15.06, 0.38),
    12: (0.9, 11.7, 22.87, 0.47),
}


@pytest.mark.validation
def test_table1_campaign_against_the_experiments(tmp_path):
    """All twelve House-Lewis tests at the default settings, no per-test parameter (about 2
    min on 2 cores), against the experiments. The final length within 2 % in every test (the
    aim; documented worst 1.4 %, against the paper's 4.3 %); every energy balance within 0.2 %
    (documented 0.069 %) and every plastic-work gap within 0.1 % of the impact energy
    (documented 0.027 %). Each test's errors are pinned to the documented ones: L_f to +-0.3
    and D_f to +-0.5 percentage points, L_u to twice its uncertainty over the window, so that
    a change that moves any of them is noticed. The face diameter is over-predicted in every
    test, by 4.7-16.6 % (docs/taylor.md: the Johnson-Cook constants of the paper's steel);
    the aim of 6 % is not met, and the test does not pretend it is."""
    summary = campaign.table1(output=tmp_path, progress=False)
    assert summary["failed_tests"] == []
    assert summary["max_abs_energy_error_pct"] <= 0.2
    assert summary["max_error_final_length_pct"] <= 2.0
    import csv

    with (tmp_path / "table1.csv").open() as handle:
        rows = {int(row["test"]): row for row in csv.DictReader(handle)}
    assert sorted(rows) == sorted(TABLE1_DOCUMENTED)
    for test, (length_error, face_error, undeformed, spread) in TABLE1_DOCUMENTED.items():
        row = rows[test]
        assert float(row["final_length_error_pct"]) == pytest.approx(length_error, abs=0.3), test
        assert float(row["impact_face_diameter_error_pct"]) == pytest.approx(face_error, abs=0.5), test
        assert float(row["undeformed_length_computed_mm"]) == pytest.approx(undeformed, abs=max(2 * spread, 0.05)), test
        assert abs(float(row["plastic_work_gap_pct"])) <= 0.1, test


@pytest.mark.parametrize("order, ratios", [(1.0, (1.0, 0.6, 0.45)), (2.0, (1.0, 0.5, 0.25)), (1.5, (1.0, 0.7, 0.33))])
def test_richardson_recovers_the_order_and_limit_of_a_power_law(order, ratios):
    spacings = [0.2 * r for r in ratios]
    values = [5.0 + 3.0 * h**order for h in spacings]
    observed, limit = campaign.richardson(spacings, values)
    assert observed == pytest.approx(order, rel=1e-6)
    assert limit == pytest.approx(5.0, rel=1e-9)
    assert campaign.richardson(spacings, [1.0, 2.0, 1.5]) == (None, None)


def test_richardson_with_uncertainty_brackets_the_order_and_says_when_it_is_not_resolved():
    """A power law of order 2 measured to +- 1e-3: the order range holds 2 and is narrow; the
    same differences with +- 0.1 (larger than the changes, as for L_u's elastic ringing) are not
    resolved and their order range is not bounded."""
    spacings = [0.2, 0.1, 0.05]
    values = [5.0 + 3.0 * h**2 for h in spacings]  # changes 0.09 and 0.0225
    found = campaign.richardson_with_uncertainty(spacings, values, [1e-3] * 3)
    assert found["resolved"] and found["order"] == pytest.approx(2.0, rel=1e-6)
    low, high = found["order_range"]
    assert low < 2.0 < high and high - low < 0.5
    blurred = campaign.richardson_with_uncertainty(spacings, values, [0.1] * 3)
    assert not blurred["resolved"] and blurred["order_range"] == (None, None)
    assert blurred["order"] == pytest.approx(2.0, rel=1e-6)  # the values alone still fit
