"""Basis builders: MSPH, CSPM and SPH approximations of a field and its derivatives.

A builder turns a particle cloud (points, volumes, smoothing lengths) into `Operators`: sparse
shape functions, one row per derivative unknown, built once and applied to any number of
fields. The Taylor-corrected builders solve ``B F = T`` per particle (Batra & Zhang 2008,
eqs. 2.1-2.6):

- `MSPH` keeps Taylor terms through second order (3x3 in 1-D, 6x6 in 2-D, 10x10 in 3-D) and
  reproduces quadratic fields exactly: value, gradient and Hessian.
- `CSPM` keeps first-order terms, the full-matrix corrective SPH (the kernel-gradient
  correction of Chen, Beraun & Carney 1999 with the value and gradient solved together, not
  normalised separately): linear fields exactly, value and gradient, no Hessian.
- `SPH` is the uncorrected sum, value ``sum V_j f_j W_ij`` and gradient in difference form
  ``sum V_j (f_j - f_i) grad_i W_ij``: the cheap zeroth-order baseline.

Kernel derivatives are taken at the field point ``x_i`` and the kernel uses the field
point's smoothing length ``h_i``. The monomials are scaled by ``h`` and the kernel-derivative
rows by ``h**|alpha|`` (a scaling of eq. 2.6's rows and columns), which leaves ``F`` unchanged and keeps
the condition number of ``B`` of order 1-100 on usual clouds.

Examples
--------
>>> import numpy as np, meshfree as mf
>>> x = np.stack(np.meshgrid(np.arange(8.0), np.arange(8.0)), axis=-1).reshape(-1, 2)
>>> ops = mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()).operators(x, np.ones(64), 1.5)
>>> f = 1 + x[:, 0] * x[:, 1]
>>> bool(np.allclose(ops.hessian(f)[:, 0, 1], 1.0))
True
"""

from __future__ import annotations

import abc
from typing import ClassVar, Sequence

import numba
import numpy as np
from attrs import field, frozen, validators

from . import _basis_loops
from .kernels import Kernel
from .neighbors import NeighborList, find_neighbors

__all__ = [
    "BasisBuilder",
    "MSPH",
    "CSPM",
    "SPH",
    "Operators",
    "IllConditionedMomentMatrix",
    "NonFiniteField",
    "UnsupportedDerivative",
    "DERIVATIVES",
]

#: Derivative names, by order.
DERIVATIVES = ("value", "gradient", "hessian")


class UnsupportedDerivative(ValueError):
    """A derivative was asked of a builder or of operators that cannot give it."""


class NonFiniteField(ValueError):
    """A field handed to `Operators` holds NaN or infinity; ``particle`` is the first one."""

    def __init__(self, particle: int, values):
        self.particle = particle
        super().__init__(f"field is not finite at particle {particle}: {values}")


class IllConditionedMomentMatrix(ValueError):
    """The moment matrix B of one or more particles is singular or ill-conditioned.

    Attributes ``particles``, ``neighbor_counts`` and ``conditions`` hold, for every such
    particle, its index, its number of neighbours (itself included) and the 1-norm condition
    number of its scaled B (``inf`` when singular).
    """

    def __init__(self, basis_name, particles, neighbor_counts, conditions, max_condition, points):
        self.basis_name, self.max_condition = basis_name, max_condition
        self.particles = np.asarray(particles)
        self.neighbor_counts = np.asarray(neighbor_counts)
        self.conditions = np.asarray(conditions)
        shown = min(5, self.particles.size)
        lines = [
            f"  particle {int(p)} at {tuple(round(float(c), 6) for c in points[p])}: "
            f"{int(k)} neighbours, condition {c:.3g}"
            for p, k, c in zip(self.particles[:shown], self.neighbor_counts[:shown], self.conditions[:shown])
        ]
        if self.particles.size > shown:
            lines.append(f"  ... and {self.particles.size - shown} more")
        super().__init__(
            f"{basis_name} moment matrix is singular or ill-conditioned (condition above "
            f"max_condition={max_condition:.3g}) at {self.particles.size} particle(s):\n"
            + "\n".join(lines)
            + "\nIncrease the smoothing length, or opt into a lower-order fallback for these "
            "particles with fallback='cspm' or fallback='sph'."
        )


