"""Floating rigid bodies: projection (eqs. 6-9), rigidity, free flight, buoyancy, contact."""
import numpy as np
import pytest

from mpsfloe.bodies import project_velocities
from mpsfloe.config import load_case
from mpsfloe.simulation import Simulation
from mpsfloe.state import BODY, FLUID

pytestmark = pytest.mark.slow    # whole-case simulations: `make test-fast` leaves them out

FLOE_DRAFT_M = 0.91 * 0.04


def test_projection_conserves_momentum():
    """T and omega from eqs. 6-8 keep the linear and angular momentum of the provisional velocities."""
    rng = np.random.default_rng(3)
    n_per, K = 40, 5
    body = np.repeat(np.arange(K), n_per)
    pos = rng.random((n_per * K, 2)) * 0.1 + body[:, None] * 0.5
    vel = rng.normal(size=(n_per * K, 2))
    c = np.array([pos[body == k].mean(axis=0) for k in range(K)])
    q = pos - c[body]
    T, omega = project_velocities(q, vel, body, K)
    u = T[body] + omega[body, None] * np.column_stack([-q[:, 1], q[:, 0]])
    for k in range(K):
        m = body == k
        assert np.allclose(u[m].sum(axis=0), vel[m].sum(axis=0), rtol=0, atol=1e-12)
        L_before = (q[m, 0] * vel[m, 1] - q[m, 1] * vel[m, 0]).sum()
        L_after = (q[m, 0] * u[m, 1] - q[m, 1] * u[m, 0]).sum()
        assert abs(L_after - L_before) < 1e-12 * max(1.0, abs(L_before))


def _free_flight_case(update="rotate", integrator="euler"):
    return load_case("floe_at_rest", [
        "fluid_regions.0.y_max_m=0.02", "fluid_regions.0.x_max_m=0.02",  # a speck of water far away
        "bodies.0.center_m=[0.3, 0.4]", "bodies.0.velocity_m_s=[0.3, 0.5]",
        "bodies.0.omega_rad_s=4.0", "bodies.0.angle_deg=10.0",
        f'body_model.rigid_update="{update}"', "time.end_time_s=0.25", "time.max_dt_s=5e-4",
        f'time.integrator="{integrator}"'])[0]


def test_free_flight_follows_ballistics_and_stays_rigid():
    case = _free_flight_case()
    sim = Simulation(case)
    s0 = sim.particles
    b = s0.kind == BODY
    ids = s0.id[b]
    p0 = s0.pos_m[b]
    d0 = np.linalg.norm(p0[:, None] - p0[None], axis=-1)
    sim.run()
    t = sim.time_s
    g = -case.fluid.gravity_m_s2
    x = np.array([0.3 + 0.3 * t, 0.4 + 0.5 * t + 0.5 * g * t * t])
    B = sim.bodies
    # symplectic Euler on a constant force: x_n = x0 + v0 t + g t (t + dt)/2 for fixed dt
    dt = sim.dts[0]
    x_euler = np.array([0.3 + 0.3 * t, 0.4 + 0.5 * t + 0.5 * g * t * (t + dt)])
    assert np.abs(B.centroid_m[0] - x_euler).max() < 1e-9
    assert abs(B.centroid_m[0, 1] - x[1]) < 0.5 * abs(g) * t * dt + 1e-12
    assert abs(B.angle_rad[0] - (np.radians(10.0) + 4.0 * t)) < 1e-9
    s = sim.particles
    order = np.argsort(s.id[s.kind == BODY])
    p = s.pos_m[s.kind == BODY][order]
    assert (np.sort(ids) == s.id[s.kind == BODY][order]).all()
    d1 = np.linalg.norm(p[:, None] - p[None], axis=-1)
    assert np.abs(d1 - d0[np.argsort(ids)][:, np.argsort(ids)]).max() < 1e-9 * d0.max()


def test_free_flight_under_the_verlet_integrator_is_exact():
    """time.integrator = "verlet": the body drifts half a step with its start velocity and
    half with its new one (RigidBodies.moving_velocities), so free flight under gravity is
    x0 + v0 t + g t^2 / 2 to round-off (the euler form is off by g t dt / 2, above), the
    spin exact, the body rigid."""
    sim = Simulation(_free_flight_case(integrator="verlet"))
    s0 = sim.particles
    p0 = s0.pos_m[s0.kind == BODY][np.argsort(s0.id[s0.kind == BODY])]
    sim.run()
    t, g = sim.time_s, -sim.case.fluid.gravity_m_s2
    B = sim.bodies
    assert np.abs(B.centroid_m[0] - [0.3 + 0.3 * t, 0.4 + 0.5 * t + 0.5 * g * t * t]).max() < 1e-9
    assert abs(B.angle_rad[0] - (np.radians(10.0) + 4.0 * t)) < 1e-9
    s = sim.particles
    p = s.pos_m[s.kind == BODY][np.argsort(s.id[s.kind == BODY])]
    d0, d1 = (np.linalg.norm(q[:, None] - q[None], axis=-1) for q in (p0, p))
    assert np.abs(d1 - d0).max() < 1e-9 * d0.max()


def test_seed_update_inflates_a_spinning_body():
    """Eq. 10 moves particles along tangents: the spinning floe grows (docs/physics.md)."""
    sim = Simulation(_free_flight_case("seed"))
    b = sim.particles.kind == BODY
    r0 = np.linalg.norm(sim.particles.pos_m[b] - sim.particles.pos_m[b].mean(axis=0), axis=1).mean()
    sim.run()
    p = sim.particles.pos_m[sim.particles.kind == BODY]
    r1 = np.linalg.norm(p - p.mean(axis=0), axis=1).mean()
    assert r1 > r0 * (1 + 1e-4)


