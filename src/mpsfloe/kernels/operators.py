"""MPS weight function and differential operator models (seed eqs. 2-5).

All kernels take the compressed neighbour list (ptr, idx) of neighbors.py and
recompute each pair distance, so a list built with a skin serves every radius.
Radii are in metres; lambda_m2 is the Laplacian model's lambda in m^2.
"""
import numpy as np
from numba import njit, prange

from mpsfloe.kernels import FASTMATH
from mpsfloe.state import GRADIENT, MOVES

LAPLACIAN_STANDARD, LAPLACIAN_HIGHER_ORDER = 0, 1


@njit(cache=True, inline="always")
def weight(r_m, re_m):
    """w(r) = re/r - 1 for r < re, else 0 (seed eq. 4)."""
    if r_m >= re_m or r_m <= 0.0:
        return 0.0
    return re_m / r_m - 1.0


@njit(cache=True, inline="always")
def laplacian_coefficient(model, r_m, re_m):
    """The pair weight of a Laplacian model, zero outside 0 < r < re; times the model's
    scale (scheme.py) it is a_ij in <lap phi>_i = sum_j a_ij (phi_j - phi_i).

    LAPLACIAN_STANDARD: w(r), scale 2D / (lambda n0) (seed eq. 3).
    LAPLACIAN_HIGHER_ORDER: re / r^3, scale 3 / n0 in 2D (Khayyer & Gotoh 2010), from
    (1/n0) sum_j phi_ij (w'' - w'/r) with w = re/r - 1.
    """
    if r_m >= re_m or r_m <= 0.0:
        return 0.0
    if model == LAPLACIAN_HIGHER_ORDER:
        return re_m / (r_m * r_m * r_m)
    return re_m / r_m - 1.0


def lattice_distances(re_over_d: float, arrangement: str = "square", a_d: float = 1.0) -> np.ndarray:
    """|r_j| / d of the points j != 0 within re of a site of the ideal arrangement: the square
    lattice of spacing d, or the hexagonal arrangement of neighbour distance a_d (in spacings;
    rows a apart, each offset by a / 2, sqrt(3) a / 2 above the one below)."""
    if arrangement == "square":
        m = int(np.ceil(re_over_d)) + 1
        g = np.arange(-m, m + 1, dtype=np.float64)
        x, y = np.meshgrid(g, g)
    elif arrangement == "hexagonal":
        m = int(np.ceil(re_over_d / a_d)) + 2
        i, j = np.meshgrid(np.arange(-m, m + 1), np.arange(-m, m + 1))
        x, y = (i + 0.5 * (j % 2)) * a_d, j * a_d * np.sqrt(3.0) / 2.0
    else:
        raise ValueError(f"unknown arrangement '{arrangement}'")
    r = np.hypot(x, y).ravel()
    return r[(r > 0) & (r < re_over_d)]


def lattice_constants(re_over_d: float, arrangement: str = "square", a_d: float = 1.0) -> tuple[float, float]:
    """n0 (eq. 5) and lambda / d^2 (eq. 3) summed over the ideal arrangement
    (lattice_distances): lambda = sum_j r_j^2 w(r_j) / sum_j w(r_j); both sums over the points
    j != 0 within re. Returns (n0, lambda in units of d^2). The fluid's start arrangement
    sets them (Model.from_case): at re = 3.1 d the hexagonal arrangement of a = 1.072 d has
    lambda n0 3.7 % above the square lattice's, so the Laplacian would read that much high."""
    r = lattice_distances(re_over_d, arrangement, a_d)
    w = re_over_d / r - 1.0
    n0 = float(w.sum())
    return n0, float((r * r * w).sum() / n0)


def lattice_laplacian_density(model: int, re_m: float, spacing_m: float, arrangement: str = "square",
                              a_d: float = 1.0) -> float:
    """sum_j laplacian_coefficient(model, r_j, re) over the ideal arrangement of spacing d
    (lattice_distances), in the coefficient's own units: what a full neighbourhood sums (for
    LAPLACIAN_STANDARD it is n0 at re)."""
    r_m = lattice_distances(re_m / spacing_m, arrangement, a_d) * spacing_m
    if model == LAPLACIAN_HIGHER_ORDER:
        return float((re_m / r_m ** 3).sum())
    return float((re_m / r_m - 1.0).sum())


