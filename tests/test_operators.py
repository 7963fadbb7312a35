"""The MPS operator models on the ideal lattice (n0 and lambda: Koshizuka & Oka 1996)."""
import numpy as np
import pytest

from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import (divergence_vector, gradient_scalar, laplacian_scalar,
                                       lattice_constants, number_density, weight)
from mpsfloe.state import FLUID, roles


@pytest.mark.parametrize("re, n0, lam", [(2.1, 6.5397, 1.3884), (3.1, 18.9764, 2.4485)])
def test_lattice_constants(re, n0, lam):
    got_n0, got_lam = lattice_constants(re)
    assert abs(got_n0 - n0) < 1e-4
    assert abs(got_lam - lam) < 1e-4


def test_weight():
    assert weight(1.0, 2.1) == pytest.approx(1.1)
    assert weight(2.1, 2.1) == 0.0
    assert weight(3.0, 2.1) == 0.0


def _lattice(d=0.01, m=12):
    g = (np.arange(-m, m + 1)) * d
    X, Y = np.meshgrid(g, g)
    pos = np.column_stack([X.ravel(), Y.ravel()]) + np.array([0.3, 0.2])
    centre = int(np.argmin(np.hypot(pos[:, 0] - 0.3, pos[:, 1] - 0.2)))
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    return pos, centre, nl


def _shaken_lattice(d, seed):
    """_lattice with every particle moved by up to 0.15 d in x and y; (pos, nl, the rng)."""
    pos, _, nl = _lattice(d)
    rng = np.random.default_rng(seed)
    pos = pos + rng.uniform(-0.15, 0.15, pos.shape) * d
    nl.build(pos)
    return pos, nl, rng


def test_number_density_interior_equals_n0():
    d = 0.01
    pos, c, nl = _lattice(d)
    n = number_density(pos, nl.ptr, nl.idx, 2.1 * d)
    assert n[c] == pytest.approx(lattice_constants(2.1)[0], abs=1e-12)


def test_laplacian_of_r_squared_is_four():
    d = 0.01
    pos, c, nl = _lattice(d)
    n0, lam = lattice_constants(3.1)
    phi = pos[:, 0] ** 2 + pos[:, 1] ** 2
    lap = laplacian_scalar(pos, phi, nl.ptr, nl.idx, 3.1 * d, n0, lam * d * d)
    assert abs(lap[c] - 4.0) < 1e-9


def test_gradient_of_linear_field_is_its_slope():
    d = 0.01
    pos, c, nl = _lattice(d)
    n0, _ = lattice_constants(2.1)
    slope = np.array([3.5, -1.25])
    phi = pos @ slope + 7.0
    kind = np.full(len(pos), FLUID, np.int8)
    g = gradient_scalar(pos, phi, phi, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind), False)
    assert np.abs(g[c] - slope).max() < 1e-9


def test_corrected_gradient_is_exact_on_a_disordered_arrangement():
    """The corrective matrix makes the gradient model exact for a linear field on any
    arrangement; the plain model is off by tens of percent once the lattice is shaken."""
    d = 0.01
    pos, c, nl = _lattice(d)
    pos = pos + np.random.default_rng(3).uniform(-0.15 * d, 0.15 * d, pos.shape)
    nl.build(pos)
    n0, _ = lattice_constants(2.1)
    slope = np.array([3.5, -1.25])
    phi = pos @ slope + 7.0
    kind = np.full(len(pos), FLUID, np.int8)
    interior = np.flatnonzero(np.hypot(*(pos - pos[c]).T) < 6 * d)
    plain = gradient_scalar(pos, phi, phi, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind), False)
    corrected = gradient_scalar(pos, phi, phi, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind), True)
    assert np.abs(corrected[interior] - slope).max() < 1e-9
    assert np.abs(plain[interior] - slope).max() > 0.1 * np.abs(slope).max()
    # on the ideal lattice it is the plain model
    pos0, c0, nl0 = _lattice(d)
    phi0 = np.sin(40 * pos0[:, 0]) * pos0[:, 1]
    a = gradient_scalar(pos0, phi0, phi0, nl0.ptr, nl0.idx, 2.1 * d, n0, roles(kind), False)
    b = gradient_scalar(pos0, phi0, phi0, nl0.ptr, nl0.idx, 2.1 * d, n0, roles(kind), True)
    assert np.abs(a[c0] - b[c0]).max() < 1e-9 * np.abs(a[c0]).max()


def test_divergence_of_linear_velocity():
    d = 0.01
    pos, c, nl = _lattice(d)
    n0, _ = lattice_constants(2.1)
    vel = np.column_stack([2.0 * pos[:, 0], -0.5 * pos[:, 1]])  # div = 1.5
    kind = np.full(len(pos), FLUID, np.int8)
    div = divergence_vector(pos, vel, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind))
    assert abs(div[c] - 1.5) < 1e-9


