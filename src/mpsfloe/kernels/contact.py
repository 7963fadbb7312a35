"""Contact search for floating bodies: the nearest obstacle particle of each body particle."""
import numpy as np
from numba import njit, prange

from mpsfloe.state import OBSTACLE


@njit(parallel=True, cache=True)
def nearest_obstacle(pos_m, role, body, ptr, idx, distance_m):
    """For each body particle i, the nearest particle j closer than distance_m that
    belongs to another body or has the OBSTACLE role (walls, paddle, inflow block);
    -1 if none.

    Returns (j (N,), r_ij (N,)); entries of non-body particles are -1 and inf."""
    n = pos_m.shape[0]
    nearest = np.full(n, -1, np.int64)
    dist = np.full(n, np.inf)
    d2max = distance_m * distance_m
    for i in prange(n):
        if body[i] < 0:
            continue
        best = d2max
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if body[j] >= 0:
                if body[j] == body[i]:
                    continue
            elif (role[j] & OBSTACLE) == 0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            if r2 < best:
                best = r2
                nearest[i] = j
        if nearest[i] >= 0:
            dist[i] = np.sqrt(best)
    return nearest, dist


@njit(cache=True)
def facing_normals(pos_m, normal_m, solid, role, ptr, idx, body_sel, wall_sel, spacing_m):
    """The face normal each body particle body_sel[k] meets at its wall particle
    wall_sel[k]: the wall particle's own, unless the body particle lies less than half a
    spacing in front of that face (beside it, around a convex corner: a corner particle
    carries the normal of one of its two faces), where it is the normal, among the wall
    particle's own and its adjacent wall particles' of the same solid, that the body
    particle lies farthest in front of. So a floe under a plate's corner meets the
    underside, not the face it has passed. Returns (K, 2)."""
    out = np.empty((body_sel.shape[0], 2))
    reach2 = (1.01 * spacing_m) ** 2
    for k in range(body_sel.shape[0]):
        i, j = body_sel[k], wall_sel[k]
        rx = pos_m[i, 0] - pos_m[j, 0]
        ry = pos_m[i, 1] - pos_m[j, 1]
        out[k, 0], out[k, 1] = normal_m[j, 0], normal_m[j, 1]
        best = rx * normal_m[j, 0] + ry * normal_m[j, 1]
        if best >= 0.5 * spacing_m:
            continue
        for m in range(ptr[j], ptr[j + 1]):
            q = idx[m]
            if solid[q] != solid[j] or (role[q] & OBSTACLE) == 0:
                continue
            dx = pos_m[q, 0] - pos_m[j, 0]
            dy = pos_m[q, 1] - pos_m[j, 1]
            mx, my = normal_m[q, 0], normal_m[q, 1]
            if dx * dx + dy * dy > reach2 or mx * mx + my * my < 0.25:
                continue
            g = rx * mx + ry * my
            if g > best:
                best = g
                out[k, 0], out[k, 1] = mx, my
    return out
