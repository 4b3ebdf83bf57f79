"""Compiled loops behind the basis builders: pair distances, shape functions, application.

Everything here is kernel-agnostic (the kernel enters as per-pair profile values), so these
functions compile once and are cached on disk by numba. Each loop runs in parallel over
particles. Notation follows ``spec/implementer-notes.md`` section 1: for particle ``i`` and
neighbour ``j``, ``xi = (x_j - x_i) / h_i`` is the scaled Taylor increment and ``q = |xi|``.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def second_derivative_axes(dim):
    """Axis pairs (a, b) of the second-derivative unknowns: squares first, then mixed terms
    (2-D: RR, ZZ, RZ; 3-D: xx, yy, zz, xy, yz, zx), implementer-notes sections 1.3-1.4."""
    count = dim * (dim + 1) // 2
    axes = np.empty((count, 2), dtype=np.int64)
    for a in range(dim):
        axes[a, 0] = a
        axes[a, 1] = a
    k = dim
    for a in range(dim):
        if k < count:
            axes[k, 0] = a
            axes[k, 1] = (a + 1) % dim
            k += 1
    return axes


@numba.njit(cache=True, parallel=True)
def pair_distances(points, smoothing_length, offsets, indices):
    """q = |x_j - x_i| / h_i for every stored pair."""
    n, dim = points.shape
    q = np.empty(indices.size, dtype=np.float64)
    for i in numba.prange(n):
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            s = 0.0
            for a in range(dim):
                d = points[j, a] - points[i, a]
                s += d * d
            q[p] = np.sqrt(s) / smoothing_length[i]
    return q


@numba.njit(cache=True)
def _weight_functions(xi, q, w, dw_over_q, d2w, order, axes, psi):
    """Scaled kernel functions Psi (MSPH eq. 2.3 rows), derivatives taken at the field point.

    With Delta = x_i - x_j = -h xi, and each derivative row multiplied by h**|alpha|:
    W -> w, W_a -> -(w'/q) xi_a, W_ab -> (w'' - w'/q) xi_a xi_b / q**2 + (w'/q) delta_ab.
    The common factor sigma_d / h**d cancels in B^-1 T and is dropped.
    """
    dim = xi.size
    psi[0] = w
    if order >= 1:
        for a in range(dim):
            psi[1 + a] = -dw_over_q * xi[a]
    if order >= 2:
        # At q = 0 the radial term vanishes: w'' - w'/q -> 0 for a kernel with w'(0) = 0.
        radial = (d2w - dw_over_q) / (q * q) if q > 0.0 else 0.0
        for k in range(axes.shape[0]):
            a = axes[k, 0]
            b = axes[k, 1]
            value = radial * xi[a] * xi[b]
            if a == b:
                value += dw_over_q
            psi[1 + dim + k] = value


@numba.njit(cache=True)
def _monomials(xi, order, axes, monomial):
    """Scaled Taylor monomials P: 1, xi_a, xi_a**2 / 2, xi_a xi_b (implementer-notes 1.3)."""
    dim = xi.size
    monomial[0] = 1.0
    if order >= 1:
        for a in range(dim):
            monomial[1 + a] = xi[a]
    if order >= 2:
        for k in range(axes.shape[0]):
            a = axes[k, 0]
            b = axes[k, 1]
            monomial[1 + dim + k] = 0.5 * xi[a] * xi[a] if a == b else xi[a] * xi[b]


@numba.njit(cache=True)
def _invert(matrix, inverse):
    """Gauss-Jordan with partial pivoting; False when a pivot vanishes (B is not symmetric,
    so no Cholesky). ``matrix`` is overwritten."""
    m = matrix.shape[0]
    for r in range(m):
        for c in range(m):
            inverse[r, c] = 1.0 if r == c else 0.0
    scale = 0.0
    for r in range(m):
        for c in range(m):
            scale = max(scale, abs(matrix[r, c]))
    if scale == 0.0:
        return False
    for col in range(m):
        pivot_row = col
        for r in range(col + 1, m):
            if abs(matrix[r, col]) > abs(matrix[pivot_row, col]):
                pivot_row = r
        pivot = matrix[pivot_row, col]
        if abs(pivot) <= 1e-14 * scale:
            return False
        if pivot_row != col:
            for c in range(m):
                matrix[col, c], matrix[pivot_row, c] = matrix[pivot_row, c], matrix[col, c]
                inverse[col, c], inverse[pivot_row, c] = inverse[pivot_row, c], inverse[col, c]
        inv_pivot = 1.0 / pivot
        for c in range(m):
            matrix[col, c] *= inv_pivot
            inverse[col, c] *= inv_pivot
        for r in range(m):
            if r != col:
                factor = matrix[r, col]
                if factor != 0.0:
                    for c in range(m):
                        matrix[r, c] -= factor * matrix[col, c]
                        inverse[r, c] -= factor * inverse[col, c]
    return True


@numba.njit(cache=True)
def _norm1(matrix):
    m = matrix.shape[0]
    largest = 0.0
    for c in range(m):
        s = 0.0
        for r in range(m):
            s += abs(matrix[r, c])
        largest = max(largest, s)
    return largest


@numba.njit(cache=True)
def _chunks(count, threads):
    """Split range(count) into one contiguous chunk per thread, so that scratch arrays are
    allocated once per thread rather than once per particle."""
    threads = max(1, min(threads, count))
    bounds = np.empty(threads + 1, dtype=np.int64)
    for t in range(threads + 1):
        bounds[t] = (count * t) // threads
    return bounds


# Reassociation lets LLVM vectorise the sums over neighbours; no flag that assumes finite
# values is set, so the singular-matrix (infinite condition) path stays exact.
@numba.njit(cache=True, parallel=True, fastmath={"reassoc", "contract"})
def corrected_weights(points, volumes, smoothing_length, offsets, indices, w, dw_over_q, d2w,
                      order, rows, particles, threads, weights, condition):
    """Shape functions of the Taylor-corrected bases (MSPH order 2, CSPM order 1).

    For each particle in ``particles``: B = sum_j V_j Psi_j P_j^T and
    N^(K)_j = sum_I (B^-1)_KI Psi_I(j) V_j / h**|K| (MSPH eqs. 2.3-2.6), written into
    ``weights[r, pair]`` for every requested unknown K = rows[r] (zero where K is beyond
    ``order``). ``condition[i]`` receives the 1-norm condition number of the scaled B, or
    infinity where B is singular (then the particle's weights are left at zero).
    """
    dim = points.shape[1]
    axes = second_derivative_axes(dim)
    m = (1, 1 + dim, 1 + dim + axes.shape[0])[order]
    unknown_order = np.empty(m, dtype=np.int64)
    for k in range(m):
        unknown_order[k] = 0 if k == 0 else (1 if k <= dim else 2)
    bounds = _chunks(particles.size, threads)
    for chunk in numba.prange(bounds.size - 1):
        largest = 1
        for t in range(bounds[chunk], bounds[chunk + 1]):
            largest = max(largest, offsets[particles[t] + 1] - offsets[particles[t]])
        # Scratch laid out neighbour-last, so that the sums over neighbours run over
        # contiguous memory and vectorise.
        xi = np.empty(dim)
        psi_column = np.empty(m)
        monomial_column = np.empty(m)
        psi = np.empty((m, largest))
        weighted_monomial = np.empty((m, largest))
        moment = np.empty((m, m))
        inverse = np.empty((m, m))
        for t in range(bounds[chunk], bounds[chunk + 1]):
            i = particles[t]
            h = smoothing_length[i]
            first = offsets[i]
            count = offsets[i + 1] - first
            for s in range(count):
                p = first + s
                j = indices[p]
                q = 0.0
                for a in range(dim):
                    xi[a] = (points[j, a] - points[i, a]) / h
                    q += xi[a] * xi[a]
                q = np.sqrt(q)
                _weight_functions(xi, q, w[p], dw_over_q[p], d2w[p], order, axes, psi_column)
                _monomials(xi, order, axes, monomial_column)
                v = volumes[j]
                for r in range(m):
                    psi[r, s] = psi_column[r]
                    weighted_monomial[r, s] = v * monomial_column[r]
            for r in range(m):
                for c in range(m):
                    total = 0.0
                    for s in range(count):
                        total += psi[r, s] * weighted_monomial[c, s]
                    moment[r, c] = total
            for r in range(rows.size):
                weights[r, first:first + count] = 0.0
            norm_b = _norm1(moment)
            if not _invert(moment, inverse):
                condition[i] = np.inf
                continue
            condition[i] = norm_b * _norm1(inverse)
            for r in range(rows.size):
                k = rows[r]
                if k >= m:
                    continue
                scale = h ** (-unknown_order[k])
                out = weights[r, first:first + count]
                for c in range(m):
                    factor = inverse[k, c] * scale
                    for s in range(count):
                        out[s] += factor * psi[c, s]
                for s in range(count):
                    out[s] *= volumes[indices[first + s]]


@numba.njit(cache=True, parallel=True)
def sph_weights(points, volumes, smoothing_length, offsets, indices, w, dw_over_q, sigma,
                rows, particles, weights):
    """Classical SPH shape functions, no correction.

    Value: V_j W_ij. Gradient, difference form: V_j (f_j - f_i) grad_i W_ij, i.e. the weight
    V_j grad_i W_ij on j and minus their sum on i, with grad_i W_ij = -sigma / h**(d+1)
    (w'/q) xi (msph-method.md, "Classical SPH"). Unknowns beyond the gradient get zero.
    """
    dim = points.shape[1]
    for t in numba.prange(particles.size):
        i = particles[t]
        h = smoothing_length[i]
        scale = sigma / h**dim
        self_pair = -1
        for p in range(offsets[i], offsets[i + 1]):
            if indices[p] == i:
                self_pair = p
            for r in range(rows.size):
                weights[r, p] = 0.0
        for r in range(rows.size):
            k = rows[r]
            if k > dim:
                continue
            total = 0.0
            for p in range(offsets[i], offsets[i + 1]):
                j = indices[p]
                v = volumes[j]
                if k == 0:
                    value = v * scale * w[p]
                else:
                    xi_a = (points[j, k - 1] - points[i, k - 1]) / h
                    value = -v * scale / h * dw_over_q[p] * xi_a
                    total += value
                weights[r, p] = value
            if k > 0:
                weights[r, self_pair] -= total


@numba.njit(cache=True, parallel=True)
def apply_weights(offsets, indices, weights, fields):
    """out[i, r, c] = sum_p weights[r, p] fields[indices[p], c] over the pairs of i."""
    n = offsets.size - 1
    rows = weights.shape[0]
    columns = fields.shape[1]
    out = np.zeros((n, rows, columns))
    for i in numba.prange(n):
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            for r in range(rows):
                wr = weights[r, p]
                for c in range(columns):
                    out[i, r, c] += wr * fields[j, c]
    return out


@numba.njit(cache=True, parallel=True)
def monaghan_viscosity(points, velocity, density, sound_speed, smoothing_length, weights, offsets, indices,
                       w_dq, sigma, alpha, beta, real_count):
    """Monaghan's pairwise artificial viscosity (Monaghan 1992, eqs. 4.1-4.2).

    Pi_ij = (-alpha c_ij mu_ij + beta mu_ij**2) / rho_ij where v_ij . x_ij < 0, with
    mu_ij = h_ij v_ij . x_ij / (r_ij**2 + 0.01 h_ij**2) and pair means c_ij, rho_ij, h_ij;
    dU_i/dt = -sum_j m_j Pi_ij grad_i W_ij and de_i/dt = 1/2 sum_j m_j Pi_ij v_ij . grad_i W_ij,
    with m_j = rho_j * weights_j. ``w_dq`` is the kernel's dw/dq at q = r_ij / h_ij per pair.
    """
    dim = points.shape[1]
    acceleration = np.zeros((real_count, dim))
    energy_rate = np.zeros(real_count)
    for i in numba.prange(real_count):
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            if j == i:
                continue
            v_dot_x = 0.0
            r2 = 0.0
            for a in range(dim):
                dx = points[i, a] - points[j, a]
                v_dot_x += (velocity[i, a] - velocity[j, a]) * dx
                r2 += dx * dx
            if v_dot_x >= 0.0:
                continue
            h = 0.5 * (smoothing_length[i] + smoothing_length[j])
            r = np.sqrt(r2)
            mu = h * v_dot_x / (r2 + 0.01 * h * h)
            c = 0.5 * (sound_speed[i] + sound_speed[j])
            rho = 0.5 * (density[i] + density[j])
            pi_ij = (-alpha * c * mu + beta * mu * mu) / rho
            # grad_i W_ij = sigma / h**(dim+1) w'(q) (x_i - x_j) / r
            factor = sigma / h ** (dim + 1) * w_dq[p] / r
            m_j = density[j] * weights[j]
            work = 0.0
            for a in range(dim):
                grad = factor * (points[i, a] - points[j, a])
                acceleration[i, a] -= m_j * pi_ij * grad
                work += (velocity[i, a] - velocity[j, a]) * grad
            energy_rate[i] += 0.5 * m_j * pi_ij * work
    return acceleration, energy_rate


@numba.njit(cache=True, parallel=True)
def colour_gradient(points, offsets, indices, pair_q, pair_dw, smoothing_length, weights, sigma, real_count):
    """c_i = -sum_j weights_j grad_i W_ij over the stored pairs, and, per particle, how far its
    farthest neighbour lies beyond it along c_i (see `meshfree.boundaries.surface_normals`)."""
    dim = points.shape[1]
    colour = np.zeros((real_count, dim))
    beyond = np.full(real_count, -np.inf)
    for i in numba.prange(real_count):
        h = smoothing_length[i]
        scale = sigma / h ** (dim + 1)
        for p in range(offsets[i], offsets[i + 1]):
            q = pair_q[p]
            if q <= 0.0:
                continue
            j = indices[p]
            factor = -weights[j] * scale * pair_dw[p] / (q * h)
            for a in range(dim):
                colour[i, a] += factor * (points[i, a] - points[j, a])
        norm = 0.0
        for a in range(dim):
            norm += colour[i, a] * colour[i, a]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            projection = 0.0
            for a in range(dim):
                projection += (points[j, a] - points[i, a]) * colour[i, a] / norm
            beyond[i] = max(beyond[i], projection)
    return colour, beyond


@numba.njit(cache=True, parallel=True)
def jaumann_trial_stress(gradient, stress, shear_modulus, dt, trial, equivalent, rate):
    """Objective trial deviatoric stress ``S* = Q S Q^T + 2 mu dev(D) dt`` with the
    Hughes-Winget rotation ``Q = I + 2 (A + A A) / (1 + A:A / 2)``, ``A = dt W / 2``; its von
    Mises equivalent sqrt(3/2 S*:S*) and the effective strain rate sqrt(2/3 dev(D):dev(D))
    (see `meshfree.materials.JohnsonCook`)."""
    n = gradient.shape[0]
    for p in numba.prange(n):
        d = np.empty((3, 3))
        a = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                d[i, j] = 0.5 * (gradient[p, i, j] + gradient[p, j, i])
                a[i, j] = 0.25 * dt * (gradient[p, i, j] - gradient[p, j, i])
        volumetric = (d[0, 0] + d[1, 1] + d[2, 2]) / 3.0
        for i in range(3):
            d[i, i] -= volumetric
        norm_a = 0.0
        for i in range(3):
            for j in range(3):
                norm_a += a[i, j] * a[i, j]
        factor = 2.0 / (1.0 + 0.5 * norm_a)
        q = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                aa = 0.0
                for k in range(3):
                    aa += a[i, k] * a[k, j]
                q[i, j] = (1.0 if i == j else 0.0) + factor * (a[i, j] + aa)
        qs = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    s += q[i, k] * stress[p, k, j]
                qs[i, j] = s
        trace = 0.0
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    s += qs[i, k] * q[j, k]
                trial[p, i, j] = s + 2.0 * shear_modulus * dt * d[i, j]
            trace += trial[p, i, i]
        # Remove the round-off trace, so that S stays deviatoric over millions of steps.
        for i in range(3):
            trial[p, i, i] -= trace / 3.0
        s2 = 0.0
        d2 = 0.0
        for i in range(3):
            for j in range(3):
                s2 += trial[p, i, j] * trial[p, i, j]
                d2 += d[i, j] * d[i, j]
        equivalent[p] = np.sqrt(1.5 * s2)
        rate[p] = np.sqrt(2.0 / 3.0 * d2)
