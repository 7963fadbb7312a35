"""The operator that is solved: the assembled PPE, its CSR fill, the solvers, and the
small kernels of the step (collision, neighbourhood minimum, viscous term, SPS strain rate)."""
import numpy as np
import pytest
import scipy.sparse as sp

from mpsfloe.config import load_case
from mpsfloe.kernels.collision import collide, dynamic_stabilisation
from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import (lattice_constants, neighborhood_minimum, number_density,
                                       strain_rate_magnitude, viscous_gravity_acceleration, weight)
from mpsfloe.pressure import (AMGPreconditioner, PressureSolver, _coarse_inverse, assemble_ppe, pcg,
                              smoothed_aggregation)
from mpsfloe.simulation import Simulation
from mpsfloe.state import (DUMMY, FACING, FLUID, INFLOW_WALL, MOVES, THIN_WALL, UNKNOWN, WALL,
                           Particles, roles)


def _system(case_name, overrides=(), dt_s=1e-3, smoother_radius_m=np.inf):
    """A case's PPE at its start with the standard scheme (the surface flag's Dirichlet rows,
    the square lattice): (simulation, roles, PPE)."""
    case, _ = load_case(case_name, ['mps.scheme="standard"', *overrides])
    sim = Simulation(case)
    s, nl, sc, m = sim.particles, sim.nlist, sim.scheme, sim.model
    role = roles(s.kind)
    s.number_density = number_density(s.pos_m, nl.ptr, nl.idx, m.re_nd_m)
    surface = sc.surface.detect(s, role, nl)
    lap = sc.laplacian
    ppe = assemble_ppe(s, role, surface, sc.source.rhs(s, role, nl, dt_s), nl.ptr, nl.idx, lap.re_m,
                       lap.code, lap.scale, lap.compressibility_1_Pa / dt_s ** 2,
                       m.fluid_density_kg_m3, m.gravity_m_s2, np.zeros((3, 2)), lap.hydrostatic,
                       m.spacing_m, smoother_radius_m=smoother_radius_m)
    return sim, role, ppe


@pytest.fixture(scope="module")
def tank():
    return _system("hydrostatic", ["particles.spacing_m=0.025"])


def test_the_default_schemes_system_as_the_step_builds_it():
    """The PPE the step itself assembles (step.free_surface and step.pressure_system) under
    the default scheme (refined: space potential particles, no flagged surface rows, the
    mixed source, the dummies' hydrostatic extrapolation) for the tank at rest at d = 2.5 cm:
    symmetric to round-off and positive definite, and every row sums to the compressibility
    term kappa / dt^2 plus its space potential particle's coefficient a_s / rho_i (zero
    where the neighbourhood is full): a dummy's coupling cancels in its extrapolation, so it
    adds nothing to the diagonal, and only the virtual neighbour at p = 0 does."""
    from mpsfloe.step import free_surface, pressure_system
    case, _ = load_case("hydrostatic", ["particles.spacing_m=0.025"])
    assert case.mps.scheme == "refined"
    sim = Simulation(case)
    s, nl, m = sim.particles, sim.nlist, sim.model
    role = roles(s.kind)
    surface, virtual = free_surface(s, role, sim.scheme, m, nl)
    assert virtual is not None and not surface.any() and (virtual.laplacian_a > 0).sum() > 20
    dt = 1e-3
    ppe = pressure_system(s, role, surface, virtual, sim.scheme, m, nl, dt)
    A = ppe.A
    assert abs(A - A.T).max() <= 1e-12 * abs(A).max()
    assert np.linalg.eigvalsh(A.toarray()).min() > 0
    solved = np.flatnonzero(ppe.unknown >= 0)
    kappa = sim.scheme.laplacian.compressibility_1_Pa / (m.position_weight * dt ** 2)
    expected = kappa + virtual.laplacian_a[solved] / s.density_kg_m3[solved]
    row_sums = np.asarray(A.sum(axis=1)).ravel()
    assert row_sums == pytest.approx(expected, rel=1e-9, abs=1e-9 * A.diagonal().max())


def test_ppe_is_symmetric_positive_definite(tank):
    _, _, ppe = tank
    A = ppe.A
    assert abs(A - A.T).max() <= 1e-12 * abs(A).max()
    eig = np.linalg.eigvalsh(A.toarray())
    assert eig.min() > 0.0


