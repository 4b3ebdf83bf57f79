"""Template (`meshfree.specialise`) of the variational solid's step in planar geometry of any
dimension (`meshfree.formulations.variational`, whose module docstring gives the equations).

Its free name ``dimension`` is a function that returns the number of coordinates D (1, 2 or
3), bound for each D: the loops over the coordinates then have a fixed trip count, which the
compiler unrolls, and the small per-particle tensors live in arrays of fixed size. The hand-
unrolled loops of `meshfree.formulations.variational` serve 2-D planar and axisymmetric
geometry (the presets, whose answers they keep to the bit); these serve 1-D and 3-D, and 2-D
planar for the test that the two agree.

A particle's record for the force gather (`weighted_stress`) is, in this order,
``RECORD_FIELDS``: V0 P (+ the hourglass term), D x D row-major; c Fdot, D x D; c (Fdot X - v),
D; c, one. Nothing here is compiled on import.
"""

import numba
import numpy as np

DEPENDS_ON = ()
CACHE = False  # the generated module sets it

#: The record's fields and their sizes for dimension D (module docstring).
RECORD_FIELDS = (("weighted_piola", "D*D"), ("scaled_rate", "D*D"), ("scaled_error", "D"), ("scale", "1"))


def record_width(dim: int) -> int:
    """Columns of the record in ``dim`` dimensions: 2 D^2 + D + 1 (11 in 2-D)."""
    return 2 * dim * dim + dim + 1


@numba.njit(cache=CACHE, inline="always")
def _determinant(f):
    D = dimension()  # noqa: F821 (bound by specialise)
    if D == 1:
        return f[0, 0]
    if D == 2:
        return f[0, 0] * f[1, 1] - f[0, 1] * f[1, 0]
    return (f[0, 0] * (f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1]) - f[0, 1] * (f[1, 0] * f[2, 2] - f[1, 2] * f[2, 0])
            + f[0, 2] * (f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0]))


@numba.njit(cache=CACHE, inline="always")
def _inverse(f, det, out):
    """out = f^-1 (adjugate over the determinant)."""
    D = dimension()  # noqa: F821
    inv = 1.0 / det
    if D == 1:
        out[0, 0] = inv
    elif D == 2:
        out[0, 0], out[0, 1], out[1, 0], out[1, 1] = f[1, 1] * inv, -f[0, 1] * inv, -f[1, 0] * inv, f[0, 0] * inv
    else:
        out[0, 0] = (f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1]) * inv
        out[0, 1] = (f[0, 2] * f[2, 1] - f[0, 1] * f[2, 2]) * inv
        out[0, 2] = (f[0, 1] * f[1, 2] - f[0, 2] * f[1, 1]) * inv
        out[1, 0] = (f[1, 2] * f[2, 0] - f[1, 0] * f[2, 2]) * inv
        out[1, 1] = (f[0, 0] * f[2, 2] - f[0, 2] * f[2, 0]) * inv
        out[1, 2] = (f[0, 2] * f[1, 0] - f[0, 0] * f[1, 2]) * inv
        out[2, 0] = (f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0]) * inv
        out[2, 1] = (f[0, 1] * f[2, 0] - f[0, 0] * f[2, 1]) * inv
        out[2, 2] = (f[0, 0] * f[1, 1] - f[0, 1] * f[1, 0]) * inv


