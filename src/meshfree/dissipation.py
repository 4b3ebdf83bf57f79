"""Optional dissipation: artificial viscosity and artificial heat conduction.

All are off by default in `meshfree.balance.BalanceLaws`: the paper's MSPH runs use
conservative smoothing as their only dissipation (Batra & Zhang 2008, section 4.1).

- `MonaghanViscosity`: a pairwise SPH sum over the current neighbour pairs.
- `CompressionViscosity`: a viscous pressure q from the strongest compression rate, in
  continuum form on the basis builder's derivatives (any formulation, including the
  total-Lagrangian one).
- `ArtificialHeatConduction`: continuum form on the basis builder's derivatives.
- `BulkViscosity` and `HourglassViscosity`: the stabilisation of the variational solid
  formulation (`meshfree.formulations.VariationalSolid`), whose work is deposited as heat.
"""

from __future__ import annotations

import abc

import numba
import numpy as np
from attrs import field, frozen, validators


__all__ = [
    "ArtificialViscosity", "MonaghanViscosity", "CompressionViscosity", "ArtificialHeatConduction",
    "BulkViscosity", "HourglassViscosity",
]


@frozen(kw_only=True)
class ArtificialViscosity(abc.ABC):
    """Shock dissipation added to the momentum and energy balances.

    ``rates(state, derivatives, geometry, kinematics)`` gives ``(dU/dt, de/dt)`` at the real
    particles; ``pairwise`` says whether it sums over the current neighbour pairs (and so
    needs the neighbours in the current configuration).

    A viscous pressure of the local compression rate s may also give it as a plain scalar
    ``@staticmethod`` ``pressure_kernel(density, smoothing_length, sound_speed, compression,
    parameters) -> q`` with ``kernel_parameters``, the floats it reads: the compiled gas step
    (`meshfree.formulations.gas`) then runs it in its loops (`meshfree.specialise`).
    """

    pairwise: bool = field(default=False, init=False)
    #: ``(density, smoothing_length, sound_speed, compression, parameters) -> q``, or None.
    pressure_kernel = None

    @property
    def kernel_parameters(self) -> tuple[float, ...]:
        return ()

    @property
    def name(self) -> str:
        return type(self).__name__

    @abc.abstractmethod
    def rates(self, state, derivatives, geometry, kinematics) -> tuple[np.ndarray, np.ndarray]: ...


@frozen(kw_only=True)
class MonaghanViscosity(ArtificialViscosity):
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
    pairwise: bool = field(default=True, init=False)

    def rates(self, state, derivatives, geometry, kinematics=None) -> tuple[np.ndarray, np.ndarray]:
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
        return _monaghan_viscosity(
            points, cloud.vectors(state.velocity), cloud.scalars(state.density), cloud.scalars(state.sound_speed),
            h, weights, neighbors.offsets, partners, w_dq, kernel.normalisation(geometry.dim),
            self.alpha, self.beta, cloud.real_count,
        )


