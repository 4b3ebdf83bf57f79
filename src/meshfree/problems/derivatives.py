"""The gradient and Hessian of a smooth field on a jittered 2-D cloud: the cost and the
accuracy of the basis functions alone.

The cloud is the unit square's lattice of spacing 1/n with every particle moved by up to 20 %
of the spacing (`meshfree.verification.jittered_lattice`, seeded by n); the field is
f = sin(2x + y) exp(y/2 - 0.3 z) restricted to 2-D (`meshfree.verification.SmoothField`). The
error of a derivative is its largest deviation over every particle, free surfaces included,
relative to the largest exact value::

    e = max_i |D f_i - D f_exact(x_i)| / max_i |D f_exact(x_i)|,

over every component. SPH and CSPM give no Hessian; theirs is the gradient operator applied
to the computed gradient, as a user of those bases would get it. The cost is the wall time
of building the operators and applying them (best of ``repeats``, after one untimed
build that compiles).
"""

from __future__ import annotations

import time as clock

import numpy as np

from .. import plugins
from ..verification import SmoothField, jittered_lattice

__all__ = ["JITTER", "case"]

#: Largest offset of a particle from its lattice site, in spacings.
JITTER = 0.2


def case(parameters: dict) -> dict:
    """One cloud: ``resolution`` n (particles per unit length), ``smoothing_ratio``, the
    registered ``basis`` and ``kernel``, and ``repeats`` (default 3). Returns the relative
    gradient and Hessian errors and the cost."""
    parameters = dict(parameters)
    resolution = parameters.pop("resolution")
    smoothing_ratio = float(parameters.pop("smoothing_ratio", 1.5))
    builder = plugins.lookup("basis", parameters.pop("basis", "msph"))(
        kernel=plugins.lookup("kernel", parameters.pop("kernel", "revised_gaussian"))())
    repeats = int(parameters.pop("repeats", 3))
    if parameters:
        raise ValueError(f"unknown parameters of the derivatives problem: {sorted(parameters)}")
    if not (isinstance(resolution, (int, np.integer)) and resolution >= 4):
        raise ValueError(f"resolution must be an integer of at least 4, got {resolution!r}")
    points, volumes, spacing = jittered_lattice(resolution, 2, jitter=JITTER, seed=resolution)
    field = SmoothField()
    values = field.value(points)

    def derivatives():
        ops = builder.operators(points, volumes, smoothing_ratio * spacing)
        gradient = ops.gradient(values)
        if "hessian" in ops.derivatives:
            hessian = ops.hessian(values)
        else:  # the gradient of each gradient component: (n, 2, 2), d_j d_k f
            hessian = np.stack([ops.gradient(gradient[:, k]) for k in range(2)], axis=1)
        return gradient, hessian

    derivatives()  # compiles
    wall = np.inf
    for _ in range(repeats):
        start = clock.perf_counter()
        gradient, hessian = derivatives()
        wall = min(wall, clock.perf_counter() - start)
    exact_gradient, exact_hessian = field.gradient(points), field.hessian(points)

    def relative(computed, exact):
        return float(np.abs(computed - exact).max() / np.abs(exact).max())

    return {
        "particles": int(points.shape[0]),
        "gradient_error": relative(gradient, exact_gradient),
        "hessian_error": relative(hessian, exact_hessian),
        "hessian_from": "hessian" if builder.highest_derivative >= 2 else "gradient of the gradient",
        "wall_seconds": wall,
    }
