"""The pressure Poisson equation (PPE) assembled in one pass into a split CSR matrix, and
its solution.

The PPE of the reference code (Koshizuka & Oka 1996; the Koshizuka lab's MPS code),
for every particle i whose pressure is an unknown and which is not on the surface:

    sum_j c_ij (p_i - p_j) + (kappa / dt^2) p_i = b_i                          (eq. 3)

with c_ij = 2 a_ij / (rho_i + rho_j) from the Laplacian model's pair coefficient a_ij
(scheme.py: 2D / (lambda n0) w(r_ij) for the standard model), with the pair density
so the matrix stays symmetric when floating bodies are lighter than water, and kappa a
small compressibility. The source b_i is the scheme's source stage. Surface particles
are Dirichlet p = 0: they add to the diagonal of their neighbours' rows but are not
unknowns.

Dummies (role EXTRAPOLATED) are not unknowns. The reference code leaves them out of
the wall rows' equations, which imposes dp/dn = 0 at a wall; a fluid at rest needs
dp/dn = rho g . n, so its walls end up under-pressured (measured: a whole row of
rho g d too low) and suck the fluid near them into a churning ring.
By default (mps.wall_pressure = "hydrostatic") a dummy j in row i instead takes
the extrapolation p_j = p_i + rho_f (g - a_j).(r_j - r_i), with the fluid's density
rho_f and a_j the acceleration of the wall the dummy belongs to (a paddle's); the
p_i parts cancel and the rest moves to the right-hand side, so the matrix stays
symmetric. "reference" keeps the reference code's treatment.

A thin wall (role FACING, geometry.py) is coupled only to what lies in front of its
face: a pair of thin-wall particles with opposite normals, or a thin-wall particle
j and a particle i more than 1.5 d behind j's face, is treated like a dummy in both
rows (the same test both ways, so the matrix stays symmetric). The dry top of the
seed's plate then no longer pulls its underside towards p = 0.

The matrix is symmetric positive definite, so it is solved by preconditioned CG.
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit, prange

from mpsfloe.kernels import FASTMATH
from mpsfloe.kernels.operators import laplacian_coefficient
from mpsfloe.kernels.sparse import (cg_direction, cg_step, csr_matvec, csr_matvec_add, dot, split_jacobi,
                                    split_matvec_dot, split_residual,
                                    split_smooth_from_zero, spgemm)
from mpsfloe.state import EXTRAPOLATED, FACING, UNKNOWN

BEHIND_FACE_D = 1.5   # a particle this far (in d) behind a thin wall's face is on its other side


class PressureSolveError(RuntimeError):
    """The pressure solve did not converge within its iteration limit."""


@njit(cache=True, inline="always")
def coupled(i, j, role, pos_m, normal_m, behind_m):
    """False when particles i and j lie on opposite sides of a thin solid: their PPE pair
    is then an extrapolation, as for a dummy (module docstring). Symmetric in i, j."""
    fi = (role[i] & FACING) != 0
    fj = (role[j] & FACING) != 0
    if fi and fj:
        return normal_m[i, 0] * normal_m[j, 0] + normal_m[i, 1] * normal_m[j, 1] >= 0.0
    dx = pos_m[j, 0] - pos_m[i, 0]
    dy = pos_m[j, 1] - pos_m[i, 1]
    if fj:
        return -(dx * normal_m[j, 0] + dy * normal_m[j, 1]) > -behind_m
    if fi:
        return dx * normal_m[i, 0] + dy * normal_m[i, 1] > -behind_m
    return True


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def _fill_rows(pos_m, density, role, normal_m, mover, unknown, surface, ptr, idx, re_m, behind_m,
               model, scale, diag_extra, virtual_a, fluid_density, g_x, g_y, wall_acc, hydrostatic,
               near_m, slot_cols, slot_vals, counts, diag, near_cols, near_vals, near_counts, near_diag,
               wall_source):
    """Row u of every unknown i, written into i's slots of the neighbour list
    (slot_cols/slot_vals[ptr[i]:], counts[u] of them): the off-diagonal columns in
    ascending order with their values -c_ij, c_ij rounded to single precision first and
    the diagonal diag[u] summed from the rounded values (so each row of the stored
    Laplacian still sums to its Dirichlet and compressibility terms exactly);
    wall_source[u] the extrapolated dummies' known part (module docstring); virtual_a[i]
    (or length 0: none) the coefficient of a virtual neighbour held at p = 0.
    With near_m > 0, the same row of the smoother's matrix (near_*): the couplings of the
    pairs closer than near_m, the others' c_ij taken off its diagonal, so its rows keep
    the system's row sums (PressureSolver: the sparsified smoother)."""
    n = pos_m.shape[0]
    near2 = near_m * near_m
    re2 = re_m * re_m
    for i in prange(n):
        u = unknown[i]
        if u < 0:
            continue
        c = ptr[i]
        cn = ptr[i]
        d = diag_extra
        lumped = 0.0
        if virtual_a.shape[0] > 0:
            d += virtual_a[i] / density[i]
        extra = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if j == i:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            if r2 >= re2:   # beyond re (a third of the list's pairs): no coupling
                continue
            a = scale * laplacian_coefficient(model, np.sqrt(r2), re_m)
            if a == 0.0:
                continue
            if (role[j] & EXTRAPOLATED) != 0 or not coupled(i, j, role, pos_m, normal_m, behind_m):
                # p_j = p_i + rho_f (g - a_j).(r_j - r_i): the p_i terms cancel, the rest is known
                if hydrostatic:
                    gx = g_x - wall_acc[mover[j], 0]
                    gy = g_y - wall_acc[mover[j], 1]
                    extra += a * 2.0 * fluid_density / (density[i] + fluid_density) * (gx * dx + gy * dy)
                continue
            if unknown[j] < 0:
                continue
            cij = np.float32(a * 2.0 / (density[i] + density[j]))
            d += cij
            if not surface[i] and not surface[j]:
                slot_cols[c] = unknown[j]
                slot_vals[c] = -cij
                c += 1
                if near_m > 0.0:
                    if r2 < near2:
                        near_cols[cn] = unknown[j]
                        near_vals[cn] = -cij
                        cn += 1
                    else:
                        lumped += cij
        if d <= 0.0:
            d = 1.0   # a row coupled to nothing (a lone surface particle): p = b = 0
        counts[u] = c - ptr[i]
        diag[u] = d
        if near_m > 0.0:
            near_counts[u] = cn - ptr[i]
            near_diag[u] = d - lumped
        wall_source[u] = extra


