"""Wave gauges, pressure probes and pressure lines, read from the particles.

At a gauge at x_g (spacing d, number-density radius r_e):

* surface_m: the top of the water column, y_top + d/2, with y_top the highest fluid
  particle within |x - x_g| <= d whose number density is at least half of n0 (so a
  detached droplet is not taken for the surface); blank when the column is dry;
* eta_m = surface_m - the surface at the gauge at t = 0 (its still-water level);
* discharge_m2_s: sum of u_x d over the fluid particles within |x - x_g| < d/2, the
  volume flux through the section per unit width;
* pressure_Pa at (x_g, y_g): the kernel-weighted mean sum w p / sum w over the fluid,
  wall and paddle particles within r_e, w(r) = r_e / r - 1; blank when none is near;
* a pressure line's points: the same at each point (pressure_lines.csv).
"""
from __future__ import annotations

import numpy as np

from mpsfloe.components import Component
from mpsfloe.config import Case, GaugeCfg
from mpsfloe.output.series import GAUGE_COLUMNS
from mpsfloe.state import FLUID, GRADIENT, Particles, has


def surface_level(s: Particles, x_m: float, d: float, n0: float) -> float:
    """y of the free surface above x_m (NaN when dry)."""
    band = (s.kind == FLUID) & (np.abs(s.pos_m[:, 0] - x_m) <= d) & (s.number_density >= 0.5 * n0)
    return float(s.pos_m[band, 1].max() + 0.5 * d) if band.any() else np.nan


def discharge(s: Particles, x_m: float, d: float) -> float:
    """Volume flux per unit width through the section x = x_m (m^2/s)."""
    band = (s.kind == FLUID) & (np.abs(s.pos_m[:, 0] - x_m) < 0.5 * d)
    return float(s.vel_m_s[band, 0].sum() * d)


def point_pressure(s: Particles, point_m, re_m: float) -> float:
    """Kernel-weighted pressure at a point (NaN when no particle is within re_m)."""
    return float(line_pressures(s, np.asarray([point_m], float), re_m)[0])


def line_pressures(s: Particles, points_m: np.ndarray, re_m: float) -> np.ndarray:
    """The kernel-weighted pressure sum w p / sum w (w = re/r - 1) over the fluid, wall and
    paddle particles within re_m of every point of points_m (M, 2), NaN where none is near;
    only the particles in the points' bounding box grown by re_m are read."""
    lo, hi = points_m.min(axis=0) - re_m, points_m.max(axis=0) + re_m
    box = np.flatnonzero(np.all((s.pos_m >= lo) & (s.pos_m <= hi), axis=1) & has(s.kind, GRADIENT) & (s.body < 0))
    r = np.hypot(s.pos_m[box, 0][None, :] - points_m[:, :1], s.pos_m[box, 1][None, :] - points_m[:, 1:])
    w = np.where(r < re_m, re_m / np.maximum(r, 1e-12 * re_m) - 1.0, 0.0)
    total = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, (w @ s.pressure_Pa[box]) / total, np.nan)


PRESSURE_LINE_COLUMNS = ("time_s", "line", "s_m", "x_m", "y_m", "pressure_Pa")


class PressureLines(Component):
    """The case's pressure lines (config.PressureLineCfg): pressure_lines.csv, one row per
    point per sample, s_m the distance along the line from its start."""

    name = "pressure_lines"
    series = ("pressure_lines", PRESSURE_LINE_COLUMNS, "loads")

    def __init__(self, lines, spacing_m: float, re_m: float):
        self.names = [line.name for line in lines]
        self.points_m, self.s_m = [], []
        for line in lines:
            a, b = np.asarray(line.start_m, float), np.asarray(line.end_m, float)
            length = float(np.hypot(*(b - a)))
            count = line.points or max(int(round(length / spacing_m)) + 1, 2)
            t = np.linspace(0.0, 1.0, count)
            self.points_m.append(a + t[:, None] * (b - a))
            self.s_m.append(t * length)
        self.re = re_m

    def sample(self, s: Particles, time_s: float) -> list[dict]:
        rows = []
        for name, pts, along in zip(self.names, self.points_m, self.s_m):
            for (x, y), sm, p in zip(pts, along, line_pressures(s, pts, self.re)):
                rows.append({"time_s": time_s, "line": name, "s_m": float(sm), "x_m": float(x), "y_m": float(y),
                             "pressure_Pa": float(p)})
        return rows


TARGET_GAUGE = "target"   # the gauge a run adds at wavemaker.target_x_m (wave_target.py)


def target_gauge(case: Case) -> list[GaugeCfg]:
    """The gauge at target_x_m that a run adds to the case's own (none without a target)."""
    w = case.wavemaker
    if w is None or w.target_x_m is None:
        return []
    return [GaugeCfg(name=TARGET_GAUGE, x_m=w.target_x_m)]


class Gauges(Component):
    """The case's gauges; `sample` returns one row per gauge."""

    name = "gauges"
    series = ("gauges", GAUGE_COLUMNS, "gauges")

    def __init__(self, gauges: list[GaugeCfg], spacing_m: float, re_m: float, n0: float):
        self.cfg = gauges
        self.names = [g.name or f"G{k + 1}" for k, g in enumerate(gauges)]
        self.d, self.re, self.n0 = spacing_m, re_m, n0
        self.still_m = None

    @property
    def count(self) -> int:
        return len(self.cfg)

    def state(self) -> tuple[dict, dict]:
        return ({} if self.still_m is None else {"gauges.still_m": self.still_m}), {}

    def restore(self, arrays: dict, record: dict) -> None:
        if "gauges.still_m" in arrays:
            self.still_m = np.array(arrays["gauges.still_m"])

    def sample(self, s: Particles, time_s: float) -> list[dict]:
        surface = np.array([surface_level(s, g.x_m, self.d, self.n0) for g in self.cfg])
        if self.still_m is None:
            self.still_m = surface.copy()
        rows = []
        for k, g in enumerate(self.cfg):
            p = point_pressure(s, (g.x_m, g.y_m), self.re) if g.y_m is not None else np.nan
            rows.append({"time_s": time_s, "gauge": self.names[k], "x_m": g.x_m,
                         "y_m": g.y_m if g.y_m is not None else np.nan,
                         "eta_m": surface[k] - self.still_m[k], "surface_m": surface[k],
                         "discharge_m2_s": discharge(s, g.x_m, self.d), "pressure_Pa": p})
        return rows
