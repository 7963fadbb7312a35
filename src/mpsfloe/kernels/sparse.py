"""Parallel sparse kernels (CSR) for the pressure solver's V-cycle and CG."""
from numba import njit, prange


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