def _float_run(overrides, end_time_s=1.0, window=(0.4, 1.0)):
    case, _ = load_case("floe_at_rest", [f"time.end_time_s={end_time_s}", *overrides])
    sim = Simulation(case)
    d = case.particles.spacing_m
    still = case.fluid_regions[0].y_max_m
    thickness = case.bodies[0].thickness_m
    ys, angles, levels = [], [], []
    while sim.time_s < end_time_s - 1e-12:
        sim.step()
        if window[0] <= sim.time_s <= window[1]:
            s = sim.particles
            f = s.kind == FLUID
            x, y = s.pos_m[f].T
            far = (x < 0.12) | (x > 0.48)
            levels.append(np.sort(y[far])[-int(round(0.24 / d)):].mean() + d / 2)
            ys.append(sim.bodies.centroid_m[0, 1])
            angles.append(np.degrees(sim.bodies.angle_rad[0]))
    draft = np.mean(levels) - (np.mean(ys) - thickness / 2)
    return draft, np.abs(angles).max(), d, sim, still


@pytest.mark.parametrize("spacing, integrator", [(0.01, "euler"), (0.005, "euler"), (0.01, "verlet")])
def test_floe_floats_at_its_draft(spacing, integrator):
    draft, tilt, d, _, _ = _float_run([f"particles.spacing_m={spacing}", f'time.integrator="{integrator}"'])
    assert abs(draft - FLOE_DRAFT_M) < 0.3 * d, draft
    assert tilt < 3.0


def test_floe_released_high_settles_to_the_same_draft():
    draft, tilt, d, _, _ = _float_run(["bodies.0.center_m=[0.30, 0.2936]"], end_time_s=1.2,
                                      window=(0.6, 1.2))
    assert abs(draft - FLOE_DRAFT_M) < 0.3 * d, draft


def test_half_density_body_floats_at_half_thickness():
    draft, tilt, d, _, _ = _float_run(["bodies.0.specific_gravity=0.5", "bodies.0.center_m=[0.30, 0.30]"])
    assert abs(draft - 0.02) < 0.3 * d, draft


def test_heavy_body_sinks_to_the_bed():
    case, _ = load_case("floe_at_rest", ["bodies.0.specific_gravity=1.2", "bodies.0.center_m=[0.3, 0.08]",
                                         "time.end_time_s=1.5"])
    sim = Simulation(case)
    sim.run()
    bottom = sim.bodies.centroid_m[0, 1] - 0.02
    assert bottom < 1.5 * case.particles.spacing_m  # resting on the bed (at y = 0)
    assert bottom > 0.0


def test_tilted_floe_rights_itself():
    """Metacentric height about 2.1 cm > 0: released at 15 degrees, the floe turns back."""
    _, _, _, sim, _ = _float_run(["bodies.0.angle_deg=15.0"], end_time_s=1.0, window=(0.9, 1.0))
    assert abs(np.degrees(sim.bodies.angle_rad[0])) < 5.0


def test_floes_in_a_dam_break_surge_stay_rigid():
    """Three floes on the bed hit by the surge: every pairwise distance inside a body is
    kept to 1e-9 (relative) while the surge moves them."""
    case, _ = load_case("dam_break", [
        "particles.spacing_m=0.01", "time.end_time_s=0.3", "domain.on_exit=\"remove\"",
        'bodies=[{name="floe", length_m=0.10, thickness_m=0.04, center_m=[0.40, 0.035],'
        ' specific_gravity=0.91, count=3, pitch_m=[0.13, 0.0]}]'])
    sim = Simulation(case)
    s = sim.particles
    order0 = np.argsort(s.id[s.kind == BODY])
    ref = s.pos_m[s.kind == BODY][order0]
    body_of = s.body[s.kind == BODY][order0]
    ref_d = {k: np.linalg.norm(ref[body_of == k][:, None] - ref[body_of == k][None], axis=-1)
             for k in range(3)}
    start = sim.bodies.centroid_m.copy()
    worst = 0.0
    while sim.time_s < 0.3 - 1e-12:
        sim.step()
        if sim.steps % 25 == 0:
            s = sim.particles
            b = s.kind == BODY
            p = s.pos_m[b][np.argsort(s.id[b])]
            for k in range(3):
                dk = np.linalg.norm(p[body_of == k][:, None] - p[body_of == k][None], axis=-1)
                worst = max(worst, np.abs(dk - ref_d[k]).max() / ref_d[k].max())
    assert np.abs(sim.bodies.centroid_m - start).max() > 0.05  # the surge did move them
    assert worst < 1e-9


def test_polygon_body_particles_fill_its_outline():
    """A triangular body turned by 30 degrees: particles inside the outline, spaced d apart,
    centroid at the lattice mean near the triangle's centroid, and fluid cleared around it."""
    from matplotlib.path import Path as MplPath
    from scipy.spatial import cKDTree
    tri = [[0.25, 0.25], [0.35, 0.25], [0.30, 0.33]]
    case, _ = load_case("floe_at_rest", [
        f'bodies=[{{name="wedge", shape="polygon", vertices_m={tri}, angle_deg=30.0, specific_gravity=0.91}}]'])
    sim = Simulation(case)
    s = sim.particles
    b = s.pos_m[s.kind == BODY]
    assert len(b) > 15
    assert MplPath(np.array(tri)).contains_points(b).all()
    assert np.abs(sim.bodies.centroid_m[0] - b.mean(axis=0)).max() < 1e-12
    assert np.abs(b.mean(axis=0) - np.mean(tri, axis=0)).max() < case.particles.spacing_m
    assert cKDTree(b).query(b, k=2)[0][:, 1].min() > 0.999 * case.particles.spacing_m
    fluid = s.pos_m[s.kind == FLUID]
    assert cKDTree(b).query(fluid)[0].min() >= 0.75 * case.particles.spacing_m - 1e-12


