"""The driver: a case set up, its time step, and the loop that advances it to the end.

    set up: geometry, boundaries, bodies, gauges (the components), the neighbour list,
            the pressure solver, the output observers and the checkpointer
    loop:   dt   <- the Courant step, shaped to land on the next output time
            step <- move the boundaries, advance (step.py), check (watchdog),
                    rebuild the particle set every few steps
            fire the observers that are due (snapshots, CSV samples)
            at a rebuild: re-share the cores, write a checkpoint if one is due
    end:    a last checkpoint, summary.json

Outputs are observers (observers.py), checkpoints the checkpointer (checkpoint.py), the
terminal line the progress (progress.py); the driver only calls them.
"""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from mpsfloe.bodies import RigidBodies, place_bodies
from mpsfloe.boundaries import DampingZones, Sinks, place_boundaries
from mpsfloe.checkpoint import Checkpointer
from mpsfloe.config import Case
from mpsfloe.contacts import ContactLog, obstacle_names
from mpsfloe.errors import RunError, RunInterrupted
from mpsfloe.gauges import Gauges, PressureLines, target_gauge
from mpsfloe.geometry import Geometry, build_geometry
from mpsfloe.kernels.motion import max_speed_m_s
from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import number_density
from mpsfloe.loads import Loads
from mpsfloe.model import Model
from mpsfloe.observers import Snapshots, sample_observers
from mpsfloe.output.files import atomic_write_json, prepare_run_dir
from mpsfloe.output.vtk import write_vtu
from mpsfloe.pressure import PressureSolveError, PressureSolver
from mpsfloe.progress import Progress, eta_s
from mpsfloe.scheme import Scheme
from mpsfloe.state import KIND_NAMES, MOVES, Particles, roles
from mpsfloe.step import PhaseTimer, advance
from mpsfloe.threads import ThreadShare
from mpsfloe.watchdog import Watchdog, expected_speed_m_s

__all__ = ["RunError", "RunInterrupted", "Simulation", "prepare_run_dir"]


def _join(parts: list[Particles]) -> Particles:
    """Particle blocks with fresh ids from their sources, one after the other."""
    merged = parts[0]
    for p in parts[1:]:
        ids = np.concatenate([merged.id, p.id])
        merged = merged.concatenated(p)
        merged.id = ids
    return merged


def _say(line: str | None) -> None:
    if line:
        print(f"mpsfloe: {line}", file=sys.stderr, flush=True)