def hexagonal_spacing_d(re_d: float) -> float:
    """a / d of the hexagonal arrangement whose number density at re equals the square
    lattice's n0 (bisection; the density falls with a): 1.072 at re = 2.1 d."""
    n0, _ = lattice_constants(re_d)
    lo, hi = 0.9, 1.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lattice_constants(re_d, "hexagonal", mid)[0] > n0 else (lo, mid)
    return 0.5 * (lo + hi)


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def space_potential_particles(pos_m, deficient, ptr, idx, model, re_lap_m, lap0):
    """The space potential particles (SPP) of Tsuruta, Khayyer & Gotoh (2015, Int. J.
    Comput. Fluid Dyn. 29: 100) as the PPE sees them: every `deficient` particle i
    (n_i < n0) has one virtual neighbour with p = 0 standing for the neighbours it lacks.
    Returns its Laplacian coefficient (N; 0 where there is none): the part of the model's
    full-lattice sum lap0 that i's neighbours at re_lap lack, max(lap0 - sum_j
    laplacian_coefficient(model, r_ij, re_lap), 0), so it vanishes where the
    neighbourhood is full, whatever the two radii (the paper's SPP sits at the distance
    r_s = re / (w_s + 1) of the number-density kernel, w_s = n0 - n_i; with the Laplacian
    at another radius its weight there would not vanish)."""
    n = pos_m.shape[0]
    lap_s = np.zeros(n)
    for i in prange(n):
        if not deficient[i]:
            continue
        lap = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            lap += laplacian_coefficient(model, np.sqrt(dx * dx + dy * dy), re_lap_m)
        lap_s[i] = max(lap0 - lap, 0.0)
    return lap_s


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def space_potential_extrapolated(pos_m, deficient, ptr, idx, model, re_lap_m, lap0, spacing_m):
    """The SPP coefficient when the missing neighbours carry the pressure extrapolated
    linearly from p_i to zero at the free surface, not p = 0 at their own sites.

    The missing lattice sites' first moment is M_i = -sum_j a_ij r_ij (a full lattice's
    vanishes); they lie along n = M_i / |M_i|. i is delta_i = h_i + d/2 below the surface,
    h_i = max(0, max_j r_ij . n) the outermost neighbour's height above it. A site s
    along n then has p_i (1 - s / delta_i), and sum over the sites of a_is (p_s - p_i) =
    -p_i |M_i| / delta_i: the coefficient |M_i| / delta_i makes the PPE row exact for
    any pressure linear along n that vanishes at the surface (hydrostatic water). It is
    given to the deficient particles and to those with a deficient one within re_lap
    (the third row, whose Laplacian lacks the sites 3 d above though its n is n0). Where
    the missing sites of a deficient particle do not lie to one side (a filament, a lone
    particle: |M_i| small) it falls back to the p = 0 of space_potential_particles:
    max(lap0 - sum_j a_ij, |M_i| / delta_i)."""
    n = pos_m.shape[0]
    lap_s = np.zeros(n)
    re2 = re_lap_m * re_lap_m
    near = deficient.copy()   # deficient, or with a deficient particle within re_lap
    for i in prange(n):       # from the deficient rows (a few per cent), the pairs being symmetric
        if not deficient[i]:
            continue
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            if dx * dx + dy * dy < re2:
                near[j] = True   # every writer writes True
    for i in prange(n):
        if not near[i]:
            continue
        lap = 0.0
        mx = 0.0
        my = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            a = laplacian_coefficient(model, np.sqrt(dx * dx + dy * dy), re_lap_m)
            lap += a
            mx -= a * dx
            my -= a * dy
        missing = max(lap0 - lap, 0.0) if deficient[i] else 0.0
        m = np.sqrt(mx * mx + my * my)
        if m <= 0.0:
            lap_s[i] = missing
            continue
        nx = mx / m
        ny = my / m
        h = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            if dx * dx + dy * dy < re2:
                h = max(h, dx * nx + dy * ny)
        lap_s[i] = max(missing, m / (h + 0.5 * spacing_m))
    return lap_s


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def number_density(pos_m, ptr, idx, re_m):
    """n_i = sum_{j != i} w(|r_j - r_i|) over every particle, dummies included (eq. 5)."""
    n = pos_m.shape[0]
    out = np.zeros(n)
    for i in prange(n):
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            s += weight(np.sqrt(dx * dx + dy * dy), re_m)
        out[i] = s
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def laplacian_scalar(pos_m, phi, ptr, idx, re_m, n0, lambda_m2):
    """<lap phi>_i = 2D / (lambda n0) sum_j (phi_j - phi_i) w_ij (eq. 3), D = 2."""
    n = pos_m.shape[0]
    out = np.zeros(n)
    a = 4.0 / (lambda_m2 * n0)
    for i in prange(n):
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            s += (phi[j] - phi[i]) * weight(np.sqrt(dx * dx + dy * dy), re_m)
        out[i] = a * s
    return out


