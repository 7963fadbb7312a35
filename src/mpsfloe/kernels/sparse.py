"""Parallel sparse kernels for the pressure solver's V-cycle and CG.

A system matrix is kept split (pressure.SplitMatrix): its diagonal in double precision
and its off-diagonal entries as CSR in single precision with 32-bit indices (8 bytes an
entry; every sum is accumulated in double precision). The prolongators and
restrictions are plain CSR.

Every kernel gives the same result, bit for bit, whatever NUMBA_NUM_THREADS: rows are
independent, and the sums (dot, cg_step, split_matvec_dot) are taken over fixed blocks."""
import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from mpsfloe.kernels.neighbors import insertion_sort

BLOCK = 2048   # entries per block of a sum: 12 blocks for the reference dam break


@njit(cache=True, inline="always")
def _off(indptr, indices, data, x, i):
    """sum_j o_ij x_j over row i's off-diagonal entries."""
    s = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        s += data[k] * x[indices[k]]
    return s


@njit(parallel=True, cache=True)
def csr_matvec(indptr, indices, data, x, out):
    """out = A x (a plain CSR matrix)."""
    for i in prange(indptr.shape[0] - 1):
        out[i] = _off(indptr, indices, data, x, i)


@njit(parallel=True, cache=True)
def csr_matvec_add(indptr, indices, data, x, out):
    """out += A x (a plain CSR matrix): the V-cycle's coarse-grid correction."""
    for i in prange(indptr.shape[0] - 1):
        out[i] += _off(indptr, indices, data, x, i)


