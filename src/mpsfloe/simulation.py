"""The run: setup, time-step control, output schedule, checkpoints, progress and summary."""
from __future__ import annotations

import math
import shutil
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from mpsfloe.bodies import RigidBodies, place_bodies
from mpsfloe.boundaries import Sinks, place_boundaries
from mpsfloe.checkpoint import newest_checkpoint, write_checkpoint
from mpsfloe.config import Case
from mpsfloe.errors import RunError, RunInterrupted
from mpsfloe.gauges import Gauges
from mpsfloe.geometry import Geometry, build_geometry
from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import number_density
from mpsfloe.model import Model
from mpsfloe.output.files import atomic_write_json
from mpsfloe.output.series import CsvSeries
from mpsfloe.output.vtk import PvdSeries, write_vtu
from mpsfloe.pressure import PressureSolveError, PressureSolver
from mpsfloe.scheme import Scheme
from mpsfloe.state import ARRAY_FIELDS, KIND_NAMES, Particles
from mpsfloe.step import PhaseTimer, advance, moving_mask
from mpsfloe.threads import ThreadShare
from mpsfloe.watchdog import Watchdog, expected_speed_m_s

__all__ = ["RunError", "RunInterrupted", "Simulation", "prepare_run_dir"]

RUN_MARKERS = ("summary.json", "case.json", "particles.pvd")
CHECKPOINT_VERSION = 3


def _join(parts: list[Particles]) -> Particles:
    """Particle blocks with fresh ids from their sources, one after the other."""
    merged = parts[0]
    for p in parts[1:]:
        ids = np.concatenate([merged.id, p.id])
        merged = merged.concatenated(p)
        merged.id = ids
    return merged


def prepare_run_dir(out_dir: Path, overwrite: bool) -> Path:
    """Create the run directory; refuse one that holds another run unless overwrite
    (then it is emptied: a run directory only ever holds one run)."""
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

    def skip_past(self, t_s: float) -> None:
        """Advance until the next time lies after t_s."""
        while self.due(t_s):
            self.advance()


def _say(line: str | None) -> None:
    if line:
        print(f"mpsfloe: {line}", file=sys.stderr, flush=True)


