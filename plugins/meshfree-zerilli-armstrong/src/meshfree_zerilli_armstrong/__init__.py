"""The Zerilli-Armstrong flow stress of fcc metals, as a meshfree material plugin.

Zerilli & Armstrong (1987), "Dislocation-mechanics-based constitutive relations for material
dynamics calculations", J. Appl. Phys. 61:1816, eq. (12) for fcc metals:

    sigma_Y = C0 + C2 sqrt(eps_p) exp(-C3 T + C4 T ln(rate / rate_0))

with T the absolute temperature. For OFHC copper the paper gives C0 = 65 MPa (the athermal
stress with the grain-size term), C2 = 890 MPa, C3 = 0.0028 /K and C4 = 0.000115 /K, with
rates in 1/s (rate_0 = 1/s). The rate ratio is clamped at 1 from below, as the Johnson-Cook
rate term of meshfree is, so that a particle at rest keeps the quasi-static flow stress.

The material is a `meshfree.materials.J2Plasticity`: the trial stress, the radial return,
the plastic work and the heating are meshfree's; only the flow stress is this plugin's, given
as a plain scalar function (`flow_stress_kernel`) that meshfree compiles into its return map,
so the plugin runs at the speed of a built-in material.
"""

from __future__ import annotations

import numpy as np
from attrs import field, frozen, validators
from meshfree.materials import J2Plasticity

__all__ = ["ZerilliArmstrongFCC"]


@frozen(kw_only=True)
class ZerilliArmstrongFCC(J2Plasticity):
    """Zerilli-Armstrong fcc flow stress (module docstring) on meshfree's J2 update.

    Parameters (besides those of `J2Plasticity`): ``athermal_stress`` C0 [Pa],
    ``hardening_modulus`` C2 [Pa], ``thermal_softening`` C3 [1/K], ``rate_sensitivity``
    C4 [1/K], ``reference_strain_rate`` [1/s].
    """

    athermal_stress: float = field(converter=float, validator=validators.ge(0.0))
    hardening_modulus: float = field(converter=float, validator=validators.gt(0.0))
    thermal_softening: float = field(converter=float, validator=validators.ge(0.0))
    rate_sensitivity: float = field(converter=float, validator=validators.ge(0.0))
    reference_strain_rate: float = field(default=1.0, converter=float, validator=validators.gt(0.0))

    @classmethod
    def ofhc_copper(cls, **overrides) -> "ZerilliArmstrongFCC":
        """OFHC copper: the flow-stress constants of Zerilli & Armstrong (1987); rho = 8960
        kg/m^3, mu = 46.27 GPa, K = 129.17 GPa (E = 124 GPa, nu = 0.34), C = 383 J/(kg K)."""
        from meshfree.eos import LinearBulk

        values = dict(
            eos=LinearBulk(bulk_modulus=129.17e9, reference_density=8960.0), shear_modulus=46.27e9,
            specific_heat=383.0, room_temperature=295.0, athermal_stress=65e6, hardening_modulus=890e6,
            thermal_softening=0.0028, rate_sensitivity=0.000115,
        )
        values.update(overrides)
        return cls(**values)

    def flow_stress(self, plastic_strain, strain_rate, temperature) -> np.ndarray:
        ratio = np.maximum(np.asarray(strain_rate, dtype=float) / self.reference_strain_rate, 1.0)
        exponent = -self.thermal_softening * temperature + self.rate_sensitivity * temperature * np.log(ratio)
        return self.athermal_stress + self.hardening_modulus * np.sqrt(np.maximum(plastic_strain, 0.0)) * np.exp(exponent)

    @staticmethod
    def flow_stress_kernel(plastic_strain, strain_rate, temperature, parameters):
        """`flow_stress` of one particle."""
        c0, c2, c3, c4, reference_rate = parameters
        ratio = max(strain_rate / reference_rate, 1.0)
        exponent = -c3 * temperature + c4 * temperature * np.log(ratio)
        return c0 + c2 * np.sqrt(max(plastic_strain, 0.0)) * np.exp(exponent)

    @staticmethod
    def elastic_floor_kernel(temperature, parameters):
        """C0: the thermal term is never negative."""
        return parameters[0]

    @property
    def flow_stress_parameters(self):
        return (self.athermal_stress, self.hardening_modulus, self.thermal_softening, self.rate_sensitivity,
                self.reference_strain_rate)
