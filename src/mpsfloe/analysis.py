"""Floe analysis of a run: its passage under the structure, the submergence mode, displacement.

The modes are those of Makita, Fujita et al. (1999) as the seed paper uses them (docs/results.md,
"How a mode is read"), judged over a floe's whole passage under the structure. Thresholds come
from the case's [analysis] section; the flow runs towards +x when flow_direction = 1.

* rotation: the body's angle from horizontal, counterclockwise positive, unwrapped (bodies.csv);
* outline: the body's extreme particle centres, placed at each record by its centroid and angle;
* passage start: the first record at which the floe's leading point is within one spacing of
  the structure's face (upstream of it or past it) and its lowest point no higher than one
  spacing above the structure's top: a floe at the face, or one that comes to it below the
  underside (having dived under the floes in front of it) and passes beneath without
  touching it;
* fully under (submerged at): the first record in the passage at which every particle of the
  floe is past the face and below the underside;
* carried over: the centroid reached the shore side, beyond the plate's far end, before the
  floe was fully under (the overtopping carried it over the structure);
* passage end: fully under, or carried over; for a floe that did neither, the last record at
  which it was at the face (a floe that only dips under the face and comes back out did not
  submerge);
* over the passage, relative to the angle at its start: the peak (the signed rotation of
  largest magnitude) and the turn back (how far it turned back from the peak), both taken on
  until the turn the floe is in when it goes fully under ends (it turns on in the same sense
  at 10 deg/s or more over 0.1 s; `turn_end`), since a floe that dives steeply is fully under
  halfway through the turn that takes it under; and the final angle (the rotation when it
  went fully under). A floe that never came to the face has no passage; its peak is taken
  over the whole run from t = 0;
* mode: "carried over"; "not submerged"; else "under-turning" when |peak| >= under_turning_deg
  and the turn back is under turn_back_share of |peak| (it turns over at the edge and goes
  under); "half-turning" when |peak| >= half_turning_deg and it turned back by at least
  turn_back_share of |peak| (a strong rotation, then back, then under); else "sliding";
* "left the domain": a floe thrown out of the domain (summary.json's bodies_left, under
  domain.on_exit = "remove"), unless it had gone fully under before; its record ends there;
* net displacement: centroid x at the end of its record minus at t = 0, also over the floe
  length.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mpsfloe.config import MODE_NAMES as MODES  # the modes, one list shared with the case schema
from mpsfloe.output.series import read_csv
from mpsfloe.state import OBSTACLE, has

MODE_COLUMNS = ("body", "name", "mode", "passage_start_s", "passage_end_s", "submerged_at_s", "order",
                "peak_angle_deg", "turn_back_deg", "final_angle_deg", "net_dx_m", "net_dx_over_length",
                "carried_over", "left_at_s")


@dataclass(frozen=True)
class Structure:
    """The plate: its upstream face (x) and underside / top (y), flow towards +x or -x."""
    name: str
    x_min_m: float
    x_max_m: float
    underside_m: float
    top_m: float
    direction: int

    @property
    def face_m(self) -> float:
        return self.x_min_m if self.direction > 0 else self.x_max_m

    @property
    def far_end_m(self) -> float:
        return self.x_max_m if self.direction > 0 else self.x_min_m

    def past_face_m(self, x_m):
        """How far x lies past the face in the flow's direction (negative upstream of it)."""
        return self.direction * (np.asarray(x_m) - self.face_m)


@dataclass(frozen=True)
class Thresholds:
    """The [analysis] thresholds of the modes (degrees; the turn back as a share of the peak)."""
    under_turning_deg: float = 150.0
    half_turning_deg: float = 30.0
    turn_back_share: float = 0.3

    @classmethod
    def of(cls, case: dict) -> "Thresholds":
        cfg = case.get("analysis") or {}
        return cls(cfg.get("under_turning_deg", cls.under_turning_deg),
                   cfg.get("half_turning_deg", cls.half_turning_deg),
                   cfg.get("turn_back_share", cls.turn_back_share))


