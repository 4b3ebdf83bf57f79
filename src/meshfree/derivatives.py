"""Derivatives of particle fields, as the physics components ask for them.

`Derivatives` wraps the basis `Operators` of one step. It knows whether a field is a scalar
or a vector, which matters when the cloud is extended by mirror particles across a symmetry
axis (`mirrored_cloud`): a mirror carries its source's scalars unchanged and its source's
vectors with the radial component reversed (``U_R`` is odd in R, everything else even).
Components never see the mirror particles; they get arrays over the real particles only.

`MappedDerivatives` gives the same interface in the total-Lagrangian formulation: a
`Derivatives` built once on the reference positions X, and the current gradients by the
chain rule ``grad_x f = grad_X f . F^-1``.
"""

from __future__ import annotations

import numba
import numpy as np
from attrs import frozen

from . import _basis_loops
from .basis import BasisBuilder, Operators

__all__ = ["MirroredCloud", "mirrored_cloud", "Derivatives", "MappedDerivatives"]


@frozen(kw_only=True)
class MirroredCloud:
    """Real particles followed by mirror images across ``R = 0`` of those within ``reach``."""

    points: np.ndarray
    volumes: np.ndarray
    smoothing_length: np.ndarray
    real_count: int
    sources: np.ndarray  # real particle of each mirror particle
    radial_axis: int | None

    def scalars(self, values: np.ndarray) -> np.ndarray:
        return np.concatenate([values, values[self.sources]]) if self.sources.size else values

    def tensors(self, values: np.ndarray) -> np.ndarray:
        """Mirror images of (n, k, k) tensors: components with one radial index change sign."""
        if not self.sources.size:
            return values
        images = values[self.sources].copy()
        images[:, self.radial_axis, :] *= -1.0
        images[:, :, self.radial_axis] *= -1.0
        return np.concatenate([values, images])

    def vectors(self, values: np.ndarray) -> np.ndarray:
        if not self.sources.size:
            return values
        images = values[self.sources].copy()
        images[:, self.radial_axis] *= -1.0
        return np.concatenate([values, images])


def mirrored_cloud(points, volumes, smoothing_length, *, radial_axis, reach, on_axis) -> MirroredCloud:
    """Mirror the particles with ``0 < R < reach_i`` to ``-R`` (none if ``radial_axis`` is None).
    Particles on the axis are their own images and are not duplicated."""
    if radial_axis is None:
        sources = np.empty(0, dtype=np.int64)
    else:
        sources = np.flatnonzero((points[:, radial_axis] < reach) & ~on_axis)
    images = points[sources].copy()
    if sources.size:
        images[:, radial_axis] *= -1.0
    return MirroredCloud(
        points=np.concatenate([points, images]),
        volumes=np.concatenate([volumes, volumes[sources]]),
        smoothing_length=np.concatenate([smoothing_length, smoothing_length[sources]]),
        real_count=points.shape[0],
        sources=sources,
        radial_axis=radial_axis,
    )


class Derivatives:
    """Gradients and kernel averages of real-particle fields for one step."""

    def __init__(self, builder: BasisBuilder, cloud: MirroredCloud, geometry=None, neighbors=None):
        self.builder = builder
        self.cloud = cloud
        self.geometry = geometry
        self.operators: Operators = builder.operators(
            cloud.points, cloud.volumes, cloud.smoothing_length, derivatives=("gradient",),
            support_only=cloud.sources.size, neighbors=neighbors,
        )
        self._shepard: np.ndarray | None = None

    def _real(self, values):
        return values[: self.cloud.real_count]

    def gradient(self, scalars: np.ndarray) -> np.ndarray:
        """Gradient of one scalar field (n,) -> (n, d), or of k stacked scalars (n, k) -> (n, d, k)."""
        return self._real(self.operators.gradient(self.cloud.scalars(scalars)))

    def vector_gradient(self, vectors: np.ndarray) -> np.ndarray:
        """L[i, a, b] = d v_a / d x_b of a vector field (n, d)."""
        gradient = self.operators.gradient(self.cloud.vectors(vectors))  # (N, b, a)
        return np.swapaxes(self._real(gradient), 1, 2)

    def tensor_gradient(self, tensors: np.ndarray) -> np.ndarray:
        """G[i, a, b, c] = d T_ab / d x_c of the in-plane (d x d) block of (n, 3, 3) tensors."""
        dim = self.operators.dim
        block = np.ascontiguousarray(tensors[:, :dim, :dim])
        extended = self.cloud.tensors(block)
        gradient = self._real(self.operators.gradient(extended.reshape(extended.shape[0], dim * dim)))  # (n, c, ab)
        return np.moveaxis(gradient.reshape(-1, dim, dim, dim), 1, 3)

    def shepard_average(self, values: np.ndarray, *, vector: bool = False) -> np.ndarray:
        """sum_j f_j W_ij V_j / sum_j W_ij V_j (the average of eq. 3.23), over (n,) or (n, k),
        from the kernel values the basis builder kept for these pairs."""
        if self._shepard is None:
            operators = self.operators
            self._shepard = np.ascontiguousarray(
                (self.cloud.volumes[operators.neighbors.indices] * operators.pair_w)[None, :]
            )
        extended = self.cloud.vectors(values) if vector else self.cloud.scalars(values)
        n_all = extended.shape[0]
        stacked = np.column_stack([extended.reshape(n_all, -1), np.ones(n_all)])
        neighbors = self.operators.neighbors
        sums = self._real(_basis_loops.apply_weights(neighbors.offsets, neighbors.indices, self._shepard, stacked)[:, 0, :])
        return (sums[:, :-1] / sums[:, -1:]).reshape(values.shape)