@njit(parallel=True, cache=True)
def _compact(slot_cols, slot_vals, ptr, particle, indptr, indices, data):
    """The rows' entries moved from their particles' slots into CSR order (slice copies,
    which compile to vector moves: 3.5 times as fast as an element loop)."""
    for u in prange(particle.shape[0]):
        src = ptr[particle[u]]
        a, b = indptr[u], indptr[u + 1]
        indices[a:b] = slot_cols[src:src + b - a]
        data[a:b] = slot_vals[src:src + b - a]


def _compacted(diag, counts, slot_cols, slot_vals, ptr, particle) -> "SplitMatrix":
    indptr = np.zeros(diag.shape[0] + 1, np.int32)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(indptr[-1], np.int32)
    data = np.empty(indptr[-1], np.float32)
    _compact(slot_cols, slot_vals, ptr, particle, indptr, indices, data)
    return SplitMatrix(diag, indptr, indices, data)


@dataclass
class SplitMatrix:
    """A symmetric system matrix as the solver's kernels read it (kernels/sparse.py): its
    diagonal in double precision and its off-diagonal entries as CSR, values in single
    precision and indices in 32 bits (8 bytes an entry instead of 12: the products stream
    the matrix at every iteration)."""
    diag: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.diag.shape[0], self.diag.shape[0]

    @classmethod
    def from_scipy(cls, A) -> "SplitMatrix":
        A = sp.csr_matrix(A)
        off = sp.csr_matrix(A - sp.diags(A.diagonal()))
        off.eliminate_zeros()
        off.sort_indices()
        return cls(A.diagonal().astype(np.float64), off.indptr.astype(np.int32),
                   off.indices.astype(np.int32), off.data.astype(np.float32))

    def to_scipy(self) -> sp.csr_matrix:
        """The matrix in double precision (scipy CSR), diagonal included."""
        off = sp.csr_matrix((self.data.astype(np.float64), self.indices, self.indptr), shape=self.shape)
        return sp.csr_matrix(off + sp.diags(self.diag))


