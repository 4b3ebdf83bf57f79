"""Verification of the basis functions: test clouds, a smooth field with known derivatives,
and observed convergence orders under refinement.

The orders are measured, not assumed: the maximum error over every particle (free surfaces
included) is computed on jittered lattices of spacing ``1/n`` and the observed order is the
least-squares slope of ``log(error)`` against ``log(n)``.

Examples
--------
>>> import meshfree as mf
>>> study = mf.verification.convergence_study(
...     mf.basis.CSPM(kernel=mf.kernels.RevisedGaussian()), dim=1, resolutions=(20, 40, 80))
>>> 1.5 < study.observed_order["value"] < 2.5
True
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from attrs import frozen

from .basis import DERIVATIVES, BasisBuilder

__all__ = ["SmoothField", "jittered_lattice", "rod_lattice", "convergence_study", "ConvergenceStudy"]


@frozen(kw_only=True)
class SmoothField:
    """``f(x) = sin(k . x) exp(c . x)`` with its exact gradient and Hessian.

    grad f = e (cos(k.x) k + sin(k.x) c),
    hess f = e (-sin(k.x) k k^T + cos(k.x) (k c^T + c k^T) + sin(k.x) c c^T), e = exp(c.x).
    """

    wave: tuple[float, ...] = (2.0, 1.0, 0.5)
    growth: tuple[float, ...] = (0.0, 0.5, -0.3)

    def _vectors(self, dim):
        return np.asarray(self.wave[:dim], dtype=float), np.asarray(self.growth[:dim], dtype=float)

    def value(self, x):
        k, c = self._vectors(x.shape[1])
        return np.sin(x @ k) * np.exp(x @ c)

    def gradient(self, x):
        k, c = self._vectors(x.shape[1])
        s, co, e = np.sin(x @ k), np.cos(x @ k), np.exp(x @ c)
        return e[:, None] * (co[:, None] * k + s[:, None] * c)

    def hessian(self, x):
        k, c = self._vectors(x.shape[1])
        s, co, e = np.sin(x @ k), np.cos(x @ k), np.exp(x @ c)
        kk, cc, kc = np.outer(k, k), np.outer(c, c), np.outer(k, c) + np.outer(c, k)
        return e[:, None, None] * (-s[:, None, None] * kk + co[:, None, None] * kc + s[:, None, None] * cc)

    def exact(self, derivative, x):
        return {"value": self.value, "gradient": self.gradient, "hessian": self.hessian}[derivative](x)


def jittered_lattice(n: int, dim: int, *, jitter: float = 0.2, seed: int = 0):
    """``(n + 1)**dim`` points of the unit cube on a lattice of spacing ``1/n``, each moved by a
    uniform random offset of at most ``jitter`` spacings per axis; volumes ``(1/n)**dim``."""
    spacing = 1.0 / n
    axes = [np.arange(n + 1) * spacing] * dim
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    rng = np.random.default_rng(seed)
    points = points + rng.uniform(-jitter, jitter, points.shape) * spacing
    return points, np.full(points.shape[0], spacing**dim), spacing


def rod_lattice(radial_particles: int = 20, axial_particles: int = 191, spacing: float = 0.19987e-3):
    """The paper's uniform (R, Z) lattice of the Taylor rod: particles on the axis and on every
    surface (Batra & Zhang 2008, section 4.2), with planar cell areas as volumes."""
    radius = np.arange(radial_particles) * spacing
    height = np.arange(axial_particles) * spacing
    points = np.stack(np.meshgrid(radius, height, indexing="ij"), axis=-1).reshape(-1, 2)
    return points, np.full(points.shape[0], spacing**2), spacing


@frozen(kw_only=True)
class ConvergenceStudy:
    """Maximum errors per resolution and the observed order of each derivative."""

    basis: str
    dim: int
    resolutions: tuple[int, ...]
    errors: dict[str, tuple[float, ...]]
    observed_order: dict[str, float]

    def table(self) -> str:
        names = list(self.errors)
        lines = [f"{self.basis} in {self.dim}-D, maximum error over all particles", "  n    " + "".join(f"{k:>13}" for k in names)]
        for r, n in enumerate(self.resolutions):
            lines.append(f"  {n:<5}" + "".join(f"{self.errors[k][r]:13.3e}" for k in names))
        lines.append("  order" + "".join(f"{self.observed_order[k]:13.2f}" for k in names))
        return "\n".join(lines)


def convergence_study(
    builder: BasisBuilder,
    *,
    dim: int = 2,
    resolutions: Sequence[int] = (10, 20, 40, 80),
    smoothing_ratio: float = 1.5,
    field: SmoothField = SmoothField(),
    seed: int = 0,
) -> ConvergenceStudy:
    """Observed convergence orders of ``builder`` for every derivative it gives."""
    if len(resolutions) < 2:
        raise ValueError(f"need at least two resolutions, got {resolutions!r}")
    derivatives = DERIVATIVES[: builder.highest_derivative + 1]
    errors: dict[str, list[float]] = {name: [] for name in derivatives}
    for n in resolutions:
        points, volumes, spacing = jittered_lattice(n, dim, seed=seed + n)
        ops = builder.operators(points, volumes, smoothing_ratio * spacing)
        f = field.value(points)
        for name in derivatives:
            approximation = getattr(ops, name)(f)
            errors[name].append(float(np.abs(approximation - field.exact(name, points)).max()))
    log_n = np.log(np.asarray(resolutions, dtype=float))
    orders = {name: float(-np.polyfit(log_n, np.log(errors[name]), 1)[0]) for name in derivatives}
    return ConvergenceStudy(
        basis=builder.name,
        dim=dim,
        resolutions=tuple(resolutions),
        errors={k: tuple(v) for k, v in errors.items()},
        observed_order=orders,
    )
