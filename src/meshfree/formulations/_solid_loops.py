"""Template (`meshfree.specialise`) of the variational solid's step in every geometry it runs
in: planar of 1, 2 or 3 dimensions and axisymmetric (`meshfree.formulations.variational`,
whose module docstring gives the equations).

Its free names are constants bound for each geometry (`variational.solid_loops`):
``DIMENSION``, the number of coordinates D (1, 2 or 3), and ``AXISYMMETRIC`` (D = 2, the
coordinates R and Z, with the hoop stretch F_tt and its stress). The branches on them are
removed at compilation, the loops over the coordinates have a fixed trip count, which the
compiler unrolls, and a particle's small tensors live in one local array of fixed size
(`kinematics` says how that keeps them in registers).

The order of operations is part of the answer: a pair on the edge of the kernel's support at
a reference update is kept by one order of the sums and dropped by another, so runs that
differ by round-off in one step can differ by more at the end. With D = 2 these loops do the
arithmetic of the hand-unrolled 2-D loops they replaced, on which the presets' validation
rests, operation for operation, so that planar and axisymmetric scenes keep those answers to
the bit (docs/taylor-3d.md, "One template for every geometry"):

- a sum of products is its first product plus the others, ``x_0 y_0 + x_1 y_1 + ...`` (not
  ``0 + x_0 y_0 + ...``), and a pair's sum of squares is formed before its weight multiplies
  it;
- the loops are compiled with ``fastmath={"contract"}``, under which the compiler fuses a
  product into a sum where it chooses, and which product of ``x_0 y_0 + x_1 y_1`` it fuses
  depends on the code around it. Where the 2-D loops' code had the later product fused
  (``L = Fdot F^-1``, the entries of C = F^T F in `principal_stretches`, Fdot : A in the
  hourglass power), the loops state it with `meshfree._arithmetic.fused_multiply_add`, whose
  rounding no surrounding code changes.

The on-axis flags reach the loops as bytes (a ``uint8`` view of the boolean array): read as
booleans inside a parallel loop they made the 2-D kinematics and force gather 1.4-1.5 times
slower (measured on test 7), and compared with 0 as bytes they cost nothing measurable.

A particle's record for the force gather (`weighted_stress`) is a row of floats whose fields
start at `record_offsets`: ``weighted_piola`` V0 P (+ the hourglass term), D x D row-major;
``scaled_rate`` c Fdot, D x D; ``scaled_error`` c (Fdot X - v), D; ``scale`` c, one. (A
structured NumPy record would name them in the array itself, but numba's parallel loops can
lose writes made through a view of a record: numba issues #4007 and #5872.) Nothing here is
compiled on import.
"""

import numba
import numpy as np

from meshfree._arithmetic import fused_multiply_add

DEPENDS_ON = ("meshfree._arithmetic",)
CACHE = False  # the generated module sets it


def record_offsets(dim: int) -> dict[str, int]:
    """Where each field of a particle's record starts, in ``dim`` dimensions (module
    docstring); the loops below compute the same offsets from D inside each loop."""
    return {"weighted_piola": 0, "scaled_rate": dim * dim, "scaled_error": 2 * dim * dim,
            "scale": 2 * dim * dim + dim}


def record_width(dim: int) -> int:
    """Floats in a particle's record: 2 D^2 + D + 1 (11 in 2-D)."""
    return 2 * dim * dim + dim + 1


@numba.njit(cache=CACHE, inline="always")
def _determinant(f, at):
    """det F, F_ab = f[at + a D + b]."""
    D = DIMENSION  # noqa: F821 (bound by specialise)
    if D == 1:
        return f[at]
    if D == 2:
        return f[at] * f[at + D + 1] - f[at + 1] * f[at + D]
    return (f[at] * (f[at + D + 1] * f[at + 2 * D + 2] - f[at + D + 2] * f[at + 2 * D + 1])
            - f[at + 1] * (f[at + D] * f[at + 2 * D + 2] - f[at + D + 2] * f[at + 2 * D])
            + f[at + 2] * (f[at + D] * f[at + 2 * D + 1] - f[at + D + 1] * f[at + 2 * D]))


