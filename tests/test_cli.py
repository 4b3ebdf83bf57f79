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


def test_plot_makes_the_standard_figures_of_finished_runs_as_png_and_pdf(tmp_path, capsys):
    noh_run, taylor_run = tmp_path / "noh", tmp_path / "taylor"
    assert main(["noh", "--particles", "100", "--end-time", "0.1", "--quiet", "--output", str(noh_run)]) == 0
    assert main(["taylor", "--radial-particles", "6", "--end-time", "3e-6", "--quiet", "--output", str(taylor_run)]) == 0
    capsys.readouterr()
    expected = {noh_run: ["noh"], taylor_run: ["histories", "final_state"]}
    for directory, names in expected.items():
        assert main(["plot", str(directory)]) == 0
        for name in names:
            png, pdf = directory / "figures" / f"{name}.png", directory / "figures" / f"{name}.pdf"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
            assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 5_000
    assert main(["plot", str(taylor_run), "--formats", "svg"]) == 0
    assert (taylor_run / "figures" / "histories.svg").read_text().lstrip().startswith("<?xml")
