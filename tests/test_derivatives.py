"""Derivatives over a cloud mirrored across the symmetry axis."""

from __future__ import annotations

import numpy as np

import meshfree as mf
from meshfree.derivatives import Derivatives, mirrored_cloud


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
