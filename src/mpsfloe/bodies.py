"""Floating rigid bodies: the seed's floating-body module (Koshizuka et al. 1998).

A body is a set of particles that take part in the MPS step as fluid (with their
own density). After each MPS position update every body k is projected back onto
rigid motion from its particles' provisional velocities u_ki, with moment arms
from the positions r_ki at the start of the step:

    r_kg = (1/N_k) sum r_ki                                  centroid
    T_k  = (1/N_k) sum u_ki                                   translation (eq. 6)
    R_k  = (1/I_k) sum (r_ki - r_kg) x u_ki,  I_k = sum |r_ki - r_kg|^2  (eqs. 7, 8)
    u_ki = T_k + R_k z x (r_ki - r_kg)                        (eq. 9)

(In 2D the seed's reversed cross products in eqs. 7 and 9 cancel; R_k is the
angular velocity omega.) All particles of a body have the same mass, so these are
the mass-weighted means. Placement, `body_model.rigid_update`:

- "rotate" (default): the body's centroid advances by T dt and its angle by
  omega dt from the start of the step, and its particles are placed at
  r_kg + Rot(theta) q0_i from their body-frame offsets q0_i: exactly rigid.
- "seed": eq. 10 literally, r_ki(t + dt) = r_ki(t) + u_ki dt. A spinning body grows
  a little each step, because particles move along tangents (docs/physics.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mpsfloe.components import Component
from mpsfloe.config import BodyCfg, Case
from mpsfloe.config.schema import circle_vertices
from mpsfloe.geometry import contains
from mpsfloe.kernels.contact import facing_normals, nearest_obstacle
from mpsfloe.output.series import BODY_COLUMNS, body_rows
from mpsfloe.state import BODY


def rotation(angle_rad):
    """Rotation matrices, (..., 2, 2), of angles (...)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


@dataclass
class BodyShape:
    """One body as built: body-frame particle offsets and its initial rigid state."""
    name: str
    density_kg_m3: float
    offsets_m: np.ndarray     # (n, 2) body frame, zero mean
    centroid_m: np.ndarray    # (2,)
    angle_rad: float
    velocity_m_s: np.ndarray  # (2,)
    omega_rad_s: float
    outline_m: np.ndarray     # (k, 2) in the domain's frame
    held: bool = False        # held in place: its rigid state does not change (BodyCfg.held)


def build_shapes(case: Case) -> list[BodyShape]:
    """Every body of the case (copies expanded), particles on a body-frame lattice."""
    d = case.particles.spacing_m
    rho_w = case.fluid.density_kg_m3
    shapes = []
    for k, b in enumerate(case.bodies):
        rho = b.density_kg_m3 if b.density_kg_m3 is not None else b.specific_gravity * rho_w
        base = _lattice_body(b, d)
        if base is None:
            raise ValueError(f"bodies.{k} ({b.name or 'body'}) holds no particle at spacing {d:g} m")
        offsets, centre, angle, outline = base
        for c in range(b.count):
            shift = c * np.asarray(b.pitch_m, dtype=float)
            name = b.name or f"body{k}"
            if b.count > 1:
                name = f"{name}{c + 1}"
            shapes.append(BodyShape(name, rho, offsets, centre + shift, angle,
                                    np.asarray(b.velocity_m_s, float), b.omega_rad_s, outline + shift, b.held))
    return shapes


