"""Equations of state."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import meshfree as mf


@given(gamma=st.floats(1.01, 3.0), density=st.floats(1e-3, 1e3), energy=st.floats(0.0, 1e3))
def test_ideal_gas_pressure_and_sound_speed(gamma, density, energy):
    eos = mf.eos.IdealGasEOS(gamma=gamma)
    pressure = eos.pressure(np.array([density]), np.array([energy]))[0]
    assert pressure == pytest.approx((gamma - 1) * density * energy)
    c = eos.sound_speed(np.array([density]), np.array([energy]))[0]
    assert c == pytest.approx(np.sqrt(gamma * pressure / density), abs=1e-12)


def test_linear_bulk_is_zero_at_reference_density():
    eos = mf.eos.LinearBulk(bulk_modulus=169.1e9, reference_density=7830.0)
    assert eos.pressure(np.array([7830.0]))[0] == 0.0
    assert eos.pressure(np.array([7830.0 * 1.01]))[0] == pytest.approx(0.01 * 169.1e9)


def test_invalid_parameters_are_refused():
    with pytest.raises(ValueError, match="gamma"):
        mf.eos.IdealGasEOS(gamma=1.0)
    with pytest.raises(ValueError, match="bulk_modulus"):
        mf.eos.LinearBulk(bulk_modulus=-1.0, reference_density=1.0)


STEEL_MG = mf.eos.MieGruneisen.steel_4340()
LINEAR = mf.eos.LinearBulk(bulk_modulus=169.1e9, reference_density=7830.0)


def _kernel_state(eos, density, energy=0.0):
    """(P, K, c) from the scalar kernel the compiled loops use, called as plain Python."""
    return eos.state_kernel(density, energy, eos.kernel_parameters)


def test_mie_gruneisen_pressure_equals_values_worked_out_by_hand():
    """rho_0 c_0^2 = 7830 * 4578^2 = 164.102 GPa. At eta = 1 - rho_0 / rho = 0.05:
    P = 164.102e9 * 0.05 * (1 - 1.67 * 0.025) / (1 - 1.33 * 0.05)^2 = 8.20510e9 * 0.958250 /
    0.871422 = 9.02264 GPa; in tension (rho = rho_0 / 1.01, eta = -0.01) P = -1.64102 GPa."""
    stiffness = 7830.0 * 4578.0**2
    compressed = 7830.0 / 0.95
    assert STEEL_MG.pressure(np.array([compressed]))[0] == pytest.approx(
        stiffness * 0.05 * (1 - 1.67 * 0.025) / (1 - 1.33 * 0.05) ** 2, rel=1e-12)
    assert STEEL_MG.pressure(np.array([compressed]))[0] / 1e9 == pytest.approx(9.02264, rel=1e-5)
    assert STEEL_MG.pressure(np.array([7830.0 / 1.01]))[0] / 1e9 == pytest.approx(-1.64102, rel=1e-5)
    assert STEEL_MG.pressure(np.array([7830.0]))[0] == 0.0


@given(eta=st.floats(-0.05, 0.3))
def test_the_tangent_modulus_is_rho_dp_drho(eta):
    """K of the kernel (the sound speed's) against a central difference of P, for both solid
    laws."""
    for eos in (STEEL_MG, LINEAR):
        density = eos.reference_density / (1.0 - eta)
        step = 1e-6 * density
        if eos is STEEL_MG and abs(eta) < 2e-6:  # P has a kink in K's derivative at eta = 0, not in K
            continue
        difference = (_kernel_state(eos, density + step)[0] - _kernel_state(eos, density - step)[0]) / (2 * step)
        pressure, modulus, speed = _kernel_state(eos, density)
        expected = density * difference if eos is STEEL_MG else eos.bulk_modulus
        assert modulus == pytest.approx(expected, rel=1e-6)
        assert speed == pytest.approx(np.sqrt(modulus / density), rel=1e-14)
        assert pressure == pytest.approx(float(eos.pressure(np.array([density]))[0]), rel=1e-14, abs=1e-3)


@given(eta=st.floats(-0.05, 0.3))
def test_the_energy_potential_is_the_integral_of_the_pressure(eta):
    """d(psi)/d(rho) = P / rho^2 (psi per unit mass, dv = -d rho / rho^2): the stored energy the
    account books is the work the pressure did, for both solid laws."""
    for eos in (STEEL_MG, LINEAR):
        density = eos.reference_density / (1.0 - eta)
        step = 1e-5 * density
        slope = (eos.energy_potential(np.array([density + step]))[0]
                 - eos.energy_potential(np.array([density - step]))[0]) / (2 * step)
        pressure = float(eos.pressure(np.array([density]))[0])
        assert slope == pytest.approx(pressure / density**2, rel=1e-5, abs=1e-9 * eos.reference_density)
    assert STEEL_MG.energy_potential(np.array([7830.0]))[0] == 0.0


def test_mie_gruneisen_is_the_linear_law_at_small_strain():
    """P / (rho_0 c_0^2 eta) -> 1 as eta -> 0, with a first-order correction (2 s - Gamma_0 / 2) eta."""
    for eta in (1e-3, 1e-4, 1e-5):
        ratio = STEEL_MG.pressure(np.array([7830.0 / (1 - eta)]))[0] / (7830.0 * 4578.0**2 * eta)
        assert ratio - 1.0 == pytest.approx((2 * 1.33 - 1.67 / 2) * eta, rel=10 * eta)


def test_a_solid_refuses_an_eos_it_cannot_book():
    """J2Plasticity carries no internal energy: an EOS that reads it is refused, naming it."""
    with pytest.raises(ValueError, match="IdealGasEOS reads"):
        mf.materials.JohnsonCook.low_strength_4340_steel(eos=mf.eos.IdealGasEOS(gamma=1.4))
    with pytest.raises(ValueError, match="releases the stored energy of a LinearBulk EOS"):
        mf.materials.JohnsonCook.low_strength_4340_steel(eos=STEEL_MG,
                                                         failure=mf.failure.JohnsonCookFailure.steel_4340())