def _min_gaps(sim):
    """Smallest distance (in d) between particles of different bodies, and body-wall."""
    from mpsfloe.kernels.contact import nearest_obstacle
    from mpsfloe.state import roles
    s = sim.particles
    near, dist = nearest_obstacle(s.pos_m, roles(s.kind), s.body, sim.nlist.ptr, sim.nlist.idx,
                                  3.0 * sim.model.spacing_m)
    hit = near >= 0
    other_body = hit & (s.kind[np.maximum(near, 0)] == BODY)
    d = sim.model.spacing_m
    bb = dist[other_body].min() / d if other_body.any() else np.inf
    bw = dist[hit & ~other_body].min() / d if (hit & ~other_body).any() else np.inf
    return bb, bw


def test_floes_in_a_surge_do_not_pass_through_each_other_or_the_wall():
    """Three floes carried by the dam-break surge into the far wall and into each other:
    particles of different bodies, and of a body and a wall, stay at least 0.9 d apart
    (they touch at 1 d)."""
    case, _ = load_case("dam_break", [
        "particles.spacing_m=0.01", "time.end_time_s=0.7", "domain.on_exit=\"remove\"",
        'bodies=[{name="floe", length_m=0.10, thickness_m=0.04, center_m=[0.62, 0.035],'
        ' specific_gravity=0.91, count=3, pitch_m=[0.12, 0.0]}]'])
    sim = Simulation(case)
    closest_bb, closest_bw = np.inf, np.inf
    while sim.time_s < 0.7 - 1e-12:
        sim.step()
        bb, bw = _min_gaps(sim)
        closest_bb, closest_bw = min(closest_bb, bb), min(closest_bw, bw)
    assert closest_bb < 1.2 and closest_bw < 1.2     # they did touch each other and the wall
    assert closest_bb > 0.9 and closest_bw > 0.9


def _dry_case(bodies: str):
    """A closed box without gravity and with a puddle in one corner, for contact tests:
    the standard scheme, whose surface flag leaves a dry body's particles at p = 0, so that
    the contact model alone acts. (Under the refined scheme's space potential surface the
    PPE gives the touching particles a pressure, and its split gradient's part above the
    cap is not a pair force: a floe thrown at a wall at 0.5 m/s leaves at 0.078 m/s
    rather than e 0.5 = 0.1 m/s, two thrown at each other leave with 0.00055 m/s
    upward; docs/validation.md, "The refined preset".)"""
    return load_case("floe_at_rest", [
        "fluid.gravity_m_s2=0.0", "fluid_regions.0.x_max_m=0.03", "fluid_regions.0.y_max_m=0.03",
        "time.end_time_s=0.5", 'mps.scheme="standard"', "mps.collision=\"off\"", bodies])[0]


def test_two_floes_collide_as_rigid_bodies():
    """Two dry floes meeting at 1 m/s in a run (standard scheme, no gravity): momentum kept,
    no interpenetration, and they part at least at e times their approach (the contact's
    restitution) and at most at the approach itself (an elastic collision): the pressure the
    PPE gives the touching particles may only push them apart a little more."""
    case = _dry_case('bodies=[{name="a", length_m=0.10, thickness_m=0.04, center_m=[0.2, 0.3],'
                     ' specific_gravity=0.91, velocity_m_s=[0.5, 0.0]},'
                     ' {name="b", length_m=0.10, thickness_m=0.04, center_m=[0.4, 0.3],'
                     ' specific_gravity=0.91, velocity_m_s=[-0.5, 0.0]}]')
    sim = Simulation(case)
    closest = np.inf
    while sim.time_s < 0.3 - 1e-12:
        sim.step()
        closest = min(closest, _min_gaps(sim)[0])
    v = sim.bodies.velocity_m_s
    assert abs(v[:, 0].sum()) < 1e-9 and abs(v[:, 1]).max() < 1e-9     # momentum conserved
    e = case.body_model.contact_restitution
    assert e * 1.0 * (1 - 1e-3) < v[1, 0] - v[0, 0] <= 1.0
    assert closest > 0.9


def test_floe_bounces_off_a_wall():
    """A dry floe thrown at a wall at 0.5 m/s rebounds at least at e times that and at most at
    that (elastic), and stays out of the wall."""
    case = _dry_case('bodies=[{name="a", length_m=0.10, thickness_m=0.04, center_m=[0.15, 0.3],'
                     ' specific_gravity=0.91, velocity_m_s=[-0.5, 0.0]}]')
    sim = Simulation(case)
    closest = np.inf
    while sim.time_s < 0.4 - 1e-12:
        sim.step()
        closest = min(closest, _min_gaps(sim)[1])
    e = case.body_model.contact_restitution
    assert 0.5 * e * (1 - 1e-3) < sim.bodies.velocity_m_s[0, 0] <= 0.5
    assert closest > 0.9 and sim.bodies.centroid_m[0, 0] > 0.05


def test_sixty_bodies_in_one_run(tmp_path):
    """60 small floes (3 rows of 20; there is no cap on the count) rising in a tank: every
    one tracked in bodies.csv at every sample, with finite angles."""
    rows = ",".join(
        f'{{name="r{r}f", length_m=0.03, thickness_m=0.02, center_m=[0.06, {0.08 + 0.07 * r:.2f}],'
        f' specific_gravity=0.91, count=20, pitch_m=[0.05, 0.0]}}' for r in range(3))
    from mpsfloe.validation import read_csv, run_case
    summary = run_case("floe_at_rest", tmp_path, [
        "domain.x_max_m=1.1", "solids.0.x_max_m=1.1", "fluid_regions.0.x_max_m=1.1",
        "time.end_time_s=0.2", "output.vtu=false", f"bodies=[{rows}]"])
    assert summary["bodies"] == 60
    b = read_csv(tmp_path / "bodies.csv")
    times = np.unique(b["time_s"])
    assert len(b["time_s"]) == 60 * len(times) and len(times) >= 20
    assert set(b["body"].astype(int)) == set(range(1, 61))
    assert np.isfinite(b["angle_deg"]).all()


