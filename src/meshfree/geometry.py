"""Coordinate geometries: the volume weights of particles and the curvature terms of the
balance laws.

- `Planar(dim)`: Cartesian coordinates in 1, 2 or 3 dimensions.
- `Axisymmetric()`: the meridional plane (R, Z) of a body of revolution without swirl
  (Batra & Zhang 2008, section 3).
- `CylindricalRadial()`: one coordinate R, cylindrical symmetry (the Noh problem, eqs. 4.1-4.3).
- `SphericalRadial()`: one coordinate r, spherical symmetry.

Volumes are per unit length in `CylindricalRadial` and per radian-free full revolution in the
others (a ring of radius R in `Axisymmetric` has volume ``2 pi R A``).

**Particles on the axis.** A ring volume ``2 pi R A`` vanishes at ``R = 0``. The tributary
volumes used here give each lattice particle the volume of the annulus (or shell) between
the midpoints to its neighbours: ``pi [min(R + D/2, R_o)**2 -
max(R - D/2, 0)**2]`` per unit length, so the axis particle is a disc of radius ``D/2`` and the
outermost particle's annulus ends at the outer surface. These volumes sum exactly to the
volume of the body, so the masses ``m = rho_0 V`` conserve the body's mass exactly.

**Curvature terms at the axis** (L'Hospital, paper after eq. 3.4): with ``U_R = 0`` on the
axis, ``U_R / R -> dU_R/dR``.
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import numpy as np
from attrs import field, frozen, validators

__all__ = ["Geometry", "Planar", "Axisymmetric", "CylindricalRadial", "SphericalRadial", "tributary_widths"]


def tributary_widths(coordinates: np.ndarray, spacing: float, lower: float, upper: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper edges of each lattice particle's cell along one axis: the midpoints
    ``x -+ D/2`` clipped to ``[lower, upper]``, so that the cells tile the interval."""
    return np.maximum(coordinates - 0.5 * spacing, lower), np.minimum(coordinates + 0.5 * spacing, upper)


