"""The speed-accuracy sweep: its Pareto front, its observed orders, the --quick sweeps of the
four problems, and every row reproduced by the problem's own command."""

from __future__ import annotations

import json
import shlex

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from meshfree.cli import main
from meshfree.problems import taylor, tradeoff


def _row(wall, error, **extra):
    return {"wall_seconds": wall, "error": error, "basis": "msph", "kernel": "revised_gaussian",
            "formulation": "variational", "smoothing_ratio": 1.5, "resolution": 10, **extra}


@given(st.lists(st.tuples(st.floats(1e-3, 1e3), st.floats(1e-6, 1.0)), min_size=1, max_size=40))
def test_the_pareto_front_is_undominated_and_dominates_the_rest(points):
    rows = [_row(wall, error) for wall, error in points]
    front = tradeoff.pareto_front(rows)
    for chosen in front:
        assert not any(row["wall_seconds"] <= chosen["wall_seconds"] and row["error"] < chosen["error"] for row in rows)
    for row in rows:
        assert any(f["wall_seconds"] <= row["wall_seconds"] and f["error"] <= row["error"] for f in front)
    walls = [row["wall_seconds"] for row in front]
    errors = [row["error"] for row in front]
    assert walls == sorted(walls) and errors == sorted(errors, reverse=True)


@given(order=st.floats(0.5, 4.0), constant=st.floats(0.01, 100.0))
def test_observed_order_recovers_a_power_law(order, constant):
    rows = [_row(1.0, constant * (1.0 / (n - 1)) ** order, resolution=n) for n in (11, 21, 41, 81)]
    rows.append(_row(1.0, 1.0, resolution=21, smoothing_ratio=2.0))  # another h: not part of the fit
    measured = tradeoff.observed_order(rows, "taylor")
    assert measured["order"] == pytest.approx(order, rel=1e-6)
    assert measured["resolutions"] == [11, 21, 41, 81]


def test_an_unknown_problem_is_refused():
    with pytest.raises(ValueError, match="problem must be one of"):
        tradeoff.runs_of("gas")


def _reproduce(row, directory):
    """Run the row's own command; return the summary it writes."""
    argv = shlex.split(row["command"])[1:] + ["--output", str(directory)]
    if argv[0] != "derivatives":
        argv.append("--quiet")
    assert main(argv) == 0
    return json.loads((directory / "summary.json").read_text())


def _reported(row, summary):
    """The error a command's summary reports under the row's error name."""
    return summary[{"elastic-bar": "velocity_l2_error", "noh": "l1_density"}.get(row["problem"], row["error_name"])]


@pytest.mark.parametrize("problem", sorted(tradeoff.PROBLEMS))
def test_quick_sweep_writes_its_outputs_and_every_row_is_reproduced(problem, tmp_path):
    output = tmp_path / "sweep"
    assert main(["tradeoff", "--problem", problem, "--quick", "--quiet", "--output", str(output)]) == 0
    rows = tradeoff.read_csv(output / "tradeoff.csv")
    summary = json.loads((output / "summary.json").read_text())
    assert (output / "tradeoff.png").stat().st_size > 10_000
    assert set(tradeoff.COLUMNS) <= set(rows[0])
    runs = tradeoff.runs_of(problem, quick=True)
    assert summary["runs"] == len(runs) and not summary["failed"]
    names = {row["error_name"] for row in rows}
    assert names == set(tradeoff.PROBLEMS[problem].errors)
    for name, measure in summary["errors"].items():
        front = measure["pareto_front"]
        assert front and all(a["wall_seconds"] <= b["wall_seconds"] and a["error"] > b["error"]
                             for a, b in zip(front, front[1:]))
    # Every row again from the problem's own command, to 1 %.
    by_command = {}
    for index, row in enumerate(rows):
        if row["command"] not in by_command:
            by_command[row["command"]] = _reproduce(row, tmp_path / f"row{index}")
    if problem == "taylor":
        finest = by_command[next(row["command"] for row in rows if row["resolution"] == 10)]
        measured = taylor.TEST_TABLE[7]
        for row in rows:
            again = by_command[row["command"]]
            key, reference = {"final_length": ("final_length_mm", "final_length_exp_mm"),
                              "face_diameter": ("impact_face_diameter_mm", "impact_face_diameter_exp_mm")}[
                row["error_name"].rsplit("_vs_", 1)[0]]
            target = measured[reference] if row["error_name"].endswith("experiment") else finest[key]
            assert abs(again[key] - target) / target == pytest.approx(row["error"], rel=0.01), row
    else:
        for row in rows:
            assert _reported(row, by_command[row["command"]]) == pytest.approx(row["error"], rel=0.01), row


def test_quick_msph_beats_sph_on_the_derivatives():
    # The documented conclusion in its quick form: at every resolution MSPH's gradient error
    # is the smaller, by more than ten times from n = 20.
    rows = tradeoff.rows_of("derivatives", runs := tradeoff.runs_of("derivatives", quick=True),
                            [{"status": "finished", "result": tradeoff.PROBLEMS["derivatives"].task(run)} for run in runs])
    gradient = {(row["basis"], row["resolution"]): row["error"] for row in rows if row["error_name"] == "gradient_error"}
    for n in (20, 40):
        assert gradient[("msph", n)] * 10 < gradient[("sph", n)]
    assert np.isfinite(list(gradient.values())).all()
