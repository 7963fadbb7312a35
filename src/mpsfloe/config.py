"""Case files: a typed, validated schema with units in the key names.

A case is a TOML file (see cases/*.toml). Unknown keys are rejected, physical
ranges are checked, and every problem is reported as a CaseError whose message
names the file, the key and what is wrong.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictStr, ValidationError, model_validator

BUILTIN_DIR = Path(__file__).parent / "cases"
MAX_LATTICE_POINTS = 2.0e7


class CaseError(ValueError):
    """A case file is unreadable or invalid; the message is meant for the user."""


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
      still water, 0.01 d about 1 cm/s (docs/ensembles.md), far from small."""
    spacing_m: Positive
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


class MPSCfg(Strict):
    """Model choices. collision, surface, source_term, laplacian and gradient name stages
    of the scheme (scheme.py: STAGES lists the names each accepts); `scheme` is a preset
    of them (scheme.PRESETS), and a stage named in the case file overrides its preset."""
    scheme: Literal["standard", "refined"] = "standard"
    radius_number_density_d: Annotated[float, Field(strict=True, gt=1, le=6, allow_inf_nan=False)] = 2.1
    radius_laplacian_d: Annotated[float, Field(strict=True, gt=1, le=6, allow_inf_nan=False)] = 3.1
    surface: StrictStr = "threshold"
    surface_threshold: Annotated[float, Field(strict=True, gt=0, lt=1)] = 0.97
    source_term: StrictStr = "density"
    laplacian: StrictStr = "standard"
    wall_pressure: Literal["hydrostatic", "reference"] = "hydrostatic"
    pressure_relaxation: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.2
    compressibility_1_Pa: Annotated[float, Field(strict=True, ge=0, le=1e-6)] = 0.45e-9
    negative_pressure: Literal["clamp", "keep"] = "clamp"
    gradient: StrictStr = "min_pressure"
    gradient_correction: Literal["none", "matrix"] = "none"
    collision: StrictStr = "standard"
    collision_distance_d: Annotated[float, Field(strict=True, gt=0, lt=1)] = 0.5
    restitution: Annotated[float, Field(strict=True, ge=0, le=1)] = 0.2

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        from mpsfloe.scheme import PRESETS   # here: scheme.py imports this module
        if isinstance(data, dict) and data.get("scheme", "standard") in PRESETS:
            data = {**PRESETS[data.get("scheme", "standard")], **data}
        return data

    @model_validator(mode="after")
    def _registered_stages(self):
        from mpsfloe.scheme import stage_names   # here: scheme.py imports this module
        for key in ("collision", "surface", "source_term", "laplacian", "gradient"):
            names = stage_names(key)
            if getattr(self, key) not in names:
                raise ValueError(f"mps.{key} = {getattr(self, key)!r} is not a known stage; "
                                 f"choose one of {', '.join(repr(n) for n in names)}")
        return self


class SolverCfg(Strict):
    method: Literal["cg_amg", "cg_jacobi", "direct"] = "cg_amg"
    relative_tolerance: Annotated[float, Field(strict=True, gt=0, lt=1)] = 1.0e-5
    max_iterations: Annotated[int, Field(strict=True, ge=1)] = 2000


class TimeCfg(Strict):
    end_time_s: Positive
    courant: Annotated[float, Field(strict=True, gt=0, le=1)] = 0.2
    max_dt_s: Positive = 1.0e-3
    fixed_dt_s: Positive | None = None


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


MODE_NAMES = ("under-turning", "half-turning", "sliding", "not submerged", "carried over")


class AnalysisCfg(Strict):
    """Floe analysis (mpsfloe.analysis): the structure is the rectangle solid named
    `structure`; flow_direction is +1 when the flow or the waves go towards +x. A floe
    whose peak rotation before submergence is at least under_turning_deg is
    under-turning, at least half_turning_deg half-turning, else sliding."""
    structure: StrictStr = "structure"
    flow_direction: Literal[1, -1] = 1
    under_turning_deg: Annotated[float, Field(strict=True, gt=0, le=360, allow_inf_nan=False)] = 150.0
    half_turning_deg: Annotated[float, Field(strict=True, gt=0, le=360, allow_inf_nan=False)] = 30.0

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


class Tank(Rectangle):
    """An open-top tank: walls on the left, right and bottom of the inner box
    x_min_m..x_max_m, y_min_m..y_max_m (y_max_m is the top of its side walls)."""
    type: Literal["tank"]


