"""Optional dissipation: artificial viscosity and artificial heat conduction.

Both are off by default: the paper's MSPH runs use conservative smoothing as their only
dissipation (Batra & Zhang 2008, section 4.1). The viscosity is a pairwise SPH sum; the heat
conduction is written in continuum form on the basis builder's derivatives.
"""

from __future__ import annotations

import numpy as np
from attrs import field, frozen, validators

from . import _assembly

__all__ = ["MonaghanViscosity", "ArtificialHeatConduction"]


@frozen(kw_only=True)
class MonaghanViscosity:
    """Monaghan's pairwise artificial viscosity (Monaghan 1992, eqs. 4.1-4.2), applied over the
    step's neighbour pairs:

        Pi_ij = (-alpha c_ij mu_ij + beta mu_ij**2) / rho_ij   where (U_i - U_j).(x_i - x_j) < 0
        mu_ij = h_ij (U_i - U_j).(x_i - x_j) / (r_ij**2 + 0.01 h_ij**2)
        dU_i/dt += -sum_j m_j Pi_ij grad_i W_ij,   de_i/dt += 1/2 sum_j m_j Pi_ij U_ij . grad_i W_ij

    It is pairwise antisymmetric, so it keeps approaching particles apart. In radial and
    axisymmetric geometries the pair masses are the planar-equivalent ``m_j = rho_j D_j**d``
    with D_j the local spacing in the computational coordinates, i.e. the ring mass divided by
    its perimeter (Johnson's axisymmetric SPH, the paper's ref. [16]). Typical values: gas
    alpha = 1, beta = 2.
    """

    alpha: float = field(default=1.0, converter=float, validator=validators.ge(0.0))
    beta: float = field(default=2.0, converter=float, validator=validators.ge(0.0))

    def rates(self, state, derivatives, geometry) -> tuple[np.ndarray, np.ndarray]:
        """(dU/dt, de/dt) of the viscosity at the real particles."""
        cloud = derivatives.cloud
        kernel = derivatives.builder.kernel
        neighbors = derivatives.operators.neighbors
        points = cloud.points
        spacing = geometry.particle_spacing(state.position, state.mass / state.density)
        weights = cloud.scalars(spacing**geometry.dim)
        h = cloud.smoothing_length
        owners, partners = neighbors.owners(), neighbors.indices
        r = np.linalg.norm(points[owners] - points[partners], axis=1)
        _, w_dq, _ = kernel.profiles(r / (0.5 * (h[owners] + h[partners])))
        return _assembly.monaghan_viscosity(
            points, cloud.vectors(state.velocity), cloud.scalars(state.density), cloud.scalars(state.sound_speed),
            h, weights, neighbors.offsets, partners, w_dq, kernel.normalisation(geometry.dim),
            self.alpha, self.beta, cloud.real_count,
        )


@frozen(kw_only=True)
class ArtificialHeatConduction:
    """Artificial heat conduction, the remedy for wall heating that the paper names (Noh 1987;
    Price 2008, eq. 28, in continuum form).

        de/dt += div(kappa grad e) / rho,   kappa = alpha_u rho h v_sig,
        v_sig = sqrt(h |grad P| / rho)

    (Price's signal speed ``sqrt(|P_a - P_b| / rho)`` with ``|P_a - P_b| ~ h |grad P|``), so the
    conduction vanishes where the pressure is uniform.
    """

    alpha: float = field(default=1.0, converter=float, validator=validators.ge(0.0))

    def conductivity(self, density, smoothing_length, pressure_gradient_norm) -> np.ndarray:
        signal_speed = np.sqrt(smoothing_length * pressure_gradient_norm / density)
        return self.alpha * density * smoothing_length * signal_speed