@dataclass
class FloeResult:
    body: int
    name: str
    mode: str
    passage_start_s: float     # NaN when the floe never came to the face
    passage_end_s: float       # fully under, carried over, or last at the face; NaN without a passage
    submerged_at_s: float      # fully under; NaN when it did not submerge
    order: int                 # 1 for the first floe to submerge, 0 when it did not
    peak_angle_deg: float
    turn_back_deg: float
    final_angle_deg: float
    net_dx_m: float
    net_dx_over_length: float
    carried_over: bool
    left_at_s: float = math.nan   # when it left the domain; NaN when it stayed in


@dataclass(frozen=True)
class Passage:
    """A floe's passage at the structure (record indices; -1 for none)."""
    start: int        # first approach within one spacing of the face; -1: never came to the face
    end: int          # fully under, carried over, or the last record at the face
    under: bool       # the passage ended fully under the structure
    carried: bool     # it ended on the shore side, carried over
    turn_end: int = -1   # fully under: the record at which the turn it was in then ends


def structure_of(case: dict) -> Structure | None:
    """The structure named in [analysis] (a rectangle solid) of a case dict (case.json)."""
    cfg = case.get("analysis") or {}
    name = cfg.get("structure", "structure")
    for s in case.get("solids", []):
        if s.get("name") == name and s.get("type") == "rectangle":
            return Structure(name, s["x_min_m"], s["x_max_m"], s["y_min_m"], s["y_max_m"],
                             int(cfg.get("flow_direction", 1)))
    return None


def body_outline_points(body: dict, spacing_m: float) -> np.ndarray:
    """The outline of one body in its own frame (angle 0, centroid at the origin), as the
    points that bound its particle centres: a rectangle's corner particles ((n - 1) d / 2 from
    the centre along each side, n = round(side / d)); a polygon's vertices about their mean,
    turned back by its angle_deg."""
    if body.get("shape", "rectangle") == "rectangle":
        hx = (max(round(body["length_m"] / spacing_m), 1) - 1) * spacing_m / 2
        hy = (max(round(body["thickness_m"] / spacing_m), 1) - 1) * spacing_m / 2
        return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    if body.get("shape") == "circle":   # the particle centres lie within r - d/2 (to a lattice step)
        r = max(body["diameter_m"] / 2 - spacing_m / 2, 0.0)
        k = np.arange(36) * (2 * math.pi / 36)
        return np.column_stack([r * np.cos(k), r * np.sin(k)])
    v = np.asarray(body["vertices_m"], float)
    a = math.radians(body.get("angle_deg", 0.0))
    c, s = math.cos(a), math.sin(a)
    return (v - v.mean(axis=0)) @ np.array([[c, -s], [s, c]])


def outline_at(points_m: np.ndarray, x_m, y_m, angle_deg) -> tuple[np.ndarray, np.ndarray]:
    """The outline points of a body at each record: (T, P) arrays of x and y."""
    a = np.radians(np.asarray(angle_deg, float))[:, None]
    px, py = points_m[:, 0][None, :], points_m[:, 1][None, :]
    xs = np.asarray(x_m, float)[:, None] + np.cos(a) * px - np.sin(a) * py
    ys = np.asarray(y_m, float)[:, None] + np.sin(a) * px + np.cos(a) * py
    return xs, ys


def find_passage(t_s, x_m, y_m, angle_deg, points_m: np.ndarray, st: Structure, spacing_m: float) -> Passage:
    """The floe's passage at the structure (module docstring) from its centroid and angle records."""
    xs, ys = outline_at(points_m, x_m, y_m, angle_deg)
    past = st.past_face_m(xs)
    at_face = (past.max(axis=1) >= -spacing_m) & (ys.min(axis=1) <= st.top_m + spacing_m)
    if not at_face.any():
        return Passage(-1, -1, False, False)
    start = int(np.argmax(at_face))
    under = (past.min(axis=1) >= 0.0) & (ys.max(axis=1) < st.underside_m)
    shore = st.direction * (np.asarray(x_m, float) - st.far_end_m) > 0.0
    under[:start] = False
    shore[:start] = False
    t_under = int(np.argmax(under)) if under.any() else len(under)
    t_shore = int(np.argmax(shore)) if shore.any() else len(shore)
    if t_under < len(under) and t_under <= t_shore:
        return Passage(start, t_under, True, False, turn_end(t_s, angle_deg, t_under, shore))
    if t_shore < len(shore):
        return Passage(start, t_shore, False, True)
    return Passage(start, int(np.flatnonzero(at_face)[-1]), False, False)