def _lattice_body(b: BodyCfg, d: float):
    """(offsets, centroid, angle, outline) of one body; the lattice is aligned with the body."""
    angle = math.radians(b.angle_deg)
    if b.shape == "rectangle":
        nx = max(int(round(b.length_m / d)), 1)
        ny = max(int(round(b.thickness_m / d)), 1)
        gx = (np.arange(nx) - (nx - 1) / 2) * d
        gy = (np.arange(ny) - (ny - 1) / 2) * d
        X, Y = np.meshgrid(gx, gy)
        local = np.column_stack([X.ravel(), Y.ravel()])
        hl, ht = b.length_m / 2, b.thickness_m / 2
        corners = np.array([[-hl, -ht], [hl, -ht], [hl, ht], [-hl, ht]])
        centre = np.asarray(b.center_m, float)
        outline = corners @ rotation(angle).T + centre
    elif b.shape == "circle":
        # the lattice points within the radius of a lattice centred on the circle's centre
        n = max(int(round(b.diameter_m / d)), 1)
        g = (np.arange(n) - (n - 1) / 2) * d
        X, Y = np.meshgrid(g, g)
        pts = np.column_stack([X.ravel(), Y.ravel()])
        local = pts[np.hypot(pts[:, 0], pts[:, 1]) <= b.diameter_m / 2 + 1e-12]
        if len(local) == 0:
            return None
        centre = np.asarray(b.center_m, float)
        outline = np.array(circle_vertices(b.center_m, b.diameter_m / 2))
    else:
        poly = np.asarray(b.vertices_m, float)
        rot = rotation(-angle)  # polygon given in the domain frame; lattice turned by angle
        local_poly = poly @ rot.T
        lo, hi = local_poly.min(axis=0), local_poly.max(axis=0)
        gx = np.arange(lo[0] + d / 2, hi[0], d)
        gy = np.arange(lo[1] + d / 2, hi[1], d)
        X, Y = np.meshgrid(gx, gy)
        pts = np.column_stack([X.ravel(), Y.ravel()])
        local = pts[contains(local_poly, pts)]
        if len(local) == 0:
            return None
        centre = local.mean(axis=0) @ rotation(angle).T
        outline = poly
    return local - local.mean(axis=0), centre, angle, outline