@frozen(kw_only=True)
class CompressionViscosity(ArtificialViscosity):
    """A viscous pressure from the strongest compression rate (von Neumann & Richtmyer 1950,
    J. Appl. Phys. 21:232, quadratic term; Landshoff 1955, Los Alamos report LA-1930, linear
    term), added to the pressure in the momentum and energy balances:

        s = max(-lambda_min(sym grad U), 0),   q = rho h s (alpha c + beta h s)
        dU/dt += -grad q / rho,                 de/dt += -(q / rho) div U

    ``lambda_min`` is the smallest eigenvalue of the symmetric part of the velocity gradient
    in the computational coordinates, without the hoop rate U_R / R. Following Wilkins
    (1980, J. Comput. Phys. 36:281), q measures the compression along the direction of
    strongest compression rather than div U: a gas converging uniformly onto an axis
    (U_R = -1, div U = -1/R) is not shocked and must not be heated, and a q from div U heats
    it ahead of the Noh shock. ``h`` is the current smoothing length. Typical values: alpha =
    1, beta = 2. Its heating is exactly the work of q, so it conserves total energy as far as
    the basis does.
    """

    alpha: float = field(default=1.0, converter=float, validator=validators.ge(0.0))
    beta: float = field(default=2.0, converter=float, validator=validators.ge(0.0))

    @staticmethod
    def pressure_kernel(density, smoothing_length, sound_speed, compression, parameters):
        """q = rho h s (alpha c + beta h s)."""
        alpha, beta = parameters
        return density * smoothing_length * compression * (alpha * sound_speed + beta * smoothing_length * compression)

    @property
    def kernel_parameters(self):
        return (self.alpha, self.beta)

    def viscous_pressure(self, state, kinematics) -> np.ndarray:
        gradient = kinematics.velocity_gradient
        symmetric = 0.5 * (gradient + np.swapaxes(gradient, 1, 2))
        if symmetric.shape[1] == 1:
            smallest = symmetric[:, 0, 0]
        else:
            smallest = np.linalg.eigvalsh(symmetric)[:, 0]
        compression = np.maximum(-smallest, 0.0)
        h = state.smoothing_length
        return state.density * h * compression * (self.alpha * state.sound_speed + self.beta * h * compression)

    def rates(self, state, derivatives, geometry, kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(dU/dt, de/dt) of the viscous pressure at the real particles."""
        q = self.viscous_pressure(state, kinematics)
        if not np.any(q):
            return 0.0, 0.0
        acceleration = -derivatives.gradient(q) / state.density[:, None]
        heating = -q / state.density * kinematics.divergence
        return acceleration, heating


@frozen(kw_only=True)
class ArtificialHeatConduction:
    """Artificial heat conduction, the remedy for wall heating that the paper names (Noh 1987;
    Price 2008, eq. 28, in continuum form)::

        de/dt += div(kappa grad e) / rho,   kappa = alpha_u rho h v_sig,
        v_sig = sqrt(h |grad P| / rho)

    (Price's signal speed ``sqrt(|P_a - P_b| / rho)`` with ``|P_a - P_b| ~ h |grad P|``), so the
    conduction vanishes where the pressure is uniform.
    """

    alpha: float = field(default=1.0, converter=float, validator=validators.ge(0.0))

    def conductivity(self, density, smoothing_length, pressure_gradient_norm) -> np.ndarray:
        signal_speed = np.sqrt(smoothing_length * pressure_gradient_norm / density)
        return self.alpha * density * smoothing_length * signal_speed


@frozen(kw_only=True)
class BulkViscosity:
    """A viscous pressure on volumetric compression only (von Neumann & Richtmyer 1950,
    J. Appl. Phys. 21:232; the bulk viscosity of explicit solid codes, e.g. Hallquist,
    LS-DYNA Theory Manual, 2006, section 18):

        q = rho h s (linear c + quadratic h s),   s = max(-div U, 0)

    with ``h`` the current smoothing length. It is added to the pressure, so the internal
    force does its work; that work, ``q s / rho`` per unit mass and time, is never negative and
    is deposited as heat. Defaults: linear 0.06, quadratic 1.5 (the explicit-code defaults
    Q2 = 0.06, Q1 = 1.5 with the length taken as h).
    """

    linear: float = field(default=0.06, converter=float, validator=validators.ge(0.0))
    quadratic: float = field(default=1.5, converter=float, validator=validators.ge(0.0))

    def viscous_pressure(self, density, sound_speed, smoothing_length, divergence) -> np.ndarray:
        compression = np.maximum(-divergence, 0.0)
        return density * smoothing_length * compression * (
            self.linear * sound_speed + self.quadratic * smoothing_length * compression)


@numba.njit(cache=True)
def bulk_viscous_pressure(density, sound_speed, smoothing_length, divergence, linear, quadratic):
    """`BulkViscosity.viscous_pressure` of one particle, for the compiled solid step."""
    compression = max(-divergence, 0.0)
    return density * smoothing_length * compression * (linear * sound_speed + quadratic * smoothing_length * compression)


@frozen(kw_only=True)
class HourglassViscosity:
    """Viscous control of the modes that a particle's gradient does not see
    (`meshfree.formulations.variational`): the Rayleigh dissipation function::

        D = 1/2 sum_i V0_i mu_i sum_j w_ij |Fdot_i X_ij - v_ij|^2 / |X_ij|^2,
        mu_i = coefficient * rho_i c_i h_i,

    with ``w_ij`` the kernel weights of the reference basis normalised per particle. The
    force is ``-dD/dv``: it vanishes for any velocity field that is linear over a support and
    removes exactly ``2 D``, which is deposited as heat (Flanagan & Belytschko 1981,
    Int. J. Numer. Meth. Engng 17:679, viscous form; the hourglass error of Ganzenmueller
    2015, Comput. Methods Appl. Mech. Engrg. 286:87).
    """

    coefficient: float = field(default=0.1, converter=float, validator=validators.ge(0.0))


@numba.njit(cache=True, parallel=True)
def _monaghan_viscosity(points, velocity, density, sound_speed, smoothing_length, weights, offsets, indices,
                       w_dq, sigma, alpha, beta, real_count):
    """Monaghan's pairwise artificial viscosity (Monaghan 1992, eqs. 4.1-4.2).

    Pi_ij = (-alpha c_ij mu_ij + beta mu_ij**2) / rho_ij where v_ij . x_ij < 0, with
    mu_ij = h_ij v_ij . x_ij / (r_ij**2 + 0.01 h_ij**2) and pair means c_ij, rho_ij, h_ij;
    dU_i/dt = -sum_j m_j Pi_ij grad_i W_ij and de_i/dt = 1/2 sum_j m_j Pi_ij v_ij . grad_i W_ij,
    with m_j = rho_j * weights_j. ``w_dq`` is the kernel's dw/dq at q = r_ij / h_ij per pair.
    """
    dim = points.shape[1]
    acceleration = np.zeros((real_count, dim))
    energy_rate = np.zeros(real_count)
    for i in numba.prange(real_count):
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            if j == i:
                continue
            v_dot_x = 0.0
            r2 = 0.0
            for a in range(dim):
                dx = points[i, a] - points[j, a]
                v_dot_x += (velocity[i, a] - velocity[j, a]) * dx
                r2 += dx * dx
            if v_dot_x >= 0.0:
                continue
            h = 0.5 * (smoothing_length[i] + smoothing_length[j])
            r = np.sqrt(r2)
            mu = h * v_dot_x / (r2 + 0.01 * h * h)
            c = 0.5 * (sound_speed[i] + sound_speed[j])
            rho = 0.5 * (density[i] + density[j])
            pi_ij = (-alpha * c * mu + beta * mu * mu) / rho
            # grad_i W_ij = sigma / h**(dim+1) w'(q) (x_i - x_j) / r
            factor = sigma / h ** (dim + 1) * w_dq[p] / r
            m_j = density[j] * weights[j]
            work = 0.0
            for a in range(dim):
                grad = factor * (points[i, a] - points[j, a])
                acceleration[i, a] -= m_j * pi_ij * grad
                work += (velocity[i, a] - velocity[j, a]) * grad
            energy_rate[i] += 0.5 * m_j * pi_ij * work
    return acceleration, energy_rate