class MappedDerivatives:
    """Gradients with respect to the current positions from a basis built on the reference
    positions (the total-Lagrangian formulation, `meshfree.balance`).

    ``reference`` is the `Derivatives` of the reference cloud and ``positions`` the current
    positions of its real particles. The deformation gradient ``F[i, a, A] = dx_a/dX_A``
    comes from the same shape functions (positions are vectors: the mirror images of a
    particle at R sit at -R). Kernel averages (`shepard_average`) are taken with the
    reference weights, over the fixed neighbours.
    """

    def __init__(self, reference: Derivatives, positions: np.ndarray):
        self.reference = reference
        self.builder = reference.builder
        self.cloud = reference.cloud
        self.operators = reference.operators
        self.geometry = reference.geometry
        self.deformation_gradient = reference.vector_gradient(positions)
        #: det F over the computational coordinates, and F^-1 (the identity where det F <= 0).
        self.determinant = np.empty(positions.shape[0])
        self._inverse = np.empty_like(self.deformation_gradient)
        _determinant_and_inverse(self.deformation_gradient, self.determinant, self._inverse)
        #: Particles whose neighbourhood has folded (det F <= 0): the mapping is lost there.
        self.folded = np.flatnonzero(~(self.determinant > 0.0))

    def gradient(self, scalars: np.ndarray) -> np.ndarray:
        grad = self.reference.gradient(scalars)  # (n, A) or (n, A, k)
        if grad.ndim == 2:
            return _map_last_axis(grad[:, None, :], self._inverse)[:, 0, :]
        return np.swapaxes(_map_last_axis(np.ascontiguousarray(np.swapaxes(grad, 1, 2)), self._inverse), 1, 2)

    def vector_gradient(self, vectors: np.ndarray) -> np.ndarray:
        return _map_last_axis(self.reference.vector_gradient(vectors), self._inverse)

    def tensor_gradient(self, tensors: np.ndarray) -> np.ndarray:
        reference = self.reference.tensor_gradient(tensors)
        n, a, b, c = reference.shape
        return _map_last_axis(reference.reshape(n, a * b, c), self._inverse).reshape(n, a, b, c)

    def shepard_average(self, values: np.ndarray, *, vector: bool = False) -> np.ndarray:
        return self.reference.shepard_average(values, vector=vector)


@numba.njit(cache=True, parallel=True)
def _determinant_and_inverse(F, determinant, inverse):
    """det F and F^-1 of (n, d, d) matrices, d = 1, 2 or 3 (cofactors); the identity is
    used as the inverse where det F <= 0."""
    n, d = F.shape[0], F.shape[1]
    for i in numba.prange(n):
        if d == 1:
            det = F[i, 0, 0]
        elif d == 2:
            det = F[i, 0, 0] * F[i, 1, 1] - F[i, 0, 1] * F[i, 1, 0]
        else:
            det = (F[i, 0, 0] * (F[i, 1, 1] * F[i, 2, 2] - F[i, 1, 2] * F[i, 2, 1])
                   - F[i, 0, 1] * (F[i, 1, 0] * F[i, 2, 2] - F[i, 1, 2] * F[i, 2, 0])
                   + F[i, 0, 2] * (F[i, 1, 0] * F[i, 2, 1] - F[i, 1, 1] * F[i, 2, 0]))
        determinant[i] = det
        if not det > 0.0:
            for a in range(d):
                for b in range(d):
                    inverse[i, a, b] = 1.0 if a == b else 0.0
            continue
        if d == 1:
            inverse[i, 0, 0] = 1.0 / det
        elif d == 2:
            inverse[i, 0, 0] = F[i, 1, 1] / det
            inverse[i, 0, 1] = -F[i, 0, 1] / det
            inverse[i, 1, 0] = -F[i, 1, 0] / det
            inverse[i, 1, 1] = F[i, 0, 0] / det
        else:
            for a in range(3):
                for b in range(3):
                    # (F^-1)_ab = cofactor_ba / det
                    r0, r1 = (b + 1) % 3, (b + 2) % 3
                    c0, c1 = (a + 1) % 3, (a + 2) % 3
                    inverse[i, a, b] = (F[i, r0, c0] * F[i, r1, c1] - F[i, r0, c1] * F[i, r1, c0]) / det


@numba.njit(cache=True, parallel=True)
def _map_last_axis(values, inverse):
    """out[n, r, b] = sum_A values[n, r, A] inverse[n, A, b]: reference-coordinate derivatives
    to current ones by the chain rule."""
    n, rows, d = values.shape
    out = np.empty((n, rows, d))
    for i in numba.prange(n):
        for r in range(rows):
            for b in range(d):
                total = 0.0
                for A in range(d):
                    total += values[i, r, A] * inverse[i, A, b]
                out[i, r, b] = total
    return out
