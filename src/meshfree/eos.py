"""Equations of state: pressure and sound speed from the thermodynamic state.

An `EOS` declares the fields it reads (``density``, and ``specific_energy`` where the
pressure depends on it) so that a scene carries the energy equation only when it is needed.
It gives its state twice: as numpy methods on arrays, and as one plain scalar function,
`EOS.state_kernel`, with a tuple of floats, `EOS.kernel_parameters`, that the materials
compile into their loops (`meshfree.specialise`), so that an EOS of a plugin runs at the speed
of a built-in one. An EOS without a kernel still works, on its numpy methods, more slowly.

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

import numpy as np
from attrs import field, frozen, validators

__all__ = ["EOS", "IdealGasEOS", "LinearBulk", "MieGruneisen"]


@frozen(kw_only=True)
class EOS(abc.ABC):
    """Pressure P(rho, e) and sound speed c(rho, e). Subclasses set ``reads`` and implement
    ``pressure`` and ``sound_speed`` on arrays (vectorised, no loops over particles).

    For the compiled loops a subclass also gives ``state_kernel(density, specific_energy,
    parameters) -> (P, K, c)`` as a plain ``@staticmethod`` (numba compiles it; no numpy
    arrays inside), with K = rho dP/drho the tangent bulk modulus and c the adiabatic sound
    speed, and ``kernel_parameters``, the floats it reads. A solid's EOS (``reads`` =
    ``{"density"}``) gives ``energy_potential``, the energy stored per unit mass, so that the
    energy account can book it.
    """

    reads: ClassVar[frozenset[str]]
    #: ``(density, specific_energy, parameters) -> (P, K, c)``; None: numpy methods only.
    state_kernel: ClassVar[object] = None

    @property
    def kernel_parameters(self) -> tuple[float, ...]:
        """The floats `state_kernel` reads, in its order."""
        return ()

    def energy_potential(self, density: np.ndarray) -> np.ndarray:
        """Stored energy per unit mass [J/kg] of a solid's EOS: the integral of P dV / m from
        the reference density, whose pressure is its derivative."""
        raise NotImplementedError(f"{type(self).__name__} gives no energy_potential(density), so a solid cannot book "
                                  f"its stored energy")

    def tangent_bulk_modulus(self, density, specific_energy=None) -> np.ndarray:
        """K = rho dP/drho at constant entropy (default rho c**2)."""
        return density * self.sound_speed(density, specific_energy) ** 2

    @abc.abstractmethod
    def pressure(self, density: np.ndarray, specific_energy: np.ndarray | None) -> np.ndarray:
        """P [Pa]."""

    @abc.abstractmethod
    def sound_speed(self, density: np.ndarray, specific_energy: np.ndarray | None) -> np.ndarray:
        """Adiabatic sound speed c [m/s]."""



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

    @staticmethod
    def state_kernel(density, specific_energy, parameters):
        """P = (gamma - 1) rho e, K = gamma P, c = sqrt(max(gamma (gamma - 1) e, 0))."""
        gamma_minus_one, gamma_gamma_minus_one = parameters
        pressure = gamma_minus_one * density * specific_energy
        return pressure, gamma_gamma_minus_one * density * specific_energy, np.sqrt(
            max(gamma_gamma_minus_one * specific_energy, 0.0))

    @property
    def kernel_parameters(self):
        return (self.gamma - 1.0, self.gamma * (self.gamma - 1.0))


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

    @staticmethod
    def state_kernel(density, specific_energy, parameters):
        """P = K (rho / rho_0 - 1) (eq. 3.17), the constant K, c = sqrt(K / rho)."""
        bulk_modulus, reference_density = parameters
        return bulk_modulus * (density / reference_density - 1.0), bulk_modulus, np.sqrt(bulk_modulus / density)

    @property
    def kernel_parameters(self):
        return (self.bulk_modulus, self.reference_density)

    def tangent_bulk_modulus(self, density, specific_energy=None):
        return np.full_like(np.asarray(density, dtype=float), self.bulk_modulus)

    def energy_potential(self, density):
        """``K (J - 1 - ln J) / rho_0`` with ``J = rho_0 / rho``: the exact potential of eq. 3.17."""
        ratio = self.reference_density / density
        return self.bulk_modulus * (ratio - 1.0 - np.log(ratio)) / self.reference_density


#: Gauss-Legendre nodes and weights on [0, 1] for the Mie-Grueneisen energy potential: the
#: integrand is a rational function smooth on the compressions a solid reaches (s eta < 0.5),
#: where 24 points integrate it to round-off.
_LEGENDRE_NODES, _LEGENDRE_WEIGHTS = np.polynomial.legendre.leggauss(24)
_GAUSS_NODES, _GAUSS_WEIGHTS = 0.5 * (_LEGENDRE_NODES + 1.0), 0.5 * _LEGENDRE_WEIGHTS


@frozen(kw_only=True)
class MieGruneisen(EOS):
    """The Mie-Grueneisen EOS referenced to the shock Hugoniot ``U_s = c_0 + s u_p``, in the
    form of the impact codes (e.g. Meyers, Dynamic Behavior of Materials, 1994, eq. 5.21;
    LS-DYNA's ``*EOS_GRUNEISEN`` with S2 = S3 = 0), on the Hugoniot's cold side:

        eta = 1 - rho_0 / rho
        P = rho_0 c_0**2 eta (1 - Gamma_0 eta / 2) / (1 - s eta)**2     in compression (eta > 0)
        P = rho_0 c_0**2 eta                                            in tension

    The thermal term Gamma_0 rho_0 (e - e_H) is not carried: the solids of meshfree track
    temperature, not internal energy, and the work of a thermal pressure on the heat would
    need a thermo-elastic coupling they do not have. So P depends on the density alone, and
    its `energy_potential` is exact (the energy account closes). At small strain it is the
    linear bulk law with K = rho_0 c_0**2; it stiffens with compression as the Hugoniot does.
    Valid while ``s eta < 1`` (the Hugoniot's limit compression); ``check`` of a run rejects
    nothing, but the pressure grows without bound there.
    """

    reference_density: float = field(converter=float, validator=validators.gt(0.0))  # rho_0 [kg/m^3]
    bulk_sound_speed: float = field(converter=float, validator=validators.gt(0.0))  # c_0 [m/s]
    hugoniot_slope: float = field(converter=float, validator=validators.ge(0.0))  # s [-]
    gruneisen_gamma: float = field(converter=float, validator=validators.ge(0.0))  # Gamma_0 [-]
    reads = frozenset({"density"})

    @staticmethod
    def state_kernel(density, specific_energy, parameters):
        """P of the class docstring, K = rho dP/drho = (rho_0 / rho) dP/deta, c = sqrt(K / rho)."""
        reference_density, stiffness, slope, gamma = parameters  # stiffness = rho_0 c_0**2
        eta = 1.0 - reference_density / density
        if eta > 0.0:
            denominator = 1.0 - slope * eta
            pressure = stiffness * eta * (1.0 - 0.5 * gamma * eta) / (denominator * denominator)
            derivative = stiffness * ((1.0 - gamma * eta) * denominator
                                      + 2.0 * slope * eta * (1.0 - 0.5 * gamma * eta)) / (denominator * denominator * denominator)
        else:
            pressure = stiffness * eta
            derivative = stiffness
        modulus = reference_density / density * derivative
        return pressure, modulus, np.sqrt(modulus / density)

    @property
    def kernel_parameters(self):
        return (self.reference_density, self.reference_density * self.bulk_sound_speed**2, self.hugoniot_slope,
                self.gruneisen_gamma)

    def _arrays(self, density):
        density = np.asarray(density, dtype=float)
        state = np.vectorize(lambda rho: self.state_kernel(rho, 0.0, self.kernel_parameters), otypes=[float] * 3)
        return state(density)

    def pressure(self, density, specific_energy=None):
        return self._arrays(density)[0]

    def sound_speed(self, density, specific_energy=None):
        return self._arrays(density)[2]

    def tangent_bulk_modulus(self, density, specific_energy=None):
        return self._arrays(density)[1]

    def energy_potential(self, density):
        """``(1 / rho_0) integral_0^eta P(eta') d eta'`` (dV = V_0 d eta per unit mass), by
        Gauss-Legendre quadrature in compression and in closed form, ``c_0**2 eta**2 / 2``, in
        tension."""
        eta = 1.0 - self.reference_density / np.asarray(density, dtype=float)
        stiffness = self.reference_density * self.bulk_sound_speed**2
        nodes = np.maximum(eta, 0.0)[..., None] * _GAUSS_NODES
        compressed = stiffness * nodes * (1.0 - 0.5 * self.gruneisen_gamma * nodes) / (1.0 - self.hugoniot_slope * nodes) ** 2
        compression = np.maximum(eta, 0.0) * (compressed @ _GAUSS_WEIGHTS) / self.reference_density
        return np.where(eta > 0.0, compression, 0.5 * self.bulk_sound_speed**2 * eta**2)

    @classmethod
    def steel_4340(cls) -> "MieGruneisen":
        """4340 steel: rho_0 = 7830 kg/m^3, c_0 = 4578 m/s, s = 1.33, Gamma_0 = 1.67 (Steinberg,
        Equation of State and Strength Properties of Selected Materials, LLNL UCRL-MA-106439,
        1996)."""
        return cls(reference_density=7830.0, bulk_sound_speed=4578.0, hugoniot_slope=1.33, gruneisen_gamma=1.67)
