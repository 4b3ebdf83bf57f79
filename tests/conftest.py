"""Shared test fixtures: the registered components and random particle clouds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, settings
from hypothesis import strategies as st

from meshfree.plugins import available

settings.register_profile("default", deadline=None, print_blob=True)
settings.load_profile("default")

#: Every registered kernel (plugins included), as pytest parameters.
KERNELS = [pytest.param(cls, id=name) for name, cls in sorted(available("kernel").items())]


def ring_volumes(radius, spacing):
    """Tributary ring volumes of a uniform (R, Z) lattice cell (implementer-notes 3.11):
    pi [(R + D/2)**2 - max(R - D/2, 0)**2] D, an axis particle being a disc of radius D/2."""
    outer = radius + 0.5 * spacing
    inner = np.maximum(radius - 0.5 * spacing, 0.0)
    return np.pi * (outer**2 - inner**2) * spacing


@st.composite
def clouds(draw, dims=(1, 2, 3)):
    """A jittered lattice with holes, cut by a random plane (a one-sided free surface), with
    per-particle smoothing lengths of 1.2-2.5 spacings and planar or ring volumes.

    Returns (points, volumes, smoothing_length, spacing).
    """
    dim = draw(st.sampled_from(dims))
    per_axis = draw(st.integers(*{1: (10, 40), 2: (6, 14), 3: (4, 7)}[dim]))
    seed = draw(st.integers(0, 2**32 - 1))
    jitter = draw(st.floats(0.0, 0.3))
    hole_fraction = draw(st.floats(0.0, 0.15))
    h_low = draw(st.floats(1.2, 2.5))
    h_high = draw(st.floats(h_low, 2.5))
    ring = dim == 2 and draw(st.booleans())
    rng = np.random.default_rng(seed)
    spacing = 1.0
    axes = [np.arange(per_axis) * spacing] * dim
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    # A random half-space cut gives an oblique free surface with one-sided supports.
    normal = rng.standard_normal(dim)
    normal /= np.linalg.norm(normal)
    projection = points @ normal
    keep = projection <= np.quantile(projection, draw(st.floats(0.6, 1.0)))
    keep &= rng.random(points.shape[0]) >= hole_fraction
    # A cloud too small to hold a single full second-order support says nothing of the basis.
    assume(int(keep.sum()) >= {1: 8, 2: 20, 3: 40}[dim])
    points = points[keep] + rng.uniform(-jitter, jitter, (int(keep.sum()), dim)) * spacing
    if ring:
        points[:, 0] -= points[:, 0].min()  # R >= 0, with particles on the axis
        volumes = ring_volumes(points[:, 0], spacing)
    else:
        volumes = np.full(points.shape[0], spacing**dim) * rng.uniform(0.8, 1.2, points.shape[0])
    smoothing_length = rng.uniform(h_low, h_high, points.shape[0]) * spacing
    return points, volumes, smoothing_length, spacing


def random_quadratic(rng, dim):
    """Coefficients (c, b, A) of f = c + b.x + x.A.x / 2 with A symmetric."""
    c = rng.uniform(-1, 1)
    b = rng.uniform(-1, 1, dim)
    a = rng.uniform(-1, 1, (dim, dim))
    return c, b, 0.5 * (a + a.T)
