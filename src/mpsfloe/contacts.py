"""Contact events: when a body touched another body or a solid, for how long, and how hard.

The body contact (bodies.RigidBodies.resolve_contacts) gives, every step, the impulse J of
every pair in touch: the normal and friction impulses of its points summed (N s per metre
of width, on the body; on the lower-numbered body of a pair of bodies). A pair's contact
event runs from the first step it touches to the last, pauses shorter than EVENT_GAP_S
included (a body resting on a face touches it in most steps, not all). contacts.csv has one
row per event, written when it ends (those still in touch when the run ends, at the end):

    start_s, end_s        the first and last step in touch
    body, obstacle        the body's name; the other body's, or the solid's
    impulse_x/y_N_s_per_m the sum of J over the event (the momentum it gave the body)
    normal_impulse_...    the sum of the normal impulses alone (their magnitudes)
    peak_force_N_per_m    the largest |J| / dt of one step, and its time peak_time_s
    steps                 the steps in touch

A resting contact is one long event whose impulse is the weight it carries times its
duration; an impact is a short one whose impulse is the body's change of momentum.
"""
from __future__ import annotations

import math

import numpy as np

from mpsfloe.components import Component

CONTACT_COLUMNS = ("start_s", "end_s", "body", "obstacle", "impulse_x_N_s_per_m", "impulse_y_N_s_per_m",
                   "normal_impulse_N_s_per_m", "peak_force_N_per_m", "peak_time_s", "steps")
EVENT_GAP_S = 0.02   # a pause in touch shorter than this is part of one event


def obstacle_names(case, paddle, inflow) -> dict[int, str]:
    """The name of every solid index a wall particle can carry (state.Particles.solid): the
    case's solids (their name, or solid<k>), the paddle and the inflow block."""
    names = {k: s.name or f"solid{k}" for k, s in enumerate(case.solids)}
    for component, name in ((paddle, "paddle"), (inflow, "inflow")):
        if component is not None and getattr(component, "solid_index", -1) >= 0:
            names[component.solid_index] = name
    return names


class ContactLog(Component):
    """The contact events of a run (module docstring): contacts.csv, sampled on the loads'
    schedule, and the largest contact force in summary.json."""

    name = "contacts"
    series = ("contacts", CONTACT_COLUMNS, "loads")

    def __init__(self, bodies, solid_names: dict[int, str]):
        self.bodies = bodies
        self.solid_names = solid_names
        self.open: dict[tuple[int, int], dict] = {}   # the events in progress, by (body, obstacle)
        self.ended: list[dict] = []                   # events ended since the last sample
        self.count = 0
        self.peak: dict | None = None                 # the event with the largest peak force so far

    def obstacle_name(self, key: int) -> str:
        return self.bodies.names[key] if key >= 0 else self.solid_names.get(-1 - key, f"solid{-1 - key}")

    def after_step(self, s, t_s: float, dt_s: float) -> None:
        """End the events whose pair has been apart for EVENT_GAP_S, then add the step's
        contacts (RigidBodies.step_contacts, taken) to their events."""
        for key in [k for k, e in self.open.items() if t_s - e["end_s"] >= EVENT_GAP_S - 1e-9]:
            self._end(self.open.pop(key))
        step, self.bodies.step_contacts = self.bodies.step_contacts, {}
        for (a, b), (jx, jy, jn) in step.items():
            event = self.open.get((a, b))
            if event is None:
                event = self.open[(a, b)] = {"start_s": t_s, "body": self.bodies.names[a],
                                             "obstacle": self.obstacle_name(b), "impulse_x_N_s_per_m": 0.0,
                                             "impulse_y_N_s_per_m": 0.0, "normal_impulse_N_s_per_m": 0.0,
                                             "peak_force_N_per_m": 0.0, "peak_time_s": t_s, "steps": 0}
            event["end_s"] = t_s
            event["impulse_x_N_s_per_m"] += float(jx)
            event["impulse_y_N_s_per_m"] += float(jy)
            event["normal_impulse_N_s_per_m"] += float(jn)
            event["steps"] += 1
            force = math.hypot(jx, jy) / dt_s
            if force > event["peak_force_N_per_m"]:
                event["peak_force_N_per_m"], event["peak_time_s"] = force, t_s

    def _end(self, event: dict) -> None:
        self.ended.append(event)
        self.count += 1
        if self.peak is None or event["peak_force_N_per_m"] > self.peak["peak_force_N_per_m"]:
            self.peak = dict(event)

    def sample(self, s, t_s: float) -> list[dict]:
        """The events ended since the last sample, as contacts.csv rows."""
        rows, self.ended = self.ended, []
        return [{c: e[c] for c in CONTACT_COLUMNS} for e in rows]

    def final_rows(self, s, t_s: float) -> list[dict]:
        """At the run's end: the events still in progress end there."""
        for key in list(self.open):
            self._end(self.open.pop(key))
        return self.sample(s, t_s)

    def state(self) -> tuple[dict, dict]:
        return {}, {"open": [[a, b, e] for (a, b), e in self.open.items()], "ended": self.ended,
                    "count": self.count, "peak": self.peak}

    def restore(self, arrays: dict, record: dict) -> None:
        if not record:   # a checkpoint written before contacts were logged
            return
        self.open = {(a, b): e for a, b, e in record["open"]}
        self.ended, self.count, self.peak = record["ended"], record["count"], record["peak"]

    def summary(self) -> dict:
        """The number of events and the one with the largest force."""
        out = {"events": self.count + len(self.open)}
        if self.peak is not None:
            out["largest"] = {k: self.peak[k] for k in ("body", "obstacle", "peak_force_N_per_m", "peak_time_s",
                                                       "start_s", "end_s")}
        return out