@numba.njit(cache=CACHE, inline="always")
def principal_stretches(f):
    """(smallest, largest) singular value of F: the square roots of the extreme eigenvalues of
    C = F^T F, in 3-D by the trigonometric solution of its characteristic cubic (Smith 1961,
    Commun. ACM 4:168), to about 1e-9 relative where two eigenvalues coincide (the arccos of a
    value near +-1), to round-off elsewhere."""
    D = dimension()  # noqa: F821
    if D == 1:
        return abs(f[0, 0]), abs(f[0, 0])
    if D == 2:
        a2 = f[0, 0] * f[0, 0] + f[1, 0] * f[1, 0]
        b2 = f[0, 1] * f[0, 1] + f[1, 1] * f[1, 1]
        c2 = f[0, 0] * f[0, 1] + f[1, 0] * f[1, 1]
        root = np.sqrt(0.25 * (a2 - b2) ** 2 + c2 * c2)
        return np.sqrt(max(0.5 * (a2 + b2) - root, 0.0)), np.sqrt(0.5 * (a2 + b2) + root)
    c00 = f[0, 0] * f[0, 0] + f[1, 0] * f[1, 0] + f[2, 0] * f[2, 0]
    c11 = f[0, 1] * f[0, 1] + f[1, 1] * f[1, 1] + f[2, 1] * f[2, 1]
    c22 = f[0, 2] * f[0, 2] + f[1, 2] * f[1, 2] + f[2, 2] * f[2, 2]
    c01 = f[0, 0] * f[0, 1] + f[1, 0] * f[1, 1] + f[2, 0] * f[2, 1]
    c02 = f[0, 0] * f[0, 2] + f[1, 0] * f[1, 2] + f[2, 0] * f[2, 2]
    c12 = f[0, 1] * f[0, 2] + f[1, 1] * f[1, 2] + f[2, 1] * f[2, 2]
    mean = (c00 + c11 + c22) / 3.0
    off = c01 * c01 + c02 * c02 + c12 * c12
    spread = ((c00 - mean) ** 2 + (c11 - mean) ** 2 + (c22 - mean) ** 2 + 2.0 * off) / 6.0
    if spread <= 1e-30 * mean * mean:
        value = np.sqrt(max(mean, 0.0))
        return value, value
    p = np.sqrt(spread)
    b00, b11, b22 = (c00 - mean) / p, (c11 - mean) / p, (c22 - mean) / p
    b01, b02, b12 = c01 / p, c02 / p, c12 / p
    half_det = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    angle = np.arccos(min(max(half_det, -1.0), 1.0)) / 3.0
    largest = mean + 2.0 * p * np.cos(angle)
    smallest = mean + 2.0 * p * np.cos(angle + 2.0 * np.pi / 3.0)
    return np.sqrt(max(smallest, 0.0)), np.sqrt(max(largest, 0.0))


@numba.njit(cache=CACHE, parallel=True, fastmath={"contract"})
def deformation_gradient(position, bounds, neighbour, pair_weights, sign, shift, F_out):
    """F_i = sum_k (x_k - x_i) (x) G_ik over the pairs, an image in part p at
    sign[p] x_k + shift[p] (`meshfree.formulations.reference`)."""
    D = dimension()  # noqa: F821
    parts = bounds.shape[1] - 1
    for i in numba.prange(position.shape[0]):
        f = np.zeros((D, D))
        for part in range(parts):
            for p in range(bounds[i, part], bounds[i, part + 1]):
                k = neighbour[p]
                for a in range(D):
                    dx = sign[part, a] * position[k, a] + shift[part, a] - position[i, a]
                    for b in range(D):
                        f[a, b] += dx * pair_weights[b, p]
        for a in range(D):
            for b in range(D):
                F_out[i, a, b] = f[a, b]