def test_floe_pushed_into_the_plate_corner_stays_out_of_both_faces():
    """A floe turned 45 degrees and pushed by a steady force into the lower seaward corner
    of the plate (plate_at_rest's structure) touches its face and its underside at once,
    where they meet (then slides off the corner, as a flat plank on a convex edge does);
    each face is its own contact, so it stays at least 0.9 d out of both."""
    from mpsfloe.bodies import BodyShape, RigidBodies
    from mpsfloe.geometry import build_geometry
    from mpsfloe.kernels.neighbors import NeighborList
    from mpsfloe.state import BODY, Particles, roles
    case, _ = load_case("plate_at_rest")
    d = case.particles.spacing_m
    geo = build_geometry(case)
    walls = geo.particles
    keep = (walls.solid == 1)            # the plate only
    walls.keep(keep)
    gx, gy = np.meshgrid((np.arange(10) - 4.5) * d, (np.arange(4) - 1.5) * d)
    offsets = np.column_stack([gx.ravel(), gy.ravel()])
    plate = case.solids[1]
    corner = np.array([plate.x_min_m, plate.y_min_m])
    diag = np.array([1.0, 1.0]) / np.sqrt(2.0)
    shape = BodyShape("floe", 910.0, offsets, corner - (0.02 + 0.6 * d) * diag, np.radians(-45.0),
                      np.zeros(2), 0.0, np.zeros((4, 2)))
    bodies = RigidBodies([shape], False, np.zeros(2), d)
    body = Particles.from_arrays(np.zeros((len(offsets), 2)), np.full(len(offsets), BODY),
                                 np.full(len(offsets), 910.0), body=np.zeros(len(offsets)),
                                 offset_m=offsets)
    s = walls.concatenated(body)
    bodies.place(s)
    nl = NeighborList((0.0, 0.0), (1.0, 0.5), 3.7 * d, 0.6 * d)
    # the plate's first column is its seaward face, its first row the underside; the
    # corner particle lies on both
    face = (s.solid == 1) & (s.pos_m[:, 0] < plate.x_min_m + d)
    under = (s.solid == 1) & (s.pos_m[:, 1] < plate.y_min_m + d)
    assert face.sum() == 4 and under.sum() > 4
    b = s.body >= 0
    dt, push = 1e-3, 2.0 * diag
    closest = {"face": np.inf, "underside": np.inf}
    for step in range(400):
        bodies.velocity_m_s[0] += push * dt
        bodies.centroid_m[0] += bodies.velocity_m_s[0] * dt
        bodies.place(s)
        nl.ensure(s.pos_m)
        bodies.resolve_contacts(s, roles(s.kind), nl.ptr, nl.idx, 1.0 * d, 0.2)
        if step >= 20:
            for name, sel in (("face", face), ("underside", under)):
                r = np.hypot(*(s.pos_m[b][:, None, :] - s.pos_m[sel][None, :, :]).transpose(2, 0, 1))
                closest[name] = min(closest[name], r.min() / d)
    assert closest["face"] >= 0.9 and closest["underside"] >= 0.9, closest
    assert closest["face"] < 1.3 and closest["underside"] < 1.3, closest   # it touched both


def _block_on_a_face(angle_deg: float, friction: float, push_m_s2, seconds: float, d: float = 0.01,
                     tilt_deg: float = 0.0, events: list | None = None, drop_m_s: float = 0.0):
    """A dry 10 x 4 cm block (s.g. 0.91) resting on a flat face of three wall rows (y < 0,
    normal +y, the solid "floor") under a steady acceleration `push_m_s2` (gravity turned by
    the slope's angle: the block on a slope, in the slope's frame), stepped on its rigid
    state with the body contact alone (dt = 1 ms); drop_m_s: it starts that fast towards
    the face, 2 cm above its rest. Returns (times, centroid x, y, angle in degrees, y
    velocity); `events`, if given, gets the contact events (contacts.ContactLog's rows)."""
    from mpsfloe.bodies import BodyShape, RigidBodies
    from mpsfloe.contacts import ContactLog
    from mpsfloe.kernels.neighbors import NeighborList
    from mpsfloe.state import WALL, Particles, roles
    gx, gy = np.meshgrid((np.arange(10) - 4.5) * d, (np.arange(4) - 1.5) * d)
    offsets = np.column_stack([gx.ravel(), gy.ravel()])
    wx, wy = np.meshgrid((np.arange(-100, 100) + 0.5) * d, -(np.arange(3) + 0.5) * d)
    walls = Particles.from_arrays(np.column_stack([wx.ravel(), wy.ravel()]), np.full(wx.size, WALL),
                                  np.full(wx.size, 1000.0), normal_m=np.tile([0.0, 1.0], (wx.size, 1)),
                                  solid=np.zeros(wx.size))
    # resting at one contact distance above the top wall row (its face at y = 0 is d/2 above)
    centre = np.array([0.0, -0.5 * d + d + 1.5 * d + (0.02 if drop_m_s else 0.0)])
    shape = BodyShape("block", 910.0, offsets, centre, np.radians(tilt_deg), np.array([0.0, -drop_m_s]), 0.0,
                      np.zeros((4, 2)))
    bodies = RigidBodies([shape], False, np.zeros(2), d)
    body = Particles.from_arrays(np.zeros((len(offsets), 2)), np.full(len(offsets), BODY),
                                 np.full(len(offsets), 910.0), body=np.zeros(len(offsets)), offset_m=offsets)
    s = walls.concatenated(body)
    bodies.place(s)
    nl = NeighborList((-1.1, -0.1), (2.2, 0.5), 3.7 * d, 0.6 * d)
    dt = 1e-3
    push = np.asarray(push_m_s2, float)
    rows = []
    log = ContactLog(bodies, {0: "floor"})
    for step in range(int(round(seconds / dt))):
        bodies.begin_step(s)
        bodies.velocity_m_s[0] += push * dt
        bodies.centroid_m[0] += bodies.velocity_m_s[0] * dt
        bodies.angle_rad[0] += bodies.omega_rad_s[0] * dt
        bodies.place(s)
        nl.ensure(s.pos_m)
        bodies.resolve_contacts(s, roles(s.kind), nl.ptr, nl.idx, 1.0 * d, 0.2, friction, dt)
        log.after_step(s, (step + 1) * dt, dt)
        rows.append(((step + 1) * dt, *bodies.centroid_m[0], np.degrees(bodies.angle_rad[0]), bodies.velocity_m_s[0, 1]))
    if events is not None:
        events.extend(log.final_rows(s, seconds))
    return np.array(rows).T


