"""Checkpoints and restart: atomic files, verified contents, runs that continue bitwise."""

from __future__ import annotations

import filecmp
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from meshfree import checkpoints
from meshfree.checkpoints import CheckpointMismatch, CorruptCheckpoint
from meshfree.problems import noh


def _write_three(directory):
    memory = {"list": [1.5, None, "text"], "array": np.arange(6.0).reshape(2, 3), "nested": {"x": np.float64(0.1)}}
    paths = []
    for step in (10, 20, 30):
        fields = {"position": np.full((4, 2), float(step)), "density": np.linspace(1.0, 2.0, 4)}
        paths.append(checkpoints.write(directory, fields=fields, time=step * 1e-3, step=step, memory=memory,
                                       scene={"particles": 4}))
    return paths


def test_a_checkpoint_reads_back_every_bit(tmp_path):
    path = _write_three(tmp_path)[-1]
    checkpoint = checkpoints.read(path)
    assert checkpoint.step == 30 and checkpoint.time == 30e-3 and checkpoint.scene == {"particles": 4}
    assert np.array_equal(checkpoint.fields["position"], np.full((4, 2), 30.0))
    assert checkpoint.memory["list"] == [1.5, None, "text"]
    assert np.array_equal(checkpoint.memory["array"], np.arange(6.0).reshape(2, 3))
    assert checkpoint.memory["nested"]["x"] == 0.1


def test_only_the_newest_are_kept_and_temporary_files_are_ignored(tmp_path):
    for step in range(1, 6):
        checkpoints.write(tmp_path, fields={"density": np.ones(3)}, time=step, step=step, memory={}, scene={}, keep=2)
    (tmp_path / "step-000000009.h5.tmp").write_bytes(b"a checkpoint cut off while it was written")
    assert [path.name for path in checkpoints.checkpoint_files(tmp_path)] == ["step-000000004.h5", "step-000000005.h5"]
    assert checkpoints.latest(tmp_path).step == 5


def test_a_truncated_checkpoint_is_detected_and_the_previous_one_used(tmp_path):
    newest = _write_three(tmp_path)[-1]
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptCheckpoint, match="cannot be read"):
        checkpoints.read(newest)
    reports = []
    checkpoint = checkpoints.latest(tmp_path, scene={"particles": 4}, report=reports.append)
    assert checkpoint.step == 20
    assert len(reports) == 1 and newest.name in reports[0]


def test_flipped_bytes_fail_the_checksum_and_the_previous_one_is_used(tmp_path):
    newest = _write_three(tmp_path)[-1]
    data = bytearray(newest.read_bytes())
    needle = np.full((4, 2), 30.0).tobytes()
    where = data.find(needle)
    assert where > 0  # the field's values are stored contiguously
    data[where + 3] ^= 0xFF
    newest.write_bytes(bytes(data))
    with pytest.raises(CorruptCheckpoint, match="checksum"):
        checkpoints.read(newest)
    assert checkpoints.latest(tmp_path).step == 20


def test_every_checkpoint_corrupt_is_an_error_naming_each(tmp_path):
    for path in _write_three(tmp_path):
        path.write_bytes(b"\0" * 100)
    with pytest.raises(CorruptCheckpoint, match="every checkpoint") as error:
        checkpoints.latest(tmp_path)
    assert str(error.value).count("cannot be read") == 3


def test_another_scene_or_code_version_is_refused(tmp_path, monkeypatch):
    _write_three(tmp_path)
    with pytest.raises(CheckpointMismatch, match="particles: checkpoint 4, now 8"):
        checkpoints.latest(tmp_path, scene={"particles": 8})
    monkeypatch.setattr(checkpoints, "code_version", lambda: "9.9.9+000000000000")
    with pytest.raises(CheckpointMismatch, match="written by meshfree"):
        checkpoints.latest(tmp_path)


def test_memory_that_cannot_be_saved_is_named(tmp_path):
    with pytest.raises(TypeError, match=r"memory\.probe is a function"):
        checkpoints.write(tmp_path, fields={}, time=0.0, step=0, memory={"probe": lambda: 0}, scene={})


def test_a_restored_simulation_continues_bitwise(tmp_path):
    reference = noh.build(particles=200)
    reference.run(0.15, progress=False)
    first = noh.build(particles=200)
    first.run(0.1, progress=False, checkpoint_every=0.03, checkpoint_directory=tmp_path)
    again = noh.build(particles=200)
    checkpoint = checkpoints.latest(tmp_path)
    assert 0.0 < checkpoint.time < 0.1
    again.restore(checkpoint)
    again.run(0.15, progress=False)
    assert again.state.step == reference.state.step
    for name, values in reference.state.arrays.items():
        assert np.array_equal(again.state.arrays[name], values), name
    assert again.energy_account() == reference.energy_account()