@numba.njit(cache=CACHE, parallel=True, fastmath={"contract"})
def kinematics(velocity, dt, bounds, neighbour, pair_weights, sign, reference_moment, reference_sum, hourglass,
               h0, stable0, rho0, F, Finv_out, Fdot_out, J_out, L_out, divergence_out, h_out, stable_out, density_out,
               moment_out, sum_out, power_out, folded):
    """Per particle: Fdot, F advanced to F + dt Fdot (in place), F^-1, J = det F, the physical
    velocity gradient L = Fdot F^-1 (zero out of the D coordinates: plane strain), div U,
    rho_0 / J, h_0 and the stable length times the smallest principal stretch and, with
    ``hourglass``, the sums of the hourglass errors (as the 2-D ``_kinematics`` of
    `meshfree.formulations.variational`, which states the expansion). Returns the count of
    folded particles (det F <= 0) and the principal stretch farthest from 1 as a ratio <= 1."""
    D = dimension()  # noqa: F821
    n = velocity.shape[0]
    parts = bounds.shape[1] - 1
    count = 0
    least = 1.0
    for i in numba.prange(n):
        if bounds[i, 0] == bounds[i, parts]:
            folded[i] = False
            for a in range(3):
                for b in range(3):
                    L_out[i, a, b] = 0.0
            for a in range(D):
                sum_out[i, a] = 0.0
                for b in range(D):
                    Fdot_out[i, a, b] = 0.0
                    moment_out[i, a, b] = 0.0
            divergence_out[i] = 0.0
            power_out[i] = 0.0
            continue
        d = np.zeros((D, D))
        A = np.zeros((D, D))
        B = np.zeros(D)
        dv = np.empty(D)
        c_sum = 0.0
        for part in range(parts):
            for p in range(bounds[i, part], bounds[i, part + 1]):
                k = neighbour[p]
                for a in range(D):
                    dv[a] = sign[part, a] * velocity[k, a] - velocity[i, a]
                for a in range(D):
                    for b in range(D):
                        d[a, b] += dv[a] * pair_weights[b, p]
                if hourglass:
                    w = pair_weights[D, p]
                    for a in range(D):
                        for b in range(D):
                            A[a, b] += dv[a] * pair_weights[D + 1 + b, p]
                        B[a] += w * dv[a]
                        c_sum += w * dv[a] * dv[a]
        f = np.empty((D, D))
        for a in range(D):
            for b in range(D):
                f[a, b] = F[i, a, b] + dt * d[a, b]
                F[i, a, b] = f[a, b]
        det = _determinant(f)
        folded[i] = False
        if not det > 0.0:
            folded[i] = True
            count += 1
            for a in range(D):
                for b in range(D):
                    f[a, b] = 1.0 if a == b else 0.0
                    d[a, b] = 0.0
            det = 1.0
        g = np.empty((D, D))
        _inverse(f, det, g)
        J_out[i] = det
        density_out[i] = rho0[i] / det
        for a in range(3):
            for b in range(3):
                L_out[i, a, b] = 0.0
        trace = 0.0
        for a in range(D):
            for b in range(D):
                Finv_out[i, a, b] = g[a, b]
                Fdot_out[i, a, b] = d[a, b]
                value = 0.0
                for c in range(D):
                    value += d[a, c] * g[c, b]
                L_out[i, a, b] = value
            trace += L_out[i, a, a]
        divergence_out[i] = trace
        smallest, largest = principal_stretches(f)
        h_out[i] = h0[i] * smallest
        stable_out[i] = stable0[i] * smallest
        least = min(least, min(smallest, 1.0 / largest))
        if hourglass:
            power = c_sum
            for a in range(D):
                value = -B[a]
                for b in range(D):
                    value += d[a, b] * reference_sum[i, b]
                    dm = 0.0
                    for c in range(D):
                        dm += d[a, c] * reference_moment[i, c, b]
                    moment_out[i, a, b] = dm - A[a, b]
                    power += d[a, b] * dm - 2.0 * d[a, b] * A[a, b]
                sum_out[i, a] = value
            power_out[i] = power
    return count, least