def _slope_gravity(theta_deg):
    th = np.radians(theta_deg)
    return 9.81 * np.array([np.sin(th), -np.cos(th)])


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_a_block_on_a_slope_sticks_below_the_friction_angle_and_slides_above_it(mu):
    """Coulomb friction (body_model.contact_friction): a block on a slope stays put while
    tan(theta) < mu and slides once tan(theta) > mu, each a degree from the friction angle
    atan(mu); sliding, it accelerates at g (sin theta - mu cos theta) within 3 %, and it
    does not tip (its contact rests on its two ends)."""
    critical = np.degrees(np.arctan(mu))
    t, x, y, a, _ = _block_on_a_face(0, mu, _slope_gravity(critical - 1.0), 1.0)
    assert abs(x[-1] - x[0]) < 1e-3, f"slid {x[-1] - x[0]:.4f} m below the friction angle"
    for theta in (critical + 1.0, critical + 10.0):
        t, x, y, a, _ = _block_on_a_face(0, mu, _slope_gravity(theta), 1.0)
        th = np.radians(theta)
        expected = 9.81 * (np.sin(th) - mu * np.cos(th))
        late = t >= 0.2
        accel = 2.0 * np.polyfit(t[late], x[late], 2)[0]
        assert accel == pytest.approx(expected, rel=0.03), f"theta {theta:.1f}: {accel:.4f} vs {expected:.4f}"
        assert np.abs(a).max() < 1.0 and np.ptp(y[late]) < 0.05 * 0.01


def test_frictionless_block_slides_at_g_sin_theta():
    t, x, y, a, _ = _block_on_a_face(0, 0.0, _slope_gravity(10.0), 0.5)
    late = t >= 0.1
    assert 2.0 * np.polyfit(t[late], x[late], 2)[0] == pytest.approx(9.81 * np.sin(np.radians(10.0)), rel=0.03)


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_a_floe_pressed_flat_against_a_face_rests_level(friction):
    """The contact manifold: a floe pressed flat against a flat face by a steady force
    (2 g, from a 0.5-degree tilt) settles flat and rests within 1 degree of the face for
    2 s, at one contact distance from it (one deepest point alone would rock it on its
    corners)."""
    t, x, y, a, _ = _block_on_a_face(0, friction, (0.0, -2 * 9.81), 2.0, tilt_deg=0.5)
    assert np.abs(a).max() < 1.0 and abs(a[-1]) < 0.1
    assert np.abs(y[t > 0.5] - (0.5 + 1.5) * 0.01).max() < 0.05 * 0.01


def _held_floe_lift(case_name: str, centre_y_m: float, x_m: float, tmp_path) -> float:
    """The mean vertical fluid force (N/m) over 1-2 s on the seed's floe (10 x 4 cm) held
    (bodies.held) with its centre at centre_y_m, in water at rest, under the case's scheme
    (the default, refined)."""
    from mpsfloe.validation import read_csv, run_case
    floe = ('bodies=[{name="floe", length_m=0.10, thickness_m=0.04, center_m=[%g, %g], '
            'specific_gravity=0.91, held=true}]' % (x_m, centre_y_m))
    run_case(case_name, tmp_path, ["time.end_time_s=2.0", "output.vtu=false", floe])
    b = read_csv(tmp_path / "bodies.csv")
    late = b["time_s"] >= 1.0
    assert np.abs(b["x_m"] - x_m).max() < 1e-12 and np.abs(b["angle_deg"]).max() < 1e-12   # held
    return float(b["fy_N_per_m"][late].mean())


@pytest.mark.parametrize("top_below_surface_m", [0.0, 0.02, 0.05])
def test_a_held_floe_feels_archimedes_force(top_below_surface_m, tmp_path):
    """A floe held fully submerged in the tank at rest (floe_at_rest, surface 0.30 m), its top
    at the surface and 2 and 5 cm below it, feels rho g V = 1000 x 9.81 x 0.004 = 39.24 N/m
    up, within 2 % (measured -1.1, +0.7 and -1.4 %)."""
    lift = _held_floe_lift("floe_at_rest", 0.30 - top_below_surface_m - 0.02, 0.30, tmp_path)
    assert lift == pytest.approx(1000.0 * 9.81 * 0.004, rel=0.02)