def test_corrected_divergence_is_exact_at_the_surface_and_off_the_lattice():
    """A divergence-free strain u = (c x, -c y) (the horizontal strain of a wave at its
    surface): the plain model reads a false divergence at the top row of a lattice (its
    neighbourhood is one-sided, the moments anisotropic) and on a shaken lattice; the
    corrected model (mps.divergence_model = "corrected") is exact there, as it is for a
    uniform expansion, and is the plain model at the ideal lattice's interior."""
    d = 0.01
    n0, _ = lattice_constants(2.1)
    pos, c, nl = _lattice(d)
    keep = pos[:, 1] <= 0.2 + 1e-9                      # the lower half: a free surface at y = 0.2
    pos = pos[keep]
    nl.build(pos)
    kind = np.full(len(pos), FLUID, np.int8)
    top = np.flatnonzero((np.abs(pos[:, 1] - 0.2) < 1e-9) & (np.abs(pos[:, 0] - 0.3) < 5 * d))
    strain = np.column_stack([3.0 * (pos[:, 0] - 0.3), -3.0 * (pos[:, 1] - 0.2)])
    plain = divergence_vector(pos, strain, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind))
    corrected = divergence_vector(pos, strain, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind), True)
    assert np.abs(plain[top]).min() > 0.5                   # of the strain rate 3 /s
    assert np.abs(corrected[top]).max() < 1e-9
    expansion = 0.7 * (pos - np.array([0.3, 0.2]))
    assert np.allclose(divergence_vector(pos, expansion, nl.ptr, nl.idx, 2.1 * d, n0, roles(kind), True)[top],
                       1.4, atol=1e-9)
    shaken, nls, _ = _shaken_lattice(d, 3)
    kind = np.full(len(shaken), FLUID, np.int8)
    inner = np.flatnonzero(np.hypot(shaken[:, 0] - 0.3, shaken[:, 1] - 0.2) < 8 * d)
    strain = np.column_stack([3.0 * shaken[:, 0], -3.0 * shaken[:, 1]])
    assert np.abs(divergence_vector(shaken, strain, nls.ptr, nls.idx, 2.1 * d, n0, roles(kind), True)[inner]).max() < 1e-9
    assert np.abs(divergence_vector(shaken, strain, nls.ptr, nls.idx, 2.1 * d, n0, roles(kind))[inner]).max() > 0.1
    pos0, c0, nl0 = _lattice(d)
    kind0 = np.full(len(pos0), FLUID, np.int8)
    wave = np.column_stack([np.cos(30 * pos0[:, 0]) * pos0[:, 1], np.sin(20 * pos0[:, 1])])
    a = divergence_vector(pos0, wave, nl0.ptr, nl0.idx, 2.1 * d, n0, roles(kind0))
    b = divergence_vector(pos0, wave, nl0.ptr, nl0.idx, 2.1 * d, n0, roles(kind0), True)
    assert abs(a[c0] - b[c0]) < 1e-9 * max(abs(a[c0]), 1.0)


def test_neighbor_list_matches_brute_force():
    rng = np.random.default_rng(1)
    pos = rng.random((400, 2))
    r = 0.08
    nl = NeighborList((0, 0), (1, 1), r, 0.0)
    nl.build(pos)
    for i in (0, 17, 399):
        d = np.hypot(*(pos - pos[i]).T)
        expected = sorted(np.flatnonzero((d < r) & (np.arange(400) != i)))
        assert list(nl.idx[nl.ptr[i]:nl.ptr[i + 1]]) == expected


def test_number_density_rate_is_the_time_derivative_of_n():
    """Dn/Dt (the HS source) equals (n(t + h) - n(t - h)) / 2h on a shaken lattice moving
    with a smooth velocity field, and is positive under compression."""
    from mpsfloe.kernels.operators import number_density_rate
    from mpsfloe.state import roles
    d = 0.01
    pos, c, nl = _lattice(d)
    rng = np.random.default_rng(1)
    pos = pos + rng.uniform(-0.1, 0.1, pos.shape) * d
    vel = np.column_stack([-0.3 * (pos[:, 0] - 0.3), -0.2 * (pos[:, 1] - 0.2) + 0.1 * pos[:, 0]])
    kind = np.full(len(pos), FLUID, np.int8)
    nl.build(pos)
    rate = number_density_rate(pos, vel, nl.ptr, nl.idx, 2.1 * d, roles(kind))
    h = 1e-6
    n_plus = number_density(pos + h * vel, nl.ptr, nl.idx, 2.1 * d)
    n_minus = number_density(pos - h * vel, nl.ptr, nl.idx, 2.1 * d)
    inner = np.hypot(pos[:, 0] - 0.3, pos[:, 1] - 0.2) < 6 * d
    numeric = (n_plus - n_minus) / (2 * h)
    assert np.abs(rate[inner] - numeric[inner]).max() < 1e-6 * np.abs(numeric[inner]).max()
    assert rate[c] > 0    # the field converges: compression


def _antisymmetric(pos, p, nl, d, n0, role):
    """The antisymmetric gradient stage as the run calls it (scheme.AntisymmetricGradient)."""
    from types import SimpleNamespace
    from mpsfloe.scheme import AntisymmetricGradient
    stage = AntisymmetricGradient(SimpleNamespace(re_nd_m=2.1 * d, n0_nd=n0), False)
    return stage.gradient(SimpleNamespace(pos_m=pos, pressure_Pa=p), role, nl)


def test_antisymmetric_gradient_conserves_momentum_in_a_closed_box():
    """The antisymmetric pair forces sum to zero over all particles, to round-off,
    whatever the pressure; the plain min-pressure form does not."""
    from mpsfloe.kernels.operators import neighborhood_minimum
    d = 0.01
    pos, nl, rng = _shaken_lattice(d, 2)
    kind = np.full(len(pos), FLUID, np.int8)
    role = roles(kind)
    p = 1000.0 + 200.0 * rng.normal(size=len(pos))
    n0, _ = lattice_constants(2.1)
    g = _antisymmetric(pos, p, nl, d, n0, role)
    scale = np.abs(g).sum(axis=0).max()
    assert np.abs(g.sum(axis=0)).max() < 1e-12 * scale
    pmin = neighborhood_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, role)
    plain = gradient_scalar(pos, p, pmin, nl.ptr, nl.idx, 2.1 * d, n0, role, False)
    assert np.abs(plain.sum(axis=0)).max() > 1e-3 * scale