class Simulation:
    """A case set up and ready to advance: particles, model, neighbour list, outputs."""

    name = "run"   # its own part of a checkpoint: the clock and the counters

    def __init__(self, case: Case, out_dir: Path | None = None, end_time_s: float | None = None):
        if case.wavemaker is not None and case.wavemaker.target_x_m is not None and case.wavemaker.paddle_height_m is None:
            raise ValueError("wavemaker.target_x_m: the paddle height for the target is not found yet "
                             "(wave_target.find_paddle_height; 'mpsfloe run' does it)")
        self.case = case
        self.model = Model.from_case(case)
        self.scheme = Scheme.from_case(case, self.model)
        self.end_time_s = end_time_s if end_time_s is not None else case.time.end_time_s
        self.out_dir = Path(out_dir) if out_dir is not None else None
        # the particles, the boundaries and the instruments
        self.geometry: Geometry = build_geometry(case)
        self.paddle, self.inflow, notes = place_boundaries(self.geometry, case, case.fluid.gravity_m_s2,
                                                           self.model.n0_nd)
        self.geometry.warnings.extend(notes)
        shapes = place_bodies(self.geometry, case)
        self.particles: Particles = self.geometry.particles
        self.bodies = RigidBodies(shapes, case.body_model.rigid_update == "seed",
                                  self.model.gravity_m_s2, case.particles.spacing_m, self.model.half_drift)
        self.gauges = Gauges([*case.gauges, *target_gauge(case)], case.particles.spacing_m,
                             self.model.re_nd_m, self.model.n0_nd)
        self.sinks = Sinks(case) if case.sinks else None
        damping = DampingZones(case.damping_zones) if case.damping_zones else None
        # every boundary and instrument, in the order their hooks run
        self.components = [c for c in (self.paddle, self.inflow, self.sinks, damping) if c is not None]
        if self.gauges.count:
            self.components.append(self.gauges)
        self.contacts = None
        if self.bodies.count:
            self.components.append(self.bodies)
            if self.model.body_contact:
                self.contacts = ContactLog(self.bodies, obstacle_names(case, self.paddle, self.inflow))
                self.components.append(self.contacts)
        if case.pressure_lines:
            self.components.append(PressureLines(case.pressure_lines, case.particles.spacing_m, self.model.re_nd_m))
        self.loads = Loads(case, self.geometry, self.model.gravity_m_s2) if case.solids else None
        if self.loads is not None:
            self.components.append(self.loads)
        self.wall_acc_m_s2 = np.zeros((3, 2))   # per mover code (state.MOVER_*)
        # the numerics
        dom, m = case.domain, case.wall_margin_m + 2 * case.particles.spacing_m
        self.nlist = NeighborList((dom.x_min_m - m, dom.y_min_m - m),
                                  (dom.x_max_m - dom.x_min_m + 2 * m, dom.y_max_m - dom.y_min_m + 2 * m),
                                  self.model.list_radius_m, self.model.neighbor_skin_m,
                                  near_radius_m=self.model.re_nd_m)
        self.nlist.build(self.particles.pos_m)   # the initial number density, for gauges and output
        self.particles.number_density = number_density(self.particles.pos_m, self.nlist.near.ptr,
                                                       self.nlist.near.idx, self.model.re_nd_m)
        self.solver = PressureSolver(case.solver.method, case.solver.relative_tolerance,
                                     case.solver.max_iterations, initial_guess=case.solver.initial_guess,
                                     amg_strength=case.solver.amg_strength,
                                     smoother_radius_m=case.solver.smoother_radius_d * case.particles.spacing_m)
        self.watchdog = Watchdog(case, self.geometry, self.bodies.names,
                                 expected_speed_m_s(case, self.paddle, self.inflow,
                                                    float(np.hypot(*self.particles.vel_m_s.T).max())))
        # the clock and the counters (the driver's own state)
        self.timer = PhaseTimer()
        self.time_s = 0.0
        self.steps = 0
        self.left_domain = 0
        self.ppe_iterations: list[int] = []
        self.dts: list[float] = []
        self.initial_counts = self.particles.counts_by_kind()
        self.wall_before_s = 0.0       # wall time of the run's earlier invocations (resume)
        self.invocation_start_s = 0.0     # the simulated time this invocation started from (the ETA's base)
        self.rebuilt = False           # the last step ended with a rebuild (a checkpoint point)
        # outputs and checkpoints
        out = case.output
        self.snapshots = Snapshots(out.interval_s, self.out_dir, out.vtu)
        self.samples = {o.name.split(".", 1)[1]: o for o in sample_observers(
            self.components, {"bodies": out.body_interval_s, "gauges": out.gauge_interval_s,
                              "loads": out.body_interval_s}, self.out_dir)}
        self.observers = [self.snapshots, *self.samples.values()]
        ck = case.checkpoint
        self.checkpointer = Checkpointer(self.out_dir, ck.interval_wall_s, ck.interval_s, ck.keep)
        self.resumed_from: Path | None = None
        self.stop_signal: int | None = None
        self.threads: ThreadShare | None = None   # the run's share of the cores (cli); None: numba's default
        self._t0: float | None = None             # perf_counter at the start of this invocation

    # -- the time step
    def choose_dt(self) -> float:
        """The Courant step (or time.fixed_dt_s), shortened to land exactly on the next
        output time or the end without a step shorter than dt/2."""
        t = self.case.time
        if t.fixed_dt_s is not None:
            dt = t.fixed_dt_s
        else:
            vmax = max_speed_m_s(self.particles.vel_m_s, roles(self.particles.kind), MOVES)
            dt = t.max_dt_s if vmax == 0 else min(t.max_dt_s, t.courant * self.model.spacing_m / vmax)
        target = min([self.end_time_s] + [o.next_due_s for o in self.observers if o.shapes_steps])
        remaining = target - self.time_s
        if remaining > 0:
            dt = remaining / math.ceil(remaining / dt - 1e-9)
        return dt

    def move_boundaries(self, dt_s: float) -> None:
        """Every component to its place at t + dt (the paddle, the inflow block), and the
        moving walls' accelerations for the pressure extrapolation."""
        for c in self.components:
            c.before_step(self.particles, self.time_s, dt_s)
            c.wall_acceleration(self.wall_acc_m_s2)

    def check_state(self) -> None:
        """The watchdog's checks; particles that left the domain are counted (or stop the run),
        a body that left it is taken out of the run (RigidBodies.leave)."""
        fluid_out, bodies_out = self.watchdog.check(self.particles, self.steps, self.time_s)
        self.left_domain += fluid_out
        for k, centroid in bodies_out:
            self.bodies.leave(k, self.time_s, centroid)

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

    def step(self) -> None:
        """One time step: boundaries moved, the MPS step (step.advance), the checks, and a
        rebuild when one is due (every output.sort_interval_steps, or asked by a component)."""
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
        for c in self.components:
            c.after_step(self.particles, self.time_s, dt)
        self.ppe_iterations.append(info.ppe_iterations)
        self.check_state()
        self.rebuilt = (self.steps % self.case.output.sort_interval_steps == 0
                        or any(c.rebuild_due() for c in self.components))
        if self.rebuilt:
            self.rebuild_particles()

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
        self._t0 = self.checkpointer.last_wall = time.perf_counter()
        try:
            with threadpool_limits(limits=1, user_api="blas"):
                if self.resumed_from is None:
                    self.start_outputs()
                while not self.at_end():
                    self.step()
                    if observe is not None:
                        observe(self)
                    for o in self.observers:
                        if o.due(self.time_s) or (o.at_end and self.at_end()):
                            o.fire(self)
                    if self.rebuilt:
                        self.at_rebuild()
                    bar.update(self.time_s, self.dts[-1], self.steps / self.wall_s(), self.particles.count,
                               self.ppe_iterations[-1],
                               eta_s(self.invocation_wall_s(), self.invocation_start_s, self.time_s, self.end_time_s))
                if self.out_dir is not None and self.checkpointer.last[1] < self.time_s:
                    self.end_checkpoint()
                summary = self.summary()
                if self.out_dir is not None:
                    atomic_write_json(self.out_dir / "summary.json", summary)
        except RunError as exc:
            raise RunError(f"{exc}{self._failure_state()}; {self.checkpointer.where_to_resume()}") from None
        except OSError as exc:
            raise RunError(f"step {self.steps}, t = {self.time_s:.4f} s: cannot write the outputs in "
                           f"'{self.out_dir}': {exc.strerror or exc}; no file was left half-written; "
                           f"{self.checkpointer.where_to_resume()} once there is room") from None
        finally:
            bar.close()
            for o in self.observers:
                o.close()
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
        return summary

    def at_end(self) -> bool:
        return self.time_s >= self.end_time_s - 1e-12

    def at_rebuild(self) -> None:
        """At a rebuild (a complete state): re-share the cores, and write a checkpoint if
        one is due or a signal asked to stop (then stop)."""
        if self.threads is not None:
            _say(self.threads.maybe_adjust())
        if self.checkpointer.due(self.time_s, self.stop_signal is not None):
            path = self.write_checkpoint()
            if self.stop_signal is not None:
                raise RunInterrupted(self.stop_signal, (
                    f"stopped by {signal.Signals(self.stop_signal).name} at step {self.steps}, "
                    f"t = {self.time_s:.4f} s; checkpoint {path}; resume with "
                    f"'mpsfloe run --resume {self.out_dir}'"))

    def start_outputs(self) -> None:
        """case.json, the first snapshot and samples, and a checkpoint at t = 0."""
        if self.out_dir is not None:
            atomic_write_json(self.out_dir / "case.json", self.case.model_dump(mode="json"))
        for o in self.observers:
            o.start(self)
        if self.out_dir is not None:
            self.write_checkpoint()

    def end_checkpoint(self) -> Path:
        """A checkpoint at the end time, so that `--resume --end-time LATER` goes on from
        here. A checkpoint needs a complete state (a rebuild); if the last step did not
        end with one it is done now, so a run carried further from here matches a straight
        longer run in its physics, not byte for byte."""
        if not self.rebuilt:
            self.rebuild_particles()
            self.rebuilt = True
        return self.write_checkpoint()

    # -- checkpoints: every part's state() and restore()
    def parts(self) -> list:
        """Everything with a state to save: the particles, the driver, the observers, the
        checkpointer and the components."""
        return [self.particles, self, *self.observers, self.checkpointer, *self.components]

    def state(self) -> tuple[dict, dict]:
        """The driver's own part: the clock, the step history and the counters."""
        arrays = {"run.dts": np.asarray(self.dts, dtype=np.float64),
                  "run.ppe_iterations": np.asarray(self.ppe_iterations, dtype=np.int64)}
        return arrays, {"time_s": self.time_s, "steps": self.steps, "left_domain": self.left_domain,
                        "initial_counts": self.initial_counts, "wall_s": self.wall_s(),
                        # the run's totals over all its invocations, for summary.json after a resume
                        "phase_seconds": dict(self.timer.seconds),
                        "neighbor_list_builds": self.nlist.builds,
                        "preconditioner_builds": self.solver.builds}

    def restore(self, arrays: dict, record: dict) -> None:
        self.time_s, self.steps = record["time_s"], record["steps"]
        self.dts = arrays["run.dts"].tolist()
        self.ppe_iterations = arrays["run.ppe_iterations"].tolist()
        self.left_domain = record["left_domain"]
        self.initial_counts = record["initial_counts"]
        self.wall_before_s = record["wall_s"]
        self.invocation_start_s = self.time_s
        self.timer.seconds.update(record["phase_seconds"])
        self.nlist.builds = record["neighbor_list_builds"]
        self.solver.builds = record["preconditioner_builds"]

    def write_checkpoint(self) -> Path:
        return self.checkpointer.write(self.parts(), {"case": self.case.case.name, "time_s": self.time_s,
                                                      "steps": self.steps, "end_time_s": self.end_time_s})

    def resume(self) -> Path:
        """Load the newest good checkpoint of out_dir into this (freshly built) simulation."""
        path, _ = self.checkpointer.load(self.parts())
        # the state right after a rebuild: a fresh neighbour list and preconditioner
        self.nlist.build(self.particles.pos_m)
        self.solver.invalidate()
        self.resumed_from = path
        return path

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

    # -- wall time, failures and the summary
    def invocation_wall_s(self) -> float:
        """Wall time of this invocation of the run (since run() started)."""
        return time.perf_counter() - self._t0 if self._t0 is not None else 0.0

    def wall_s(self) -> float:
        """Wall time of the whole run, all its invocations."""
        return self.wall_before_s + self.invocation_wall_s()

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
        """summary.json: counts, times, speeds, iterations, outputs and boundaries of the run."""
        steps = max(self.steps, 1)
        wall = self.wall_s()
        n = self.particles.count
        last = self.checkpointer.last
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
            "last_checkpoint": str(last[0]) if last else None,
            "neighbor_list_builds": self.nlist.builds,
            "preconditioner_builds": self.solver.builds,
            "snapshots": self.snapshots.count,
            "bodies": self.bodies.count,
            "bodies_left": self.bodies.departures(),
            "body_samples": self.samples["bodies"].count if "bodies" in self.samples else 0,
            "gauge_samples": self.samples["gauges"].count if "gauges" in self.samples else 0,
            "inflow": self.inflow.summary() if self.inflow is not None else None,
            "paddle": self.paddle.summary() if self.paddle is not None else None,
            "loads": self.loads.summary() if self.loads is not None else None,
            "contacts": self.contacts.summary() if self.contacts is not None else None,
            "threads": ({"final": self.threads.threads, "fixed": self.threads.fixed, "changes": self.threads.changes}
                        if self.threads is not None else None),
            "kind_codes": {str(k): v for k, v in KIND_NAMES.items()},
        }