class BodyCfg(Strict):
    """A floating rigid body: a rectangle (length x thickness about its centre, turned
    by angle_deg) or a polygon (vertices_m, in the domain's frame). Give either
    specific_gravity or density_kg_m3. `count` > 1 repeats it every `pitch_m`."""
    name: StrictStr = ""
    shape: Literal["rectangle", "polygon"] = "rectangle"
    length_m: Positive | None = None
    thickness_m: Positive | None = None
    center_m: Point | None = None
    vertices_m: Annotated[list[Point], Field(min_length=3)] | None = None
    angle_deg: Finite = 0.0
    velocity_m_s: Point = (0.0, 0.0)
    omega_rad_s: Finite = 0.0
    specific_gravity: Positive | None = None
    density_kg_m3: Positive | None = None
    count: Annotated[int, Field(strict=True, ge=1, le=100000)] = 1
    pitch_m: Point = (0.0, 0.0)

    @model_validator(mode="after")
    def _complete(self):
        if self.shape == "rectangle":
            missing = [k for k in ("length_m", "thickness_m", "center_m") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"a rectangle body needs {', '.join(missing)}")
            if self.vertices_m is not None:
                raise ValueError("vertices_m belongs to shape = \"polygon\"")
        else:
            if self.vertices_m is None:
                raise ValueError("a polygon body needs vertices_m")
        if (self.specific_gravity is None) == (self.density_kg_m3 is None):
            raise ValueError("give exactly one of specific_gravity and density_kg_m3")
        if self.count > 1 and self.pitch_m == (0.0, 0.0):
            raise ValueError("count > 1 needs a non-zero pitch_m")
        return self


class BodiesCfg(Strict):
    """Options of the floating-body module. contact: "rigid" adds body-level contact
    (bodies.RigidBodies.resolve_contacts) at contact_distance_d spacings between the
    particles of two bodies or a body and a wall; "particles" leaves contact to the
    pressure and the particle collision model alone (the seed)."""
    rigid_update: Literal["rotate", "seed"] = "rotate"
    fluid_clearance_d: Annotated[float, Field(strict=True, gt=0, le=2)] = 0.75
    contact: Literal["rigid", "particles"] = "rigid"
    contact_distance_d: Annotated[float, Field(strict=True, gt=0, le=2)] = 1.0
    contact_restitution: Annotated[float, Field(strict=True, ge=0, le=1)] = 0.2


class WavemakerCfg(Strict):
    """A piston wavemaker: a vertical wall (wall and dummy rows) whose face is at x_m at
    rest and moves by xi(t). wave: "solitary" (Goring 1978; height_m), "cnoidal" (one
    wave of cnoidal form; height_m, period_s), "regular" (linear waves through Biesel's
    transfer function; height_m, period_s, ramp_periods), "timeseries" (a CSV file of
    time_s, displacement_m), or "still" (the paddle stays put). depth_m is the still-water
    depth at the paddle; the wave starts at start_time_s."""
    x_m: Finite
    y_min_m: Finite
    y_max_m: Finite
    depth_m: Positive
    wave: Literal["solitary", "cnoidal", "regular", "timeseries", "still"]
    height_m: Positive | None = None
    period_s: Positive | None = None
    ramp_periods: Annotated[float, Field(strict=True, ge=0)] = 2.0
    file: StrictStr | None = None
    start_time_s: NonNegative = 0.0

    @model_validator(mode="after")
    def _complete(self):
        if self.y_max_m <= self.y_min_m:
            raise ValueError("y_max_m must be larger than y_min_m")
        need = {"solitary": ("height_m",), "cnoidal": ("height_m", "period_s"),
                "regular": ("height_m", "period_s"), "timeseries": ("file",), "still": ()}[self.wave]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"wave = \"{self.wave}\" needs {', '.join(missing)}")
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


class GaugeCfg(Strict):
    """A gauge at x_m: free-surface elevation and discharge there; with y_m, also the
    pressure at (x_m, y_m)."""
    name: StrictStr = ""
    x_m: Finite
    y_m: Finite | None = None


class FluidRectangle(Rectangle):
    """A rectangle of water; velocity_m_s is its initial velocity."""
    velocity_m_s: Point = (0.0, 0.0)


class FluidPolygon(Polygon):
    """A polygon of water; velocity_m_s is its initial velocity."""
    velocity_m_s: Point = (0.0, 0.0)


