"""The hooks of a component: a boundary or an instrument that the simulation iterates.

The simulation never names the paddle, the inflow, the sinks, the gauges or the bodies
in its loop. It calls, for every component, in this order:

- `before_step(s, t_s, dt_s)`: move to t + dt before the step (moving walls);
- `wall_acceleration(acc_m_s2)`: write the acceleration of the walls it moves into the
  row of its mover code (state.MOVER_*), for its dummies' pressure extrapolation (the
  PPE terms of a moving wall);
- `after_step(s, t_s, dt_s)`: after the step, at its end time t_s (a log of what the
  step did: the contact events);
- `rebuild_due()`: True to ask for a rebuild of the particle set after this step;
- `at_rebuild(s)`: at every rebuild, (keep mask or None, added Particles or None);
- `sample(s, t_s)`: rows for its CSV series `series = (file stem, columns, schedule)`,
  with schedule "bodies" (output.body_interval_s), "gauges" (output.gauge_interval_s) or
  "loads" (output.body_interval_s, following the steps), and `final_rows(s, t_s)` the
  rows it adds at the run's end;
- `state()` / `restore(arrays, record)`: everything it needs to go on identically
  after a resume (arrays named "<name>.<field>", a JSON-able record);
- `summary()`: its entry in summary.json (None for none).

A new boundary type is a row of the role table (state.py) and one component.
"""
from __future__ import annotations

import numpy as np


class Component:
    """Default hooks: a component overrides the ones it needs."""

    name = "component"
    series: tuple[str, tuple, str] | None = None

    def before_step(self, s, t_s: float, dt_s: float) -> None:
        pass

    def wall_acceleration(self, acc_m_s2: np.ndarray) -> None:
        pass

    def after_step(self, s, t_s: float, dt_s: float) -> None:
        pass

    def rebuild_due(self) -> bool:
        return False

    def at_rebuild(self, s):
        return None, None

    def sample(self, s, t_s: float) -> list[dict]:
        return []

    def final_rows(self, s, t_s: float) -> list[dict]:
        return []

    def state(self) -> tuple[dict, dict]:
        return {}, {}

    def restore(self, arrays: dict, record: dict) -> None:
        pass

    def summary(self) -> dict | None:
        return None
