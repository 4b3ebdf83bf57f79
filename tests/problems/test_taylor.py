"""The Taylor impact scene: any rod and material, the measures by particle identity, the
energy and momentum accounts, and reduced runs with real assertions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import meshfree as mf
from meshfree.cli import main
from meshfree.problems import taylor
from meshfree.problems.taylor.analysis import RodIdentity, undeformed_length

MATERIALS = Path(__file__).resolve().parents[2] / "examples" / "materials"


def test_table_and_reference_data_are_read():
    assert sorted(taylor.TEST_TABLE) == list(range(1, 13))
    assert taylor.TEST_TABLE[7]["impact_speed_m_s"] == 181.0
    assert taylor.TEST7_REFERENCE["final_length"]["experiment"] == "34.6"
    rod = taylor.HOUSE_LEWIS[7]
    assert (rod.diameter, rod.length, rod.speed) == pytest.approx((7.595e-3, 37.97e-3, 181.0))


def test_scenes_carry_what_their_formulation_and_material_need():
    variational = taylor.build(radial_particles=5).state.names
    assert {"deviatoric_stress", "plastic_strain", "temperature", "hourglass_heat", "in_contact"} <= variational
    assert not {"contact_stiffness", "damage"} & variational
    assert "specific_energy" not in variational
    updated = taylor.build(radial_particles=5, formulation="updated").state.names
    assert "in_contact" in updated and "hourglass_heat" not in updated


def test_a_rod_of_another_temperature_and_material():
    copper = mf.material_files.load_material(MATERIALS / "copper_wilkins_guinan.toml")
    rod = taylor.Rod(diameter=6.4e-3, length=32.4e-3, speed=227.0, temperature=400.0)
    simulation = taylor.build(rod=rod, material=copper, radial_particles=5)
    assert np.all(simulation.state.temperature == 400.0)
    assert simulation.state.density[0] == pytest.approx(8930.0, rel=1e-12)
    with pytest.raises(ValueError, match="a Taylor rod needs a solid material"):
        taylor.build(material=mf.materials.IdealGas(), radial_particles=5)
    with pytest.raises(ValueError, match="rod speed must be positive"):
        taylor.Rod(diameter=1e-3, length=1e-2, speed=-5.0)


def _identity(radius=1.0, length=10.0, radial=5):
    points, _, spacings = taylor.rod_lattice(radius, length, radial)
    return points, RodIdentity(points, spacings[1])


def test_undeformed_length_interpolates_the_strain_crossing():
    points, identity = _identity()
    assert undeformed_length(identity, points) == pytest.approx(10.0)
    # A mantle bulge that grows linearly from 0 at Z = 6 to 1 % at Z = 0: the 0.2 % crossing
    # is at Z = 4.8, so the undeformed length is 5.2.
    bulged = points.copy()
    mantle = identity.mantle
    bulged[mantle, 0] *= 1.0 + 0.01 * np.clip((6.0 - points[mantle, 1]) / 6.0, 0.0, None)
    assert undeformed_length(identity, bulged) == pytest.approx(5.2, rel=1e-9)


def test_the_centre_lift_is_the_first_lift_off_not_the_rebound():
    """The face centre lifts 0.02 mm and lands again; at the end the rod rebounds and lifts it
    0.05 mm: the lift-off reported is the first episode's."""
    from meshfree.problems.taylor.analysis import centre_lift

    times = np.arange(10.0)
    lift = np.array([0.0, 0.01, 0.02, 0.01, 0.0, 0.0, 0.0, 0.0, 0.03, 0.05])
    rows = np.column_stack([times, np.zeros(10), np.zeros(10), np.zeros(10), lift])
    found = centre_lift(type("History", (), {"array": lambda self: rows})())
    assert found == {"impact_centre_max_lift_mm": 0.02, "impact_centre_lift_off_us": 1.0,
                     "impact_centre_recontact_us": 4.0}


def test_identity_finds_face_mantle_and_the_layer_above():
    points, identity = _identity()
    assert np.all(points[identity.face, 1] == 0.0) and np.all(points[identity.mantle, 0] == 1.0)
    assert not identity.above_face[identity.face].any() and identity.above_face.sum() == points.shape[0] - identity.face.size