@frozen
class Geometry(abc.ABC):
    """Coordinates of the computational space.

    Subclasses give:

    1. ``dim``: the number of coordinates;
    2. ``lattice_volumes(points, spacing, lower, upper)``: tributary volumes of a uniform
       lattice filling the box ``[lower, upper]`` (summing exactly to the body's volume);
       ``spacing`` is one value or one per axis;
    3. ``divergence(vector, gradient, points, on_axis)``: ``div u`` with its curvature terms
       and their limits on the axis;
    4. ``radial_axis``: the index of the radial coordinate, or None for planar geometries.
    """

    radial_axis: int | None = None

    @property
    @abc.abstractmethod
    def dim(self) -> int:
        """Number of coordinates."""

    @abc.abstractmethod
    def lattice_volumes(self, points, spacing, lower, upper) -> np.ndarray:
        """Tributary volumes of lattice particles in the box [lower, upper]."""

    @abc.abstractmethod
    def _curvature_divergence(self, vector, gradient, radius, on_axis) -> np.ndarray:
        """The curvature part of div u (zero for planar geometry)."""

    @abc.abstractmethod
    def full_velocity_gradient(self, velocity_gradient, velocity, points, on_axis) -> np.ndarray:
        """The (n, 3, 3) physical velocity gradient from the computational one: plane strain
        for planar 1-D and 2-D, the hoop rate U_R / R (dU_R/dR on the axis) for radial and
        axisymmetric geometries, whose axes are (R, Z, theta) and (r, theta, phi)."""

    @abc.abstractmethod
    def stress_divergence(self, stress, stress_gradient, points, on_axis) -> np.ndarray:
        """div sigma (n, d) from the physical (n, 3, 3) stress and the gradients
        ``stress_gradient[i, a, b, c] = d sigma_ab / d x_c`` of its in-plane components, with
        the hoop terms and their axis limits (eqs. 3.2-3.3)."""

    @abc.abstractmethod
    def cell_volume(self, points, width) -> np.ndarray:
        """Volume of a cell of edge ``width`` (in every coordinate) centred at each point,
        clipped at the axis: the inverse of `particle_spacing`."""

    #: Curved directions whose stretch is R / R_0: 0 planar, 1 cylindrical or axisymmetric
    #: (the hoop direction), 2 spherical.
    curved_directions: ClassVar[int] = 0
    #: True where this class's curvature terms are the standard ones of `curved_directions`
    #: k about `radial_axis` (div U = ... + k U_R / R, J = det F (R / R_0)**k, their limits on
    #: the axis), which compiled loops may write out instead of calling the methods
    #: (`meshfree.formulations.gas`); a subclass that overrides one of those methods below the
    #: class that declares it does not inherit the claim (`meshfree.specialise.declared_for`).
    standard_curvature: ClassVar[bool] = False
    #: The methods whose arithmetic `standard_curvature` stands for.
    CURVATURE_METHODS: ClassVar[tuple[str, ...]] = ("divergence", "_curvature_divergence", "full_velocity_gradient",
                                                    "volume_ratio", "stress_divergence")

    def volume_ratio(self, deformation_gradient, points, reference_points, on_axis) -> np.ndarray:
        """J = dV / dV_0 of the motion X -> x: ``det F`` over the computational coordinates
        times the hoop stretch ``R / R_0`` of each curved direction, whose limit on the axis
        (R = R_0 = 0) is ``dR/dR_0`` (L'Hospital, as for the hoop rate)."""
        F = deformation_gradient
        ratio = F[:, 0, 0].copy() if F.shape[1] == 1 else np.linalg.det(F)
        if self.curved_directions:
            axis = self.radial_axis
            with np.errstate(divide="ignore", invalid="ignore"):
                stretch = np.where(on_axis, F[:, axis, axis], points[:, axis] / np.where(on_axis, 1.0, reference_points[:, axis]))
            ratio = ratio * stretch**self.curved_directions
        return ratio

    def particle_spacing(self, points, volumes) -> np.ndarray:
        """The edge of the cell that has each particle's volume, ``cell_volume(x, D) = V``,
        solved by bisection (the cell volume grows with D): the local particle spacing."""
        low = np.zeros(points.shape[0])
        high = np.ones(points.shape[0]) * float(np.max(volumes)) ** (1.0 / self.dim)
        while np.any(self.cell_volume(points, high) < volumes):
            high = np.where(self.cell_volume(points, high) < volumes, 2.0 * high, high)
        for _ in range(60):
            middle = 0.5 * (low + high)
            small = self.cell_volume(points, middle) < volumes
            low, high = np.where(small, middle, low), np.where(small, high, middle)
        return 0.5 * (low + high)

    @property
    def name(self) -> str:
        return type(self).__name__

    def on_axis(self, points, smoothing_length) -> np.ndarray:
        """Particles on the symmetry axis (radius below 1e-6 h); none in planar geometry."""
        if self.radial_axis is None:
            return np.zeros(points.shape[0], dtype=bool)
        return np.abs(points[:, self.radial_axis]) < 1e-6 * smoothing_length

    def divergence(self, vector, gradient, points, on_axis) -> np.ndarray:
        """div u from the basis gradient ``gradient[i, a, b] = d u_a / d x_b``."""
        trace = np.trace(gradient, axis1=1, axis2=2)
        return trace + self._curvature_divergence(vector, gradient, points[:, self.radial_axis] if self.radial_axis is not None else None, on_axis)

    def check_points(self, points) -> None:
        if points.ndim != 2 or points.shape[1] != self.dim:
            raise ValueError(f"{self.name} is {self.dim}-D; positions have shape {points.shape}, expected (n, {self.dim})")
        if self.radial_axis is not None and np.any(points[:, self.radial_axis] < 0.0):
            bad = int(np.flatnonzero(points[:, self.radial_axis] < 0.0)[0])
            raise ValueError(f"{self.name} needs radius >= 0; particle {bad} is at {points[bad].tolist()}")


