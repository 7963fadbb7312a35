"""The case schema: every section and key of a case file, typed, with units in the
key names, defaults and the range of each value (pydantic, unknown keys rejected).

A section checks itself (a rectangle's corners in order, a wave's required keys);
the checks that span sections (everything inside the domain, walls thick enough for
the kernel, a lattice that fits in memory) are in checks.py, run by Case.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictStr, model_validator

from mpsfloe.config.checks import case_problem
from mpsfloe.config.presets import PRESETS


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Positive = Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(strict=True, ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Point = tuple[Finite, Finite]


class CaseInfo(Strict):
    name: StrictStr
    description: StrictStr = ""


class Domain(Strict):
    """The box particles move in; walls are built around it in a margin of wall rows."""
    x_min_m: Finite
    x_max_m: Finite
    y_min_m: Finite
    y_max_m: Finite
    on_exit: Literal["error", "remove"] = "error"

    @model_validator(mode="after")
    def _ordered(self):
        if self.x_max_m <= self.x_min_m:
            raise ValueError("x_max_m must be larger than x_min_m")
        if self.y_max_m <= self.y_min_m:
            raise ValueError("y_max_m must be larger than y_min_m")
        return self


class ParticlesCfg(Strict):
    """Perturbed starts, drawn with `seed`, for the members of an ensemble (runs that
    differ only in the seed; docs/ensembles.md):

    * start_velocity_noise_m_s > 0 adds to every fluid particle's start velocity a random
      vector of this rms speed (normal components; the perturbation of `mpsfloe ensemble`);
    * start_jitter_d > 0 displaces every fluid particle's start by a uniform random vector
      with components within +-start_jitter_d * d. A jittered lattice changes the number
      density, and the pressure source turns that into a kick: 0.05 d gives 0.27 m/s in
      still water, 0.01 d about 1 cm/s (docs/ensembles.md), far from small.

    arrangement: the fluid's start, "square" (the lattice of the solids) or "hexagonal"
    (geometry.py: rows offset by half a spacing, at the square lattice's number density;
    the start that the antisymmetric gradient keeps at rest); "auto" (the default) is
    hexagonal where mps.gradient is "antisymmetric" or "split" (their pressure-
    proportional repulsion makes the square lattice give way) and square otherwise
    (Case.fluid_arrangement)."""
    spacing_m: Positive
    arrangement: Literal["auto", "square", "hexagonal"] = "auto"
    wall_rows: Annotated[int, Field(strict=True, ge=1, le=10)] = 2
    dummy_rows: Annotated[int, Field(strict=True, ge=0, le=10)] = 2
    start_jitter_d: Annotated[float, Field(strict=True, ge=0, le=0.2, allow_inf_nan=False)] = 0.0
    start_velocity_noise_m_s: Annotated[float, Field(strict=True, ge=0, le=0.05, allow_inf_nan=False)] = 0.0
    seed: Annotated[int, Field(strict=True, ge=0)] = 0


class FluidCfg(Strict):
    """turbulence = "sps": the sub-particle-scale eddy viscosity nu_t = (C_s Delta)^2 |S|
    (Gotoh, Shibahara & Sakai 2001, the seed's turbulence model) is added to the
    molecular viscosity; C_s = smagorinsky_constant, Delta = filter_width_d * d."""
    density_kg_m3: Positive = 1000.0
    kinematic_viscosity_m2_s: NonNegative = 1.0e-6
    gravity_m_s2: Annotated[float, Field(strict=True, ge=0, le=100, allow_inf_nan=False)] = 9.81
    turbulence: Literal["none", "sps"] = "none"
    smagorinsky_constant: Annotated[float, Field(strict=True, gt=0, le=0.5, allow_inf_nan=False)] = 0.1
    filter_width_d: Annotated[float, Field(strict=True, gt=0, le=5, allow_inf_nan=False)] = 1.0


STAGE_KEYS = ("velocity_filter", "collision", "surface", "source_term", "laplacian", "gradient")


def _refuse_unread(mps: "MPSCfg") -> None:
    """A ValueError for an option of [mps] that stands at other than its preset's or
    default value (so the case set it) and that none of the case's chosen stages reads,
    naming the stages that would read it (scheme.options_read): a stage's option is never
    accepted and ignored. (A value equal to the preset's or the default changes nothing;
    the resolved case.json of a run holds every option at such a value or at one its
    stages read.)"""
    from mpsfloe.scheme import STAGES, options_read   # here: scheme.py imports this module
    values = mps.model_dump()
    baseline = {k: f.default for k, f in MPSCfg.model_fields.items()} | PRESETS[mps.scheme]
    if baseline["split_head_d"] is not None:
        baseline["split_head_m"] = None      # a preset's cap in spacings (_preset)
    chosen = {key: values[key] for key in STAGE_KEYS}
    known = {key: names for key, names in STAGES.values()}
    read = {o for key, name in chosen.items() for o in options_read(key, name, values)}
    for option, value in values.items():
        if option in (*STAGE_KEYS, "scheme") or value == baseline[option] or option in read:
            continue
        readers = [f"{key} = {name!r}" for key in STAGE_KEYS for name in known[key]
                   if option in options_read(key, name, values)]
        if readers:
            stages = ", ".join(f"{key} = {chosen[key]!r}" for key in STAGE_KEYS)
            raise ValueError(f"mps.{option} = {value!r} is read only by the stage{'s' if len(readers) > 1 else ''} "
                             f"{' or '.join(readers)}, and this case's stages ({stages}) do not read it: "
                             f"remove it, or choose a stage that reads it")


class MPSCfg(Strict):
    """Model choices. velocity_filter, collision, surface, source_term, laplacian and gradient name stages
    of the scheme (scheme.py: STAGES lists the names each accepts); `scheme` is a preset
    of them (config/presets.py: "refined", the default; "waves", the refined stages with the
    pair form's corrected matrix and a cap of two spacings, the wave cases'; or "standard",
    the seed's model), and a stage or option named in the case file overrides its preset. An
    option that none of the chosen stages reads (scheme.py: each stage's `reads`) is refused,
    with the stages that read it named, unless it stands at its preset's or default value.
    ds_distance_d: the distance
    (in spacings) to which collision = "ds" pushes close pairs apart (scheme.DynamicStabilisation).
    split_head_m: the water head rho g h of the cap of gradient = "split"
    (scheme.SplitGradient): the antisymmetric pair form up to that pressure, the
    corrected difference form above it. split_head_d: the same head as a multiple of the
    particle spacing, in its place (the cap's stiffness holds the water still only down
    to about one spacing, and it damps a wave in proportion to the head; the "waves"
    preset gives 2.0); give one of the two (where split_head_d is given, split_head_m is None).
    split_pair_matrix: the normalisation of the split gradient's pair form, "plain"
    (2/n0, the antisymmetric form's) or "corrected" (the pair's mean corrective matrix
    (C_i + C_j)/2: still exactly antisymmetric, and exact for a linear pressure on a
    strained arrangement, so a moving lattice no longer feels a force of its strain times
    rho g; kernels/operators.gradient_split_paired). The wave cases give "corrected".
    space_potential_blend = [lo, hi] (surface = "spp"): a deficient particle with
    n*/n0 <= lo takes space_potential_source, one with n*/n0 >= hi the scheme's own
    source, linearly between (scheme.SpacePotentialSurface); [1, 1], the paper's, gives
    every n* < n0 the space potential source. space_potential_divergence_limit_1_s: the
    largest |div u*| the "divergence" source answers (it is held there beyond).
    divergence_model: the velocity divergence of the mixed source and of the space
    potential's "divergence" source, "plain" (D/n0) or "corrected" (with the corrective
    matrix, exact for a linear velocity field; kernels/operators.divergence_vector).
    velocity_filter: "off" or "biharmonic", the fourth-order filter of the fluid's
    velocity in the predictor (scheme.BiharmonicFilter), which damps the particle-scale
    mode at up to velocity_filter_rate_1_s a second and a wave many spacings long not at
    all (r dt must stay below 1)."""
    scheme: Literal["standard", "refined", "waves", "free_surface"] = "refined"
    radius_number_density_d: Annotated[float, Field(strict=True, gt=1, le=6, allow_inf_nan=False)] = 2.1
    radius_laplacian_d: Annotated[float, Field(strict=True, gt=1, le=6, allow_inf_nan=False)] = 3.1
    surface: StrictStr = "threshold"
    surface_threshold: Annotated[float, Field(strict=True, gt=0, lt=1)] = 0.97
    space_potential_pressure: Literal["zero", "extrapolated"] = "zero"
    space_potential_source: Literal["zero", "divergence"] = "zero"
    space_potential_divergence_limit_1_s: Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)] = 10.0
    divergence_model: Literal["plain", "corrected"] = "plain"
    space_potential_blend: tuple[Annotated[float, Field(strict=True, ge=0.5, le=1.0)],
                                 Annotated[float, Field(strict=True, ge=0.5, le=1.0)]] = (1.0, 1.0)
    source_term: StrictStr = "density"
    laplacian: StrictStr = "standard"
    wall_pressure: Literal["hydrostatic", "reference"] = "hydrostatic"
    pressure_relaxation: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.2
    compressibility_1_Pa: Annotated[float, Field(strict=True, ge=0, le=1e-6)] = 0.45e-9
    negative_pressure: Literal["clamp", "keep"] = "clamp"
    gradient: StrictStr = "min_pressure"
    gradient_correction: Literal["none", "matrix"] = "none"
    split_head_m: Annotated[float, Field(strict=True, gt=0, le=10, allow_inf_nan=False)] | None = 0.04
    split_head_d: Annotated[float, Field(strict=True, gt=0, le=100, allow_inf_nan=False)] | None = None
    split_pair_matrix: Literal["plain", "corrected"] = "plain"
    velocity_filter: StrictStr = "off"
    velocity_filter_rate_1_s: Annotated[float, Field(strict=True, gt=0, le=1000, allow_inf_nan=False)] = 200.0
    collision: StrictStr = "standard"
    collision_distance_d: Annotated[float, Field(strict=True, gt=0, lt=1)] = 0.5
    ds_distance_d: Annotated[float, Field(strict=True, gt=0, lt=1)] = 0.8
    restitution: Annotated[float, Field(strict=True, ge=0, le=1)] = 0.2

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        if not isinstance(data, dict):
            return data
        if data.get("split_head_m") is not None and data.get("split_head_d") is not None:
            raise ValueError("mps.split_head_m and mps.split_head_d both give the split gradient's cap; give one")
        if data.get("scheme", "refined") in PRESETS:
            preset = dict(PRESETS[data.get("scheme", "refined")])
            for given, other in (("split_head_m", "split_head_d"), ("split_head_d", "split_head_m")):
                if data.get(given) is not None:
                    preset.pop(other, None)      # the case's own cap replaces the preset's, in either unit
            data = {**preset, **data}
        if data.get("split_head_d") is not None:
            data["split_head_m"] = None          # the head in spacings sets the cap
        return data

    @model_validator(mode="after")
    def _registered_stages(self):
        from mpsfloe.scheme import stage_names   # here: scheme.py imports this module
        for key in STAGE_KEYS:
            names = stage_names(key)
            if getattr(self, key) not in names:
                raise ValueError(f"mps.{key} = {getattr(self, key)!r} is not a known stage; "
                                 f"choose one of {', '.join(repr(n) for n in names)}")
        return self

    @model_validator(mode="after")
    def _every_option_read(self):
        _refuse_unread(self)
        return self

    @model_validator(mode="after")
    def _blend_in_order(self):
        lo, hi = self.space_potential_blend
        if lo > hi:
            raise ValueError(f"mps.space_potential_blend = [{lo}, {hi}]: the first n*/n0 must not exceed the second")
        return self


class SolverCfg(Strict):
    """The PPE solver. initial_guess: CG starts from the last step's pressures
    ("previous") or from their linear extrapolation 2 p^n - p^(n-1) ("extrapolated";
    about 5 % fewer iterations, measured in the dam break and channel_current).
    amg_strength: the AMG's strength threshold theta (pressure.AMGPreconditioner): a
    coupling a_ij is strong when |a_ij| >= theta sqrt(a_ii a_jj). 0.05 keeps the nearest
    eight lattice neighbours of the standard Laplacian (re = 3.1 d), and CG needs about
    half the iterations of theta = 0 (every neighbour strong; docs/performance.md).
    smoother_radius_d: the V-cycle smooths the finest level with the couplings of the
    pairs closer than this many spacings only (the others lumped into the diagonal, so
    the rows keep their sums; CG itself solves the full system): 1.5 keeps the nearest
    eight lattice neighbours of the 28, which makes a cycle a third cheaper for about two
    more CG iterations a step (reference dam break: 9.4 -> 11.6). At or above mps.radius_laplacian_d the smoother is the full matrix."""
    method: Literal["cg_amg", "cg_jacobi", "direct"] = "cg_amg"
    relative_tolerance: Annotated[float, Field(strict=True, gt=0, lt=1)] = 1.0e-5
    max_iterations: Annotated[int, Field(strict=True, ge=1)] = 2000
    initial_guess: Literal["previous", "extrapolated"] = "previous"
    amg_strength: Annotated[float, Field(strict=True, ge=0, lt=1)] = 0.05
    smoother_radius_d: Annotated[float, Field(strict=True, gt=1, le=6)] = 1.5


class TimeCfg(Strict):
    """integrator: how a step moves the particles around the pressure solve. "euler", the
    seed's (eqs. 1-2): r* = r + dt u*, the PPE at r*, then r = r* - dt^2 grad p / rho, so
    the pressure acts at the step's end positions; under a restoring pressure (a wave's)
    this loses energy at the rate omega^2 dt (a standing wave's amplitude decays at
    omega^2 dt / 2 per second). "verlet" (Stoermer-Verlet, drift-kick-drift): r* = r +
    (dt/2) u, the PPE at r*, then r = r* + (dt/2) u^(n+1): symplectic, second order in dt
    for the motion, no such loss; the density terms of the PPE (the source's relaxation,
    the compressibility) are doubled so that the half drift's displacement removes the
    same share of the density error, and the regulariser's shift is taken half at once,
    half with the second drift (kernels/motion.py, Model.position_weight; docs/physics.md).
    "auto" (the default) is "verlet" under mps.scheme = "free_surface", whose stages are
    chosen with it, and "euler" under the other presets (the case's resolved case.json
    gives which)."""
    end_time_s: Positive
    courant: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.2
    max_dt_s: Positive = 1.0e-3
    fixed_dt_s: Positive | None = None
    integrator: Literal["auto", "euler", "verlet"] = "auto"


class OutputCfg(Strict):
    interval_s: Positive = 0.05
    body_interval_s: Positive = 0.01
    gauge_interval_s: Positive = 0.01
    vtu: StrictBool = True
    sort_interval_steps: Annotated[int, Field(strict=True, ge=1)] = 20


class CheckpointCfg(Strict):
    """Checkpoints in RUN_DIR/checkpoints: every interval_wall_s of wall-clock time and,
    if given, every interval_s of simulated time; the newest `keep` are kept."""
    interval_wall_s: Positive = 300.0
    interval_s: Positive | None = None
    keep: Annotated[int, Field(strict=True, ge=1, le=100)] = 2


class WatchdogCfg(Strict):
    """Stops a run whose largest speed exceeds speed_factor times the expected speed:
    expected_speed_m_s, or by default the largest of sqrt(2 g H) over the domain height
    H, the inflow speed and the paddle's top speed."""
    speed_factor: Annotated[float, Field(strict=True, gt=1, allow_inf_nan=False)] = 4.0
    expected_speed_m_s: Positive | None = None


MODE_NAMES = ("under-turning", "half-turning", "sliding", "not submerged", "carried over", "left the domain")


class AnalysisCfg(Strict):
    """Floe analysis (mpsfloe.analysis): the structure is the rectangle solid named
    `structure`; flow_direction is +1 when the flow or the waves go towards +x. Over a
    floe's passage under the structure (from its first approach to the face until it is
    fully under, the turn it is in then followed to its end), a floe whose peak
    rotation is at least under_turning_deg and which did not turn back is under-turning; one whose peak is at least half_turning_deg and which
    turned back by at least turn_back_share of its peak is half-turning; else sliding."""
    structure: StrictStr = "structure"
    flow_direction: Literal[1, -1] = 1
    under_turning_deg: Annotated[float, Field(strict=True, gt=0, le=360, allow_inf_nan=False)] = 150.0
    half_turning_deg: Annotated[float, Field(strict=True, gt=0, le=360, allow_inf_nan=False)] = 30.0
    turn_back_share: Annotated[float, Field(strict=True, gt=0, lt=1, allow_inf_nan=False)] = 0.3

    @model_validator(mode="after")
    def _ordered(self):
        if self.half_turning_deg >= self.under_turning_deg:
            raise ValueError("half_turning_deg must be smaller than under_turning_deg")
        return self


class ReportCfg(Strict):
    """The run report (mpsfloe.report): snapshot frames at frame_times_s of the window
    view_x_m x view_y_m (default: the domain), an animation of at most
    animation_max_frames frames, and the paper's result beside this run's."""
    frame_times_s: list[Annotated[float, Field(strict=True, ge=0, allow_inf_nan=False)]] = []
    view_x_m: Point | None = None
    view_y_m: Point | None = None
    animation_max_frames: Annotated[int, Field(strict=True, ge=2, le=2000)] = 150
    paper_modes: list[Literal[MODE_NAMES]] = []
    paper_result: StrictStr = ""


class Rectangle(Strict):
    type: Literal["rectangle"]
    name: StrictStr = ""
    x_min_m: Finite
    x_max_m: Finite
    y_min_m: Finite
    y_max_m: Finite

    @model_validator(mode="after")
    def _ordered(self):
        if self.x_max_m <= self.x_min_m or self.y_max_m <= self.y_min_m:
            raise ValueError("needs x_min_m < x_max_m and y_min_m < y_max_m")
        return self

    def bbox(self):
        return self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m


class Polygon(Strict):
    type: Literal["polygon"]
    name: StrictStr = ""
    vertices_m: Annotated[list[Point], Field(min_length=3)]

    @model_validator(mode="after")
    def _area(self):
        xs = [v[0] for v in self.vertices_m]
        ys = [v[1] for v in self.vertices_m]
        area = 0.5 * abs(sum(xs[i] * ys[i - 1] - xs[i - 1] * ys[i] for i in range(len(xs))))
        if area <= 0:
            raise ValueError("polygon has zero area")
        return self

    def bbox(self):
        xs = [v[0] for v in self.vertices_m]
        ys = [v[1] for v in self.vertices_m]
        return min(xs), max(xs), min(ys), max(ys)


CIRCLE_VERTICES = 72   # a circle is built as a regular polygon of this many vertices


def circle_vertices(center_m, radius_m: float, n: int = CIRCLE_VERTICES) -> list[tuple[float, float]]:
    """The vertices of the regular n-gon inscribed in a circle (counterclockwise)."""
    return [(center_m[0] + radius_m * math.cos(2 * math.pi * k / n),
             center_m[1] + radius_m * math.sin(2 * math.pi * k / n)) for k in range(n)]


class Circle(Polygon):
    """A circle (a pile's section, a round solid): center_m and radius_m; built as the regular
    polygon of CIRCLE_VERTICES vertices inscribed in it (vertices_m, filled in; case.json
    records it)."""
    type: Literal["circle"]
    center_m: Point
    radius_m: Positive

    @model_validator(mode="before")
    @classmethod
    def _vertices(cls, data):
        if isinstance(data, dict) and isinstance(data.get("radius_m"), (int, float)) and \
                isinstance(data.get("center_m"), (list, tuple)) and len(data["center_m"]) == 2:
            data = {**data, "vertices_m": circle_vertices(data["center_m"], float(data["radius_m"]))}
        return data


class Tank(Rectangle):
    """An open-top tank: walls on the left, right and bottom of the inner box
    x_min_m..x_max_m, y_min_m..y_max_m (y_max_m is the top of its side walls)."""
    type: Literal["tank"]


class BodyCfg(Strict):
    """A floating rigid body: a rectangle (length x thickness about its centre, turned
    by angle_deg), a circle (diameter_m about center_m: a log) or a polygon (vertices_m, in
    the domain's frame). Give either
    specific_gravity or density_kg_m3. `count` > 1 repeats it every `pitch_m`. held: the body
    is held where it is placed (its velocity stays zero, contact cannot move it), and
    bodies.csv gives the fluid force and torque on it (a fixed obstacle's load)."""
    name: StrictStr = ""
    shape: Literal["rectangle", "polygon", "circle"] = "rectangle"
    length_m: Positive | None = None
    thickness_m: Positive | None = None
    diameter_m: Positive | None = None
    center_m: Point | None = None
    vertices_m: Annotated[list[Point], Field(min_length=3)] | None = None
    angle_deg: Finite = 0.0
    velocity_m_s: Point = (0.0, 0.0)
    omega_rad_s: Finite = 0.0
    specific_gravity: Positive | None = None
    density_kg_m3: Positive | None = None
    count: Annotated[int, Field(strict=True, ge=1, le=100000)] = 1
    pitch_m: Point = (0.0, 0.0)
    held: StrictBool = False

    @model_validator(mode="after")
    def _complete(self):
        needs = {"rectangle": ("length_m", "thickness_m", "center_m"), "circle": ("diameter_m", "center_m"),
                 "polygon": ("vertices_m",)}[self.shape]
        missing = [k for k in needs if getattr(self, k) is None]
        if missing:
            raise ValueError(f"a {self.shape} body needs {', '.join(missing)}")
        extra = [k for k in ("length_m", "thickness_m", "diameter_m", "vertices_m")
                 if k not in needs and getattr(self, k) is not None]
        if extra:
            raise ValueError(f"{', '.join(extra)} do not belong to shape = \"{self.shape}\"")
        if (self.specific_gravity is None) == (self.density_kg_m3 is None):
            raise ValueError("give exactly one of specific_gravity and density_kg_m3")
        if self.count > 1 and self.pitch_m == (0.0, 0.0):
            raise ValueError("count > 1 needs a non-zero pitch_m")
        return self


class BodiesCfg(Strict):
    """Options of the floating-body module. contact: "rigid" adds body-level contact
    (bodies.RigidBodies.resolve_contacts) at contact_distance_d spacings between the
    particles of two bodies or a body and a wall; "particles" leaves contact to the
    pressure and the particle collision model alone (the seed). contact_friction: Coulomb's
    coefficient mu between bodies and between a body and a wall (0: frictionless).
    contact_stage: "after_pressure" resolves the rigid contact once, at the step's end;
    "before_and_after_pressure" also on the bodies' provisional rigid state before the
    pressure solve, so the PPE sees the bodies apart and a blow is taken by the contact
    (logged in contacts.csv), not by the pressure of the bodies' own particles (step.py)."""
    rigid_update: Literal["rotate", "seed"] = "rotate"
    fluid_clearance_d: Annotated[float, Field(strict=True, gt=0, le=2)] = 0.75
    contact: Literal["rigid", "particles"] = "rigid"
    contact_distance_d: Annotated[float, Field(strict=True, gt=0, le=2)] = 1.0
    contact_restitution: Annotated[float, Field(strict=True, ge=0, le=1)] = 0.2
    contact_friction: Annotated[float, Field(strict=True, ge=0, le=2, allow_inf_nan=False)] = 0.0
    contact_stage: Literal["after_pressure", "before_and_after_pressure"] = "after_pressure"


class WavemakerCfg(Strict):
    """A piston wavemaker: a vertical wall (wall and dummy rows) whose face is at x_m at
    rest and moves by xi(t). wave: "solitary" (Goring 1978; height_m), "cnoidal" (one
    wave of cnoidal form; height_m, period_s), "regular" (linear waves through Biesel's
    transfer function; height_m, period_s, ramp_periods), "elevation" (a CSV file of
    time_s, eta_m: the target elevation at the paddle, made by the paddle through theory
    "linear"/"auto" or "long_wave"), "timeseries" (a CSV file of
    time_s, displacement_m), or "still" (the paddle stays put). depth_m is the still-water
    depth at the paddle; the wave starts at start_time_s. theory (solitary and cnoidal):
    "long_wave" (Goring's law, the velocity uniform over the depth), "linear" (every
    frequency of the target through the piston transfer function of its own kh; waves.py
    eq. L1) or "auto" (solitary: long_wave; cnoidal: long_wave below kh = 0.5, else linear).
    For regular waves theory "long_wave" makes a train of cnoidal waves of height_m and
    period_s by Goring's law (waves.py eq. G2: for shallow water, where a sinusoidal
    paddle's wave is not the asked one); "auto" and "linear" give Biesel's sinusoid.
    order (regular waves): 1 (linear) or 2 (a second-order correction, so that no free
    second harmonic travels down the tank), by second_order_theory "full" (the
    second-order problem with the evanescent modes, Schaffer 1996; waves.py eq. W4) or
    "long_wave" (Madsen 1971, eq. M1, which falls short beyond kh ~ 0.5). target_x_m: height_m
    is asked for there, not at the paddle; the paddle is driven for paddle_height_m, which
    a run finds before it starts (mpsfloe.wave_target) by target_method "calibration"
    (short runs of the case, at most calibration_runs, until the height at target_x_m is
    within calibration_tolerance of height_m) or "shoaling" (linear shoaling over the
    still-water depths); give paddle_height_m to skip that. absorption: the paddle
    also absorbs the waves that come back to it (waves.py eq. A1), from the surface it
    measures at its face, low-passed over absorption_filter_s; absorption_drift_s is the
    time constant of its drift correction (waves.py eq. A2; None: 10 periods for regular
    waves, none for the others, whose water leaves through the paddle; 0: none)."""
    x_m: Finite
    y_min_m: Finite
    y_max_m: Finite
    depth_m: Positive
    wave: Literal["solitary", "cnoidal", "regular", "timeseries", "elevation", "still"]
    height_m: Positive | None = None
    period_s: Positive | None = None
    ramp_periods: Annotated[float, Field(strict=True, ge=0)] = 2.0
    theory: Literal["auto", "long_wave", "linear"] = "auto"
    order: Literal[1, 2] = 1
    second_order_theory: Literal["full", "long_wave"] = "full"
    target_x_m: Finite | None = None
    target_method: Literal["calibration", "shoaling"] = "calibration"
    calibration_runs: Annotated[int, Field(strict=True, ge=1, le=10)] = 3
    calibration_tolerance: Annotated[float, Field(strict=True, gt=0, lt=0.5, allow_inf_nan=False)] = 0.02
    paddle_height_m: Positive | None = None
    file: StrictStr | None = None
    start_time_s: NonNegative = 0.0
    absorption: StrictBool = False
    absorption_filter_s: Annotated[float, Field(strict=True, gt=0, le=1, allow_inf_nan=False)] = 0.01
    absorption_drift_s: NonNegative | None = None

    @model_validator(mode="after")
    def _complete(self):
        if self.y_max_m <= self.y_min_m:
            raise ValueError("y_max_m must be larger than y_min_m")
        need = {"solitary": ("height_m",), "cnoidal": ("height_m", "period_s"),
                "regular": ("height_m", "period_s"), "timeseries": ("file",), "elevation": ("file",), "still": ()}[self.wave]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"wave = \"{self.wave}\" needs {', '.join(missing)}")
        if self.target_x_m is not None and self.wave not in ("solitary", "cnoidal", "regular"):
            raise ValueError(f"target_x_m needs a wave of a given height (solitary, cnoidal or regular), "
                             f"not \"{self.wave}\"")
        if self.target_x_m is not None and self.target_x_m <= self.x_m:
            raise ValueError(f"target_x_m = {self.target_x_m:g} m lies behind the paddle's face (x_m = {self.x_m:g} m)")
        if self.order == 2 and self.wave != "regular":
            raise ValueError(f"order = 2 is for wave = \"regular\", not \"{self.wave}\"")
        if self.order == 2 and self.theory == "long_wave":
            raise ValueError("order = 2 is for regular waves by linear theory; theory = \"long_wave\" makes "
                             "them a cnoidal train by Goring's law, whose harmonics it already holds")
        if self.depth_m > self.y_max_m - self.y_min_m:
            raise ValueError("depth_m is deeper than the paddle is high (y_max_m - y_min_m)")
        return self