def test_surface_row_is_its_diagonal_alone(tank):
    sim, role, ppe = tank
    A = ppe.A.tocsr()
    rows = ppe.unknown[ppe.surface & (ppe.unknown >= 0)]
    assert rows.size > 10
    for r in rows:
        cols = A.indices[A.indptr[r]:A.indptr[r + 1]]
        assert cols.tolist() == [r]
        assert ppe.b[r] == 0.0
    # and no other row has a surface particle's column
    surf_cols = set(rows.tolist())
    off = A.copy()
    off.setdiag(0)
    off.eliminate_zeros()
    assert not (set(off.indices.tolist()) & surf_cols)


def test_dummy_term_is_the_hydrostatic_extrapolation(tank):
    """b of a bed wall row minus its source is sum_j c_ij rho g (y_j - y_i)... i.e. the
    extrapolation p_j = p_i + rho g (y_i - y_j) of every dummy j, moved to the right."""
    sim, role, ppe = tank
    s, m, lap = sim.particles, sim.model, sim.scheme.laplacian
    source = sim.scheme.source.rhs(s, role, sim.nlist, 1e-3)
    wall = np.flatnonzero((s.kind == WALL) & ~ppe.surface & (s.pos_m[:, 1] < 0))
    assert wall.size > 5
    dummies = np.flatnonzero(s.kind == DUMMY)
    g = -m.gravity_m_s2[1]
    for i in wall[:20]:
        r = np.hypot(*(s.pos_m[dummies] - s.pos_m[i]).T)
        w = np.array([weight(x, lap.re_m) for x in r])
        expected = (lap.scale * w * (-g) * (s.pos_m[dummies, 1] - s.pos_m[i, 1])).sum()
        assert ppe.b[ppe.unknown[i]] - source[i] == pytest.approx(expected, rel=1e-12, abs=1e-9)


def test_three_solvers_agree(tank):
    _, _, ppe = tank
    x = {}
    for method in ("cg_amg", "cg_jacobi", "direct"):
        solver = PressureSolver(method, 1e-10, 5000)
        x[method] = solver.solve(ppe.A, ppe.b, np.zeros(ppe.A.shape[0])).pressure
    scale = np.abs(x["direct"]).max()
    assert np.abs(x["cg_amg"] - x["direct"]).max() < 1e-7 * scale
    assert np.abs(x["cg_jacobi"] - x["direct"]).max() < 1e-7 * scale


def test_smoothed_aggregation_is_pyamgs_hierarchy():
    """The CSR build (pressure.smoothed_aggregation) gives pyamg's smoothed-aggregation
    hierarchy for a scalar problem (constant candidate, Jacobi-smoothed prolongator with
    local weights): with every coupling strong, the same prolongators and Galerkin
    matrices level for level; with a threshold, the same first level (on the coarser
    ones pyamg's BSR products keep explicit zeros that count as couplings, so its
    aggregates there may differ)."""
    import pyamg
    A = pyamg.gallery.poisson((60, 60), format="csr")
    for theta, compared in ((0.0, 3), (0.1, 1)):
        ml = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=400,
                                               strength=("symmetric", {"theta": theta}),
                                               improve_candidates=None,
                                               smooth=("jacobi", {"weighting": "local"}))
        matrices, prolongators = smoothed_aggregation(A, theta)
        assert len(matrices) == len(ml.levels) == 3
        for M, P, lv in list(zip(matrices, prolongators + [None], ml.levels))[:compared]:
            assert abs(M - lv.A).max() < 1e-12 * abs(lv.A).max()
            if P is not None:
                assert abs(P - lv.P).max() < 1e-12


@pytest.mark.parametrize("sort_rows", [False, True])
def test_parallel_sparse_product_is_scipys_to_the_bit(sort_rows):
    """kernels/sparse.spgemm, the hierarchy's products in parallel, gives scipy's product
    exactly: the same values to the bit (the same sums in the same order), exact zeros
    dropped as scipy drops them, each row's columns ascending with sort_rows (as scipy's
    C = P^T (A P), converted from CSC, has them); on a random A with its rows' entries
    shuffled (the sums' order is A's stored order) and a B with stored zeros."""
    from mpsfloe.kernels.sparse import spgemm
    rng = np.random.default_rng(3)
    A = sp.random(300, 200, density=0.05, random_state=rng, format="csr")
    B = sp.random(200, 150, density=0.05, random_state=rng, format="csr")
    B.data = np.round(B.data * 4) - 2.0   # stored exact zeros among them: some entries of A B are 0
    A.has_sorted_indices = False
    perm = rng.permutation(A.indices.shape[0])   # each row's entries in a shuffled order
    for i in range(A.shape[0]):
        lo, hi = A.indptr[i], A.indptr[i + 1]
        order = lo + np.argsort(perm[lo:hi])
        A.indices[lo:hi], A.data[lo:hi] = A.indices[order].copy(), A.data[order].copy()
    ref = A @ B
    mine = spgemm(A, B, sort_rows=sort_rows, chunks=7)
    assert mine.nnz == ref.nnz and not (mine.data == 0).any()
    if sort_rows:
        ref.sort_indices()
        assert np.array_equal(mine.indptr, ref.indptr) and np.array_equal(mine.indices, ref.indices)
        assert np.array_equal(mine.data, ref.data)
    else:
        assert abs(mine - ref).max() == 0.0