@dataclass
class PPE:
    """One assembled system: A p = b over the unknowns; unknown[i] is particle i's row
    (-1 for a dummy); surface the particles held at p = 0; smoother the matrix the
    V-cycle smooths with on the finest level (`matrix` itself, or its sparsified form)."""
    matrix: SplitMatrix
    b: np.ndarray
    unknown: np.ndarray
    surface: np.ndarray
    smoother: SplitMatrix

    @property
    def A(self) -> sp.csr_matrix:
        """The matrix as scipy CSR in double precision."""
        return self.matrix.to_scipy()


def assemble_ppe(s, role, surface, source, ptr, idx, re_m: float, model: int, scale: float,
                 diag_extra: float, fluid_density_kg_m3: float, gravity_m_s2, wall_acc_m_s2,
                 hydrostatic: bool, spacing_m: float, virtual_a: np.ndarray | None = None,
                 smoother_radius_m: float = math.inf) -> PPE:
    """Build the PPE (module docstring) in one pass over the neighbour list.

    Every particle with an UNKNOWN role has a row, so the system keeps its size and
    ordering from step to step (a preconditioner can serve several steps). A surface
    particle's row is its diagonal alone with a zero right-hand side (p = 0), and its
    column is left out of the other rows, so the matrix stays symmetric.
    source: (N,) the source stage's b_i; model, scale: the Laplacian model's code and
    factor (scheme.py); wall_acc_m_s2: (movers, 2) the acceleration of each moving
    boundary (state.MOVER_* rows), for its dummies' extrapolation; virtual_a: (N,) the
    pair coefficient a of each particle's virtual neighbour at p = 0 (scheme.py: space
    potential particles; c = a / rho_i on the diagonal), or None for none;
    smoother_radius_m: below re_m, the smoother's matrix keeps only the pairs closer
    than this (PPE.smoother; _fill_rows).
    """
    solved = (role & UNKNOWN) != 0
    particle = np.flatnonzero(solved)
    unknown = np.full(role.shape[0], -1, np.int64)
    nu = particle.shape[0]
    unknown[particle] = np.arange(nu)
    sparsified = smoother_radius_m < re_m
    slots = idx.shape[0]
    slot_cols, slot_vals = np.empty(slots, np.int32), np.empty(slots, np.float32)
    near_cols = np.empty(slots if sparsified else 0, np.int32)
    near_vals = np.empty(slots if sparsified else 0, np.float32)
    counts, near_counts = np.empty(nu, np.int64), np.empty(nu if sparsified else 0, np.int64)
    diag, near_diag = np.empty(nu), np.empty(nu if sparsified else 0)
    wall_source = np.empty(nu)
    if virtual_a is None:
        virtual_a = np.zeros(0)
    _fill_rows(s.pos_m, s.density_kg_m3, role, s.normal_m, s.mover, unknown, surface, ptr, idx,
               re_m, BEHIND_FACE_D * spacing_m, model, scale, diag_extra, virtual_a, fluid_density_kg_m3,
               gravity_m_s2[0], gravity_m_s2[1], wall_acc_m_s2, hydrostatic,
               smoother_radius_m if sparsified else 0.0, slot_cols, slot_vals, counts, diag,
               near_cols, near_vals, near_counts, near_diag, wall_source)
    matrix = _compacted(diag, counts, slot_cols, slot_vals, ptr, particle)
    smoother = _compacted(near_diag, near_counts, near_cols, near_vals, ptr, particle) if sparsified else matrix
    inner = ~surface[solved]
    b = np.where(inner, source[solved] + wall_source, 0.0)
    return PPE(matrix, b, unknown, surface, smoother)