class InflowCfg(Strict):
    """A soluble moving wall (Gotoh et al. 2001): a block of `rows` wall rows behind the
    section x_m, spanning y_min_m to y_min_m + depth_m, advancing at velocity_m_s (uniform)
    or at the speeds of `profile` ([[y_m, u_m_s], ...], interpolated in y). Its particles
    turn into fluid as they cross x_m; new rows are added behind it. closed_above puts a
    fixed wall over the block, up to the domain's top, so water cannot flow back over it."""
    x_m: Finite
    y_min_m: Finite
    depth_m: Positive
    velocity_m_s: Positive | None = None
    profile: Annotated[list[tuple[Finite, Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)]]],
                       Field(min_length=2)] | None = None
    rows: Annotated[int, Field(strict=True, ge=2, le=20)] | None = None
    closed_above: StrictBool = True

    @model_validator(mode="after")
    def _one_velocity(self):
        if (self.velocity_m_s is None) == (self.profile is None):
            raise ValueError("give exactly one of velocity_m_s and profile")
        if self.profile is not None and any(b[0] <= a[0] for a, b in zip(self.profile, self.profile[1:])):
            raise ValueError("profile heights y_m must increase")
        return self


class WeirCfg(Strict):
    """An overflow weir that holds the depth at any inflow: the crest (y_max_m) of the
    rectangle solid named `solid`, and the top of each sink named in `sinks` (the spill
    behind it), are put where `law` makes the weir pass the inflow's discharge q (U times
    inflow.depth_m, or the profile's integral) with the water upstream at inflow.y_min_m +
    inflow.depth_m (mpsfloe.hydraulics.weir_crest_m), rounded to the nearest multiple of the
    spacing (a solid's faces lie on them: at d = 1 cm the depth moves by at most the law's
    head change over 5 mm of crest). law: "sharp_crested" (Rehbock's law, for a crest short
    against the head) or "broad_crested" (critical depth on a long crest). The crest given
    in the solid is replaced; case.json records the one used."""
    solid: StrictStr
    sinks: list[StrictStr] = []
    law: Literal["sharp_crested", "broad_crested"] = "sharp_crested"


