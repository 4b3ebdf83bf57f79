"""The Zerilli-Armstrong plugin: its flow stress by hand, and used by name from a material file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from meshfree import plugins
from meshfree.material_files import load_material
from meshfree.problems import taylor
from meshfree_zerilli_armstrong import ZerilliArmstrongFCC

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "copper_ofhc_zerilli_armstrong.toml"

#: (plastic strain, rate [1/s], T [K]) -> sigma_Y [MPa] for OFHC copper, worked out by hand:
#: 65 + 890 sqrt(eps) exp(-0.0028 T + 0.000115 T ln(max(rate, 1))).
BY_HAND = [
    ((0.0, 1e3, 295.0), 65.0),  # no hardening yet: C0 alone
    ((0.25, 1.0, 295.0), 259.8196546),  # 890 * 0.5 * exp(-0.826) = 890 * 0.5 * 0.4377970
    ((0.5, 1e4, 400.0), 378.6643702),  # exp(-1.12 + 0.046 ln 1e4) = 0.4984139
    ((1.0, 0.01, 600.0), 230.8728387),  # the rate clamped at 1/s: exp(-1.68) = 0.1863740
]


@pytest.mark.parametrize("point, expected_mpa", BY_HAND)
def test_flow_stress_equals_values_worked_out_by_hand(point, expected_mpa):
    copper = ZerilliArmstrongFCC.ofhc_copper()
    strain, rate, temperature = (np.array([value]) for value in point)
    assert float(copper.flow_stress(strain, rate, temperature)[0]) / 1e6 == pytest.approx(expected_mpa, rel=1e-9)
    compiled = np.empty(1)
    copper.flow_stress_into(strain, rate, temperature, compiled)
    assert compiled[0] / 1e6 == pytest.approx(expected_mpa, rel=1e-9)


def test_it_is_registered_by_name_with_its_distribution():
    registration = plugins.registrations("material")["zerilli_armstrong_fcc"]
    assert registration.component is ZerilliArmstrongFCC
    assert registration.distribution == "meshfree-zerilli-armstrong"


def test_the_material_file_names_it_and_a_short_taylor_impact_runs():
    copper = load_material(EXAMPLE)
    assert copper == ZerilliArmstrongFCC.ofhc_copper()
    rod = taylor.Rod(diameter=7.62e-3, length=25.4e-3, speed=190.0, temperature=295.0)
    _, summary, _, _ = taylor.run(rod=rod, material=copper, radial_particles=6, end_time=10e-6, progress=False)
    assert summary["material"] == "ZerilliArmstrongFCC"
    assert summary["max_effective_plastic_strain"] > 0.1  # the face has yielded
    assert summary["final_length_mm"] < 25.4
    assert summary["warnings"] == []  # its energy account closes


def test_the_plugin_runs_compiled_from_its_kernel_as_the_general_path_does():
    """meshfree compiles the plugin's scalar flow stress into its single pass; a short rod
    gives, bit for bit, what the general path (numpy EOS, separate loops) gives, and no
    component is reported slow."""
    from attrs import frozen

    from meshfree.materials import J2Plasticity, compiled_loops, slow_components

    @frozen(kw_only=True)
    class General(ZerilliArmstrongFCC):
        update_strength = J2Plasticity.update_strength_general

    copper = ZerilliArmstrongFCC.ofhc_copper()
    assert compiled_loops(copper) is not None and slow_components(copper) == []
    general = General(**{attribute.name: getattr(copper, attribute.name) for attribute in copper.__attrs_attrs__})
    rod = taylor.Rod(diameter=7.62e-3, length=25.4e-3, speed=190.0, temperature=295.0)
    states = [taylor.build(rod=rod, material=material, radial_particles=5).run(5e-6, progress=False)
              for material in (copper, general)]
    assert states[0].plastic_strain.max() > 0.05
    np.testing.assert_array_equal(states[0].storage, states[1].storage)


@pytest.mark.parametrize("strain, rate, temperature", [(0.0, 0.0, 295.0), (0.5, 1e5, 300.0), (2.0, 1e7, 1300.0)])
def test_the_elastic_floor_is_below_the_flow_stress(strain, rate, temperature):
    copper = ZerilliArmstrongFCC.ofhc_copper()
    parameters = copper.flow_stress_parameters
    assert copper.elastic_floor_kernel(temperature, parameters) <= copper.flow_stress_kernel(
        strain, rate, temperature, parameters)
