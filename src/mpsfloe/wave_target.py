"""The asked wave height where it is asked for (`wavemaker.target_x_m`).

A case may ask for its wave height H_t at a position x_t (the toe of a slope, the
structure) instead of at the paddle. The paddle is then driven for the height H_p that
makes H_t there, found before the run starts:

* `target_method = "shoaling"`: linear shoaling over the still-water depths h_p at the
  paddle and h_t at the target, H_t = K_s H_p with
      K_s = sqrt(c_g(h_p) / c_g(h_t))   at the wave's period (regular, cnoidal)      (T1)
      K_s = (h_p / h_t)^(1/4)           Green's law (solitary waves)                  (T2)
  It knows nothing of the losses on the way: breaking, friction and the scheme's own
  damping of a wave a few particles high (docs/validation.md).
* `target_method = "calibration"` (the default): short runs of the case itself, its
  bodies left out and no snapshots written, each to the time the wave has passed the
  target; from the shoaling estimate, H_p is scaled by H_t / H_measured after the first
  run and found by the secant through the last two after that (next_paddle_height),
  until the height measured at x_t is within `calibration_tolerance` of H_t or
  `calibration_runs` runs are done; the run closest to H_t gives H_p. The height measured is the largest elevation for a
  single wave and, for regular waves, the crest-to-trough height over the last three
  periods of the record rebuilt from its first three harmonics (eq. T3 below; the first
  harmonic alone would read 2.3 % below the height of the wave_flume's steep wave).

H_p is bounded (paddle_height_bound_m): for a regular train by the breaking limit at the
paddle (waves.breaking_warning), and so for any wave under "shoaling"; a calibrated single
wave may be asked higher than can stand at the paddle, as long as the paddle's face stays
short of the target, since a paddle law's single wave loses height as it forms (the
height measured at the target says whether it breaks). A target that needs more than the
bound gets a warning with the height that can be had there. The run
records what was found in RUN_DIR/wave_target.json and case.json
(`wavemaker.paddle_height_m`, so a resumed run does not calibrate again), and after the
run the height its target gauge measured in summary.json (`wave_target`).
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from mpsfloe import waves
from mpsfloe.config.schema import Case
from mpsfloe.gauges import TARGET_GAUGE
from mpsfloe.state import FLUID

HARMONIC_PERIODS = 3        # regular waves: the height over this many periods (T3)
CREST_AVERAGE_S = 0.1       # single waves: the crest of the record averaged over this long
CREST_MARGIN_S = 0.3        # single waves: the window ends this long after the crest's expected arrival
TARGET_CLEARANCE_D = 5      # single waves: the paddle's face stays this many spacings short of the target


def still_depth_m(fluid_pos_m: np.ndarray, x_m, spacing_m: float) -> np.ndarray:
    """The still-water depth at x: the number of fluid particles in the lattice column
    nearest to x (within d), times d. 0 where there is no water within d."""
    x = np.atleast_1d(np.asarray(x_m, dtype=float))
    px = np.sort(fluid_pos_m[:, 0])
    if px.size == 0:
        return np.zeros(x.shape)
    i = np.clip(np.searchsorted(px, x), 1, px.size - 1) if px.size > 1 else np.zeros(x.shape, int)
    left, right = px[np.maximum(i - 1, 0)], px[i]
    column = np.where(np.abs(x - left) <= np.abs(right - x), left, right)
    count = (np.searchsorted(px, column + 0.25 * spacing_m) - np.searchsorted(px, column - 0.25 * spacing_m))
    return np.where(np.abs(column - x) <= spacing_m, count * spacing_m, 0.0)


def shoaling_coefficient(depth_paddle_m: float, depth_target_m: float, period_s: float | None,
                         g_m_s2: float = 9.81) -> float:
    """K_s = H_t / H_p by linear shoaling: eq. (T1) at a period, Green's law (T2) without."""
    if period_s is None:
        return (depth_paddle_m / depth_target_m) ** 0.25
    return math.sqrt(waves.group_velocity_m_s(period_s, depth_paddle_m, g_m_s2)
                     / waves.group_velocity_m_s(period_s, depth_target_m, g_m_s2))