Region = Annotated[Union[Rectangle, Polygon], Field(discriminator="type")]
FluidRegion = Annotated[Union[FluidRectangle, FluidPolygon], Field(discriminator="type")]
Solid = Annotated[Union[Rectangle, Polygon, Tank], Field(discriminator="type")]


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
    sinks: list[Region] = []
    gauges: list[GaugeCfg] = []
    checkpoint: CheckpointCfg = CheckpointCfg()
    watchdog: WatchdogCfg = WatchdogCfg()
    analysis: AnalysisCfg = AnalysisCfg()
    report: ReportCfg = ReportCfg()

    @model_validator(mode="after")
    def _inside(self):
        d = self.domain
        eps = 1e-9
        for k, r in enumerate(self.fluid_regions):
            x0, x1, y0, y1 = r.bbox()
            if x0 < d.x_min_m - eps or x1 > d.x_max_m + eps or y0 < d.y_min_m - eps or y1 > d.y_max_m + eps:
                raise ValueError(f"fluid_regions.{k} ({r.name or r.type}) lies outside the domain")
        margin = self.wall_margin_m
        for k, s in enumerate(self.solids):
            x0, x1, y0, y1 = s.bbox()
            if isinstance(s, Tank):
                x0, x1, y0 = x0 - margin, x1 + margin, y0 - margin
            if (x0 < d.x_min_m - margin - eps or x1 > d.x_max_m + margin + eps
                    or y0 < d.y_min_m - margin - eps or y1 > d.y_max_m + margin + eps):
                raise ValueError(f"solids.{k} ({s.name or s.type}) lies outside the domain "
                                 f"and its wall margin of {margin:g} m")
        for k, b in enumerate(self.bodies):
            for x, y in body_outline_points(b):
                if not (d.x_min_m - eps <= x <= d.x_max_m + eps and d.y_min_m - eps <= y <= d.y_max_m + eps):
                    raise ValueError(f"bodies.{k} ({b.name or 'body'}) lies outside the domain")
        for k, r in enumerate(self.sinks):
            x0, x1, y0, y1 = r.bbox()
            if x0 < d.x_min_m - eps or x1 > d.x_max_m + eps or y0 < d.y_min_m - eps or y1 > d.y_max_m + eps:
                raise ValueError(f"sinks.{k} ({r.name or r.type}) lies outside the domain")
        for k, g in enumerate(self.gauges):
            if not d.x_min_m <= g.x_m <= d.x_max_m or (g.y_m is not None and not d.y_min_m <= g.y_m <= d.y_max_m):
                raise ValueError(f"gauges.{k} ({g.name or 'gauge'}) lies outside the domain")
        w = self.wavemaker
        if w is not None:
            if not d.x_min_m < w.x_m < d.x_max_m:
                raise ValueError("wavemaker.x_m lies outside the domain")
            if w.y_min_m < d.y_min_m - eps or w.y_max_m > d.y_max_m + eps:
                raise ValueError("the wavemaker (y_min_m to y_max_m) reaches outside the domain")
        inf = self.inflow
        if inf is not None:
            rows = inf.rows or self.inflow_rows
            if inf.x_m - rows * self.particles.spacing_m < d.x_min_m - eps or inf.x_m > d.x_max_m:
                raise ValueError(f"the inflow block ({rows} rows behind inflow.x_m) reaches outside "
                                 "the domain: move inflow.x_m downstream or the domain's x_min_m upstream")
            if inf.y_min_m < d.y_min_m - eps or inf.y_min_m + inf.depth_m > d.y_max_m + eps:
                raise ValueError("the inflow (y_min_m to y_min_m + depth_m) reaches outside the domain")
            if inf.profile is not None and (inf.profile[0][0] > inf.y_min_m + eps
                                            or inf.profile[-1][0] < inf.y_min_m + inf.depth_m - eps):
                raise ValueError("inflow.profile must span y_min_m to y_min_m + depth_m")
        if self.output.body_interval_s > 0.01 + 1e-12 and self.bodies:
            raise ValueError("output.body_interval_s must be at most 0.01 s (100 samples per second)")
        if self.mps.radius_laplacian_d < self.mps.radius_number_density_d:
            raise ValueError("mps.radius_laplacian_d must be at least mps.radius_number_density_d")
        spacing = self.particles.spacing_m
        width, height = d.x_max_m - d.x_min_m, d.y_max_m - d.y_min_m
        if min(width, height) / spacing < 4:
            raise ValueError(f"particles.spacing_m = {spacing:g} m is too coarse for a "
                             f"{width:g} m x {height:g} m domain")
        lattice_points = (width / spacing + 20) * (height / spacing + 20)
        if lattice_points > MAX_LATTICE_POINTS:
            raise ValueError(f"particles.spacing_m = {spacing:g} m is too fine: the domain would hold "
                             f"{lattice_points:.2g} lattice points (limit {MAX_LATTICE_POINTS:.0e})")
        rows = self.particles.wall_rows + self.particles.dummy_rows
        if rows <= self.mps.radius_laplacian_d - 1.0:
            raise ValueError(f"particles.wall_rows + particles.dummy_rows = {rows} is thinner than the "
                             f"Laplacian radius ({self.mps.radius_laplacian_d:g} d): walls need more rows")
        return self

    @property
    def inflow_rows(self) -> int:
        """Rows of the inflow block: a full Laplacian neighbourhood, plus the two rows a
        layer may be short of between rebuilds."""
        if self.inflow is not None and self.inflow.rows is not None:
            return self.inflow.rows
        import math
        return int(math.ceil(self.mps.radius_laplacian_d)) + 2

    @property
    def wall_margin_m(self) -> float:
        """Thickness of wall + dummy rows, the band outside the domain walls may use."""
        return (self.particles.wall_rows + self.particles.dummy_rows) * self.particles.spacing_m