def test_strength_threshold_cuts_the_iterations_on_an_mps_ppe():
    """On the sloshing box's PPE (1,482 unknowns, d = 1 cm) a strength threshold of 0.05
    (solver.amg_strength's default) aggregates along the nearest lattice neighbours and CG
    needs markedly fewer iterations than with every coupling strong (theta = 0: measured
    6 against 10 here, 11.8 against 21.1 a step in the reference dam break)."""
    _, _, ppe = _system("sloshing")
    iterations = {}
    for theta in (0.0, 0.05):
        M = AMGPreconditioner(ppe.A, strength=theta)
        assert M.levels >= 2
        iterations[theta] = pcg(ppe.matrix, ppe.b, np.zeros(ppe.A.shape[0]), lambda r: M(r, ppe.matrix),
                                1e-8, 500)[1]
    assert iterations[0.05] <= 0.75 * iterations[0.0]


def test_sparsified_smoother_keeps_the_near_pairs_and_the_row_sums():
    """PPE.smoother (solver.smoother_radius_d = 1.5): symmetric, only the pairs closer than
    1.5 d off the diagonal (of the 28 couplings of an interior row, the nearest 8), every
    row summing to the system's row; CG preconditioned through it reaches the same
    pressure as the direct solve."""
    d = 0.01
    sim, _, ppe = _system("sloshing", smoother_radius_m=1.5 * d)
    A, S = ppe.A, ppe.smoother.to_scipy()
    assert abs(S - S.T).max() == 0.0
    np.testing.assert_allclose(np.asarray(S.sum(axis=1)).ravel(), np.asarray(A.sum(axis=1)).ravel(),
                               rtol=0, atol=1e-9 * A.diagonal().max())
    off = (S - sp.diags(S.diagonal())).tocoo()
    particle = np.flatnonzero(ppe.unknown >= 0)
    pos = sim.particles.pos_m
    r = np.hypot(*(pos[particle[off.row]] - pos[particle[off.col]]).T)
    assert r.max() < 1.5 * d
    per_row = np.diff(S.indptr) - 1
    assert np.median(per_row[per_row > 0]) == 8
    direct = PressureSolver("direct", 1e-10, 1).solve(ppe.matrix, ppe.b, np.zeros(A.shape[0])).pressure
    solver = PressureSolver("cg_amg", 1e-10, 500, amg_strength=0.05)
    p = solver.solve(ppe.matrix, ppe.b, np.zeros(A.shape[0]), ppe.smoother).pressure
    assert np.abs(p - direct).max() < 1e-7 * np.abs(direct).max()


def test_coarse_inverse_of_a_semi_definite_level_is_its_pseudo_inverse():
    """A closed box full of fluid without compressibility has a singular PPE (the constant
    in its null space): the coarsest level is inverted through its pseudo-inverse."""
    import pyamg
    L = pyamg.gallery.poisson((6, 6), format="csr").toarray()
    L -= np.diag(L.sum(axis=1))   # the Neumann Laplacian: rows sum to zero
    np.testing.assert_allclose(_coarse_inverse(L), np.linalg.pinv(L), atol=1e-12)
    spd = L + np.eye(36)
    np.testing.assert_allclose(_coarse_inverse(spd), np.linalg.inv(spd), atol=1e-12)


def test_extrapolated_guess_is_linear_in_the_last_two_solutions_and_forgotten_at_a_rebuild(tank):
    """solver.initial_guess = "extrapolated": after two solves of b and 2 b the start of the
    third is 2 x(2b) - x(b) = 3 x(b), which solves 3 b at once (0 iterations); a rebuild
    (invalidate) forgets the history, and the passed start is used again."""
    _, _, ppe = tank
    solver = PressureSolver("cg_amg", 1e-8, 5000, initial_guess="extrapolated")
    zero = np.zeros(ppe.A.shape[0])
    x1 = solver.solve(ppe.A, ppe.b, zero).pressure
    solver.solve(ppe.A, 2.0 * ppe.b, zero)
    np.testing.assert_allclose(solver.guess(zero), 3.0 * x1, rtol=1e-6, atol=1e-6 * np.abs(x1).max())
    assert solver.solve(ppe.A, 3.0 * ppe.b, zero).iterations <= 1
    solver.invalidate()
    assert solver.guess(zero) is zero
    assert PressureSolver("cg_amg", 1e-8, 5000).guess(zero) is zero    # "previous": as passed