def _two_blocks_colliding(restitution: float, d: float = 0.01, steps: int = 300, events: list | None = None):
    """Two dry 10 x 4 cm blocks (s.g. 0.91 and 0.5) flying at each other at 0.5 and -0.3 m/s
    along x, no gravity, stepped on their rigid state with the body contact alone (dt = 1 ms).
    Returns (velocities, masses, spins) after they part; `events`, if given, gets the
    contact events (contacts.ContactLog's rows)."""
    from mpsfloe.contacts import ContactLog
    from mpsfloe.bodies import BodyShape, RigidBodies
    from mpsfloe.kernels.neighbors import NeighborList
    from mpsfloe.state import Particles, roles
    gx, gy = np.meshgrid((np.arange(10) - 4.5) * d, (np.arange(4) - 1.5) * d)
    offsets = np.column_stack([gx.ravel(), gy.ravel()])
    shapes = [BodyShape("a", 910.0, offsets, np.array([0.2, 0.3]), 0.0, np.array([0.5, 0.0]), 0.0, np.zeros((4, 2))),
              BodyShape("b", 500.0, offsets, np.array([0.4, 0.3]), 0.0, np.array([-0.3, 0.0]), 0.0, np.zeros((4, 2)))]
    bodies = RigidBodies(shapes, False, np.zeros(2), d)
    n = len(offsets)
    s = Particles.from_arrays(np.zeros((2 * n, 2)), np.full(2 * n, BODY), np.r_[np.full(n, 910.0), np.full(n, 500.0)],
                              body=np.r_[np.zeros(n), np.ones(n)], offset_m=np.r_[offsets, offsets])
    bodies.place(s)
    nl = NeighborList((-0.5, -0.5), (2.0, 1.5), 3.7 * d, 0.6 * d)
    dt = 1e-3
    log = ContactLog(bodies, {})
    for step in range(steps):
        bodies.begin_step(s)
        bodies.centroid_m += bodies.velocity_m_s * dt
        bodies.angle_rad += bodies.omega_rad_s * dt
        bodies.place(s)
        nl.ensure(s.pos_m)
        bodies.resolve_contacts(s, roles(s.kind), nl.ptr, nl.idx, 1.0 * d, restitution, 0.0, dt)
        log.after_step(s, (step + 1) * dt, dt)
    if events is not None:
        events.extend(log.final_rows(s, steps * dt))
    return bodies.velocity_m_s.copy(), bodies.mass_kg_per_m.copy(), bodies.omega_rad_s.copy()


@pytest.mark.parametrize("restitution", [0.0, 0.2, 1.0])
def test_the_contact_alone_parts_two_bodies_at_e_times_their_approach(restitution):
    """Newton's law of restitution for the body contact alone (no fluid): two blocks meeting
    face to face at 0.8 m/s part at e times it (to 0.1 %), with their momentum kept and no spin (the
    manifold's points share the impulse), for e = 0, 0.2 and 1."""
    v, m, w = _two_blocks_colliding(restitution)
    p0 = m[0] * 0.5 + m[1] * -0.3
    assert (m[:, None] * v).sum(axis=0) == pytest.approx([p0, 0.0], abs=1e-12)
    # to 0.1 % of the approach: the ten projected Gauss-Seidel sweeps over the manifold's points
    assert v[1, 0] - v[0, 0] == pytest.approx(restitution * 0.8, abs=1e-3 * 0.8)
    assert np.abs(v[:, 1]).max() < 1e-12 and np.abs(w).max() * 0.05 < 1e-3 * 0.8   # the ends' spin speed


def _circle_draft_m(sg: float, radius_m: float) -> float:
    """The draft h of a floating circle of specific gravity sg: the circular segment of depth
    h holds sg times the circle's area, (R^2 acos((R - h)/R) - (R - h) sqrt(2 R h - h^2)) =
    sg pi R^2 (bisection)."""
    import math
    lo, hi = 0.0, 2 * radius_m
    for _ in range(100):
        h = 0.5 * (lo + hi)
        seg = radius_m ** 2 * math.acos((radius_m - h) / radius_m) - (radius_m - h) * math.sqrt(2 * radius_m * h - h * h)
        lo, hi = (h, hi) if seg < sg * math.pi * radius_m ** 2 else (lo, h)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("angle_deg", [0.0, 37.0])
def test_a_floating_log_rests_at_its_analytic_draft(angle_deg, tmp_path):
    """A log (a circle 5 cm across, s.g. 0.6: issue 42's driftwood) let go at its analytic
    draft in the tank at rest, its lattice turned by any start angle, keeps its centre within
    0.3 d of still water + R - h over 1-2 s (h = 2.87 cm from the segment's area; d = 1 cm, the
    default scheme)."""
    from mpsfloe.validation import read_csv, run_case
    R, d, surface = 0.025, 0.01, 0.30
    centre_y = surface - _circle_draft_m(0.6, R) + R
    log = ('bodies=[{name="log", shape="circle", diameter_m=0.05, center_m=[0.3, %.5f], angle_deg=%g, '
           'specific_gravity=0.6}]' % (centre_y, angle_deg))
    run_case("floe_at_rest", tmp_path, ["time.end_time_s=2.0", "output.vtu=false", log])
    b = read_csv(tmp_path / "bodies.csv")
    late = b["time_s"] >= 1.0
    assert np.abs(b["y_m"][late] - centre_y).max() < 0.3 * d


