"""The seed's cases, the floe analysis and the run report."""
import csv
import json
import math

import numpy as np
import pytest

from mpsfloe.analysis import MODES, Structure, analyse, classify, peak_and_reversal
from mpsfloe.bodies import place_bodies
from mpsfloe.boundaries import place_boundaries
from mpsfloe.config import load_case
from mpsfloe.geometry import build_geometry
from mpsfloe.model import Model
from mpsfloe.report import make_report
from mpsfloe.output.series import read_csv
from mpsfloe.validation import crest_heights, run_case

# the paper's particle counts (docs/seed_paper.md): (total range, fluid range, wall count),
# and how near to them each case is built: the wave tank was revisited to within 10 %
# (issue 14); the channel is within 25 % (its walls are 2,790 against the paper's 3,600)
PAPER_COUNTS = {"channel_current": ((20000, 20000), (16000, 16000), None, 0.25),
                "tank_spilling": ((15700, 17800), (12600, 14700), 2700, 0.10),
                "tank_plunging": ((15700, 17800), (12600, 14700), 2700, 0.10)}


@pytest.mark.parametrize("name", sorted(PAPER_COUNTS))
def test_paper_cases_build_the_paper_particle_counts(name):
    case, _ = load_case(name)
    geo = build_geometry(case)
    place_boundaries(geo, case, case.fluid.gravity_m_s2, Model.from_case(case).n0_nd)
    place_bodies(geo, case)
    counts = geo.particles.counts_by_kind()
    (t_lo, t_hi), (f_lo, f_hi), walls, tol = PAPER_COUNTS[name]
    assert (1 - tol) * t_lo <= geo.particles.count <= (1 + tol) * t_hi
    assert (1 - tol) * f_lo <= counts["fluid"] <= (1 + tol) * f_hi
    if walls is not None:   # the fixed walls with their dummy rows; the paddle moves
        fixed = counts["wall"] + counts["dummy"] + counts.get("thin_wall", 0)
        assert (1 - tol) * walls <= fixed <= (1 + tol) * walls
    assert counts["body"] > 0 and case.particles.spacing_m == 0.01
    assert sum(b.count for b in case.bodies) == 6


# ------------------------------------------------------------------ the classifier

PLATE = Structure("structure", 1.0, 1.6, 0.43, 0.47, 1)


def test_classify_thresholds():
    assert classify(180.0, True, False, 150, 30) == "under-turning"
    assert classify(-160.0, True, False, 150, 30) == "under-turning"
    assert classify(60.0, True, False, 150, 30) == "half-turning"
    assert classify(10.0, True, False, 150, 30) == "sliding"
    assert classify(10.0, False, False, 150, 30) == "not submerged"
    assert classify(200.0, True, True, 150, 30) == "carried over"


def synthetic_run(tmp_path, floes):
    """A run directory with a plate and floes following given (t, x, y, angle) series."""
    case = {"case": {"name": "synthetic"}, "domain": {"x_min_m": 0, "x_max_m": 3, "y_min_m": 0, "y_max_m": 1},
            "particles": {"spacing_m": 0.01}, "time": {"end_time_s": 10.0},
            "solids": [{"type": "rectangle", "name": "structure", "x_min_m": 1.0, "x_max_m": 1.6,
                        "y_min_m": 0.43, "y_max_m": 0.47}],
            "bodies": [{"name": "floe", "length_m": 0.1, "thickness_m": 0.04, "count": len(floes)}],
            "analysis": {"structure": "structure", "flow_direction": 1, "under_turning_deg": 150.0,
                         "half_turning_deg": 30.0},
            "report": {"frame_times_s": []}}
    (tmp_path / "case.json").write_text(json.dumps(case))
    with open(tmp_path / "bodies.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "body", "name", "x_m", "y_m", "angle_deg", "vx_m_s", "vy_m_s",
                    "omega_rad_s", "fx_N_per_m", "fy_N_per_m", "torque_N"])
        for k, (t, x, y, a) in enumerate(floes):
            for row in zip(t, x, y, a):
                w.writerow([row[0], k + 1, f"floe{k + 1}", row[1], row[2], row[3], 0, 0, 0, 0, 0, 0])
    return tmp_path


def test_modes_of_synthetic_angle_series(tmp_path):
    t = np.linspace(0, 10, 1001)
    x = 0.9 + 0.04 * t                     # reaches the face (x = 1.0) at t = 2.5 s
    dive = np.where(t > 2.0, 0.4336 - 0.03 * (t - 2.0), 0.4336)   # below the underside from t = 2.1 s
    ramp = np.clip(t / 2.0, 0, 1)
    floes = [
        (t, x, dive, 180.0 * ramp),                                   # a 180-degree turn, then under
        (t, x, dive, 60.0 * np.sin(np.pi * np.clip(t / 2.4, 0, 1))),  # a 60-degree rise and fall
        (t, x, dive, 10.0 * np.sin(2 * np.pi * t)),                   # a 10-degree wobble
        (t, 0.5 + 0 * t, 0.4336 + 0 * t, 5.0 * np.sin(t)),            # stays upstream
        (t, 0.9 + 0.1 * t, 0.4336 + 0.01 * t, -20.0 * ramp),          # rides over the plate to the shore side
    ]
    results, st = analyse(synthetic_run(tmp_path, floes))
    modes = [r.mode for r in results]
    assert modes == ["under-turning", "half-turning", "sliding", "not submerged", "carried over"]
    assert results[0].submerged_at_s == pytest.approx(2.5, abs=0.011)
    assert results[0].peak_angle_deg == pytest.approx(180.0, abs=0.5)
    assert results[1].peak_angle_deg == pytest.approx(60.0, abs=0.5)
    assert results[1].reversal_deg > 50.0                           # it turned back
    assert [r.order for r in results] == [1, 2, 3, 0, 0]
    assert results[3].net_dx_m == pytest.approx(0.0) and results[4].carried_over


