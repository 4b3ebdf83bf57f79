"""The meshfree command."""

from __future__ import annotations

import subprocess
import sys

import pytest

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


@pytest.mark.validation
def test_after_meshfree_compile_the_presets_compile_nothing(tmp_path):
    """On empty caches (numba's and meshfree's own, in a new process), `meshfree compile`
    and then `meshfree taylor`'s whole test 7 and the Noh preset in another process: that one
    compiles no function, so a newcomer who runs `meshfree compile` first waits for nothing
    else. About 70 s. Fails when a loop a preset reaches only late in a run (a reference
    update, say) is left out of `meshfree compile`'s runs."""
    import json
    import os
    import subprocess
    import sys

    environment = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "MESHFREE_CACHE_DIR": str(tmp_path / "meshfree")}
    subprocess.run([sys.executable, "-c", "from meshfree.cli import main; main(['compile'])"], env=environment,
                   check=True, capture_output=True)
    script = ("import json\n"
              "from meshfree.compilation import CompilationMeter\n"
              "from meshfree.problems import noh, taylor\n"
              "with CompilationMeter() as meter:\n"
              "    taylor.run(progress=False)\n"
              "    noh.build().run(0.6, progress=False)\n"
              "print(json.dumps([name for _, name in meter.compiled]))\n")
    done = subprocess.run([sys.executable, "-c", script], env=environment, check=True, capture_output=True, text=True,
                          cwd=tmp_path)
    assert json.loads(done.stdout.strip().splitlines()[-1]) == []


def test_compile_fills_the_cache_and_a_run_announces_compilation_only_when_it_compiles(capsys):
    """`meshfree compile` reports what it compiled (or that all was cached); the meter counts
    a compilation numba makes, and nothing for a cached call."""
    import numba

    from meshfree.compilation import CompilationMeter

    assert main(["compile"]) == 0
    assert "the Taylor (both formulations) and Noh presets ready in" in capsys.readouterr().out

    @numba.njit
    def fresh(x):
        return x + 1.0

    announced = []

    class Stream:
        def write(self, text):
            announced.append(text)

        def flush(self):
            pass

    with CompilationMeter(announce="compiling ...", stream=Stream()) as meter:
        fresh(1.0)
        fresh(2.0)  # compiled once
    assert meter.functions == 1 and meter.seconds > 0.0
    assert [name for _, name in meter.compiled] == [fresh.py_func.__qualname__]
    assert "".join(announced).strip() == "compiling ..."
    assert meter.report().startswith("compiled 1 function in ")


def test_a_scene_override_that_names_no_table_exits_2(tmp_path, capsys):
    import pytest

    scene = tmp_path / "bar.toml"
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples"
    text = (examples / "scenes" / "elastic_bar.toml").read_text()
    scene.write_text(text.replace('material_file = "../materials/', f'material_file = "{examples}/materials/'))
    with pytest.raises(SystemExit) as exit_status:
        main(["run", str(scene), "--set", "boundaries.3.friction=0", "--quiet", "--output", str(tmp_path / "out")])
    assert exit_status.value.code == 2
    assert "boundaries.3.friction = 0: 'boundaries.3' must index one of the 1 tables" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_progress_bar_counts_to_the_stop_criterion(capsys):
    from meshfree.problems import taylor

    taylor.run(radial_particles=5, progress=True)
    bar = capsys.readouterr().err.replace("\r", "\n").splitlines()
    final = [line for line in bar if "meshfree:" in line][-1]
    assert "100%" in final and "to the stop criterion, " in final and ", ," not in final
