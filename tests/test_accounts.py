"""The energy and mass accounts of a summary, and their warnings."""

from __future__ import annotations

import pytest

from meshfree.accounts import ENERGY_ERROR_LIMIT, MASS_ERROR_LIMIT, warnings_of
from meshfree.materials import JohnsonCook
from meshfree.problems import taylor


@pytest.mark.parametrize("error, warned", [(0.0, False), (0.99 * ENERGY_ERROR_LIMIT, False),
                                           (-0.99 * ENERGY_ERROR_LIMIT, False), (1.01 * ENERGY_ERROR_LIMIT, True),
                                           (-1.01 * ENERGY_ERROR_LIMIT, True), (float("nan"), True)])
def test_an_energy_error_beyond_the_limit_is_a_warning(error, warned):
    warnings = warnings_of({"energy_error": error, "mass_error": 0.0})
    assert bool(warnings) == warned
    if warned:
        assert "energy account does not close" in warnings[0] and "+-1 %" in warnings[0]


@pytest.mark.parametrize("change, warned", [(0.0, False), (0.5 * MASS_ERROR_LIMIT, False), (2 * MASS_ERROR_LIMIT, True),
                                            (-1e-6, True)])
def test_a_mass_change_beyond_round_off_is_a_warning(change, warned):
    assert bool(warnings_of({"energy_error": 0.0, "mass_error": change})) == warned


class _ForgetsPlasticWork(JohnsonCook):
    """A user's material that does not report its plastic work as an energy term."""

    def energy_terms(self, state):
        terms = super().energy_terms(state)
        terms.pop("plastic_work")
        return terms


def test_a_run_whose_account_leaks_says_so_in_its_summary_and_a_sound_one_does_not():
    steel = JohnsonCook.low_strength_4340_steel()
    leaking = _ForgetsPlasticWork(**_fields(steel))
    _, summary, _, _ = taylor.run(end_time=6e-6, radial_particles=6, material=leaking, progress=False)
    assert summary["energy_error"] < -ENERGY_ERROR_LIMIT
    assert any("energy account does not close" in warning for warning in summary["warnings"])
    _, sound, _, _ = taylor.run(end_time=6e-6, radial_particles=6, material=steel, progress=False)
    assert abs(sound["energy_error"]) < ENERGY_ERROR_LIMIT and sound["warnings"] == []
    assert sound["mass_error"] == 0.0


def _fields(instance) -> dict:
    import attrs

    return {field.name: getattr(instance, field.name) for field in attrs.fields(type(instance)) if field.init}
