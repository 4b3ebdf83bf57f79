"""The gas piston of examples/scenes/gas_piston_1d.toml (a steel piston at 200 m/s into air,
planar 1-D strain, a solid body and a gas body) against the exact piston problem
(`meshfree.problems.gas_piston`, docs/gas-piston.md).

What these cannot detect: an error the jump conditions share with the scheme (none of the
scheme's code computes them), a fault that shows only in two or three dimensions or at a
reference update (the scene updates none), or the piston's own error (its stress is 3e-4 of
its strength; the flyer plate checks a solid's shock)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from meshfree.problems.gas_piston import piston_shock, run

SCENE = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "gas_piston_1d.toml"


def test_the_piston_shock_obeys_the_jump_conditions_of_an_ideal_gas():
    """Mass rho_0 U_s = rho (U_s - u), momentum P - P_0 = rho_0 U_s u, and the Hugoniot
    e - e_0 = (P + P_0) (1 / rho_0 - 1 / rho) / 2, each checked apart from the closed form."""
    gamma, rho0, p0, u = 1.4, 1.2, 1e5, 200.0
    shock = piston_shock(u, rho0, p0, gamma)
    us, rho, p, e = shock["shock_speed"], shock["density"], shock["pressure"], shock["specific_energy"]
    assert rho0 * us == pytest.approx(rho * (us - u), rel=1e-13)
    assert p - p0 == pytest.approx(rho0 * us * u, rel=1e-13)
    e0 = p0 / ((gamma - 1.0) * rho0)
    assert e - e0 == pytest.approx(0.5 * (p + p0) * (1.0 / rho0 - 1.0 / rho), rel=1e-12)
    # A weak shock runs at the sound speed.
    assert piston_shock(1e-6, rho0, p0, gamma)["shock_speed"] == pytest.approx(np.sqrt(gamma * p0 / rho0), rel=1e-8)
    with pytest.raises(ValueError, match="speed must be positive and finite, got -1.0"):
        piston_shock(-1.0, rho0, p0, gamma)


def test_a_coarse_gas_piston_meets_the_exact_shock():
    """The reduced variant of the validation below: 10 mm spacing (half the scene's
    resolution). The plateau's pressure within 1 % of the exact one (measured -0.32 %), the
    gas's speed within 1 % of the piston's (-0.35 %), the shock's position within 3 % (-1.6 %),
    and the energy account within 1e-3 of the work done on the gas (19 J of 6.4e4 J)."""
    result = run(SCENE, spacing=10e-3)
    assert abs(result["pressure_relative_to_exact"]) < 0.01
    assert abs(result["gas_speed_relative_to_piston"]) < 0.01
    assert abs(result["shock_position_relative_to_exact"]) < 0.03
    assert abs(result["energy_error_joules"]) < 1e-3 * result["work_on_gas"]


@pytest.mark.validation
def test_the_gas_piston_converges_to_the_exact_shock():
    """At the scene's 5 mm and at 2.5 mm: the plateau's pressure within 0.5 % (measured -0.10 %
    and -0.06 %), the gas's speed within 0.5 % (-0.08 %, -0.07 %), the shock's position within
    1 % (-0.39 %, -0.33 %), and the energy account's error falls with the spacing (19, 10.5 and
    6.3 J at 10, 5 and 2.5 mm)."""
    errors = []
    for spacing in (10e-3, 5e-3, 2.5e-3):
        result = run(SCENE, spacing=spacing)
        errors.append(abs(result["energy_error_joules"]))
        if spacing < 10e-3:
            assert abs(result["pressure_relative_to_exact"]) < 0.005
            assert abs(result["gas_speed_relative_to_piston"]) < 0.005
            assert abs(result["shock_position_relative_to_exact"]) < 0.01
    assert errors[0] > errors[1] > errors[2]
