"""Regularisers of close pairs: the collision model of the Koshizuka lab's reference
code, and the dynamic stabilisation of Tsuruta, Khayyer & Gotoh (2013).

Collision: two particles closer than the collision distance that approach each other
exchange momentum as an inelastic collision with restitution coefficient e.
Only the velocity of i is written (from its running value and the neighbours'
pre-collision velocities, neighbours taken in index order, as the reference code
does), so the kernel is parallel-safe and deterministic.
"""
import numpy as np
from numba import njit, prange

from mpsfloe.kernels import FASTMATH
from mpsfloe.state import MOVES


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def collide(pos_m, vel_m_s, density_kg_m3, role, body, ptr, idx, distance_m, restitution):
    """Return the velocities after the collision step (particles that MOVE only).

    For an approaching pair (v_i - v_j) . e_ij > 0 closer than `distance_m`:
    v_i -= (1 + e) m_j / (m_i + m_j) ((v_i - v_j) . e_ij) e_ij, with m ~ density.
    """
    n = pos_m.shape[0]
    out = vel_m_s.copy()
    d2max = distance_m * distance_m
    for i in prange(n):
        if (role[i] & MOVES) == 0:
            continue
        mi = density_kg_m3[i]
        vx = vel_m_s[i, 0]
        vy = vel_m_s[i, 1]
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            if r2 >= d2max or r2 == 0.0:
                continue
            if body[i] >= 0 and body[j] == body[i]:
                continue  # a rigid body does not collide with itself
            r = np.sqrt(r2)
            ex = dx / r
            ey = dy / r
            approach = (vx - vel_m_s[j, 0]) * ex + (vy - vel_m_s[j, 1]) * ey
            if approach <= 0.0:
                continue
            mj = density_kg_m3[j]
            impulse = (1.0 + restitution) * mj / (mi + mj) * approach
            vx -= impulse * ex
            vy -= impulse * ey
        out[i, 0] = vx
        out[i, 1] = vy
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def dynamic_stabilisation(pos_m, density_kg_m3, role, body, ptr, idx, distance_m):
    """Return the displacement dr_i of the dynamic stabilisation (DS; Tsuruta, Khayyer &
    Gotoh 2013, Comput. Fluids 82: 158) for the particles that MOVE:

        dr_i = - sum_{j: r_ij < d_DS} m_j / (m_i + m_j) (d_DS - r_ij) e_ij,

    e_ij the unit vector from i to j, m ~ density; a neighbour that does not move (a
    wall) counts as infinitely heavy, so i takes the whole push. Each pair is pushed
    apart to d_DS with its centre of mass kept: the displacements conserve momentum
    (velocity change dr / dt). Pairs of one rigid body are skipped. A pair farther
    apart than d_DS is untouched, so a lattice at spacing d > d_DS does not move.
    """
    n = pos_m.shape[0]
    out = np.zeros_like(pos_m)
    d2max = distance_m * distance_m
    for i in prange(n):
        if (role[i] & MOVES) == 0:
            continue
        mi = density_kg_m3[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            if r2 >= d2max or r2 == 0.0:
                continue
            if body[i] >= 0 and body[j] == body[i]:
                continue
            r = np.sqrt(r2)
            share = density_kg_m3[j] / (mi + density_kg_m3[j]) if (role[j] & MOVES) != 0 else 1.0
            push = share * (distance_m - r) / r
            out[i, 0] -= push * dx
            out[i, 1] -= push * dy
    return out
