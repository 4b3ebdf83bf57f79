"""The benchmark suite stays runnable: its cases run on small inputs, and the scaling fit
recovers a known exponent and memory slope."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _module(name):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_step_cases_measure_the_small_scenes():
    cases = _module("cases")
    from meshfree.problems import taylor as scene

    taylor = cases.taylor_step("6")
    noh = cases.noh_step("100")
    # The cases measure the scenes they name: test 7's rod on 6 radial particles (spacing
    # R / 5, both ends on the lattice) and 100 Noh particles.
    rod = scene.house_lewis(7)
    assert taylor["particles"] == 6 * (round(rod.length / (0.5 * rod.diameter / 5)) + 1)
    assert noh["particles"] == 100
    for result in (taylor, noh):
        assert np.isfinite(result["step_seconds"]) and result["step_seconds"] > 0.0


def test_scaling_fit_recovers_the_exponent_and_the_memory_per_particle():
    run = _module("run")
    particles = np.array([1e3, 1e4, 1e5, 1e6])
    rows = [{"particles": n, "step_seconds": 2e-7 * n**1.05, "peak_rss_bytes": 2e8 + 1500.0 * n} for n in particles]
    fit = run._scaling_fit(rows)
    assert fit["slope"] == pytest.approx(1.05, rel=1e-9)
    assert fit["bytes_per_particle"] == pytest.approx(1500.0, rel=1e-9)


def test_the_parts_of_the_taylor_step_are_timed_around_the_loops_they_name(monkeypatch, capsys):
    """`taylor_speed.py --parts` wraps every loop it names (a renamed or removed loop fails
    here) and every one of them runs in a step of test 7, on the rod it is given."""
    from meshfree.problems import taylor as scene

    speed = _module("taylor_speed")
    monkeypatch.setattr("sys.argv", ["taylor_speed.py", "--end-time", "0.5e-6", "--parts", "--radial-particles", "6"])
    owners = [speed.owner_of(module, name) for module, name, _ in speed.LOOPS]
    originals = [(owner, attribute, vars(owner)[attribute] if isinstance(owner, type) else getattr(owner, attribute))
                 for owner, attribute in owners]
    try:
        speed.main()
    finally:
        for owner, attribute, function in originals:
            setattr(owner, attribute, function)
    output = capsys.readouterr().out
    rod = scene.house_lewis(7)
    particles = 6 * (round(rod.length / (0.5 * rod.diameter / 5)) + 1)
    assert output.startswith(f"test 7, 6 radial particles, {particles} particles, ")
    rows = {line.split(" | ")[0].lstrip("| "): float(line.split(" | ")[1])
            for line in output.splitlines() if line.startswith("| ") and "---" not in line
            and not line.startswith("| part")}
    for _, _, part in speed.LOOPS:
        assert part in rows
    assert rows["kinematics: Fdot, F, L, rho, h, div U, hourglass sums"] > 0
    assert rows["force gather over the transposed pairs"] > 0
