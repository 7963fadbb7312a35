"""Open and moving boundaries: the piston wavemaker, the soluble moving wall inflow, sinks.

* Piston wavemaker: `wall_rows` rows of paddle particles (pressure solved, as walls)
  and `dummy_rows` dummy rows behind its face, all moved rigidly by xi(t) from
  mpsfloe.waves. The walls are placed at t + dt before each step, with the paddle
  velocity, so the fluid sees the wall where it will be (as a moving wall in MPS).
  With wavemaker.absorption, the paddle adds the correction velocity of waves.py eq.
  (A1) from the surface it measures at its face (gauges.surface_level 1.5 d in front
  of it), low-passed over absorption_filter_s against the particle noise; the
  displacement is xi(t) plus the integral of that correction, which relaxes back to
  xi(t) over absorption_drift_s (the drift correction, eq. A2).
* Soluble moving wall (Gotoh et al. 2001): a block of inflow-wall particles behind
  the inflow section x_s advances at the inflow velocity u(y); a particle that crosses
  x_s becomes a fluid particle with that velocity, and a new row is added at the back
  of every layer each time the layer has advanced one spacing, so the block keeps its
  thickness. The inflow velocity profile is per lattice layer, so a sheared profile
  works the same way as a uniform one.
  Only the block's front `wall_rows` rows are walls; the rows behind them are
  dummies that move with the block (reclassified at every rebuild), so the back of the
  block is never a free surface and its pressure is the hydrostatic extrapolation.
* Sinks: fluid particles inside a sink region are removed (for good: ids are never
  reused) at the next rebuild of the particle set.

Each is a `Component` (components.py): the simulation calls its hooks and never names it.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from mpsfloe.components import Component
from mpsfloe.config import Case, InflowCfg, WavemakerCfg
from mpsfloe.geometry import lattice_levels, region_mask, solids_of
from mpsfloe.output.series import INFLOW_COLUMNS, PADDLE_COLUMNS
from mpsfloe.state import (DUMMY, FLUID, INFLOW_WALL, MOVER_INFLOW, MOVER_NONE, MOVER_PADDLE,
                           PADDLE, Particles)
from mpsfloe.gauges import surface_level
from mpsfloe.waves import (PaddleMotion, absorption_gain_1_s, absorption_velocity_m_s, cnoidal_paddle,
                           cnoidal_train_paddle, drift_corrected_absorption, elevation_paddle, regular_paddle,
                           solitary_paddle)

# The drift correction's default time constant for regular waves, in periods. Transient
# waves get none: the paddle's net displacement is then the water of the waves it let out.
DRIFT_PERIODS = 10.0


def read_series(path: str, column: str) -> np.ndarray:
    """Rows (time_s, value) of a CSV file with the header 'time_s,<column>'."""
    p = Path(path)
    try:
        with open(p, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise ValueError(f"wavemaker.file '{p}' cannot be read: {exc.strerror}") from None
    if not rows or [c.strip() for c in rows[0][:2]] != ["time_s", column]:
        raise ValueError(f"wavemaker.file '{p}': the first line must be 'time_s,{column}'")
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError):
        raise ValueError(f"wavemaker.file '{p}': every line needs two numbers") from None
    if len(data) < 2 or not np.isfinite(data).all() or (np.diff(data[:, 0]) <= 0).any():
        raise ValueError(f"wavemaker.file '{p}': needs two or more rows with increasing time_s")
    return data


def read_timeseries(path: str) -> PaddleMotion:
    """A paddle motion from a CSV file with a header and columns time_s, displacement_m."""
    data = read_series(path, "displacement_m")
    return PaddleMotion(data[:, 0] - data[0, 0], data[:, 1] - data[0, 1],
                        f"time series from {Path(path).name} ({len(data)} samples)")


def paddle_motion(cfg: WavemakerCfg, g_m_s2: float):
    """The paddle motion the case asks for (mpsfloe.waves): for height_m at the paddle, or
    for paddle_height_m when the height is asked for at target_x_m (mpsfloe.wave_target)."""
    height = cfg.paddle_height_m if cfg.paddle_height_m is not None else cfg.height_m
    if cfg.wave == "solitary":
        return solitary_paddle(height, cfg.depth_m, g_m_s2, theory=cfg.theory)
    if cfg.wave == "cnoidal":
        return cnoidal_paddle(height, cfg.period_s, cfg.depth_m, g_m_s2, theory=cfg.theory)
    if cfg.wave == "regular" and cfg.theory == "long_wave":
        try:
            return cnoidal_train_paddle(height, cfg.period_s, cfg.depth_m, cfg.ramp_periods, g_m_s2)
        except ValueError as exc:
            raise ValueError(f"wavemaker: theory = \"long_wave\" makes regular waves a cnoidal train, but {exc}; "
                             "use theory = \"linear\"") from None
    if cfg.wave == "regular":
        return regular_paddle(height, cfg.period_s, cfg.depth_m, cfg.ramp_periods, g_m_s2,
                              order=cfg.order, second_order_theory=cfg.second_order_theory)
    if cfg.wave == "timeseries":
        return read_timeseries(cfg.file)
    if cfg.wave == "elevation":
        data = read_series(cfg.file, "eta_m")
        return elevation_paddle(data[:, 0], data[:, 1], cfg.depth_m, g_m_s2, theory=cfg.theory,
                                source=Path(cfg.file).name)
    return PaddleMotion(np.array([0.0, 1.0]), np.zeros(2), "still paddle")


class Paddle(Component):
    """A piston wavemaker: its particles, motion and the force of the water on it."""

    name = "paddle"
    series = ("paddle", PADDLE_COLUMNS, "gauges")

    def __init__(self, cfg: WavemakerCfg, motion, spacing_m: float, n0: float, g_m_s2: float,
                 solid_index: int = -1):
        self.cfg = cfg
        self.motion = motion
        self.d = spacing_m
        self.n0 = n0
        self.solid_index = solid_index
        self.displacement_m = 0.0
        self.velocity_m_s = 0.0
        self.acceleration_m_s2 = 0.0
        # active absorption (eq. A1): the gain at the wave's period (long waves: sqrt(g/h))
        self.absorbing = cfg.absorption
        period = cfg.period_s if cfg.wave in ("regular", "cnoidal") else None
        self.gain_1_s = absorption_gain_1_s(cfg.depth_m, period, g_m_s2)
        self.drift_s = cfg.absorption_drift_s if cfg.absorption_drift_s is not None else \
            (DRIFT_PERIODS * cfg.period_s if cfg.wave == "regular" else 0.0)
        self.face_elevation = motion.face_elevation(cfg.depth_m, g_m_s2) if cfg.absorption else None
        self.still_surface_m = None      # the surface at the face at the first step
        self.eta_face_m = 0.0            # measured there, low-passed
        self.absorption_m_s = 0.0        # u_a of eq. (A1)
        self.absorbed_m = 0.0            # its integral: the paddle's displacement beyond xi(t)

    def particles(self, wall_rows: int, dummy_rows: int, density_kg_m3: float) -> Particles:
        """Wall rows (kind paddle) and dummy rows behind the face at x_m, on the lattice levels."""
        d = self.d
        y = lattice_levels(self.cfg.y_min_m, self.cfg.y_max_m, d)
        rows = wall_rows + dummy_rows
        x = self.cfg.x_m - (np.arange(rows) + 0.5) * d
        X, Y = np.meshgrid(x, y)
        kind = np.where(np.arange(rows) < wall_rows, PADDLE, DUMMY)[None, :].repeat(len(y), 0)
        pos = np.column_stack([X.ravel(), Y.ravel()])
        return Particles.from_arrays(pos, kind.ravel(), np.full(len(pos), density_kg_m3),
                                     mover=np.full(len(pos), MOVER_PADDLE),
                                     normal_m=np.tile([1.0, 0.0], (len(pos), 1)),
                                     solid=np.full(len(pos), self.solid_index))

    def state_at(self, t_s: float) -> tuple[float, float]:
        """(xi, dxi/dt) at time t_s."""
        tau = t_s - self.cfg.start_time_s
        if tau <= 0.0:
            return 0.0, 0.0
        return self.motion.displacement(tau), self.motion.velocity(tau)

    def absorb(self, s: Particles, t_s: float, dt_s: float) -> None:
        """Eq. (A1): the correction velocity from the surface at the face at time t (the
        measured elevation low-passed over absorption_filter_s), and its integral, held
        to the programme by the drift correction (eq. A2, time constant drift_s)."""
        surface = surface_level(s, self.cfg.x_m + self.displacement_m + 1.5 * self.d, self.d, self.n0)
        if self.still_surface_m is None:
            self.still_surface_m = surface
        if np.isfinite(surface):
            a = dt_s / (self.cfg.absorption_filter_s + dt_s)
            self.eta_face_m += a * (surface - self.still_surface_m - self.eta_face_m)
        eta_0 = self.face_elevation(t_s - self.cfg.start_time_s)
        u_a = absorption_velocity_m_s(self.eta_face_m, eta_0, self.gain_1_s)
        self.absorption_m_s, self.absorbed_m = drift_corrected_absorption(u_a, self.absorbed_m, dt_s,
                                                                          self.drift_s)

    def before_step(self, s: Particles, t_s: float, dt_s: float) -> None:
        """Place the paddle at its position and velocity of time t + dt (with its
        absorption correction); its acceleration over the step enters its dummies'
        pressure extrapolation."""
        xi, u = self.state_at(t_s + dt_s)
        if self.absorbing:
            self.absorb(s, t_s, dt_s)
            xi, u = xi + self.absorbed_m, u + self.absorption_m_s
        sel = s.mover == MOVER_PADDLE
        s.pos_m[sel, 0] += xi - self.displacement_m
        s.vel_m_s[sel, 0] = u
        s.vel_m_s[sel, 1] = 0.0
        self.acceleration_m_s2 = (u - self.velocity_m_s) / dt_s
        self.displacement_m, self.velocity_m_s = xi, u

    def wall_acceleration(self, acc_m_s2: np.ndarray) -> None:
        acc_m_s2[MOVER_PADDLE] = (self.acceleration_m_s2, 0.0)

    def state(self) -> tuple[dict, dict]:
        return {}, {"displacement_m": self.displacement_m, "velocity_m_s": self.velocity_m_s,
                    "acceleration_m_s2": self.acceleration_m_s2, "still_surface_m": self.still_surface_m,
                    "eta_face_m": self.eta_face_m, "absorption_m_s": self.absorption_m_s,
                    "absorbed_m": self.absorbed_m}

    def restore(self, arrays: dict, record: dict) -> None:
        self.displacement_m, self.velocity_m_s = record["displacement_m"], record["velocity_m_s"]
        self.acceleration_m_s2 = record["acceleration_m_s2"]
        self.still_surface_m = record.get("still_surface_m")
        for key in ("eta_face_m", "absorption_m_s", "absorbed_m"):   # absent before absorption existed
            setattr(self, key, record.get(key, 0.0))

    def sample(self, s: Particles, t_s: float) -> list[dict]:
        return [{"time_s": t_s, "displacement_m": self.displacement_m,
                 "velocity_m_s": self.velocity_m_s, "force_N_per_m": self.force_N_per_m(s),
                 "eta_face_m": self.eta_face_m if self.absorbing else np.nan,
                 "absorption_m_s": self.absorption_m_s}]

    def summary(self) -> dict:
        out = {"motion": self.motion.description, "stroke_m": self.motion.stroke_m}
        if self.absorbing:   # how far the absorption moved the paddle beyond its programme
            out["absorbed_m"] = self.absorbed_m
        return out

    def force_N_per_m(self, s: Particles) -> float:
        """The water's horizontal push on the face: sum of p d over the front row."""
        face = self.cfg.x_m + self.displacement_m
        front = (s.kind == PADDLE) & (s.pos_m[:, 0] > face - self.d)
        return float(s.pressure_Pa[front].sum() * self.d)


