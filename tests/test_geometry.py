"""Volume weights and curvature terms of the coordinate geometries."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import meshfree as mf
from meshfree.geometry import Axisymmetric, CylindricalRadial, Planar, SphericalRadial


@given(count=st.integers(2, 400), outer=st.floats(0.01, 100.0))
def test_radial_tributary_volumes_sum_exactly_to_the_body(count, outer):
    radius = np.linspace(0.0, outer, count)[:, None]
    spacing = outer / (count - 1)
    cylinder = CylindricalRadial().lattice_volumes(radius, spacing, [0.0], [outer])
    sphere = SphericalRadial().lattice_volumes(radius, spacing, [0.0], [outer])
    assert cylinder.sum() == pytest.approx(math.pi * outer**2, rel=1e-12)
    assert sphere.sum() == pytest.approx(4.0 / 3.0 * math.pi * outer**3, rel=1e-12)
    assert np.all(cylinder > 0) and np.all(sphere > 0)
    assert cylinder[0] == pytest.approx(math.pi * (spacing / 2) ** 2, rel=1e-12)  # a disc on the axis


def test_paper_rod_ring_volumes_sum_to_the_rod():
    """20 x 191 particles on the axis and every surface (paper section 4.2)."""
    radius, length = 3.7975e-3, 37.97e-3
    r, z = np.linspace(0.0, radius, 20), np.linspace(0.0, length, 191)
    points = np.stack(np.meshgrid(r, z, indexing="ij"), -1).reshape(-1, 2)
    volumes = Axisymmetric().lattice_volumes(points, (r[1] - r[0], z[1] - z[0]), [0.0, 0.0], [radius, length])
    assert volumes.sum() == pytest.approx(math.pi * radius**2 * length, rel=1e-12)
    assert np.all(volumes > 0.0)


def test_planar_volumes_tile_the_box():
    points, _, spacing = mf.verification.jittered_lattice(10, 3, jitter=0.0)
    volumes = Planar(dimension=3).lattice_volumes(points, spacing, [0, 0, 0], [1, 1, 1])
    assert volumes.sum() == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize(
    "geometry, expected",
    [(CylindricalRadial(), 2.0), (SphericalRadial(), 3.0)],
)
def test_divergence_of_u_equals_r_including_the_axis(geometry, expected):
    """u = R: div u = 1 + 1 (cylindrical) or 1 + 2 (spherical), with the axis limit."""
    radius = np.linspace(0.0, 1.0, 41)[:, None]
    on_axis = geometry.on_axis(radius, np.full(41, 0.05))
    gradient = np.ones((41, 1, 1))
    divergence = geometry.divergence(radius.copy(), gradient, radius, on_axis)
    np.testing.assert_allclose(divergence, expected)
    assert on_axis.tolist() == [True] + [False] * 40


def test_axisymmetric_divergence_has_the_hoop_term():
    points = np.array([[0.0, 1.0], [2.0, 1.0]])
    velocity = np.array([[0.0, 0.0], [4.0, 0.0]])
    gradient = np.array([[[3.0, 0.0], [0.0, 5.0]], [[3.0, 0.0], [0.0, 5.0]]])
    on_axis = np.array([True, False])
    divergence = Axisymmetric().divergence(velocity, gradient, points, on_axis)
    np.testing.assert_allclose(divergence, [2 * 3.0 + 5.0, 3.0 + 4.0 / 2.0 + 5.0])


def test_points_outside_the_geometry_are_named():
    with pytest.raises(ValueError, match=r"CylindricalRadial is 1-D; positions have shape \(3, 2\)"):
        CylindricalRadial().check_points(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"radius >= 0; particle 1 is at \[-0.5\]"):
        CylindricalRadial().check_points(np.array([[0.0], [-0.5]]))
    with pytest.raises(ValueError):
        Planar(dimension=4)


@pytest.mark.parametrize(
    "geometry, exponent",
    [(mf.geometry.Planar(dimension=1), 1), (mf.geometry.CylindricalRadial(), 2), (mf.geometry.SphericalRadial(), 3)],
)
def test_volume_ratio_of_a_uniform_radial_stretch(geometry, exponent):
    """R = s R_0: J = s**k for k = 1, 2, 3 (planar, cylindrical, spherical), on the axis too."""
    reference = np.linspace(0.0, 1.0, 11)[:, None]
    s = 0.7
    F = np.full((11, 1, 1), s)
    on_axis = geometry.on_axis(reference, np.full(11, 0.1))
    np.testing.assert_allclose(geometry.volume_ratio(F, s * reference, reference, on_axis), s**exponent)


def test_volume_ratio_of_an_axisymmetric_motion():
    """R = a R_0, Z = b Z_0 + c R_0: J = det F * R / R_0 = a b * a."""
    reference = np.array([[0.0, 0.3], [0.5, 0.2], [1.0, 1.0]])
    a, b, c = 0.8, 1.3, 0.2
    F = np.broadcast_to(np.array([[a, 0.0], [c, b]]), (3, 2, 2))
    current = np.column_stack([a * reference[:, 0], b * reference[:, 1] + c * reference[:, 0]])
    geometry = mf.geometry.Axisymmetric()
    on_axis = geometry.on_axis(reference, np.full(3, 0.1))
    np.testing.assert_allclose(geometry.volume_ratio(F, current, reference, on_axis), a * b * a)
