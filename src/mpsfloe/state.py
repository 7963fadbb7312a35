"""The particle state: one struct of arrays.

Every particle has a kind (integer code, written to the VTU files as `kind`):

====  ============  ===========================================================
code  name          role
====  ============  ===========================================================
0     fluid         moves with the Navier-Stokes equations
1     wall          fixed; zero velocity; pressure solved with the fluid
2     dummy         fixed; behind the wall rows; only adds to number density
3     inflow_wall   the soluble moving wall of an inflow (moves, pressure solved)
4     paddle        a wavemaker's moving wall (moves, pressure solved)
5     body          belongs to a floating rigid body (moves as fluid, then rigid)
====  ============  ===========================================================
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLUID, WALL, DUMMY, INFLOW_WALL, PADDLE, BODY = 0, 1, 2, 3, 4, 5
KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy",
              INFLOW_WALL: "inflow_wall", PADDLE: "paddle", BODY: "body"}


@dataclass
class Particles:
    """Arrays of one particle set; row i of every array is particle i.

    pos_m, vel_m_s: (N, 2); pressure_Pa, number_density, density_kg_m3: (N,);
    kind: (N,) int8 code (module docstring); body: (N,) int32, the body number or -1;
    id: (N,) int64, persistent over the particle's life; offset_m: (N, 2), a body
    particle's position in its body's frame (zero elsewhere).
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    pressure_Pa: np.ndarray
    number_density: np.ndarray
    density_kg_m3: np.ndarray
    kind: np.ndarray
    body: np.ndarray
    id: np.ndarray
    offset_m: np.ndarray
    next_id: int = field(default=0)

    @property
    def count(self) -> int:
        return self.pos_m.shape[0]

    @classmethod
    def from_arrays(cls, pos_m, kind, density_kg_m3, body=None, vel_m_s=None,
                    offset_m=None) -> "Particles":
        n = pos_m.shape[0]
        return cls(
            pos_m=np.ascontiguousarray(pos_m, dtype=np.float64),
            vel_m_s=np.zeros((n, 2)) if vel_m_s is None else np.ascontiguousarray(vel_m_s, dtype=np.float64),
            pressure_Pa=np.zeros(n),
            number_density=np.zeros(n),
            density_kg_m3=np.ascontiguousarray(density_kg_m3, dtype=np.float64),
            kind=np.ascontiguousarray(kind, dtype=np.int8),
            body=np.full(n, -1, np.int32) if body is None else np.ascontiguousarray(body, dtype=np.int32),
            id=np.arange(n, dtype=np.int64),
            offset_m=np.zeros((n, 2)) if offset_m is None else np.ascontiguousarray(offset_m, dtype=np.float64),
            next_id=n,
        )

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in ARRAY_FIELDS}

    def permute(self, order: np.ndarray) -> None:
        """Reorder every array by `order` (e.g. to sort particles by cell)."""
        for name in ARRAY_FIELDS:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[order]))

    def keep(self, mask: np.ndarray) -> None:
        """Remove the particles where `mask` is False (their ids are never reused)."""
        self.permute(np.flatnonzero(mask))

    def counts_by_kind(self) -> dict[str, int]:
        codes, counts = np.unique(self.kind, return_counts=True)
        return {KIND_NAMES[int(c)]: int(k) for c, k in zip(codes, counts)}


ARRAY_FIELDS = ("pos_m", "vel_m_s", "pressure_Pa", "number_density",
                "density_kg_m3", "kind", "body", "id", "offset_m")
