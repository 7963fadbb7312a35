"""Parallel sparse kernels (CSR) for the pressure solver's V-cycle and CG.

Every kernel gives the same result, bit for bit, whatever NUMBA_NUM_THREADS: rows are
independent, and the two sums (dot, cg_step) are taken over fixed blocks."""
import numpy as np
from numba import njit, prange

BLOCK = 2048   # entries per block of a sum: 12 blocks for the reference dam break


@njit(parallel=True, cache=True)
def csr_matvec(indptr, indices, data, x, out):
    """out = A x."""
    n = indptr.shape[0] - 1
    for i in prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        out[i] = s


@njit(parallel=True, cache=True)
def jacobi_sweep(indptr, indices, data, inv_diag, omega, b, x, out):
    """out = x + omega D^-1 (b - A x): one damped Jacobi sweep (out must not alias x)."""
    n = indptr.shape[0] - 1
    for i in prange(n):
        s = b[i]
        for k in range(indptr[i], indptr[i + 1]):
            s -= data[k] * x[indices[k]]
        out[i] = x[i] + omega * inv_diag[i] * s


@njit(parallel=True, cache=True)
def residual(indptr, indices, data, b, x, out):
    """out = b - A x."""
    n = indptr.shape[0] - 1
    for i in prange(n):
        s = b[i]
        for k in range(indptr[i], indptr[i + 1]):
            s -= data[k] * x[indices[k]]
        out[i] = s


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