def _reference_matrix(pos, role, unknown, surface, re_m, scale, density):
    """The PPE matrix by a plain double loop (no thin walls, no compressibility), each
    c_ij rounded to single precision as the assembly stores it (pressure._fill_rows)."""
    n = int(unknown.max()) + 1
    A = np.zeros((n, n))
    for i in np.flatnonzero(unknown >= 0):
        u = unknown[i]
        for j in range(len(pos)):
            if j == i:
                continue
            w = weight(np.hypot(*(pos[j] - pos[i])), re_m)
            if w == 0.0 or unknown[j] < 0:
                continue
            c = float(np.float32(scale * w * 2.0 / (density[i] + density[j])))
            A[u, u] += c
            if not surface[i] and not surface[j]:
                A[u, unknown[j]] -= c
    return A


def test_csr_fill_for_coincident_and_exactly_re_pairs():
    """Pairs at r = 0 and r = re have weight 0 and get no entry, and no slot of the CSR
    arrays is left unwritten: the matrix equals a plain double loop's, each row's diagonal
    the sum of its (single-precision) couplings."""
    d = 0.01
    re = 3.1 * d
    g = np.arange(6) * d
    X, Y = np.meshgrid(g, g)
    pos = np.column_stack([X.ravel(), Y.ravel()])
    pos = np.vstack([pos, pos[7], pos[8] + [re, 0.0], pos[14] + [0.0, re]])  # coincident, exactly re
    n = len(pos)
    s = Particles.from_arrays(pos, np.full(n, FLUID), np.full(n, 1000.0))
    role = roles(s.kind)
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, re + 0.6 * d, 0.6 * d)
    nl.build(pos)
    surface = np.zeros(n, bool)
    surface[:3] = True
    n0, lam = lattice_constants(3.1)
    scale = 4.0 / (lam * d * d * n0)
    ppe = assemble_ppe(s, role, surface, np.zeros(n), nl.ptr, nl.idx, re, 0, scale, 0.0, 1000.0,
                       np.array([0.0, -9.81]), np.zeros((3, 2)), True, d)
    A = ppe.A
    assert A.nnz == A.indptr[-1]
    assert ((A.indices >= 0) & (A.indices < n)).all()
    for r in range(n):                       # columns strictly ascending in every row
        assert (np.diff(A.indices[A.indptr[r]:A.indptr[r + 1]]) > 0).all()
    ref = _reference_matrix(pos, role, ppe.unknown, surface, re, scale, s.density_kg_m3)
    assert np.abs(A.toarray() - ref).max() < 1e-13 * np.abs(ref).max()


def test_collision_conserves_momentum_and_restitutes():
    d = 0.01
    pos = np.array([[0.0, 0.0], [0.4 * d, 0.1 * d]])
    vel = np.array([[0.3, 0.05], [-0.1, 0.0]])
    rho = np.array([1000.0, 910.0])
    kind = np.array([FLUID, FLUID], np.int8)
    ptr = np.array([0, 1, 2])
    idx = np.array([1, 0])
    e = 0.2
    out = collide(pos, vel, rho, roles(kind), np.full(2, -1, np.int32), ptr, idx, 0.5 * d, e)
    assert np.abs((rho[:, None] * out).sum(0) - (rho[:, None] * vel).sum(0)).max() < 1e-12
    n = (pos[1] - pos[0]) / np.hypot(*(pos[1] - pos[0]))
    before = (vel[0] - vel[1]) @ n
    after = (out[0] - out[1]) @ n
    assert after == pytest.approx(-e * before, rel=1e-12)
    t = np.array([-n[1], n[0]])
    assert (out[0] - out[1]) @ t == pytest.approx((vel[0] - vel[1]) @ t, rel=1e-12)
    receding = collide(pos, -vel, rho, roles(kind), np.full(2, -1, np.int32), ptr, idx, 0.5 * d, e)
    assert np.array_equal(receding, -vel)


