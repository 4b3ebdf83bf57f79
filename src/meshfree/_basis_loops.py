"""Compiled loops of the basis builders: pair distances, shape functions, application.

Everything here is kernel-agnostic (the kernel enters as per-pair profile values), so these
functions compile once and are cached on disk by numba. Each loop runs in parallel over
particles. Notation (Batra & Zhang 2008, section 2, with the monomials scaled by h): for particle ``i`` and
neighbour ``j``, ``xi = (x_j - x_i) / h_i`` is the scaled Taylor increment and ``q = |xi|``.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def second_derivative_axes(dim):
    """Axis pairs (a, b) of the second-derivative unknowns: squares first, then mixed terms
    (2-D: RR, ZZ, RZ; 3-D: xx, yy, zz, xy, yz, zx) among the unknowns of eq. 2.3."""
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
    """Scaled Taylor monomials P: 1, xi_a, xi_a**2 / 2, xi_a xi_b (the Taylor series of eq. 2.1, scaled by h)."""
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


@numba.njit(cache=True)
def first_non_finite_row(values):
    """The first row of a (n, k) array with a NaN or infinite entry, else -1."""
    for i in range(values.shape[0]):
        for c in range(values.shape[1]):
            if not np.isfinite(values[i, c]):
                return i
    return -1
