"""The neighbour list (kernels/neighbors.py): every pair within its radius at any cell
size, and the near rows: the pairs within the short kernels' radius plus the skin,
filtered from the full list."""
import numpy as np

from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import gradient_from_minimum, lattice_constants, number_density
from mpsfloe.state import DUMMY, FLUID, roles


def _cloud(n=400, seed=5, d=0.01):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 0.15, (n, 2)), rng


def test_rows_are_every_pair_within_the_radius_at_any_cell_size():
    """The full rows hold every pair closer than the list radius and no other, sorted by
    index, whether the cells are the radius (reach 1) or a half or a third of it, on a
    cloud that spans the grid's edges and has particles outside it (clamped to the edge
    cells)."""
    d = 0.01
    pos, rng = _cloud(600, seed=11)
    pos = np.vstack([pos, [[-0.05, 0.07], [0.3, 0.3], [0.149, -0.02]]])
    r = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(r, np.inf)
    for reach in (1, 2, 3):
        nl = NeighborList((-d, -d), (0.17, 0.17), 3.7 * d, 0.6 * d, near_radius_m=2.1 * d, reach=reach)
        order = np.argsort(nl.cells(pos), kind="stable")   # the re-sort's order
        for p in (pos, pos[order]):
            rp = r if p is pos else r[np.ix_(order, order)]
            nl.build(p)
            for i in range(len(p)):
                assert np.array_equal(nl.idx[nl.ptr[i]:nl.ptr[i + 1]], np.flatnonzero(rp[i] < 3.7 * d)), (reach, i)


def test_near_rows_are_the_pairs_within_their_radius_in_index_order():
    """Every pair closer than re_nd + skin and no other, each row sorted by index (as the
    full list's, which the PPE is assembled from); without a near radius, or with one
    that is not shorter, `near` is the full list itself."""
    d = 0.01
    pos, _ = _cloud()
    nl = NeighborList((-d, -d), (0.17, 0.17), 3.1 * d + 0.6 * d, 0.6 * d, near_radius_m=2.1 * d)
    nl.build(pos)
    r = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(r, np.inf)
    for i in range(len(pos)):
        row = nl.near.idx[nl.near.ptr[i]:nl.near.ptr[i + 1]]
        assert np.array_equal(row, np.flatnonzero(r[i] < 2.7 * d)), i
    assert nl.near.idx.size < 0.6 * nl.idx.size
    for near in (None, 3.1 * d):
        full = NeighborList((-d, -d), (0.17, 0.17), 3.7 * d, 0.6 * d, near_radius_m=near)
        full.build(pos)
        assert full.near.idx is full.idx and full.near.ptr is full.ptr


def test_the_short_kernels_give_the_same_on_the_near_rows():
    """Number density and the minimum-pressure gradient at re_nd read the same pairs
    from the near rows as from the full list: equal to round-off (the zero weights of
    the far pairs are simply not added)."""
    d = 0.01
    pos, rng = _cloud(900, seed=7)
    kind = np.where(rng.uniform(size=len(pos)) < 0.2, DUMMY, FLUID).astype(np.int8)
    nl = NeighborList((-d, -d), (0.17, 0.17), 3.1 * d + 0.6 * d, 0.6 * d, near_radius_m=2.1 * d)
    nl.build(pos)
    n_full = number_density(pos, nl.ptr, nl.idx, 2.1 * d)
    n_near = number_density(pos, nl.near.ptr, nl.near.idx, 2.1 * d)
    np.testing.assert_allclose(n_near, n_full, rtol=1e-13, atol=0)
    n0, _ = lattice_constants(2.1)
    p = 1000.0 + 100.0 * rng.normal(size=len(pos))
    none = np.zeros(0, bool)
    g_full = gradient_from_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind), True, none)
    g_near = gradient_from_minimum(pos, p, nl.near.ptr, nl.near.idx, 2.1 * d, n0, roles(kind), True, none)
    np.testing.assert_allclose(g_near, g_full, rtol=0, atol=1e-11 * np.abs(g_full).max())