def test_dynamic_stabilisation_pushes_a_pair_to_its_distance_and_keeps_momentum():
    """DS (Tsuruta et al. 2013): a pair closer than d_DS ends exactly d_DS apart along its
    line, its mass-weighted centre fixed; a wall neighbour takes no share; a lattice at
    spacing d > d_DS is left as it is."""
    d, d_ds = 0.01, 0.8 * 0.01
    pos = np.array([[0.0, 0.0], [0.5 * d, 0.2 * d]])
    rho = np.array([1000.0, 910.0])
    ptr, idx = np.array([0, 1, 2]), np.array([1, 0])
    no_body = np.full(2, -1, np.int32)
    shift = dynamic_stabilisation(pos, rho, roles(np.array([FLUID, FLUID], np.int8)), no_body,
                                  ptr, idx, d_ds)
    after = pos + shift
    assert np.hypot(*(after[1] - after[0])) == pytest.approx(d_ds, rel=1e-12)
    assert np.abs((rho[:, None] * shift).sum(0)).max() < 1e-15      # momentum (shift / dt) kept
    e = (pos[1] - pos[0]) / np.hypot(*(pos[1] - pos[0]))
    assert abs(shift[0, 0] * e[1] - shift[0, 1] * e[0]) < 1e-15      # along the pair's line
    wall = dynamic_stabilisation(pos, rho, roles(np.array([FLUID, WALL], np.int8)), no_body,
                                 ptr, idx, d_ds)
    assert np.hypot(*(pos[1] - pos[0] - wall[0])) == pytest.approx(d_ds, rel=1e-12)
    assert not wall[1].any()
    g = (np.arange(12) * d)
    lattice = np.column_stack([np.repeat(g, 12), np.tile(g, 12)])
    nl = NeighborList((-d, -d), (0.13, 0.13), 2.1 * d + 0.6 * d, 0.6 * d)
    nl.build(lattice)
    kinds = np.full(len(lattice), FLUID, np.int8)
    assert not dynamic_stabilisation(lattice, np.full(len(lattice), 1000.0), roles(kinds),
                                     np.full(len(lattice), -1, np.int32), nl.ptr, nl.idx, d_ds).any()


def test_neighborhood_minimum_against_brute_force():
    rng = np.random.default_rng(3)
    d = 0.01
    pos = rng.uniform(0, 0.1, (300, 2))
    phi = rng.normal(size=300)
    kind = np.where(rng.uniform(size=300) < 0.2, DUMMY, FLUID).astype(np.int8)
    nl = NeighborList((-d, -d), (0.12, 0.12), 3.1 * d + 0.6 * d, 0.6 * d)
    nl.build(pos)
    got = neighborhood_minimum(pos, phi, nl.ptr, nl.idx, 2.1 * d, roles(kind))
    r = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    use = (r < 2.1 * d) & (kind[None, :] != DUMMY)
    expected = np.minimum(phi, np.where(use, phi[None, :], np.inf).min(axis=1))
    assert np.array_equal(got, expected)


def test_viscous_term_of_a_parabolic_shear_is_exact():
    """u = (a y^2, 0): nu lap u = (2 nu a, 0) exactly on the lattice, plus g."""
    d = 0.01
    g = np.arange(-10, 11) * d
    X, Y = np.meshgrid(g, g)
    pos = np.column_stack([X.ravel(), Y.ravel()])
    a, nu = 3.0, 1e-3
    vel = np.column_stack([a * pos[:, 1] ** 2, np.zeros(len(pos))])
    kind = np.full(len(pos), FLUID, np.int8)
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    n0, lam = lattice_constants(3.1)
    body = np.full(len(pos), -1, np.int32)
    rho = np.full(len(pos), 1000.0)
    acc = viscous_gravity_acceleration(pos, vel, roles(kind), body, rho, nl.ptr, nl.idx, 3.1 * d, n0,
                                       lam * d * d, nu, np.zeros(len(pos)), 1000.0, 0.0, -9.81)
    centre = np.hypot(pos[:, 0], pos[:, 1]) < 5 * d
    assert np.abs(acc[centre, 0] - 2 * nu * a).max() < 1e-9
    assert np.abs(acc[centre, 1] + 9.81).max() < 1e-9
    walls = roles(np.full(3, WALL, np.int8))
    assert not (walls & MOVES).any()
    # an eddy viscosity adds to the molecular one particle by particle
    nu_t = np.full(len(pos), 2e-3)
    acc = viscous_gravity_acceleration(pos, vel, roles(kind), body, rho, nl.ptr, nl.idx, 3.1 * d, n0,
                                       lam * d * d, nu, nu_t, 1000.0, 0.0, -9.81)
    assert np.abs(acc[centre, 0] - 2 * (nu + 2e-3) * a).max() < 1e-9


def _lattice():
    d = 0.01
    g = np.arange(-10, 11) * d
    X, Y = np.meshgrid(g, g)
    pos = np.column_stack([X.ravel(), Y.ravel()])
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 2.7 * d, 0.6 * d)
    nl.build(pos)
    return d, pos, nl, np.hypot(pos[:, 0], pos[:, 1]) < 6 * d