def test_report_lists_the_wave_target(tmp_path):
    """report.html gives the asked, measured and paddle heights of a run with a wave target
    (summary.json's wave_target, written by wave_target.report_target)."""
    t = np.linspace(0, 4, 41)
    synthetic_run(tmp_path, [(t, 0.5 + 0 * t, 0.4336 + 0 * t, 0 * t)])
    case = json.loads((tmp_path / "case.json").read_text())
    case["wavemaker"] = {"wave": "solitary", "height_m": 0.06, "target_x_m": 2.0}
    (tmp_path / "case.json").write_text(json.dumps(case))
    (tmp_path / "summary.json").write_text(json.dumps({"paddle": {"motion": "solitary"}, "wave_target": {
        "target_x_m": 2.0, "asked_m": 0.06, "measured_m": 0.0594, "ratio": 0.99, "paddle_height_m": 0.0661,
        "method": "calibration"}}))
    make_report(tmp_path, animation=False)
    page = (tmp_path / "report.html").read_text()
    assert "0.06 m asked at x = 2 m; 0.0594 m measured there (99 %)" in page and "0.0661 m" in page


def test_peak_is_taken_before_submergence():
    t = np.linspace(0, 4, 401)
    angle = np.where(t < 2, 20 * t, 40 + 100 * (t - 2))   # 40 degrees at t = 2, then a big spin
    peak, reversal = peak_and_reversal(t, angle, 2.0)
    assert peak == pytest.approx(40.0, abs=0.5) and reversal == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------ coarse runs and reports

@pytest.mark.slow
@pytest.mark.parametrize("name, end_s", [("channel_current", 3.0), ("tank_spilling", 3.0),
                                         ("tank_plunging", 3.0)])
def test_coarse_run_and_report_produce_every_artifact(name, end_s, tmp_path):
    # d = 2 cm with steps up to 2 ms: the d = 1 cm cases' 1 ms scaled with d (the same
    # Courant number at the same speeds)
    summary = run_case(name, tmp_path, ["particles.spacing_m=0.02", f"time.end_time_s={end_s}",
                                        "time.max_dt_s=0.002"])
    result = make_report(tmp_path)
    for f in ("modes.csv", "angles.png", "trajectories.png", "report.html", "bodies.csv", "gauges.csv"):
        assert (tmp_path / f).stat().st_size > 0, f
    assert list(tmp_path.glob("frame_*.png"))
    movie = result["animation"]
    assert movie and movie.endswith((".mp4", ".gif")) and (tmp_path / movie.split("/")[-1]).stat().st_size > 1000
    with open(tmp_path / "modes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["body"]) for r in rows] == [1, 2, 3, 4, 5, 6]
    for r in rows:
        assert r["mode"] in MODES
        assert math.isfinite(float(r["peak_angle_deg"])) and math.isfinite(float(r["net_dx_m"]))
        if r["submerged_at_s"]:
            assert 0.0 <= float(r["submerged_at_s"]) <= summary["simulated_time_s"]
    page = (tmp_path / "report.html").read_text()
    assert "paper" in page and "ms per step" in page and "modes.csv" in page
    _check_seed_case_physics(name, summary, tmp_path)


def _check_seed_case_physics(name, summary, run_dir):
    """What the coarse (d = 2 cm) seed runs must get right, whatever the floes do later.

    - The particle budget closes: fluid now = fluid at the start + particles the inflow
      converted - particles removed (sink, left the domain).
    - Each floe floats at its equilibrium draft (s.g. 0.91, placed there) over the first
      second, before the wave reaches it (the channel's current only carries it): its mean
      height within one spacing d, the resolution at which a particle method knows its
      waterline, and it stays afloat (never sinks by a floe thickness).
    - The wave cases: the crest reaches the gauges in the order of their distance from the
      paddle (those it reaches before the run ends: at least three, the nearest first), and
      the first gauge sees a crest of at least 0.3 H0 (Goring's law made 45 %
      of it in the spilling case at d = 1 cm) and no higher than the highest crest the
      depth there can carry, 0.78 h (McCowan's limit): the linear paddle's crest in the
      spilling case stands above H0, as a steep wave's crest stands above the linear one
      (121 % at d = 1 cm, docs/results.md), but no paddle law may make more than that.
    """
    d = summary["spacing_m"]
    parts = summary["particles"]
    converted = (summary.get("inflow") or {}).get("converted_particles", 0)
    assert parts["by_kind"]["fluid"] == (parts["initial_by_kind"]["fluid"] + converted
                                         - sum(parts["removed"].values()))
    b = read_csv(run_dir / "bodies.csv")
    case = json.loads((run_dir / "case.json").read_text())
    for k in range(1, 7):
        sel = (b["body"] == k) & (b["time_s"] <= 1.0)
        y = b["y_m"][sel]
        assert abs(y.mean() - y[0]) < d, (k, y[0], y.mean())
        assert y.min() > y[0] - case["bodies"][0]["thickness_m"], (k, y.min())
    if case.get("wavemaker") is None:
        return
    H0 = case["wavemaker"]["height_m"]
    crests = sorted(crest_heights(run_dir).values(), key=lambda c: c["x_m"])
    assert 0.3 * H0 <= crests[0]["crest_m"] <= 0.78 * case["wavemaker"]["depth_m"], crests[0]
    arrived = [c for c in crests if c["crest_m"] >= 0.3 * H0]   # gauges the crest reached in the run
    assert len(arrived) >= 3, crests
    assert arrived == crests[:len(arrived)], crests
    times = [c["time_s"] for c in arrived]
    assert times == sorted(times), crests
