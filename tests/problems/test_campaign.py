"""The Table 1 campaign and the parameter studies, reduced to short coarse runs."""

from __future__ import annotations

import json
import math

import pytest

from meshfree.problems import campaign


def test_reduced_table1_writes_every_output(tmp_path):
    settings = {"radial_particles": 4, "smoothing_ratio": 1.5, "a_cs": 0.2}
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


@pytest.mark.validation
def test_table1_campaign_is_at_least_as_close_to_the_experiments_as_the_paper(tmp_path):
    """All twelve House-Lewis tests with Table 1's settings (about 15 min on 2 cores). The
    paper's worst errors against the experiment are 4.3 % in final length and 9.0 % in
    impact-face diameter; the undeformed length is reported, not asserted (docs/taylor.md)."""
    summary = campaign.table1(output=tmp_path, progress=False)
    assert summary["failed_tests"] == []
    assert summary["max_error_final_length_pct"] <= 4.3
    assert summary["max_error_impact_face_diameter_pct"] <= 9.0