class RigidBodies(Component):
    """The rigid state of every body and the projection of its particles onto it."""

    name = "bodies"
    series = ("bodies", BODY_COLUMNS, "bodies")

    def __init__(self, shapes: list[BodyShape], seed_update: bool, gravity_m_s2: np.ndarray,
                 spacing_m: float, half_drift: bool = False):
        self.count = len(shapes)
        self.names = [s.name for s in shapes]
        self.seed_update = seed_update
        self.half_drift = half_drift   # time.integrator = "verlet" (moving_velocities)
        self.gravity_m_s2 = np.asarray(gravity_m_s2, float)
        self.centroid_m = np.array([s.centroid_m for s in shapes]).reshape(-1, 2)
        self.angle_rad = np.array([s.angle_rad for s in shapes], float)
        self.velocity_m_s = np.array([s.velocity_m_s for s in shapes]).reshape(-1, 2)
        self.omega_rad_s = np.array([s.omega_rad_s for s in shapes], float)
        self.held = np.array([s.held for s in shapes], bool)
        self.left_at_s = np.full(self.count, np.nan)          # when a body left the domain (NaN: it is in)
        self.left_at_m = np.full((self.count, 2), np.nan)     # and where its centroid was then
        self.velocity_m_s[self.held] = 0.0
        self.omega_rad_s[self.held] = 0.0
        self.n_particles = np.array([len(s.offsets_m) for s in shapes], float)
        area = self.n_particles * spacing_m ** 2
        self.mass_kg_per_m = np.array([s.density_kg_m3 for s in shapes]) * area
        self.inertia_kg_m = np.array([s.density_kg_m3 * spacing_m ** 2 * (s.offsets_m ** 2).sum()
                                      for s in shapes])
        # the contact's inverse mass and inertia: zero for a held body, which acts as a wall
        self._inv_mass = np.where(self.held, 0.0, 1.0 / self.mass_kg_per_m)
        self._inv_inertia = np.where(self.held, 0.0, 1.0 / self.inertia_kg_m)
        self.spacing_m = spacing_m
        self.force_N_per_m = np.zeros((self.count, 2))
        self.torque_N = np.zeros(self.count)
        self._impulse = np.zeros((self.count, 2))
        self._angular_impulse = np.zeros(self.count)
        self._impulse_time = 0.0
        self.step_contacts: dict[tuple[int, int], np.ndarray] = {}   # the contact impulses since the log took them

    @property
    def gone(self) -> np.ndarray:
        """The bodies that left the domain (taken out of the run)."""
        return np.isfinite(self.left_at_s)

    def leave(self, k: int, time_s: float, centroid_m) -> None:
        """Body k left the domain at time_s (its particles are already removed): its rigid
        state is kept as it was and no longer advanced, sampled or in contact."""
        self.left_at_s[k] = time_s
        self.left_at_m[k] = centroid_m
        self.velocity_m_s[k] = 0.0
        self.omega_rad_s[k] = 0.0

    def departures(self) -> list[dict]:
        """The bodies that left the domain: number (from 1), name, time and place."""
        return [{"body": int(k) + 1, "name": self.names[k], "time_s": float(self.left_at_s[k]),
                 "x_m": float(self.left_at_m[k, 0]), "y_m": float(self.left_at_m[k, 1])}
                for k in np.flatnonzero(self.gone)]

    def begin_step(self, s) -> None:
        """Remember the state at the start of the step: the rigid state, the particle
        positions r(t) and the moment arms q = r(t) - r_g(t) of eqs. 7-9."""
        self._held_dv = np.zeros_like(self.velocity_m_s)   # a held body's velocity changes, put back
        self._held_dw = np.zeros_like(self.omega_rad_s)
        self._c0 = self.centroid_m.copy()
        self._a0 = self.angle_rad.copy()
        self._v0 = self.velocity_m_s.copy()
        self._w0 = self.omega_rad_s.copy()
        # the particle order does not change within a step
        self._sel = np.flatnonzero(s.kind == BODY)
        self._k = s.body[self._sel]
        self._pos0 = s.pos_m[self._sel].copy()
        self._arms = self._pos0 - body_means(self._pos0, self._k, self.count)[self._k]
        self._contact_dv = np.zeros_like(self.velocity_m_s)   # the provisional contact's velocity changes
        self._contact_dw = np.zeros_like(self.omega_rad_s)

    def project(self, s, dt_s: float, final: bool) -> None:
        """Project every body's particles onto rigid motion (eqs. 6-9) and place them.

        `final` marks the projection at the end of the step: it commits the new rigid
        state and accumulates the fluid impulse over the step.
        """
        sel, k = self._sel, self._k
        T, omega = project_velocities(self._arms, s.vel_m_s[sel], k, self.count)
        # a held body stays where it is: its particles are put back at rest at every
        # projection, and what the step's forces gave them is kept for its fluid force
        self._held_dv[self.held] += T[self.held]
        self._held_dw[self.held] += omega[self.held]
        T[self.held], omega[self.held] = 0.0, 0.0
        T_move, omega_move = self.moving_velocities(T, omega, final)
        new_angle = self._a0 + omega_move * dt_s
        if self.seed_update:
            q = self._arms
            tangent = np.column_stack([-q[:, 1], q[:, 0]])
            u = T[k] + omega[k, None] * tangent                               # eq. 9
            new_pos = self._pos0 + (T_move[k] + omega_move[k, None] * tangent) * dt_s  # eq. 10
            new_centroid = body_means(new_pos, k, self.count)
        else:
            new_centroid = self._c0 + T_move * dt_s
            q = np.einsum("nij,nj->ni", rotation(new_angle)[k], s.offset_m[sel])
            new_pos = new_centroid[k] + q
            u = T[k] + omega[k, None] * np.column_stack([-q[:, 1], q[:, 0]])  # eq. 9
            self._arms = q  # the velocities are now rigid about these arms
        s.pos_m[sel] = new_pos
        s.vel_m_s[sel] = u
        if not final:
            self._provisional = (new_centroid, new_angle, T, omega)
        else:
            gone = self.gone        # no particles: keep the state it left with
            new_centroid[gone], new_angle[gone], T[gone], omega[gone] = self._c0[gone], self._a0[gone], 0.0, 0.0
            self.centroid_m = new_centroid
            self.angle_rad = new_angle
            self.velocity_m_s = T
            self.omega_rad_s = omega
            # fluid force = m dV/dt - m g; fluid torque = I domega/dt (gravity has no torque),
            # less what a contact before the pressure solve gave
            self._impulse += self.mass_kg_per_m[:, None] * ((T + self._held_dv - self._v0 - self._contact_dv)
                                                            - self.gravity_m_s2 * dt_s)
            self._angular_impulse += self.inertia_kg_m * (omega + self._held_dw - self._w0 - self._contact_dw)
            self._impulse[gone], self._angular_impulse[gone] = 0.0, 0.0
            self._impulse_time += dt_s

    def moving_velocities(self, T, omega, final: bool):
        """The rigid velocities that carry a body from its place at the step's start to
        where the projection puts it after dt: the projected (T, omega) under the euler
        integrator (eq. 10); under verlet (half_drift) half the start velocities before
        the pressure (the half drift) and the mean of the start and new ones at the end,
        so the body moves as the fluid does (kernels/motion.py)."""
        if not self.half_drift:
            return T, omega
        if not final:
            return 0.5 * self._v0, 0.5 * self._w0
        return 0.5 * (self._v0 + T), 0.5 * (self._w0 + omega)

    def resolve_provisional_contacts(self, s, role, ptr, idx, contact_m: float, restitution: float,
                                     friction: float, slide_dt_s: float, dt_s: float) -> int:
        """Body contact on the provisional rigid state that project(final=False) left (the
        step's contact_stage "before_and_after_pressure"): resolve_contacts on it, so the
        pressure solve sees the bodies at their contact distance and moving apart or at rest
        instead of closing in, and the blow is the contact's. What the contact changed goes
        on into the final projection: its velocity changes are in the particles' velocities
        (and left out of the fluid force), and the step's start is moved so that the final
        projection carries each body on from where the contact put it, by the velocity the
        pressure adds: the final centroid is c_contact + (V_move(V_end) - V_move(V_contact)) dt
        (V_move: moving_velocities). Returns the contact points resolved."""
        committed = self.centroid_m, self.angle_rad, self.velocity_m_s, self.omega_rad_s
        c, a, T, w = (x.copy() for x in self._provisional)
        self.centroid_m, self.angle_rad, self.velocity_m_s, self.omega_rad_s = c, a, T, w
        try:
            found = self.resolve_contacts(s, role, ptr, idx, contact_m, restitution, friction, slide_dt_s)
            self._contact_dv = self.velocity_m_s - self._provisional[2]
            self._contact_dw = self.omega_rad_s - self._provisional[3]
            T_move, w_move = self.moving_velocities(self.velocity_m_s, self.omega_rad_s, final=True)
            live = ~self.gone      # a body that left keeps the state it left with
            self._contact_dv[~live], self._contact_dw[~live] = 0.0, 0.0
            self._c0[live] = (self.centroid_m - T_move * dt_s)[live]
            self._a0[live] = (self.angle_rad - w_move * dt_s)[live]
            if self.seed_update:   # eq. 10 from the contact's particle positions
                q = self._arms
                tangent = np.column_stack([-q[:, 1], q[:, 0]])
                self._pos0 = s.pos_m[self._sel] - (T_move[self._k] + w_move[self._k, None] * tangent) * dt_s
        finally:
            self.centroid_m, self.angle_rad, self.velocity_m_s, self.omega_rad_s = committed
        return found

    def resolve_contacts(self, s, role, ptr, idx, contact_m: float, restitution: float,
                         friction: float = 0.0, slide_dt_s: float = 0.0, iterations: int = 10,
                         rounds: int = 3) -> int:
        """Body-level contact (after the step's final projection, and before the pressure
        solve too under contact_stage "before_and_after_pressure":
        resolve_provisional_contacts). Every obstacle is its
        own contact: another body, or one face of a wall solid (the solid's index and
        its face normal in 45-degree sectors, so a floe in the plate's corner touches its
        face and its underside as two contacts). A body particle touches a wall when its
        distance from the nearest wall particle along that particle's face normal n is
        under contact_m (a flat face is a plane, so a floe slides along it smoothly), and
        another body's particle when their distance is, with n along the pair.

        Each body and obstacle in touch meet at a manifold of up to three points: the
        deepest pair and the touching particles farthest apart along the face (so a floe
        pressed flat against a face rests on both its ends). At each point the bodies are
        moved apart along n by the overlap (shared by inverse mass; a wall does not move),
        and an approaching normal velocity v_n is brought to -e v_n0 by the impulse
        J = (-e v_n0 - v_n) / (1/m_A + 1/m_B + (q_A x n)^2 / I_A + (q_B x n)^2 / I_B) of two
        rigid bodies, v_n0 <= 0 the approach the two brought into the step (at begin_step):
        an impact rebounds at e times its approach, while what the step's own forces added
        is stopped, so a body pressed against a face (a resting contact) stays on it
        instead of hopping. Coulomb friction (coefficient mu = `friction`) takes out the
        tangential relative velocity with the impulse of the same form along the tangent,
        at most mu J: a resting contact's J is the push of one step, m g cos(theta) dt
        on a slope on average, so a body sticks while tan(theta) <= mu and then slides at
        g (sin theta - mu cos theta). The step moved the bodies before their contact was
        resolved, so a friction impulse also takes back its velocity change times slide_dt_s
        (the time over which the step's displacement follows the new velocity: dt under the
        euler integrator, dt / 2 under verlet): else a body held by friction creeps at the
        one step's tangential gain, g sin(theta) dt. All points are swept `iterations` times
        (projected Gauss-Seidel, _sweep), then the particles are placed on the new rigid state.
        Contacts are searched again on the moved bodies, up to `rounds` times, while some
        point is still closer than 0.95 contact_m. Returns the contact points resolved;
        the impulse of every pair in touch is added to step_contacts (_log_impulse): (x, y,
        normal) in N s per metre of width, until the contact log takes them."""
        found = 0
        self._push_left_m = np.full(self.count, contact_m)   # the positional correction left this step
        search_m = math.hypot(contact_m, self.spacing_m)   # a face's touching particle may sit between two
        for _ in range(rounds):   # the moved bodies may touch at new points: find them again
            near, _ = nearest_obstacle(s.pos_m, role, s.body, ptr, idx, search_m)
            contacts, deepest = self._contact_points(s, np.flatnonzero(near >= 0), near, contact_m, role, ptr, idx)
            if not contacts or (found and deepest > 0.95 * contact_m):
                break
            found += self._sweep(contacts, contact_m, restitution, friction, slide_dt_s, iterations)
            self.place(s)
        return found

    def _contact_points(self, s, sel, near, contact_m, role, ptr, idx):
        """The contact manifolds (resolve_contacts) of the body particles sel and their
        nearest obstacle particles near[sel]: a list of (A, B, q_A, q_B or None, the wall
        particle's position, velocity and face normal or None, its solid), and the smallest
        gap."""
        if sel.size == 0:
            return [], math.inf
        j = near[sel]
        b = np.where(s.body[j] >= 0, s.body[j], -1)
        pair = s.pos_m[sel] - s.pos_m[j]
        dist = np.hypot(pair[:, 0], pair[:, 1])
        face = s.normal_m[j]
        on_face = (b < 0) & (np.hypot(face[:, 0], face[:, 1]) > 0.5)   # a wall with a face normal
        if on_face.any():   # the face each one meets (at a convex corner, not always its particle's)
            face[on_face] = facing_normals(s.pos_m, s.normal_m, s.solid, role, ptr, idx, sel[on_face],
                                           j[on_face], self.spacing_m)
        normal = np.where(on_face[:, None], face, pair / np.maximum(dist, 1e-300)[:, None])
        gap = np.where(on_face, (pair * normal).sum(axis=1), dist)
        touch = gap < CONTACT_MARGIN * contact_m   # a resting body hovers at contact_m, give or take round-off
        if not touch.any():
            return [], math.inf
        sel, j, b, normal, gap, on_face = sel[touch], j[touch], b[touch], normal[touch], gap[touch], on_face[touch]
        a = s.body[sel]
        key = a * (self.count + OBSTACLE_KEYS) + obstacle_key(s, j, self.count, normal)
        order = np.lexsort((gap, key))
        starts = np.flatnonzero(np.r_[True, key[order][1:] != key[order][:-1]])
        ends = np.r_[starts[1:], len(order)]
        contacts = []
        for lo, hi in zip(starts, ends):
            group = order[lo:hi]                   # the deepest first
            n = normal[group[0]]
            along = s.pos_m[sel[group]] @ np.array([-n[1], n[0]])
            for k in dict.fromkeys((group[0], group[int(np.argmin(along))], group[int(np.argmax(along))])):
                A, B = int(a[k]), int(b[k])
                contacts.append((A, B, s.offset_m[sel[k]], s.offset_m[j[k]] if B >= 0 else None,
                                 s.pos_m[j[k]].copy(), s.vel_m_s[j[k]].copy(),
                                 normal[k].copy() if on_face[k] else None, int(s.solid[j[k]])))
        return contacts, float(gap.min())

    def _sweep(self, contacts, contact_m, restitution, friction, slide_dt_s, iterations) -> int:
        """The projected Gauss-Seidel sweeps of resolve_contacts over the contact points
        found: each point's normal impulse accumulates over the sweeps and stays >= 0, its
        friction impulse within +-mu times it, so the points of a manifold share the load as
        the simultaneous solution does. Returns the number of points."""
        inv_m, inv_i = self._inv_mass, self._inv_inertia
        normal_impulse = np.zeros(len(contacts))
        friction_impulse = np.zeros(len(contacts))
        directions = np.zeros((len(contacts), 2))   # each point's last normal
        approach = {}   # each point's v_n0, the first time its normal is known
        for _ in range(iterations):
            for k, (A, B, qa0, qb0, wall_pos, wall_vel, wall_n, _solid) in enumerate(contacts):
                qa = rotation(self.angle_rad[A]) @ qa0
                pa = self.centroid_m[A] + qa
                if B >= 0:
                    qb = rotation(self.angle_rad[B]) @ qb0
                    pb = self.centroid_m[B] + qb
                    wb, jb = inv_m[B], inv_i[B]
                else:
                    qb, pb, wb, jb = np.zeros(2), wall_pos, 0.0, 0.0
                if wall_n is None:
                    r = float(np.hypot(*(pa - pb)))
                    if r == 0.0:
                        continue
                    n, gap = (pa - pb) / r, r
                else:
                    n, gap = wall_n, float((pa - pb) @ wall_n)
                wa, ja = inv_m[A], inv_i[A]
                if wa + wb == 0.0:     # a held body against a wall or another held body
                    continue
                if gap < contact_m:
                    # at most one contact distance a step: a body deeper in a wall is not in
                    # contact but broken (the watchdog says so), and a jump would throw the water
                    push = min(contact_m - gap, self._push_left_m[A])
                    self._push_left_m[A] -= push
                    self.centroid_m[A] += n * push * wa / (wa + wb)
                    if B >= 0:
                        self.centroid_m[B] -= n * push * wb / (wa + wb)
                if k not in approach:
                    approach[k] = min(float(self._relative_velocity(A, B, qa, qb, wall_vel, at_start=True) @ n), 0.0)
                vn = float(self._relative_velocity(A, B, qa, qb, wall_vel) @ n)
                total = max(normal_impulse[k] + (-restitution * approach[k] - vn)
                            / self._contact_mass(n, qa, qb, wa, ja, wb, jb), 0.0)
                self._apply_impulse(A, B, (total - normal_impulse[k]) * n, qa, qb)
                normal_impulse[k] = total
                directions[k] = n
                if friction > 0.0:
                    t = np.array([-n[1], n[0]])
                    vt = float(self._relative_velocity(A, B, qa, qb, wall_vel) @ t)
                    limit = friction * normal_impulse[k]
                    total = float(np.clip(friction_impulse[k] - vt / self._contact_mass(t, qa, qb, wa, ja, wb, jb),
                                          -limit, limit))
                    self._apply_impulse(A, B, (total - friction_impulse[k]) * t, qa, qb, slide_dt_s)
                    friction_impulse[k] = total
        for k, contact in enumerate(contacts):
            n = directions[k]
            self._log_impulse(contact[0], contact[1], contact[7],
                              normal_impulse[k] * n + friction_impulse[k] * np.array([-n[1], n[0]]),
                              normal_impulse[k])
        return len(contacts)

    def _log_impulse(self, A: int, B: int, solid: int, impulse_N_s_per_m, normal_N_s_per_m: float) -> None:
        """Add one point's impulse on body A (from body B, or from the wall of `solid` where
        B < 0) to the step's contacts (step_contacts): keyed (lower body, obstacle), the
        obstacle a body's index or -1 - the solid's, the impulse the one on the lower body."""
        if B >= 0 and B < A:
            A, B, impulse_N_s_per_m = B, A, -impulse_N_s_per_m
        key = (A, B if B >= 0 else -1 - solid)
        total = self.step_contacts.setdefault(key, np.zeros(3))
        total[:2] += impulse_N_s_per_m
        total[2] += normal_N_s_per_m

    def _relative_velocity(self, A, B, qa, qb, wall_vel, at_start: bool = False):
        """The velocity of body A's point at arm qa relative to B's at qb (or the wall's), now
        or, at_start, in the rigid state at the step's start (begin_step's; the current one
        where no step began)."""
        v, w = self.velocity_m_s, self.omega_rad_s
        if at_start:
            v, w = getattr(self, "_v0", v), getattr(self, "_w0", w)
        va = v[A] + w[A] * np.array([-qa[1], qa[0]])
        return va - (wall_vel if B < 0 else v[B] + w[B] * np.array([-qb[1], qb[0]]))

    @staticmethod
    def _contact_mass(direction, qa, qb, wa, ja, wb, jb) -> float:
        """1/m_A + 1/m_B + (q_A x e)^2 / I_A + (q_B x e)^2 / I_B for an impulse along e."""
        ca = qa[0] * direction[1] - qa[1] * direction[0]
        cb = qb[0] * direction[1] - qb[1] * direction[0]
        return wa + wb + ca * ca * ja + cb * cb * jb

    def _apply_impulse(self, A, B, impulse_vec, qa, qb, displace_dt_s: float = 0.0) -> None:
        """An impulse on A at arm qa, and its opposite on B at qb (none on a wall); with
        displace_dt_s, the bodies also move by their velocity changes times it."""
        inv_m, inv_i = self._inv_mass, self._inv_inertia
        for body, sign, q in ((A, 1.0, qa), (B, -1.0, qb)):
            if body < 0:
                continue
            dv = sign * impulse_vec * inv_m[body]
            dw = sign * (q[0] * impulse_vec[1] - q[1] * impulse_vec[0]) * inv_i[body]
            self.velocity_m_s[body] += dv
            self.omega_rad_s[body] += dw
            if displace_dt_s:
                self.centroid_m[body] += dv * displace_dt_s
                self.angle_rad[body] += dw * displace_dt_s

    def place(self, s) -> None:
        """Put every body particle on its body's rigid state (position and velocity)."""
        sel = np.flatnonzero(s.kind == BODY)
        k = s.body[sel]
        q = np.einsum("nij,nj->ni", rotation(self.angle_rad)[k], s.offset_m[sel])
        s.pos_m[sel] = self.centroid_m[k] + q
        s.vel_m_s[sel] = self.velocity_m_s[k] + self.omega_rad_s[k, None] * np.column_stack([-q[:, 1], q[:, 0]])

    STATE_ARRAYS = ("centroid_m", "angle_rad", "velocity_m_s", "omega_rad_s", "force_N_per_m",
                    "torque_N", "_impulse", "_angular_impulse", "left_at_s", "left_at_m")

    def state(self) -> tuple[dict, dict]:
        """(arrays, record) of the rigid state and force accumulators, for checkpoints."""
        return ({f"bodies.{k}": getattr(self, k) for k in self.STATE_ARRAYS},
                {"impulse_time_s": self._impulse_time})

    def restore(self, arrays: dict, record: dict) -> None:
        for k in self.STATE_ARRAYS:
            if f"bodies.{k}" in arrays:    # a checkpoint written before bodies could leave has none
                setattr(self, k, np.array(arrays[f"bodies.{k}"]))
        self._impulse_time = record["impulse_time_s"]

    def sample(self, s, t_s: float) -> list[dict]:
        """One bodies.csv row per body: the rigid state and the mean fluid force."""
        self.sample_forces()
        return body_rows(t_s, self)

    def sample_forces(self) -> None:
        """Mean fluid force and torque since the last sample; resets the accumulators."""
        if self._impulse_time > 0:
            self.force_N_per_m = self._impulse / self._impulse_time
            self.torque_N = self._angular_impulse / self._impulse_time
        self._impulse[:] = 0.0
        self._angular_impulse[:] = 0.0
        self._impulse_time = 0.0