def test_antisymmetric_gradient_of_a_hydrostatic_lattice_is_rho_g():
    """On the ideal lattice the antisymmetric model is exact for a linear field, e.g. the
    hydrostatic p = rho g (H - y). Subtracting the neighbourhood minima (p^_i + p^_j), as
    CMPS is written in our sources, would give 0 here: p - p^ is the same constant at
    every interior particle."""
    from mpsfloe.kernels.operators import neighborhood_minimum
    d = 0.01
    pos, c, nl = _lattice(d)
    role = roles(np.full(len(pos), FLUID, np.int8))
    n0, _ = lattice_constants(2.1)
    p = 1000.0 * 9.81 * (0.3 - pos[:, 1])
    g = _antisymmetric(pos, p, nl, d, n0, role)
    assert g[c] == pytest.approx([0.0, -9810.0], abs=1e-9 * 9810.0)
    pmin = neighborhood_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, role)
    minima_term = _antisymmetric(pos, pmin, nl, d, n0, role)
    assert np.abs(g[c] - minima_term[c]).max() < 1e-9 * 9810.0      # the cancellation


def _split(pos, p, nl, d, n0, kind, head_m, paired=False):
    """The split gradient stage as the run calls it (scheme.SplitGradient); paired: its
    pair form with the pair's mean corrective matrix (mps.split_pair_matrix = "corrected")."""
    from types import SimpleNamespace
    from mpsfloe.scheme import SplitGradient
    stage = SplitGradient(SimpleNamespace(re_nd_m=2.1 * d, n0_nd=n0), 1000.0 * 9.81 * head_m, paired)
    return stage.gradient(SimpleNamespace(pos_m=pos, pressure_Pa=p, kind=kind), roles(kind), nl)


def test_split_gradient_between_its_limits():
    """On a shaken lattice of fluid with a body patch: with the cap above every pressure
    the split gradient is the antisymmetric stage (so its pair forces sum to zero), with
    the cap at 0 it is the difference form of p, corrected in the fluid rows and plain in
    the body rows, each to round-off; with the cap at the median pressure it differs from
    both by more than 5 % of the gradient's scale."""
    from mpsfloe.state import BODY
    d = 0.01
    pos, nl, rng = _shaken_lattice(d, 7)
    kind = np.full(len(pos), FLUID, np.int8)
    kind[np.hypot(pos[:, 0] - 0.25, pos[:, 1] - 0.15) < 3 * d] = BODY
    role = roles(kind)
    n0, _ = lattice_constants(2.1)
    p = 1000.0 + 200.0 * rng.normal(size=len(pos))
    scale = np.abs(_antisymmetric(pos, p, nl, d, n0, role)).max()
    high = _split(pos, p, nl, d, n0, kind, 1.0)                  # cap 9.8 kPa > every p
    assert np.abs(high - _antisymmetric(pos, p, nl, d, n0, role)).max() < 1e-12 * scale
    assert np.abs(high.sum(axis=0)).max() < 1e-12 * scale
    zero = _split(pos, p, nl, d, n0, kind, 1e-12)
    fluid = kind == FLUID
    corrected = gradient_scalar(pos, p, p, nl.ptr, nl.idx, 2.1 * d, n0, role, True)
    plain = gradient_scalar(pos, p, p, nl.ptr, nl.idx, 2.1 * d, n0, role, False)
    assert np.abs(zero[fluid] - corrected[fluid]).max() < 1e-9 * scale
    assert np.abs(zero[~fluid] - plain[~fluid]).max() < 1e-9 * scale
    middle = _split(pos, p, nl, d, n0, kind, 0.1)                # cap 981 Pa, about the median
    assert np.abs(middle - high).max() > 0.05 * scale
    assert np.abs(middle - zero).max() > 0.05 * scale


def test_split_gradient_of_a_hydrostatic_lattice_is_rho_g():
    """The split gradient of p = rho g (H - y) under a free surface (the block of
    test_gradients_of_the_hydrostatic_field_under_a_free_surface), its cap 5 rows down:
    rho g exactly in every row below the surface, the rows at the cap's kink included
    (on the lattice the two parts sum to the plain model of p), and half of it in the
    surface row, as the antisymmetric form."""
    d = 0.01
    X, Y = np.meshgrid(np.arange(40) * d + d / 2, np.arange(20) * d + d / 2)
    pos = np.column_stack([X.ravel(), Y.ravel()])
    H = pos[:, 1].max()
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    kind = np.full(len(pos), FLUID, np.int8)
    n0, _ = lattice_constants(2.1)
    p = 1000.0 * 9.81 * (H - pos[:, 1])
    g = _split(pos, p, nl, d, n0, kind, 5 * d)
    column = np.abs(pos[:, 0] - 0.205) < 1e-9
    depth_d = np.round((H - pos[column, 1]) / d).astype(int)
    ratio = g[column, 1] / -9810.0
    assert np.abs(ratio[(depth_d >= 1) & (depth_d <= 10)] - 1.0).max() < 1e-9
    assert ratio[depth_d == 0][0] == pytest.approx(0.5, abs=0.01)


