"""Flow-stress laws as components of their own.

A `FlowStress` gives sigma_Y(eps_p, rate, T) twice, as every compiled component does: on
arrays (``flow_stress``) and as a plain scalar function (``kernel``) with a tuple of floats
(``parameters``) that meshfree compiles into the J2 return map (`meshfree.specialise`); an
optional ``elastic_floor`` bounds it from below at a temperature. `meshfree.materials.Solid`
is a J2 solid whose strength is such a component and whose EOS is any of the density alone:

    Solid(eos=MieGruneisen.steel_4340(), strength=JohnsonCookFlowStress(...), shear_modulus=..., ...)

so Johnson-Cook on a Mie-Grueneisen EOS is a composition, not a class. Flow-stress laws
register in the ``meshfree.flow_stresses`` entry-point group; a material file names one in a
``[material.strength]`` table. The built-in laws are those of `meshfree.materials.JohnsonCook`
and `meshfree.materials.VonMisesLinearHardening`, whose kernels are these laws' own functions.

Examples
--------
>>> import meshfree as mf
>>> law = mf.strength.LinearHardeningFlowStress(yield_stress=400e6, hardening_modulus=100e6)
>>> law.kernel(0.5, 0.0, 293.0, law.parameters) / 1e6
450.0
"""

from __future__ import annotations

import abc

import numpy as np
from attrs import field, frozen, validators

__all__ = ["FlowStress", "JohnsonCookFlowStress", "LinearHardeningFlowStress", "flow_stress_johnson_cook"]


@frozen(kw_only=True)
class FlowStress(abc.ABC):
    """sigma_Y of a J2 solid (module docstring). Subclasses implement ``flow_stress`` on
    arrays and give ``kernel(plastic_strain, strain_rate, temperature, parameters)`` as a
    plain ``@staticmethod`` with ``parameters``; ``elastic_floor(temperature, parameters)``
    (a lower bound of sigma_Y) is optional."""

    kernel = None
    elastic_floor = None

    @property
    def name(self) -> str:
        return type(self).__name__

    @property
    def parameters(self) -> tuple[float, ...]:
        return ()

    @abc.abstractmethod
    def flow_stress(self, plastic_strain, strain_rate, temperature) -> np.ndarray:
        """sigma_Y [Pa] on arrays."""


def _above_room(instance, attribute, value):
    if not value > instance.room_temperature:
        raise ValueError(f"melt_temperature={value} K must exceed room_temperature={instance.room_temperature} K")


@frozen(kw_only=True)
class JohnsonCookFlowStress(FlowStress):
    """Johnson & Cook (1983; Batra & Zhang 2008, eq. 3.7) with the clamps of
    `meshfree.materials.JohnsonCook`, whose kernel this is:
    ``(A + B eps_p**n)(1 + C ln(max(rate / rate_0, 1)))(1 - T***m)``, T* in [0, 1]."""

    yield_stress: float = field(converter=float, validator=validators.gt(0.0))  # A [Pa]
    hardening_modulus: float = field(converter=float, validator=validators.ge(0.0))  # B [Pa]
    hardening_exponent: float = field(converter=float, validator=validators.gt(0.0))  # n [-]
    strain_rate_coefficient: float = field(default=0.0, converter=float, validator=validators.ge(0.0))  # C [-]
    thermal_exponent: float = field(default=1.0, converter=float, validator=validators.gt(0.0))  # m [-]
    reference_strain_rate: float = field(default=1.0, converter=float, validator=validators.gt(0.0))  # [1/s]
    room_temperature: float = field(default=293.0, converter=float, validator=validators.gt(0.0))  # T_room [K]
    melt_temperature: float = field(converter=float, validator=_above_room)  # T_melt [K]

    @staticmethod
    def kernel(plastic_strain, strain_rate, temperature, parameters):
        """sigma_Y of one particle (eq. 3.7 with its clamps); the powers and the logarithm are
        taken only where they differ from their value at the clamps."""
        A, B, n_exponent, C, reference_rate, m, room_temperature, melt_temperature = parameters
        hardening = A + B * plastic_strain**n_exponent if plastic_strain > 0.0 else A
        ratio = strain_rate / reference_rate
        rate_factor = 1.0 + C * np.log(ratio) if ratio > 1.0 else 1.0
        homologous = (temperature - room_temperature) / (melt_temperature - room_temperature)
        homologous = min(max(homologous, 0.0), 1.0)
        softening = 1.0 - homologous**m if homologous > 0.0 else 1.0
        return hardening * rate_factor * softening

    @staticmethod
    def elastic_floor(temperature, parameters):
        """A (1 - T*) where m >= 1 (each factor of eq. 3.7 is at least its clamp and
        T*^m <= T*), else 0."""
        A, B, n_exponent, C, reference_rate, m, room_temperature, melt_temperature = parameters
        if m < 1.0:
            return 0.0
        homologous = min(max((temperature - room_temperature) / (melt_temperature - room_temperature), 0.0), 1.0)
        return A * (1.0 - homologous)

    @property
    def parameters(self):
        return (self.yield_stress, self.hardening_modulus, self.hardening_exponent, self.strain_rate_coefficient,
                self.reference_strain_rate, self.thermal_exponent, self.room_temperature, self.melt_temperature)

    def flow_stress(self, plastic_strain, strain_rate, temperature):
        return flow_stress_johnson_cook(self, plastic_strain, strain_rate, temperature)


@frozen(kw_only=True)
class LinearHardeningFlowStress(FlowStress):
    """``sigma_Y = yield_stress + hardening_modulus eps_p`` (the law of
    `meshfree.materials.VonMisesLinearHardening`, whose kernel this is)."""

    yield_stress: float = field(converter=float, validator=validators.gt(0.0))  # sigma_Y0 [Pa]
    hardening_modulus: float = field(default=0.0, converter=float, validator=validators.ge(0.0))  # H [Pa]

    @staticmethod
    def kernel(plastic_strain, strain_rate, temperature, parameters):
        yield_stress, hardening_modulus = parameters
        return yield_stress + hardening_modulus * plastic_strain

    @staticmethod
    def elastic_floor(temperature, parameters):
        """sigma_Y0 (H >= 0 and eps_p >= 0)."""
        return parameters[0]

    @property
    def parameters(self):
        return (self.yield_stress, self.hardening_modulus)

    def flow_stress(self, plastic_strain, strain_rate, temperature):
        return self.yield_stress + self.hardening_modulus * plastic_strain


def flow_stress_johnson_cook(law, plastic_strain, strain_rate, temperature):
    """(A + B eps_p**n)(1 + C ln(max(rate / rate_0, 1)))(1 - T*^m), T* clamped to [0, 1], on
    arrays; ``law`` is anything with Johnson-Cook's parameter names."""
    hardening = law.yield_stress + law.hardening_modulus * np.power(plastic_strain, law.hardening_exponent)
    rate_factor = 1.0 + law.strain_rate_coefficient * np.log(np.maximum(strain_rate / law.reference_strain_rate, 1.0))
    homologous = np.clip((temperature - law.room_temperature) / (law.melt_temperature - law.room_temperature), 0.0, 1.0)
    return hardening * rate_factor * (1.0 - homologous**law.thermal_exponent)