def _hoop_ratio(vector_radial, radius, gradient_radial, on_axis):
    """U_R / R, replaced by dU_R/dR on the axis (L'Hospital with U_R = 0 there)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(on_axis, gradient_radial, vector_radial / np.where(on_axis, 1.0, radius))
    return ratio


@frozen
class Planar(Geometry):
    """Cartesian coordinates in ``dimension`` = 1, 2 or 3 dimensions."""

    dimension: int = field(default=2, validator=validators.in_((1, 2, 3)))
    standard_curvature: ClassVar[bool] = True

    @property
    def dim(self):
        return self.dimension

    def lattice_volumes(self, points, spacing, lower, upper):
        spacing = np.broadcast_to(np.asarray(spacing, dtype=float), (self.dim,))
        volume = np.ones(points.shape[0])
        for axis in range(self.dim):
            low, high = tributary_widths(points[:, axis], spacing[axis], lower[axis], upper[axis])
            volume *= high - low
        return volume

    def _curvature_divergence(self, vector, gradient, radius, on_axis):
        return 0.0

    def cell_volume(self, points, width):
        return width**self.dim

    def full_velocity_gradient(self, velocity_gradient, velocity, points, on_axis):
        full = np.zeros((velocity_gradient.shape[0], 3, 3))
        full[:, : self.dim, : self.dim] = velocity_gradient
        return full

    def stress_divergence(self, stress, stress_gradient, points, on_axis):
        return np.einsum("nabb->na", stress_gradient)


@frozen
class _Radial(Geometry):
    """One radial coordinate with cylindrical (k = 2) or spherical (k = 3) symmetry:
    div u = du/dr + (k - 1) u/r, and k du/dr at the axis or centre; the volume of the shell
    between r_1 and r_2 is ``ball (r_2**k - r_1**k)``."""

    radial_axis: int | None = field(default=0, init=False)
    standard_curvature: ClassVar[bool] = True
    space_dimension: ClassVar[int]
    ball: ClassVar[float]  # volume of the unit ball in k dimensions (per unit length for k = 2)

    @property
    def curved_directions(self):
        return self.space_dimension - 1

    @property
    def dim(self):
        return 1

    def lattice_volumes(self, points, spacing, lower, upper):
        low, high = tributary_widths(points[:, 0], spacing, max(lower[0], 0.0), upper[0])
        k = self.space_dimension
        return self.ball * (high**k - low**k)

    def _curvature_divergence(self, vector, gradient, radius, on_axis):
        return (self.space_dimension - 1) * _hoop_ratio(vector[:, 0], radius, gradient[:, 0, 0], on_axis)

    def full_velocity_gradient(self, velocity_gradient, velocity, points, on_axis):
        full = np.zeros((velocity_gradient.shape[0], 3, 3))
        full[:, 0, 0] = velocity_gradient[:, 0, 0]
        hoop = _hoop_ratio(velocity[:, 0], points[:, 0], velocity_gradient[:, 0, 0], on_axis)
        full[:, 2, 2] = hoop
        if self.space_dimension == 3:
            full[:, 1, 1] = hoop
        return full

    def stress_divergence(self, stress, stress_gradient, points, on_axis):
        # (sigma_rr - sigma_tt)/r (+ (sigma_rr - sigma_pp)/r in spherical symmetry); the axis
        # value is not needed, since U_R = 0 is imposed there.
        hoop = stress[:, 0, 0] - stress[:, 2, 2]
        if self.space_dimension == 3:
            hoop = hoop + stress[:, 0, 0] - stress[:, 1, 1]
        radius = np.where(on_axis, 1.0, points[:, 0])
        return (stress_gradient[:, 0, 0, 0] + np.where(on_axis, 0.0, hoop / radius))[:, None]

    def cell_volume(self, points, width):
        radius, k = points[:, 0], self.space_dimension
        return self.ball * ((radius + 0.5 * width) ** k - np.maximum(radius - 0.5 * width, 0.0) ** k)


@frozen
class CylindricalRadial(_Radial):
    """One radial coordinate R with cylindrical symmetry; volumes per unit length.

    div u = du/dR + u/R, and 2 du/dR on the axis.
    """

    space_dimension = 2
    ball = math.pi


@frozen
class SphericalRadial(_Radial):
    """One radial coordinate r with spherical symmetry.

    div u = du/dr + 2 u/r, and 3 du/dr at the centre.
    """

    space_dimension = 3
    ball = 4.0 / 3.0 * math.pi


@frozen
class Axisymmetric(Geometry):
    """The meridional plane (R, Z) of a body of revolution, no swirl (paper section 3).

    Ring volumes ``2 pi R A`` with the tributary treatment of the axis; div U = dU_R/dR +
    U_R/R + dU_Z/dZ, with U_R/R -> dU_R/dR on the axis (paper, after eq. 3.4).
    """

    radial_axis: int | None = field(default=0, init=False)
    curved_directions = 1

    @property
    def dim(self):
        return 2

    def lattice_volumes(self, points, spacing, lower, upper):
        spacing = np.broadcast_to(np.asarray(spacing, dtype=float), (2,))
        r_low, r_high = tributary_widths(points[:, 0], spacing[0], max(lower[0], 0.0), upper[0])
        z_low, z_high = tributary_widths(points[:, 1], spacing[1], lower[1], upper[1])
        return math.pi * (r_high**2 - r_low**2) * (z_high - z_low)

    def _curvature_divergence(self, vector, gradient, radius, on_axis):
        return _hoop_ratio(vector[:, 0], radius, gradient[:, 0, 0], on_axis)

    def full_velocity_gradient(self, velocity_gradient, velocity, points, on_axis):
        full = np.zeros((velocity_gradient.shape[0], 3, 3))
        full[:, :2, :2] = velocity_gradient
        full[:, 2, 2] = _hoop_ratio(velocity[:, 0], points[:, 0], velocity_gradient[:, 0, 0], on_axis)
        return full

    def stress_divergence(self, stress, stress_gradient, points, on_axis):
        """R: d s_RR/dR + d s_RZ/dZ + (s_RR - s_tt)/R;  Z: d s_RZ/dR + d s_ZZ/dZ + s_RZ/R,
        with s_RZ/R -> d s_RZ/dR on the axis (paper after eq. 3.4); the radial component is
        not needed on the axis, where U_R = 0 is imposed."""
        radius = np.where(on_axis, 1.0, points[:, 0])
        radial = stress_gradient[:, 0, 0, 0] + stress_gradient[:, 0, 1, 1]
        radial = radial + np.where(on_axis, 0.0, (stress[:, 0, 0] - stress[:, 2, 2]) / radius)
        axial = stress_gradient[:, 1, 0, 0] + stress_gradient[:, 1, 1, 1]
        axial = axial + np.where(on_axis, stress_gradient[:, 0, 1, 0], stress[:, 0, 1] / radius)
        return np.column_stack([radial, axial])

    def cell_volume(self, points, width):
        radius = points[:, 0]
        return math.pi * ((radius + 0.5 * width) ** 2 - np.maximum(radius - 0.5 * width, 0.0) ** 2) * width

    def particle_spacing(self, points, volumes):
        """Closed forms of ``cell_volume(x, D) = V``: ``D = sqrt(V / (2 pi R))`` for a full
        annulus (R >= D/2), ``D = (4 V / pi)**(1/3)`` for a disc on the axis; the bisection of
        the base class for the cells in between."""
        radius = points[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            annulus = np.sqrt(volumes / (2.0 * math.pi * radius))
        spacing = np.where(radius >= 0.5 * annulus, annulus, (4.0 * volumes / math.pi) ** (1.0 / 3.0))
        between = ~(radius >= 0.5 * annulus) & (radius > 0.0)
        if between.any():
            spacing[between] = super().particle_spacing(points[between], volumes[between])
        return spacing