def height_at(t_s: np.ndarray, eta_m: np.ndarray, period_s: float | None) -> float:
    """The wave height a gauge record shows. A single wave (period_s None): the largest
    elevation of the record averaged over CREST_AVERAGE_S (a centred running mean, so
    that one particle's step at the surface is not taken for the crest; it lowers a
    solitary crest of kappa c = 3.4 /s by under 1 %). Regular waves: over the record's
    last HARMONIC_PERIODS whole periods (tau), the crest-to-trough height of
        eta_3 = Re sum_{n=1..3} Z_n exp(i n omega t),
        Z_n = (2 / tau) integral of eta exp(-i n omega t) dt over tau                  (T3)
    (waves.periodic_wave_height_m): a steep wave's third harmonic counts, as it does in
    its height, and the particles' noise above 3 omega and the mean level do not."""
    t, eta = np.asarray(t_s, float), np.asarray(eta_m, float)
    ok = np.isfinite(eta)
    t, eta = t[ok], eta[ok]
    if period_s is None:
        dt = float(np.median(np.diff(t))) if t.size > 1 else CREST_AVERAGE_S
        n = max(1, int(round(CREST_AVERAGE_S / dt)) | 1)
        if n >= eta.size:
            return float(eta.max())
        return float(np.convolve(eta, np.full(n, 1.0 / n), mode="valid").max())
    tau = HARMONIC_PERIODS * period_s
    sel = t >= t[-1] - tau - 1e-9
    return waves.periodic_wave_height_m(t[sel], eta[sel], period_s)


def _wave_period(case: Case) -> float | None:
    w = case.wavemaker
    return w.period_s if w.wave in ("regular", "cnoidal") else None


def _travel_time_s(fluid_pos_m, x0_m: float, x1_m: float, d: float, g: float, period_s, regular: bool) -> float:
    """The time a wave takes from x0 to x1 over the still-water depths: at the linear
    long-wave speed sqrt(g h) for a single wave (slower than its crest), at the group
    velocity for regular waves (the front of the train)."""
    x = np.arange(x0_m, x1_m, d)
    h = np.maximum(still_depth_m(fluid_pos_m, x, d), d)
    speed = (np.array([waves.group_velocity_m_s(period_s, hh, g) for hh in h]) if regular else np.sqrt(g * h))
    return float(np.sum(d / speed))


def breaking_height_m(case: Case, g_m_s2: float) -> float:
    """The largest height the paddle may make without breaking there (McCowan's or
    Miche's limit, waves.breaking_warning's), less 1 %."""
    w = case.wavemaker
    limit = waves.BREAKING_H_OVER_h * w.depth_m
    if w.wave == "regular":
        k = waves.linear_wavenumber(w.period_s, w.depth_m, g_m_s2)
        limit = min(limit, waves.MICHE_STEEPNESS * math.tanh(k * w.depth_m) * 2.0 * math.pi / k)
    return 0.99 * limit


def paddle_height_bound_m(case: Case, g_m_s2: float) -> tuple[float, str]:
    """The largest paddle height a run may ask for, and what sets it. A regular train, or
    any wave under target_method "shoaling": breaking_height_m (a train steeper than Miche's
    limit breaks at the paddle whatever drives it; shoaling has no run to tell). A single
    wave under "calibration": the height whose paddle stroke leaves its face
    TARGET_CLEARANCE_D spacings short of the target (the gauge must stay in the water in
    front of the paddle while it measures), found by bisection (the stroke grows with the
    height), at most twice the depth at the paddle. A paddle law's single wave loses height
    as it forms: Goring's law asked for a H/h = 0.74 crest made 74 % of it at the slope's
    toe of tank_plunging at d = 1 cm, and asked for H/h = 1.03, 99 % (docs/seed_paper.md);
    so the asked height may exceed what can stand at the paddle, and the height measured
    at the target says whether the made wave breaks."""
    from mpsfloe.boundaries import paddle_motion
    w = case.wavemaker
    if w.wave == "regular" or w.target_method == "shoaling":
        return breaking_height_m(case, g_m_s2), "the breaking limit at the paddle"
    room = w.target_x_m - w.x_m - TARGET_CLEARANCE_D * case.particles.spacing_m

    def reach(height_m: float) -> float:
        return float(np.max(paddle_motion(w.model_copy(update={"paddle_height_m": height_m}), g_m_s2).displacement_m))

    low, high = 0.0, 2.0 * w.depth_m
    if reach(high) <= room:
        return high, "twice the depth at the paddle"
    for _ in range(40):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if reach(mid) <= room else (low, mid)
    return low, f"the paddle's stroke, which must leave its face {TARGET_CLEARANCE_D} spacings short of the target"


