"""Equations of state: pressure and sound speed from the thermodynamic state.

An `EOS` declares the fields it reads (``density``, and ``specific_energy`` where the
pressure depends on it) so that a scene carries the energy equation only when it is needed.

Examples
--------
>>> import numpy as np, meshfree as mf
>>> gas = mf.eos.IdealGasEOS(gamma=5 / 3)
>>> float(gas.pressure(np.array([16.0]), np.array([0.5]))[0])  # 16/3 behind the Noh shock
5.333333333333333
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numba
import numpy as np
from attrs import field, frozen, validators

__all__ = ["EOS", "IdealGasEOS", "LinearBulk"]


@frozen(kw_only=True)
class EOS(abc.ABC):
    """Pressure P(rho, e) and sound speed c(rho, e). Subclasses set ``reads`` and implement
    ``pressure`` and ``sound_speed`` on arrays (vectorised, no loops over particles)."""

    reads: ClassVar[frozenset[str]]

    @abc.abstractmethod
    def pressure(self, density: np.ndarray, specific_energy: np.ndarray | None) -> np.ndarray:
        """P [Pa]."""

    @abc.abstractmethod
    def sound_speed(self, density: np.ndarray, specific_energy: np.ndarray | None) -> np.ndarray:
        """Adiabatic sound speed c [m/s]."""

    def pressure_into(self, density, specific_energy, out) -> None:
        """P into ``out`` (the default evaluates `pressure`; the built-in laws are compiled)."""
        out[...] = self.pressure(density, specific_energy)


@frozen(kw_only=True)
class IdealGasEOS(EOS):
    """Ideal gas, P = (gamma - 1) rho e (Batra & Zhang 2008, eq. 4.4).

    c = sqrt(gamma P / rho) = sqrt(gamma (gamma - 1) e); a cold gas (e = 0) has c = 0.
    """

    gamma: float = field(converter=float, validator=validators.gt(1.0))  # ratio of specific heats [-]
    reads = frozenset({"density", "specific_energy"})

    def pressure(self, density, specific_energy):
        return (self.gamma - 1.0) * density * specific_energy

    def sound_speed(self, density, specific_energy):
        # A negative energy is unphysical; it gives no signal speed here and is caught by the
        # simulation's health check through the density and energy it produces.
        return np.sqrt(np.maximum(self.gamma * (self.gamma - 1.0) * specific_energy, 0.0))

    def state_into(self, density, specific_energy, pressure, sound_speed) -> None:
        """`pressure` and `sound_speed` into the given arrays in one compiled pass (the same
        operations, no temporaries)."""
        _ideal_gas_state(density, specific_energy, self.gamma - 1.0, self.gamma * (self.gamma - 1.0), pressure,
                         sound_speed)


@frozen(kw_only=True)
class LinearBulk(EOS):
    """Linear pressure-volume law P = K (rho / rho_0 - 1) (Batra & Zhang 2008, eq. 3.17).

    The bulk sound speed is sqrt(K / rho); solids add the shear stiffness (see materials).
    """

    bulk_modulus: float = field(converter=float, validator=validators.gt(0.0))  # K [Pa]
    reference_density: float = field(converter=float, validator=validators.gt(0.0))  # rho_0 [kg/m^3]
    reads = frozenset({"density"})

    def pressure(self, density, specific_energy=None):
        return self.bulk_modulus * (density / self.reference_density - 1.0)

    def sound_speed(self, density, specific_energy=None):
        return np.sqrt(self.bulk_modulus / density)

    def pressure_into(self, density, specific_energy, out) -> None:
        _linear_bulk_pressure(density, self.bulk_modulus, self.reference_density, out)


@numba.njit(cache=True, parallel=True)
def _ideal_gas_state(density, specific_energy, gamma_minus_one, gamma_gamma_minus_one, pressure, sound_speed):
    """P = (gamma - 1) rho e (eq. 4.4) and c = sqrt(max(gamma (gamma - 1) e, 0)) per particle."""
    for p in numba.prange(density.size):
        pressure[p] = gamma_minus_one * density[p] * specific_energy[p]
        sound_speed[p] = np.sqrt(max(gamma_gamma_minus_one * specific_energy[p], 0.0))


@numba.njit(cache=True, parallel=True)
def _linear_bulk_pressure(density, bulk_modulus, reference_density, out):
    """P = K (rho / rho_0 - 1) per particle (eq. 3.17)."""
    for p in numba.prange(out.size):
        out[p] = bulk_modulus * (density[p] / reference_density - 1.0)