@pytest.fixture(scope="module")
def reduced_run(tmp_path_factory):
    output = tmp_path_factory.mktemp("taylor")
    assert main(["taylor", "--radial-particles", "6", "--end-time", "12e-6", "--output", str(output), "--quiet"]) == 0
    return json.loads((output / "summary.json").read_text()), output


def test_reduced_run_closes_its_energy_and_momentum_accounts(reduced_run):
    """A coarse rod (6 radial particles) for 12 us: every joule is accounted for (|error| <
    0.5 %), the stabilisation's share is small (2.2 % on this coarse rod, falling with
    resolution: 0.7 % at the default 20 radial particles), and the axial momentum changes by
    exactly the anvil's impulse."""
    summary, _ = reduced_run
    energy = summary["energy"]
    assert abs(summary["energy_error"]) < 5e-3
    assert (energy["hourglass_heat"] + energy["viscous_heat"]) / energy["initial"] < 0.03
    assert energy["plastic_work"] > 0.5 * energy["initial"]
    assert abs(summary["axial_momentum"]["relative_mismatch"]) < 1e-10
    assert 0.2 < summary["axial_momentum"]["change_kg_m_s"] / abs(summary["axial_momentum"]["initial_kg_m_s"]) < 1.0


def test_reduced_run_measures(reduced_run, tmp_path):
    """The face spreads, the rod shortens at about the impact speed until the tail wave
    returns, the tail keeps its speed until the elastic wave reaches it (L / C_e = 6.4 us)."""
    summary, output = reduced_run
    assert 36.0 < summary["final_length_mm"] < 37.6
    assert 8.0 < summary["impact_face_diameter_mm"] < 10.0
    assert 0.1 < summary["max_effective_plastic_strain"] < 1.5
    assert 300.0 < summary["max_temperature_K"] < 700.0
    assert 5.0 < summary["tail_velocity_drop_us"] < 7.5
    assert summary["stop_reason"] == "end time 12 us reached"
    history = np.loadtxt(output / "history.csv", delimiter=",", skiprows=1)
    assert history.shape[1] == 5 and history[-1, 0] == pytest.approx(12.0, rel=1e-6)
    assert (output / "histories.png").exists()


def test_a_run_ended_by_its_stop_criterion_reports_the_drift():
    """A short rod stops when it has finished deforming and its kinetic energy is low; the
    measures are then taken again 5 us later."""
    rod = taylor.Rod(diameter=7.6e-3, length=7.6e-3, speed=150.0)
    _, summary, _, _ = taylor.run(rod=rod, radial_particles=5, progress=False)
    assert "plastic work grew by" in summary["stop_reason"] and "kinetic energy" in summary["stop_reason"]
    assert summary["drift_time_us"] == 5.0
    for name in ("final_length", "impact_face_diameter", "undeformed_length"):
        assert abs(summary[f"{name}_drift_mm"]) <= 0.1 * summary[f"{name}_mm"]
    assert abs(summary["energy_error_after_drift"]) < 5e-3


def test_updated_formulation_reports_where_its_energy_goes(tmp_path):
    """The paper's updated-Lagrangian MSPH, side by side: its smoothing and anvil resets
    remove kinetic energy, which the account names."""
    _, summary, _, _ = taylor.run(radial_particles=5, end_time=4e-6, formulation="updated", progress=False,
                                  drift_time=0.0)
    assert summary["formulation"] == "updated"
    energy = summary["energy"]
    assert energy["removed by smoothing"] > 0.0 and energy["removed by contact resets"] >= 0.0
    assert abs(energy["error"]) < 0.05