class Inflow(Component):
    """The soluble moving wall: layers of inflow-wall particles fed at the back."""

    name = "inflow"
    series = ("inflow", INFLOW_COLUMNS, "gauges")

    def __init__(self, cfg: InflowCfg, rows: int, spacing_m: float, density_kg_m3: float,
                 wall_rows: int = 2, solid_index: int = -1):
        self.cfg = cfg
        self.rows = rows
        self.wall_rows = wall_rows
        self.solid_index = solid_index
        self.d = spacing_m
        self.density = density_kg_m3
        self.levels_m = lattice_levels(cfg.y_min_m, cfg.y_min_m + cfg.depth_m, spacing_m)
        if cfg.profile is not None:
            prof = np.asarray(cfg.profile, dtype=float)
            self.speed_m_s = np.interp(self.levels_m, prof[:, 0], prof[:, 1])
        else:
            self.speed_m_s = np.full(self.levels_m.size, cfg.velocity_m_s)
        self.advanced_m = np.zeros(self.levels_m.size)   # distance each layer has moved
        self.spawned = np.zeros(self.levels_m.size, np.int64)
        self.converted = 0            # particles turned into fluid so far
        self.converted_at_sample = 0
        self.time_at_sample_s = 0.0

    @property
    def target_discharge_m2_s(self) -> float:
        """The discharge the block delivers, sum of u_j d over its layers (m^2/s)."""
        return float(self.speed_m_s.sum() * self.d)

    def _block(self, layer: np.ndarray, row: np.ndarray) -> Particles:
        d = self.d
        x = self.cfg.x_m - (self.rows + row + 0.5) * d + self.advanced_m[layer]
        pos = np.column_stack([x, self.levels_m[layer]])
        vel = np.column_stack([self.speed_m_s[layer], np.zeros(layer.size)])
        block = Particles.from_arrays(pos, np.full(layer.size, INFLOW_WALL),
                                      np.full(layer.size, self.density), vel_m_s=vel,
                                      mover=np.full(layer.size, MOVER_INFLOW),
                                      normal_m=np.tile([1.0, 0.0], (layer.size, 1)),
                                      solid=np.full(layer.size, self.solid_index))
        self.classify(block)
        return block

    def classify(self, s: Particles) -> None:
        """Block particles in the front `wall_rows` rows are inflow walls, those behind dummies."""
        sel = s.mover == MOVER_INFLOW
        deep = s.pos_m[:, 0] < self.cfg.x_m - self.wall_rows * self.d
        s.kind[sel & deep] = DUMMY
        s.kind[sel & ~deep] = INFLOW_WALL

    def particles(self) -> Particles:
        """The initial block: `rows` rows behind the section on every layer."""
        layer, row = np.meshgrid(np.arange(self.levels_m.size), np.arange(self.rows) - self.rows,
                                 indexing="ij")
        return self._block(layer.ravel(), row.ravel())

    def before_step(self, s: Particles, t_s: float, dt_s: float) -> None:
        self.move(s, dt_s)

    def at_rebuild(self, s: Particles):
        """Reclassify the block's rows and add the new ones at its back."""
        self.classify(s)
        return None, self.new_rows(s)

    def rebuild_due(self) -> bool:
        return self.rows_overdue()

    def sample(self, s: Particles, t_s: float) -> list[dict]:
        return [{"time_s": t_s, "discharge_m2_s": self.sample_discharge(t_s),
                 "target_discharge_m2_s": self.target_discharge_m2_s,
                 "converted_particles": self.converted}]

    def summary(self) -> dict:
        return {"converted_particles": self.converted,
                "target_discharge_m2_s": self.target_discharge_m2_s}

    def move(self, s: Particles, dt_s: float) -> None:
        """Advance the block by u dt; particles past the section become fluid."""
        sel = s.mover == MOVER_INFLOW
        s.pos_m[sel] += s.vel_m_s[sel] * dt_s
        self.advanced_m += self.speed_m_s * dt_s
        crossed = sel & (s.pos_m[:, 0] > self.cfg.x_m)
        if crossed.any():
            s.kind[crossed] = FLUID
            s.mover[crossed] = MOVER_NONE
            self.converted += int(crossed.sum())

    def rows_overdue(self) -> bool:
        """True when some layer is a whole row behind: its new rows are normally added at
        the periodic rebuild, and this asks for an extra one (fast inflows, long intervals)."""
        return bool((self.advanced_m >= (self.spawned + 2) * self.d).any())

    def new_rows(self, s: Particles) -> Particles | None:
        """The rows to add at the back of each layer (with fresh ids from s)."""
        due = np.floor(self.advanced_m / self.d + 1e-9).astype(np.int64) - self.spawned
        if not (due > 0).any():
            return None
        layer = np.repeat(np.arange(self.levels_m.size), np.maximum(due, 0))
        row = np.concatenate([self.spawned[j] + np.arange(n) for j, n in enumerate(due) if n > 0])
        self.spawned += np.maximum(due, 0)
        block = self._block(layer, row)
        first = s.new_ids(block.count)
        block.id = np.arange(first, first + block.count, dtype=np.int64)
        return block

    def state(self) -> tuple[dict, dict]:
        """(arrays, record) of the block's progress and counters, for checkpoints."""
        return ({"inflow.advanced_m": self.advanced_m, "inflow.spawned": self.spawned},
                {"converted": self.converted, "converted_at_sample": self.converted_at_sample,
                 "time_at_sample_s": self.time_at_sample_s})

    def restore(self, arrays: dict, record: dict) -> None:
        self.advanced_m = np.array(arrays["inflow.advanced_m"])
        self.spawned = np.array(arrays["inflow.spawned"])
        self.converted = record["converted"]
        self.converted_at_sample = record["converted_at_sample"]
        self.time_at_sample_s = record["time_at_sample_s"]

    def sample_discharge(self, t_s: float) -> float:
        """Discharge delivered since the last sample: converted area per time (m^2/s)."""
        dt = t_s - self.time_at_sample_s
        q = (self.converted - self.converted_at_sample) * self.d ** 2 / dt if dt > 0 else 0.0
        self.converted_at_sample, self.time_at_sample_s = self.converted, t_s
        return q