def _array_repr(array):
    return "None" if array is None else f"array(shape={array.shape})"


@frozen(kw_only=True)
class Operators:
    """Shape functions of one particle cloud, applied to fields with `value`, `gradient`
    and `hessian`.

    ``weights[r]`` holds, pair by pair in the order of ``neighbors``, the shape function of
    unknown ``r`` of the derivatives that were built: the value first, then the ``d`` gradient
    components, then the Hessian in the order xx, yy, (zz), xy, (yz, zx).
    """

    basis: str
    dim: int
    derivatives: tuple[str, ...]
    neighbors: NeighborList
    weights: np.ndarray = field(repr=_array_repr)
    #: 1-norm condition number of each particle's scaled moment matrix (None for SPH).
    condition: np.ndarray | None = field(default=None, repr=_array_repr)
    #: Particles whose shape functions came from the fallback builder (opt-in).
    fallback_particles: np.ndarray = field(factory=lambda: np.empty(0, dtype=np.int64), repr=_array_repr)
    fallback_basis: str | None = None
    #: Per pair: ``q = |x_j - x_i| / h_i`` and the kernel profile w(q) and dw/dq, kept so that
    #: kernel sums over the same pairs (averages, colour gradients) need no second evaluation.
    pair_q: np.ndarray | None = field(default=None, repr=_array_repr)
    pair_w: np.ndarray | None = field(default=None, repr=_array_repr)
    pair_dw: np.ndarray | None = field(default=None, repr=_array_repr)

    @property
    def particle_count(self) -> int:
        return self.neighbors.particle_count

    def _rows(self, derivative: str) -> slice:
        if derivative not in self.derivatives:
            raise UnsupportedDerivative(
                f"{derivative!r} was not built for these {self.basis} operators; built: "
                f"{', '.join(self.derivatives)}. Ask for it with derivatives=(..., {derivative!r})."
            )
        start = 0
        for name in self.derivatives:
            size = _row_count(name, self.dim)
            if name == derivative:
                return slice(start, start + size)
            start += size
        raise AssertionError("unreachable")

    def _apply(self, derivative: str, f) -> tuple[np.ndarray, bool]:
        rows = self._rows(derivative)
        fields = np.asarray(f, dtype=np.float64)
        n = self.particle_count
        if fields.ndim not in (1, 2) or fields.shape[0] != n:
            raise ValueError(f"field must have shape ({n},) or ({n}, k), got {fields.shape}")
        single = fields.ndim == 1
        columns = np.ascontiguousarray(fields.reshape(n, -1))
        bad = _basis_loops.first_non_finite_row(columns)
        if bad >= 0:
            raise NonFiniteField(bad, fields[bad].tolist())
        weights = np.ascontiguousarray(self.weights[rows])
        out = _basis_loops.apply_weights(self.neighbors.offsets, self.neighbors.indices, weights, columns)
        return out, single

    def value(self, f) -> np.ndarray:
        """Approximation of ``f`` at the particles: shape (n,) or (n, k)."""
        out, single = self._apply("value", f)
        return out[:, 0, 0] if single else out[:, 0, :]

    def gradient(self, f) -> np.ndarray:
        """Gradient of ``f``: shape (n, d) or (n, d, k)."""
        out, single = self._apply("gradient", f)
        return out[:, :, 0] if single else out

    def hessian(self, f) -> np.ndarray:
        """Hessian of ``f``, symmetric: shape (n, d, d) or (n, d, d, k)."""
        out, single = self._apply("hessian", f)
        axes = _basis_loops.second_derivative_axes(self.dim)
        full = np.empty((out.shape[0], self.dim, self.dim, out.shape[2]))
        for k, (a, b) in enumerate(axes):
            full[:, a, b] = out[:, k]
            full[:, b, a] = out[:, k]
        return full[..., 0] if single else full

    def matrix(self, derivative: str = "value", component: int = 0) -> "scipy.sparse.csr_matrix":
        """One shape-function row set as an (n, n) sparse matrix, e.g. the x-derivative:
        ``ops.matrix("gradient", 0) @ f``."""
        rows = self._rows(derivative)
        size = rows.stop - rows.start
        if not 0 <= component < size:
            raise ValueError(f"{derivative} has components 0..{size - 1}, got {component!r}")
        n = self.particle_count
        import scipy.sparse  # here: scipy is slow to import and only this export needs it

        return scipy.sparse.csr_matrix(
            (self.weights[rows.start + component], self.neighbors.indices, self.neighbors.offsets), shape=(n, n)
        )


