"""Parallel sparse kernels for the pressure solver's V-cycle and CG.

A system matrix is kept split (pressure.SplitMatrix): its diagonal in double precision
and its off-diagonal entries as CSR in single precision with 32-bit indices (8 bytes an
entry; every sum is accumulated in double precision). The prolongators and
restrictions are plain CSR.

Every kernel gives the same result, bit for bit, whatever NUMBA_NUM_THREADS: rows are
independent, and the sums (dot, cg_step, split_matvec_dot) are taken over fixed blocks."""
import numpy as np
from numba import njit, prange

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
