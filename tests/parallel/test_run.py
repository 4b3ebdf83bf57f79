"""A run over several processes gives one process's answers bit for bit (`meshfree.parallel`):
in one process through the same driver, and over MPI on 2 processes (and 3 and 4 in the
validation run) when mpi4py and an MPI library are installed (``pip install 'meshfree[mpi]'``;
CI installs them). The MPI runs start ``mpiexec`` and compare the whole body's fields with
those of `Simulation.run` in this process."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from meshfree.formulations.reference import PAIR_ARRAYS
from meshfree.parallel import DistributedRun, SingleProcess

from . import cases

HERE = Path(__file__).resolve().parent
SCENES = cases.SCENES


def _mpiexec():
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        return None
    local = Path(sys.executable).parent / "mpiexec"
    return str(local) if local.exists() else shutil.which("mpiexec")


MPIEXEC = _mpiexec()
needs_mpi = pytest.mark.skipif(MPIEXEC is None, reason="mpi4py and mpiexec are not installed (meshfree[mpi])")


def _serial(case):
    simulation = cases.build(case)
    simulation.run(cases.CASES[case], progress=False)
    return simulation, cases.fields(simulation)


@pytest.fixture(scope="module")
def serial():
    return {case: _serial(case) for case in cases.CASES}


def _assert_same_fields(expected, got):
    differing = [name for name, values in expected.items() if not np.array_equal(values, got[name])]
    assert not differing, f"fields not bit for bit equal: {differing}"


def test_the_driver_on_one_process_gives_the_answers_of_simulation_run(serial):
    simulation = cases.build("test7")
    run = DistributedRun(simulation, SingleProcess())
    run.run(cases.CASES["test7"], progress=False)
    reference, expected = serial["test7"]
    _assert_same_fields(expected, cases.fields(simulation))
    assert run.partitions == len(reference.workspace.reference_updates) + 1 == 5
    assert run.energy_account() == pytest.approx(reference.energy_account(), rel=1e-12)


def test_the_whole_body_s_pairs_are_not_held_during_a_run_and_are_given_back_after_it():
    """From the first step to the end of a run, the whole simulation holds none of the pairs'
    arrays (each process holds its block, `DistributedRun.pairs`); after a run that raised, as
    after one that ended, they are the whole body's again (after one that ended, equal to
    `Simulation.run`'s: the test above and the MPI runs compare them)."""
    simulation = cases.build("test7")
    run = DistributedRun(simulation, SingleProcess())
    names = PAIR_ARRAYS
    # (the block copies the whole's arrays: a view would keep them alive when the run drops them)
    assert not any(np.shares_memory(getattr(run.pairs, name), getattr(simulation.workspace, name)) for name in names)
    held = []

    def criterion(body):
        held.append([getattr(simulation.workspace, name) is not None for name in names])
        if len(held) == 200:
            raise RuntimeError("stopped by the test")
        return False

    with pytest.raises(RuntimeError, match="stopped by the test"):
        run.run(cases.CASES["test7"], progress=False, stop_when=criterion)
    assert len(held) == 200 and not np.any(held) and simulation.workspace.reference_updates
    for name in names:
        assert np.array_equal(getattr(simulation.workspace, name), getattr(run.pairs, name)), name


def test_blas_runs_on_one_thread_while_a_part_runs():
    """As `Simulation.run` does: OpenBLAS's threads, started by a stop criterion's dot product
    of a part of more than 10 000 particles, spin on the cores after it and stalled the
    compiled loops of every process on the machine (the rod-on-rod scene on 2 processes: 188
    s, against 78 s with BLAS on one thread). The run holds BLAS to one thread and gives the
    setting back. (A machine whose BLAS has one thread already cannot tell.)"""
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads():
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    seen = []

    def criterion(body):
        seen.append(blas_threads())
        return False

    run = DistributedRun(cases.build("test7"), SingleProcess())
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        assert before and set(before) == {2}
        run.run(1.0, max_steps=3, progress=False, stop_when=criterion)
        assert len(seen) == 3 and all(threads == [1] * len(before) for threads in seen)
        assert blas_threads() == before


def _mpi(ranks, *arguments, timeout=600, **options):
    command = [MPIEXEC, "-n", str(ranks), sys.executable, *map(str, arguments)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, **options)


@needs_mpi
@pytest.mark.parametrize("case", sorted(cases.CASES))
def test_two_processes_give_the_answers_of_one_bit_for_bit(serial, case, tmp_path):
    out = tmp_path / "fields.npz"
    result = _mpi(2, HERE / "cases.py", case, out)
    assert result.returncode == 0, result.stderr[-3000:]
    got = dict(np.load(out))
    reference, expected = serial[case]
    _assert_same_fields(expected, got)
    assert int(got["processes"]) == 2
    # (the account's sums are added process by process: equal to 1e-12 of the initial energy)
    assert float(got["energy_error"]) == pytest.approx(reference.energy_account()["error"], rel=1e-9, abs=1e-12)


