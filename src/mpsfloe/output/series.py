"""Time series as CSV, appended and flushed at each sample (a crash loses no sample)."""
from __future__ import annotations

import math
from pathlib import Path

BODY_COLUMNS = ("time_s", "body", "name", "x_m", "y_m", "angle_deg", "vx_m_s", "vy_m_s",
                "omega_rad_s", "fx_N_per_m", "fy_N_per_m", "torque_N")


class BodySeries:
    """bodies.csv: one row per body per sample (columns in BODY_COLUMNS, README)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.fh = open(self.path, "w", buffering=1)
        self.fh.write(",".join(BODY_COLUMNS) + "\n")
        self.fh.flush()

    def append(self, time_s: float, bodies) -> None:
        rows = []
        for k in range(bodies.count):
            rows.append(
                f"{time_s:.9g},{k + 1},{bodies.names[k]},{bodies.centroid_m[k, 0]:.9g},"
                f"{bodies.centroid_m[k, 1]:.9g},{math.degrees(bodies.angle_rad[k]):.9g},"
                f"{bodies.velocity_m_s[k, 0]:.9g},{bodies.velocity_m_s[k, 1]:.9g},"
                f"{bodies.omega_rad_s[k]:.9g},{bodies.force_N_per_m[k, 0]:.9g},"
                f"{bodies.force_N_per_m[k, 1]:.9g},{bodies.torque_N[k]:.9g}")
        self.fh.write("\n".join(rows) + "\n")
        self.fh.flush()

    def close(self) -> None:
        if not self.fh.closed:
            self.fh.close()
