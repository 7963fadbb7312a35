"""Output observers: each writes one kind of output on its own schedule.

The driver (simulation.py) asks every observer when it is next due (`next_due_s`) and
shapes the step size to land on the earliest, then, after each step, lets the due ones
`fire`. An observer never changes the state it reads.

- `Snapshots`: a VTU file of every particle and the .pvd series ParaView opens
  (output.interval_s; also at the end time);
- `Samples`: the CSV series of the components sampled on one schedule: "bodies"
  (bodies.csv, output.body_interval_s), "gauges" (gauges.csv, paddle.csv, inflow.csv,
  output.gauge_interval_s) or "loads" (loads.csv, output.body_interval_s, at the first step
  past each time: it does not shape the steps).

Like every part of a run, an observer has `state()` / `restore(arrays, record)` for the
checkpoints (its schedule, and where its files stand).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

from mpsfloe.output.series import CsvSeries
from mpsfloe.output.vtk import PvdSeries, write_vtu


@dataclass
class Schedule:
    """Times at which an output is due: every interval_s, counted from zero."""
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

    def state(self) -> list:
        return [self.next_s, self.count]

    def restore(self, record: list) -> None:
        self.next_s, self.count = record


class Observer(ABC):
    """An output written on a schedule (a subclass says what in `write`). `at_end`: it
    also fires at the end time."""

    name = "observer"
    at_end = False
    shapes_steps = True    # the driver lands a step on its times; else it fires at the first step past one

    def __init__(self, interval_s: float):
        self.schedule = Schedule(interval_s)

    @property
    def next_due_s(self) -> float:
        return self.schedule.next_s

    @property
    def count(self) -> int:
        """How many times it has fired."""
        return self.schedule.count

    def due(self, t_s: float) -> bool:
        return self.schedule.due(t_s)

    def start(self, sim) -> None:
        """A fresh run at t = 0: create the files and fire once."""
        self.fire(sim)

    def fire(self, sim) -> None:
        """Write the output of sim at sim.time_s, then move the schedule on (past the time
        now, for an observer that does not shape the steps)."""
        self.write(sim)
        self.schedule.advance()
        if not self.shapes_steps:
            self.schedule.skip_past(sim.time_s)

    @abstractmethod
    def write(self, sim) -> None:
        """Write this output of sim at sim.time_s."""

    def state(self) -> tuple[dict, dict]:
        return {}, {"schedule": self.schedule.state()}

    def restore(self, arrays: dict, record: dict) -> None:
        if "schedule" in record:    # none: an observer newer than the checkpoint starts afresh
            self.schedule.restore(record["schedule"])

    def close(self) -> None:
        pass


class Snapshots(Observer):
    """particles_NNNNN.vtu files and particles.pvd in out_dir (none when out_dir is None
    or output.vtu is false; the schedule still shapes the steps, so a run's steps do not
    depend on where, or whether, it writes)."""

    name = "snapshots"
    at_end = True

    def __init__(self, interval_s: float, out_dir: Path | None, vtu: bool):
        super().__init__(interval_s)
        self.out_dir = out_dir
        self.pvd = PvdSeries(out_dir / "particles.pvd") if out_dir is not None and vtu else None

    def write(self, sim) -> None:
        if self.pvd is not None:
            name = f"particles_{self.schedule.count:05d}.vtu"
            write_vtu(self.out_dir / name, sim.particles)
            self.pvd.add(sim.time_s, name)

    def state(self) -> tuple[dict, dict]:
        arrays, record = super().state()
        return arrays, record | {"pvd": self.pvd.entries if self.pvd is not None else []}

    def restore(self, arrays: dict, record: dict) -> None:
        super().restore(arrays, record)
        if self.pvd is not None:
            self.pvd = PvdSeries(self.pvd.path, record["pvd"])


class Samples(Observer):
    """The CSV series of `components` that sample on the schedule named `schedule`; a
    component's rows go to out_dir/<its series stem>.csv (nowhere without out_dir: the
    components are still sampled, as some keep state from their first sample)."""

    def __init__(self, schedule: str, interval_s: float, components: list, out_dir: Path | None,
                 shapes_steps: bool = True):
        super().__init__(interval_s)
        self.name = f"samples.{schedule}"
        self.shapes_steps = shapes_steps
        self.at_end = not shapes_steps   # a following schedule also samples the last step
        self.components = components
        self.out_dir = out_dir
        self.files: dict[str, CsvSeries] = {}

    def open(self, offsets: dict[str, int] | None = None) -> None:
        """Create the CSV files, or reopen them cut back to a checkpoint's offsets."""
        if self.out_dir is None:
            return
        for c in self.components:
            stem, columns, _ = c.series
            self.files[stem] = CsvSeries(self.out_dir / f"{stem}.csv", columns,
                                         None if offsets is None else offsets.get(stem))

    def start(self, sim) -> None:
        self.open()
        super().start(sim)

    def write(self, sim) -> None:
        for c in self.components:
            rows = c.sample(sim.particles, sim.time_s)
            if sim.at_end():
                rows = rows + c.final_rows(sim.particles, sim.time_s)
            if c.series[0] in self.files:
                self.files[c.series[0]].append(rows)

    def state(self) -> tuple[dict, dict]:
        arrays, record = super().state()
        return arrays, record | {"offsets": {k: f.offset for k, f in self.files.items()}}

    def restore(self, arrays: dict, record: dict) -> None:
        super().restore(arrays, record)
        self.open(record.get("offsets"))   # none: new files (an observer newer than the checkpoint)

    def close(self) -> None:
        for f in self.files.values():
            f.close()


FOLLOWING_SCHEDULES = ("loads",)   # sampled at the first step past each time, without shaping the steps


def sample_observers(components: list, intervals_s: dict[str, float], out_dir: Path | None) -> list[Samples]:
    """One Samples observer per schedule that some component samples on, in name order. The
    schedules of FOLLOWING_SCHEDULES do not shape the steps: the loads, which every case with
    a solid has, must not change a run's time steps (nor a fixed time.fixed_dt_s)."""
    used = sorted({c.series[2] for c in components if c.series is not None})
    return [Samples(k, intervals_s[k], [c for c in components if c.series is not None and c.series[2] == k],
                    out_dir, shapes_steps=k not in FOLLOWING_SCHEDULES) for k in used]