def _depth_at_target(case: Case, fluid_pos_m: np.ndarray) -> float:
    """The still depth at wavemaker.target_x_m; ValueError where there is no water."""
    w = case.wavemaker
    depth = float(still_depth_m(fluid_pos_m, w.target_x_m, case.particles.spacing_m)[0])
    if depth <= 0.0:
        raise ValueError(f"wavemaker.target_x_m = {w.target_x_m:g} m lies where there is no water")
    return depth


def breaking_at_target(height_m: float, depth_target_m: float) -> str | None:
    """A warning when the asked height would break where it is asked for (McCowan's
    H/h = 0.78 there), else None."""
    limit = waves.BREAKING_H_OVER_h * depth_target_m
    if height_m <= limit:
        return None
    return (f"the asked height {height_m:g} m exceeds the breaking limit at the target, "
            f"{waves.BREAKING_H_OVER_h} h = {limit:.4f} m in its {depth_target_m:.3f} m of water: "
            "the wave breaks before it gets there")


def describe_target(case: Case, fluid_pos_m: np.ndarray) -> tuple[str | None, str | None]:
    """For `mpsfloe check`: a line with the depths, the shoaling estimate of the paddle
    height and what the run will do to find it, and a warning when the asked height breaks
    at the target ((None, None) without a target)."""
    w = case.wavemaker
    if w is None or w.target_x_m is None:
        return None, None
    g = case.fluid.gravity_m_s2
    depth = _depth_at_target(case, fluid_pos_m)
    ks = shoaling_coefficient(w.depth_m, depth, _wave_period(case), g)
    how = (f"given: {w.paddle_height_m:g} m" if w.paddle_height_m is not None else
           "by linear shoaling" if w.target_method == "shoaling" else
           f"from up to {w.calibration_runs} calibration runs, starting there")
    return (f"wave target: {w.height_m:g} m asked at x = {w.target_x_m:g} m (still depth {depth:.3f} m, "
            f"{w.depth_m:g} m at the paddle); linear shoaling K_s = {ks:.3f} puts the paddle at "
            f"{min(w.height_m / ks, breaking_height_m(case, g)):.4f} m; the paddle height {how}",
            breaking_at_target(w.height_m, depth))


def _calibration_case(case: Case, paddle_height_m: float, end_time_s: float) -> Case:
    from mpsfloe.config.loading import load_case_data
    data = case.model_dump(mode="json")
    data["bodies"] = []
    data["output"]["vtu"] = False
    data["output"]["interval_s"] = end_time_s
    data["time"]["end_time_s"] = end_time_s
    data["wavemaker"]["paddle_height_m"] = paddle_height_m
    return load_case_data(data, f"{case.case.name} (calibration)")


def _measure(run_dir: Path, period_s: float | None, until_s: float | None = None) -> float:
    """height_at of the target gauge's record in run_dir (up to until_s)."""
    from mpsfloe.output.series import read_csv
    g = read_csv(run_dir / "gauges.csv")
    sel = (g["gauge"] == TARGET_GAUGE) & (g["time_s"] <= (np.inf if until_s is None else until_s + 1e-9))
    return height_at(g["time_s"][sel], g["eta_m"][sel], period_s)