def test_paired_split_gradient_is_exact_on_a_strained_lattice_and_antisymmetric():
    """The split gradient's pair form with the pair's mean corrective matrix
    (split_pair_matrix = "corrected"): on a uniformly strained lattice (a shear of 0.15
    and stretches of +10 % and -8 %) the gradient of a linear pressure, all of it under
    the cap, is exact to round-off at every particle whose whole neighbourhood is
    lattice, where the plain pair form (2/n0 in place of the matrix) is off by more than
    5 %; on a shaken lattice with a body patch its pair forces still sum to zero."""
    from mpsfloe.state import BODY
    d = 0.01
    pos, c, nl = _lattice(d)
    strain = np.array([[1.10, 0.15], [0.0, 0.92]])
    pos = (pos - pos[c]) @ strain.T + pos[c]
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    kind = np.full(len(pos), FLUID, np.int8)
    n0, _ = lattice_constants(2.1)
    slope = np.array([300.0, -9810.0])
    p = 5000.0 + (pos - pos[c]) @ slope
    interior = np.hypot(*(pos - pos[c]).T) < 0.06
    paired = _split(pos, p, nl, d, n0, kind, 10.0, paired=True)     # cap above every p
    plain = _split(pos, p, nl, d, n0, kind, 10.0)
    assert np.abs(paired[interior] - slope).max() < 1e-9 * 9810.0
    assert np.abs(plain[interior] - slope).max() > 0.05 * 9810.0
    pos, nl, rng = _shaken_lattice(d, 7)
    kind = np.full(len(pos), FLUID, np.int8)
    kind[np.hypot(pos[:, 0] - 0.25, pos[:, 1] - 0.15) < 3 * d] = BODY
    p = 1000.0 + 200.0 * rng.normal(size=len(pos))
    g = _split(pos, p, nl, d, n0, kind, 1.0, paired=True)
    assert np.abs(g.sum(axis=0)).max() < 1e-12 * np.abs(g).max()


@pytest.mark.parametrize("model", [0, 1])
def test_space_potential_particles_stand_for_the_missing_neighbours(model):
    """SPP (Tsuruta, Khayyer & Gotoh 2015) as the PPE sees them, on a lattice block: the
    lattice sum of the Laplacian model is what an interior particle's neighbours sum to;
    a particle with its full neighbourhood is not deficient (n = n0) and has no SPP; a
    top-row particle is deficient and its SPP carries the part of the sum (at re_lap =
    3.1 d) that its neighbours lack; a lone particle's SPP carries all of it."""
    from mpsfloe.kernels.operators import (laplacian_coefficient, lattice_laplacian_density,
                                           space_potential_particles)
    d, re_lap = 0.01, 3.1 * 0.01
    pos, c, _ = _lattice(d)
    pos = np.vstack([pos, [[0.9, 0.9]]])          # a lone particle, far from the block
    nl = NeighborList((0.0, 0.0), (1.0, 1.0), 3.7 * d, 0.6 * d)
    nl.build(pos)
    n0, _ = lattice_constants(2.1)
    n = number_density(pos, nl.ptr, nl.idx, 2.1 * d)
    deficient = n < n0 * (1.0 - 1e-12)           # off the lattice's round-off
    lap0 = lattice_laplacian_density(model, re_lap, d)

    def neighbours_sum(i):
        return sum(laplacian_coefficient(model, np.hypot(*(pos[j] - pos[i])), re_lap)
                   for j in nl.idx[nl.ptr[i]:nl.ptr[i + 1]])

    assert neighbours_sum(c) == pytest.approx(lap0, rel=1e-12)
    lap_s = space_potential_particles(pos, deficient, nl.ptr, nl.idx, model, re_lap, lap0)
    top = int(np.argmin(np.hypot(pos[:-1, 0] - 0.3, pos[:-1, 1] - 0.32)))
    assert not deficient[c] and lap_s[c] == 0.0
    assert deficient[top] and lap_s[top] == pytest.approx(lap0 - neighbours_sum(top), rel=1e-10)
    assert lap_s[top] > 0.2 * lap0
    assert deficient[-1] and lap_s[-1] == pytest.approx(lap0)


