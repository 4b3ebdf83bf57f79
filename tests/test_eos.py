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