def _window_end_s(case: Case, paddle_height_m: float, travel_s: float, g_m_s2: float) -> float:
    """When the wave has passed the target (and before what the tank beyond reflects
    comes back): a single wave's crest leaves the paddle when the paddle moves fastest,
    travels at sqrt(g h) (a little slower than its crest) and the window ends
    CREST_MARGIN_S later; a regular train's ramp, its front's travel at the group
    velocity and HARMONIC_PERIODS + 1 periods."""
    w = case.wavemaker
    if w.wave == "regular":
        return w.start_time_s + (w.ramp_periods + HARMONIC_PERIODS + 1.0) * w.period_s + travel_s
    from mpsfloe.boundaries import paddle_motion
    motion = paddle_motion(w.model_copy(update={"paddle_height_m": paddle_height_m}), g_m_s2)
    t = np.linspace(float(motion.time_s[0]), float(motion.time_s[-1]), 2001)
    crest_s = float(t[np.argmax([motion.velocity(x) for x in t])])
    return w.start_time_s + crest_s + travel_s + CREST_MARGIN_S


def next_paddle_height(runs: list[dict], target_m: float) -> float:
    """The next calibration run's paddle height from the runs so far (each with
    paddle_height_m and measured_m): the secant through the last two when it rises and
    stays within a factor 2 of the last height, else the last height scaled by
    target / measured (the wave's height at the target proportional to the paddle's)."""
    p1, m1 = runs[-1]["paddle_height_m"], runs[-1]["measured_m"]
    proportional = p1 * target_m / m1
    if len(runs) < 2:
        return proportional
    p0, m0 = runs[-2]["paddle_height_m"], runs[-2]["measured_m"]
    if p1 == p0 or (m1 - m0) / (p1 - p0) <= 0.0:
        return proportional
    secant = p1 + (target_m - m1) * (p1 - p0) / (m1 - m0)
    return secant if 0.5 * p1 <= secant <= 2.0 * p1 else proportional


