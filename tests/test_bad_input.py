"""Bad input: every case exits with status 2 and one message naming the value and what is
allowed, without a traceback, and loses nothing already written. The messages are those of
the table in docs/bad-input.md, which this module checks line by line."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from meshfree.cli import main

ROOT = Path(__file__).resolve().parents[1]
STEEL = ROOT / "examples" / "materials" / "steel_4340_low_strength.toml"
TABLE = (ROOT / "docs" / "bad-input.md").read_text()

#: Material files with one thing wrong: name -> (text replaced, replacement); None writes the
#: replacement as the whole file.
MATERIAL_FILES = {
    "negative.toml": ("shear_modulus = 82.9e9", "shear_modulus = -82.9e9"),
    "text_value.toml": ("shear_modulus = 82.9e9", 'shear_modulus = "big"'),
    "unknown_key.toml": ("yield_stress = 792e6", "yield_strength = 792e6"),
    "unknown_kind.toml": ('kind = "johnson_cook"', 'kind = "johnson_cooks"'),
    "unknown_eos.toml": ('kind = "linear_bulk"', 'kind = "linear_bulks"'),
    "melt_below_room.toml": ("melt_temperature = 1293.0", "melt_temperature = 200.0"),
    "no_eos.toml": ("[material.eos]", None),
    "misnamed_table.toml": ("[material]\n", "[materials]\n"),
    "gas.toml": (None, '[material]\nkind = "ideal_gas"\n[material.eos]\nkind = "ideal_gas_eos"\ngamma = 1.4\n'),
    "broken_syntax.toml": (None, 'kind = "johnson_cook\n'),
}

#: (id, arguments, the message fragment that must appear). DIR is the test's directory.
CASES = [
    ("noh-particles-few", "noh --particles 5", "particles must be at least 10, got 5"),
    ("noh-particles-text", "noh --particles many", "argument --particles: invalid int value: 'many'"),
    ("noh-end-time-negative", "noh --end-time -1", "--end-time must be a finite time after 0, got -1.0"),
    ("noh-end-time-nan", "noh --end-time nan", "--end-time must be a finite time after 0, got nan"),
    ("noh-a-cs-negative", "noh --a-cs -0.1", "a_cs must be in (0, 0.5], got -0.1"),
    ("noh-a-cs-large", "noh --a-cs 1.5", "a_cs must be in (0, 0.5], got 1.5"),
    ("noh-cfl-zero", "noh --cfl 0", "Courant number C_cfl must be in (0, 1], got 0.0"),
    ("noh-cfl-large", "noh --cfl 2", "Courant number C_cfl must be in (0, 1], got 2.0"),
    ("noh-conduction-negative", "noh --heat-conduction -1", "'alpha' must be >= 0.0: -1.0"),
    ("noh-compression-zero", "noh --compression-number 0", "'compression_number' must be > 0.0: 0.0"),
    ("noh-basis-unknown", "noh --basis rbf", "argument --basis: invalid choice: 'rbf'"),
    ("noh-viscosity-total", "noh --viscosity monaghan", "MonaghanViscosity (balance) sums over the current neighbour pairs"),
    ("noh-checkpoint-zero", "noh --checkpoint-every 0", "expected a positive time in seconds, got '0'"),
    ("noh-restart-empty", "noh --restart DIR/empty", "no checkpoint in DIR/empty/checkpoints"),
    ("noh-output-file", "noh --output DIR/a_file", "--output DIR/a_file is a file; the outputs need a directory"),
    ("taylor-test-13", "taylor --test 13", "argument --test: invalid choice: 13"),
    ("taylor-diameter-negative", "taylor --diameter-mm -1 --length-mm 30 --speed-m-s 100",
     "--diameter-mm must be positive and finite, got -0.001"),
    ("taylor-rod-incomplete", "taylor --diameter-mm 7", "missing --length-mm, --speed-m-s"),
    ("taylor-test-and-rod", "taylor --test 7 --diameter-mm 7 --length-mm 30 --speed-m-s 100",
     "give either --test 7 or a rod (--diameter-mm ...), not both"),
    ("taylor-speed-negative", "taylor --speed-m-s -100 --diameter-mm 7 --length-mm 30",
     "--speed-m-s must be positive and finite, got -100.0"),
    ("taylor-temperature-negative", "taylor --diameter-mm 7 --length-mm 30 --speed-m-s 100 --temperature-K -5",
     "--temperature-K must be positive and finite, got -5.0"),
    ("taylor-temperature-melt", "taylor --diameter-mm 7 --length-mm 30 --speed-m-s 100 --temperature-K 5000",
     "the rod's temperature 5000.0 K is not below the melting temperature 1293.0 K of JohnsonCook"),
    ("taylor-radial-particles", "taylor --radial-particles 2", "radial_particles must be an integer of at least 3, got 2"),
    ("taylor-smoothing-small", "taylor --smoothing-ratio 0.5", "Increase the smoothing length"),
    ("taylor-smoothing-negative", "taylor --smoothing-ratio -1", "smoothing_ratio (h / spacing) must be positive, got -1.0"),
    ("taylor-hourglass-negative", "taylor --hourglass -1", "--hourglass must be in [0, 10], got -1.0"),
    ("taylor-hourglass-updated", "taylor --formulation updated --hourglass 0.2",
     "--hourglass 0.2 applies to --formulation variational only"),
    ("taylor-a-cs-variational", "taylor --a-cs 0.2", "--a-cs 0.2 applies to --formulation updated only"),
    ("taylor-a-cs-range", "taylor --formulation updated --a-cs 0.9", "a_cs must be in (0, 0.5], got 0.9"),
    ("taylor-cfl-large", "taylor --cfl 1.5", "Courant number C_cfl must be in (0, 1], got 1.5"),
    ("taylor-kernel-unknown", "taylor --kernel gaussian", "argument --kernel: invalid choice: 'gaussian'"),
    ("taylor-formulation-unknown", "taylor --formulation total", "argument --formulation: invalid choice: 'total'"),
    ("taylor-end-time-zero", "taylor --end-time 0", "--end-time must be a positive time in seconds, got 0.0"),
    ("taylor-checkpoint-negative", "taylor --checkpoint-every -1", "expected a positive time in seconds, got '-1'"),
    ("taylor-revolve-alone", "taylor --vtk-revolve", "--vtk-revolve shapes the VTK series of --vtk-every T; give both"),
    ("noh-vtk-every-zero", "noh --vtk-every 0", "argument --vtk-every: expected a positive time in seconds, got '0'"),
    ("taylor-restart-and-output", "taylor --restart DIR/a --output DIR/b",
     "--restart DIR/a continues the run in that directory; --output DIR/b names another"),
    ("material-missing", "taylor --material DIR/missing.toml", "DIR/missing.toml' cannot be read: No such file or directory"),
    ("material-syntax", "taylor --material DIR/broken_syntax.toml", "is not valid TOML: Illegal character"),
    ("material-negative", "taylor --material DIR/negative.toml", "[material] (johnson_cook): 'shear_modulus' must be > 0.0"),
    ("material-text-value", "taylor --material DIR/text_value.toml",
     "[material] (johnson_cook): could not convert string to float: 'big'"),
    ("material-unknown-key", "taylor --material DIR/unknown_key.toml",
     "[material].yield_strength is not a parameter of johnson_cook (JohnsonCook); allowed:"),
    ("material-unknown-kind", "taylor --material DIR/unknown_kind.toml",
     "[material].kind = 'johnson_cooks' is not a registered material; registered:"),
    ("material-unknown-eos", "taylor --material DIR/unknown_eos.toml",
     "[material.eos].kind = 'linear_bulks' is not a registered eos; registered:"),
    ("material-melt-below-room", "taylor --material DIR/melt_below_room.toml",
     "melt_temperature=200.0 K must exceed room_temperature=293.0 K"),
    ("material-no-eos", "taylor --material DIR/no_eos.toml", "missing 1 required keyword-only argument: 'eos'"),
    ("material-misnamed-table", "taylor --material DIR/misnamed_table.toml",
     "unknown top-level key(s) materials; only [material] is read"),
    ("material-gas-rod", "taylor --material DIR/gas.toml", "a Taylor rod needs a solid material with"),
    ("table1-test-13", "table1 --tests 13", "argument --tests: test numbers are 1-12, got 13"),
    ("table1-tests-text", "table1 --tests a,b", "expected comma-separated test numbers 1-12, got 'a,b'"),
    ("table1-test-twice", "table1 --tests 7,7", "a test is named twice in '7,7'"),
    ("plot-no-run", "plot DIR/empty", "DIR/empty holds no finished run: looked for profile.csv (a Noh run)"),
    ("plot-format", "plot DIR/earlier_run --formats png,gif", "--formats takes png, pdf and svg, got gif"),
    ("plot-not-a-directory", "plot DIR/a_file", "DIR/a_file is not a directory of run outputs"),
    ("study-kind-unknown", "study speed", "argument kind: invalid choice: 'speed'"),
    ("study-values-text", "study particles --values many", "are whole numbers of radial particles, at least 3, comma-separated"),
    ("study-values-small", "study particles --values 0", "are whole numbers of radial particles, at least 3; got 0"),
    ("study-values-range", "study smoothing-length --values -1", "are smoothing ratios h / spacing in (0.5, 5]; got -1.0"),
    ("study-values-twice", "study a-cs --values 0.1,0.1", "--values names a value twice: '0.1,0.1'"),
    ("noh-jitter-large", "noh --jitter 0.6", "jitter must be a fraction of the spacing in [0, 0.5), got 0.6"),
    ("noh-smoothing-zero", "noh --smoothing-ratio 0", "smoothing_ratio (h / spacing) must be positive, got 0.0"),
    ("taylor-jitter-negative", "taylor --jitter -0.1", "jitter must be a fraction of the spacing in [0, 0.5), got -0.1"),
    ("derivatives-resolution", "derivatives --resolution 2", "resolution must be an integer of at least 4, got 2"),
    ("derivatives-smoothing", "derivatives --smoothing-ratio -1", "--smoothing-ratio must be positive, got -1.0"),
    ("derivatives-output-file", "derivatives --output DIR/a_file", "--output DIR/a_file is a file"),
    ("bar-particles", "elastic-bar --particles 5", "particles must be an integer of at least 11, got 5"),
    ("bar-hourglass", "elastic-bar --hourglass -1", "--hourglass must be in [0, 10], got -1.0"),
    ("bar-cfl", "elastic-bar --cfl 2", "Courant number C_cfl must be in (0, 1], got 2.0"),
    ("bar-smoothing", "elastic-bar --smoothing-ratio 0", "smoothing_ratio (h / spacing) must be positive, got 0.0"),
    ("tradeoff-problem", "tradeoff --problem gas", "argument --problem: invalid choice: 'gas'"),
    ("tradeoff-output-file", "tradeoff --problem noh --output DIR/a_file", "--output DIR/a_file is a file"),
    ("stability-problem", "stability --problem derivatives", "argument --problem: invalid choice: 'derivatives'"),
    ("stability-output-file", "stability --problem noh --output DIR/a_file", "--output DIR/a_file is a file"),
]


@pytest.fixture
def directory(tmp_path):
    steel = STEEL.read_text()
    for name, (old, new) in MATERIAL_FILES.items():
        if old is None:
            text = new
        elif new is None:
            text = steel[: steel.index(old)]
        else:
            assert old in steel, old
            text = steel.replace(old, new)
        (tmp_path / name).write_text(text)
    (tmp_path / "a_file").write_text("not a directory")
    (tmp_path / "empty").mkdir()
    output = tmp_path / "earlier_run"
    output.mkdir()
    (output / "summary.json").write_text('{"an earlier run": true}\n')
    return tmp_path


def _message(arguments: str, directory: Path, capsys) -> str:
    argv = arguments.replace("DIR", str(directory)).split()
    runs = argv[0] in ("noh", "taylor", "table1", "study", "derivatives", "elastic-bar", "tradeoff", "stability")
    if runs and "--output" not in argv and "--restart" not in argv:
        argv += ["--output", str(directory / "earlier_run")]
    with pytest.raises(SystemExit) as exit_:
        main(argv + (["--quiet"] if runs and argv[0] != "derivatives" else []))
    assert exit_.value.code == 2
    error = capsys.readouterr().err
    assert "Traceback" not in error
    return error.replace(str(directory), "DIR").replace(" --output DIR/earlier_run", "")


@pytest.mark.parametrize("arguments, fragment", [pytest.param(a, f, id=i) for i, a, f in CASES])
def test_bad_input_exits_2_with_its_message_and_loses_nothing(arguments, fragment, directory, capsys):
    message = _message(arguments, directory, capsys)
    assert fragment in message
    assert (directory / "earlier_run" / "summary.json").read_text() == '{"an earlier run": true}\n'
    assert sorted(path.name for path in (directory / "earlier_run").iterdir()) == ["summary.json"]
    # The table of docs/bad-input.md shows this case's message as the command prints it.
    shown = table_message(message)
    assert f"| `meshfree {arguments}` | `{shown}` |" in TABLE, shown


def table_message(message: str) -> str:
    """The line of a message that the docs table shows: argparse's error line after its usage
    lines; else the first line, with the next when the first only introduces a list."""
    lines = message.strip().splitlines()
    if "usage:" in message:
        return lines[-1]
    return f"{lines[0]} {lines[1].strip()}" if lines[0].endswith(":") and len(lines) > 1 else lines[0]


def test_there_are_at_least_thirty_kinds_and_the_table_has_each():
    assert len(CASES) >= 30 and len({arguments for _, arguments, _ in CASES}) == len(CASES)
    assert TABLE.count("\n| `meshfree ") == len(CASES)


def test_the_console_shows_no_traceback(tmp_path):
    result = subprocess.run([sys.executable, "-m", "meshfree.cli", "taylor", "--test", "7", "--diameter-mm", "7",
                             "--length-mm", "30", "--speed-m-s", "100"], capture_output=True, text=True)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.startswith("meshfree taylor: give either --test 7 or a rod")


# --------------------------------------------------------------------------- the Python API
def _api_cases():
    from meshfree import checkpoints
    from meshfree.balance import BalanceLaws
    from meshfree.basis import MSPH
    from meshfree.boundaries import PenaltyAnvil, RigidAnvil
    from meshfree.smoothers import ConservativeSmoothing
    from meshfree.callbacks import History, KineticEnergyBelow
    from meshfree.eos import IdealGasEOS, LinearBulk
    from meshfree.geometry import Planar
    from meshfree.kernels import RevisedGaussian
    from meshfree.materials import IdealGas, JohnsonCook, LagrangianGas
    from meshfree.particles import ParticleState, register_field
    from meshfree.problems import noh, taylor
    from meshfree.simulation import ConfigurationError, Simulation
    from meshfree.timestepping import CourantTimeStep

    def missing_field():
        Simulation(initial={"position": np.zeros((4, 2))}, geometry=Planar(dimension=2), basis=MSPH(kernel=RevisedGaussian()),
                   material=IdealGas(eos=IdealGasEOS(gamma=1.4)))

    def run_backwards():
        noh.build(particles=100).run(-1.0)

    def checkpoints_nowhere():
        noh.build(particles=100).run(0.01, checkpoint_every=0.001)

    def anvil_beyond_the_geometry():
        n = 4
        Simulation(initial={"position": np.linspace(0.0, 1.0, n)[:, None], "velocity": np.zeros((n, 1)),
                            "mass": 1.0, "density": 1.0, "smoothing_length": 0.5, "specific_energy": 1.0},
                   geometry=Planar(dimension=1), basis=MSPH(kernel=RevisedGaussian()),
                   material=IdealGas(eos=IdealGasEOS(gamma=1.4)), boundaries=(RigidAnvil(axis=1),))

    def wrong_shape():
        ParticleState.allocate({"density"}, particle_count=3, dim=2).fill({"density": np.ones(4)})

    return [
        ("api-missing-field", missing_field, ConfigurationError, "read(s) 'velocity', which no component computes"),
        ("api-end-time", run_backwards, ValueError, "end_time must be a finite time after t = 0.0, got -1.0"),
        ("api-checkpoint-directory", checkpoints_nowhere, ValueError, "checkpoint_every needs a checkpoint_directory"),
        ("api-field-kind", lambda: register_field("damage", "matrix"), ValueError, "field kind must be 'scalar'"),
        ("api-field-shape", wrong_shape, ValueError, "initial density has shape (4,); expected (3,)"),
        ("api-negative-modulus", lambda: JohnsonCook.low_strength_4340_steel(shear_modulus=-1.0), ValueError,
         "'shear_modulus' must be > 0.0: -1.0"),
        ("api-bulk-modulus", lambda: LinearBulk(bulk_modulus=0.0, reference_density=7830.0), ValueError,
         "'bulk_modulus' must be > 0.0"),
        ("api-courant", lambda: CourantTimeStep(number=1.5), ValueError, "Courant number C_cfl must be in (0, 1]"),
        ("api-history-every", lambda: History(None, {}, every=0), ValueError, "every must be a positive number of steps"),
        ("api-fraction", lambda: KineticEnergyBelow(fraction=2.0), ValueError, "fraction must be in (0, 1), got 2.0"),
        ("api-formulation", lambda: taylor.build(formulation="total"), ValueError, "formulation must be one of"),
        ("api-ignored-hourglass", lambda: taylor.build(formulation="updated", hourglass=0.2), ValueError,
         "hourglass=0.2 sets formulation.hourglass.coefficient of the scene, which the 'updated' preset does not have "
         "(it would be ignored): it needs formulation='variational'"),
        ("api-ignored-a-cs", lambda: taylor.build(a_cs=0.2), ValueError,
         "a_cs=0.2 sets smoother.coefficient of the scene, which the 'variational' preset does not have"),
        ("api-smooth-anvil", lambda: taylor.build(formulation="updated", friction=0.1), ValueError,
         "friction=0.1 sets boundaries.1.friction"),
        ("api-anvil-axis", lambda: PenaltyAnvil(axis=3), ValueError, "PenaltyAnvil.axis is the index of the coordinate "
         "normal to the plane, 0, 1 or 2; got 3"),
        ("api-anvil-position", lambda: RigidAnvil(position=float("nan")), ValueError,
         "RigidAnvil.position must be a finite coordinate [m], got nan"),
        ("api-anvil-beyond-geometry", anvil_beyond_the_geometry, ConfigurationError,
         "boundary 0 (RigidAnvil) acts along axis 1, but Planar geometry has only axes 0-0"),
        ("api-smoothed-tensor", lambda: ConservativeSmoothing(coefficient=0.3, fields=("deviatoric_stress",)), ValueError,
         "ConservativeSmoothing smooths scalar and vector fields; 'deviatoric_stress' is a tensor"),
        ("api-smoothed-unknown", lambda: ConservativeSmoothing(coefficient=0.3, fields=("densty",)), ValueError,
         "'densty' is not a registered field"),
        ("api-flag-not-boolean", lambda: BalanceLaws(energy="yes"), TypeError,
         "BalanceLaws.energy must be True or False, got 'yes'"),
        ("api-checkpoint-memory", lambda: checkpoints.write(".", fields={}, time=0.0, step=0, memory={"f": print},
                                                            scene={}), TypeError, "memory.f is a builtin_function"),
        ("api-gas-of-density-alone", lambda: LagrangianGas(eos=LinearBulk(bulk_modulus=2e9, reference_density=1e3)),
         ValueError, "LagrangianGas advances the specific energy that its EOS's pressure depends on; LinearBulk reads "
         "['density']"),
    ]


@pytest.mark.parametrize("case", _api_cases(), ids=lambda case: case[0])
def test_bad_input_to_the_python_api_names_the_value(case):
    _, call, kind, fragment = case
    with pytest.raises(kind, match=re.escape(fragment)):
        call()
