"""Optional dissipation: artificial viscosity and artificial heat conduction.

Both are off by default: the paper's MSPH runs use conservative smoothing as their only
dissipation (Batra & Zhang 2008, section 4.1). Both are written in continuum form, on the
basis builder's derivatives, because MSPH derivatives are not pairwise sums.
"""

from __future__ import annotations

import numpy as np
from attrs import field, frozen, validators

__all__ = ["MonaghanViscosity", "ArtificialHeatConduction"]


@frozen(kw_only=True)
class MonaghanViscosity:
    """Monaghan's artificial viscosity in its bulk (divergence) form (Monaghan 1992, eq. 4.2;
    Monaghan & Gingold 1983).

    The pair term ``Pi_ab = (-alpha c mu + beta mu**2) / rho`` with ``mu ~ h div U`` becomes a
    viscous pressure added to P in the momentum and energy equations:

        q = rho (-alpha c mu + beta mu**2),   mu = h min(div U, 0)

    so it acts in compression only. Typical values: gas alpha = 1, beta = 2.
    """

    alpha: float = field(default=1.0, converter=float, validator=validators.ge(0.0))
    beta: float = field(default=2.0, converter=float, validator=validators.ge(0.0))

    def pressure(self, density, sound_speed, smoothing_length, divergence) -> np.ndarray:
        mu = smoothing_length * np.minimum(divergence, 0.0)
        return density * (-self.alpha * sound_speed * mu + self.beta * mu * mu)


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