@pytest.mark.parametrize("model", [0, 1])
def test_extrapolated_space_potential_is_exact_for_hydrostatic_water(model):
    """mps.space_potential_pressure = "extrapolated": on a lattice block with its free
    surface half a spacing above the top row (H = y_top + d/2) and the hydrostatic field
    p = rho g (H - y), the PPE row of each particle of the middle column's top three rows
    (the top two deficient at re = 2.1 d, the third short of the sites 3 d above in its
    Laplacian), sum_j a_ij (p_j - p_i) - c_i p_i, vanishes to round-off for both
    Laplacian models: the missing sites carry the pressure extrapolated to zero at the
    surface. The paper's p = 0 at the sites ("zero") leaves the top two rows off by a
    quarter or more of their own neighbour sum and the third by all of it (it has no
    SPP). The fourth row down is complete: nothing."""
    from mpsfloe.kernels.operators import (laplacian_coefficient, lattice_laplacian_density,
                                           space_potential_extrapolated, space_potential_particles)
    d, re_lap = 0.01, 3.1 * 0.01
    pos, _, nl = _lattice(d)
    n0, _ = lattice_constants(2.1)
    n = number_density(pos, nl.ptr, nl.idx, 2.1 * d)
    deficient = n < n0 * (1.0 - 1e-12)
    lap0 = lattice_laplacian_density(model, re_lap, d)
    H = pos[:, 1].max() + 0.5 * d
    p = 1000.0 * 9.81 * (H - pos[:, 1])
    linear = space_potential_extrapolated(pos, deficient, nl.ptr, nl.idx, model, re_lap, lap0, d)
    zero = space_potential_particles(pos, deficient, nl.ptr, nl.idx, model, re_lap, lap0)

    def neighbour_term(i):
        js = nl.idx[nl.ptr[i]:nl.ptr[i + 1]]
        return sum(laplacian_coefficient(model, np.hypot(*(pos[j] - pos[i])), re_lap) * (p[j] - p[i]) for j in js)

    column = np.flatnonzero(np.isclose(pos[:, 0], 0.3) & (pos[:, 1] > H - 4 * d))
    assert deficient[column].tolist() == [False, False, True, True]   # bottom to top
    for i in column[1:]:
        term = neighbour_term(i)
        assert term - linear[i] * p[i] == pytest.approx(0.0, abs=1e-10 * abs(term))
        assert abs(term - zero[i] * p[i]) > 0.25 * abs(term)
    assert linear[column[0]] == pytest.approx(0.0, abs=1e-9 * lap0)
    assert neighbour_term(column[0]) == pytest.approx(0.0, abs=1e-9 * abs(neighbour_term(column[1])))


def test_space_potential_divergence_source_reads_the_motion_not_the_deficit():
    """mps.space_potential_source = "divergence": a deficient particle's PPE source is
    -<div u*>_i / dt (Tanaka & Masunaga's velocity-divergence source), so on a lattice
    block at rest or in a rigid rotation it is zero at the top rows (where the density
    source would read their deficit n < n0 as an expansion of several per cent), and in
    a uniform expansion u = c r it is -2 c (n_i / n0) / dt: the MPS divergence of the
    particle's own neighbours; a divergence beyond mps.space_potential_divergence_limit_1_s
    is held there. "zero" gives zero whatever the motion. Only the deficient particles'
    rows are computed (the PPE reads no other)."""
    from types import SimpleNamespace
    from mpsfloe.config import load_case
    from mpsfloe.model import Model
    from mpsfloe.scheme import SpacePotentialSurface
    d, dt, c = 0.01, 1e-3, 0.5
    case, _ = load_case("hydrostatic", [f"particles.spacing_m={d}", 'mps.scheme="standard"', 'mps.surface="spp"',
                                        'mps.space_potential_source="divergence"'])
    model = Model.from_case(case)
    pos, centre, _ = _lattice(d)
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d, 2.1 * d)
    nl.build(pos)
    n = number_density(pos, nl.near.ptr, nl.near.idx, model.re_nd_m)
    top = int(np.argmin(np.hypot(pos[:, 0] - 0.3, pos[:, 1] - 0.32)))
    assert n[top] < 0.8 * model.n0_nd                     # a deficient top-row particle
    role = roles(np.full(len(pos), FLUID, np.int8))
    rel = pos - pos[centre]
    deficient = n < model.n0_nd
    assert deficient[top] and deficient.sum() > 20
    stage = SpacePotentialSurface.from_case(case, model)
    for vel, expected in ((np.zeros_like(pos), 0.0 * n),
                          (np.column_stack([-rel[:, 1], rel[:, 0]]) * 3.0, 0.0 * n),
                          (c * rel, -2.0 * c * n / model.n0_nd / dt)):
        s = SimpleNamespace(pos_m=pos, vel_m_s=vel, number_density=n, count=len(pos))
        b = stage.deficient_source(s, role, nl, dt, np.zeros(len(pos)), deficient)
        assert b[deficient] == pytest.approx(expected[deficient], abs=1e-9 * 2 * c / dt)
    s = SimpleNamespace(pos_m=pos, vel_m_s=100.0 * c * rel, number_density=n, count=len(pos))
    held = stage.deficient_source(s, role, nl, dt, np.zeros(len(pos)), deficient)[top]   # div u = 100 n / n0 /s
    assert held == pytest.approx(-case.mps.space_potential_divergence_limit_1_s / dt, rel=1e-12)
    zero = SpacePotentialSurface.from_case(load_case("hydrostatic", ['mps.scheme="standard"',
                                                                     'mps.surface="spp"'])[0], model)
    assert not zero.deficient_source(s, role, nl, dt, np.zeros(len(pos)), deficient).any()


def test_space_potential_blend_is_continuous_in_the_number_density():
    """mps.space_potential_blend = [lo, hi]: a deficient particle's source is the space
    potential source (here the paper's zero) for n*/n0 <= lo, the scheme's own for
    n*/n0 >= hi and linear between, so it is continuous in n* (no flag). [1, 1], the
    default, gives the space potential source to every n* < n0 (the paper's)."""
    from types import SimpleNamespace
    from mpsfloe.config import load_case
    from mpsfloe.model import Model
    from mpsfloe.scheme import SpacePotentialSurface
    ratio = np.array([0.6, 0.9, 0.95, 0.96, 0.97, 0.98, 0.99, 0.995])
    scheme_source = np.full(len(ratio), 7.0)
    case, _ = load_case("hydrostatic", ['mps.scheme="standard"', 'mps.surface="spp"',
                                        "mps.space_potential_blend=[0.95, 0.99]"])
    model = Model.from_case(case)
    s = SimpleNamespace(number_density=ratio * model.n0_nd, count=len(ratio))
    b = SpacePotentialSurface.from_case(case, model).deficient_source(s, None, None, 1e-3, scheme_source, ratio < 1)
    assert b == pytest.approx(7.0 * np.array([0, 0, 0, 0.25, 0.5, 0.75, 1, 1]), abs=1e-12)
    paper = SpacePotentialSurface.from_case(load_case("hydrostatic", ['mps.scheme="standard"',
                                                                      'mps.surface="spp"'])[0], model)
    assert not paper.deficient_source(s, None, None, 1e-3, scheme_source, ratio < 1).any()