@dataclass
class SolveResult:
    pressure: np.ndarray
    iterations: int
    residual: float


class _Csr:
    """A prolongator or restriction as plain CSR arrays for the numba kernels (single
    precision values, 32-bit indices)."""

    def __init__(self, M):
        M = sp.csr_matrix(M)
        M.sort_indices()
        self.indptr = M.indptr.astype(np.int32)
        self.indices = M.indices.astype(np.int32)
        self.data = M.data.astype(np.float32)
        self.shape = M.shape

    def matvec(self, x):
        out = np.empty(self.shape[0])
        csr_matvec(self.indptr, self.indices, self.data, x, out)
        return out


def smoothed_aggregation(A, strength: float, max_coarse: int = 400, omega: float = 4.0 / 3.0):
    """The levels of a smoothed-aggregation hierarchy for the SPD matrix A (CSR), as
    pyamg's smoothed_aggregation_solver builds it for a scalar problem (constant near
    null space, Jacobi-smoothed prolongator with the Gershgorin row weights), but kept
    in CSR throughout: pyamg's BSR path adds the coarse levels' duplicates in a Python
    loop (scipy's bsr sum_duplicates), 0.17 s of a 0.25 s build at d = 2.5 mm.

    Per level: the strength graph (|a_ij| >= strength sqrt(a_ii a_jj)), standard
    aggregation on it, the tentative prolongator T (the level's candidate B, the constant
    on the finest level, on each aggregate, normalised; the norms are the next level's
    B), P = (I - omega D^-1 A) T with D the row sums of |A|, and the Galerkin product
    P^T A P as the next level. Returns (matrices, prolongators)."""
    from pyamg.aggregation import standard_aggregation
    from pyamg.strength import symmetric_strength_of_connection
    matrices, prolongators = [sp.csr_matrix(A)], []
    candidate = np.ones(A.shape[0])
    while matrices[-1].shape[0] > max_coarse:
        A = matrices[-1]
        aggregates = sp.csr_matrix(standard_aggregation(symmetric_strength_of_connection(A, strength))[0])
        coarse = aggregates.shape[1]
        if aggregates.nnz == 0 or coarse >= A.shape[0]:   # no strong coupling left
            break
        norm = np.sqrt(aggregates.T @ candidate ** 2)
        T = sp.diags(candidate) @ aggregates @ sp.diags(1.0 / norm)
        candidate = norm
        weight = omega / np.asarray(abs(A).sum(axis=1)).ravel()
        P = sp.csr_matrix(T - sp.diags(weight) @ spgemm(A, sp.csr_matrix(T)))
        matrices.append(spgemm(P.T.tocsr(), spgemm(A, P), sort_rows=True))
        prolongators.append(P)
    return matrices, prolongators