@pytest.mark.parametrize("a", [0.5, -3.0])
def test_sps_strain_rate_is_exact_for_a_uniform_shear_and_zero_for_a_rotation(a):
    """|S| = sqrt(2 S:S): a uniform shear u = (a y, 0) has |S| = |a|, so nu_t = (C_s Delta)^2 |a|;
    a rigid rotation u = (-W y, W x) has S = 0, so nu_t = 0 (on the ideal lattice, to round-off)."""
    d, pos, nl, centre = _lattice()
    kind = np.full(len(pos), FLUID, np.int8)
    body = np.full(len(pos), -1, np.int32)
    n0, _ = lattice_constants(2.1)
    shear = np.column_stack([a * pos[:, 1], np.zeros(len(pos))])
    s = strain_rate_magnitude(pos, shear, roles(kind), body, nl.ptr, nl.idx, 2.1 * d, n0)
    assert np.abs(s[centre] - abs(a)).max() < 1e-9
    spin = np.column_stack([-a * pos[:, 1], a * pos[:, 0]])
    s = strain_rate_magnitude(pos, spin, roles(kind), body, nl.ptr, nl.idx, 2.1 * d, n0)
    assert np.abs(s[centre]).max() < 1e-9
    # pure extension u = (a x, -a y): S = diag(a, -a), |S| = 2 |a|
    ext = np.column_stack([a * pos[:, 0], -a * pos[:, 1]])
    s = strain_rate_magnitude(pos, ext, roles(kind), body, nl.ptr, nl.idx, 2.1 * d, n0)
    assert np.abs(s[centre] - 2 * abs(a)).max() < 1e-9
    # body particles and walls get none
    kind[:5] = WALL
    body[5:10] = 0
    s = strain_rate_magnitude(pos, shear, roles(kind), body, nl.ptr, nl.idx, 2.1 * d, n0)
    assert not s[:10].any()


def test_sps_in_a_run_writes_nu_t_and_bad_constants_are_refused(tmp_path):
    """fluid.turbulence = "sps" fills turbulent_viscosity in the VTU (zero in water at rest
    with no shear; positive in the dam break), and the constant is checked."""
    import meshio
    from mpsfloe.cli import main
    from mpsfloe.config import CaseError
    out = tmp_path / "db"
    assert main(["run", "dam_break", "--out", str(out), "--quiet", "--no-report", "--set", "particles.spacing_m=0.02",
                 "--set", 'fluid.turbulence="sps"', "--end-time", "0.05"]) == 0
    last = sorted(out.glob("particles_*.vtu"))[-1]
    nu_t = meshio.read(last).point_data["turbulent_viscosity"]
    assert nu_t.max() > 0 and np.isfinite(nu_t).all()
    # (C_s d)^2 = 4e-6 m^2: a strain rate below 2,500 1/s (a squared length missing would give 0.2)
    assert nu_t.max() < 1e-2
    for bad in ("fluid.smagorinsky_constant=0.0", "fluid.smagorinsky_constant=0.6", 'fluid.turbulence="les"'):
        with pytest.raises(CaseError, match="fluid"):
            load_case("dam_break", [bad])


def test_thin_plate_is_coupled_only_to_its_wet_side():
    """plate_at_rest: the plate (4 d thick) is thin walls, the tank thick; no PPE entry
    joins particles across the plate (opposite faces, or water below and the dry top)."""
    sim, role, ppe = _system("plate_at_rest", ["particles.spacing_m=0.02"])
    s = sim.particles
    thin = s.kind == THIN_WALL
    assert thin.sum() > 0 and (role[thin] & FACING).all()
    assert (s.kind == WALL).sum() > 0
    plate = sim.case.solids[1]
    assert (s.pos_m[thin, 1] > plate.y_min_m).all() and (s.pos_m[thin, 1] < plate.y_max_m).all()
    A = ppe.A.tocoo()
    of_row = np.full(ppe.A.shape[0], -1)
    of_row[ppe.unknown[ppe.unknown >= 0]] = np.flatnonzero(ppe.unknown >= 0)
    i, j = of_row[A.row], of_row[A.col]
    off = i != j
    i, j = i[off], j[off]
    both = thin[i] & thin[j]
    assert ((s.normal_m[i[both]] * s.normal_m[j[both]]).sum(1) >= 0).all()
    top = s.normal_m[:, 1] > 0.5
    below = s.pos_m[:, 1] < plate.y_min_m
    assert not ((thin[j] & top[j] & below[i]) | (thin[i] & top[i] & below[j])).any()