class DampingZoneCfg(Strict):
    """A passive absorbing beach (a damping zone): over x between x_start_m (no damping)
    and x_end_m (full damping; on either side of x_start_m), fluid velocities decay as
    du/dt = -strength_1_s s^2 u, with s the fraction of the way from x_start_m to x_end_m
    (beyond x_end_m, s = 1). Waves entering it are absorbed instead of reflected."""
    name: StrictStr = ""
    x_start_m: Finite
    x_end_m: Finite
    strength_1_s: Annotated[float, Field(strict=True, gt=0, le=1000, allow_inf_nan=False)] = 10.0

    @model_validator(mode="after")
    def _length(self):
        if self.x_start_m == self.x_end_m:
            raise ValueError("x_end_m must differ from x_start_m")
        return self


class GaugeCfg(Strict):
    """A gauge at x_m: free-surface elevation and discharge there; with y_m, also the
    pressure at (x_m, y_m)."""
    name: StrictStr = ""
    x_m: Finite
    y_m: Finite | None = None


class PressureLineCfg(Strict):
    """The pressure along a straight line from start_m to end_m (a plate's underside, a wall's
    face), at `points` points evenly spaced on it, ends included (0: one a spacing), sampled
    as the loads are (output.body_interval_s): pressure_lines.csv and a space-time picture in
    the report. Each point's pressure is a pressure probe's (gauges.point_pressure)."""
    name: StrictStr
    start_m: Point
    end_m: Point
    points: Annotated[int, Field(strict=True, ge=0)] = 0