@numba.njit(cache=CACHE, inline="always")
def _inverse(f, at, det, out, to):
    """F^-1 into out[to + a D + b] (adjugate over the determinant)."""
    D = DIMENSION  # noqa: F821
    inv = 1.0 / det
    if D == 1:
        out[to] = inv
    elif D == 2:
        out[to], out[to + 1] = f[at + D + 1] * inv, -f[at + 1] * inv
        out[to + D], out[to + D + 1] = -f[at + D] * inv, f[at] * inv
    else:
        out[to] = (f[at + D + 1] * f[at + 2 * D + 2] - f[at + D + 2] * f[at + 2 * D + 1]) * inv
        out[to + 1] = (f[at + 2] * f[at + 2 * D + 1] - f[at + 1] * f[at + 2 * D + 2]) * inv
        out[to + 2] = (f[at + 1] * f[at + D + 2] - f[at + 2] * f[at + D + 1]) * inv
        out[to + D] = (f[at + D + 2] * f[at + 2 * D] - f[at + D] * f[at + 2 * D + 2]) * inv
        out[to + D + 1] = (f[at] * f[at + 2 * D + 2] - f[at + 2] * f[at + 2 * D]) * inv
        out[to + D + 2] = (f[at + 2] * f[at + D] - f[at] * f[at + D + 2]) * inv
        out[to + 2 * D] = (f[at + D] * f[at + 2 * D + 1] - f[at + D + 1] * f[at + 2 * D]) * inv
        out[to + 2 * D + 1] = (f[at + 1] * f[at + 2 * D] - f[at] * f[at + 2 * D + 1]) * inv
        out[to + 2 * D + 2] = (f[at] * f[at + D + 1] - f[at + 1] * f[at + D]) * inv


@numba.njit(cache=CACHE, inline="always")
def principal_stretches(f, at):
    """(smallest, largest) singular value of F, F_ab = f[at + a D + b]: the square roots of
    the extreme eigenvalues of C = F^T F, in 3-D by the trigonometric solution of its
    characteristic cubic (Smith 1961, Commun. ACM 4:168), to about 1e-9 relative where two eigenvalues coincide (the arccos of a
    value near +-1), to round-off elsewhere."""
    D = DIMENSION  # noqa: F821
    if D == 1:
        return abs(f[at]), abs(f[at])
    if D == 2:
        a2 = fused_multiply_add(f[at + D], f[at + D], f[at] * f[at])
        b2 = fused_multiply_add(f[at + D + 1], f[at + D + 1], f[at + 1] * f[at + 1])
        c2 = fused_multiply_add(f[at + D], f[at + D + 1], f[at] * f[at + 1])
        root = np.sqrt(0.25 * (a2 - b2) ** 2 + c2 * c2)
        return np.sqrt(max(0.5 * (a2 + b2) - root, 0.0)), np.sqrt(0.5 * (a2 + b2) + root)
    c00 = f[at] * f[at] + f[at + D] * f[at + D] + f[at + 2 * D] * f[at + 2 * D]
    c11 = f[at + 1] * f[at + 1] + f[at + D + 1] * f[at + D + 1] + f[at + 2 * D + 1] * f[at + 2 * D + 1]
    c22 = f[at + 2] * f[at + 2] + f[at + D + 2] * f[at + D + 2] + f[at + 2 * D + 2] * f[at + 2 * D + 2]
    c01 = f[at] * f[at + 1] + f[at + D] * f[at + D + 1] + f[at + 2 * D] * f[at + 2 * D + 1]
    c02 = f[at] * f[at + 2] + f[at + D] * f[at + D + 2] + f[at + 2 * D] * f[at + 2 * D + 2]
    c12 = f[at + 1] * f[at + 2] + f[at + D + 1] * f[at + D + 2] + f[at + 2 * D + 1] * f[at + 2 * D + 2]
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
    D = DIMENSION  # noqa: F821
    parts = bounds.shape[1] - 1
    for i in numba.prange(position.shape[0]):
        f = np.zeros(D * D)  # one local array (`kinematics` says why)
        for part in range(parts):
            for p in range(bounds[i, part], bounds[i, part + 1]):
                k = neighbour[p]
                for a in range(D):
                    dx = sign[part, a] * position[k, a] + shift[part, a] - position[i, a]
                    for b in range(D):
                        f[a * D + b] += dx * pair_weights[b, p]
        for a in range(D):
            for b in range(D):
                F_out[i, a, b] = f[a * D + b]