def test_gradients_of_the_hydrostatic_field_under_a_free_surface():
    """A lattice block of water whose top row is the free surface (p = 0 there, p = rho g
    (H - y) below): both the antisymmetric and the min-pressure gradient give rho g in
    every row below the surface, to 1 % (the min-pressure one is 0.8 % low in the row
    just below it, the antisymmetric one exact), and half of it in the surface row. So the
    antisymmetric gradient's too-fast sloshing mode (docs/validation.md, "Sloshing") is
    not an error of the static field under the surface."""
    from mpsfloe.kernels.operators import neighborhood_minimum
    d = 0.01
    X, Y = np.meshgrid(np.arange(40) * d + d / 2, np.arange(20) * d + d / 2)
    pos = np.column_stack([X.ravel(), Y.ravel()])
    H = pos[:, 1].max()
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 3.7 * d, 0.6 * d)
    nl.build(pos)
    role = roles(np.full(len(pos), FLUID, np.int8))
    n0, _ = lattice_constants(2.1)
    p = 1000.0 * 9.81 * (H - pos[:, 1])
    anti = _antisymmetric(pos, p, nl, d, n0, role)
    pmin = neighborhood_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, role)
    plain = gradient_scalar(pos, p, pmin, nl.ptr, nl.idx, 2.1 * d, n0, role, False)
    column = np.abs(pos[:, 0] - 0.205) < 1e-9          # away from the block's sides
    depth_d = np.round((H - pos[column, 1]) / d).astype(int)
    for g in (anti, plain):
        ratio = g[column, 1] / -9810.0
        assert np.abs(ratio[(depth_d >= 1) & (depth_d <= 10)] - 1.0).max() < 0.01
        assert ratio[depth_d == 0][0] == pytest.approx(0.5, abs=0.01)
    assert np.abs(anti[column, 1][(depth_d >= 1) & (depth_d <= 10)] / -9810.0 - 1.0).max() < 1e-9


def test_gradient_from_minimum_is_the_gradient_of_the_neighbourhood_minimum():
    """The fused kernel (the neighbourhood minimum found in the gradient's own pass) gives
    gradient_scalar with neighborhood_minimum as its reference, on a jittered lattice
    with and without the corrective matrix, and with the space potential floor p^ <= 0
    where it is asked for."""
    from mpsfloe.kernels.operators import gradient_from_minimum, neighborhood_minimum
    d = 0.01
    pos, nl, rng = _shaken_lattice(d, 5)
    role = roles(np.full(len(pos), FLUID, np.int8))
    n0, _ = lattice_constants(2.1)
    p = 1000.0 + 200.0 * rng.normal(size=len(pos))
    floor = rng.random(len(pos)) < 0.1
    pmin = neighborhood_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, role)
    for corrected in (False, True):
        ref = gradient_scalar(pos, p, pmin, nl.ptr, nl.idx, 2.1 * d, n0, role, corrected)
        got = gradient_from_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, n0, role, corrected, np.zeros(0, bool))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    ref = gradient_scalar(pos, p, np.where(floor, np.minimum(pmin, 0.0), pmin), nl.ptr, nl.idx, 2.1 * d, n0,
                          role, False)
    got = gradient_from_minimum(pos, p, nl.ptr, nl.idx, 2.1 * d, n0, role, False, floor)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_the_step_updates_are_the_masked_numpy_updates_bit_for_bit():
    """kernels/motion.py: the predictor, the correction and the largest speed give what the
    masked numpy lines give (eqs. 1 and 2), bit for bit, and leave the particles that do
    not move where they are."""
    from mpsfloe.kernels.motion import correct, max_speed_m_s, predict
    from mpsfloe.state import MOVES
    rng = np.random.default_rng(3)
    n, dt = 1000, 7.3e-4
    vel, pos, acc, grad = (rng.normal(size=(n, 2)) for _ in range(4))
    rho = rng.uniform(900.0, 1000.0, n)
    role = np.where(rng.random(n) < 0.7, MOVES, 0).astype(np.uint8)
    moving = role != 0
    v, p = vel.copy(), pos.copy()
    predict(v, p, acc, role, MOVES, dt, False)
    v_np, p_np = vel + acc * dt, pos.copy()
    p_np[moving] += v_np[moving] * dt
    assert np.array_equal(v, v_np) and np.array_equal(p, p_np)
    correct(v, p, grad, rho, role, MOVES, dt, False)
    a = -grad[moving] / rho[moving, None]
    v_np[moving] += a * dt
    p_np[moving] += a * dt * dt
    assert np.array_equal(v, v_np) and np.array_equal(p, p_np)
    assert np.array_equal(p[~moving], pos[~moving])
    v[np.flatnonzero(~moving)[0]] = (50.0, 0.0)   # a wall's speed does not count
    assert max_speed_m_s(v, role, MOVES) == np.sqrt((v[moving] ** 2).sum(axis=1).max())


