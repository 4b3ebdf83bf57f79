"""The balance laws of mass, momentum and energy, written once for every geometry and every
material (Batra & Zhang 2008, eqs. 3.1-3.4 and 4.1-4.3).

With ``sigma = -P I + S`` and every spatial derivative from the basis builder:

    d rho/dt = -rho div U                                   (3.1, 4.1)
    rho dU/dt = div sigma                                   (3.2-3.3, 4.2)
    rho de/dt = sigma : D = -P div U + S : D                (3.4, 4.3)

``div U`` carries the geometry's curvature terms and their limits on the axis (see
`meshfree.geometry`). For an isotropic stress the hoop terms of ``div sigma`` cancel, so a gas
(no deviatoric stress) has ``rho dU/dt = -grad P`` in every geometry; the deviatoric stress
enters wherever the material carries one.

Two Lagrangian formulations evaluate them (`meshfree.formulations.collocation`):

- `UpdatedLagrangian`: the basis is rebuilt on the current particle positions every step
  and the density integrated from eq. 3.1.
- `TotalLagrangian`: the basis is built once, on the reference (initial) positions X, with fixed
  neighbours. Current gradients follow by the chain rule ``grad_x f = grad_X f . F^-1``
  with the deformation gradient ``F = dx/dX`` from the same basis, and the density from the
  mass balance in the reference configuration, ``rho = rho_0 / J`` with ``J`` the volume
  ratio of the geometry (for cylindrical symmetry ``J = (R / R_0) dR/dR_0``), which conserves
  each particle's mass exactly and stays consistent with where the particles are. The
  energy balance is unchanged (eq. 3.4 with the mapped div U). The paper calls MSPH, "like its predecessor the SPH
  method, total Lagrangian" (section 1) without giving the formulation; this is ours.
"""

from __future__ import annotations

import numpy as np
from attrs import field, frozen, validators

from .components import boolean
from .dissipation import ArtificialHeatConduction, ArtificialViscosity
from .geometry import Geometry
from .materials import Kinematics

__all__ = ["BalanceLaws"]


@frozen(kw_only=True)
class BalanceLaws:
    """Mass, momentum and (with ``energy=True``) energy balance.

    ``artificial_viscosity`` and ``heat_conduction`` are optional dissipation terms, off by
    default (the paper's configuration). The formulation that evaluates them (module
    docstring) is a separate component.
    """

    energy: bool = field(default=True, validator=boolean)
    artificial_viscosity: ArtificialViscosity | None = field(
        default=None, validator=validators.optional(validators.instance_of(ArtificialViscosity))
    )
    heat_conduction: ArtificialHeatConduction | None = field(
        default=None, validator=validators.optional(validators.instance_of(ArtificialHeatConduction))
    )

    @heat_conduction.validator
    def _conduction_needs_energy(self, attribute, value):
        if value is not None and not self.energy:
            raise ValueError("heat_conduction conducts specific energy; it needs energy=True")

    @property
    def name(self) -> str:
        return type(self).__name__

    @property
    def reads(self) -> frozenset[str]:
        names = {"position", "velocity", "mass", "density", "pressure", "smoothing_length"}
        if self.energy:
            names.add("specific_energy")
        if self.artificial_viscosity is not None:
            names.add("sound_speed")
        return frozenset(names)

    @property
    def writes(self) -> frozenset[str]:
        """Fields computed afresh each step from the others."""
        return frozenset({"acceleration"})

    @property
    def evolves(self) -> frozenset[str]:
        """Fields advanced in time, which therefore need initial values."""
        names = {"position", "velocity", "density"}
        if self.energy:
            names.add("specific_energy")
        return frozenset(names)

    def kinematics(self, state, derivatives, geometry: Geometry, on_axis) -> Kinematics:
        velocity_gradient = derivatives.vector_gradient(state.velocity)
        divergence = geometry.divergence(state.velocity, velocity_gradient, state.position, on_axis)
        full = geometry.full_velocity_gradient(velocity_gradient, state.velocity, state.position, on_axis)
        return Kinematics(velocity_gradient=velocity_gradient, full_velocity_gradient=full, divergence=divergence, on_axis=on_axis)

    def viscous_rates(self, state, derivatives, geometry, kinematics: Kinematics):
        """(dU/dt, de/dt) of the artificial viscosity, or (0, 0) without one."""
        if self.artificial_viscosity is None:
            return 0.0, 0.0
        return self.artificial_viscosity.rates(state, derivatives, geometry, kinematics)

    def first_order_rates(self, state, derivatives, geometry, kinematics: Kinematics, viscous_heating, *,
                          density: bool = True) -> dict:
        """d rho/dt (eq. 3.1; ``density=False`` in the total-Lagrangian form, whose density
        follows from the positions) and, with energy, de/dt (eq. 3.4) from the current velocity."""
        rates = {"density": -state.density * kinematics.divergence} if density else {}
        if self.energy:
            energy_rate = -state.pressure / state.density * kinematics.divergence + viscous_heating
            if "deviatoric_stress" in state:
                full = kinematics.full_velocity_gradient
                strain_rate = 0.5 * (full + np.swapaxes(full, 1, 2))
                energy_rate = energy_rate + np.einsum("nij,nij->n", state.deviatoric_stress, strain_rate) / state.density
            if self.heat_conduction is not None:
                energy_rate = energy_rate + self._conduction(state, derivatives, geometry, kinematics)
            rates["specific_energy"] = energy_rate
        return rates

    def _conduction(self, state, derivatives, geometry, kinematics):
        both = derivatives.gradient(np.column_stack([state.specific_energy, state.pressure]))
        energy_gradient, pressure_gradient = both[:, :, 0], both[:, :, 1]
        kappa = self.heat_conduction.conductivity(
            state.density, state.smoothing_length, np.linalg.norm(pressure_gradient, axis=1)
        )
        flux = kappa[:, None] * energy_gradient
        flux_gradient = derivatives.vector_gradient(flux)
        return geometry.divergence(flux, flux_gradient, state.position, kinematics.on_axis) / state.density

    def stress(self, state) -> np.ndarray:
        """The Cauchy stress sigma = -P I + S as (n, 3, 3)."""
        return state.deviatoric_stress - state.pressure[:, None, None] * np.eye(3)

    def acceleration(self, state, derivatives, geometry, on_axis, viscous_acceleration, adjust_stress=None) -> np.ndarray:
        """dU/dt = div sigma / rho (eqs. 3.2-3.3).

        A gas (no deviatoric stress) takes -grad P / rho, the hoop terms of an isotropic stress
        cancelling. A solid takes the divergence of the full stress, after the boundaries have
        adjusted a copy of it (``adjust_stress(stress)``, e.g. zero traction on free surfaces).
        """
        if "deviatoric_stress" not in state:
            return -derivatives.gradient(state.pressure) / state.density[:, None] + viscous_acceleration
        stress = self.stress(state)
        if adjust_stress is not None:
            adjust_stress(stress)
        gradient = derivatives.tensor_gradient(stress)
        divergence = geometry.stress_divergence(stress, gradient, state.position, on_axis)
        return divergence / state.density[:, None] + viscous_acceleration
