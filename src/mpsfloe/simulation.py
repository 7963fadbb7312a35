"""The run: setup, time-step control, output schedule, progress and summary."""
from __future__ import annotations

import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from mpsfloe.bodies import RigidBodies, place_bodies
from mpsfloe.boundaries import in_sinks, place_boundaries
from mpsfloe.gauges import Gauges
from mpsfloe.config import Case
from mpsfloe.geometry import Geometry, build_geometry
from mpsfloe.output.series import (BODY_COLUMNS, GAUGE_COLUMNS, INFLOW_COLUMNS, PADDLE_COLUMNS,
                                   CsvSeries, body_rows)
from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import number_density
from mpsfloe.model import Model
from mpsfloe.output.files import atomic_write_json
from mpsfloe.output.vtk import PvdSeries, write_vtu
from mpsfloe.state import BODY, KIND_NAMES, Particles
from mpsfloe.step import PhaseTimer, advance, moving_mask
from mpsfloe.pressure import PressureSolveError, PressureSolver


class RunError(RuntimeError):
    """The run cannot go on (instability, particles lost, solver failure)."""


RUN_MARKERS = ("summary.json", "case.json", "particles.pvd")


def prepare_run_dir(out_dir: Path, overwrite: bool) -> Path:
    """Create the run directory; refuse one that holds another run unless overwrite."""
    out_dir = Path(out_dir)
    if out_dir.exists() and any((out_dir / m).exists() for m in RUN_MARKERS):
        if not overwrite:
            raise RunError(f"run directory '{out_dir}' holds another run: "
                           "give --overwrite to replace it, or choose another --out")
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir


@dataclass
class Schedule:
    """Times at which outputs are due; the step size is shaped to land on them."""
    interval_s: float
    next_s: float = 0.0
    count: int = 0

    def due(self, t_s: float) -> bool:
        return t_s >= self.next_s - 1e-9 * max(1.0, self.interval_s)

    def advance(self) -> None:
        self.count += 1
        self.next_s = self.count * self.interval_s


