"""Cell-linked list and Verlet neighbour list (compressed rows).

The list holds, for each particle i, every j != i within `radius_m` at build time.
It is built with a skin (radius = largest kernel radius + skin) and stays valid
until some particle has moved more than skin/2 since the build (`needs_rebuild`).
Kernels recompute distances and apply their own radius.
"""
import numpy as np
from numba import njit, prange


@njit(cache=True)
def cell_index(pos_m, origin_m, cell_size_m, ncx, ncy):
    """Linear cell index of each particle (clamped to the grid)."""
    n = pos_m.shape[0]
    cell = np.empty(n, np.int64)
    for i in range(n):
        cx = int(np.floor((pos_m[i, 0] - origin_m[0]) / cell_size_m))
        cy = int(np.floor((pos_m[i, 1] - origin_m[1]) / cell_size_m))
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        cell[i] = cy * ncx + cx
    return cell


@njit(cache=True)
def bin_particles(cell, ncells):
    """Counting sort by cell: particles of cell c are order[start[c]:start[c+1]]."""
    n = cell.shape[0]
    start = np.zeros(ncells + 1, np.int64)
    for i in range(n):
        start[cell[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return start, order


@njit(parallel=True, cache=True)
def _candidates(cell, start, ncx, ncy, reach):
    """Each particle's candidates (the particles of the cells within `reach` cells of its
    own, the block of (2 reach + 1)^2), as prefix sums: particle i's slots in `_fill` are
    [slots[i], slots[i + 1])."""
    n = cell.shape[0]
    slots = np.zeros(n + 1, np.int64)
    for i in prange(n):
        cx = cell[i] % ncx
        cy = cell[i] // ncx
        x0 = max(cx - reach, 0)
        x1 = min(cx + reach, ncx - 1)
        c = 0
        for gy in range(max(cy - reach, 0), min(cy + reach + 1, ncy)):
            c += start[gy * ncx + x1 + 1] - start[gy * ncx + x0]
        slots[i + 1] = c
    return np.cumsum(slots)


@njit(cache=True)
def insertion_sort(a, lo, hi):
    """Sort a[lo:hi] in place; linear time on the nearly sorted rows of a cell-sorted set."""
    for k in range(lo + 1, hi):
        v = a[k]
        m = k - 1
        while m >= lo and a[m] > v:
            a[m + 1] = a[m]
            m -= 1
        a[m + 1] = v


@njit(parallel=True, cache=True)
def _fill(pos_m, cell, start, order, ncx, ncy, reach, r2, slots, idx, counts, r2_near, near_idx, near_counts):
    """Particle i's pairs within sqrt(r2), sorted by index, into its slots
    idx[slots[i]:] (their number into counts[i]); and those of them within
    sqrt(r2_near) into near_idx[slots[i]:] (near_counts[i]). One scan of the
    candidates: a row has at most as many pairs as candidates, so no counting pass
    is needed (`_compact` then packs the rows)."""
    n = pos_m.shape[0]
    for i in prange(n):
        cx = cell[i] % ncx
        cy = cell[i] // ncx
        x0 = max(cx - reach, 0)
        x1 = min(cx + reach, ncx - 1)
        c = slots[i]
        xi = pos_m[i, 0]
        yi = pos_m[i, 1]
        for gy in range(max(cy - reach, 0), min(cy + reach + 1, ncy)):
            for k in range(start[gy * ncx + x0], start[gy * ncx + x1 + 1]):
                j = order[k]
                dx = pos_m[j, 0] - xi
                dy = pos_m[j, 1] - yi
                # branch-free: write every candidate, keep it by advancing c (about
                # half the candidates are kept, so a branch would mispredict often)
                idx[c] = j
                c += np.int64(dx * dx + dy * dy < r2) & np.int64(j != i)
        # rows sorted by index: the PPE matrix is assembled straight from them
        insertion_sort(idx, slots[i], c)
        counts[i] = c - slots[i]
        if near_idx.shape[0] == 0:
            continue
        cn = slots[i]
        for k in range(slots[i], c):   # the sorted row, still in cache
            j = idx[k]
            dx = pos_m[j, 0] - xi
            dy = pos_m[j, 1] - yi
            if dx * dx + dy * dy < r2_near:
                near_idx[cn] = j
                cn += 1
        near_counts[i] = cn - slots[i]


@njit(parallel=True, cache=True)
def _compact(slots, slot_idx, ptr, idx):
    """The rows moved from their slots (row i at slot_idx[slots[i]:]) into CSR order
    (slice copies: vector moves)."""
    for i in prange(ptr.shape[0] - 1):
        src = slots[i]
        a, b = ptr[i], ptr[i + 1]
        idx[a:b] = slot_idx[src:src + b - a]


def _packed(slots, slot_idx, counts):
    """The compressed rows (ptr, idx) of rows of `counts` entries held in slots."""
    ptr = np.zeros(counts.shape[0] + 1, np.int64)
    np.cumsum(counts, out=ptr[1:])
    idx = np.empty(ptr[-1], np.int32)
    _compact(slots, slot_idx, ptr, idx)
    return ptr, idx


class Rows:
    """One compressed neighbour list: row i is idx[ptr[i]:ptr[i + 1]], sorted by index."""

    def __init__(self, ptr, idx):
        self.ptr, self.idx = ptr, idx


@njit(parallel=True, cache=True)
def max_displacement(pos_m, pos_ref_m):
    """Largest distance any particle has moved from its reference position."""
    n = pos_m.shape[0]
    d2 = np.zeros(n)
    for i in prange(n):
        dx = pos_m[i, 0] - pos_ref_m[i, 0]
        dy = pos_m[i, 1] - pos_ref_m[i, 1]
        d2[i] = dx * dx + dy * dy
    return np.sqrt(d2.max()) if n > 0 else 0.0


class NeighborList:
    """Verlet list over a fixed grid of square cells.

    The search bins the particles in cells of a `reach`-th of the list radius and scans
    the (2 reach + 1)^2 cells around each particle's own: at reach 2 that is 6.25 r^2 of
    candidates against 9 r^2 for cells of the radius (the circle itself is pi r^2), so a
    build computes a third fewer distances, and the rows are the same. The particles'
    re-sort (`cells`) stays on cells of the list radius: the particle order, and with it
    every sum's order, is the one the results were validated with (sorted on the search's
    finer cells a run differs at round-off, which a coarse wave run amplifies to a few per
    cent of a crest).

    near_radius_m: the kernels of the shorter radius (number density, the gradient, the
    collision; re_nd = 2.1 d against the Laplacian's 3.1 d) read `near`, the pairs closer
    than near_radius_m + skin, kept in the same build pass: about half the full list's
    pairs, so those kernels stream half the distances. `near` is the full list when
    no near_radius_m is given or it is not shorter."""

    def __init__(self, origin_m, extent_m, radius_m: float, skin_m: float,
                 near_radius_m: float | None = None, reach: int = 2):
        self.radius_m = float(radius_m)
        self.skin_m = float(skin_m)
        self.near_list_radius_m = None if near_radius_m is None or near_radius_m + skin_m >= radius_m \
            else float(near_radius_m + skin_m)
        self.near = Rows(np.zeros(1, np.int64), np.zeros(0, np.int32))
        self.origin_m = np.asarray(origin_m, dtype=np.float64)
        self.ncx = max(int(np.ceil(extent_m[0] / radius_m)), 1)
        self.ncy = max(int(np.ceil(extent_m[1] / radius_m)), 1)
        self.reach = int(reach)
        self.search_cell_m = self.radius_m / self.reach
        self.search_ncx = max(int(np.ceil(extent_m[0] / self.search_cell_m)), 1)
        self.search_ncy = max(int(np.ceil(extent_m[1] / self.search_cell_m)), 1)
        self.ptr = np.zeros(1, np.int64)
        self.idx = np.zeros(0, np.int32)   # 32 bits: every kernel streams it
        self.pos_at_build_m = np.zeros((0, 2))
        self.builds = 0

    def cells(self, pos_m):
        """Each particle's cell of the list radius (the re-sort's order)."""
        return cell_index(pos_m, self.origin_m, self.radius_m, self.ncx, self.ncy)

    def build(self, pos_m) -> None:
        ncx, ncy = self.search_ncx, self.search_ncy
        cell = cell_index(pos_m, self.origin_m, self.search_cell_m, ncx, ncy)
        start, order = bin_particles(cell, ncx * ncy)
        with_near = self.near_list_radius_m is not None
        r2_near = self.near_list_radius_m ** 2 if with_near else 0.0
        n = pos_m.shape[0]
        slots = _candidates(cell, start, ncx, ncy, self.reach)
        slot_idx = np.empty(slots[-1], np.int32)
        near_slot_idx = np.empty(slots[-1] if with_near else 0, np.int32)
        counts, near_counts = np.empty(n, np.int64), np.zeros(n, np.int64)
        _fill(pos_m, cell, start, order, ncx, ncy, self.reach, self.radius_m ** 2, slots, slot_idx, counts,
              r2_near, near_slot_idx, near_counts)
        self.ptr, self.idx = _packed(slots, slot_idx, counts)
        self.near = Rows(*_packed(slots, near_slot_idx, near_counts)) if with_near else Rows(self.ptr, self.idx)
        self.pos_at_build_m = pos_m.copy()
        self.builds += 1

    def needs_rebuild(self, pos_m) -> bool:
        if pos_m.shape != self.pos_at_build_m.shape:
            return True
        return max_displacement(pos_m, self.pos_at_build_m) > 0.5 * self.skin_m

    def ensure(self, pos_m) -> bool:
        """Rebuild if the list may miss a pair; True if it was rebuilt."""
        if self.needs_rebuild(pos_m):
            self.build(pos_m)
            return True
        return False
