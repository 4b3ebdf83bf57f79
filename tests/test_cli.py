"""The meshfree command."""

from __future__ import annotations

import subprocess
import sys

import meshfree
from meshfree.cli import main


def test_info_lists_version_and_every_registered_component(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert f"meshfree {meshfree.__version__}" in out
    for name in ("revised_gaussian", "wendland_c4", "msph", "cspm", "sph"):
        assert name in out
    assert "wendland_c6" in out and "[meshfree-wendland-c6]" in out


def test_console_script_is_installed():
    result = subprocess.run([sys.executable, "-m", "meshfree.cli", "info"], capture_output=True, text=True, check=True)
    assert "kernel (meshfree.kernels)" in result.stdout


def test_demo_reports_orders_and_cost_and_writes_a_figure(capsys, tmp_path):
    assert main(["demo", "--resolutions", "8", "16", "--repeats", "1", "--output", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "MSPH in 2-D" in out and "CSPM in 2-D" in out and "SPH in 2-D" in out
    assert "particles/s" in out
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
