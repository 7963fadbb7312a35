"""ONE time step of the MPS method with floating bodies (seed section 2).

    1. explicit predictor: u* = u + dt (nu lap u + g),  r* = r + dt u*      (eq. 1)
       (mps.velocity_filter = "biharmonic": and the particle-scale filter's acceleration)
       (time.integrator = "verlet": r* = r + dt/2 u, the half drift, first)
    2. regulariser (the reference code's collision of close pairs),
       then bodies projected onto rigid motion                             (eqs. 6-10)
       (body_model.contact_stage = "before_and_after_pressure": and their contact)
    3. number density n* at r* (eq. 5) and the free surface (flagged, or its
       space potential particles)
    4. pressure Poisson equation: the source and Laplacian stages, solved   (eq. 3)
    5. correction: u = u* - dt grad p / rho,  r = r* - dt^2 grad p / rho    (eq. 2)
       (verlet: r = r* + dt/2 u, the second half drift with the new velocity)
    6. rigid-body projection of every floating body                        (eqs. 6-10),
       then body-level contact between bodies and with walls (body_model.contact)

Which model each stage uses is the scheme's (scheme.py). The neighbour list is
checked (`ensure`) after every position change, so no particle has moved more than
half its skin when a kernel reads it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mpsfloe.kernels.motion import correct, predict
from mpsfloe.kernels.neighbors import NeighborList
from mpsfloe.kernels.operators import number_density
from mpsfloe.model import Model
from mpsfloe.pressure import PressureSolver, assemble_ppe
from mpsfloe.scheme import Scheme
from mpsfloe.state import MOVES, Particles, roles


@dataclass
class PhaseTimer:
    """Wall time spent in each phase of the step, in seconds."""
    seconds: dict = field(default_factory=lambda: {"search": 0.0, "kernels": 0.0,
                                                   "assembly": 0.0, "solve": 0.0, "bodies": 0.0,
                                                   "boundaries": 0.0})
    _t: float = 0.0

    def start(self):
        self._t = time.perf_counter()

    def lap(self, phase: str):
        now = time.perf_counter()
        self.seconds[phase] += now - self._t
        self._t = now


@dataclass
class StepInfo:
    ppe_iterations: int
    ppe_residual: float
    surface_count: int


def free_surface(s: Particles, role, scheme: Scheme, model: Model, nlist: NeighborList):
    """Step 3: the number density n* at r* (eq. 5, into s.number_density) and the scheme's
    free surface: (the particles held at p = 0, the space potential particles or None)."""
    s.number_density = number_density(s.pos_m, nlist.near.ptr, nlist.near.idx, model.re_nd_m)
    surface = scheme.surface.detect(s, role, nlist)
    return surface, scheme.surface.virtual_particles(s, role, nlist, scheme.laplacian)


def pressure_system(s: Particles, role, surface, virtual, scheme: Scheme, model: Model, nlist: NeighborList,
                    dt_s: float, smoother_radius_m: float = np.inf, wall_acc_m_s2: np.ndarray | None = None):
    """Step 4's system (eq. 3): the scheme's source, the space potential particles' source at
    the deficient ones, and the PPE assembled over the neighbour list (pressure.assemble_ppe)."""
    lap = scheme.laplacian
    source = scheme.source.rhs(s, role, nlist, dt_s)
    if virtual is not None:
        source[virtual.deficient] = scheme.surface.deficient_source(s, role, nlist, dt_s, source,
                                                                    virtual.deficient)[virtual.deficient]
    return assemble_ppe(s, role, surface, source, nlist.ptr, nlist.idx, lap.re_m, lap.code, lap.scale,
                        lap.compressibility_1_Pa / (model.position_weight * dt_s ** 2), model.fluid_density_kg_m3,
                        model.gravity_m_s2, np.zeros((3, 2)) if wall_acc_m_s2 is None else wall_acc_m_s2,
                        lap.hydrostatic, model.spacing_m, None if virtual is None else virtual.laplacian_a,
                        smoother_radius_m)


def advance(s: Particles, scheme: Scheme, model: Model, nlist: NeighborList,
            solver: PressureSolver, dt_s: float, timer: PhaseTimer, bodies=None,
            wall_acc_m_s2: np.ndarray | None = None) -> StepInfo:
    """Advance the particles `s` by one step of dt_s (in place). wall_acc_m_s2: the
    acceleration of each moving boundary (rows by state.MOVER_* code), for the pressure
    extrapolation of its dummies; None for none."""
    timer.start()
    role = roles(s.kind)
    has_bodies = bodies is not None and bodies.count > 0
    if has_bodies:
        bodies.begin_step(s)

    # 1. explicit predictor: viscosity and gravity at r^n
    nlist.ensure(s.pos_m)
    timer.lap("search")
    acc = scheme.predictor.acceleration(s, role, nlist)
    scheme.filter.add_acceleration(acc, s, role, nlist)
    predict(s.vel_m_s, s.pos_m, acc, role, MOVES, dt_s, model.half_drift)
    timer.lap("kernels")

    # 2. regulariser at r*, then the bodies back onto rigid motion
    nlist.ensure(s.pos_m)
    timer.lap("search")
    scheme.regulariser.apply(s, role, nlist, dt_s)
    if has_bodies:
        bodies.project(s, dt_s, final=False)
        if model.body_contact and model.contact_before_pressure:
            nlist.ensure(s.pos_m)
            bodies.resolve_provisional_contacts(s, role, nlist.ptr, nlist.idx, model.contact_distance_m,
                                                model.contact_restitution, model.contact_friction,
                                                model.position_weight * dt_s, dt_s)

    # 3. number density and free surface at r*
    nlist.ensure(s.pos_m)
    surface, virtual = free_surface(s, role, scheme, model, nlist)
    timer.lap("kernels")

    # 4. pressure Poisson equation
    ppe = pressure_system(s, role, surface, virtual, scheme, model, nlist, dt_s, solver.smoother_radius_m,
                          wall_acc_m_s2)
    solved = ppe.unknown >= 0
    timer.lap("assembly")
    result = solver.solve(ppe.matrix, ppe.b, s.pressure_Pa[solved], ppe.smoother)
    s.pressure_Pa = np.zeros(s.count)
    s.pressure_Pa[solved] = result.pressure
    if scheme.laplacian.clamp_negative:
        np.maximum(s.pressure_Pa, 0.0, out=s.pressure_Pa)
    timer.lap("solve")

    # 5. pressure-gradient correction of velocity and position
    correct(s.vel_m_s, s.pos_m, scheme.gradient.gradient(s, role, nlist, virtual), s.density_kg_m3,
            role, MOVES, dt_s, model.half_drift)
    timer.lap("kernels")

    # 6. floating bodies back onto rigid motion (eqs. 6-10), then contact
    if has_bodies:
        bodies.project(s, dt_s, final=True)
        if model.body_contact:
            nlist.ensure(s.pos_m)
            bodies.resolve_contacts(s, role, nlist.ptr, nlist.idx, model.contact_distance_m,
                                    model.contact_restitution, model.contact_friction,
                                    model.position_weight * dt_s)
        timer.lap("bodies")
    nlist.ensure(s.pos_m)
    return StepInfo(result.iterations, result.residual, int(surface.sum()))