@numba.njit(cache=CACHE, parallel=True)
def weighted_stress(deviatoric, pressure, viscous_pressure, Finv, J, V0, X0, hourglass_moment, hourglass_scale,
                    hourglass, Fdot, velocity, bounds, record):
    """Per particle, the record the force gather reads (module docstring): V0 P (P = J sigma
    F^-T, sigma with the pressure P + q, its D x D block) plus c sum_k w_ik e_ik (x) X_ik;
    c Fdot; c (Fdot X - v); c. A detached particle (no pairs) has none."""
    D = dimension()  # noqa: F821
    parts = bounds.shape[1] - 1
    for i in numba.prange(Finv.shape[0]):
        if bounds[i, 0] == bounds[i, parts]:
            for column in range(record.shape[1]):
                record[i, column] = 0.0
            continue
        total_pressure = pressure[i] + viscous_pressure[i]
        scale = V0[i] * J[i]
        c = hourglass_scale[i] if hourglass else 0.0
        for a in range(D):
            for b in range(D):
                value = 0.0
                for e in range(D):
                    s = deviatoric[i, a, e] - (total_pressure if a == e else 0.0)
                    value += s * Finv[i, b, e]
                value *= scale
                if hourglass:
                    value += c * hourglass_moment[i, a, b]
                record[i, a * D + b] = value
                record[i, D * D + a * D + b] = c * Fdot[i, a, b]
            error = -velocity[i, a]
            for b in range(D):
                error += Fdot[i, a, b] * X0[i, b]
            record[i, 2 * D * D + a] = c * error
        record[i, 2 * D * D + D] = c


@numba.njit(cache=CACHE, parallel=True, fastmath={"contract"})
def gather_forces(velocity, reference_position, bounds, transpose_owner, transpose_weights, sign, shift, record,
                  hourglass_sum, hourglass_scale, hourglass, mass, out):
    """a_k = f_k / m_k over the transposed pairs, the owner seeing k directly or through an
    image S X_k + t (the 2-D ``_gather_forces`` of `meshfree.formulations.variational` derives
    the sums): per part, f_k += S [-sum (V0 P G)] + (S A S) X_k + S A t - v_k sum w c
    - S sum w c (Fdot X - v), with A = sum w c Fdot; then - c_k sum_j w_kj e_kj."""
    D = dimension()  # noqa: F821
    parts = bounds.shape[1] - 1
    for k in numba.prange(mass.size):
        force = np.zeros(D)
        SAS = np.zeros((D, D))
        offset = np.zeros(D)
        own = np.zeros(D)
        ps = np.empty(D)
        A = np.empty((D, D))
        C = np.empty(D)
        scale = 0.0
        for part in range(parts):
            start, stop = bounds[k, part], bounds[k, part + 1]
            if start == stop:
                continue
            for a in range(D):
                ps[a] = 0.0
                C[a] = 0.0
                for b in range(D):
                    A[a, b] = 0.0
            b_sum = 0.0
            for t in range(start, stop):
                i = transpose_owner[t]
                for a in range(D):
                    value = 0.0
                    for b in range(D):
                        value += record[i, a * D + b] * transpose_weights[b, t]
                    ps[a] += value
                if hourglass:
                    w = transpose_weights[D, t]
                    for a in range(D):
                        for b in range(D):
                            A[a, b] += w * record[i, D * D + a * D + b]
                        C[a] += w * record[i, 2 * D * D + a]
                    b_sum += w * record[i, 2 * D * D + D]
            for a in range(D):
                force[a] -= sign[part, a] * ps[a]
            if hourglass:
                for a in range(D):
                    value = 0.0
                    for b in range(D):
                        SAS[a, b] += sign[part, a] * sign[part, b] * A[a, b]
                        value += A[a, b] * shift[part, b]
                    offset[a] += sign[part, a] * value
                    own[a] += sign[part, a] * C[a]
                scale += b_sum
        for a in range(D):
            f = force[a]
            if hourglass:
                for b in range(D):
                    f += reference_position[k, b] * SAS[a, b]
                f += offset[a] - velocity[k, a] * scale - own[a] - hourglass_scale[k] * hourglass_sum[k, a]
            out[k, a] = f / mass[k]


@numba.njit(cache=CACHE, parallel=True)
def compose(F, previous):
    """previous <- F previous, D x D per particle."""
    D = dimension()  # noqa: F821
    for i in numba.prange(F.shape[0]):
        product = np.zeros((D, D))
        for a in range(D):
            for b in range(D):
                for c in range(D):
                    product[a, b] += F[i, a, c] * previous[i, c, b]
        for a in range(D):
            for b in range(D):
                previous[i, a, b] = product[a, b]