def test_the_verlet_updates_are_drift_kick_drift_and_exact_in_free_fall():
    """time.integrator = "verlet" (kernels/motion.py, half_drift): r* = r + dt/2 u, u* = u +
    dt a, then u = u* - dt grad p / rho and r = r* + dt/2 u. Under a constant acceleration it
    is exact, r = r0 + u0 t + a t^2 / 2 at every step, where the seed's euler form is off by
    a t dt / 2; and a harmonic restoring force evaluated at r* (a pressure solved there) keeps
    the oscillator's energy bounded (the euler form loses it at the rate omega^2 dt per unit
    time: docs/validation.md, "The time integrator")."""
    from mpsfloe.kernels.motion import correct, predict
    from mpsfloe.state import MOVES
    role = np.array([MOVES], np.uint8)
    rho = np.ones(1)
    dt, steps = 1.0e-3, 1000
    g = np.array([[0.3, -9.81]])
    exact = np.array([[0.1, 0.2]]) + np.array([[0.5, 1.0]]) * dt * steps + 0.5 * g * (dt * steps) ** 2
    for half_drift, err in ((True, 1e-10), (False, 0.5 * 9.81 * dt * steps * dt * 0.99)):
        v, p = np.array([[0.5, 1.0]]), np.array([[0.1, 0.2]])
        for _ in range(steps):
            predict(v, p, g, role, MOVES, dt, half_drift)
            correct(v, p, np.zeros((1, 2)), rho, role, MOVES, dt, half_drift)
        off = np.abs(p - exact).max()
        assert (off < err) if half_drift else (off > err)
    omega = 8.5   # the deep box's mode (rad/s); dt = 2 ms, 4 s
    dt = 2.0e-3
    energy = {}
    for half_drift in (True, False):
        v, p = np.array([[0.0, 0.0]]), np.array([[0.02, 0.0]])
        for _ in range(2000):
            predict(v, p, np.zeros((1, 2)), role, MOVES, dt, half_drift)
            correct(v, p, omega ** 2 * p, rho, role, MOVES, dt, half_drift)
        energy[half_drift] = (v[0, 0] ** 2 + omega ** 2 * p[0, 0] ** 2) / (omega * 0.02) ** 2
    assert abs(energy[True] - 1.0) < 0.01
    assert abs(energy[False] - np.exp(-omega ** 2 * dt * 4.0)) < 0.05


def test_lattice_constants_are_those_of_the_arrangement_in_use():
    """n0 and lambda of the hexagonal arrangement (a = 1.072 d, whose n0 at 2.1 d is the
    square lattice's) summed by hand over its sites, and a case that starts hexagonal takes
    them: its Laplacian of a quadratic field over the hexagonal sites is exact (the square
    lattice's constants read it 3.7 % high at re = 3.1 d)."""
    import math
    from mpsfloe.config import load_case
    from mpsfloe.kernels.operators import hexagonal_spacing_d, lattice_constants
    from mpsfloe.model import Model
    a = hexagonal_spacing_d(2.1)
    pts = [((i + 0.5 * (j % 2)) * a, j * a * math.sqrt(3) / 2) for i in range(-6, 7) for j in range(-6, 7)]
    r = np.array([math.hypot(x, y) for x, y in pts])
    r = r[(r > 0) & (r < 3.1)]
    w = 3.1 / r - 1
    n0, lam = lattice_constants(3.1, "hexagonal", a)
    assert n0 == pytest.approx(w.sum(), rel=1e-12) and lam == pytest.approx((r * r * w).sum() / w.sum(), rel=1e-12)
    sq_n0, sq_lam = lattice_constants(3.1)
    assert n0 * lam / (sq_n0 * sq_lam) == pytest.approx(1.0367, abs=1e-4)
    case, _ = load_case("hydrostatic")
    assert case.fluid_arrangement == "hexagonal"
    m = Model.from_case(case)
    d = case.particles.spacing_m
    assert m.arrangement == "hexagonal" and m.lattice_a_d == pytest.approx(a)
    assert m.n0_lap == pytest.approx(n0) and m.lambda_lap_m2 == pytest.approx(lam * d * d)
    # <lap phi> = 2D / (lambda n0) sum_j (phi_j - phi_i) w_ij for phi = x^2 + y^2 (lap = 4)
    hex_sum = (r * r * w).sum() * d * d
    assert 4.0 / (m.lambda_lap_m2 * m.n0_lap) * hex_sum == pytest.approx(4.0, rel=1e-12)
    assert 4.0 / (sq_lam * d * d * sq_n0) * hex_sum == pytest.approx(4.0 * 1.0367, rel=1e-4)
    square, _ = load_case("hydrostatic", ['particles.arrangement="square"'])
    assert Model.from_case(square).n0_lap == pytest.approx(sq_n0)