@njit(cache=True, inline="always")
def _well_posed(det, n0):
    """Whether a moment matrix of determinant det may be inverted for the corrective
    matrix: the neighbourhood is not too one-sided (det above a quarter of the full
    lattice's (n0 / 2)^2); else the plain model's 2/n0 I stands."""
    return det > 0.25 * (0.5 * n0) ** 2


@njit(cache=True, inline="always")
def _gradient_row(pos_m, phi, ref_i, ptr, idx, re_m, n0, role, corrected, i):
    """<grad phi>_i with the reference ref_i (gradient_scalar), as (x, y)."""
    gx = 0.0
    gy = 0.0
    mxx = 0.0
    mxy = 0.0
    myy = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        j = idx[k]
        if (role[j] & GRADIENT) == 0:
            continue
        dx = pos_m[j, 0] - pos_m[i, 0]
        dy = pos_m[j, 1] - pos_m[i, 1]
        r2 = dx * dx + dy * dy
        w = weight(np.sqrt(r2), re_m)
        if w == 0.0:
            continue
        f = (phi[j] - ref_i) * w / r2
        gx += f * dx
        gy += f * dy
        if corrected:
            mxx += w * dx * dx / r2
            mxy += w * dx * dy / r2
            myy += w * dy * dy / r2
    det = mxx * myy - mxy * mxy
    if corrected and _well_posed(det, n0):
        return (myy * gx - mxy * gy) / det, (mxx * gy - mxy * gx) / det
    return 2.0 / n0 * gx, 2.0 / n0 * gy


