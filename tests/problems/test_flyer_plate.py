"""The flyer plate of examples/scenes/flyer_plate_1d.toml (copper at 800 m/s on 4340 steel,
planar 1-D strain, two bodies of two materials) against the impedance match of its materials
(`meshfree.problems.flyer_plate`, docs/flyer-plate.md).

What these cannot detect: an error shared by the scheme and the impedance match (the EOS's
formula itself, which the match restates from the same constants; eos tests check the EOS
against its derivative and its energy potential), or the elastic precursor's share of the
plateau, which the single-shock match leaves out."""

from __future__ import annotations

from pathlib import Path

import pytest

from meshfree.problems.flyer_plate import HugoniotMaterial, impedance_match, run, shock_stress

SCENE = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "flyer_plate_1d.toml"


def test_the_shock_stress_obeys_the_jump_conditions_and_the_material_law():
    """For steel at u = 400 m/s: sigma = rho_0 U_s u with eta = u / U_s, and sigma equals the
    EOS's law at eta plus 2 Y_0 / 3; without strength and Gamma_0 it is rho_0 (c_0 + s u) u."""
    steel = HugoniotMaterial(7830.0, 4578.0, 1.33, 1.67, 792e6)
    u = 400.0
    sigma = shock_stress(steel, u)
    eta = 7830.0 * u * u / sigma
    law = 7830.0 * 4578.0**2 * eta * (1 - 0.5 * 1.67 * eta) / (1 - 1.33 * eta) ** 2 + 2 * 792e6 / 3
    assert sigma == pytest.approx(law, rel=1e-10)
    assert shock_stress(steel, u, hydrodynamic=True) == pytest.approx(7830.0 * (4578.0 + 1.33 * u) * u, rel=1e-14)


def test_the_impedance_match_of_a_plate_on_itself_is_half_the_speed():
    copper = HugoniotMaterial(8930.0, 3940.0, 1.49, 2.02, 120e6)
    assert impedance_match(copper, copper, 800.0)["particle_speed"] == pytest.approx(400.0, rel=1e-10)


def test_a_coarse_flyer_plate_meets_the_impedance_match():
    """The reduced variant of the validation below: 0.1 mm spacing (half the scene's
    resolution). The plateau's mean within 3 % of the match (measured -1.3 %), the target's
    particle speed within 2 % (+0.4 %), the energy within 1 % (+0.10 %)."""
    result = run(SCENE, spacing=0.1e-3)
    assert abs(result["plateau_relative_to_match"]) < 0.03
    assert abs(result["particle_speed_relative_to_match"]) < 0.02
    assert abs(result["energy_error"]) < 0.01


@pytest.mark.validation
def test_the_flyer_plate_meets_the_impedance_match_at_two_resolutions():
    """At the scene's 0.05 mm and at 0.025 mm: the plateau's mean within 3 % of the match (the
    issue's bound; measured -0.72 % and -0.77 %), the particle speed within 1 % (+0.50 %,
    +0.43 %), the energy within 1 % (+0.06 %, +0.03 %)."""
    for spacing in (0.05e-3, 0.025e-3):
        result = run(SCENE, spacing=spacing)
        assert abs(result["plateau_relative_to_match"]) < 0.03
        assert abs(result["particle_speed_relative_to_match"]) < 0.01
        assert abs(result["energy_error"]) < 0.01