@numba.njit(cache=CACHE, parallel=True, fastmath={"contract"}, error_model="numpy")
def kinematics(velocity, position, dt, bounds, neighbour, pair_weights, sign, reference_moment, reference_sum,
               hourglass, reference_position, on_axis, h0, stable0, rho0, F, Finv_out, Fdot_out, hoop_out, J_out, L_out,
               divergence_out, h_out, stable_out, density_out, moment_out, sum_out, power_out, folded):
    """Per particle: Fdot, F advanced to ``F + dt Fdot`` (in place), F^-1, the hoop stretch
    (axisymmetric: R / R_ref off the axis, F_RR on it, with the rates U_R / R_ref and
    Fdot_RR), J = det F F_tt, the physical velocity gradient L = Fdot F^-1 (L_tt = Fdot_tt /
    F_tt; zero out of the D coordinates in planar geometry: plane strain), div U, rho_0 / J,
    h_0 and the stable length at the reference times the smallest principal stretch and, with
    ``hourglass``, the sums over the pairs of w e (x) X, w e and w |e|^2 of the errors
    e_ik = Fdot_i X_ik - v_ik. They are expanded as Fdot M - A, Fdot S - B and
    Fdot:(Fdot M) - 2 Fdot:A + C with the reference sums M = sum w X (x) X, S = sum w X and
    the sums A = sum w v (x) X, B = sum w v, C = sum w |v|^2 taken in the same pass as Fdot.
    An image in part p moves with sign[p] v (`meshfree.formulations.reference`).

    A particle with det F <= 0 is flagged in ``folded``: its F is kept, and the rest is
    computed with F = I, Fdot = 0, so that nothing downstream divides by zero before the run
    stops. A particle without pairs (detached) keeps its F, J, density and smoothing length,
    with no rate. Returns the count of folded particles and the principal stretch farthest
    from 1 over the particles with pairs, as a ratio <= 1.

    A particle's small tensors live in one local array, indexed by offsets computed inside
    the loop, with scalar temporaries: then they stay in registers. A second local array, or
    offsets set outside the loop (which reach the loop's compiled body as variables), keep
    them in memory, and the loop takes up to twice as long (measured in 2-D).
    """
    D = DIMENSION  # noqa: F821 (bound by specialise)
    n = velocity.shape[0]
    parts = bounds.shape[1] - 1
    count = 0
    least = 1.0
    for i in numba.prange(n):
        # The local layout: Fdot, A = sum w dv (x) X (D x D each), B = sum w dv (D),
        # C = sum w |dv|^2, the particle's velocity and a part's signs (D each), F, F^-1.
        rate, moment, total, square = 0, D * D, 2 * D * D, 2 * D * D + D
        own, signs, f, g = 2 * D * D + D + 1, 2 * D * D + 2 * D + 1, 2 * D * D + 3 * D + 1, 3 * D * D + 3 * D + 1
        folded[i] = False
        if bounds[i, 0] == bounds[i, parts]:
            for a in range(D):
                sum_out[i, a] = 0.0
                for b in range(D):
                    Fdot_out[i, a, b] = 0.0
                    moment_out[i, a, b] = 0.0
            for a in range(3):
                for b in range(3):
                    L_out[i, a, b] = 0.0
            divergence_out[i] = 0.0
            power_out[i] = 0.0
            continue
        local = np.zeros(4 * D * D + 3 * D + 1)
        for a in range(D):
            local[own + a] = velocity[i, a]
        for part in range(parts):
            for a in range(D):
                local[signs + a] = sign[part, a]
            for p in range(bounds[i, part], bounds[i, part + 1]):
                k = neighbour[p]
                pair_square = 0.0
                for a in range(D):
                    dv = local[signs + a] * velocity[k, a] - local[own + a]
                    for b in range(D):
                        local[rate + a * D + b] += dv * pair_weights[b, p]
                    if hourglass:
                        for b in range(D):
                            local[moment + a * D + b] += dv * pair_weights[D + 1 + b, p]
                        local[total + a] += pair_weights[D, p] * dv
                        if a == 0:
                            pair_square = dv * dv
                        else:
                            pair_square += dv * dv
                if hourglass:
                    local[square] += pair_weights[D, p] * pair_square
        for a in range(D):
            for b in range(D):
                value = F[i, a, b] + dt * local[rate + a * D + b]
                F[i, a, b] = value
                local[f + a * D + b] = value
        det = _determinant(local, f)
        if not det > 0.0:
            folded[i] = True
            count += 1
            det = 1.0
            for a in range(D):
                for b in range(D):
                    local[rate + a * D + b] = 0.0
                    local[f + a * D + b] = 1.0 if a == b else 0.0
        _inverse(local, f, det, local, g)
        hoop = 1.0
        hoop_rate = 0.0
        if AXISYMMETRIC:  # noqa: F821 (bound by specialise)
            # F_tt and its rate: on the axis F_RR and Fdot_RR, off it R / R_ref and U_R / R_ref,
            # chosen without a branch (on the axis R_ref = 0 and the quotients not chosen are
            # inf or nan; ``error_model="numpy"`` lets them be).
            off_axis_hoop = position[i, 0] / reference_position[i, 0]
            off_axis_rate = local[own] / reference_position[i, 0]
            axis = on_axis[i] != 0
            hoop = local[f] if axis else off_axis_hoop
            hoop_rate = local[rate] if axis else off_axis_rate
            hoop_out[i] = hoop
        J = det * hoop
        J_out[i] = J
        density_out[i] = rho0[i] / J
        trace = 0.0
        for a in range(D):
            for b in range(D):
                Fdot_out[i, a, b] = local[rate + a * D + b]
                Finv_out[i, a, b] = local[g + a * D + b]
                value = local[rate + a * D] * local[g + b]
                for c in range(1, D):
                    value = fused_multiply_add(local[rate + a * D + c], local[g + c * D + b], value)
                L_out[i, a, b] = value
                if a == b:
                    if a == 0:
                        trace = value
                    else:
                        trace += value
        for a in range(3):
            for b in range(3):
                if a >= D or b >= D:
                    L_out[i, a, b] = 0.0
        smallest, largest = principal_stretches(local, f)
        h_out[i] = h0[i] * smallest
        stable_out[i] = stable0[i] * smallest
        least = min(least, min(smallest, 1.0 / largest))
        if hourglass:
            rate_moment = 0.0  # Fdot : (Fdot M)
            rate_sums = 0.0  # Fdot : A
            for a in range(D):
                value = local[rate + a * D] * reference_sum[i, 0]
                for b in range(1, D):
                    value += local[rate + a * D + b] * reference_sum[i, b]
                sum_out[i, a] = value - local[total + a]
                for b in range(D):
                    dm = local[rate + a * D] * reference_moment[i, 0, b]
                    for c in range(1, D):
                        dm += local[rate + a * D + c] * reference_moment[i, c, b]
                    moment_out[i, a, b] = dm - local[moment + a * D + b]
                    if a == 0 and b == 0:
                        rate_moment = local[rate] * dm
                        rate_sums = local[rate] * local[moment]
                    else:
                        rate_moment += local[rate + a * D + b] * dm
                        rate_sums = fused_multiply_add(local[rate + a * D + b], local[moment + a * D + b], rate_sums)
            power_out[i] = rate_moment - 2.0 * rate_sums + local[square]
        else:
            for a in range(D):
                sum_out[i, a] = 0.0
                for b in range(D):
                    moment_out[i, a, b] = 0.0
            power_out[i] = 0.0
        if AXISYMMETRIC:
            L_out[i, 2, 2] = hoop_rate / hoop
            trace += hoop_rate / hoop
        divergence_out[i] = trace
    return count, least


