"""The seed's cases, the floe analysis and the run report."""
import csv
import json
import math

import numpy as np
import pytest

from mpsfloe.analysis import MODES, Thresholds, analyse, classify, peak_and_turn_back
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

TH = Thresholds(150.0, 30.0, 0.3)


def test_classify_thresholds():
    """(peak, turn back, fully under, carried over): the modes' thresholds, turn back as a
    share of the peak (0.3 here)."""
    assert classify(180.0, 0.0, True, False, TH) == "under-turning"
    assert classify(-160.0, 20.0, True, False, TH) == "under-turning"     # 20 < 0.3 * 160
    assert classify(180.0, 90.0, True, False, TH) == "half-turning"      # over, then back by half
    assert classify(60.0, 30.0, True, False, TH) == "half-turning"
    assert classify(60.0, 10.0, True, False, TH) == "sliding"            # strong, but no turn back
    assert classify(10.0, 10.0, True, False, TH) == "sliding"
    assert classify(10.0, 0.0, False, False, TH) == "not submerged"
    assert classify(200.0, 0.0, False, True, TH) == "carried over"


def synthetic_run(tmp_path, floes):
    """A run directory with a plate (face x = 1.0 m, underside 0.43 m) and floes (0.1 x 0.04 m,
    at d = 1 cm the particle centres lie within 4.5 x 1.5 cm of the centroid) following
    given (t, x, y, angle) series."""
    case = {"case": {"name": "synthetic"}, "domain": {"x_min_m": 0, "x_max_m": 3, "y_min_m": 0, "y_max_m": 1},
            "particles": {"spacing_m": 0.01}, "time": {"end_time_s": 10.0},
            "solids": [{"type": "rectangle", "name": "structure", "x_min_m": 1.0, "x_max_m": 1.6,
                        "y_min_m": 0.43, "y_max_m": 0.47}],
            "bodies": [{"name": "floe", "length_m": 0.1, "thickness_m": 0.04, "count": len(floes)}],
            "analysis": {"structure": "structure", "flow_direction": 1, "under_turning_deg": 150.0,
                         "half_turning_deg": 30.0, "turn_back_share": 0.3},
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


def _ramp(t, t0, t1):
    return np.clip((t - t0) / (t1 - t0), 0.0, 1.0)


def test_modes_over_the_passage_of_synthetic_records(tmp_path):
    """Each mode from records built for it; the floe's leading particle (4.5 cm ahead of a
    level centroid) comes within one spacing of the face (x = 1.0 m) at t = 1.125 s."""
    t = np.linspace(0, 10, 1001)
    x_in = 0.9 + 0.04 * t                                    # the centroid along the channel
    level = 0.4336 + 0 * t                                   # floating at its draft
    dive = np.where(t > 3.0, 0.4336 - 0.05 * (t - 3.0), 0.4336)   # down under the plate from 3 s
    floes = [
        # 1. the floe: tips at the face, passes the face (its centroid at 2.5 s) at 72 deg,
        #    keeps rolling to 180 under the plate without turning back: under-turning
        (t, x_in, dive, 180.0 * _ramp(t, 1.5, 4.0)),
        # 2. a strong rotation (70 deg), back to 20 deg, then under: half-turning
        (t, x_in, dive, 70.0 * _ramp(t, 1.5, 2.5) - 50.0 * _ramp(t, 2.5, 3.5)),
        # 3. goes under with a 10-degree wobble: sliding
        (t, x_in, dive, 10.0 * np.sin(2 * np.pi * t)),
        # 4. stays upstream: no passage
        (t, 0.5 + 0 * t, level, 5.0 * np.sin(t)),
        # 5. rides over the plate to the shore side
        (t, 0.9 + 0.1 * t, 0.4336 + 0.01 * t, -20.0 * _ramp(t, 0, 2)),
        # 6. dips under the face (its centroid 5 cm past it, 3 cm down) and comes back out
        (t, np.where(t < 4, x_in, x_in[400] - 0.04 * (t - 4)), np.where((t > 3) & (t < 5), 0.4036, 0.4336),
         30.0 * np.sin(np.pi * _ramp(t, 2.5, 5.5))),
        # 7. rolls to 170 degrees at the face, turns back to 60, then goes under: half-turning
        (t, x_in, dive, 170.0 * _ramp(t, 1.5, 2.5) - 110.0 * _ramp(t, 2.5, 3.5)),
        # 8. pivots down at the face (its centroid 10 cm below the surface by 3.5 s) while it
        #    turns, and goes on turning under the plate to 180 degrees by 4.5 s
        (t, x_in, np.where(t > 2.0, 0.4336 - 0.1 * _ramp(t, 2.0, 3.0), 0.4336), 180.0 * _ramp(t, 1.5, 4.5)),
        # 9. turned over upstream (diving under the floes in front of it), it comes to the face
        #    8 cm below the surface, its top 6 cm under the underside, and passes beneath
        #    without touching the plate: sliding (its rotation over the passage is the wobble)
        (t, x_in, 0.37 + 0 * t, 180.0 + 5.0 * np.sin(2 * np.pi * t)),
    ]
    results, st = analyse(synthetic_run(tmp_path, floes))
    assert [r.mode for r in results] == ["under-turning", "half-turning", "sliding", "not submerged",
                                         "carried over", "not submerged", "half-turning", "under-turning",
                                         "sliding"]
    r1 = results[0]
    assert r1.passage_start_s == pytest.approx(1.13, abs=0.011)
    # the roll goes on after the centroid passes the face at 72 degrees (2.5 s) until the floe
    # is fully under (its highest particle below 0.43 m, its last past the face), still rolling
    assert 3.0 < r1.submerged_at_s < 4.0 and r1.peak_angle_deg == pytest.approx(180.0, abs=1.0)
    assert r1.turn_back_deg == pytest.approx(0.0)
    assert r1.final_angle_deg == pytest.approx(180.0 * (r1.submerged_at_s - 1.5) / 2.5, abs=0.1)
    # 8: dives steeply, fully under at about 100 degrees, and completes the turn to 180 as it
    # clears the face (a floe length past it): under-turning, not sliding
    r8 = results[7]
    assert r8.mode == "under-turning" and 80.0 < r8.final_angle_deg < 130.0
    assert results[1].peak_angle_deg == pytest.approx(70.0, abs=0.5)
    assert results[1].turn_back_deg == pytest.approx(50.0, abs=0.5)
    assert results[6].turn_back_deg == pytest.approx(110.0, abs=0.5)
    assert math.isnan(results[3].passage_start_s) and math.isnan(results[3].submerged_at_s)
    assert math.isnan(results[5].submerged_at_s) and results[5].passage_end_s > 4.0
    assert results[4].carried_over and math.isnan(results[4].submerged_at_s)
    order = {r.body: r.order for r in results}
    assert sorted(order[b] for b in (1, 2, 3, 7, 8, 9)) == [1, 2, 3, 4, 5, 6] and order[4] == order[5] == order[6] == 0
    r9 = results[8]
    # (its wobble tips a corner up to 0.1 cm ahead of a level floe's, 0.03 s at 4 cm/s)
    assert r9.passage_start_s == pytest.approx(1.13, abs=0.03) and abs(r9.peak_angle_deg) <= 10.0   # the wobble
    assert r9.submerged_at_s == pytest.approx(3.63, abs=0.03)      # its last particle past the face
    assert results[3].net_dx_m == pytest.approx(0.0)


def test_fully_under_needs_the_whole_floe_below_the_underside(tmp_path):
    """A floe whose centroid is under the plate but whose top particles are not is not yet
    fully under: the centroid 1.4 cm below the underside with the floe level (its top
    particles 0.1 cm above it) is not; 1.6 cm below, it is."""
    t = np.linspace(0, 2, 201)
    x = 1.2 + 0 * t
    y = np.where(t < 1.0, 0.43 - 0.014, 0.43 - 0.016)
    results, _ = analyse(synthetic_run(tmp_path, [(t, x, y, 0 * t)]))
    assert results[0].submerged_at_s == pytest.approx(1.0, abs=0.011)


def test_peak_and_turn_back_over_a_window():
    t = np.linspace(0, 4, 401)
    angle = np.where(t < 2, 20 * t, 40 - 10 * (t - 2))     # 40 degrees at t = 2, then 20 back
    peak, back, final = peak_and_turn_back(angle, 100, 400)
    assert peak == pytest.approx(20.0, abs=0.1) and back == pytest.approx(20.0, abs=0.1)
    assert final == pytest.approx(0.0, abs=0.1)            # relative to the window's start
    peak, back, final = peak_and_turn_back(angle, 0, 200)
    assert peak == pytest.approx(40.0, abs=0.1) and back == pytest.approx(0.0, abs=1e-9)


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


# ------------------------------------------------------------------ coarse runs and reports

@pytest.mark.slow
@pytest.mark.parametrize("name, end_s", [("channel_current", 3.0), ("tank_spilling", 3.0),
                                         ("tank_plunging", 3.0)])
def test_coarse_run_and_report_produce_every_artifact(name, end_s, tmp_path):
    # d = 2 cm with steps up to 2 ms in the channel, the d = 1 cm case's 1 ms scaled with d
    # (the same Courant number at the same speeds); the wave cases keep their 1 ms (at 2 ms
    # the plunging wave, its paddle calibrated to H0 at the slope's toe, threw a floe off
    # the plate's face at 34 m/s at 2.9 s)
    dt_s = 0.002 if name == "channel_current" else 0.001
    summary = run_case(name, tmp_path, ["particles.spacing_m=0.02", f"time.end_time_s={end_s}",
                                        f"time.max_dt_s={dt_s}"])
    result = make_report(tmp_path)
    for f in ("modes.csv", "angles.png", "trajectories.png", "report.html", "bodies.csv", "gauges.csv",
              "loads.csv", "loads.png", "gauges.png"):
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
    assert "Paper:" in page and "ms per step" in page and "modes.csv" in page
    assert ("<th>paper</th>" in page) == bool(load_case(name)[0].report.paper_modes)
    if name == "channel_current":   # floe 1 starts 2 cm from the plate's face: it has a passage
        assert (tmp_path / "passage_1.png").stat().st_size > 0 and "passage_1.png" in page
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
      depth there can carry, 0.827 h (the highest solitary wave, Longuet-Higgins & Fenton
      1974; McCowan's 0.78 h is where a crest starts to break): the paddles are calibrated
      to H0 at the slope's toe, and at d = 2 cm, where the coarse lattice takes more of the
      wave on its way, the plunging case's crest stands at 0.79 h at the first gauge and
      breaks down to H0 by the toe; no paddle may make more than the highest wave.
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
    assert 0.3 * H0 <= crests[0]["crest_m"] <= 0.827 * case["wavemaker"]["depth_m"], crests[0]
    arrived = [c for c in crests if c["crest_m"] >= 0.3 * H0]   # gauges the crest reached in the run
    assert len(arrived) >= 3, crests
    assert arrived == crests[:len(arrived)], crests
    times = [c["time_s"] for c in arrived]
    assert times == sorted(times), crests


def test_the_report_of_a_case_without_the_papers_modes_and_a_misnamed_structure(tmp_path):
    """The report fits any case: without [report] paper_modes it has no paper column; a
    structure named in [analysis] that is not a rectangle solid is refused, naming those there are."""
    from mpsfloe.config import CaseError
    t = np.linspace(0, 4, 41)
    synthetic_run(tmp_path, [(t, 0.5 + 0 * t, 0.4336 + 0 * t, 0 * t)])
    make_report(tmp_path, animation=False)
    assert "<th>paper</th>" not in (tmp_path / "report.html").read_text()
    with pytest.raises(CaseError, match="its rectangle solids: 'structure', 'weir'"):
        load_case("channel_current", ['analysis.structure="deck"'])


def test_check_preview_writes_the_particles_and_a_labelled_picture(tmp_path, capsys):
    """`mpsfloe check CASE --preview DIR`: preview.vtu holds every particle of the case before
    the run, and preview.png labels every solid, body, fluid region, sink, gauge and the inflow."""
    import meshio
    from mpsfloe.cli import main
    from mpsfloe.report import write_preview
    from mpsfloe.simulation import Simulation
    assert main(["check", "floe_at_plate", "--set", "particles.spacing_m=0.02", "--preview", str(tmp_path)]) == 0
    assert "preview:" in capsys.readouterr().out
    case, _ = load_case("floe_at_plate", ["particles.spacing_m=0.02"])
    sim = Simulation(case)
    assert meshio.read(tmp_path / "preview.vtu").points.shape[0] == sim.particles.count
    assert (tmp_path / "preview.png").stat().st_size > 10_000
    _, _, labels = write_preview(case, sim.particles, tmp_path / "again")
    for text in ("solid 'structure'", "solid 'weir'", "floe", "water 'channel'", "sink 'spill'",
                 "gauge 'before_structure'", "inflow"):
        assert text in labels, text


@pytest.mark.slow
def test_the_python_api_runs_a_case_and_reads_its_outputs(tmp_path):
    """mpsfloe.run / load_case with keyword overrides, and the readers' DataFrames."""
    import mpsfloe
    case = mpsfloe.load_case("floe_at_plate", particles__spacing_m=0.02)
    assert case.particles.spacing_m == 0.02
    run_dir = mpsfloe.run("floe_at_plate", out=tmp_path / "fap", end_time_s=0.2, report=True,
                          particles__spacing_m=0.02, overrides={"time.max_dt_s": 0.004})
    bodies = mpsfloe.read_bodies(run_dir)
    assert list(bodies.columns[:4]) == ["time_s", "body", "name", "x_m"] and bodies["time_s"].max() == pytest.approx(0.2)
    loads = mpsfloe.read_loads(run_dir)
    assert set(loads["name"]) == {"channel", "structure", "weir"}
    contacts = mpsfloe.read_contacts(run_dir)
    assert list(contacts.columns[:4]) == ["start_s", "end_s", "body", "obstacle"]
    assert mpsfloe.read_modes(run_dir)["mode"].iloc[0] in MODES
    assert mpsfloe.read_gauges(run_dir)["gauge"].nunique() == 4
    assert mpsfloe.read_summary(run_dir)["simulated_time_s"] == pytest.approx(0.2)
    logs = mpsfloe.load_case("pier_driftwood", bodies=[{"name": "log", "shape": "circle", "diameter_m": 0.05,
                                                        "center_m": [1.0, 0.3], "specific_gravity": 0.6}])
    assert [(b.name, b.shape, b.diameter_m) for b in logs.bodies] == [("log", "circle", 0.05)]
    from mpsfloe.config import CaseError
    with pytest.raises(CaseError, match="spacing_m"):
        mpsfloe.load_case("floe_at_plate", particles__spacing_m=-1.0)