def find_paddle_height(case: Case, run_dir: Path, say=print, progress: bool = False) -> tuple[Case, dict | None]:
    """The case with wavemaker.paddle_height_m set for its target (the module's
    docstring), and the record of how it was found (also written to
    run_dir/wave_target.json). A case without a target, or with paddle_height_m given,
    comes back as it is, with None. ValueError for a target where there is no water."""
    w = case.wavemaker
    if w is None or w.target_x_m is None or w.paddle_height_m is not None:
        return case, None
    from mpsfloe.geometry import build_geometry
    from mpsfloe.output.files import atomic_write_json, prepare_run_dir
    from mpsfloe.simulation import Simulation

    g = case.fluid.gravity_m_s2
    d = case.particles.spacing_m
    geometry = build_geometry(case)
    fluid = geometry.particles.pos_m[geometry.particles.kind == FLUID]
    depth_target = _depth_at_target(case, fluid)
    period = _wave_period(case)
    regular = w.wave == "regular"
    ks = shoaling_coefficient(w.depth_m, depth_target, period, g)
    limit, bounded_by = paddle_height_bound_m(case, g)
    travel = _travel_time_s(fluid, w.x_m, w.target_x_m, d, g, period, regular)
    record = {"target_x_m": w.target_x_m, "target_height_m": w.height_m, "method": w.target_method,
              "depth_paddle_m": w.depth_m, "depth_target_m": depth_target, "shoaling_coefficient": ks,
              "breaking_height_at_paddle_m": breaking_height_m(case, g), "paddle_height_bound_m": limit,
              "paddle_height_bounded_by": bounded_by, "runs": [], "breaks_at_the_paddle": False, "warning": None,
              "breaking_at_target": breaking_at_target(w.height_m, depth_target)}
    if record["breaking_at_target"]:
        say(f"warning: wave target: {record['breaking_at_target']}")
    paddle = min(w.height_m / ks, limit)
    if w.target_method == "calibration":
        for n in range(w.calibration_runs):
            end = _window_end_s(case, paddle, travel, g)
            out = prepare_run_dir(Path(run_dir) / "wave_target" / f"run_{n + 1}", overwrite=True)
            t0 = time.perf_counter()
            Simulation(_calibration_case(case, paddle, end), out).run(progress=progress)
            measured = _measure(out, period if regular else None)
            record["runs"].append({"paddle_height_m": paddle, "end_time_s": end, "measured_m": measured,
                                   "wall_s": time.perf_counter() - t0})
            say(f"wave target: calibration run {n + 1} of at most {w.calibration_runs}: paddle height "
                f"{paddle:.4f} m -> {measured:.4f} m at x = {w.target_x_m:g} m (asked {w.height_m:g} m)")
            runs = record["runs"]
            breaks = len(runs) > 1 and runs[-1]["paddle_height_m"] > runs[-2]["paddle_height_m"] and \
                runs[-1]["measured_m"] < runs[-2]["measured_m"]    # more stroke, a lower wave: it breaks
            if abs(measured / w.height_m - 1.0) <= w.calibration_tolerance or measured <= 0.0 or breaks or (
                    paddle >= limit and measured < w.height_m):
                record["breaks_at_the_paddle"] = breaks
                break
            paddle = min(next_paddle_height(record["runs"], w.height_m), limit)
        best = min(record["runs"], key=lambda r: abs(r["measured_m"] / w.height_m - 1.0))
        paddle = best["paddle_height_m"]
        record["measured_m"] = best["measured_m"]
        record["within_tolerance"] = bool(abs(best["measured_m"] / w.height_m - 1.0) <= w.calibration_tolerance)
    capped = paddle >= limit
    if w.target_method == "shoaling" and capped:
        record["warning"] = (f"the asked height {w.height_m:g} m at x = {w.target_x_m:g} m needs a wave that "
                             f"breaks at the paddle (limit {limit:.4f} m there); the paddle makes {limit:.4f} m, "
                             f"which linear shoaling brings to {limit * ks:.4f} m at the target")
    elif w.target_method == "calibration" and not record["within_tolerance"]:
        why = ("a higher paddle made a lower wave there (it breaks on the way)" if record["breaks_at_the_paddle"]
               else f"the paddle reached its bound ({limit:.4f} m: {bounded_by})" if capped else
               f"in {len(record['runs'])} calibration runs (more with wavemaker.calibration_runs)")
        record["warning"] = (f"the asked height {w.height_m:g} m at x = {w.target_x_m:g} m is not reached: "
                             f"{why}; the closest, {record['measured_m']:.4f} m there, comes from a paddle "
                             f"height of {paddle:.4f} m, which the run uses")
    if record["warning"]:
        say(f"warning: wave target: {record['warning']}")
    record["paddle_height_m"] = paddle
    record["measure_until_s"] = _window_end_s(case, paddle, travel, g)
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    atomic_write_json(Path(run_dir) / "wave_target.json", record)
    say(f"wave target: the paddle makes {paddle:.4f} m for {w.height_m:g} m at x = {w.target_x_m:g} m "
        f"({w.target_method}; linear shoaling K_s = {ks:.3f}, depth {w.depth_m:g} -> {depth_target:.3f} m)")
    return case.model_copy(update={"wavemaker": w.model_copy(update={"paddle_height_m": paddle})}), record


def shared_paddle_heights(members: list, case_arg: str, say=print) -> list:
    """An ensemble's or sweep's members (ensemble.plan.Member) with one paddle height per
    grid point: found once, for the point's first member, in the point's directory
    (wave_target.json there, reused when the command is run again), and given to every
    member of the point as wavemaker.paddle_height_m, so that the members differ only in
    their perturbation. Members without a wave target come back as they are."""
    import dataclasses
    from mpsfloe.config import load_case, run_setup
    found: dict[int, float] = {}
    out = []
    for m in members:
        case, _ = load_case(case_arg, m.overrides)
        w = case.wavemaker
        if w is None or w.target_x_m is None or w.paddle_height_m is not None:
            out.append(m)
            continue
        if m.point not in found:
            point_dir = Path(m.run_dir).parent
            try:
                old = json.loads((point_dir / "wave_target.json").read_text())
                same = (old["target_x_m"], old["target_height_m"], old["method"]) == (
                    w.target_x_m, w.height_m, w.target_method)
            except (OSError, ValueError, KeyError):
                same = False
            if same:
                found[m.point] = old["paddle_height_m"]
                say(f"wave target: grid point {m.point}: the paddle height found before, "
                    f"{found[m.point]:.4f} m ({point_dir / 'wave_target.json'})")
            else:
                _, record = find_paddle_height(case, point_dir, say=say)
                found[m.point] = record["paddle_height_m"]
        sets = [*m.overrides, f"wavemaker.paddle_height_m={found[m.point]!r}"]
        case, _ = load_case(case_arg, sets)
        out.append(dataclasses.replace(m, overrides=sets, setup=run_setup(case.model_dump(mode="json"))))
    return out