@pytest.mark.parametrize("legs_m", [0.1, 0.10125, 0.1025])
def test_a_polygon_body_has_the_mass_centroid_and_inertia_of_its_outline(legs_m):
    """A right triangle (legs about 10 cm, s.g. 0.8) at d = 5 mm: its particles' mass, centroid
    and moment of inertia about the centroid against the triangle's, rho A, (a/3, a/3) from
    the right angle and m (a^2 + b^2) / 18. The particles are the body-frame lattice points
    inside the outline, so the error is the staircase along the hypotenuse, largest when the
    hypotenuse runs through a row of points, which then belong to neither side (a = 20 d:
    -5.0 % of the mass, -10 % of the inertia; a = 20.25 d: +2.4 %, +4.4 %; a = 20.5 d: -0.1 %,
    -0.6 %): within 6 %, half a spacing and 12 %."""
    from mpsfloe.bodies import RigidBodies, build_shapes
    a, rho = legs_m, 800.0
    case, _ = load_case("floe_at_rest", ["particles.spacing_m=0.005", 'bodies=[{name="wedge", shape="polygon", '
                                         'vertices_m=[[0.25, 0.2], [%r, 0.2], [0.25, %r]], specific_gravity=0.8}]'
                                         % (0.25 + a, 0.2 + a)])
    (shape,) = build_shapes(case)
    bodies = RigidBodies([shape], False, np.zeros(2), 0.005)
    m = rho * a * a / 2
    assert bodies.mass_kg_per_m[0] == pytest.approx(m, rel=0.06)
    assert np.abs(shape.centroid_m - [0.25 + a / 3, 0.2 + a / 3]).max() < 0.0025
    assert bodies.inertia_kg_m[0] == pytest.approx(m * (a * a + a * a) / 18, rel=0.12)


def test_a_contact_event_carries_the_momentum_the_contact_gave():
    """contacts.csv's bookkeeping (contacts.ContactLog) on the dry collision of two blocks:
    one event between them, whose impulse is the momentum the first block gained and the
    second lost (to round-off), its peak force the largest one-step impulse over dt, and
    its times within the run."""
    events = []
    v, m, _ = _two_blocks_colliding(0.2, events=events)
    assert len(events) == 1
    e = events[0]
    assert (e["body"], e["obstacle"]) == ("a", "b")
    assert e["impulse_x_N_s_per_m"] == pytest.approx(m[0] * (v[0, 0] - 0.5), rel=1e-12)
    assert e["impulse_x_N_s_per_m"] == pytest.approx(-m[1] * (v[1, 0] + 0.3), rel=1e-12)
    assert e["normal_impulse_N_s_per_m"] == pytest.approx(abs(e["impulse_x_N_s_per_m"]), rel=1e-12)
    assert abs(e["impulse_x_N_s_per_m"]) / 1e-3 <= e["peak_force_N_per_m"] * e["steps"] * (1 + 1e-12)
    assert 0 < e["start_s"] <= e["peak_time_s"] <= e["end_s"] < 0.3


def test_a_block_dropped_onto_a_face_gets_its_momentum_change_from_the_contact():
    """A dry block dropped at 0.5 m/s onto a face under gravity (restitution 0.2): the
    impact and the resting contact after it are contact events with the solid "floor" whose
    impulses sum to the block's momentum change less gravity's impulse, m (v_end - v_0) -
    m g T, to round-off; the impact's peak force is at least the momentum it stopped over one
    step (m 0.5 m/s / 1 ms)."""
    events = []
    t, x, y, a, vy = _block_on_a_face(0, 0.0, (0.0, -9.81), 0.5, events=events, drop_m_s=0.5)
    m = 910.0 * 40 * 0.01 ** 2
    assert {e["obstacle"] for e in events} == {"floor"} and {e["body"] for e in events} == {"block"}
    total = sum(e["impulse_y_N_s_per_m"] for e in events)
    assert total == pytest.approx(m * (vy[-1] - -0.5) + m * 9.81 * t[-1], rel=1e-9)
    assert abs(sum(e["impulse_x_N_s_per_m"] for e in events)) < 1e-12
    assert events[0]["peak_force_N_per_m"] >= m * 0.5 / 1e-3
    assert events[-1]["end_s"] == pytest.approx(0.5)     # resting on the face at the end


def _floe_dropped_on_the_plate(stage: str):
    """The seed's floe (10 x 4 cm, s.g. 0.91) dropped from rest 5 cm above the dry top of
    plate_at_rest's plate at d = 1 cm under body_model.contact_stage `stage`, to 0.2 s: the
    impact's contact event, the floe's momentum change over the event's steps (the step
    before its first to its last; gravity's impulse added back, in N s per metre), and its
    vertical velocity before and after them."""
    floe = 'bodies=[{name="floe", length_m=0.10, thickness_m=0.04, center_m=[0.5, 0.39], specific_gravity=0.91}]'
    case, _ = load_case("plate_at_rest", ["time.end_time_s=0.2", "output.vtu=false", floe,
                                          f'body_model.contact_stage="{stage}"'])
    sim = Simulation(case)
    t, v = [0.0], [0.0]
    while sim.time_s < 0.2 - 1e-12:
        sim.step()
        t.append(sim.time_s)
        v.append(sim.bodies.velocity_m_s[0, 1])
    t, v = np.array(t), np.array(v)
    impact = sim.contacts.final_rows(sim.particles, sim.time_s)[0]
    first, last = np.searchsorted(t, impact["start_s"] - 1e-9), np.searchsorted(t, impact["end_s"] - 1e-9)
    m = sim.bodies.mass_kg_per_m[0]
    return impact, m * (v[last] - v[first - 1]) + m * 9.81 * (t[last] - t[first - 1]), v[first - 1], v[last]


@pytest.mark.parametrize("stage, share", [("before_and_after_pressure", (0.95, 1.05)),
                                          ("after_pressure", (0.3, 0.7))])
def test_a_floe_dropped_on_the_plates_dry_top_gets_the_blow_from_the_contact(stage, share):
    """With the contact also before the pressure solve (contact_stage
    "before_and_after_pressure") the solve sees the floe at its contact distance and not
    closing in, so the impact's contact event carries the floe's momentum change over its
    steps within 5 % (measured 1.000): the floe arrives at 0.86 m/s (at least 0.8) and parts
    at e = 0.2 times that or less. With the contact at the step's end only, the pressure of
    the floe's own particles, which the solve sees pressed into the wall, takes part of the
    blow in the same steps and the event carries 30-70 % of it (measured 61 %; the floe
    comes in at 0.51 m/s, slowed in the step before by that pressure). Under either stage the
    floe's particles' pressure slows it before the contact (by 12 % of its free fall's speed
    under "before_and_after_pressure"; docs/validation.md)."""
    impact, change, before_m_s, after_m_s = _floe_dropped_on_the_plate(stage)
    assert share[0] <= impact["impulse_y_N_s_per_m"] / change <= share[1]
    if stage == "before_and_after_pressure":
        assert before_m_s < -0.8 and 0.0 < after_m_s <= 0.2 * -before_m_s and impact["steps"] <= 3