def eta_s(session_wall_s: float, session_start_s: float, time_s: float, end_time_s: float) -> float:
    """The wall time to the end, at this session's pace: its wall time over the simulated
    time it has advanced (from where it started or resumed), times what is left."""
    done = time_s - session_start_s
    return session_wall_s / done * (end_time_s - time_s) if done > 0 else 0.0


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
        self.scheme = Scheme.from_case(case, self.model)
        self.end_time_s = end_time_s if end_time_s is not None else case.time.end_time_s
        self.geometry: Geometry = build_geometry(case)
        self.paddle, self.inflow, notes = place_boundaries(self.geometry, case, case.fluid.gravity_m_s2)
        self.geometry.warnings.extend(notes)
        shapes = place_bodies(self.geometry, case)
        self.particles: Particles = self.geometry.particles
        self.bodies = RigidBodies(shapes, case.body_model.rigid_update == "seed",
                                  self.model.gravity_m_s2, case.particles.spacing_m)
        self.gauges = Gauges(case.gauges, case.particles.spacing_m, self.model.re_nd_m, self.model.n0_nd)
        self.sinks = Sinks(case) if case.sinks else None
        # every boundary and instrument, in the order their hooks run
        self.components = [c for c in (self.paddle, self.inflow, self.sinks) if c is not None]
        if self.gauges.count:
            self.components.append(self.gauges)
        if self.bodies.count:
            self.components.append(self.bodies)
        self.wall_acc_m_s2 = np.zeros((3, 2))   # per mover code (state.MOVER_*)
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
        self.left_domain = 0
        self.ppe_iterations: list[int] = []
        self.dts: list[float] = []
        self.pvd = PvdSeries(self.out_dir / "particles.pvd") if self.out_dir and case.output.vtu else None
        self.snapshots = Schedule(case.output.interval_s)
        self.initial_counts = self.particles.counts_by_kind()
        self.samples = {"bodies": Schedule(case.output.body_interval_s),
                        "gauges": Schedule(case.output.gauge_interval_s)}
        self.checkpoints = Schedule(case.checkpoint.interval_s or math.inf, next_s=math.inf)
        if case.checkpoint.interval_s is not None:
            self.checkpoints.advance()
        self.watchdog = Watchdog(case, self.geometry, self.bodies.names,
                                 expected_speed_m_s(case, self.paddle, self.inflow,
                                                    float(np.hypot(*self.particles.vel_m_s.T).max())))
        self.series: dict[str, CsvSeries] = {}
        self.resumed_from: Path | None = None
        self.last_checkpoint: tuple[Path, float] | None = None
        self.wall_before_s = 0.0       # wall time of the run's earlier sessions (resume)
        self.rebuilt = False           # the last step ended with a rebuild (a checkpoint point)
        self.stop_signal: int | None = None
        self.threads: ThreadShare | None = None   # the run's share of the cores (cli); None: numba's default
        self.session_start_s = 0.0     # the simulated time this session started from (the ETA's base)

    def open_series(self, offsets: dict[str, int] | None = None) -> None:
        """Create the components' CSV series (or reopen them at a checkpoint's offsets)."""
        if self.out_dir is None:
            return
        for c in self.components:
            if c.series is not None:
                name, columns, _ = c.series
                self.series[name] = CsvSeries(self.out_dir / f"{name}.csv", columns,
                                              None if offsets is None else offsets[name])

    def active_schedules(self) -> set[str]:
        """The sample schedules some component's series uses."""
        return {c.series[2] for c in self.components if c.series is not None}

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
        target = min([self.snapshots.next_s, self.end_time_s]
                     + [self.samples[k].next_s for k in self.active_schedules()])
        remaining = target - self.time_s
        if remaining > 0:
            dt = remaining / math.ceil(remaining / dt - 1e-9)
        return dt

    # -- checks after each step
    def check_state(self) -> None:
        self.left_domain += self.watchdog.check(self.particles, self.steps, self.time_s)

    def sample(self, schedule: str) -> None:
        """The rows of every component sampled on `schedule` at this time."""
        for c in self.components:
            if c.series is not None and c.series[2] == schedule:
                rows = c.sample(self.particles, self.time_s)
                if c.series[0] in self.series:
                    self.series[c.series[0]].append(rows)
        self.samples[schedule].advance()

    def move_boundaries(self, dt_s: float) -> None:
        """Every component to its place at t + dt (the paddle, the inflow block), and the
        moving walls' accelerations for the pressure extrapolation."""
        for c in self.components:
            c.before_step(self.particles, self.time_s, dt_s)
            c.wall_acceleration(self.wall_acc_m_s2)

    def rebuild_particles(self) -> None:
        """The components' removals and additions (sinks, new inflow rows), the re-sort by
        cell; then a fresh neighbour list and preconditioner (the system's size and order
        changed)."""
        s = self.particles
        t0 = time.perf_counter()
        keep = np.ones(s.count, bool)
        added = []
        for c in self.components:
            k, a = c.at_rebuild(s)
            if k is not None:
                keep &= k
            if a is not None:
                added.append(a)
        t1 = time.perf_counter()
        self.timer.seconds["boundaries"] += t1 - t0
        merged = added[0] if len(added) == 1 else (None if not added else _join(added))
        s.rebuild(keep, merged, self.nlist.cells)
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
            info = advance(self.particles, self.scheme, self.model, self.nlist, self.solver, dt,
                           self.timer, self.bodies, self.wall_acc_m_s2)
        except PressureSolveError as exc:
            self.check_state()   # a non-finite state is the cause to report, if there is one
            raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: {exc}; try a smaller "
                           "time.courant or a larger solver.max_iterations") from None
        self.time_s += dt
        self.steps += 1
        self.dts.append(dt)
        self.ppe_iterations.append(info.ppe_iterations)
        self.check_state()
        self.rebuilt = (self.steps % self.case.output.sort_interval_steps == 0
                        or any(c.rebuild_due() for c in self.components))
        if self.rebuilt:
            self.rebuild_particles()

    # -- checkpoints
    def checkpoint_state(self) -> tuple[dict, dict]:
        """(arrays, record): everything the run needs to go on exactly as it would have."""
        s = self.particles
        arrays = {f"particles.{k}": getattr(s, k) for k in ARRAY_FIELDS}
        arrays["run.dts"] = np.asarray(self.dts, dtype=np.float64)
        arrays["run.ppe_iterations"] = np.asarray(self.ppe_iterations, dtype=np.int64)
        record = {"version": CHECKPOINT_VERSION, "case": self.case.case.name, "time_s": self.time_s,
                  "steps": self.steps, "end_time_s": self.end_time_s, "next_id": s.next_id,
                  "left_domain": self.left_domain, "initial_counts": self.initial_counts,
                  "schedules": {k: [v.next_s, v.count] for k, v in self.schedules().items()},
                  "wall_s": self.wall_before_s + self._session_wall_s(),
                  # the run's totals over all its sessions, for summary.json after a resume
                  "phase_seconds": dict(self.timer.seconds),
                  "neighbor_list_builds": self.nlist.builds, "preconditioner_builds": self.solver.builds,
                  "pvd": self.pvd.entries if self.pvd is not None else [],
                  "series": {k: v.offset for k, v in self.series.items()},
                  "components": {}}
        for c in self.components:
            a, r = c.state()
            arrays |= a
            record["components"][c.name] = r
        return arrays, record

    def schedules(self) -> dict[str, Schedule]:
        return {"snapshots": self.snapshots, "body_samples": self.samples["bodies"],
                "gauge_samples": self.samples["gauges"], "checkpoints": self.checkpoints}

    def write_checkpoint(self) -> Path:
        arrays, record = self.checkpoint_state()
        path = write_checkpoint(self.out_dir, self.steps, arrays, record, self.case.checkpoint.keep)
        self.last_checkpoint = (path, self.time_s)
        self._last_checkpoint_wall = time.perf_counter()
        return path

    def resume(self) -> Path:
        """Load the newest good checkpoint of out_dir into this (freshly built) simulation."""
        path, arrays, record = newest_checkpoint(self.out_dir)
        if record.get("version") != CHECKPOINT_VERSION:
            raise RunError(f"the checkpoint {path} was written by an older mpsfloe (format "
                           f"{record.get('version')}, this one reads {CHECKPOINT_VERSION}); "
                           "rerun the case with --overwrite")
        fields = {k: arrays[f"particles.{k}"] for k in ARRAY_FIELDS}
        self.particles = Particles(**fields, next_id=record["next_id"])
        self.time_s, self.steps = record["time_s"], record["steps"]
        self.dts = arrays["run.dts"].tolist()
        self.ppe_iterations = arrays["run.ppe_iterations"].tolist()
        self.left_domain = record["left_domain"]
        self.initial_counts = record["initial_counts"]
        for k, (next_s, count) in record["schedules"].items():
            self.schedules()[k].next_s, self.schedules()[k].count = next_s, count
        self.wall_before_s = record["wall_s"]
        self.session_start_s = self.time_s
        self.timer.seconds.update(record["phase_seconds"])
        self.nlist.builds = record["neighbor_list_builds"]
        self.solver.builds = record["preconditioner_builds"]
        for c in self.components:
            c.restore(arrays, record["components"][c.name])
        if self.pvd is not None:
            self.pvd = PvdSeries(self.pvd.path, record["pvd"])
        self.open_series(record["series"])
        # the state right after a rebuild: a fresh neighbour list and preconditioner
        self.nlist.build(self.particles.pos_m)
        self.solver.invalidate()
        self.resumed_from = path
        self.last_checkpoint = (path, self.time_s)
        return path

    def _checkpoint_due(self) -> bool:
        if self.stop_signal is not None:
            return True
        if time.perf_counter() - self._last_checkpoint_wall >= self.case.checkpoint.interval_wall_s:
            return True
        return self.checkpoints.due(self.time_s)

    def _session_wall_s(self) -> float:
        return time.perf_counter() - self._t0 if hasattr(self, "_t0") else 0.0

    def _on_signal(self, signum, frame) -> None:
        """SIGINT or SIGTERM: stop at the next checkpoint point. A second Ctrl-C stops at
        once; a repeated SIGTERM (a batch system, a dying ensemble worker) changes nothing."""
        if self.stop_signal is not None:
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            return
        self.stop_signal = signum
        print(f"mpsfloe: {signal.Signals(signum).name} received: stopping at the next checkpoint "
              "point (a few steps); Ctrl-C again stops at once", file=sys.stderr, flush=True)

    def _where_to_resume(self) -> str:
        if self.last_checkpoint is None:
            return "no checkpoint was written"
        path, t = self.last_checkpoint
        return (f"the last good checkpoint (t = {t:.4f} s) is {path}; resume with "
                f"'mpsfloe run --resume {self.out_dir}'")

    # -- the run
    def run(self, progress: bool = False, observe=None) -> dict:
        """Advance to the end time, writing outputs and checkpoints on schedule; return the summary.
        observe(self), if given, is called after every step (the validations measure so).

        Raises RunError (the watchdog, a failed solve, outputs that cannot be written) and
        RunInterrupted (SIGINT or SIGTERM: a checkpoint is written first)."""
        handlers = {}
        if self.out_dir is not None and threading.current_thread() is threading.main_thread():
            handlers = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        if self.threads is not None:
            _say(self.threads.start())
        bar = Progress(self.end_time_s, progress, self.case.case.name)
        self._t0 = self._last_checkpoint_wall = time.perf_counter()
        try:
            with threadpool_limits(limits=1, user_api="blas"):
                if self.resumed_from is None:
                    self.start_outputs()
                while self.time_s < self.end_time_s - 1e-12:
                    self.step()
                    if observe is not None:
                        observe(self)
                    if self.snapshots.due(self.time_s) or self.time_s >= self.end_time_s - 1e-12:
                        self.write_snapshot()
                    for schedule in sorted(self.active_schedules()):
                        if self.samples[schedule].due(self.time_s):
                            self.sample(schedule)
                    if self.rebuilt and self.threads is not None:
                        _say(self.threads.maybe_adjust())
                    if self.out_dir is not None and self.rebuilt and self._checkpoint_due():
                        self.checkpoints.skip_past(self.time_s)
                        path = self.write_checkpoint()
                        if self.stop_signal is not None:
                            raise RunInterrupted(self.stop_signal, (
                                f"stopped by {signal.Signals(self.stop_signal).name} at step {self.steps}, "
                                f"t = {self.time_s:.4f} s; checkpoint {path}; resume with "
                                f"'mpsfloe run --resume {self.out_dir}'"))
                    wall = self._session_wall_s()
                    rate = self.steps / (self.wall_before_s + wall) if wall > 0 else 0.0
                    bar.update(self.time_s, self.dts[-1], rate, self.particles.count, self.ppe_iterations[-1],
                               eta_s(wall, self.session_start_s, self.time_s, self.end_time_s))
                if self.out_dir is not None and self.last_checkpoint[1] < self.time_s:
                    self.end_checkpoint()
                self.wall_s = self.wall_before_s + self._session_wall_s()
                summary = self.summary()
                if self.out_dir is not None:
                    atomic_write_json(self.out_dir / "summary.json", summary)
        except RunError as exc:
            raise RunError(f"{exc}{self._failure_state()}; {self._where_to_resume()}") from None
        except OSError as exc:
            raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: cannot write the outputs in "
                           f"'{self.out_dir}': {exc.strerror or exc}; no file was left half-written; "
                           f"{self._where_to_resume()} once there is room") from None
        finally:
            bar.close()
            for series in self.series.values():
                series.close()
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
        return summary

    def end_checkpoint(self) -> Path:
        """A checkpoint at the end time, so that `--resume --end-time LATER` goes on from
        here. A checkpoint needs a complete state (a rebuild); if the last step did not
        end with one it is done now, so a run carried further from here matches a straight
        longer run in its physics, not byte for byte."""
        if not self.rebuilt:
            self.rebuild_particles()
            self.rebuilt = True
        return self.write_checkpoint()

    def start_outputs(self) -> None:
        """case.json, the first snapshot and samples, and a checkpoint at t = 0."""
        self.open_series()
        if self.out_dir is not None:
            atomic_write_json(self.out_dir / "case.json", self.case.model_dump(mode="json"))
        self.write_snapshot()
        for schedule in sorted(self.active_schedules()):
            self.sample(schedule)
        if self.out_dir is not None:
            self.write_checkpoint()

    def _failure_state(self) -> str:
        """Write the state at a failure as a VTU; returns a note for the message."""
        if self.out_dir is None:
            return ""
        path = self.out_dir / f"failure_step_{self.steps:08d}.vtu"
        try:
            write_vtu(path, self.particles)
        except OSError:
            return ""
        return f"; the state at the failure is in {path}"

    def summary(self) -> dict:
        steps = max(self.steps, 1)
        wall = getattr(self, "wall_s", 0.0)
        n = self.particles.count
        return {
            "case": self.case.case.name,
            "spacing_m": self.model.spacing_m,
            "particles": {"total": n, "by_kind": self.particles.counts_by_kind(),
                          "initial_by_kind": self.initial_counts,
                          "removed": {"sink": self.sinks.removed if self.sinks else 0,
                                      "left_domain": self.left_domain}},
            "scheme": self.scheme.describe(),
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
            "resumed_from": str(self.resumed_from) if self.resumed_from else None,
            "last_checkpoint": str(self.last_checkpoint[0]) if self.last_checkpoint else None,
            "neighbor_list_builds": self.nlist.builds,
            "preconditioner_builds": self.solver.builds,
            "snapshots": self.snapshots.count,
            "bodies": self.bodies.count,
            "body_samples": self.samples["bodies"].count if "bodies" in self.active_schedules() else 0,
            "gauge_samples": self.samples["gauges"].count if "gauges" in self.active_schedules() else 0,
            "inflow": self.inflow.summary() if self.inflow is not None else None,
            "paddle": self.paddle.summary() if self.paddle is not None else None,
            "threads": ({"final": self.threads.threads, "fixed": self.threads.fixed, "changes": self.threads.changes}
                        if self.threads is not None else None),
            "kind_codes": {str(k): v for k, v in KIND_NAMES.items()},
        }