@njit(cache=True, inline="always")
def _minimum_row(pos_m, phi, ptr, idx, re_m, role, i):
    """min(phi_i, phi_j over the GRADIENT-role neighbours within re)."""
    m = phi[i]
    for k in range(ptr[i], ptr[i + 1]):
        j = idx[k]
        if (role[j] & GRADIENT) == 0:
            continue
        dx = pos_m[j, 0] - pos_m[i, 0]
        dy = pos_m[j, 1] - pos_m[i, 1]
        if dx * dx + dy * dy < re_m * re_m and phi[j] < m:
            m = phi[j]
    return m


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def gradient_scalar(pos_m, phi, phi_ref, ptr, idx, re_m, n0, role, corrected):
    """<grad phi>_i = D/n0 sum_j (phi_j - phi_ref_i) r_ij w_ij / |r_ij|^2 (eq. 2, with D).

    phi_ref = phi gives the plain model; phi_ref = neighbourhood minimum gives the
    stable (always repulsive) form of the Koshizuka lab (gradient_from_minimum finds it
    in the same pass). Only neighbours with the GRADIENT role count (not dummies, whose
    pressure is not solved).
    corrected: D/n0 is replaced by the corrective matrix
    C_i = (sum_j w_ij r_ij (x) r_ij / |r_ij|^2)^-1 (Khayyer & Gotoh 2011; Randles &
    Libersky 1996). With phi_ref = phi that is exact for a linear field on any particle
    arrangement, and on the ideal lattice C_i = (2/n0) I, the plain model. Where the
    neighbourhood is too one-sided for C_i to be trusted (det C_i^-1 below a quarter of
    the lattice value, at the free surface), the plain 2/n0 is kept.
    """
    n = pos_m.shape[0]
    out = np.zeros((n, 2))
    for i in prange(n):
        out[i, 0], out[i, 1] = _gradient_row(pos_m, phi, phi_ref[i], ptr, idx, re_m, n0, role, corrected, i)
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def gradient_from_minimum(pos_m, phi, ptr, idx, re_m, n0, role, corrected, zero_floor):
    """gradient_scalar with phi_ref_i the neighbourhood minimum (neighborhood_minimum);
    where zero_floor[i] (a particle with a space potential particle, or length 0: none)
    the minimum counts p = 0 too. One pass over i's neighbours: since
    sum_j (phi_j - m) f_ij = sum_j phi_j f_ij - m sum_j f_ij (f_ij = r_ij w_ij / r^2),
    the two sums and the minimum m are gathered together and combined at the end (the
    difference loses about log10(p / (p_j - p_i)) digits of the 16: nothing that shows)."""
    n = pos_m.shape[0]
    out = np.zeros((n, 2))
    re2 = re_m * re_m
    floored = zero_floor.shape[0] > 0
    for i in prange(n):
        m = phi[i]
        ax = 0.0
        ay = 0.0
        bx = 0.0
        by = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        xi = pos_m[i, 0]
        yi = pos_m[i, 1]
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if (role[j] & GRADIENT) == 0:
                continue
            dx = pos_m[j, 0] - xi
            dy = pos_m[j, 1] - yi
            r2 = dx * dx + dy * dy
            if r2 >= re2:
                continue
            if phi[j] < m:
                m = phi[j]
            if r2 <= 0.0:
                continue
            w = re_m / np.sqrt(r2) - 1.0
            f = w / r2
            ax += phi[j] * f * dx
            ay += phi[j] * f * dy
            bx += f * dx
            by += f * dy
            if corrected:
                mxx += f * dx * dx
                mxy += f * dx * dy
                myy += f * dy * dy
        if floored and zero_floor[i]:
            m = min(m, 0.0)
        gx = ax - m * bx
        gy = ay - m * by
        det = mxx * myy - mxy * mxy
        if corrected and _well_posed(det, n0):
            out[i, 0] = (myy * gx - mxy * gy) / det
            out[i, 1] = (mxx * gy - mxy * gx) / det
        else:
            out[i, 0] = 2.0 / n0 * gx
            out[i, 1] = 2.0 / n0 * gy
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def gradient_split(pos_m, p, cap_Pa, ptr, idx, re_m, n0, role, corrected_rows):
    """<grad p>_i = D/n0 sum_j (q_i + q_j) r_ij w_ij / |r_ij|^2
                  + C_i sum_j (e_j - e_i) r_ij w_ij / |r_ij|^2,
    q = min(p, cap_Pa), e = p - q = max(p - cap_Pa, 0): the antisymmetric pair form of
    the pressure up to the cap (pair forces exactly opposite; its stiffness off the
    lattice, 2 q_i sum_j r_ij w_ij / r^2, is that of a pressure of at most the cap) and
    the difference form of the excess, with the corrective matrix C_i where
    corrected_rows[i] (D/n0 elsewhere, and where the neighbourhood is too one-sided for
    C_i, as in gradient_scalar). On the ideal lattice it is the plain model of p, exact for
    a linear field; cap_Pa above every pressure gives the antisymmetric form, cap_Pa = 0
    the (corrected) difference form. Only GRADIENT-role neighbours count (as in
    _gradient_row); both parts and the moments are summed in one pass over i's
    neighbours."""
    q = np.minimum(p, cap_Pa)
    excess = p - q
    n = pos_m.shape[0]
    out = np.zeros((n, 2))
    for i in prange(n):
        corrected = corrected_rows[i]
        ax = 0.0
        ay = 0.0
        bx = 0.0
        by = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if (role[j] & GRADIENT) == 0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            w = weight(np.sqrt(r2), re_m)
            if w == 0.0:
                continue
            f = (q[j] + q[i]) * w / r2
            ax += f * dx
            ay += f * dy
            e = (excess[j] - excess[i]) * w / r2
            bx += e * dx
            by += e * dy
            if corrected:
                mxx += w * dx * dx / r2
                mxy += w * dx * dy / r2
                myy += w * dy * dy / r2
        det = mxx * myy - mxy * mxy
        if corrected and _well_posed(det, n0):
            out[i, 0] = 2.0 / n0 * ax + (myy * bx - mxy * by) / det
            out[i, 1] = 2.0 / n0 * ay + (mxx * by - mxy * bx) / det
        else:
            out[i, 0] = 2.0 / n0 * (ax + bx)
            out[i, 1] = 2.0 / n0 * (ay + by)
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def neighborhood_minimum(pos_m, phi, ptr, idx, re_m, role):
    """min(phi_i, phi_j over the GRADIENT-role neighbours within re)."""
    n = pos_m.shape[0]
    out = np.empty_like(phi)
    for i in prange(n):
        out[i] = _minimum_row(pos_m, phi, ptr, idx, re_m, role, i)
    return out