def test_restore_refuses_other_callbacks(tmp_path):
    from meshfree.callbacks import KineticEnergyBelow

    simulation = noh.build(particles=200)
    simulation.run(0.02, progress=False, checkpoint_every=0.01, checkpoint_directory=tmp_path)
    with pytest.raises(CheckpointMismatch, match="callbacks"):
        noh.build(particles=200).restore(checkpoints.latest(tmp_path), stop_when=KineticEnergyBelow())


def _killed_then_restarted(command, output, tmp_path):
    """Run ``command`` into ``output``, SIGKILL it once its first checkpoint is on disk, restart
    it; run it again uninterrupted into another directory, which is returned."""
    child = subprocess.Popen(command + ["--output", str(output)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while not checkpoints.checkpoint_files(output / "checkpoints"):
        assert child.poll() is None, child.stderr.read().decode()
        assert time.monotonic() < deadline
        time.sleep(0.002)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert child.returncode == -signal.SIGKILL
    restarted = subprocess.run(command + ["--restart", str(output)], capture_output=True, text=True)
    assert restarted.returncode == 0, restarted.stderr
    assert "continuing from step-" in restarted.stderr
    alone = tmp_path / "uninterrupted"
    subprocess.run(command + ["--output", str(alone)], capture_output=True, text=True, check=True)
    return alone


def test_noh_killed_and_restarted_writes_the_profile_of_an_uninterrupted_run(tmp_path):
    output = tmp_path / "killed"
    command = [sys.executable, "-m", "meshfree.cli", "noh", "--quiet", "--end-time", "0.3", "--checkpoint-every", "0.05"]
    alone = _killed_then_restarted(command, output, tmp_path)
    assert filecmp.cmp(output / "profile.csv", alone / "profile.csv", shallow=False)


def test_taylor_killed_and_restarted_ends_bitwise_as_an_uninterrupted_run(tmp_path):
    output = tmp_path / "killed"
    command = [sys.executable, "-m", "meshfree.cli", "taylor", "--quiet", "--end-time", "6e-6", "--checkpoint-every", "1e-6"]
    alone = _killed_then_restarted(command, output, tmp_path)
    for name in ("history.csv", "final_state.npz"):
        assert filecmp.cmp(output / name, alone / name, shallow=False), name


def test_restart_with_other_options_is_refused_with_exit_status_2(tmp_path):
    output = tmp_path / "run"
    base = [sys.executable, "-m", "meshfree.cli", "noh", "--quiet", "--particles", "200", "--end-time", "0.02"]
    subprocess.run(base + ["--checkpoint-every", "0.005", "--output", str(output)], check=True, capture_output=True)
    other = [arg if arg != "200" else "400" for arg in base]
    result = subprocess.run(other + ["--restart", str(output)], capture_output=True, text=True)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "particles: checkpoint 200, now 400" in result.stderr


@pytest.mark.parametrize("damage", ["truncated", "flipped"])
def test_a_restart_skips_a_damaged_newest_checkpoint_says_so_and_still_ends_as_the_uninterrupted_run(tmp_path, damage):
    base = [sys.executable, "-m", "meshfree.cli", "noh", "--quiet", "--particles", "200", "--end-time", "0.06"]
    output, alone = tmp_path / "run", tmp_path / "alone"
    subprocess.run(base + ["--checkpoint-every", "0.01", "--output", str(output)], check=True, capture_output=True)
    subprocess.run(base + ["--output", str(alone)], check=True, capture_output=True)
    files = checkpoints.checkpoint_files(output / "checkpoints")
    newest = files[-1]
    data = bytearray(newest.read_bytes())
    if damage == "truncated":
        data = data[: len(data) // 3]
    else:
        density = checkpoints.read(newest).fields["density"].tobytes()
        data[data.find(density) + 100] ^= 0x01
    newest.write_bytes(bytes(data))
    (output / "profile.csv").unlink()
    result = subprocess.run(base + ["--restart", str(output)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    reason = "cannot be read" if damage == "truncated" else "fails its checksum"
    assert f"skipping a corrupt checkpoint: {newest}" in result.stderr and reason in result.stderr
    assert f"continuing from {files[-2].name}" in result.stderr
    assert filecmp.cmp(output / "profile.csv", alone / "profile.csv", shallow=False)


def test_a_restart_takes_the_options_the_checkpoint_records(tmp_path):
    """``--restart OUTPUT`` with no scene option typed again continues the recorded scene
    (here 200 particles, not the default 800) to a new end time."""
    output = tmp_path / "run"
    base = [sys.executable, "-m", "meshfree.cli", "noh", "--quiet"]
    subprocess.run(base + ["--particles", "200", "--end-time", "0.02", "--checkpoint-every", "0.005", "--output",
                           str(output)], check=True, capture_output=True)
    result = subprocess.run(base + ["--restart", str(output), "--end-time", "0.03"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "continuing from step-" in result.stderr
    summary = json.loads((output / "summary.json").read_text())
    assert summary["particles"] == 200 and summary["time"] == pytest.approx(0.03)