CONTACT_MARGIN = 1.02      # a point within 1.02 contact_m is in contact (its velocity constrained)
OBSTACLE_KEYS = 8 * 4096   # face sectors times solids: room for every wall obstacle


def obstacle_key(s, j, body_count: int, normal_m) -> np.ndarray:
    """The obstacle that particle j stands for: its body number, or body_count + 8 x its
    solid + the 45-degree sector of the face normal met there (normal_m, a row each j)."""
    angle = np.arctan2(normal_m[:, 1], normal_m[:, 0])
    sector = np.mod(np.rint(angle / (np.pi / 4)), 8).astype(np.int64)
    wall = body_count + 8 * s.solid[j].astype(np.int64) + sector
    return np.where(s.body[j] >= 0, s.body[j], wall)


def body_particles(shapes: list[BodyShape]):
    """(pos, vel, offsets, body index) of all body particles in their initial state."""
    if not shapes:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int)
    pos, vel, off, idx = [], [], [], []
    for k, s in enumerate(shapes):
        q = s.offsets_m @ rotation(s.angle_rad).T
        pos.append(s.centroid_m + q)
        vel.append(s.velocity_m_s + s.omega_rad_s * np.column_stack([-q[:, 1], q[:, 0]]))
        off.append(s.offsets_m)
        idx.append(np.full(len(q), k))
    return np.concatenate(pos), np.concatenate(vel), np.concatenate(off), np.concatenate(idx)