class AMGPreconditioner:
    """A symmetric V-cycle on a smoothed-aggregation hierarchy (`smoothed_aggregation`),
    run by numba.

    The hierarchy is built from one matrix and may precondition the matrices of
    the next steps (same size and ordering): CG stays exact, it only needs a few
    more iterations as the particles drift from the configuration it was built on.
    Smoothing is one damped Jacobi sweep (omega = 2/3) before and one after, parallel
    and symmetric, so the cycle is a valid CG preconditioner. strength: the threshold
    theta of the strength of connection (|a_ij| >= theta sqrt(a_ii a_jj)); aggregates
    grow along the strong couplings only, so theta = 0 on the wide MPS stencil (some 28
    neighbours a row) makes aggregates of about 30 particles, a coarse level too coarse
    for the V-cycle to help much. Every level is stored in single precision (the cycle
    only preconditions).
    """

    omega = 2.0 / 3.0

    def __init__(self, A, strength: float = 0.0):
        matrices, prolongators = smoothed_aggregation(A, strength)
        self.size = A.shape[0]
        # the finest level smooths with the matrix passed to each call; the coarser ones
        # are kept
        self.A = [None, *(SplitMatrix.from_scipy(M) for M in matrices[1:])]
        self.P = [_Csr(P) for P in prolongators]
        self.R = [_Csr(P.T) for P in prolongators]
        self.coarse_inv = _coarse_inverse(matrices[-1].toarray())
        self.levels = len(matrices)

    def _cycle(self, level: int, A: SplitMatrix, b):
        if level == self.levels - 1:
            return self.coarse_inv @ b
        x, r, out = np.empty_like(b), np.empty_like(b), np.empty_like(b)
        split_smooth_from_zero(A.diag, A.indptr, A.indices, A.data, self.omega, b / A.diag, x, r)
        R, P = self.R[level], self.P[level]
        coarse = self._cycle(level + 1, self.A[level + 1], R.matvec(r))
        csr_matvec_add(P.indptr, P.indices, P.data, coarse, x)
        split_jacobi(A.diag, A.indptr, A.indices, A.data, self.omega, b, x, out)
        return out

    def __call__(self, r, fine: SplitMatrix):
        """The V-cycle applied to r; fine: the finest level's matrix for the smoothing
        (the system being solved, or its sparsified smoother: PPE.smoother)."""
        return self._cycle(0, fine, r)


def _coarse_inverse(A):
    """The inverse of the coarsest level's (dense, symmetric) matrix: through Cholesky,
    or where it is only semi-definite (no Dirichlet row and no compressibility: a closed
    box full of fluid) its pseudo-inverse."""
    try:
        L = np.linalg.cholesky(A)
        pivots = np.diag(L) ** 2
        if pivots.min() > 1e-10 * pivots.max():   # round-off lets a singular one through
            L_inv = np.linalg.inv(L)
            return L_inv.T @ L_inv
    except np.linalg.LinAlgError:
        pass
    w, V = np.linalg.eigh(A)
    keep = np.abs(w) > 1e-12 * np.abs(w).max()
    return (V[:, keep] / w[keep]) @ V[:, keep].T


def pcg(A: SplitMatrix, b, x0, precondition, rtol: float, max_iterations: int):
    """Preconditioned conjugate gradients to ||b - A x|| <= rtol ||b||.

    Returns (x, iterations, relative residual, converged)."""
    nb = float(np.linalg.norm(b))
    x = x0.copy()
    r = np.empty_like(b)
    split_residual(A.diag, A.indptr, A.indices, A.data, b, x, r)
    target = rtol * nb
    rn = float(np.linalg.norm(r))
    if rn <= target:
        return x, 0, rn / nb, True
    z = precondition(r)
    p = z.copy()
    rz = dot(r, z)
    Ap = np.empty_like(b)
    for k in range(1, max_iterations + 1):
        alpha = rz / split_matvec_dot(A.diag, A.indptr, A.indices, A.data, p, Ap)
        rn = math.sqrt(cg_step(alpha, p, Ap, x, r))
        if rn <= target:
            return x, k, rn / nb, True
        if not math.isfinite(rn):
            return x, k, rn, False
        z = precondition(r)
        rz_new = dot(r, z)
        cg_direction(rz_new / rz, z, p)
        rz = rz_new
    return x, max_iterations, rn / nb, False