def test_a_solid_thinner_than_two_wall_rows_is_warned_about():
    from mpsfloe.geometry import build_geometry
    case, _ = load_case("plate_at_rest", ["solids.1.y_min_m=0.29", "solids.1.y_max_m=0.32"])
    geo = build_geometry(case)
    assert any("solids.1 (structure) is thinner" in w for w in geo.warnings)
    case, _ = load_case("plate_at_rest")
    assert not any("thinner" in w for w in build_geometry(case).warnings)


def test_inflow_back_rows_are_dummies():
    """Only the block's front wall_rows rows are inflow walls (pressure solved, never
    surface); the rows behind are dummies moving with it."""
    case, _ = load_case("open_channel")
    sim = Simulation(case)
    s = sim.particles
    block = s.mover == 2
    x_s = case.inflow.x_m
    front = block & (s.pos_m[:, 0] > x_s - 2 * case.particles.spacing_m)
    assert (s.kind[front] == INFLOW_WALL).all()
    assert (s.kind[block & ~front] == DUMMY).all()
    assert ((roles(s.kind[block]) & UNKNOWN) != 0).sum() == front.sum()


def test_viscous_pair_forces_of_a_floe_and_its_fluid_sum_to_zero():
    """The viscous forces m_i (a_i - g) over a floe (s.g. 0.9) in a patch of water with
    random velocities and random SPS eddy viscosities sum to zero to round-off (no walls
    in reach): every pair force is equal and opposite, fluid-body pairs included, and the
    floe's share equals minus the water's."""
    rng = np.random.default_rng(3)
    d = 0.01
    g = np.arange(-12, 13) * d
    X, Y = np.meshgrid(g, g)
    pos = np.column_stack([X.ravel(), Y.ravel()]) + rng.normal(0, 0.05 * d, (len(g) ** 2, 2))
    kind = np.full(len(pos), FLUID, np.int8)
    body = np.full(len(pos), -1, np.int32)
    floe = (np.abs(pos[:, 0]) < 0.05) & (np.abs(pos[:, 1]) < 0.02)
    kind[floe], body[floe] = 5, 0        # state.BODY
    rho = np.where(floe, 900.0, 1000.0)
    vel = rng.normal(0, 0.1, pos.shape)
    nu_t = np.where(floe, 0.0, rng.uniform(0, 3e-5, len(pos)))
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    n0, lam = lattice_constants(3.1)
    acc = viscous_gravity_acceleration(pos, vel, roles(kind), body, rho, nl.ptr, nl.idx, 3.1 * d, n0,
                                       lam * d * d, 1e-6, nu_t, 1000.0, 0.0, -9.81)
    force = (rho * d * d)[:, None] * (acc - np.array([0.0, -9.81]))
    scale = np.abs(force).sum(axis=0)
    assert np.abs(force.sum(axis=0)).max() < 1e-12 * scale.max()
    on_floe = force[floe].sum(axis=0)
    assert np.abs(on_floe).max() > 1e-3 * scale.max()          # the floe is dragged at all
    assert np.allclose(on_floe, -force[~floe].sum(axis=0), rtol=1e-10, atol=0)


def test_sps_eddy_viscosity_of_a_uniform_shear_in_the_predictor():
    """The predictor's nu_t for u = (a y, 0) on the lattice is (C_s Delta)^2 |a| (C_s = 0.1,
    Delta = d), as the SPS model defines it, in the particles' turbulent_viscosity_m2_s."""
    from types import SimpleNamespace
    from mpsfloe.scheme import ExplicitPredictor
    d, pos, nl, centre = _lattice()
    a = 4.0
    kind = np.full(len(pos), FLUID, np.int8)
    s = Particles.from_arrays(pos, kind, np.full(len(pos), 1000.0),
                              vel_m_s=np.column_stack([a * pos[:, 1], np.zeros(len(pos))]))
    n0, lam = lattice_constants(2.1)
    model = SimpleNamespace(re_nd_m=2.1 * d, n0_nd=n0, re_lap_m=2.1 * d, n0_lap=n0, lambda_lap_m2=lam * d * d,
                            nu_m2_s=1e-6, fluid_density_kg_m3=1000.0, gravity_m_s2=np.array([0.0, -9.81]))
    predictor = ExplicitPredictor(model, 0.1 * 1.0 * d)
    predictor.acceleration(s, roles(kind), SimpleNamespace(ptr=nl.ptr, idx=nl.idx, near=nl))
    assert np.abs(s.turbulent_viscosity_m2_s[centre] - (0.1 * d) ** 2 * a).max() < 1e-15