def report_target(run_dir: Path) -> dict | None:
    """After a run with a target: the height its target gauge measured (over the window
    the calibration measured, wave_target.json's measure_until_s), beside the asked one
    and the paddle's, and whether the run lasted until the wave had passed (`passed`);
    added to summary.json as `wave_target` and returned. None without a target."""
    from mpsfloe.output.files import atomic_write_json
    run_dir = Path(run_dir)
    case = json.loads((run_dir / "case.json").read_text())
    w = case.get("wavemaker") or {}
    if w.get("target_x_m") is None:
        return None
    try:
        until = json.loads((run_dir / "wave_target.json").read_text())["measure_until_s"]
    except (OSError, ValueError, KeyError):
        until = None
    period = w["period_s"] if w["wave"] == "regular" else None
    out = {"target_x_m": w["target_x_m"], "asked_m": w["height_m"], "paddle_height_m": w["paddle_height_m"],
           "method": w["target_method"], "measured_until_s": until, "measured_m": _measure(run_dir, period, until)}
    out["ratio"] = out["measured_m"] / out["asked_m"]
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text())
    out["passed"] = until is None or summary.get("simulated_time_s", 0.0) >= until - CREST_MARGIN_S
    summary["wave_target"] = out
    atomic_write_json(summary_path, summary)
    return out


def report_gauge_heights(run_dir: Path) -> dict | None:
    """After a regular-wave run: each gauge's wave height over the record's last
    HARMONIC_PERIODS periods (height_at, eq. T3: crest to trough) beside the asked height,
    for the gauges the train is established at by then (the end of the paddle's ramp
    carried there at the group velocity before the window opens; `established` false
    otherwise, the height then still the ramp's); added to summary.json as
    `wave_heights` and returned. None for other waves or a run without gauges."""
    from mpsfloe.output.files import atomic_write_json
    from mpsfloe.output.series import read_csv
    run_dir = Path(run_dir)
    case = json.loads((run_dir / "case.json").read_text())
    w = case.get("wavemaker") or {}
    path = run_dir / "gauges.csv"
    if w.get("wave") != "regular" or not path.exists():
        return None
    g = read_csv(path)
    if g["time_s"].size == 0:
        return None
    T = w["period_s"]
    t_end = float(g["time_s"].max())
    c_g = waves.group_velocity_m_s(T, w["depth_m"], case["fluid"]["gravity_m_s2"])
    out = {"asked_m": w["height_m"], "paddle_height_m": w.get("paddle_height_m") or w["height_m"], "window_s": [t_end - HARMONIC_PERIODS * T, t_end],
           "gauges": {}}
    for name in dict.fromkeys(g["gauge"]):
        if name == TARGET_GAUGE:
            continue
        sel = g["gauge"] == name
        x = float(g["x_m"][sel][0])
        arrival = w["start_time_s"] + w["ramp_periods"] * T + max(x - w["x_m"], 0.0) / c_g
        height = height_at(g["time_s"][sel], g["eta_m"][sel], T) if t_end >= HARMONIC_PERIODS * T else math.nan
        out["gauges"][str(name)] = {"x_m": x, "height_m": height, "ratio": height / w["height_m"],
                                    "established": bool(arrival <= out["window_s"][0] + 1e-9)}
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text())
    summary["wave_heights"] = out
    atomic_write_json(summary_path, summary)
    return out
