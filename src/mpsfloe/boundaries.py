"""Open and moving boundaries: the piston wavemaker, the soluble moving wall inflow, sinks.

* Piston wavemaker: `wall_rows` rows of paddle particles (pressure solved, as walls)
  and `dummy_rows` dummy rows behind its face, all moved rigidly by xi(t) from
  mpsfloe.waves. The walls are placed at t + dt before each step, with the paddle
  velocity, so the fluid sees the wall where it will be (as a moving wall in MPS).
* Soluble moving wall (Gotoh et al. 2001): a block of inflow-wall particles behind
  the inflow section x_s advances at the inflow velocity u(y); a particle that crosses
  x_s becomes a fluid particle with that velocity, and a new row is added at the back
  of every layer each time the layer has advanced one spacing, so the block keeps its
  thickness. The inflow velocity profile is per lattice layer, so a sheared profile
  works the same way as a uniform one.
* Sinks: fluid particles inside a sink region are removed (for good: ids are never
  reused) at the next rebuild of the particle set.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from mpsfloe.config import Case, InflowCfg, WavemakerCfg
from mpsfloe.geometry import lattice_levels, region_mask
from mpsfloe.state import (DUMMY, FLUID, INFLOW_WALL, MOVER_INFLOW, MOVER_NONE, MOVER_PADDLE,
                           PADDLE, Particles)
from mpsfloe.waves import PaddleMotion, cnoidal_paddle, regular_paddle, solitary_paddle


def read_timeseries(path: str) -> PaddleMotion:
    """A paddle motion from a CSV file with a header and columns time_s, displacement_m."""
    p = Path(path)
    try:
        with open(p, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise ValueError(f"wavemaker.file '{p}' cannot be read: {exc.strerror}") from None
    if not rows or [c.strip() for c in rows[0][:2]] != ["time_s", "displacement_m"]:
        raise ValueError(f"wavemaker.file '{p}': the first line must be 'time_s,displacement_m'")
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError):
        raise ValueError(f"wavemaker.file '{p}': every line needs two numbers") from None
    if len(data) < 2 or not np.isfinite(data).all() or (np.diff(data[:, 0]) <= 0).any():
        raise ValueError(f"wavemaker.file '{p}': needs two or more rows with increasing time_s")
    return PaddleMotion(data[:, 0] - data[0, 0], data[:, 1] - data[0, 1],
                        f"time series from {p.name} ({len(data)} samples)")


def paddle_motion(cfg: WavemakerCfg, g_m_s2: float):
    """The paddle motion the case asks for (mpsfloe.waves)."""
    if cfg.wave == "solitary":
        return solitary_paddle(cfg.height_m, cfg.depth_m, g_m_s2)
    if cfg.wave == "cnoidal":
        return cnoidal_paddle(cfg.height_m, cfg.period_s, cfg.depth_m, g_m_s2)
    if cfg.wave == "regular":
        return regular_paddle(cfg.height_m, cfg.period_s, cfg.depth_m, cfg.ramp_periods, g_m_s2)
    if cfg.wave == "timeseries":
        return read_timeseries(cfg.file)
    return PaddleMotion(np.array([0.0, 1.0]), np.zeros(2), "still paddle")


class Paddle:
    """A piston wavemaker: its particles, motion and the force of the water on it."""

    def __init__(self, cfg: WavemakerCfg, motion, spacing_m: float):
        self.cfg = cfg
        self.motion = motion
        self.d = spacing_m
        self.displacement_m = 0.0
        self.velocity_m_s = 0.0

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
                                     mover=np.full(len(pos), MOVER_PADDLE))

    def state_at(self, t_s: float) -> tuple[float, float]:
        """(xi, dxi/dt) at time t_s."""
        tau = t_s - self.cfg.start_time_s
        if tau <= 0.0:
            return 0.0, 0.0
        return self.motion.displacement(tau), self.motion.velocity(tau)

    def move(self, s: Particles, t_new_s: float) -> None:
        """Place the paddle at its position and velocity of time t_new_s."""
        xi, u = self.state_at(t_new_s)
        sel = s.mover == MOVER_PADDLE
        s.pos_m[sel, 0] += xi - self.displacement_m
        s.vel_m_s[sel, 0] = u
        s.vel_m_s[sel, 1] = 0.0
        self.displacement_m, self.velocity_m_s = xi, u

    def state(self) -> dict:
        return {"displacement_m": self.displacement_m, "velocity_m_s": self.velocity_m_s}

    def restore(self, record: dict) -> None:
        self.displacement_m, self.velocity_m_s = record["displacement_m"], record["velocity_m_s"]

    def force_N_per_m(self, s: Particles) -> float:
        """The water's horizontal push on the face: sum of p d over the front row."""
        face = self.cfg.x_m + self.displacement_m
        front = (s.kind == PADDLE) & (s.pos_m[:, 0] > face - self.d)
        return float(s.pressure_Pa[front].sum() * self.d)


class Inflow:
    """The soluble moving wall: layers of inflow-wall particles fed at the back."""

    def __init__(self, cfg: InflowCfg, rows: int, spacing_m: float, density_kg_m3: float):
        self.cfg = cfg
        self.rows = rows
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
        return Particles.from_arrays(pos, np.full(layer.size, INFLOW_WALL),
                                     np.full(layer.size, self.density), vel_m_s=vel,
                                     mover=np.full(layer.size, MOVER_INFLOW))

    def particles(self) -> Particles:
        """The initial block: `rows` rows behind the section on every layer."""
        layer, row = np.meshgrid(np.arange(self.levels_m.size), np.arange(self.rows) - self.rows,
                                 indexing="ij")
        return self._block(layer.ravel(), row.ravel())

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


def place_boundaries(geometry, case: Case, g_m_s2: float):
    """Add the paddle and inflow particles to geometry.particles, removing the fluid they
    displace (behind the paddle face or inflow section, or closer than 0.75 d).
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
        paddle = Paddle(case.wavemaker, motion, d)
        parts.append(("the wavemaker", paddle.particles(case.particles.wall_rows,
                                                         case.particles.dummy_rows, rho)))
        w = case.wavemaker
        behind |= fluid & (p.pos_m[:, 0] < w.x_m) & (p.pos_m[:, 1] > w.y_min_m) & (p.pos_m[:, 1] < w.y_max_m)
    if case.inflow is not None:
        c = case.inflow
        inflow = Inflow(c, case.inflow_rows, d, rho)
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