@needs_mpi
@pytest.mark.parametrize("processes, case, cuts", [
    (2, "gas_piston", 50), (2, "test7", 20),
    # (a part of the 3-D rod, or of either rod of the rod-on-rod test, changes hands again and again)
    pytest.param(3, "test7_3d", 10, marks=pytest.mark.validation),
    pytest.param(3, "rod_on_rod", 10, marks=pytest.mark.validation)])
def test_cutting_the_body_again_every_20_steps_keeps_the_answers_of_one(serial, processes, case, cuts, tmp_path):
    """`LoadBalance`'s rebalance, made at every check (``cases.py CASE OUT rebalance``: 57 cuts
    in the gas piston, whose two parts differ in work, 24 in test 7 between its
    reference updates, 11 and 12 in the 3-D cases on 3 processes): each gathers the whole body
    and cuts it on the costs measured again, and the run still gives one process's fields bit
    for bit."""
    out = tmp_path / "fields.npz"
    result = _mpi(processes, HERE / "cases.py", case, out, "rebalance")
    assert result.returncode == 0, result.stderr[-3000:]
    got = dict(np.load(out))
    _assert_same_fields(serial[case][1], got)
    assert int(got["rebalances"]) >= cuts


def test_a_load_balance_that_is_not_one_is_refused_by_name():
    with pytest.raises(TypeError, match=r"load_balance must be a meshfree.parallel.LoadBalance or None, got 0.1"):
        DistributedRun(cases.build("test7"), SingleProcess(), load_balance=0.1)


def _run_scene(tmp_path, name, ranks, *options):
    command = ["-m", "meshfree.cli", "run", SCENES / "taylor_test7.toml", "--set", "body.particles=8", "--quiet",
               "--output", tmp_path / name, *options]
    if ranks == 1:
        return subprocess.run([sys.executable, *map(str, command)], capture_output=True, text=True, timeout=600)
    return _mpi(ranks, *command)


@needs_mpi
def test_meshfree_run_on_two_processes_writes_the_outputs_of_one(tmp_path):
    """`mpiexec -n 2 meshfree run` of test 7 to its stop criterion, with a VTK series: the same
    steps, the same final state and byte for byte the same VTK files as one process."""
    options = ("--vtk-every", "10e-6")
    for name, ranks in (("one", 1), ("two", 2)):
        result = _run_scene(tmp_path, name, ranks, *options)
        assert result.returncode == 0, result.stderr[-3000:]
    one, two = (json.loads((tmp_path / name / "summary.json").read_text()) for name in ("one", "two"))
    assert (two["processes"], two["steps"], two["stop_reason"]) == (2, one["steps"], one["stop_reason"])
    assert two["energy_error"] == one["energy_error"]
    # How the run was shared: the first cut and one per reference update (this run makes
    # some), and each process's own work; one process's summary has none of it.
    shared = two["parallel"]
    assert "parallel" not in one and shared["partitions"] >= 2
    assert len(shared["own_work_seconds"]) == 2 and min(shared["own_work_seconds"]) > 0.0
    assert shared["imbalance"] == pytest.approx(max(shared["own_work_seconds"]) / np.mean(shared["own_work_seconds"])
                                                - 1.0)
    _assert_same_fields(dict(np.load(tmp_path / "one" / "final_state.npz")),
                        dict(np.load(tmp_path / "two" / "final_state.npz")))
    files = sorted(path.name for path in (tmp_path / "one" / "vtk").iterdir())
    assert len(files) >= 4 and files == sorted(path.name for path in (tmp_path / "two" / "vtk").iterdir())
    for name in files:
        assert (tmp_path / "one" / "vtk" / name).read_bytes() == (tmp_path / "two" / "vtk" / name).read_bytes()


@needs_mpi
def test_a_killed_process_ends_the_job_and_the_checkpoints_restart_on_any_count(tmp_path):
    """One process of a 2-process run is killed after its second checkpoint: the job ends with
    a message that says a process died, the checkpoints read back (their checksums hold), and
    a restart from the last one on 1 and on 3 processes ends bit for bit where the
    uninterrupted run ends."""
    from meshfree import checkpoints

    options = ("--checkpoint-every", "5e-6")
    result = _run_scene(tmp_path, "whole", 2, *options)
    assert result.returncode == 0, result.stderr[-3000:]
    command = [MPIEXEC, "-n", "2", sys.executable, "-m", "meshfree.cli", "run", str(SCENES / "taylor_test7.toml"),
               "--set", "body.particles=8", "--quiet", "--output", str(tmp_path / "killed"), *options]
    job = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    directory = tmp_path / "killed" / "checkpoints"
    deadline = time.monotonic() + 300
    while len(checkpoints.checkpoint_files(directory)) < 2 if directory.exists() else True:
        assert job.poll() is None, "the run ended before its second checkpoint"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    found = subprocess.run(["pgrep", "-f", f"output {tmp_path / 'killed'}"], capture_output=True, text=True)
    processes = [int(pid) for pid in found.stdout.split()
                 if Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0] == sys.executable.encode()]
    assert len(processes) == 2, found.stdout
    os.kill(processes[-1], signal.SIGKILL)
    stdout, stderr = job.communicate(timeout=120)
    assert job.returncode != 0
    message = stdout + stderr  # (MPICH's launcher writes its report on standard output)
    # Whoever learns of the death first says so: the launcher, or the surviving process, whose
    # next exchange or reduction fails (it then names the call and ends the job).
    launcher = "Killed (signal 9)" in message
    survivor = "CommunicationFailed" in message and "another process of the run has likely died" in message
    assert launcher or survivor, message[-2000:]
    written = checkpoints.checkpoint_files(directory)
    assert len(written) >= 2
    for path in written:
        checkpoints.read(path)  # raises CorruptCheckpoint on a bad checksum
    assert not (tmp_path / "killed" / "final_state.npz").exists()
    expected = dict(np.load(tmp_path / "whole" / "final_state.npz"))
    for name, ranks in (("one", 1), ("three", 3)):
        shutil.copytree(tmp_path / "killed", tmp_path / name)
        result = _run_scene(tmp_path, name, ranks, *options, "--restart", tmp_path / name)
        assert result.returncode == 0, result.stderr[-3000:]
        assert "continuing from" in result.stderr
        _assert_same_fields(expected, dict(np.load(tmp_path / name / "final_state.npz")))


