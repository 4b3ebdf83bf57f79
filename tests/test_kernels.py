"""Contracts of every registered kernel: normalisation, derivatives, support."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import integrate

import meshfree as mf
from meshfree.kernels import _UNIT_SPHERE_MEASURE

from .conftest import KERNELS


@pytest.mark.parametrize("kernel_class", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_integrates_to_one(kernel_class, dim):
    """Radial quadrature of the public W(r, h), for h != 1, so that the h**-d scaling is
    checked as well as the normalisation (closed form or computed)."""
    kernel, h = kernel_class(), 0.37
    total, _ = integrate.quad(
        lambda r: float(kernel.value(r, h, dim)) * _UNIT_SPHERE_MEASURE[dim] * r ** (dim - 1),
        0.0, kernel.support * h, epsabs=0.0, epsrel=1e-11, limit=200,
    )
    assert total == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("kernel_class", KERNELS)
def test_kernel_lattice_sum_is_one_in_2d(kernel_class):
    """An independent check of the 2-D normalisation: a fine lattice sum of W."""
    kernel, h, spacing = kernel_class(), 1.0, 1.0 / 64
    axis = np.arange(-kernel.support * h, kernel.support * h + spacing / 2, spacing)
    x, y = np.meshgrid(axis, axis)
    total = kernel.value(np.hypot(x, y), h, 2).sum() * spacing**2
    assert total == pytest.approx(1.0, rel=1e-4)


@pytest.mark.parametrize("kernel_class", KERNELS)
@given(fraction=st.floats(0.01, 0.99))
def test_derivatives_match_central_differences(kernel_class, fraction):
    kernel = kernel_class()
    q, eps = fraction * kernel.support, 1e-6
    w = lambda x: float(kernel.profiles(np.array([x]))[0][0])
    dw = lambda x: float(kernel.profiles(np.array([x]))[1][0])
    w_m, w_0, w_p = w(q - eps), w(q), w(q + eps)
    d, d2 = (float(v[0]) for v in kernel.profiles(np.array([q]))[1:])
    assert d == pytest.approx((w_p - w_m) / (2 * eps), rel=1e-5, abs=1e-7)
    assert d2 == pytest.approx((dw(q + eps) - dw(q - eps)) / (2 * eps), rel=1e-5, abs=1e-7)
    assert w_0 == pytest.approx(kernel_class.shape(q), rel=1e-14)


@pytest.mark.parametrize("kernel_class", KERNELS)
def test_profile_vanishes_outside_support_and_has_a_smooth_peak(kernel_class):
    kernel = kernel_class()
    w, dw, d2w = kernel.profiles(np.array([kernel.support, kernel.support * 1.5, 0.0]))
    assert w[0] == pytest.approx(0.0, abs=1e-12) and w[1] == 0.0
    assert dw[1] == 0.0 and d2w[1] == 0.0
    assert dw[2] == 0.0, "w'(0) must vanish: the Hessian of W uses w'(q)/q -> w''(0)"
    q = np.linspace(0.0, kernel.support, 201)
    assert np.all(kernel.profiles(q)[0] >= -1e-14)


@pytest.mark.parametrize("kernel_class", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_stated_closed_forms_match_quadrature(kernel_class, dim):
    closed = kernel_class.closed_form_normalisation.get(dim)
    if closed is None:
        pytest.skip(f"{kernel_class.__name__} states no closed form in {dim}-D")
    moment, _ = integrate.quad(lambda q: kernel_class.shape(q) * q ** (dim - 1), 0, kernel_class.support, epsrel=1e-12)
    assert closed == pytest.approx(1.0 / (_UNIT_SPHERE_MEASURE[dim] * moment), rel=1e-10)


def test_revised_gaussian_matches_the_paper_constant():
    """Eq. 2.8: W = 1.10081 / (pi h**2) (exp(-q**2) - exp(-4)) in 2-D."""
    kernel = mf.kernels.RevisedGaussian()
    assert kernel.normalisation(2) * math.pi == pytest.approx(1.10081, abs=1e-5)
    h, r = 0.3, 0.21
    expected = 1.10081 / (math.pi * h**2) * (math.exp(-(r / h) ** 2) - math.exp(-4))
    assert float(kernel.value(r, h, 2)) == pytest.approx(expected, rel=1e-5)


def test_user_kernel_in_a_few_lines_runs_through_the_compiled_path():
    @mf.kernels.frozen
    class Bump(mf.kernels.Kernel):
        support = 1.0

        @staticmethod
        def shape(q):
            return (1.0 - q * q) ** 3 if q < 1.0 else 0.0

        @staticmethod
        def shape_dq(q):
            return -6.0 * q * (1.0 - q * q) ** 2 if q < 1.0 else 0.0

        @staticmethod
        def shape_dq2(q):
            return (-6.0 + 36.0 * q * q - 30.0 * q**4) if q < 1.0 else 0.0

    assert Bump().normalisation(2) == pytest.approx(4.0 / math.pi, rel=1e-10)
    points, volumes, spacing = mf.verification.jittered_lattice(10, 2)
    ops = mf.basis.MSPH(kernel=Bump()).operators(points, volumes, 3.0 * spacing)
    f = points[:, 0] ** 2
    np.testing.assert_allclose(ops.hessian(f)[:, 0, 0], 2.0, rtol=1e-9)


def test_bad_dimension_and_smoothing_length_are_named():
    kernel = mf.kernels.CubicSpline()
    with pytest.raises(ValueError, match=r"dim must be one of \(1, 2, 3\), got 4"):
        kernel.normalisation(4)
    with pytest.raises(ValueError, match="smoothing_length must be positive and finite, got -1.0"):
        kernel.value(0.5, -1.0, 2)