ROTATION_STOPPED_DEG_S = 10.0   # a floe turning slower than this (18 s a half turn) has stopped turning
RATE_WINDOW_S = 0.1             # the time over which the rotation rate is taken


def turn_end(t_s, angle_deg, under: int, beyond) -> int:
    """The record at which the turn a floe is in when it goes fully under (record `under`)
    ends: the first after it at which the rotation over the next RATE_WINDOW_S no longer goes
    on in the same sense at ROTATION_STOPPED_DEG_S or more, or its centroid is beyond the
    plate's far end (`beyond`), or the record ends."""
    t, a = np.asarray(t_s, float), np.asarray(angle_deg, float)
    ahead = np.searchsorted(t, t + RATE_WINDOW_S - 1e-9)
    valid = ahead < len(t)
    rate = np.zeros(len(t))
    rate[valid] = (a[ahead[valid]] - a[valid]) / (t[ahead[valid]] - t[valid])
    sense = 1.0 if rate[under] >= 0 else -1.0
    for k in range(under, len(t)):
        if not valid[k] or sense * rate[k] < ROTATION_STOPPED_DEG_S or beyond[k]:
            return k
    return len(t) - 1


def peak_and_turn_back(angle_deg, start: int, end: int) -> tuple[float, float, float]:
    """(peak, turn back, final) of the rotation over records start..end, relative to the
    angle at start: the signed rotation of largest magnitude, how far it turned back from it
    before end, and the rotation at end."""
    a = np.asarray(angle_deg, float)[start:end + 1] - angle_deg[start]
    k = int(np.argmax(np.abs(a)))
    peak = float(a[k])
    if peak == 0.0:
        return 0.0, 0.0, float(a[-1])
    after = a[k:] * math.copysign(1.0, peak)
    return peak, float(abs(peak) - after.min()), float(a[-1])


def classify(peak_deg: float, turn_back_deg: float, submerged: bool, carried: bool, th: Thresholds) -> str:
    """The mode of a floe from its passage (module docstring)."""
    if carried:
        return "carried over"
    if not submerged:
        return "not submerged"
    turned_back = turn_back_deg >= th.turn_back_share * abs(peak_deg)
    if abs(peak_deg) >= th.under_turning_deg and not turned_back:
        return "under-turning"
    if abs(peak_deg) >= th.half_turning_deg and turned_back:
        return "half-turning"
    return "sliding"


def read_bodies(path: Path) -> dict[int, dict[str, np.ndarray]]:
    """bodies.csv as {body number: {column: array}} ("name" as one string)."""
    table = read_csv(path)
    series = {}
    for k in np.unique(table["body"]).astype(int):
        sel = table["body"] == k
        series[int(k)] = {c: (v[sel] if c != "name" else str(v[sel][0])) for c, v in table.items()}
    return series


def expanded_bodies(case: dict) -> list[dict]:
    """The case's bodies with their copies expanded (one dict a body, in body order)."""
    return [b for b in case.get("bodies", []) for _ in range(b.get("count", 1))]


def body_length_m(body: dict) -> float:
    """A body's length: the rectangle's length, or the polygon's x extent."""
    if body.get("shape", "rectangle") == "rectangle":
        return body["length_m"]
    if body.get("shape") == "circle":
        return body["diameter_m"]
    xs = [v[0] for v in body["vertices_m"]]
    return max(xs) - min(xs)