class PressureSolver:
    """Solves the PPE each step; keeps the AMG hierarchy until `invalidate()`.

    method: "cg_amg" (CG with the reused V-cycle above), "cg_jacobi" (CG with
    diagonal scaling) or "direct" (sparse LU). The hierarchy is rebuilt when the
    system changes size or ordering (the caller invalidates it after re-sorting
    particles), or when CG needs more than `rebuild_factor` times the iterations it
    took right after the last build.
    """

    def __init__(self, method: str, rtol: float, max_iterations: int, rebuild_factor: float = 2.0,
                 initial_guess: str = "previous", amg_strength: float = 0.0,
                 smoother_radius_m: float = math.inf):
        if method not in ("cg_amg", "cg_jacobi", "direct"):
            raise ValueError(f"unknown solver method {method!r}")
        self.method = method
        self.initial_guess = initial_guess
        self.amg_strength = amg_strength
        self.smoother_radius_m = smoother_radius_m   # assemble_ppe's smoother_radius_m
        self.history: list[np.ndarray] = []   # "extrapolated": the last two solutions since invalidate()
        self.rtol = rtol
        self.max_iterations = max_iterations
        self.rebuild_factor = rebuild_factor
        self.preconditioner = None
        self.fresh_iterations = 0
        self.builds = 0

    def invalidate(self) -> None:
        """Forget the hierarchy and the solution history (the system's size or order changed)."""
        self.preconditioner = None
        self.history = []

    def guess(self, x0: np.ndarray) -> np.ndarray:
        """The CG start: x0 (the last pressures as the step passes them), or with
        initial_guess = "extrapolated" the linear extrapolation 2 p^n - p^(n-1) of the last
        two solutions, once there are two since the last invalidate()."""
        if self.initial_guess == "extrapolated" and len(self.history) == 2 and self.history[0].shape == x0.shape:
            return 2.0 * self.history[1] - self.history[0]
        return x0

    def solve(self, A, b, x0, smoother: SplitMatrix | None = None) -> SolveResult:
        """Solve A p = b from the warm start x0; raise PressureSolveError if it fails.
        A: a SplitMatrix (assemble_ppe's) or a scipy sparse matrix; smoother: the matrix
        the V-cycle smooths with on its finest level (PPE.smoother; by default A)."""
        if not isinstance(A, SplitMatrix):
            A = SplitMatrix.from_scipy(A)
        fine = A if smoother is None else smoother
        nb = float(np.linalg.norm(b))
        if A.shape[0] == 0 or nb == 0.0:
            return SolveResult(np.zeros(A.shape[0]), 0, 0.0)
        if self.method == "direct":
            S = A.to_scipy()
            x = spla.spsolve(S.tocsc(), b, permc_spec="MMD_AT_PLUS_A")
            return SolveResult(x, 1, float(np.linalg.norm(b - S @ x) / nb))
        x0 = self.guess(x0)
        if self.method == "cg_jacobi":
            x, it, res, ok = pcg(A, b, x0, lambda r: r / A.diag, self.rtol, self.max_iterations)
        else:
            fresh = self.preconditioner is None or self.preconditioner.size != A.shape[0]
            if fresh:
                self.preconditioner = AMGPreconditioner(A.to_scipy(), strength=self.amg_strength)
                self.builds += 1
            M = self.preconditioner
            x, it, res, ok = pcg(A, b, x0, lambda r: M(r, fine), self.rtol, self.max_iterations)
            if fresh:
                self.fresh_iterations = it
            elif it > self.rebuild_factor * max(self.fresh_iterations, 5):
                self.invalidate()
        if self.initial_guess == "extrapolated":
            self.history = [*self.history[-1:], x]
        if not ok:
            raise PressureSolveError(
                f"pressure solve ({self.method}) did not converge in {self.max_iterations} "
                f"iterations (relative residual {res:.2e} > {self.rtol:.1e})")
        return SolveResult(x, it, res)