def body_outline_points(b: BodyCfg):
    """Corner points of every copy of a body (for the domain check)."""
    import numpy as np
    if b.shape == "rectangle":
        hl, ht = b.length_m / 2, b.thickness_m / 2
        a = np.deg2rad(b.angle_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        pts = np.array([[-hl, -ht], [hl, -ht], [hl, ht], [-hl, ht]]) @ rot.T + np.asarray(b.center_m)
    else:
        pts = np.asarray(b.vertices_m, dtype=float)
    out = []
    for c in range(b.count):
        out.extend((pts + c * np.asarray(b.pitch_m)).tolist())
    return out


# ------------------------------------------------------------------ loading

def builtin_cases() -> dict[str, Path]:
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.toml"))}


def resolve_case_path(name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise CaseError(f"case file '{p}' does not exist")
        return p
    cases = builtin_cases()
    if name_or_path in cases:
        return cases[name_or_path]
    raise CaseError(f"'{name_or_path}' is neither a case file nor a built-in case "
                    f"(built-in: {', '.join(cases)})")


def parse_override(text: str) -> tuple[list[str], Any]:
    """'a.b.c=VALUE' -> (['a','b','c'], value); VALUE is read as TOML, else as a string."""
    if "=" not in text:
        raise CaseError(f"--set '{text}': expected KEY.PATH=VALUE")
    key, raw = text.split("=", 1)
    path = [k for k in key.strip().split(".") if k]
    if not path:
        raise CaseError(f"--set '{text}': empty key")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def apply_override(data: dict, path: list[str], value: Any, label: str) -> None:
    node: Any = data
    for k, key in enumerate(path[:-1]):
        nxt = node[int(key)] if isinstance(node, list) and key.isdigit() and int(key) < len(node) else (
            node.get(key) if isinstance(node, dict) else None)
        if nxt is None:
            if isinstance(node, dict):
                nxt = node.setdefault(key, {})
            else:
                raise CaseError(f"--set {label}: no entry '{'.'.join(path[:k + 1])}'")
        node = nxt
    last = path[-1]
    if isinstance(node, list):
        if not (last.isdigit() and int(last) < len(node)):
            raise CaseError(f"--set {label}: no entry '{'.'.join(path)}'")
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise CaseError(f"--set {label}: '{'.'.join(path[:-1])}' is not a table")


def _describe(err: dict) -> str:
    loc = ".".join(str(p) for p in err["loc"] if not (isinstance(p, str) and p in
                                                      ("rectangle", "polygon", "tank")))
    kind = err["type"]
    if kind == "missing":
        what = "is missing" if "." in loc else "section is missing"
        return f"'{loc}' {what}"
    if kind == "extra_forbidden":
        return f"unknown key '{loc}'"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return f"'{loc}': {msg}" if loc else msg


def validate_case(data: dict, source: str) -> Case:
    try:
        return Case.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        first = _describe(errors[0])
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        raise CaseError(f"case file '{source}': {first}{more}") from None


def apply_overrides(data: dict, overrides: list[str]) -> None:
    """Apply --set KEY.PATH=VALUE items to a case dict, in order."""
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, keys, value, text)


def load_case_data(data: dict, source: str, overrides: list[str] = ()) -> Case:
    """Validate a case given as a dict (e.g. a run's case.json), after overrides."""
    apply_overrides(data, overrides)
    return validate_case(data, source)


def load_case(name_or_path: str, overrides: list[str] = ()) -> tuple[Case, dict]:
    """Read, override and validate a case. Returns (case, the raw dict as run)."""
    path = resolve_case_path(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case file '{path}': not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(f"case file '{path}': cannot be read: {exc}") from None
    apply_overrides(data, overrides)
    wave_file = data.get("wavemaker", {}).get("file") if isinstance(data.get("wavemaker"), dict) else None
    if isinstance(wave_file, str) and not Path(wave_file).is_absolute():
        data["wavemaker"]["file"] = str((path.parent / wave_file).resolve())  # relative to the case file
    return validate_case(data, str(path)), data
