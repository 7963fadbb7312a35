"""The validation of a case: the checks that span sections, and the user's messages.

Each check is a small pure function of the case that returns the first problem it
finds as one sentence naming the key, or None. Case (schema.py) runs them all after
its sections have validated themselves; `validate_case` turns every failure, of a
section or of a check, into one CaseError naming the file, the key and what is wrong.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mpsfloe.config.schema import BodyCfg, Case

MAX_LATTICE_POINTS = 2.0e7
EPS_M = 1e-9


class CaseError(ValueError):
    """A case file is unreadable or invalid; the message is meant for the user."""


def _outside(bbox, d, margin_m: float = 0.0) -> bool:
    x0, x1, y0, y1 = bbox
    return (x0 < d.x_min_m - margin_m - EPS_M or x1 > d.x_max_m + margin_m + EPS_M
            or y0 < d.y_min_m - margin_m - EPS_M or y1 > d.y_max_m + margin_m + EPS_M)


def body_outline_points(b: BodyCfg) -> list[list[float]]:
    """Corner points of every copy of a body (for the domain check)."""
    if b.shape == "rectangle":
        hl, ht = b.length_m / 2, b.thickness_m / 2
        a = np.deg2rad(b.angle_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        pts = np.array([[-hl, -ht], [hl, -ht], [hl, ht], [-hl, ht]]) @ rot.T + np.asarray(b.center_m)
    elif b.shape == "circle":
        r = b.diameter_m / 2
        pts = np.asarray(b.center_m) + np.array([[-r, 0.0], [r, 0.0], [0.0, -r], [0.0, r]])
    else:
        pts = np.asarray(b.vertices_m, dtype=float)
    out = []
    for c in range(b.count):
        out.extend((pts + c * np.asarray(b.pitch_m)).tolist())
    return out


def placement_problem(case: Case) -> str | None:
    """Water, bodies, sinks, gauges, pressure lines and the wavemaker inside the domain; solids inside
    it and its wall margin (a tank's own walls lie outside its inner box)."""
    d = case.domain
    for k, r in enumerate(case.fluid_regions):
        if _outside(r.bbox(), d):
            return f"fluid_regions.{k} ({r.name or r.type}) lies outside the domain"
    margin = case.wall_margin_m
    for k, s in enumerate(case.solids):
        x0, x1, y0, y1 = s.bbox()
        if s.type == "tank":
            x0, x1, y0 = x0 - margin, x1 + margin, y0 - margin
        if _outside((x0, x1, y0, y1), d, margin):
            return (f"solids.{k} ({s.name or s.type}) lies outside the domain "
                    f"and its wall margin of {margin:g} m")
    for k, b in enumerate(case.bodies):
        for x, y in body_outline_points(b):
            if _outside((x, x, y, y), d):
                return f"bodies.{k} ({b.name or 'body'}) lies outside the domain"
    for k, r in enumerate(case.sinks):
        if _outside(r.bbox(), d):
            return f"sinks.{k} ({r.name or r.type}) lies outside the domain"
    for k, z in enumerate(case.damping_zones):
        if not (d.x_min_m <= min(z.x_start_m, z.x_end_m) and max(z.x_start_m, z.x_end_m) <= d.x_max_m):
            return f"damping_zones.{k} ({z.name or 'zone'}) lies outside the domain"
    for k, g in enumerate(case.gauges):
        if not d.x_min_m <= g.x_m <= d.x_max_m or (g.y_m is not None and not d.y_min_m <= g.y_m <= d.y_max_m):
            return f"gauges.{k} ({g.name or 'gauge'}) lies outside the domain"
    for k, line in enumerate(case.pressure_lines):
        for x, y in (line.start_m, line.end_m):
            if _outside((x, x, y, y), d):
                return f"pressure_lines.{k} ({line.name}) reaches outside the domain"
        if line.start_m == line.end_m:
            return f"pressure_lines.{k} ({line.name}): start_m and end_m are the same point"
    w = case.wavemaker
    if w is not None:
        if not d.x_min_m < w.x_m < d.x_max_m:
            return "wavemaker.x_m lies outside the domain"
        if w.y_min_m < d.y_min_m - EPS_M or w.y_max_m > d.y_max_m + EPS_M:
            return "the wavemaker (y_min_m to y_max_m) reaches outside the domain"
        if w.target_x_m is not None and not w.target_x_m < d.x_max_m:
            return f"wavemaker.target_x_m = {w.target_x_m:g} m lies outside the tank (x_max_m = {d.x_max_m:g} m)"
    return None


def inflow_problem(case: Case) -> str | None:
    """The inflow block and its profile inside the domain."""
    inf, d = case.inflow, case.domain
    if inf is None:
        return None
    rows = case.inflow_rows
    if inf.x_m - rows * case.particles.spacing_m < d.x_min_m - EPS_M or inf.x_m > d.x_max_m:
        return (f"the inflow block ({rows} rows behind inflow.x_m) reaches outside "
                "the domain: move inflow.x_m downstream or the domain's x_min_m upstream")
    if inf.y_min_m < d.y_min_m - EPS_M or inf.y_min_m + inf.depth_m > d.y_max_m + EPS_M:
        return "the inflow (y_min_m to y_min_m + depth_m) reaches outside the domain"
    if inf.profile is not None and (inf.profile[0][0] > inf.y_min_m + EPS_M
                                    or inf.profile[-1][0] < inf.y_min_m + inf.depth_m - EPS_M):
        return "inflow.profile must span y_min_m to y_min_m + depth_m"
    return None


def model_problem(case: Case) -> str | None:
    """Sampling and kernel radii that the analysis and the operators need."""
    if case.output.body_interval_s > 0.01 + 1e-12 and case.bodies:
        return "output.body_interval_s must be at most 0.01 s (100 samples per second)"
    if case.mps.radius_laplacian_d < case.mps.radius_number_density_d:
        return "mps.radius_laplacian_d must be at least mps.radius_number_density_d"
    step_s = case.time.fixed_dt_s if case.time.fixed_dt_s is not None else case.time.max_dt_s
    if case.mps.velocity_filter == "biharmonic" and case.mps.velocity_filter_rate_1_s * step_s > 1.0:
        return (f"mps.velocity_filter_rate_1_s = {case.mps.velocity_filter_rate_1_s:g} /s times the longest step "
                f"({step_s:g} s) exceeds 1: the explicit filter would be unstable; lower the rate or the step")
    return None


def resolution_problem(case: Case) -> str | None:
    """A spacing neither too coarse for the domain nor too fine for memory, and walls
    at least as thick as the Laplacian's reach."""
    d, spacing = case.domain, case.particles.spacing_m
    width, height = d.x_max_m - d.x_min_m, d.y_max_m - d.y_min_m
    if min(width, height) / spacing < 4:
        return f"particles.spacing_m = {spacing:g} m is too coarse for a {width:g} m x {height:g} m domain"
    lattice_points = (width / spacing + 20) * (height / spacing + 20)
    if lattice_points > MAX_LATTICE_POINTS:
        return (f"particles.spacing_m = {spacing:g} m is too fine: the domain would hold "
                f"{lattice_points:.2g} lattice points (limit {MAX_LATTICE_POINTS:.0e})")
    rows = case.particles.wall_rows + case.particles.dummy_rows
    if rows <= case.mps.radius_laplacian_d - 1.0:
        return (f"particles.wall_rows + particles.dummy_rows = {rows} is thinner than the "
                f"Laplacian radius ({case.mps.radius_laplacian_d:g} d): walls need more rows")
    return None


def analysis_problem(case: Case) -> str | None:
    """A structure named in [analysis] must be a rectangle solid of the case (the one the
    floes go under); the message names the solids there are. The default name, "structure",
    where no solid has it, means the case has none (a dam break, a tank at rest)."""
    a = case.analysis
    rectangles = [s.name for s in case.solids if s.type == "rectangle"]
    if a.structure == "structure" and a.structure not in rectangles:
        return None     # the default name, and no solid of it: a case without a structure
    if a.structure not in rectangles:
        names = ", ".join(f"'{n}'" for n in rectangles if n) or "none"
        return (f"analysis.structure '{a.structure}' is not a rectangle solid of the case "
                f"(its rectangle solids: {names})")
    return None


CHECKS = (placement_problem, inflow_problem, model_problem, resolution_problem, analysis_problem)


def case_problem(case: Case) -> str | None:
    """Every problem the checks find, joined by '; ', or None."""
    problems = [p for p in (check(case) for check in CHECKS) if p is not None]
    return "; ".join(problems) if problems else None