def body_means(values, body, count):
    """Mean of (n, 2) values per body."""
    n = np.maximum(np.bincount(body, minlength=count), 1)
    return np.column_stack([np.bincount(body, values[:, 0], count),
                            np.bincount(body, values[:, 1], count)]) / n[:, None]


def project_velocities(arms_m, vel_m_s, body, count):
    """Translation T (eq. 6) and angular velocity omega (eqs. 7, 8) of every body.

    arms_m are the particles' moment arms r_ki - r_kg. Returns (T (K,2), omega (K,)):
    the rigid motion with the same linear and angular momentum as vel_m_s."""
    T = body_means(vel_m_s, body, count)
    cross = arms_m[:, 0] * vel_m_s[:, 1] - arms_m[:, 1] * vel_m_s[:, 0]
    inertia = np.bincount(body, (arms_m ** 2).sum(axis=1), count)
    omega = np.bincount(body, cross, count) / np.where(inertia > 0, inertia, 1.0)
    return T, omega


def place_bodies(geometry, case: Case) -> list[BodyShape]:
    """Add the case's body particles to `geometry.particles`; remove fluid they displace.

    Fluid particles inside a body's outline or closer than body_model.fluid_clearance_d
    spacings to one of its particles are removed. A body overlapping a solid or
    another body is an error (ValueError naming it).
    """
    from scipy.spatial import cKDTree

    from mpsfloe.state import FLUID, Particles

    shapes = build_shapes(case)
    if not shapes:
        return shapes
    d = case.particles.spacing_m
    p = geometry.particles
    pos, vel, off, idx = body_particles(shapes)
    solid = p.kind != FLUID
    if solid.any():
        dist, _ = cKDTree(p.pos_m[solid]).query(pos)
        bad = dist < 0.5 * d
        if bad.any():
            k = int(idx[np.argmax(bad)])
            raise ValueError(f"body '{shapes[k].name}' overlaps a wall or solid")
    tree = cKDTree(pos)
    pairs = tree.query_pairs(0.5 * d, output_type="ndarray")
    if len(pairs):
        cross = idx[pairs[:, 0]] != idx[pairs[:, 1]]
        if cross.any():
            a, b = idx[pairs[cross][0]]
            raise ValueError(f"bodies '{shapes[a].name}' and '{shapes[b].name}' overlap")
    for a, shape in enumerate(shapes):   # a particle inside another body's outline
        inside = contains(shape.outline_m, pos) & (idx != a)
        if inside.any():
            raise ValueError(f"bodies '{shape.name}' and '{shapes[int(idx[inside][0])].name}' overlap")
    fluid = np.flatnonzero(p.kind == FLUID)
    dist, _ = tree.query(p.pos_m[fluid])
    drop = dist < case.body_model.fluid_clearance_d * d
    for s in shapes:
        drop |= contains(s.outline_m, p.pos_m[fluid])
    keep = np.ones(p.count, bool)
    keep[fluid[drop]] = False
    p.keep(keep)
    density = np.array([shapes[k].density_kg_m3 for k in idx])
    added = Particles.from_arrays(pos, np.full(len(pos), BODY), density, body=idx, vel_m_s=vel,
                                  offset_m=off)
    geometry.particles = p.concatenated(added)
    for s in shapes:
        geometry.outlines.append((s.name, s.outline_m))
    return shapes
