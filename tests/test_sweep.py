"""Sweeps on dask: local cluster and external scheduler agree, resume, failures recorded."""

from __future__ import annotations

import json

import pytest

from meshfree.problems import taylor
from meshfree.sweep import load_results, product, run_name, run_sweep

from .sweep_tasks import slow_square, square


def _calls(log):
    return sorted(path.name.split("-")[0] for path in log.iterdir())


def test_product_and_names():
    runs = product(x=[1, 2], y=["a"])
    assert runs == [{"x": 1, "y": "a"}, {"x": 2, "y": "a"}]
    assert run_name(runs[0]) == "x=1,y=a"


def test_interrupted_sweep_resumes_without_repeating_finished_runs(tmp_path):
    log = tmp_path / "log"
    runs = [{"x": x, "log": str(log)} for x in range(4)]
    run_sweep(square, runs[:2], output=tmp_path / "out", progress=False)  # stopped after two
    assert _calls(log) == ["0", "1"]
    records = run_sweep(square, runs, output=tmp_path / "out", progress=False)
    assert _calls(log) == ["0", "1", "2", "3"]  # 0 and 1 were not run again
    assert [r["result"]["square"] for r in records] == [0, 1, 4, 9]
    assert set(load_results(tmp_path / "out")) == {run_name(r) for r in runs}


def test_failing_run_is_recorded_and_the_others_finish(tmp_path):
    log = tmp_path / "log"
    runs = [{"x": x, "log": str(log), "fail_at": 2} for x in range(4)]
    records = run_sweep(square, runs, output=tmp_path / "out", progress=False)
    assert [r["status"] for r in records] == ["finished", "finished", "failed", "finished"]
    assert "ValueError: x = 2 is the failing run" in records[2]["error"]
    stored = json.loads((tmp_path / "out" / "runs" / f"{run_name(runs[2])}.json").read_text())
    assert stored["status"] == "failed" and "Traceback" in stored["traceback"]


def test_external_two_worker_cluster_gives_the_same_table_as_the_default_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    runs = [{"test": test, "radial_particles": 4, "end_time": 3e-6} for test in (1, 7)]
    local = run_sweep(taylor.case, runs, output=tmp_path / "local", progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        remote = run_sweep(taylor.case, runs, output=tmp_path / "remote", scheduler=cluster.scheduler_address, progress=False)
    keys = ("final_length_mm", "impact_face_diameter_mm", "undeformed_length_mm", "max_effective_plastic_strain", "steps")
    for a, b in zip(local, remote):
        assert a["status"] == b["status"] == "finished"
        assert {k: a["result"][k] for k in keys} == {k: b["result"][k] for k in keys}


def test_killed_sweep_resumes_without_repeating_finished_runs(tmp_path):
    """A sweep process killed after its first run finished; the rerun does only the rest."""
    import subprocess
    import sys
    import time
    from pathlib import Path

    log, output, hold = tmp_path / "log", tmp_path / "out", tmp_path / "hold"
    hold.touch()  # runs 1 and 2 wait on it, so the sweep is killed while they are running
    runs = [{"x": x, "log": str(log), "hold": str(hold)} for x in range(3)]
    root = Path(__file__).resolve().parents[1]
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from meshfree.sweep import run_sweep\nfrom tests.sweep_tasks import slow_square\n"
        "run_sweep(slow_square, %r, output=%r, progress=False)\n" % (str(root), runs, str(output))
    )
    process = subprocess.Popen([sys.executable, "-c", code])
    first = output / "runs" / f"{run_name(runs[0])}.json"
    deadline = time.monotonic() + 120
    while not first.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    process.kill()
    process.wait()
    assert first.exists(), "the first run did not finish before the sweep was killed"
    assert len(load_results(output)) == 1
    hold.unlink()
    records = run_sweep(slow_square, runs, output=output, progress=False)
    assert [r["status"] for r in records] == ["finished"] * 3
    assert _calls(log).count("0") == 1  # run 0 was not repeated