@numba.njit(cache=CACHE, parallel=True)
def weighted_stress(deviatoric, pressure, viscous_pressure, Finv, hoop, J, V0, X0, on_axis, hourglass_moment,
                    hourglass_scale, hourglass, Fdot, velocity, bounds, record, hoop_force):
    """Per particle, the record the force gather reads (module docstring): V0 P (first
    Piola-Kirchhoff, P = J sigma F^-T, sigma with the pressure P + q, its D x D block) plus
    the hourglass term c_i sum_k w_ik e_ik (x) X_ik; c_i Fdot_i; c_i (Fdot_i X_i - v_i); c_i.
    Axisymmetric, the hoop Piola stress J sigma_tt / F_tt times V0 goes to ``hoop_force``
    over R_ref (off the axis) or into the RR entry (on the axis, where the hoop rate is
    dU_R/dR). A detached particle (no pairs) has none: its stress takes no part in the
    internal force."""
    D = DIMENSION  # noqa: F821
    parts = bounds.shape[1] - 1
    for i in numba.prange(Finv.shape[0]):
        # `record_offsets`, here inside the loop so that they are constants of its body.
        piola, rate, error, scale_at = 0, D * D, 2 * D * D, 2 * D * D + D
        if AXISYMMETRIC:  # noqa: F821
            hoop_force[i] = 0.0
        if bounds[i, 0] == bounds[i, parts]:
            for column in range(record.shape[1]):
                record[i, column] = 0.0
            continue
        total_pressure = pressure[i] + viscous_pressure[i]
        scale = V0[i] * J[i]
        c = hourglass_scale[i] if hourglass else 0.0
        piola_hoop = 0.0
        if AXISYMMETRIC:
            piola_hoop = J[i] * (deviatoric[i, 2, 2] - total_pressure) / hoop[i]
            if on_axis[i] == 0:
                hoop_force[i] = V0[i] * piola_hoop / X0[i, 0]
        for a in range(D):
            for b in range(D):
                # P_ab = J sigma_ae (F^-1)_be
                s = deviatoric[i, a, 0]
                if a == 0:
                    s -= total_pressure
                value = s * Finv[i, b, 0]
                for e in range(1, D):
                    s = deviatoric[i, a, e]
                    if a == e:
                        s -= total_pressure
                    value += s * Finv[i, b, e]
                value = scale * value
                if hourglass:
                    value += c * hourglass_moment[i, a, b]
                if AXISYMMETRIC and a == 0 and b == 0 and on_axis[i] != 0:
                    value += V0[i] * piola_hoop
                record[i, piola + a * D + b] = value
                record[i, rate + a * D + b] = c * Fdot[i, a, b]
            velocity_error = Fdot[i, a, 0] * X0[i, 0]
            for b in range(1, D):
                velocity_error += Fdot[i, a, b] * X0[i, b]
            record[i, error + a] = c * (velocity_error - velocity[i, a])
        record[i, scale_at] = c