def test_a_contact_log_resumed_from_its_checkpoint_state_writes_what_a_straight_one_does():
    """ContactLog.state() through JSON (the checkpoint's record) and restore(): an event open
    at the checkpoint goes on in the resumed log, which writes the same rows as the log that
    ran straight through; an event ends after a pause of EVENT_GAP_S, not before."""
    import json
    from types import SimpleNamespace
    from mpsfloe.contacts import EVENT_GAP_S, ContactLog
    dt = 1e-3
    gap = int(round(EVENT_GAP_S / dt))
    touching = {k: {} for k in range(1, 100)}
    for k in range(1, 30):                      # a on the floor, its push growing
        touching[k][(0, -1)] = np.array([0.0, 0.01 * k, 0.01 * k])
    for k in (10, 11, *range(10 + gap, 60)):    # a on b, apart a step less than the gap: one event
        touching[k][(0, 1)] = np.array([-0.02 if k < 12 else -0.01, 0.0, 0.02 if k < 12 else 0.01])
    for k in (70, 70 + gap):                    # b on the floor twice, the gap apart: two events
        touching[k][(1, -1)] = np.array([0.0, 0.5, 0.5])

    def advance(log, bodies, steps, rows):
        for k in steps:
            bodies.step_contacts = {key: v.copy() for key, v in touching.get(k, {}).items()}
            log.after_step(None, k * dt, dt)
            if k % 25 == 0:
                rows.extend(log.sample(None, k * dt))

    straight_bodies = SimpleNamespace(names=["a", "b"], step_contacts={})
    straight, rows = ContactLog(straight_bodies, {0: "floor"}), []
    advance(straight, straight_bodies, range(1, 100), rows)
    rows.extend(straight.final_rows(None, 0.1))
    first_bodies = SimpleNamespace(names=["a", "b"], step_contacts={})
    first, resumed_rows = ContactLog(first_bodies, {0: "floor"}), []
    advance(first, first_bodies, range(1, 20), resumed_rows)
    record = json.loads(json.dumps(first.state()[1]))
    bodies = SimpleNamespace(names=["a", "b"], step_contacts={})
    resumed = ContactLog(bodies, {0: "floor"})
    resumed.restore({}, record)
    advance(resumed, bodies, range(20, 100), resumed_rows)
    resumed_rows.extend(resumed.final_rows(None, 0.1))
    assert resumed_rows == rows
    assert [(r["body"], r["obstacle"], r["steps"]) for r in rows] == [
        ("a", "floor", 29), ("a", "b", 2 + 60 - 10 - gap), ("b", "floor", 1), ("b", "floor", 1)]
    assert rows[1]["impulse_x_N_s_per_m"] == pytest.approx(-0.02 * 2 - 0.01 * (60 - 10 - gap))
    assert rows[0]["peak_force_N_per_m"] == pytest.approx(0.01 * 29 / dt) and rows[0]["peak_time_s"] == pytest.approx(0.029)
    assert resumed.summary() == straight.summary() == {"events": 4, "largest": {
        k: rows[2][k] for k in ("body", "obstacle", "peak_force_N_per_m", "peak_time_s", "start_s", "end_s")}}


def test_a_floe_under_a_plates_corner_is_pushed_out_through_the_underside_not_the_face():
    """A floe whose top has come 3.5 mm up into the plate's underside right at its corner
    (floe_at_plate, d = 1 cm: the plate's face at x = 1.5 m, its underside at 0.43 m; the
    floe's top-row particle at x = 1.502 m, 2 mm past the face's plane, whose nearest wall
    particle is the corner one, carrying the face's normal): the contact pushes it back down
    through the underside by the overlap, not up to 1 cm upstream through the face, which it
    is not in front of (kernels/contact.facing_normals)."""
    from mpsfloe.simulation import Simulation
    from mpsfloe.state import roles
    d = 0.01
    case = load_case("floe_at_plate", ["bodies.0.center_m=[1.537, 0.405]", "bodies.0.velocity_m_s=[0.0, 0.0]"])[0]
    sim = Simulation(case)
    s, b = sim.particles, sim.bodies
    b.velocity_m_s[:], b.omega_rad_s[:] = 0.0, 0.0
    b.centroid_m[0] = [1.537, 0.4135]          # its top at 0.4335, 3.5 mm into the underside
    b.place(s)
    corner = np.flatnonzero((s.solid == 1) & (np.hypot(s.pos_m[:, 0] - 1.505, s.pos_m[:, 1] - 0.435) < 1e-9))
    assert corner.size == 1 and np.allclose(s.normal_m[corner[0]], [-1.0, 0.0])   # the face's normal
    top = s.pos_m[s.kind == BODY]
    assert np.isclose(top[:, 0].min(), 1.492) and np.isclose(top[:, 1].max(), 0.4285)
    sim.nlist.build(s.pos_m)
    before = b.centroid_m[0].copy()
    b.begin_step(s)
    b.resolve_contacts(s, roles(s.kind), sim.nlist.ptr, sim.nlist.idx, 1.0 * d, 0.0, 0.0, 1e-3)
    moved = b.centroid_m[0] - before
    assert abs(moved[0]) < 1e-4, moved                       # not out through the face
    assert moved[1] == pytest.approx(-0.0035, abs=5e-4), moved   # down by the overlap (its top 1 contact distance under the row)