def _poiseuille_profile(turbulence: bool, ny: int = 30, iterations: int = 8):
    """The steady plane Poiseuille flow driven by a body force g_x between walls at y = +-H
    (H = ny d, d = 1 mm, the walls' first rows at y = +-H and two more behind, at rest),
    under the step's viscous term: periodic in x (ghost columns copy the strip's velocities),
    so the flow is uniform in x and advection and pressure do no work. The operator is linear
    in the rows' speeds for a given nu_t, so the steady profile is solved for directly (its
    matrix column by column from the kernel), with nu_t from the profile and the solve
    repeated until the two agree (SPS). The analytic centreline speed U = g_x H^2 / (2 nu)
    is 1 cm/s (Re = U H / nu = 300, laminar). Returns (y, u, exact, nu_t) of the fluid rows."""
    d, nu = 1e-3, 1e-6
    H = ny * d
    g_x = 2 * nu * 0.01 / H ** 2
    cols = np.arange(-8, 9)
    rows = np.arange(-ny - 2, ny + 3)
    X, Y = np.meshgrid(cols * d, rows * d)
    pos = np.column_stack([X.ravel(), Y.ravel()])
    row = np.repeat(rows[:, None], len(cols), axis=1).ravel()
    kind = np.where(np.abs(row) >= ny, WALL, FLUID).astype(np.int8)
    body = np.full(len(pos), -1, np.int32)
    rho = np.full(len(pos), 1000.0)
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    n0, lam = lattice_constants(3.1)
    n0_g, _ = lattice_constants(2.1)
    role = roles(kind)
    fluid_rows = np.arange(-ny + 1, ny)
    col = np.repeat(cols[None, :], len(rows), axis=0).ravel()
    probe = np.flatnonzero((col == 0) & (kind == FLUID))

    def acceleration(u_rows, nu_t):
        vel = np.zeros_like(pos)
        fluid = kind == FLUID
        vel[fluid, 0] = u_rows[row[fluid] + ny - 1]
        return viscous_gravity_acceleration(pos, vel, role, body, rho, nl.ptr, nl.idx, 3.1 * d, n0,
                                            lam * d * d, nu, nu_t, 1000.0, g_x, 0.0)[probe, 0]

    u = np.zeros(len(fluid_rows))
    nu_t = np.zeros(len(pos))
    for _ in range(iterations if turbulence else 1):
        if turbulence:
            vel = np.zeros_like(pos)
            vel[kind == FLUID, 0] = u[row[kind == FLUID] + ny - 1]
            nu_t = (0.1 * d) ** 2 * strain_rate_magnitude(pos, vel, role, body, nl.ptr, nl.idx, 2.1 * d, n0_g)
        base = acceleration(np.zeros(len(fluid_rows)), nu_t)
        A = np.column_stack([acceleration(e, nu_t) - base for e in np.eye(len(fluid_rows))])
        u = np.linalg.solve(A, -base)
    y = fluid_rows * d
    return y, u, g_x / (2 * nu) * (H ** 2 - y ** 2), nu_t[probe]


def test_plane_poiseuille_flow_with_and_without_sps():
    """The steady plane Poiseuille profile (H = 30 d) within 2 % of the analytic one's centreline
    speed at every row, without SPS and with it. The MPS wall's no-slip lies about 0.2 d behind
    its first row (a first-order slip: 4.2, 2.0 and 1.35 % at H = 10, 20 and 30 d), hence the
    resolution. SPS slows the centreline by the analytic share of a laminar eddy viscosity:
    nu_t = (C_s d)^2 |du/dy| = eps_w nu |y| / H, eps_w = (C_s d)^2 2 U / (H nu), takes
    U (1 - 2 eps_w / 3) to first order (0.44 %), within a fifth."""
    y, u, exact, _ = _poiseuille_profile(False)
    y, u_sps, _, nu_t = _poiseuille_profile(True)
    for profile in (u, u_sps):
        err = np.abs(profile - exact).max() / exact.max()
        assert err < 0.02, f"profile off by {100 * err:.2f} % of the centreline speed"
    d, nu, H, U = 1e-3, 1e-6, 30e-3, exact.max()
    eps_w = (0.1 * d) ** 2 * 2 * U / (H * nu)
    centre = len(y) // 2
    slowing = 1 - u_sps[centre] / u[centre]
    assert slowing == pytest.approx(2 * eps_w / 3, rel=0.2)
    assert nu_t.max() == pytest.approx(eps_w * nu, rel=0.1)   # at the wall rows, (C_s d)^2 2U/H