def _filter_lattice(d, nx, ny, arrangement="square"):
    """A block of fluid particles on the square or the hexagonal arrangement (a = 1.072 d,
    hexagonal_spacing_d) with its neighbour list; (pos, role, body, nl, the ideal n0 at 2.1 d)."""
    from mpsfloe.kernels.operators import hexagonal_spacing_d
    from mpsfloe.state import roles as role_of
    if arrangement == "square":
        i, j = np.meshgrid(np.arange(nx), np.arange(ny))
        pos = np.column_stack([i.ravel(), j.ravel()]).astype(float) * d
        n0 = lattice_constants(2.1)[0]
    else:
        a = hexagonal_spacing_d(2.1)
        i, j = np.meshgrid(np.arange(nx), np.arange(ny))
        pos = np.column_stack([((i + 0.5 * (j % 2)) * a).ravel(), (j * a * np.sqrt(3) / 2).ravel()]) * d
        n0 = lattice_constants(2.1, "hexagonal", a)[0]
    nl = NeighborList(pos.min(axis=0) - d, np.ptp(pos, axis=0) + 2 * d, 2.7 * d, 0.6 * d)
    nl.build(pos)
    kind = np.full(pos.shape[0], FLUID, np.int8)
    return pos, role_of(kind), np.full(pos.shape[0], -1, np.int64), nl, n0


def test_biharmonic_filter_damps_a_long_wave_as_its_symbol_says_and_keeps_momentum():
    """The velocity filter (kernels/operators.biharmonic_filter_acceleration) on a plane
    wave u = (sin k x, 0), 40 spacings long, over the hexagonal arrangement: at particles two
    radii from every edge a = -(r / 4) S^2 u with S = sum_j (cos k x_j - 1) w_j / n0 the
    operator's own symbol (to 1e-9), and S^2 within 3 % of the continuum (lambda k^2 / 4)^2
    (the docstring's rate r (lambda k^2 / 8)^2, here 4e-5 r); on random velocities the
    fluid's momentum is kept to round-off."""
    from mpsfloe.kernels.operators import biharmonic_filter_acceleration, hexagonal_spacing_d
    d, rate = 0.01, 200.0
    pos, role, body, nl, n0 = _filter_lattice(d, 120, 40, "hexagonal")
    k = 2 * np.pi / (40 * d)
    vel = np.column_stack([np.sin(k * pos[:, 0]), np.zeros(pos.shape[0])])
    acc = biharmonic_filter_acceleration(pos, vel, role, body, nl.near.ptr, nl.near.idx, 2.1 * d, n0, rate)
    lo, hi = pos.min(axis=0) + 4.5 * d, pos.max(axis=0) - 4.5 * d
    inner = np.all((pos > lo) & (pos < hi), axis=1) & (np.abs(vel[:, 0]) > 0.5)
    c = int(np.flatnonzero(inner)[0])
    r = pos - pos[c]
    w = np.array([weight(x, 2.1 * d) for x in np.hypot(r[:, 0], r[:, 1])])
    symbol = float(((np.cos(k * r[:, 0]) - 1.0) * w).sum() / n0)
    assert np.allclose(acc[inner, 0], -(rate / 4) * symbol ** 2 * vel[inner, 0], rtol=1e-9, atol=1e-12)
    assert np.abs(acc[inner, 1]).max() < 1e-9 * np.abs(acc[inner, 0]).max()
    lam = lattice_constants(2.1, "hexagonal", hexagonal_spacing_d(2.1))[1] * d * d
    assert symbol ** 2 == pytest.approx((lam * k * k / 4) ** 2, rel=0.03)
    rng = np.random.default_rng(5)
    vel = rng.normal(0.0, 0.01, pos.shape)
    acc = biharmonic_filter_acceleration(pos, vel, role, body, nl.near.ptr, nl.near.idx, 2.1 * d, n0, rate)
    assert np.abs(acc.sum(axis=0)).max() < 1e-12 * np.abs(acc).sum()


def test_biharmonic_filter_damps_the_particle_scale_mode_at_most_at_its_rate():
    """The checkerboard u = ((-1)^(i+j), 0) on the square lattice, the shortest mode: damped
    (a = -c r u with 0 < c <= 1; c = 0.45 for w at re = 2.1 d, from S = -1.35), walls and a
    body among the particles take no part (zero acceleration) and do not enter the fluid's
    sums (a particle beside them is filtered as if they were absent)."""
    from mpsfloe.kernels.operators import biharmonic_filter_acceleration
    from mpsfloe.state import WALL, roles as role_of
    d, rate = 0.01, 200.0
    pos, role, body, nl, n0 = _filter_lattice(d, 30, 30)
    i, j = np.rint(pos / d).astype(int).T
    vel = np.column_stack([(-1.0) ** (i + j), np.zeros(pos.shape[0])])
    acc = biharmonic_filter_acceleration(pos, vel, role, body, nl.near.ptr, nl.near.idx, 2.1 * d, n0, rate)
    inner = (i >= 5) & (i < 25) & (j >= 5) & (j < 25)
    c = -acc[inner, 0] / (rate * vel[inner, 0])
    assert np.allclose(c, c[0], rtol=1e-9) and 0.0 < c[0] <= 1.0
    assert c[0] == pytest.approx(0.45, abs=0.01)
    kind = np.where(i < 3, WALL, FLUID).astype(np.int8)    # three columns of wall
    body = np.where((i > 26) & (j > 26), 0, -1)             # and a body's corner
    acc2 = biharmonic_filter_acceleration(pos, vel, role_of(kind), body, nl.near.ptr, nl.near.idx, 2.1 * d, n0,
                                          rate)
    assert not acc2[(kind == WALL) | (body >= 0)].any()
    assert np.array_equal(acc2[inner & (i >= 8) & (i < 20) & (j < 20)], acc[inner & (i >= 8) & (i < 20) & (j < 20)])