def _row_count(derivative: str, dim: int) -> int:
    return {"value": 1, "gradient": dim, "hessian": dim * (dim + 1) // 2}[derivative]


def _first_unknown(derivative: str, dim: int) -> int:
    return {"value": 0, "gradient": 1, "hessian": 1 + dim}[derivative]


@frozen(kw_only=True)
class BasisBuilder(abc.ABC):
    """Builds `Operators` for a particle cloud. Subclasses implement ``_fill_weights``.

    1. ``highest_derivative`` (class attribute) is the highest derivative order the builder
       gives: 0 value, 1 gradient, 2 Hessian.
    2. ``operators(points, volumes, smoothing_length, derivatives=...)`` validates the input,
       finds the neighbours within ``kernel.support * h_i`` and asks ``_fill_weights`` for the
       shape functions of the requested derivatives only.
    """

    kernel: Kernel = field(validator=validators.instance_of(Kernel))
    highest_derivative: ClassVar[int]

    @property
    def name(self) -> str:
        return type(self).__name__

    def operators(
        self,
        points,
        volumes,
        smoothing_length,
        *,
        derivatives: Sequence[str] | None = None,
        neighbors: NeighborList | None = None,
        support_only: int = 0,
        targets: np.ndarray | None = None,
    ) -> Operators:
        """Shape functions of the cloud for the requested derivatives.

        Parameters
        ----------
        points : (n, d) array, d in 1..3
        volumes : (n,) array of positive particle volumes ``V_j = m_j / rho_j`` (ring volumes
            for an axisymmetric body)
        smoothing_length : positive scalar or (n,) array ``h_i``
        derivatives : names among ``"value", "gradient", "hessian"``; default every one the
            builder gives. Only these are computed and stored.
        neighbors : a precomputed `NeighborList` with radius ``kernel.support * h_i``.
        support_only : the last ``support_only`` points are neighbours only (mirror or ghost
            particles): no shape functions are built at them and their rows stay zero.
        targets : the points at which shape functions are built (default every point but the
            last ``support_only``); the rows of the others stay zero.
        """
        points, volumes, h = _validated_cloud(points, volumes, smoothing_length)
        dim = points.shape[1]
        wanted = self._validated_derivatives(derivatives)
        if neighbors is None:
            neighbors = find_neighbors(points, self.kernel.support * h)
        elif neighbors.particle_count != points.shape[0]:
            raise ValueError(
                f"neighbors covers {neighbors.particle_count} particles, the cloud has {points.shape[0]}"
            )
        q = _basis_loops.pair_distances(points, h, neighbors.offsets, neighbors.indices)
        w, dw, d2w = self.kernel.profiles(q)
        # w'(q)/q tends to w''(0) at q = 0 for a kernel with a smooth peak (w'(0) = 0).
        with np.errstate(divide="ignore", invalid="ignore"):
            dw_over_q = np.where(q > 0.0, dw / q, d2w)
        rows = np.concatenate(
            [np.arange(_row_count(name, dim)) + _first_unknown(name, dim) for name in wanted]
        ).astype(np.int64)
        partial = bool(support_only) or targets is not None
        weights = np.zeros((rows.size, neighbors.pair_count)) if partial else np.empty((rows.size, neighbors.pair_count))
        if not 0 <= support_only < points.shape[0]:
            raise ValueError(f"support_only must be in [0, {points.shape[0]}), got {support_only!r}")
        if targets is None:
            targets = np.arange(points.shape[0] - support_only, dtype=np.int64)
        else:
            targets = np.ascontiguousarray(targets, dtype=np.int64)
        cloud = _Cloud(points, volumes, h, neighbors, w, dw_over_q, d2w, rows, targets)
        extra = self._fill_weights(cloud, weights)
        return Operators(
            basis=self.name, dim=dim, derivatives=wanted, neighbors=neighbors, weights=weights,
            pair_q=q, pair_w=w, pair_dw=dw, **extra,
        )

    def _validated_derivatives(self, derivatives) -> tuple[str, ...]:
        if derivatives is None:
            return DERIVATIVES[: self.highest_derivative + 1]
        if isinstance(derivatives, str):
            derivatives = (derivatives,)
        wanted = tuple(derivatives)
        for name in wanted:
            if name not in DERIVATIVES:
                raise ValueError(f"unknown derivative {name!r}; expected some of {DERIVATIVES}")
            if DERIVATIVES.index(name) > self.highest_derivative:
                given = ", ".join(DERIVATIVES[: self.highest_derivative + 1])
                raise UnsupportedDerivative(
                    f"{self.name} gives derivatives up to order {self.highest_derivative} ({given}); "
                    f"it has no {name}. MSPH gives second derivatives."
                )
        if not wanted or len(set(wanted)) != len(wanted):
            raise ValueError(f"derivatives must be distinct names among {DERIVATIVES}, got {derivatives!r}")
        # Stored in order of derivative order, whatever order they were asked in.
        return tuple(name for name in DERIVATIVES if name in wanted)

    @abc.abstractmethod
    def _fill_weights(self, cloud: "_Cloud", weights: np.ndarray) -> dict:
        """Write the shape functions into ``weights``; return extra `Operators` fields."""


@frozen
class _Cloud:
    """Validated cloud and per-pair kernel profiles, handed to ``_fill_weights``."""

    points: np.ndarray
    volumes: np.ndarray
    smoothing_length: np.ndarray
    neighbors: NeighborList
    w: np.ndarray
    dw_over_q: np.ndarray
    d2w: np.ndarray
    rows: np.ndarray
    targets: np.ndarray  # particles at which shape functions are built


@frozen(kw_only=True)
class SPH(BasisBuilder):
    """Classical SPH (Gingold & Monaghan 1977; Monaghan 1992): value and gradient, no
    correction, gradient in difference form."""

    highest_derivative = 1

    def _fill_weights(self, cloud, weights):
        _sph_fill(self.kernel, cloud, cloud.targets, weights)
        return {}


def _sph_fill(kernel, cloud, particles, weights):
    sigma = kernel.normalisation(cloud.points.shape[1])
    _basis_loops.sph_weights(
        cloud.points, cloud.volumes, cloud.smoothing_length, cloud.neighbors.offsets, cloud.neighbors.indices,
        cloud.w, cloud.dw_over_q, sigma, cloud.rows, particles, weights,
    )


def _check_max_condition(instance, attribute, value):
    if not (np.isfinite(value) and value > 1.0):
        raise ValueError(f"max_condition must be a finite number above 1, got {value!r}")


@frozen(kw_only=True)
class _TaylorCorrected(BasisBuilder):
    """Shared machinery of MSPH and CSPM: the per-particle system B F = T of order
    ``highest_derivative``, its condition check and the opt-in fallback."""

    #: Largest accepted 1-norm condition number of a particle's scaled B.
    max_condition: float = field(default=1e6, converter=float, validator=_check_max_condition)
    #: None (raise on a bad particle), or a lower-order builder name used for bad particles.
    fallback: str | None = field(default=None)
    allowed_fallbacks: ClassVar[tuple[str, ...]]

    @fallback.validator
    def _check_fallback(self, attribute, value):
        if value is not None and value not in self.allowed_fallbacks:
            raise ValueError(
                f"{type(self).__name__} fallback must be None or one of {self.allowed_fallbacks}, got {value!r}"
            )

    def _fill_weights(self, cloud, weights):
        n = cloud.points.shape[0]
        condition = np.full(n, np.nan)
        self._corrected_fill(cloud, self.highest_derivative, cloud.targets, weights, condition)
        bad = cloud.targets[~(condition[cloud.targets] <= self.max_condition)]
        if bad.size == 0:
            return {"condition": condition}
        if self.fallback is None:
            raise IllConditionedMomentMatrix(
                self.name, bad, cloud.neighbors.counts[bad], condition[bad], self.max_condition, cloud.points
            )
        if self.fallback == "cspm":
            retry = np.empty(n)
            self._corrected_fill(cloud, 1, bad, weights, retry)
            still_bad = bad[~(retry[bad] <= self.max_condition)]
            if still_bad.size:
                raise IllConditionedMomentMatrix(
                    "CSPM (fallback)", still_bad, cloud.neighbors.counts[still_bad], retry[still_bad],
                    self.max_condition, cloud.points,
                )
        else:
            _sph_fill(self.kernel, cloud, bad, weights)
        return {"condition": condition, "fallback_particles": bad, "fallback_basis": self.fallback.upper()}

    @staticmethod
    def _corrected_fill(cloud, order, particles, weights, condition):
        _basis_loops.corrected_weights(
            cloud.points, cloud.volumes, cloud.smoothing_length, cloud.neighbors.offsets, cloud.neighbors.indices,
            cloud.w, cloud.dw_over_q, cloud.d2w, order, cloud.rows, particles, numba.get_num_threads(),
            weights, condition,
        )


@frozen(kw_only=True)
class MSPH(_TaylorCorrected):
    """Modified SPH, second order (Zhang & Batra 2004; Batra & Zhang 2008, eqs. 2.1-2.6).

    Exact for quadratic fields on any cloud where B is invertible, near free surfaces too.
    ``fallback="cspm"`` or ``"sph"`` replaces the shape functions of particles whose B is
    singular or has a condition number above ``max_condition`` by those of the lower-order
    builder; their Hessian rows are then zero (and for ``"sph"`` their value is the plain SPH
    sum). They are listed in ``Operators.fallback_particles``.
    """

    highest_derivative = 2
    allowed_fallbacks = ("cspm", "sph")


@frozen(kw_only=True)
class CSPM(_TaylorCorrected):
    """Corrective SPH, first order, full-matrix form (Chen, Beraun & Carney 1999; Batra &
    Zhang 2008, section 1). Exact for linear fields (value and gradient)."""

    highest_derivative = 1
    allowed_fallbacks = ("sph",)


def _validated_cloud(points, volumes, smoothing_length):
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (1, 2, 3) or points.shape[0] == 0:
        hint = " (for a 1-D cloud pass points[:, None])" if points.ndim == 1 else ""
        raise ValueError(f"points must have shape (n, d) with n >= 1 and d in 1..3, got {points.shape}{hint}")
    n = points.shape[0]
    if not np.all(np.isfinite(points)):
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
        raise ValueError(f"points must be finite; particle {bad} is at {points[bad].tolist()}")
    volumes = np.ascontiguousarray(volumes, dtype=np.float64)
    if volumes.shape != (n,):
        raise ValueError(f"volumes must have shape ({n},), got {volumes.shape}")
    bad_volume = np.flatnonzero(~(np.isfinite(volumes) & (volumes > 0.0)))
    if bad_volume.size:
        p = int(bad_volume[0])
        raise ValueError(f"volumes must be positive and finite; particle {p} has volume {float(volumes[p])}")
    h = np.asarray(smoothing_length, dtype=np.float64)
    if h.ndim == 0:
        h = np.full(n, float(h))
    elif h.shape != (n,):
        raise ValueError(f"smoothing_length must be a scalar or have shape ({n},), got {h.shape}")
    bad_h = np.flatnonzero(~(np.isfinite(h) & (h > 0.0)))
    if bad_h.size:
        p = int(bad_h[0])
        raise ValueError(f"smoothing_length must be positive and finite; particle {p} has {float(h[p])}")
    return points, volumes, np.ascontiguousarray(h)
