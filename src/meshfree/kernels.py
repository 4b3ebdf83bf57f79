"""Smoothing kernels W(r, h) = sigma_d / h**d * shape(r / h).

A kernel is written once, as three plain scalar functions of ``q = r / h``: ``shape``,
``shape_dq`` and ``shape_dq2``. They are compiled with numba into one loop the first time a
kernel of that class is used (`meshfree.specialise`, cached on disk), so a kernel written by
a user or a plugin runs through the same compiled path as a built-in one. The normalisation ``sigma_d`` belongs to the dimension in
which the kernel is used, not to the kernel object: ``normalisation(dim)`` gives it, from a
closed form where the class states one and from quadrature otherwise.

Examples
--------
>>> import meshfree as mf
>>> kernel = mf.kernels.CubicSpline()
>>> round(float(kernel.value(0.0, smoothing_length=1.0, dim=3)), 6)  # 1 / pi
0.31831
"""

from __future__ import annotations

import abc
import functools
import math
from typing import ClassVar

import numpy as np
from attrs import frozen

__all__ = [
    "Kernel",
    "RevisedGaussian",
    "CubicSpline",
    "QuinticSpline",
    "WendlandC2",
    "WendlandC4",
    "SUPPORTED_DIMENSIONS",
]

SUPPORTED_DIMENSIONS = (1, 2, 3)

# Surface measure of the unit sphere in d dimensions: 2, 2 pi, 4 pi.
_UNIT_SPHERE_MEASURE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