def in_sinks(case: Case, s: Particles) -> np.ndarray:
    """Mask of the fluid particles inside any sink region."""
    out = np.zeros(s.count, bool)
    fluid = s.kind == FLUID
    for r in case.sinks:
        out[fluid] |= region_mask(r, s.pos_m[fluid])
    return out


class Sinks(Component):
    """The case's sinks: fluid inside them is removed at every rebuild and counted."""

    name = "sinks"

    def __init__(self, case: Case):
        self.case = case
        self.removed = 0

    def at_rebuild(self, s: Particles):
        gone = in_sinks(self.case, s)
        self.removed += int(gone.sum())
        return ~gone, None

    def state(self) -> tuple[dict, dict]:
        return {}, {"removed": self.removed}

    def restore(self, arrays: dict, record: dict) -> None:
        self.removed = record["removed"]


def damping_rate_1_s(x_m: np.ndarray, x_start_m: float, x_end_m: float, strength_1_s: float) -> np.ndarray:
    """The damping rate of a zone at x: strength s^2, s = (x - x_start) / (x_end - x_start)
    clipped to [0, 1]."""
    frac = np.clip((np.asarray(x_m) - x_start_m) / (x_end_m - x_start_m), 0.0, 1.0)
    return strength_1_s * frac ** 2


