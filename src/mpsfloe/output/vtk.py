"""Particle snapshots as VTU files (meshio) and a .pvd series ParaView opens."""
from __future__ import annotations

import os
from pathlib import Path

import meshio
import numpy as np

from mpsfloe.output.files import atomic_write_text
from mpsfloe.state import Particles


def write_vtu(path: Path, s: Particles) -> None:
    """One snapshot: points with id, kind, body, velocity, pressure, number_density and
    turbulent_viscosity (the SPS nu_t in m^2/s; zero without fluid.turbulence)."""
    path = Path(path)
    n = s.count
    points = np.zeros((n, 3))
    points[:, :2] = s.pos_m
    vel = np.zeros((n, 3))
    vel[:, :2] = s.vel_m_s
    mesh = meshio.Mesh(
        points, [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data={"id": s.id, "kind": s.kind.astype(np.int32), "body": s.body.astype(np.int32),
                    "velocity": vel, "pressure": s.pressure_Pa,
                    "number_density": s.number_density,
                    "turbulent_viscosity": s.turbulent_viscosity_m2_s},
    )
    tmp = path.with_name(f".{path.stem}.tmp.vtu")
    try:
        meshio.write(tmp, mesh, file_format="vtu", binary=True, compression="zlib")
        os.replace(tmp, path)
    finally:
        if tmp.exists():   # the write failed: leave no temporary behind
            tmp.unlink()


class PvdSeries:
    """The .pvd collection: one entry per snapshot, rewritten atomically after each."""

    def __init__(self, path: Path, entries=()):
        self.path = Path(path)
        self.entries: list[tuple[float, str]] = [tuple(e) for e in entries]

    def add(self, time_s: float, filename: str) -> None:
        self.entries.append((time_s, filename))
        self.write()

    def write(self) -> None:
        rows = "\n".join(f'    <DataSet timestep="{t:.9g}" group="" part="0" file="{f}"/>'
                         for t, f in self.entries)
        atomic_write_text(self.path, '<?xml version="1.0"?>\n'
                          '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                          f'  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n')