def analyse_floe(k: int, s: dict, body: dict, st: Structure | None, spacing_m: float,
                 th: Thresholds) -> FloeResult:
    """The passage, mode and displacement of body k from its bodies.csv series s."""
    t, x, y, a = s["time_s"], s["x_m"], s["y_m"], s["angle_deg"]
    p = (find_passage(t, x, y, a, body_outline_points(body, spacing_m), st, spacing_m) if st
         else Passage(-1, -1, False, False))
    if p.start >= 0:
        # the turn that carries a floe under is followed to its end
        peak, turn_back, _ = peak_and_turn_back(a, p.start, max(p.end, p.turn_end))
        final = float(a[p.end] - a[p.start])
        start_s, end_s = float(t[p.start]), float(t[p.end])
    else:
        peak, turn_back, final = peak_and_turn_back(a, 0, len(a) - 1)
        start_s = end_s = math.nan
    dx = float(x[-1] - x[0])
    return FloeResult(k, s["name"], classify(peak, turn_back, p.under, p.carried, th), start_s, end_s,
                      end_s if p.under else math.nan, 0, peak, turn_back, final, dx,
                      dx / body_length_m(body), p.carried)


def analyse(run_dir: Path) -> tuple[list[FloeResult], Structure | None]:
    """The floe analysis of a run directory (case.json, bodies.csv)."""
    run_dir = Path(run_dir)
    case = json.loads((run_dir / "case.json").read_text())
    bodies_csv = run_dir / "bodies.csv"
    st = structure_of(case)
    if not bodies_csv.exists():
        return [], st
    series = read_bodies(bodies_csv)
    bodies = expanded_bodies(case)
    spacing_m, th = case["particles"]["spacing_m"], Thresholds.of(case)
    results = [analyse_floe(k, s, bodies[k - 1], st, spacing_m, th) for k, s in sorted(series.items())]
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    for left in summary.get("bodies_left") or []:
        for r in results:
            if r.body == left["body"]:
                r.left_at_s = left["time_s"]
                if not math.isfinite(r.submerged_at_s):
                    r.mode = "left the domain"
    submerged = sorted((r for r in results if math.isfinite(r.submerged_at_s)), key=lambda r: r.submerged_at_s)
    for i, r in enumerate(submerged):
        r.order = i + 1
    return results, st


def write_modes_csv(results: list[FloeResult], path: Path) -> None:
    """modes.csv: one row per floe (MODE_COLUMNS)."""
    from mpsfloe.output.files import atomic_write_text

    def cell(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.6g}"
        return str(v).lower() if isinstance(v, bool) else str(v)

    lines = [",".join(MODE_COLUMNS)]
    lines += [",".join(cell(asdict(r)[c]) for c in MODE_COLUMNS) for r in results]
    atomic_write_text(path, "\n".join(lines) + "\n")


def closest_approach(snapshot_files, spacing_m: float) -> dict:
    """Smallest distance, in spacings, between particles of different bodies and between
    a body particle and a wall particle, over the given VTU snapshots (contact check)."""
    import meshio
    from scipy.spatial import cKDTree
    body_body, body_wall = math.inf, math.inf
    for f in snapshot_files:
        m = meshio.read(f)
        pts, kind, body = m.points[:, :2], m.point_data["kind"], m.point_data["body"]
        b = body >= 0
        if b.sum() < 2:
            continue
        tree = cKDTree(pts[b])
        pairs = tree.query_pairs(2.0 * spacing_m, output_type="ndarray")
        ids = body[b]
        cross = pairs[ids[pairs[:, 0]] != ids[pairs[:, 1]]] if len(pairs) else pairs
        if len(cross):
            dist = np.linalg.norm(pts[b][cross[:, 0]] - pts[b][cross[:, 1]], axis=1)
            body_body = min(body_body, float(dist.min()) / spacing_m)
        walls = has(kind, OBSTACLE) & (body < 0)
        if walls.any():
            dist, _ = cKDTree(pts[walls]).query(pts[b], distance_upper_bound=2.0 * spacing_m)
            if np.isfinite(dist).any():
                body_wall = min(body_wall, float(dist[np.isfinite(dist)].min()) / spacing_m)
    return {"floe_floe_d": body_body, "floe_wall_d": body_wall}