def test_a_leftover_temporary_file_and_a_damaged_record_do_not_break_the_resume(tmp_path, capsys):
    log, output = tmp_path / "log", tmp_path / "out"
    runs = [{"x": x, "log": str(log)} for x in range(3)]
    run_sweep(square, runs, output=output, progress=False)
    directory = output / "runs"
    assert not list(directory.glob("*.tmp"))  # the atomic writes left nothing behind
    # What a kill during a write leaves (the temporary file), and a record damaged outside the sweep.
    (directory / f"{run_name(runs[0])}.json.tmp").write_text('{"status": "fin')
    (directory / f"{run_name(runs[1])}.json").write_text('{"status": "finished", "par')
    records = run_sweep(square, runs, output=output, progress=False)
    assert [r["result"]["square"] for r in records] == [0, 1, 4]
    assert _calls(log) == ["0", "1", "1", "2"]  # only the damaged record's run was repeated
    assert f"record {run_name(runs[1])}.json cannot be read" in capsys.readouterr().err


def test_a_code_change_reruns_the_stored_runs_unless_stale_records_are_reused(tmp_path, monkeypatch):
    import meshfree.sweep

    log, output = tmp_path / "log", tmp_path / "out"
    runs = [{"x": x, "log": str(log)} for x in range(2)]
    first = run_sweep(square, runs, output=output, progress=False)
    assert first[0]["code_version"] == meshfree.sweep.code_version()
    monkeypatch.setattr(meshfree.sweep, "code_version", lambda: "0.0.0+another")
    run_sweep(square, runs, output=output, progress=False, reuse_stale=True)
    assert _calls(log) == ["0", "1"]
    run_sweep(square, runs, output=output, progress=False)
    assert _calls(log) == ["0", "0", "1", "1"]


def test_failed_runs_are_kept_unless_retried(tmp_path):
    log, output = tmp_path / "log", tmp_path / "out"
    runs = [{"x": x, "log": str(log), "fail_at": 1} for x in range(2)]
    run_sweep(square, runs, output=output, progress=False)
    run_sweep(square, runs, output=output, progress=False)
    assert _calls(log) == ["0", "1"]
    records = run_sweep(square, runs, output=output, progress=False, retry_failed=True)
    assert _calls(log) == ["0", "1", "1"] and records[1]["status"] == "failed"


def test_a_run_interrupted_with_its_sweep_continues_from_its_own_checkpoint(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from meshfree import checkpoints

    runs = [{"test": 7, "radial_particles": 6, "end_time": 8e-6}]
    output = tmp_path / "out"
    code = ("from meshfree.sweep import run_sweep\nfrom meshfree.problems import taylor\n"
            "run_sweep(taylor.case, %r, output=%r, progress=False, checkpoint_every=1e-6)\n" % (runs, str(output)))
    process = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    own = output / "checkpoints" / run_name(runs[0])
    deadline = time.monotonic() + 300
    while len(checkpoints.checkpoint_files(own)) < 2:
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    os_kill_group(process, signal.SIGKILL)
    assert not load_results(output)
    resumed = run_sweep(taylor.case, runs, output=output, progress=False, checkpoint_every=1e-6)[0]
    assert resumed["status"] == "finished", resumed.get("error")
    assert resumed["result"]["restarted_from_step"] > 0
    assert not own.exists()  # removed once the record was written
    alone = run_sweep(taylor.case, runs, output=tmp_path / "alone", progress=False)[0]
    for key in ("final_length_mm", "impact_face_diameter_mm", "steps", "energy_error", "history"):
        assert resumed["result"][key] == alone["result"][key], key


def os_kill_group(process, signal_number):
    """Kill a sweep and its dask workers (one process group)."""
    import os

    os.killpg(process.pid, signal_number)
    process.wait()