@njit(parallel=True, cache=True)
def split_matvec_dot(diag, indptr, indices, data, x, out):
    """out = (D + O) x; returns x . out (summed over fixed blocks): CG's product and its
    curvature in one pass."""
    n = diag.shape[0]
    partial = np.empty((n + BLOCK - 1) // BLOCK)
    for k in prange(partial.shape[0]):
        s = 0.0
        for i in range(k * BLOCK, min(n, (k + 1) * BLOCK)):
            y = diag[i] * x[i] + _off(indptr, indices, data, x, i)
            out[i] = y
            s += x[i] * y
        partial[k] = s
    return _sum_blocks(partial)


@njit(parallel=True, cache=True)
def split_residual(diag, indptr, indices, data, b, x, out):
    """out = b - (D + O) x."""
    for i in prange(diag.shape[0]):
        out[i] = b[i] - diag[i] * x[i] - _off(indptr, indices, data, x, i)


@njit(parallel=True, cache=True)
def split_smooth_from_zero(diag, indptr, indices, data, omega, scaled_b, x, r):
    """One damped Jacobi sweep from x = 0, x = omega D^-1 b, and its residual r = b - A x,
    in one pass; scaled_b = D^-1 b."""
    for i in prange(diag.shape[0]):
        y = scaled_b[i]
        x[i] = omega * y
        r[i] = (1.0 - omega) * diag[i] * y - omega * _off(indptr, indices, data, scaled_b, i)


@njit(parallel=True, cache=True)
def split_jacobi(diag, indptr, indices, data, omega, b, x, out):
    """out = x + omega D^-1 (b - A x): one damped Jacobi sweep (out must not alias x)."""
    for i in prange(diag.shape[0]):
        s = b[i] - diag[i] * x[i] - _off(indptr, indices, data, x, i)
        out[i] = x[i] + omega * s / diag[i]


@njit(cache=True)
def _sum_blocks(partial):
    """The blocks' partial sums added in block order."""
    total = 0.0
    for k in range(partial.shape[0]):
        total += partial[k]
    return total


@njit(parallel=True, cache=True)
def cg_step(alpha, p, Ap, x, r):
    """x += alpha p, r -= alpha Ap (in place); returns ||r||^2 (one CG update, fused).
    The sum runs over fixed blocks of BLOCK entries added in a fixed order, so it is the
    same, bit for bit, with any number of threads."""
    n = x.shape[0]
    partial = np.empty((n + BLOCK - 1) // BLOCK)
    for k in prange(partial.shape[0]):
        s = 0.0
        for i in range(k * BLOCK, min(n, (k + 1) * BLOCK)):
            x[i] += alpha * p[i]
            ri = r[i] - alpha * Ap[i]
            r[i] = ri
            s += ri * ri
        partial[k] = s
    return _sum_blocks(partial)


@njit(parallel=True, cache=True)
def dot(a, b):
    """a . b, over fixed blocks added in a fixed order (the same with any thread count)."""
    n = a.shape[0]
    partial = np.empty((n + BLOCK - 1) // BLOCK)
    for k in prange(partial.shape[0]):
        s = 0.0
        for i in range(k * BLOCK, min(n, (k + 1) * BLOCK)):
            s += a[i] * b[i]
        partial[k] = s
    return _sum_blocks(partial)


@njit(parallel=True, cache=True)
def cg_direction(beta, z, p):
    """p = z + beta p (in place): the next CG search direction."""
    for i in prange(p.shape[0]):
        p[i] = z[i] + beta * p[i]


@njit(parallel=True, cache=True)
def _spgemm_fill(a_ptr, a_idx, a_val, b_ptr, b_idx, b_val, n_col, bound, sort_rows, chunks, c_idx, c_val, counts):
    """The rows of C = A B into their slots c_idx/c_val[bound[i]:] (their number into
    counts[i]), a dense accumulator per chunk of rows. Entry c_ij = sum_k a_ik b_kj summed
    in the order of row i's stored k, each product a_ik b_kj, the exact zeros dropped: the
    arithmetic of scipy's csr_matmat (SMMP), so the values are its values to the bit."""
    n = a_ptr.shape[0] - 1
    size = (n + chunks - 1) // chunks
    for c in prange(chunks):
        sums = np.zeros(n_col)
        seen = np.full(n_col, -1, np.int64)
        for i in range(c * size, min(n, (c + 1) * size)):
            lo = bound[i]
            m = lo
            for ka in range(a_ptr[i], a_ptr[i + 1]):
                k = a_idx[ka]
                v = a_val[ka]
                for kb in range(b_ptr[k], b_ptr[k + 1]):
                    j = b_idx[kb]
                    sums[j] += v * b_val[kb]
                    if seen[j] != i:
                        seen[j] = i
                        c_idx[m] = j
                        m += 1
            if sort_rows:
                insertion_sort(c_idx, lo, m)   # the columns; their values are read from sums after
            out = lo
            for q in range(lo, m):
                j = c_idx[q]
                if sums[j] != 0.0:
                    c_idx[out] = j
                    c_val[out] = sums[j]
                    out += 1
                sums[j] = 0.0
            counts[i] = out - lo


@njit(parallel=True, cache=True)
def _row_bound(a_ptr, a_idx, b_ptr):
    """An upper bound of each row's entries in A B: the sum of the lengths of the rows of B
    that row i of A reaches."""
    n = a_ptr.shape[0] - 1
    out = np.zeros(n + 1, np.int64)
    for i in prange(n):
        s = 0
        for ka in range(a_ptr[i], a_ptr[i + 1]):
            k = a_idx[ka]
            s += b_ptr[k + 1] - b_ptr[k]
        out[i + 1] = s
    return np.cumsum(out)


@njit(parallel=True, cache=True)
def _pack_rows(bound, counts, c_idx, c_val, ptr, idx, val):
    for i in prange(counts.shape[0]):
        a, b = ptr[i], ptr[i + 1]
        idx[a:b] = c_idx[bound[i]:bound[i] + b - a]
        val[a:b] = c_val[bound[i]:bound[i] + b - a]


def spgemm(A, B, sort_rows: bool = False, chunks: int = 64):
    """C = A B for scipy CSR matrices in double precision, in parallel over row chunks, with
    scipy's arithmetic (_spgemm_fill: the same values, bit for bit); each row's columns in
    ascending order with sort_rows, else in the order they first appear. Returns CSR."""
    a_ptr, a_idx = A.indptr.astype(np.int64), A.indices.astype(np.int64)
    b_ptr, b_idx = B.indptr.astype(np.int64), B.indices.astype(np.int64)
    bound = _row_bound(a_ptr, a_idx, b_ptr)
    c_idx = np.empty(bound[-1], np.int64)
    c_val = np.empty(bound[-1])
    counts = np.empty(A.shape[0], np.int64)
    _spgemm_fill(a_ptr, a_idx, A.data.astype(np.float64), b_ptr, b_idx, B.data.astype(np.float64), B.shape[1],
                 bound, sort_rows, min(chunks, max(A.shape[0], 1)), c_idx, c_val, counts)
    ptr = np.zeros(A.shape[0] + 1, np.int64)
    np.cumsum(counts, out=ptr[1:])
    idx, val = np.empty(ptr[-1], np.int32), np.empty(ptr[-1])
    _pack_rows(bound, counts, c_idx, c_val, ptr, idx, val)
    return sp.csr_matrix((val, idx, ptr.astype(np.int32)), shape=(A.shape[0], B.shape[1]))