def test_copper_rod_from_a_material_file(tmp_path):
    assert main(["taylor", "--material", str(MATERIALS / "copper_wilkins_guinan.toml"), "--diameter-mm", "6.4",
                 "--length-mm", "32.4", "--speed-m-s", "227", "--radial-particles", "5", "--end-time", "8e-6",
                 "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["material"] == "VonMisesLinearHardening"
    assert summary["formulation"] == "variational"
    assert abs(summary["energy_error"]) < 5e-3
    assert summary["impact_face_diameter_mm"] > 6.4


def test_johnson_cook_copper_from_its_material_file():
    """The reduced OFHC copper cylinder (5 radial particles, 5 us): the file's material runs and
    its energy closes."""
    copper = mf.material_files.load_material(MATERIALS / "copper_ofhc_johnson_cook.toml")
    assert copper == mf.materials.JohnsonCook(
        eos=mf.eos.LinearBulk(bulk_modulus=129.17e9, reference_density=8960.0), shear_modulus=46.27e9,
        yield_stress=90e6, hardening_modulus=292e6, hardening_exponent=0.31, strain_rate_coefficient=0.025,
        thermal_exponent=1.09, room_temperature=295.0, melt_temperature=1356.0, specific_heat=383.0)
    rod = taylor.Rod(diameter=7.62e-3, length=25.4e-3, speed=190.0, temperature=295.0)
    _, summary, _, _ = taylor.run(rod=rod, material=copper, radial_particles=5, end_time=5e-6, progress=False)
    assert abs(summary["energy_error"]) < 5e-3
    assert summary["impact_face_diameter_mm"] > 7.62


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--diameter-mm", "6.4"], "missing --length-mm, --speed-m-s"),
        (["--diameter-mm", "6.4", "--length-mm", "30", "--speed-m-s", "-2"], "--speed-m-s must be positive"),
        (["--test", "7", "--diameter-mm", "6.4", "--length-mm", "30", "--speed-m-s", "100"], "give either --test 7 or a rod"),
        (["--material", "absent.toml"], "cannot be read"),
        (["--radial-particles", "2"], "radial_particles must be an integer of at least 3, got 2"),
        (["--hourglass", "-1"], "--hourglass must be in [0, 10], got -1.0"),
        (["--end-time", "-1"], "--end-time must be a positive time in seconds, got -1.0"),
        (["--cfl", "2"], "Courant number C_cfl must be in (0, 1], got 2.0"),
        (["--friction", "-0.1"], "--friction must be a coefficient of friction >= 0, got -0.1"),
        (["--friction", "0.2", "--formulation", "updated"], "--friction 0.2 applies to --formulation variational only"),
    ],
)
def test_bad_options_exit_2_with_the_option_named(arguments, message, tmp_path, capsys):
    output = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_status:
        main(["taylor", *arguments, "--output", str(output), "--quiet"])
    assert exit_status.value.code == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error
    assert not output.exists()  # nothing written