class DampingZones(Component):
    """The case's damping zones (passive absorbing beaches): before each step, the fluid
    velocities are multiplied by exp(-rate dt), rate = damping_rate_1_s (the exact decay
    of du/dt = -rate u over the step, so any strength is stable)."""

    name = "damping_zones"

    def __init__(self, zones):
        self.zones = zones

    def before_step(self, s: Particles, t_s: float, dt_s: float) -> None:
        fluid = np.flatnonzero(s.kind == FLUID)
        x = s.pos_m[fluid, 0]
        rate = np.zeros(len(fluid))
        for z in self.zones:
            rate += damping_rate_1_s(x, z.x_start_m, z.x_end_m, z.strength_1_s)
        damped = rate > 0
        s.vel_m_s[fluid[damped]] *= np.exp(-rate[damped] * dt_s)[:, None]


def place_boundaries(geometry, case: Case, g_m_s2: float, n0: float):
    """Add the paddle and inflow particles to geometry.particles, removing the fluid they
    displace (behind the paddle face or inflow section, or closer than 0.75 d); n0 the
    lattice number density (for the absorbing paddle's surface).
    Returns (Paddle | None, Inflow | None, warnings). ValueError on an overlap."""
    from scipy.spatial import cKDTree

    d = case.particles.spacing_m
    rho = case.fluid.density_kg_m3
    paddle = inflow = None
    notes = []
    parts = []
    behind = np.zeros(geometry.particles.count, bool)
    p = geometry.particles
    fluid = p.kind == FLUID
    if case.wavemaker is not None:
        motion = paddle_motion(case.wavemaker, g_m_s2)
        if motion.warning:
            notes.append(f"wavemaker: {motion.warning}")
        paddle = Paddle(case.wavemaker, motion, d, n0, g_m_s2, solid_index=len(solids_of(case)))
        parts.append(("the wavemaker", paddle.particles(case.particles.wall_rows,
                                                         case.particles.dummy_rows, rho)))
        w = case.wavemaker
        behind |= fluid & (p.pos_m[:, 0] < w.x_m) & (p.pos_m[:, 1] > w.y_min_m) & (p.pos_m[:, 1] < w.y_max_m)
    if case.inflow is not None:
        c = case.inflow
        inflow = Inflow(c, case.inflow_rows, d, rho, case.particles.wall_rows,
                        solid_index=len(solids_of(case)) + 1)
        parts.append(("the inflow block", inflow.particles()))
        behind |= fluid & (p.pos_m[:, 0] < c.x_m) & (p.pos_m[:, 1] > c.y_min_m) & (
            p.pos_m[:, 1] < c.y_min_m + c.depth_m)
    if not parts:
        return None, None, notes
    solid = ~fluid
    tree_solid = cKDTree(p.pos_m[solid]) if solid.any() else None
    drop = behind
    for label, block in parts:
        if tree_solid is not None and (tree_solid.query(block.pos_m)[0] < 0.5 * d).any():
            raise ValueError(f"{label} overlaps a wall or solid")
        dist, _ = cKDTree(block.pos_m).query(p.pos_m)
        drop |= fluid & (dist < 0.75 * d)
    p.keep(~drop)
    merged = p
    for _, block in parts:
        merged = merged.concatenated(block)
    geometry.particles = merged
    return paddle, inflow, notes