@frozen
class Kernel(abc.ABC):
    """Radial kernel with compact support ``support * h``.

    Subclasses set the class attribute ``support`` and implement three static scalar
    functions of ``q = r / h`` written in plain arithmetic (``math`` functions allowed), so
    that numba can compile them:

    1. ``shape(q)``: the profile ``w(q)``, zero for ``q >= support``;
    2. ``shape_dq(q)``: ``dw/dq``, which must vanish at ``q = 0`` (a smooth peak);
    3. ``shape_dq2(q)``: ``d2w/dq2``.

    A subclass may set ``closed_form_normalisation = {dim: sigma_d}``; for any dimension it
    leaves out, ``sigma_d`` is found by quadrature of ``w`` over the support. ``dimensions``
    lists where the kernel may be used (default 1, 2 and 3).
    """

    support: ClassVar[float]
    closed_form_normalisation: ClassVar[dict[int, float]] = {}
    #: Dimensions in which the kernel is valid (positive definite); a subclass may narrow it.
    dimensions: ClassVar[tuple[int, ...]] = SUPPORTED_DIMENSIONS

    @staticmethod
    @abc.abstractmethod
    def shape(q: float) -> float:
        """Kernel profile w(q)."""

    @staticmethod
    @abc.abstractmethod
    def shape_dq(q: float) -> float:
        """First derivative dw/dq."""

    @staticmethod
    @abc.abstractmethod
    def shape_dq2(q: float) -> float:
        """Second derivative d2w/dq2."""

    @property
    def name(self) -> str:
        return type(self).__name__

    def normalisation(self, dim: int) -> float:
        """sigma_d such that the integral of W over d-dimensional space is one."""
        dim = _check_dim(dim)
        if dim not in self.dimensions:
            raise ValueError(f"{self.name} is valid in dimensions {self.dimensions}, not in {dim}-D")
        return _normalisation(type(self), dim)

    def profiles(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Compiled ``(w, dw/dq, d2w/dq2)`` at every entry of ``q`` (no normalisation)."""
        q = np.asarray(q, dtype=np.float64)
        flat = np.ascontiguousarray(q.reshape(-1))
        w, dw, d2w = np.empty_like(flat), np.empty_like(flat), np.empty_like(flat)
        _compiled_profiles(type(self))(flat, w, dw, d2w)
        return w.reshape(q.shape), dw.reshape(q.shape), d2w.reshape(q.shape)

    def value(self, r, smoothing_length, dim: int) -> np.ndarray:
        """W(r, h) in ``dim`` dimensions [1/length**dim]."""
        h = _positive(smoothing_length, "smoothing_length")
        w, _, _ = self.profiles(np.asarray(r, dtype=np.float64) / h)
        return self.normalisation(dim) / h**dim * w

    def radial_derivative(self, r, smoothing_length, dim: int) -> np.ndarray:
        """dW/dr in ``dim`` dimensions."""
        h = _positive(smoothing_length, "smoothing_length")
        _, dw, _ = self.profiles(np.asarray(r, dtype=np.float64) / h)
        return self.normalisation(dim) / h ** (dim + 1) * dw

    def radial_second_derivative(self, r, smoothing_length, dim: int) -> np.ndarray:
        """d2W/dr2 in ``dim`` dimensions."""
        h = _positive(smoothing_length, "smoothing_length")
        _, _, d2w = self.profiles(np.asarray(r, dtype=np.float64) / h)
        return self.normalisation(dim) / h ** (dim + 2) * d2w


def _check_dim(dim) -> int:
    if dim not in SUPPORTED_DIMENSIONS:
        raise ValueError(f"dim must be one of {SUPPORTED_DIMENSIONS}, got {dim!r}")
    return int(dim)


def _positive(value, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(array) & (array > 0.0)):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return array


def _compiled_profiles(kernel_class: type[Kernel]):
    """The three scalar hooks of a kernel class compiled into one parallel loop
    (`meshfree.specialise`: once per class, cached on disk where the class can be imported
    again)."""
    from .specialise import specialised

    hooks = (("shape", kernel_class.shape), ("shape_dq", kernel_class.shape_dq), ("shape_dq2", kernel_class.shape_dq2))
    return specialised("meshfree._kernel_loops", hooks).profiles


@functools.cache
def _normalisation(kernel_class: type[Kernel], dim: int) -> float:
    closed = kernel_class.closed_form_normalisation.get(dim)
    if closed is not None:
        return float(closed)
    # 1 / (|S^{d-1}| * integral_0^support w(q) q^(d-1) dq)
    from scipy import integrate  # here: scipy is slow to import and only this quadrature needs it

    moment, _ = integrate.quad(
        lambda q: kernel_class.shape(q) * q ** (dim - 1),
        0.0,
        kernel_class.support,
        epsabs=0.0,
        epsrel=1e-12,
        limit=200,
    )
    return 1.0 / (_UNIT_SPHERE_MEASURE[dim] * moment)


_EXP_MINUS_4 = math.exp(-4.0)


@frozen
class RevisedGaussian(Kernel):
    """Revised Gauss function with support 2h (Batra & Zhang 2008, eq. 2.8).

    ``w(q) = exp(-q**2) - exp(-4)`` for ``q < 2``. The constant shift makes the kernel
    continuous at the edge of its support; its slope there is not zero.
    Normalisations: the integral of ``w`` over the line, plane or space, in closed form
    (2-D: ``1 / (pi (1 - 5 exp(-4)))`` = 1.10081 / pi, the paper's constant).
    """

    support = 2.0
    closed_form_normalisation = {
        1: 1.0 / (math.sqrt(math.pi) * math.erf(2.0) - 4.0 * _EXP_MINUS_4),
        2: 1.0 / (math.pi * (1.0 - 5.0 * _EXP_MINUS_4)),
        3: 1.0 / (math.pi**1.5 * math.erf(2.0) - 44.0 * math.pi / 3.0 * _EXP_MINUS_4),
    }

    @staticmethod
    def shape(q):
        if q >= 2.0:
            return 0.0
        return math.exp(-q * q) - _EXP_MINUS_4

    @staticmethod
    def shape_dq(q):
        if q >= 2.0:
            return 0.0
        return -2.0 * q * math.exp(-q * q)

    @staticmethod
    def shape_dq2(q):
        if q >= 2.0:
            return 0.0
        return (4.0 * q * q - 2.0) * math.exp(-q * q)


@frozen
class CubicSpline(Kernel):
    """Cubic B-spline M4, support 2h (Monaghan & Lattanzio 1985).

    ``w = 1 - 3/2 q**2 + 3/4 q**3`` (q < 1), ``1/4 (2 - q)**3`` (1 <= q < 2);
    sigma = 2/3, 10/(7 pi), 1/pi in 1, 2, 3 dimensions.
    """

    support = 2.0
    closed_form_normalisation = {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}

    @staticmethod
    def shape(q):
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q
        if q < 2.0:
            return 0.25 * (2.0 - q) ** 3
        return 0.0

    @staticmethod
    def shape_dq(q):
        if q < 1.0:
            return -3.0 * q + 2.25 * q * q
        if q < 2.0:
            return -0.75 * (2.0 - q) ** 2
        return 0.0

    @staticmethod
    def shape_dq2(q):
        if q < 1.0:
            return -3.0 + 4.5 * q
        if q < 2.0:
            return 1.5 * (2.0 - q)
        return 0.0


@frozen
class QuinticSpline(Kernel):
    """Quintic B-spline M6, support 3h (Morris, Fox & Zhu 1997).

    ``w = (3-q)_+^5 - 6 (2-q)_+^5 + 15 (1-q)_+^5``;
    sigma = 1/120, 7/(478 pi), 1/(120 pi) in 1, 2, 3 dimensions.
    """

    support = 3.0
    closed_form_normalisation = {
        1: 1.0 / 120.0,
        2: 7.0 / (478.0 * math.pi),
        3: 1.0 / (120.0 * math.pi),
    }

    @staticmethod
    def shape(q):
        value = 0.0
        if q < 3.0:
            value += (3.0 - q) ** 5
        if q < 2.0:
            value -= 6.0 * (2.0 - q) ** 5
        if q < 1.0:
            value += 15.0 * (1.0 - q) ** 5
        return value

    @staticmethod
    def shape_dq(q):
        value = 0.0
        if q < 3.0:
            value -= 5.0 * (3.0 - q) ** 4
        if q < 2.0:
            value += 30.0 * (2.0 - q) ** 4
        if q < 1.0:
            value -= 75.0 * (1.0 - q) ** 4
        return value

    @staticmethod
    def shape_dq2(q):
        value = 0.0
        if q < 3.0:
            value += 20.0 * (3.0 - q) ** 3
        if q < 2.0:
            value -= 120.0 * (2.0 - q) ** 3
        if q < 1.0:
            value += 300.0 * (1.0 - q) ** 3
        return value


@frozen
class WendlandC2(Kernel):
    """Wendland C2, support 2h (Wendland 1995; Dehnen & Aly 2012, table 1).

    ``w = (1 - q/2)**4 (2 q + 1)``, the function positive definite up to three dimensions,
    used in every dimension (in 1-D this replaces the lower-degree 1-D Wendland function and
    keeps one profile per kernel; the normalisation alone depends on the dimension).
    sigma = 7/(4 pi), 21/(16 pi) in 2 and 3 dimensions; 3/4 in 1-D (closed form of the
    integral of this profile).
    """

    support = 2.0
    closed_form_normalisation = {1: 3.0 / 4.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}

    @staticmethod
    def shape(q):
        if q >= 2.0:
            return 0.0
        return (1.0 - 0.5 * q) ** 4 * (2.0 * q + 1.0)

    @staticmethod
    def shape_dq(q):
        if q >= 2.0:
            return 0.0
        return -5.0 * q * (1.0 - 0.5 * q) ** 3

    @staticmethod
    def shape_dq2(q):
        if q >= 2.0:
            return 0.0
        return (1.0 - 0.5 * q) ** 2 * (10.0 * q - 5.0)


@frozen
class WendlandC4(Kernel):
    """Wendland C4, support 2h (Wendland 1995; Dehnen & Aly 2012, table 1).

    ``w = (1 - q/2)**6 (35/12 q**2 + 3 q + 1)``, used in every dimension (see
    `WendlandC2`). sigma = 9/(4 pi), 495/(256 pi) in 2 and 3 dimensions; 27/32 in 1-D
    (closed form of the integral of this profile).
    """

    support = 2.0
    closed_form_normalisation = {1: 27.0 / 32.0, 2: 9.0 / (4.0 * math.pi), 3: 495.0 / (256.0 * math.pi)}

    @staticmethod
    def shape(q):
        if q >= 2.0:
            return 0.0
        return (1.0 - 0.5 * q) ** 6 * (35.0 / 12.0 * q * q + 3.0 * q + 1.0)

    @staticmethod
    def shape_dq(q):
        if q >= 2.0:
            return 0.0
        return -(14.0 / 3.0) * q * (1.0 - 0.5 * q) ** 5 * (1.0 + 2.5 * q)

    @staticmethod
    def shape_dq2(q):
        if q >= 2.0:
            return 0.0
        return (14.0 / 3.0) * (1.0 - 0.5 * q) ** 4 * (8.75 * q * q - 2.0 * q - 1.0)