@numba.njit(cache=CACHE, parallel=True, fastmath={"contract"})
def gather_forces(velocity, reference_position, bounds, transpose_owner, transpose_weights, sign, shift, record,
                  hoop_force, hourglass_sum, hourglass_scale, hourglass, mass, on_axis, out):
    """a_k = f_k / m_k with f_k = -sum_i (V0 P)_i G_ik - the hoop force + the hourglass terms
    w_ik c_i e_ik of each owner i - c_k sum_j w_kj e_kj, gathered over the transposed pairs
    (no write conflicts between threads); U_R = 0 on the axis. The owner i sees k directly or
    through an image S X_k + t (part p of the row: S = diag(sign[p]), t = shift[p]), with the
    velocity S v_k; the force on k of that pair is S times the force on the image. With the
    owner's record (`weighted_stress`), c_i e_ik = c_i Fdot_i (S X_k + t) - c_i S v_k -
    c_i (Fdot_i X_i - v_i), so over the pairs of one part

        f_k += S [-sum (V0 P G)] + (S A S) X_k + S A t - v_k sum w c - S sum w c (Fdot X - v)

    with A = sum w c Fdot; the loop sums only the owners' factors, in one local array (as in
    `kinematics`, which says why)."""
    D = DIMENSION  # noqa: F821
    parts = bounds.shape[1] - 1
    for k in numba.prange(mass.size):
        # The accumulator's layout: over the parts, S sum V0 P G, S A S (D x D), S A t and
        # S C; per part, sum V0 P G, A (D x D), C = sum w c (Fdot X - v) and sum w c.
        force, sas, offset, own = 0, D, D + D * D, 2 * D + D * D
        stress, rate, error, weight = 3 * D + D * D, 4 * D + D * D, 4 * D + 2 * D * D, 5 * D + 2 * D * D
        # The owners' records (`record_offsets`).
        piola, scaled_rate, scaled_error, scale_at = 0, D * D, 2 * D * D, 2 * D * D + D
        acc = np.zeros(5 * D + 2 * D * D + 1)
        scale = 0.0
        for part in range(parts):
            start, stop = bounds[k, part], bounds[k, part + 1]
            if start == stop:
                continue
            for a in range(stress, weight + 1):
                acc[a] = 0.0
            for t in range(start, stop):
                i = transpose_owner[t]
                for a in range(D):
                    value = record[i, piola + a * D] * transpose_weights[0, t]
                    for b in range(1, D):
                        value += record[i, piola + a * D + b] * transpose_weights[b, t]
                    acc[stress + a] += value
                if hourglass:
                    w = transpose_weights[D, t]
                    for a in range(D):
                        for b in range(D):
                            acc[rate + a * D + b] += w * record[i, scaled_rate + a * D + b]
                    acc[weight] += w * record[i, scale_at]
                    for a in range(D):
                        acc[error + a] += w * record[i, scaled_error + a]
            for a in range(D):
                acc[force + a] += sign[part, a] * acc[stress + a]
            if hourglass:
                for a in range(D):
                    for b in range(D):
                        acc[sas + a * D + b] += sign[part, a] * sign[part, b] * acc[rate + a * D + b]
                for a in range(D):
                    value = acc[rate + a * D] * shift[part, 0]
                    for b in range(1, D):
                        value += acc[rate + a * D + b] * shift[part, b]
                    acc[offset + a] += sign[part, a] * value
                scale += acc[weight]
                for a in range(D):
                    acc[own + a] += sign[part, a] * acc[error + a]
        for a in range(D):
            f = -acc[force + a]
            if hourglass:
                value = reference_position[k, 0] * acc[sas + a * D]
                for b in range(1, D):
                    value += reference_position[k, b] * acc[sas + a * D + b]
                f += value + acc[offset + a] - velocity[k, a] * scale - acc[own + a]
                f -= hourglass_scale[k] * hourglass_sum[k, a]
            if AXISYMMETRIC and a == 0:  # noqa: F821
                f -= hoop_force[k]
            out[k, a] = f / mass[k]
        if AXISYMMETRIC and on_axis[k] != 0:  # noqa: F821
            out[k, 0] = 0.0


@numba.njit(cache=CACHE, parallel=True)
def compose(F, hoop, previous, previous_hoop):
    """previous <- F previous (D x D per particle) and, axisymmetric, previous_hoop <- hoop
    previous_hoop."""
    D = DIMENSION  # noqa: F821
    for i in numba.prange(F.shape[0]):
        product = np.zeros(D * D)
        for a in range(D):
            for b in range(D):
                value = F[i, a, 0] * previous[i, 0, b]
                for c in range(1, D):
                    value += F[i, a, c] * previous[i, c, b]
                product[a * D + b] = value
        for a in range(D):
            for b in range(D):
                previous[i, a, b] = product[a * D + b]
        if AXISYMMETRIC:  # noqa: F821
            previous_hoop[i] *= hoop[i]
