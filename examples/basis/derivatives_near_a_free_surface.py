"""Derivatives of a field near a free surface with MSPH, CSPM and SPH.

Follows Batra & Zhang (2008), section 2: on a jittered particle cloud cut by an oblique free
surface, MSPH gives the value, gradient and Hessian of a quadratic field exactly, CSPM the
value and gradient of a linear one, and SPH neither. Run:

    python examples/basis/derivatives_near_a_free_surface.py
"""

import numpy as np

import meshfree as mf


def build(*, kernel=None, particles_per_side=30, smoothing_ratio=1.5, seed=0):
    """The cloud and the three builders; returns (points, volumes, h, builders)."""
    kernel = kernel if kernel is not None else mf.kernels.RevisedGaussian()
    # ---------------------------------------------------------------- Resolution
    points, volumes, spacing = mf.verification.jittered_lattice(particles_per_side, 2, seed=seed)
    # ---------------------------------------------------------------- Setup: an oblique free surface
    keep = points[:, 0] + 0.6 * points[:, 1] <= 1.2
    points, volumes = points[keep], volumes[keep]
    builders = [mf.basis.MSPH(kernel=kernel), mf.basis.CSPM(kernel=kernel), mf.basis.SPH(kernel=kernel)]
    return points, volumes, smoothing_ratio * spacing, builders


def main(**keywords):
    points, volumes, h, builders = build(**keywords)
    x, y = points[:, 0], points[:, 1]
    f = 1.0 + 2.0 * x - y + 0.5 * x * x + x * y
    gradient = np.column_stack([2.0 + x + y, -1.0 + x])
    hessian = np.array([[1.0, 1.0], [1.0, 0.0]])
    print(f"{points.shape[0]} particles, f = 1 + 2x - y + x^2/2 + xy, maximum errors:")
    for builder in builders:
        ops = builder.operators(points, volumes, h)
        row = f"  {builder.name:<5} value {np.abs(ops.value(f) - f).max():9.2e}"
        row += f"   gradient {np.abs(ops.gradient(f) - gradient).max():9.2e}"
        if "hessian" in ops.derivatives:
            row += f"   hessian {np.abs(ops.hessian(f) - hessian).max():9.2e}"
        print(row)


if __name__ == "__main__":
    main()