def _taylor(tmp_path, name, ranks):
    command = ["-m", "meshfree.cli", "taylor", "--quiet", "--output", tmp_path / name]
    if ranks == 1:
        return subprocess.run([sys.executable, *map(str, command)], capture_output=True, text=True, timeout=1200)
    return _mpi(ranks, *command, timeout=1200)


@needs_mpi
@pytest.mark.validation
def test_the_main_job_on_four_processes_gives_the_summary_of_one(tmp_path):
    """`mpiexec -n 4 meshfree taylor` (the README's main job, test 7 at the paper's 20 x 191
    particles, the machine's 2 cores oversubscribed) against one process: the same final
    state bit for bit, and the same summary but for the wall time and the sums over the
    particles that the processes add in another order (the momentum check)."""
    for name, ranks in (("one", 1), ("four", 4)):
        result = _taylor(tmp_path, name, ranks)
        assert result.returncode == 0, result.stderr[-3000:]
    _assert_same_fields(dict(np.load(tmp_path / "one" / "final_state.npz")),
                        dict(np.load(tmp_path / "four" / "final_state.npz")))
    one, four = (json.loads((tmp_path / name / "summary.json").read_text()) for name in ("one", "four"))
    assert four["processes"] == 4
    timing = {"wall_seconds", "particle_steps_per_second", "processes", "axial_momentum", "parallel"}
    assert {key: value for key, value in four.items() if key not in timing} == \
        {key: value for key, value in one.items() if key not in timing}
    assert four["axial_momentum"]["relative_mismatch"] == pytest.approx(one["axial_momentum"]["relative_mismatch"],
                                                                       abs=1e-13)


@needs_mpi
@pytest.mark.validation
@pytest.mark.parametrize("scene, options", [("taylor_test7_3d.toml", ["--set", "body.particles=10"]),
                                            ("rod_on_rod_3d.toml", [])])
def test_a_3d_scene_on_two_processes_gives_the_answers_of_one_to_its_stop(scene, options, tmp_path):
    """To its stop criterion, one process and `mpiexec -n 2 meshfree run`: test 7 in 3-D (a
    quarter rod, 10 radial: 6 643 particles, with its reference updates and contact changes),
    and the rod-on-rod scene (two rods of 10 579 particles, cut at their interface, meeting
    through the contact between bodies)."""
    for name, ranks in (("one", 1), ("two", 2)):
        command = ["-m", "meshfree.cli", "run", SCENES / scene, *options, "--quiet", "--output", tmp_path / name]
        result = (subprocess.run([sys.executable, *map(str, command)], capture_output=True, text=True, timeout=1200)
                  if ranks == 1 else _mpi(ranks, *command, timeout=1200))
        assert result.returncode == 0, result.stderr[-3000:]
    _assert_same_fields(dict(np.load(tmp_path / "one" / "final_state.npz")),
                        dict(np.load(tmp_path / "two" / "final_state.npz")))
    one, two = (json.loads((tmp_path / name / "summary.json").read_text()) for name in ("one", "two"))
    assert (two["steps"], two["stop_reason"], two["energy_error"]) == (one["steps"], one["stop_reason"],
                                                                       one["energy_error"])


@needs_mpi
@pytest.mark.validation
@pytest.mark.parametrize("case", ["gas_piston", "rod_on_rod"])
def test_bodies_in_contact_on_three_processes_give_the_answers_of_one(serial, case, tmp_path):
    """The two cases of two bodies meeting through the contact between bodies on 3 processes
    (the machine's 2 cores oversubscribed), so that a body is cut between processes and the
    contact's gathered particles come from more than two of them."""
    out = tmp_path / "fields.npz"
    result = _mpi(3, HERE / "cases.py", case, out)
    assert result.returncode == 0, result.stderr[-3000:]
    got = dict(np.load(out))
    _assert_same_fields(serial[case][1], got)
    assert int(got["processes"]) == 3

