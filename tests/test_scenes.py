"""Scene files: the example scenes run from `meshfree run`, the presets build the same
objects, and a bad scene names the key, its line and what is allowed."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import meshio
import numpy as np
import pytest

import meshfree as mf
from meshfree.cli import main
from meshfree.problems import noh, taylor
from meshfree.scenes import SceneError, load_scene

SCENES = Path(__file__).resolve().parents[1] / "examples" / "scenes"


@pytest.mark.parametrize("name, preset", [("noh", noh.build), ("taylor_test7", taylor.build)])
def test_a_preset_and_its_scene_file_build_the_same_simulation(name, preset):
    scene, built = load_scene(SCENES / f"{name}.toml").simulation, preset()
    for role in ("geometry", "basis", "material", "formulation", "boundaries", "smoother", "time_step"):
        assert getattr(scene, role) == getattr(built, role), role
    assert set(scene.state.arrays) == set(built.state.arrays)
    steps = 20
    scene.run(1.0, max_steps=steps, progress=False)
    built.run(1.0, max_steps=steps, progress=False)
    for field, values in built.state.arrays.items():
        assert np.array_equal(scene.state.arrays[field], values), field


@pytest.mark.parametrize("name, end_time, outputs", [("noh", "0.2", 3), ("taylor_test7", "20e-6", 3),
                                                      ("planar_impact", "10e-6", 3), ("elastic_bar", "5e-6", 3)])
def test_each_example_scene_runs_and_its_paraview_series_reads_back(name, end_time, outputs, tmp_path):
    assert main(["run", str(SCENES / f"{name}.toml"), "--end-time", end_time, "--quiet", "--output", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["warnings"] == []
    assert summary["end_time"] == pytest.approx(float(end_time))
    collection = ElementTree.parse(tmp_path / "vtk" / "particles.pvd").getroot()
    files = [tmp_path / "vtk" / entry.get("file") for entry in collection.iter("DataSet")]
    assert len(files) == outputs
    final = np.load(tmp_path / "final_state.npz")
    mesh = meshio.read(files[-1])
    copies = mesh.points.shape[0] // final["mass"].size  # the rod is revolved
    assert mesh.points.shape[0] == copies * final["mass"].size and copies in (1, 24)
    for field in final.files:
        if field not in ("time", "step", "last_dt", "dim", "position"):
            assert field in mesh.point_data or f"{field}_RZtheta" in mesh.point_data, field
    np.testing.assert_array_equal(mesh.point_data["density"][::copies], final["density"])


def _scene(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


BASE = """end_time = 1e-6
[geometry]
kind = "planar"
dimension = 2
[body]
lower = [0.0, 0.0]
upper = [1e-3, 2e-3]
spacing = 0.25e-3
velocity = [0.0, -10.0]
material_file = "steel.toml"
[basis]
kind = "msph"
kernel = "revised_gaussian"
[formulation]
kind = "variational_solid"
[[boundaries]]
kind = "penalty_anvil"
"""


@pytest.fixture
def steel(tmp_path):
    (tmp_path / "steel.toml").write_text((SCENES.parent / "materials" / "steel_4340_low_strength.toml").read_text())


@pytest.mark.parametrize("change, message", [
    (("[basis]", "[basis]\nsmoothing = 2.0"), "bad.toml, line 12: [basis].smoothing is not a parameter of MSPH; allowed:"),
    (('kind = "variational_solid"', 'kind = "variational"'), "bad.toml, line 15: [formulation].kind = 'variational' is "
                                                            "not a registered formulation; registered: total_lagrangian,"),
    (('kernel = "revised_gaussian"', 'kernel = "gauss"'), "line 13: [basis.kernel].kind = 'gauss' is not a registered "
                                                          "kernel; registered: cubic_spline"),
    (("end_time = 1e-6", "end_time = 1e-6\nduration = 2.0"), "bad.toml, line 2: duration is not a scene key; allowed:"),
    (("upper = [1e-3, 2e-3]", "upper = [1e-3]"), "line 7: [body].upper takes 2 number(s), one per coordinate, got [0.001]"),
    (('kind = "penalty_anvil"', 'kind = "penalty_anvil"\nstiffness = 100.0'), "[boundaries[0]] (PenaltyAnvil): 'stiffness'"),
    (("[formulation]", "[formulation.hourglass]\ncoefficient = -1.0\n[formulation]"), "HourglassViscosity"),
    (("spacing = 0.25e-3", "spacing = 0.25e-3\ncolour = 1"), "line 9: [body].colour is not a body key; allowed:"),
    (('material_file = "steel.toml"', 'material_file = "missing.toml"'), "line 10: material file"),
    (("[basis]\nkind = \"msph\"\nkernel = \"revised_gaussian\"\n", ""), "bad.toml: the scene needs a [basis] table"),
])
def test_a_bad_scene_names_the_key_its_line_and_what_is_allowed(tmp_path, steel, change, message):
    old, new = change
    assert old in BASE
    with pytest.raises(SceneError) as error:
        load_scene(_scene(tmp_path, BASE.replace(old, new, 1)))
    assert message in str(error.value)


def test_the_base_scene_builds_and_a_bad_one_exits_2_from_the_command(tmp_path, steel, capsys):
    assert load_scene(_scene(tmp_path, BASE)).simulation.state.particle_count == 5 * 9
    path = _scene(tmp_path, BASE.replace('kind = "msph"', 'kind = "rbf"'))
    with pytest.raises(SystemExit) as exit_:
        main(["run", str(path), "--quiet", "--output", str(tmp_path / "out")])
    assert exit_.value.code == 2
    assert "[basis].kind = 'rbf' is not a registered basis; registered: cspm, msph, sph" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_body_read_from_a_particle_file_is_the_lattice_it_was_written_from(tmp_path):
    from meshfree.setups import rod_lattice

    points, volumes, spacings = rod_lattice(3.7975e-3, 37.97e-3, 20)
    np.savez(tmp_path / "rod.npz", position=points, volume=volumes)
    text = (SCENES / "taylor_test7.toml").read_text()
    text = text.replace('material_file = "../materials/', f'material_file = "{SCENES.parent}/materials/')
    lattice = 'lower = [0.0, 0.0]                # (R, Z) [m]\nupper = [3.7975e-3, 37.97e-3]\nparticles = 20                    # along R; the same spacing along Z\nsmoothing_ratio = 1.5\n'
    assert lattice in text
    from_file = _scene(tmp_path, text.replace(lattice, f'particle_file = "rod.npz"\nsmoothing_length = {float(1.5 * spacings[0])!r}\n'),
                       "from_file.toml")
    built, expected = load_scene(from_file).simulation, load_scene(SCENES / "taylor_test7.toml").simulation
    for field, values in expected.state.arrays.items():
        assert np.array_equal(built.state.arrays[field], values), field
    with pytest.raises(SceneError, match=r"\[body\].particle_file = .*missing.npz' cannot be read as a .npz file"):
        load_scene(_scene(tmp_path, text.replace(lattice, 'particle_file = "missing.npz"\nsmoothing_length = 1e-4\n'),
                          "missing.toml"))
    np.savez(tmp_path / "no_volume.npz", position=points)
    with pytest.raises(SceneError, match=r"has no volume \(it holds position\)"):
        load_scene(_scene(tmp_path, text.replace(lattice, 'particle_file = "no_volume.npz"\nsmoothing_length = 1e-4\n'),
                          "no_volume.toml"))


def test_a_scene_stop_criterion_ends_the_run_and_is_named(tmp_path, steel):
    text = BASE.replace("end_time = 1e-6", "end_time = 1e-3") + "[stop]\nkinetic_energy_below = { fraction = 0.9 }\n"
    path = _scene(tmp_path, text, "stops.toml")
    assert main(["run", str(path), "--quiet", "--output", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["end_time"] < 1e-4 and "kinetic energy" in summary["stop_reason"]
    with pytest.raises(SceneError, match=r"line \d+: \[stop\].energy_below is not a stop criterion; allowed: "
                                         r"plastic_work_settled, kinetic_energy_below"):
        load_scene(_scene(tmp_path, BASE + "[stop]\nenergy_below = { fraction = 0.9 }\n", "bad_stop.toml"))
    with pytest.raises(SceneError, match=r"\[stop\].kinetic_energy_below \(KineticEnergyBelow\): fraction must be in"):
        load_scene(_scene(tmp_path, BASE + "[stop]\nkinetic_energy_below = { fraction = 2.0 }\n", "bad_fraction.toml"))


def test_the_kernel_of_a_scene_can_be_chosen_by_name_on_the_command_line(tmp_path):
    assert main(["run", str(SCENES / "noh.toml"), "--kernel", "wendland_c6", "--end-time", "0.05", "--quiet",
                 "--output", str(tmp_path)]) == 0
    assert load_scene(SCENES / "noh.toml", kernel="wendland_c6").simulation.basis.kernel.name == "WendlandC6"
    recorded = json.loads((tmp_path / "summary.json").read_text())
    assert recorded["status"] == "finished"


def test_dotted_overrides_change_a_copy_and_name_a_bad_path():
    from meshfree.scenes import apply_overrides, parse_override

    document = {"formulation": {"kind": "variational_solid", "hourglass": {"coefficient": 0.1}},
                "boundaries": [{"kind": "symmetry_axis"}, {"kind": "rigid_anvil", "friction": 0.3}]}
    changed = apply_overrides(document, {"formulation.hourglass.coefficient": 0.2, "boundaries.1.friction": 0.0,
                                         "formulation.reference_update": None, "time_step.number": 0.1})
    assert changed["formulation"]["hourglass"] == {"coefficient": 0.2}
    assert changed["boundaries"][1]["friction"] == 0.0 and changed["time_step"] == {"number": 0.1}
    assert document["boundaries"][1]["friction"] == 0.3  # the original is untouched
    with pytest.raises(SceneError, match=r"'boundaries.2' must index one of the 2 tables"):
        apply_overrides(document, {"boundaries.2.friction": 0.0})
    with pytest.raises(SceneError, match=r"'formulation.kind' is a value, not a table"):
        apply_overrides(document, {"formulation.kind.x": 1})
    assert parse_override("boundaries.1.friction=0") == ("boundaries.1.friction", 0)
    assert parse_override("basis.kind=cspm") == ("basis.kind", "cspm")
    assert parse_override("body.velocity=[0.0, -200.0]") == ("body.velocity", [0.0, -200.0])
    with pytest.raises(SceneError, match="expected KEY=VALUE"):
        parse_override("friction")


@pytest.mark.parametrize("preset, scene", [(taylor.build, lambda: taylor.preset_scene("variational")),
                                           (noh.build, noh.preset_scene)])
def test_the_presets_are_scene_files_built_by_the_scene_builder(preset, scene):
    """`taylor.build` and `noh.build` read their shipped scene and build it with
    `build_scene`, the code of `meshfree run`: the components are those the file names, and a
    change of the shipped scene is a change of the preset."""
    from meshfree.scenes import build_scene

    document = scene()
    if "material" not in document["body"]:
        document["body"].update(material=mf.materials.JohnsonCook.low_strength_4340_steel(),
                                upper=[taylor.house_lewis(7).radius, taylor.house_lewis(7).length], particles=20,
                                velocity=[0.0, -taylor.house_lewis(7).speed])
    built, preset_built = build_scene(document).simulation, preset()
    for role in ("geometry", "basis", "material", "formulation", "boundaries", "smoother", "time_step"):
        assert getattr(built, role) == getattr(preset_built, role), role
    np.testing.assert_array_equal(built.state.position, preset_built.state.position)


def test_the_noh_preset_gas_is_five_thirds():
    assert noh.preset_scene()["body"]["material"]["eos"]["gamma"] == noh.GAMMA


def test_a_scene_sweep_runs_each_override(tmp_path):
    """A sweep is a scene plus dotted overrides; each run builds the scene with its own."""
    from meshfree.sweep import scene_runs, scene_task

    scene = tmp_path / "bar.toml"
    text = (SCENES / "elastic_bar.toml").read_text()
    scene.write_text(text.replace('material_file = "../materials/', f'material_file = "{SCENES.parent}/materials/'))
    runs = scene_runs(scene, end_time=2e-6, **{"time_step.number": [0.1, 0.2]})
    assert [run["set"] for run in runs] == [{"time_step.number": 0.1}, {"time_step.number": 0.2}]
    records = [scene_task(run) for run in runs]
    assert records[0]["steps"] > 1.5 * records[1]["steps"]  # half the Courant number, about twice the steps
    assert all(abs(record["energy_error"]) < 0.01 for record in records)


def test_a_scene_names_a_contact_by_its_surface_and_laws(tmp_path):
    """``kind = "contact"`` with its plane and laws as nested tables builds the contact
    component; with a plane normal to the bar it runs the elastic-bar scene as its penalty
    anvil does, to the bit."""
    from meshfree.contacts import Contact, Plane

    scene = tmp_path / "bar.toml"
    text = (SCENES / "elastic_bar.toml").read_text()
    scene.write_text(text.replace('material_file = "../materials/', f'material_file = "{SCENES.parent}/materials/'))
    contact = {"kind": "contact", "surface": {"normal": [0.0, 1.0], "point": [0.0, 0.0]}, "normal": {"stiffness": 4.0}}
    with_contact = load_scene(scene, overrides={"boundaries.0": contact}).simulation
    assert with_contact.boundaries[0] == Contact(surface=Plane(normal=(0.0, 1.0), point=(0.0, 0.0)))
    anvil = load_scene(scene).simulation
    for simulation in (with_contact, anvil):
        simulation.run(1.0, max_steps=60, progress=False)
    np.testing.assert_array_equal(with_contact.state.velocity, anvil.state.velocity)