@pytest.mark.validation
def test_taylor_test_7_with_the_default_settings(tmp_path):
    """Test 7, 20 x 191 particles, until the rod has finished deforming (docs/taylor.md, "Test
    7"), against the experiment (L_f 34.6, D_f 9.5, L_u 15.5 mm). Documented: L_f -0.14 %, D_f
    +8.5 %, L_u +16.7 % (+-0.51 mm over the window), energy error +0.031 %, plastic-work gap
    -0.012 % of the impact energy, stabilisation 0.73 %. Each is pinned to a band of at most
    2-3 times its deviation (the length, which is close, to +-0.4 %), so that a change that
    moves it is noticed. Cannot detect: an error shared with the experiment's comparison
    (the material constants themselves)."""
    assert main(["taylor", "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    energy = summary["energy"]
    assert abs(summary["energy_error"]) <= 1e-3
    assert abs(summary["plastic_work_check"]["gap_fraction_of_initial"]) <= 5e-4
    assert (energy["hourglass_heat"] + energy["viscous_heat"]) / energy["initial"] < 0.015
    assert abs(summary["final_length_mm"] / 34.6 - 1.0) <= 0.004
    assert 0.075 <= summary["impact_face_diameter_mm"] / 9.5 - 1.0 <= 0.095
    assert summary["undeformed_length_mm"] == pytest.approx(18.09, abs=2 * 0.51)
    assert 0.10 <= summary["undeformed_length_plastic_mm"] / 15.5 - 1.0 <= 0.125
    assert summary["anvil_friction"] == 0.3 and energy["friction_heat"] > 0.0
    assert 5.5 < summary["tail_velocity_drop_us"] < 7.0
    assert 0.01 < summary["impact_centre_max_lift_mm"] < 0.03  # documented 0.021 (paper 0.03, LS-DYNA 0.02)
    split = summary["temperature_split"]
    assert 480.0 < split["from_plastic_work_K"] < 530.0  # the paper's Fig. 8: about 500 K


@pytest.mark.validation
def test_wilkins_guinan_copper_bar(tmp_path):
    """The bilinear copper bar (L0 32.4 mm, R0 3.2 mm, 227 m/s) from its material file. The
    published face radii, 7.11-7.22 mm, are of codes with a frictionless wall, so the bar is
    run on the smooth anvil (`--friction 0`, the benchmark's own boundary), and its radius must
    fall within 1 % of that range (documented 7.256 mm, 0.5 % above the range); energy within 0.1 %,
    stabilisation under 2 %. The final length has no published value among this project's
    references: it is pinned (documented 21.54 +- 0.03 mm) so that a change is noticed."""
    assert main(["taylor", "--material", str(MATERIALS / "copper_wilkins_guinan.toml"), "--diameter-mm", "6.4",
                 "--length-mm", "32.4", "--speed-m-s", "227", "--friction", "0", "--output", str(tmp_path),
                 "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    energy = summary["energy"]
    radius = summary["impact_face_diameter_mm"] / 2
    assert 0.99 * 7.11 <= radius <= 1.01 * 7.22
    assert summary["final_length_mm"] == pytest.approx(21.54, abs=0.1)
    assert abs(summary["energy_error"]) <= 1e-3
    assert (energy["hourglass_heat"] + energy["viscous_heat"]) / energy["initial"] < 0.02


OFHC = ["--diameter-mm", "7.62", "--length-mm", "25.4", "--speed-m-s", "190", "--temperature-K", "295"]


@pytest.mark.validation
def test_ofhc_copper_cylinder_against_its_experiment(tmp_path):
    """OFHC copper, Johnson-Cook constants (Johnson & Cook 1985), the 25.4 x 7.62 mm cylinder at
    190 m/s (experiment: L_f = 16.2 mm, D_f = 13.56 mm; docs/taylor.md), at the default
    settings: documented L_f +7.1 %, D_f +6.9 %, both beyond 5 %, each pinned to +-1 %; the
    energy closes to 0.1 %."""
    assert main(["taylor", "--material", str(MATERIALS / "copper_ofhc_johnson_cook.toml"), *OFHC,
                 "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    energy = summary["energy"]
    assert abs(summary["energy_error"]) <= 1e-3
    assert (energy["hourglass_heat"] + energy["viscous_heat"]) / energy["initial"] < 0.025
    assert 0.061 <= summary["final_length_mm"] / 16.2 - 1.0 <= 0.081
    assert 0.059 <= summary["impact_face_diameter_mm"] / 13.56 - 1.0 <= 0.079


@pytest.mark.validation
def test_ofhc_copper_with_the_zerilli_armstrong_plugin_meets_its_experiment(tmp_path):
    """The same cylinder with the Zerilli-Armstrong fcc law (the plugin's material file, Zerilli
    & Armstrong 1987), the same default settings: L_f and D_f within 5 % of the experiment
    (documented +4.3 % and -1.0 %, each pinned to +-1 %). The model, not the scheme, is what
    keeps the Johnson-Cook rod beyond 5 %."""
    pytest.importorskip("meshfree_zerilli_armstrong")
    material = Path(__file__).resolve().parents[2] / "plugins" / "meshfree-zerilli-armstrong" / "examples" / \
        "copper_ofhc_zerilli_armstrong.toml"
    assert main(["taylor", "--material", str(material), *OFHC, "--output", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    length, face = summary["final_length_mm"] / 16.2 - 1.0, summary["impact_face_diameter_mm"] / 13.56 - 1.0
    assert abs(length) <= 0.05 and abs(face) <= 0.05
    assert 0.033 <= length <= 0.053 and -0.02 <= face <= 0.0
    assert abs(summary["energy_error"]) <= 1e-3


@pytest.fixture(scope="module")
def rods_on_two_anvils():
    """A coarse test-7 rod (6 radial particles) for 20 us on a smooth anvil and on the default
    one (friction 0.3)."""
    runs = {}
    for friction in (0.0, 0.3):
        simulation, summary, _, _ = taylor.run(radial_particles=6, end_time=20e-6, friction=friction, progress=False)
        runs[friction] = simulation, summary
    return runs


def test_friction_narrows_the_face_and_its_heat_is_accounted(rods_on_two_anvils):
    """Friction holds the face: its particles spread less (measured 4.6 % narrower at 6 radial
    particles), and the mantle rolls over onto the anvil, beyond them. Its heat (measured 1.3 %
    of the impact energy) is a line of the energy account, which still closes to a quarter of
    it (measured 0.08 %), and the axial momentum changes by the anvil's impulse. Cannot detect:
    a wrong coefficient (any mu passes)."""
    smooth, rough = rods_on_two_anvils[0.0][1], rods_on_two_anvils[0.3][1]
    narrowing = 1.0 - rough["face_particle_diameter_mm"] / smooth["face_particle_diameter_mm"]
    assert 0.02 < narrowing < 0.06
    assert rough["impact_face_diameter_mm"] > rough["face_particle_diameter_mm"] + 0.05
    assert smooth["impact_face_diameter_mm"] == pytest.approx(smooth["face_particle_diameter_mm"], abs=0.02)
    heat = rough["energy"]["friction_heat"]
    assert heat > 5e-3 * rough["energy"]["initial"]
    assert abs(rough["energy"]["error"]) * rough["energy"]["initial"] < 0.25 * heat
    assert "friction_heat" not in smooth["energy"]
    assert abs(rough["axial_momentum"]["relative_mismatch"]) < 1e-10
    assert rough["anvil_friction"] == 0.3 and smooth["anvil_friction"] == 0.0


def test_the_plastic_work_two_ways_agree_on_a_reduced_rod(rods_on_two_anvils):
    """The booked plastic work and sigma_Y d eps_p on the rod: within 1e-3 of the impact energy
    (measured 3.3e-4 at 6 radial particles); the hottest particle's rise splits into plastic
    work, stabilisers and friction."""
    simulation, summary = rods_on_two_anvils[0.3]
    check = summary["plastic_work_check"]
    assert abs(check["gap_fraction_of_initial"]) < 1e-3
    assert check["remainder_J"] == pytest.approx(summary["energy"]["plastic_work"], rel=1e-12)
    split = summary["temperature_split"]
    assert 0.0 <= split["stabilisation_share"] < 0.5 and 0.0 <= split["friction_share"] < 0.5
    rise = split["temperature_K"] - 293.0
    plastic_share = (split["from_plastic_work_K"] - 293.0) / rise
    assert plastic_share + split["stabilisation_share"] + split["friction_share"] == pytest.approx(1.0, abs=1e-9)


def test_a_material_that_misreports_its_plastic_strain_fails_the_plastic_work_check():
    """The rod of a material whose reported plastic strain runs 10 % ahead of its return map
    (`tests/broken_materials.py`): the energy account closes as well as the right material's,
    but the two plastic-work accounts part (measured 7.7 % of the impact energy, against 0.03 %
    for the right material)."""
    from tests.broken_materials import broken

    material = broken("plastic_strain", mf.materials.JohnsonCook.low_strength_4340_steel())
    _, summary, _, _ = taylor.run(radial_particles=6, end_time=20e-6, material=material, progress=False)
    assert abs(summary["energy_error"]) < 1e-3
    assert abs(summary["plastic_work_check"]["gap_fraction_of_initial"]) > 5e-3


@pytest.mark.parametrize("name", taylor.FORMULATIONS)
def test_each_shipped_preset_builds_the_formulation_its_file_names_by_registered_kind(name):
    """A preset is a scene file of the package: the formulation built is the registered kind
    its file names, and a keyword left at PRESET_VALUE keeps the file's value. Cannot detect:
    a preset file missing from the package (it is then no preset at all)."""
    document = taylor.preset_scene(name)
    simulation = taylor.build(radial_particles=4, formulation=name)
    assert type(simulation.formulation) is mf.plugins.lookup("formulation", document["formulation"]["kind"])
    if "reference_update" in document["formulation"]:
        assert simulation.formulation.reference_update == document["formulation"]["reference_update"]
    anvil = simulation.boundaries[1]
    assert anvil.friction == document["boundaries"][1].get("friction", 0.0)