@njit(cache=True, inline="always")
def pair_eddy_viscosity(nu_t_i, nu_t_j, fluid_i, fluid_j):
    """The eddy viscosity of a pair, symmetric in i and j: the mean of the two fluid
    particles' nu_t, or the fluid particle's own where the other is a body or a wall (whose
    nu_t is not defined: its strain rate is not the fluid's), zero between two solids."""
    if fluid_i and fluid_j:
        return 0.5 * (nu_t_i + nu_t_j)
    if fluid_i:
        return nu_t_i
    if fluid_j:
        return nu_t_j
    return 0.0


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def viscous_gravity_acceleration(pos_m, vel_m_s, role, body, density_kg_m3, ptr, idx, re_m, n0, lambda_m2,
                                 nu_m2_s, nu_t_m2_s, fluid_density_kg_m3, g_x, g_y):
    """a_i = (1 / rho_i) (2D / (lambda n0)) sum_j mu_ij (u_j - u_i) w_ij + g for the particles
    that MOVE (the explicit part of eq. 1), mu_ij = rho_w (nu + nu_t,ij) the pair's dynamic
    viscosity, rho_w the fluid's density and nu_t,ij the SPS eddy viscosity of the pair
    (pair_eddy_viscosity; zero without turbulence). The pair terms are equal and opposite
    forces, m_i a_i = -m_j a_j with m = rho d^2, so a floe and its fluid exchange momentum
    (for water, rho_i = rho_w, it is the usual (nu + nu_t) <lap u>).

    Fixed and driven particles get zero: their motion is prescribed. Pairs inside
    one rigid body are left out: a rigid body has no internal shear, and those
    (non-central) pair forces would damp its rotation.
    """
    n = pos_m.shape[0]
    acc = np.zeros((n, 2))
    a = 4.0 / (lambda_m2 * n0)
    for i in prange(n):
        if (role[i] & MOVES) == 0:
            continue
        fluid_i = body[i] < 0
        sx = 0.0
        sy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if body[i] >= 0 and body[j] == body[i]:
                continue
            nu = nu_m2_s + pair_eddy_viscosity(nu_t_m2_s[i], nu_t_m2_s[j], fluid_i,
                                               (role[j] & MOVES) != 0 and body[j] < 0)
            if nu == 0.0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            w = nu * weight(np.sqrt(dx * dx + dy * dy), re_m)
            sx += (vel_m_s[j, 0] - vel_m_s[i, 0]) * w
            sy += (vel_m_s[j, 1] - vel_m_s[i, 1]) * w
        scale = a * fluid_density_kg_m3 / density_kg_m3[i]
        acc[i, 0] = scale * sx + g_x
        acc[i, 1] = scale * sy + g_y
    return acc


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def strain_rate_magnitude(pos_m, vel_m_s, role, body, ptr, idx, re_m, n0):
    """|S|_i = sqrt(2 S:S), S = (G + G^T) / 2, G = <grad u>_i the MPS gradient model of each
    velocity component (as gradient_scalar's plain model, over GRADIENT neighbours; both
    components in one pass), for the fluid particles (zero for bodies, walls and dummies):
    the strain rate of the SPS eddy viscosity (Gotoh, Shibahara & Sakai 2001). Exact for a
    linear velocity field on the ideal lattice: |a| for the shear u = (a y, 0), 0 for a
    rotation."""
    n = pos_m.shape[0]
    out = np.zeros(n)
    a = 2.0 / n0
    for i in prange(n):
        if (role[i] & MOVES) == 0 or body[i] >= 0:
            continue
        uxx = 0.0
        uxy = 0.0
        vxx = 0.0
        vxy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if (role[j] & GRADIENT) == 0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            w = weight(np.sqrt(r2), re_m)
            if w == 0.0:
                continue
            fu = (vel_m_s[j, 0] - vel_m_s[i, 0]) * w / r2
            fv = (vel_m_s[j, 1] - vel_m_s[i, 1]) * w / r2
            uxx += fu * dx
            uxy += fu * dy
            vxx += fv * dx
            vxy += fv * dy
        sxx = a * uxx
        syy = a * vxy
        sxy = 0.5 * a * (uxy + vxx)
        out[i] = np.sqrt(2.0 * (sxx * sxx + syy * syy + 2.0 * sxy * sxy))
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def divergence_vector(pos_m, vel_m_s, ptr, idx, re_m, n0, role, corrected=False, rows=None):
    """<div u>_i = D/n0 sum_j (u_j - u_i) . r_ij w_ij / |r_ij|^2 (the MPS divergence model),
    over the GRADIENT-role particles and neighbours (zero for dummies). corrected: the
    trace of the velocity gradient with the corrective matrix, tr(sum_j (u_j - u_i) (x)
    (C_i r_ij) w_ij / r^2), C_i = (sum_j w_ij r_ij (x) r_ij / r^2)^-1 (Khayyer & Gotoh
    2011), where the neighbourhood is not too one-sided (_well_posed), else D/n0: exact
    for any linear velocity field, where the plain model reads (D/n0) M_i : grad u, which
    on an anisotropic neighbourhood (the surface rows, a strained lattice) is not zero for
    a divergence-free field with a strain rate. rows: a mask of the particles to compute
    (zero elsewhere), or None for all."""
    n = pos_m.shape[0]
    out = np.zeros(n)
    a = 2.0 / n0
    for i in prange(n):
        if (role[i] & GRADIENT) == 0 or (rows is not None and not rows[i]):
            continue
        s = 0.0     # sum_j (u_j - u_i) . r_ij w / r^2, the plain model's sum
        gxx = 0.0   # with corrected: sum_j (u_j - u_i)_x dx w / r^2, and so on
        gxy = 0.0
        gyx = 0.0
        gyy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if (role[j] & GRADIENT) == 0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            w = weight(np.sqrt(r2), re_m)
            if w == 0.0:
                continue
            s += ((vel_m_s[j, 0] - vel_m_s[i, 0]) * dx + (vel_m_s[j, 1] - vel_m_s[i, 1]) * dy) * w / r2
            if corrected:
                du = (vel_m_s[j, 0] - vel_m_s[i, 0]) * w / r2
                dv = (vel_m_s[j, 1] - vel_m_s[i, 1]) * w / r2
                gxx += du * dx
                gxy += du * dy
                gyx += dv * dx
                gyy += dv * dy
                mxx += w * dx * dx / r2
                mxy += w * dx * dy / r2
                myy += w * dy * dy / r2
        det = mxx * myy - mxy * mxy
        if corrected and _well_posed(det, n0):
            out[i] = (gxx * myy - gxy * mxy - gyx * mxy + gyy * mxx) / det
        else:
            out[i] = a * s
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def number_density_rate(pos_m, vel_m_s, ptr, idx, re_m, role):
    """Dn/Dt_i = sum_j (dw/dr)(dr_ij/dt) = -sum_j re (r_ij . u_ij) / r^3, the exact time
    derivative of the number density for w = re/r - 1 (Khayyer & Gotoh 2009, the
    higher-order source); r_ij = r_j - r_i, u_ij = u_j - u_i. Positive under
    compression. Zero for particles without a pressure unknown's GRADIENT role."""
    n = pos_m.shape[0]
    out = np.zeros(n)
    for i in prange(n):
        if (role[i] & GRADIENT) == 0:
            continue
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            r = np.sqrt(r2)
            if r >= re_m or r <= 0.0:
                continue
            s -= re_m * ((vel_m_s[j, 0] - vel_m_s[i, 0]) * dx + (vel_m_s[j, 1] - vel_m_s[i, 1]) * dy) / (r2 * r)
        out[i] = s
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def corrective_matrices(pos_m, ptr, idx, re_m, n0, role, corrected_rows):
    """M_i as (xx, xy, yy): the corrective matrix C_i = (sum_j w_ij r_ij (x) r_ij / r^2)^-1
    over the GRADIENT-role neighbours where corrected_rows[i] and the neighbourhood is not
    too one-sided (as in gradient_scalar), else the plain model's (2/n0) I."""
    n = pos_m.shape[0]
    out = np.empty((n, 3))
    for i in prange(n):
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        if corrected_rows[i]:
            for k in range(ptr[i], ptr[i + 1]):
                j = idx[k]
                if (role[j] & GRADIENT) == 0:
                    continue
                dx = pos_m[j, 0] - pos_m[i, 0]
                dy = pos_m[j, 1] - pos_m[i, 1]
                r2 = dx * dx + dy * dy
                w = weight(np.sqrt(r2), re_m)
                if w == 0.0:
                    continue
                mxx += w * dx * dx / r2
                mxy += w * dx * dy / r2
                myy += w * dy * dy / r2
        det = mxx * myy - mxy * mxy
        if corrected_rows[i] and _well_posed(det, n0):
            out[i, 0] = myy / det
            out[i, 1] = -mxy / det
            out[i, 2] = mxx / det
        else:
            out[i, 0] = 2.0 / n0
            out[i, 1] = 0.0
            out[i, 2] = 2.0 / n0
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def gradient_split_paired(pos_m, p, cap_Pa, ptr, idx, re_m, n0, role, corrected_rows):
    """gradient_split with the pair form's normalisation corrected as well:
    <grad p>_i = sum_j (M_i + M_j)/2 (q_i + q_j) r_ij w_ij / r^2
               + M_i sum_j (e_j - e_i) r_ij w_ij / r^2,
    M the corrective matrices (corrective_matrices; M_i = C_i in the fluid rows, so the
    excess part is gradient_split's). The pair term is still exactly antisymmetric (its
    matrix is the pair's mean), and on a uniformly strained arrangement (M_i = M_j) it is
    M sum_j (q_j - q_i) r w / r^2, exact for a linear q, plus 2 q_i M sum_j r w / r^2, zero
    there: the plain pair form's first-order error under strain,
    (M - 2/n0 I) sum_j (q_j - q_i) r w / r^2 ~ strain x grad q, is gone. One pass for M,
    one for both parts."""
    q = np.minimum(p, cap_Pa)
    excess = p - q
    m = corrective_matrices(pos_m, ptr, idx, re_m, n0, role, corrected_rows)
    n = pos_m.shape[0]
    out = np.zeros((n, 2))
    for i in prange(n):
        ax = 0.0
        ay = 0.0
        bx = 0.0
        by = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if (role[j] & GRADIENT) == 0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            r2 = dx * dx + dy * dy
            w = weight(np.sqrt(r2), re_m)
            if w == 0.0:
                continue
            f = (q[i] + q[j]) * w / r2
            fx = f * dx
            fy = f * dy
            ax += 0.5 * ((m[i, 0] + m[j, 0]) * fx + (m[i, 1] + m[j, 1]) * fy)
            ay += 0.5 * ((m[i, 1] + m[j, 1]) * fx + (m[i, 2] + m[j, 2]) * fy)
            e = (excess[j] - excess[i]) * w / r2
            bx += e * dx
            by += e * dy
        out[i, 0] = ax + m[i, 0] * bx + m[i, 1] * by
        out[i, 1] = ay + m[i, 1] * bx + m[i, 2] * by
    return out


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def _fluid_mean_difference(pos_m, q, role, body, ptr, idx, re_m, n0):
    """L_i = sum_j (q_j - q_i) w_ij / n0 over the moving fluid particles i and j (zero
    elsewhere), q two components: a smoothing operator, in pair form."""
    n = pos_m.shape[0]
    out = np.zeros((n, 2))
    for i in prange(n):
        if (role[i] & MOVES) == 0 or body[i] >= 0:
            continue
        sx = 0.0
        sy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if (role[j] & MOVES) == 0 or body[j] >= 0:
                continue
            dx = pos_m[j, 0] - pos_m[i, 0]
            dy = pos_m[j, 1] - pos_m[i, 1]
            w = weight(np.sqrt(dx * dx + dy * dy), re_m)
            sx += (q[j, 0] - q[i, 0]) * w
            sy += (q[j, 1] - q[i, 1]) * w
        out[i, 0] = sx / n0
        out[i, 1] = sy / n0
    return out


def biharmonic_filter_acceleration(pos_m, vel_m_s, role, body, ptr, idx, re_m, n0, rate_1_s):
    """a_i = -(rate / 4) L(L(u))_i, L the fluid's mean-difference operator
    (_fluid_mean_difference): a fourth-order velocity filter that damps the particle-scale
    mode (|L| <= 2, so |L L| <= 4) at up to rate_1_s and, inside the water, a mode of
    wavenumber k at about rate (lambda k^2 / 8)^2, lambda the model's at re (a wave ten
    spacings long: 0.5 % of the rate; a hundred: 5e-7 of it). Where the neighbourhood is
    one-sided (the free surface, beside a wall) L reads a smooth field's gradient, so there
    it acts on the flow too. Its pair form keeps the fluid's momentum; bodies, walls and
    their pairs take no part."""
    lap = _fluid_mean_difference(pos_m, vel_m_s, role, body, ptr, idx, re_m, n0)
    return -0.25 * rate_1_s * _fluid_mean_difference(pos_m, lap, role, body, ptr, idx, re_m, n0)