class FluidRectangle(Rectangle):
    """A rectangle of water; velocity_m_s is its initial velocity."""
    velocity_m_s: Point = (0.0, 0.0)


class FluidPolygon(Polygon):
    """A polygon of water; velocity_m_s is its initial velocity."""
    velocity_m_s: Point = (0.0, 0.0)


Region = Annotated[Union[Rectangle, Polygon], Field(discriminator="type")]
FluidRegion = Annotated[Union[FluidRectangle, FluidPolygon], Field(discriminator="type")]
Solid = Annotated[Union[Rectangle, Polygon, Circle, Tank], Field(discriminator="type")]


class Case(Strict):
    case: CaseInfo
    domain: Domain
    particles: ParticlesCfg
    fluid: FluidCfg = FluidCfg()
    mps: MPSCfg = MPSCfg()
    solver: SolverCfg = SolverCfg()
    time: TimeCfg
    output: OutputCfg = OutputCfg()
    fluid_regions: Annotated[list[FluidRegion], Field(min_length=1)]
    solids: list[Solid] = []
    bodies: list[BodyCfg] = []
    body_model: BodiesCfg = BodiesCfg()
    wavemaker: WavemakerCfg | None = None
    inflow: InflowCfg | None = None
    weir: WeirCfg | None = None
    sinks: list[Region] = []
    damping_zones: list[DampingZoneCfg] = []
    gauges: list[GaugeCfg] = []
    pressure_lines: list[PressureLineCfg] = []
    checkpoint: CheckpointCfg = CheckpointCfg()
    watchdog: WatchdogCfg = WatchdogCfg()
    analysis: AnalysisCfg = AnalysisCfg()
    report: ReportCfg = ReportCfg()

    @model_validator(mode="after")
    def _weir_crest(self):
        """[weir]: the crest and the spill's top from the inflow's discharge (WeirCfg)."""
        if self.weir is None:
            return self
        from mpsfloe.hydraulics import weir_crest_m
        w = self.weir
        if self.inflow is None:
            raise ValueError("[weir] sets the crest from the inflow's discharge: the case has no [inflow]")
        solids = {s.name: s for s in self.solids}
        if w.solid not in solids or solids[w.solid].type != "rectangle":
            names = ", ".join(f"'{n}'" for n in solids) or "none"
            raise ValueError(f"weir.solid '{w.solid}' is not a rectangle solid of the case (solids: {names})")
        sinks = {s.name for s in self.sinks}
        missing = [n for n in w.sinks if n not in sinks]
        if missing:
            raise ValueError(f"weir.sinks: no sink named {', '.join(repr(n) for n in missing)}")
        inflow = self.inflow
        if inflow.velocity_m_s is not None:
            q = inflow.velocity_m_s * inflow.depth_m
        else:   # the profile as the inflow reads it: interpolated in y, held beyond its ends
            y = np.linspace(inflow.y_min_m, inflow.y_min_m + inflow.depth_m, 401)
            ys, us = np.array(inflow.profile).T
            q = float(np.trapezoid(np.interp(y, ys, us), y))
        bed = solids[w.solid].y_min_m
        law_crest = weir_crest_m(w.law, q, inflow.y_min_m, inflow.depth_m, self.fluid.gravity_m_s2)
        d = self.particles.spacing_m
        crest = round(round(law_crest / d) * d, 12)   # the nearest face of the lattice (solid faces lie there)
        if not bed < crest < inflow.y_min_m + inflow.depth_m:
            raise ValueError(f"[weir]: the {w.law} law puts the crest at {crest:.4f} m, not above the weir's "
                             f"foot ({bed:g} m): the discharge {q:.4g} m^2/s is too large for this depth")
        return self.model_copy(update={
            "solids": [s.model_copy(update={"y_max_m": crest}) if s.name == w.solid else s for s in self.solids],
            "sinks": [s.model_copy(update={"y_max_m": crest}) if s.name in w.sinks else s for s in self.sinks]})

    @model_validator(mode="after")
    def _integrator(self):
        """time.integrator "auto": the verlet step under the free_surface preset, else euler."""
        if self.time.integrator != "auto":
            return self
        chosen = "verlet" if self.mps.scheme == "free_surface" else "euler"
        return self.model_copy(update={"time": self.time.model_copy(update={"integrator": chosen})})

    @model_validator(mode="after")
    def _consistent(self):
        problem = case_problem(self)
        if problem is not None:
            raise ValueError(problem)
        return self

    @property
    def fluid_arrangement(self) -> str:
        """particles.arrangement with "auto" resolved: "hexagonal" under the gradients
        whose pair force repels in proportion to the pressure, else "square"."""
        if self.particles.arrangement != "auto":
            return self.particles.arrangement
        return "hexagonal" if self.mps.gradient in ("antisymmetric", "split") else "square"

    @property
    def inflow_rows(self) -> int:
        """Rows of the inflow block: a full Laplacian neighbourhood, plus the two rows a
        layer may be short of between rebuilds."""
        if self.inflow is not None and self.inflow.rows is not None:
            return self.inflow.rows
        return int(math.ceil(self.mps.radius_laplacian_d)) + 2

    @property
    def wall_margin_m(self) -> float:
        """Thickness of wall + dummy rows, the band outside the domain walls may use."""
        return (self.particles.wall_rows + self.particles.dummy_rows) * self.particles.spacing_m
