"""The particle state: one struct of arrays, and the role table of the particle kinds.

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
6     thin_wall     a wall row of a solid too thin for dummies of its own (the
                    seed's plate): its pressure is coupled only to what its face
                    sees, the solid's other face is extrapolated like a dummy
====  ============  ===========================================================

Kernels never test kind codes. They test the roles of a particle, bit flags looked up
in ROLE_TABLE by kind (`roles(kind)`): a new kind of boundary particle is one row of
the table.

============  ==================================================================
role          meaning
============  ==================================================================
MOVES         moved by the fluid equations (predictor, collision, correction)
UNKNOWN       its pressure is an unknown of the PPE
GRADIENT      a neighbour in the pressure gradient
EXTRAPOLATED  its pressure is the hydrostatic extrapolation p_i + rho (g - a).(r_j - r_i)
              from the particle i whose equation it enters (a dummy)
OBSTACLE      an obstacle for body contact (walls, paddle, inflow block)
SURFACE       may be flagged free surface (p = 0) when its number density is low
FACING        coupled in the PPE only to particles in front of its face (normal_m)
============  ==================================================================
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLUID, WALL, DUMMY, INFLOW_WALL, PADDLE, BODY, THIN_WALL = 0, 1, 2, 3, 4, 5, 6
MOVER_NONE, MOVER_PADDLE, MOVER_INFLOW = 0, 1, 2
KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy", INFLOW_WALL: "inflow_wall",
              PADDLE: "paddle", BODY: "body", THIN_WALL: "thin_wall"}

MOVES, UNKNOWN, GRADIENT, EXTRAPOLATED, OBSTACLE, SURFACE, FACING = 1, 2, 4, 8, 16, 32, 64
_WALL_ROLES = UNKNOWN | GRADIENT | OBSTACLE | SURFACE
ROLE_TABLE = np.zeros(len(KIND_NAMES), np.uint8)
ROLE_TABLE[FLUID] = MOVES | UNKNOWN | GRADIENT | SURFACE
ROLE_TABLE[WALL] = _WALL_ROLES
ROLE_TABLE[DUMMY] = EXTRAPOLATED
ROLE_TABLE[INFLOW_WALL] = UNKNOWN | GRADIENT | OBSTACLE       # its back rows are dummies
ROLE_TABLE[PADDLE] = _WALL_ROLES
ROLE_TABLE[BODY] = MOVES | UNKNOWN | GRADIENT | SURFACE
ROLE_TABLE[THIN_WALL] = _WALL_ROLES | FACING


def roles(kind: np.ndarray) -> np.ndarray:
    """The role flags (uint8) of every particle, from its kind."""
    return ROLE_TABLE[kind]


def has(kind: np.ndarray, role: int) -> np.ndarray:
    """Mask of the particles whose kind has `role`."""
    return (ROLE_TABLE[kind] & role) != 0


@dataclass
class Particles:
    """Arrays of one particle set; row i of every array is particle i.

    pos_m, vel_m_s: (N, 2); pressure_Pa, number_density, density_kg_m3: (N,);
    kind: (N,) int8 code (module docstring); body: (N,) int32, the body number or -1;
    id: (N,) int64, persistent over the particle's life; offset_m: (N, 2), a body
    particle's position in its body's frame (zero elsewhere); mover: (N,) int8, which
    moving boundary carries a wall or dummy particle (MOVER_* codes, 0 for none);
    normal_m: (N, 2) the outward unit normal of a wall particle's face (towards the
    open space nearest to it; zero for fluid, bodies and dummies); solid: (N,) int16,
    the obstacle a wall particle belongs to (the case's solid index, then the paddle
    and the inflow block; -1 for none), for body contact; turbulent_viscosity_m2_s:
    (N,) the SPS eddy viscosity nu_t of the last predictor (zero without turbulence).

    The set grows (inflow rows) and shrinks (sinks) only in `rebuild`, which the
    simulation calls every few steps together with the re-sort by cell, so adding and
    removing particles costs no reallocation beyond the re-sort's own.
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
    mover: np.ndarray
    normal_m: np.ndarray
    solid: np.ndarray
    turbulent_viscosity_m2_s: np.ndarray
    next_id: int = field(default=0)

    @property
    def count(self) -> int:
        return self.pos_m.shape[0]

    @classmethod
    def from_arrays(cls, pos_m, kind, density_kg_m3, body=None, vel_m_s=None,
                    offset_m=None, mover=None, normal_m=None, solid=None,
                    first_id: int = 0) -> "Particles":
        n = pos_m.shape[0]
        return cls(
            pos_m=np.ascontiguousarray(pos_m, dtype=np.float64),
            vel_m_s=np.zeros((n, 2)) if vel_m_s is None else np.ascontiguousarray(vel_m_s, dtype=np.float64),
            pressure_Pa=np.zeros(n),
            number_density=np.zeros(n),
            density_kg_m3=np.ascontiguousarray(density_kg_m3, dtype=np.float64),
            kind=np.ascontiguousarray(kind, dtype=np.int8),
            body=np.full(n, -1, np.int32) if body is None else np.ascontiguousarray(body, dtype=np.int32),
            id=np.arange(first_id, first_id + n, dtype=np.int64),
            offset_m=np.zeros((n, 2)) if offset_m is None else np.ascontiguousarray(offset_m, dtype=np.float64),
            mover=np.zeros(n, np.int8) if mover is None else np.ascontiguousarray(mover, dtype=np.int8),
            normal_m=np.zeros((n, 2)) if normal_m is None else np.ascontiguousarray(normal_m, dtype=np.float64),
            solid=np.full(n, -1, np.int16) if solid is None else np.ascontiguousarray(solid, dtype=np.int16),
            turbulent_viscosity_m2_s=np.zeros(n),
            next_id=first_id + n,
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

    def concatenated(self, other: "Particles") -> "Particles":
        """A new set of this one followed by `other`, ids renumbered from 0 (for setup)."""
        merged = {name: np.concatenate([getattr(self, name), getattr(other, name)])
                  for name in ARRAY_FIELDS}
        n = merged["pos_m"].shape[0]
        merged["id"] = np.arange(n, dtype=np.int64)
        return Particles(**merged, next_id=n)

    def new_ids(self, count: int) -> int:
        """Reserve `count` fresh ids; returns the first."""
        first = self.next_id
        self.next_id += count
        return first

    def rebuild(self, keep: np.ndarray, added: "Particles | None", order_key) -> None:
        """One pass that drops the particles where `keep` is False, appends `added`
        (whose ids come from new_ids) and sorts everything by order_key(pos_m)."""
        arrays = {name: getattr(self, name)[keep] for name in ARRAY_FIELDS}
        if added is not None and added.count:
            arrays = {name: np.concatenate([arrays[name], getattr(added, name)]) for name in ARRAY_FIELDS}
        order = np.argsort(order_key(arrays["pos_m"]), kind="stable")
        for name in ARRAY_FIELDS:
            setattr(self, name, np.ascontiguousarray(arrays[name][order]))

    name = "particles"

    def state(self) -> tuple[dict, dict]:
        """Every array (named "particles.<field>") and the next free id, for a checkpoint."""
        return {f"particles.{k}": getattr(self, k) for k in ARRAY_FIELDS}, {"next_id": self.next_id}

    def restore(self, arrays: dict, record: dict) -> None:
        """Take the arrays and the next free id of a checkpoint (the set's size may differ)."""
        for k in ARRAY_FIELDS:
            setattr(self, k, np.ascontiguousarray(arrays[f"particles.{k}"]))
        self.next_id = record["next_id"]

    def counts_by_kind(self) -> dict[str, int]:
        codes, counts = np.unique(self.kind, return_counts=True)
        return {KIND_NAMES[int(c)]: int(k) for c, k in zip(codes, counts)}


ARRAY_FIELDS = ("pos_m", "vel_m_s", "pressure_Pa", "number_density",
                "density_kg_m3", "kind", "body", "id", "offset_m", "mover", "normal_m", "solid",
                "turbulent_viscosity_m2_s")
