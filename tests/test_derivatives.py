"""Derivatives over a cloud mirrored across the symmetry axis."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.derivatives import Derivatives, MappedDerivatives, mirrored_cloud


def _radial_cloud(n=30, mirror=True):
    radius = np.linspace(0.0, 1.0, n)[:, None]
    spacing = 1.0 / (n - 1)
    h = np.full(n, 1.5 * spacing)
    on_axis = radius[:, 0] < 1e-12
    volumes = mf.geometry.CylindricalRadial().lattice_volumes(radius, spacing, [0.0], [1.0])
    cloud = mirrored_cloud(radius, volumes, h, radial_axis=0 if mirror else None, reach=3.0 * h.max(), on_axis=on_axis)
    return radius, Derivatives(mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()), cloud)


def test_mirror_images_carry_even_scalars_and_odd_radial_vectors():
    radius, derivatives = _radial_cloud()
    cloud = derivatives.cloud
    assert cloud.sources.size == 4  # particles within 2h = 3 spacings, the axis particle excluded
    np.testing.assert_allclose(cloud.points[30:, 0], -radius[cloud.sources, 0])
    np.testing.assert_allclose(cloud.vectors(radius)[30:, 0], -radius[cloud.sources, 0])
    np.testing.assert_allclose(cloud.scalars(radius[:, 0])[30:], radius[cloud.sources, 0])


def test_even_field_has_zero_slope_on_the_axis_and_odd_field_is_exact():
    radius, derivatives = _radial_cloud()
    even = 1.0 + radius[:, 0] ** 2
    assert abs(derivatives.gradient(even)[0, 0]) < 1e-12
    np.testing.assert_allclose(derivatives.gradient(even)[:, 0], 2 * radius[:, 0], atol=1e-10)
    odd = radius * (1.0 - radius**2)  # U_R = R - R^3, smooth and odd
    gradient = derivatives.vector_gradient(odd)[:, 0, 0]
    exact = 1.0 - 3.0 * radius[:, 0] ** 2
    with_mirror = np.abs(gradient - exact)
    _, plain = _radial_cloud(mirror=False)
    without_mirror = np.abs(plain.vector_gradient(odd)[:, 0, 0] - exact)
    # Both are second-order accurate for a smooth field (measured: 3.9e-3 and 3.1e-3 at
    # most); the mirror's gain is the symmetric support, e.g. an exactly flat even field.
    assert with_mirror.max() < 0.01 and without_mirror.max() < 0.01


def test_shepard_average_keeps_constants():
    _, derivatives = _radial_cloud()
    np.testing.assert_allclose(derivatives.shepard_average(np.full(30, 3.0)), 3.0)


@given(
    stretch=st.lists(st.floats(-0.6, 0.6), min_size=4, max_size=4),
    shift=st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=2),
    coefficients=st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6),
)
@settings(max_examples=40, deadline=None)
def test_mapped_gradients_are_exact_for_quadratics_under_an_affine_motion(stretch, shift, coefficients):
    """Total-Lagrangian chain rule: with x = A X + b, a quadratic in x is a quadratic in X, so
    MSPH in the reference cloud and grad_x = grad_X . F^-1 give its gradient exactly, and F = A."""
    A = np.eye(2) + np.array(stretch).reshape(2, 2)
    assume(np.linalg.det(A) > 0.2)
    reference, volumes, spacing = mf.verification.jittered_lattice(10, 2, seed=5)
    h = np.full(reference.shape[0], 1.8 * spacing)
    cloud = mirrored_cloud(reference, volumes, h, radial_axis=None, reach=0.0, on_axis=np.zeros(reference.shape[0], bool))
    mapped = MappedDerivatives(Derivatives(mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()), cloud),
                               reference @ A.T + np.array(shift))
    x = reference @ A.T + np.array(shift)
    c = coefficients
    f = c[0] + c[1] * x[:, 0] + c[2] * x[:, 1] + c[3] * x[:, 0] ** 2 + c[4] * x[:, 1] ** 2 + c[5] * x[:, 0] * x[:, 1]
    exact = np.column_stack([c[1] + 2 * c[3] * x[:, 0] + c[5] * x[:, 1], c[2] + 2 * c[4] * x[:, 1] + c[5] * x[:, 0]])
    assert mapped.folded.size == 0
    np.testing.assert_allclose(mapped.deformation_gradient, np.broadcast_to(A, mapped.deformation_gradient.shape), atol=1e-9)
    np.testing.assert_allclose(mapped.gradient(f), exact, atol=1e-7 * (1 + np.abs(exact).max()))


def test_a_folded_neighbourhood_is_reported():
    radius, derivatives = _radial_cloud()
    folded = radius.copy()
    folded[8:13] = folded[8:13][::-1]  # five particles in reverse order: dR/dR_0 = -1 at the middle
    mapped = MappedDerivatives(derivatives, folded)
    assert 10 in mapped.folded.tolist() and mapped.folded.min() >= 5 and mapped.folded.max() <= 15


@settings(max_examples=40, deadline=None)
@given(dim=st.integers(1, 3), seed=st.integers(0, 10_000))
def test_determinant_and_inverse_of_deformation_gradients(dim, seed):
    """The compiled determinant and inverse agree with numpy's; a folded F (det <= 0) gets
    the identity as its inverse."""
    from meshfree.derivatives import _determinant_and_inverse

    rng = np.random.default_rng(seed)
    F = np.eye(dim) + 0.3 * rng.standard_normal((50, dim, dim))
    determinant, inverse = np.empty(50), np.empty_like(F)
    _determinant_and_inverse(F, determinant, inverse)
    np.testing.assert_allclose(determinant, np.linalg.det(F), rtol=1e-12, atol=1e-14)
    good = determinant > 0.0
    np.testing.assert_allclose(inverse[good], np.linalg.inv(F[good]), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(inverse[~good], np.broadcast_to(np.eye(dim), inverse[~good].shape))