class Progress:
    """A rich progress bar on a terminal, a plain line every few seconds elsewhere."""

    def __init__(self, end_time_s: float, enabled: bool, label: str):
        self.enabled = enabled
        self.end = end_time_s
        self.bar = None
        self.last_line = 0.0
        if enabled and sys.stderr.isatty():
            from rich.progress import BarColumn, Progress as RichProgress, TextColumn, TimeRemainingColumn
            self.bar = RichProgress(TextColumn(f"[bold]{label}"), BarColumn(),
                                    TextColumn("{task.fields[info]}"), TextColumn("finish in"),
                                    TimeRemainingColumn(), transient=False)
            self.task = self.bar.add_task(label, total=end_time_s, info="")
            self.bar.start()

    def update(self, t_s, dt_s, steps_per_s, n, ppe_it, eta_s):
        if not self.enabled:
            return
        info = (f"t {t_s:.3f}/{self.end:g} s  dt {dt_s:.2e} s  {steps_per_s:.1f} steps/s  "
                f"{n} particles  PPE {ppe_it} it")
        if self.bar is not None:
            self.bar.update(self.task, completed=t_s, info=info)
        elif time.perf_counter() - self.last_line > 10.0 or t_s >= self.end - 1e-12:
            self.last_line = time.perf_counter()
            print(f"{info}  finish in {eta_s:.0f} s", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.stop()


class Simulation:
    """A case set up and ready to advance: particles, model, neighbour list, outputs."""

    def __init__(self, case: Case, out_dir: Path | None = None, end_time_s: float | None = None):
        self.case = case
        self.model = Model.from_case(case)
        self.end_time_s = end_time_s if end_time_s is not None else case.time.end_time_s
        self.geometry: Geometry = build_geometry(case)
        self.paddle, self.inflow, notes = place_boundaries(self.geometry, case, case.fluid.gravity_m_s2,
                                                           self.end_time_s)
        self.geometry.warnings.extend(notes)
        shapes = place_bodies(self.geometry, case)
        self.particles: Particles = self.geometry.particles
        self.bodies = RigidBodies(shapes, case.body_model.rigid_update == "seed",
                                  self.model.gravity_m_s2, case.particles.spacing_m)
        self.gauges = Gauges(case.gauges, case.particles.spacing_m, self.model.re_nd_m, self.model.n0_nd)
        self.out_dir = Path(out_dir) if out_dir is not None else None
        dom, m = case.domain, case.wall_margin_m + 2 * case.particles.spacing_m
        self.nlist = NeighborList((dom.x_min_m - m, dom.y_min_m - m),
                                  (dom.x_max_m - dom.x_min_m + 2 * m, dom.y_max_m - dom.y_min_m + 2 * m),
                                  self.model.list_radius_m, self.model.neighbor_skin_m)
        self.nlist.build(self.particles.pos_m)   # the initial number density, for gauges and output
        self.particles.number_density = number_density(self.particles.pos_m, self.nlist.ptr,
                                                       self.nlist.idx, self.model.re_nd_m)
        self.solver = PressureSolver(case.solver.method, case.solver.relative_tolerance,
                                     case.solver.max_iterations)
        self.timer = PhaseTimer()
        self.time_s = 0.0
        self.steps = 0
        self.removed = {"sink": 0, "left_domain": 0}
        self.ppe_iterations: list[int] = []
        self.dts: list[float] = []
        self.pvd = PvdSeries(self.out_dir / "particles.pvd") if self.out_dir and case.output.vtu else None
        self.snapshots = Schedule(case.output.interval_s)
        self.initial_counts = self.particles.counts_by_kind()
        self.body_samples = Schedule(case.output.body_interval_s)
        self.gauge_samples = Schedule(case.output.gauge_interval_s)
        self.series: dict[str, CsvSeries] = {}
        if self.out_dir is not None:
            for name, columns, wanted in (("bodies", BODY_COLUMNS, self.bodies.count > 0),
                                          ("gauges", GAUGE_COLUMNS, self.gauges.count > 0),
                                          ("paddle", PADDLE_COLUMNS, self.paddle is not None),
                                          ("inflow", INFLOW_COLUMNS, self.inflow is not None)):
                if wanted:
                    self.series[name] = CsvSeries(self.out_dir / f"{name}.csv", columns)

    # -- time step control
    def choose_dt(self) -> float:
        t = self.case.time
        if t.fixed_dt_s is not None:
            dt = t.fixed_dt_s
        else:
            moving = moving_mask(self.particles.kind)
            vmax = float(np.sqrt((self.particles.vel_m_s[moving] ** 2).sum(axis=1).max(initial=0.0)))
            dt = t.max_dt_s if vmax == 0 else min(t.max_dt_s, t.courant * self.model.spacing_m / vmax)
        # land exactly on the next output time without a step shorter than dt/2
        target = min(self.snapshots.next_s, self.end_time_s,
                     self.body_samples.next_s if self.bodies.count else math.inf,
                     self.gauge_samples.next_s if self.samples_gauges else math.inf)
        remaining = target - self.time_s
        if remaining > 0:
            dt = remaining / math.ceil(remaining / dt - 1e-9)
        return dt

    # -- checks after each step
    def check_state(self) -> None:
        s = self.particles
        if not np.isfinite(s.pos_m).all() or not np.isfinite(s.vel_m_s).all():
            bad = s.id[~np.isfinite(s.pos_m).all(axis=1) | ~np.isfinite(s.vel_m_s).all(axis=1)]
            raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: non-finite position or "
                           f"velocity (particle ids {bad[:5].tolist()}); try a smaller "
                           "time.courant or time.max_dt_s")
        dom = self.case.domain
        p = s.pos_m
        out = moving_mask(s.kind) & ((p[:, 0] < dom.x_min_m) | (p[:, 0] > dom.x_max_m)
                                     | (p[:, 1] < dom.y_min_m) | (p[:, 1] > dom.y_max_m))
        if (out & (s.kind == BODY)).any():
            k = int(s.body[out & (s.kind == BODY)][0])
            raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: body '{self.bodies.names[k]}' "
                           "left the domain; enlarge the domain")
        if out.any():
            if dom.on_exit == "remove":
                self.removed["left_domain"] += int(out.sum())
                s.keep(~out)
            else:
                raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: {int(out.sum())} particles "
                               f"left the domain (ids {s.id[out][:5].tolist()}); enlarge the domain "
                               "or set domain.on_exit = \"remove\"")

    @property
    def samples_gauges(self) -> bool:
        return self.gauges.count > 0 or self.paddle is not None or self.inflow is not None

    def _write(self, name: str, rows: list[dict]) -> None:
        if name in self.series:
            self.series[name].append(rows)

    def sample_bodies(self) -> None:
        if self.bodies.count:
            self.bodies.sample_forces()
            self._write("bodies", body_rows(self.time_s, self.bodies))
        self.body_samples.advance()

    def sample_gauges(self) -> None:
        """gauges.csv, paddle.csv and inflow.csv rows of this time."""
        t = self.time_s
        if self.gauges.count:
            self._write("gauges", self.gauges.sample(self.particles, t))
        if self.paddle is not None:
            self._write("paddle", [{"time_s": t, "displacement_m": self.paddle.displacement_m,
                                    "velocity_m_s": self.paddle.velocity_m_s,
                                    "force_N_per_m": self.paddle.force_N_per_m(self.particles)}])
        if self.inflow is not None:
            self._write("inflow", [{"time_s": t, "discharge_m2_s": self.inflow.sample_discharge(t),
                                    "target_discharge_m2_s": self.inflow.target_discharge_m2_s,
                                    "converted_particles": self.inflow.converted}])
        self.gauge_samples.advance()

    def move_boundaries(self, dt_s: float) -> None:
        """Moving walls to their place at t + dt: the paddle, the inflow block."""
        if self.paddle is not None:
            self.paddle.move(self.particles, self.time_s + dt_s)
        if self.inflow is not None:
            self.inflow.move(self.particles, dt_s)

    def rebuild_particles(self) -> None:
        """Remove particles in sinks, add the inflow's new rows, re-sort by cell; then a
        fresh neighbour list and preconditioner (the system's size and order changed)."""
        s = self.particles
        t0 = time.perf_counter()
        keep = ~in_sinks(self.case, s) if self.case.sinks else np.ones(s.count, bool)
        self.removed["sink"] += int((~keep).sum())
        added = self.inflow.new_rows(s) if self.inflow is not None else None
        t1 = time.perf_counter()
        self.timer.seconds["boundaries"] += t1 - t0
        s.rebuild(keep, added, self.nlist.cells)
        self.nlist.build(s.pos_m)
        self.solver.invalidate()
        self.timer.seconds["search"] += time.perf_counter() - t1

    def write_snapshot(self) -> None:
        if self.pvd is not None:
            name = f"particles_{self.snapshots.count:05d}.vtu"
            write_vtu(self.out_dir / name, self.particles)
            self.pvd.add(self.time_s, name)
        self.snapshots.advance()

    def step(self) -> None:
        dt = self.choose_dt()
        t0 = time.perf_counter()
        self.move_boundaries(dt)
        self.timer.seconds["boundaries"] += time.perf_counter() - t0
        try:
            info = advance(self.particles, self.model, self.nlist, self.solver, dt, self.timer,
                           self.bodies)
        except PressureSolveError as exc:
            raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: {exc}; try a smaller "
                           "time.courant or a larger solver.max_iterations") from None
        self.time_s += dt
        self.steps += 1
        self.dts.append(dt)
        self.ppe_iterations.append(info.ppe_iterations)
        self.check_state()
        if (self.steps % self.case.output.sort_interval_steps == 0
                or (self.inflow is not None and self.inflow.rows_overdue())):
            self.rebuild_particles()

    def run(self, progress: bool = False) -> dict:
        """Advance to the end time, writing outputs on schedule; return the summary."""
        bar = Progress(self.end_time_s, progress, self.case.case.name)
        with threadpool_limits(limits=1, user_api="blas"):
            if self.out_dir is not None:
                atomic_write_json(self.out_dir / "case.json", self.case.model_dump(mode="json"))
            self.write_snapshot()
            self.sample_bodies()
            if self.samples_gauges:
                self.sample_gauges()
            t0 = time.perf_counter()
            try:
                while self.time_s < self.end_time_s - 1e-12:
                    self.step()
                    if self.snapshots.due(self.time_s) or self.time_s >= self.end_time_s - 1e-12:
                        self.write_snapshot()
                    if self.body_samples.due(self.time_s):
                        self.sample_bodies()
                    if self.samples_gauges and self.gauge_samples.due(self.time_s):
                        self.sample_gauges()
                    wall = time.perf_counter() - t0
                    rate = self.steps / wall if wall > 0 else 0.0
                    eta = wall / self.time_s * (self.end_time_s - self.time_s) if self.time_s > 0 else 0.0
                    bar.update(self.time_s, self.dts[-1], rate, self.particles.count,
                               self.ppe_iterations[-1], eta)
            finally:
                bar.close()
                for series in self.series.values():
                    series.close()
            self.wall_s = time.perf_counter() - t0
        summary = self.summary()
        if self.out_dir is not None:
            atomic_write_json(self.out_dir / "summary.json", summary)
        return summary

    def summary(self) -> dict:
        steps = max(self.steps, 1)
        wall = getattr(self, "wall_s", 0.0)
        n = self.particles.count
        return {
            "case": self.case.case.name,
            "spacing_m": self.model.spacing_m,
            "particles": {"total": n, "by_kind": self.particles.counts_by_kind(),
                          "initial_by_kind": self.initial_counts, "removed": self.removed},
            "steps": self.steps,
            "simulated_time_s": self.time_s,
            "wall_time_s": wall,
            "ms_per_step": 1e3 * wall / steps,
            "ms_per_step_by_phase": {k: 1e3 * v / steps for k, v in self.timer.seconds.items()},
            "particle_steps_per_s": n * self.steps / wall if wall > 0 else 0.0,
            "simulated_s_per_wall_s": self.time_s / wall if wall > 0 else 0.0,
            "dt_s": {"min": min(self.dts, default=0.0), "max": max(self.dts, default=0.0),
                     "mean": float(np.mean(self.dts)) if self.dts else 0.0},
            "ppe_iterations": {"mean": float(np.mean(self.ppe_iterations)) if self.ppe_iterations else 0.0,
                               "max": max(self.ppe_iterations, default=0)},
            "neighbor_list_builds": self.nlist.builds,
            "preconditioner_builds": self.solver.builds,
            "snapshots": self.snapshots.count,
            "bodies": self.bodies.count,
            "body_samples": self.body_samples.count if self.bodies.count else 0,
            "gauge_samples": self.gauge_samples.count if self.samples_gauges else 0,
            "inflow": None if self.inflow is None else {
                "converted_particles": self.inflow.converted,
                "target_discharge_m2_s": self.inflow.target_discharge_m2_s},
            "paddle": None if self.paddle is None else {
                "motion": self.paddle.motion.description,
                "stroke_m": self.paddle.motion.stroke_m},
            "kind_codes": {str(k): v for k, v in KIND_NAMES.items()},
        }
