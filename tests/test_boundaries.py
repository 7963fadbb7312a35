"""Open and moving boundaries: inflow, weir and sink, the piston wavemaker, gauges."""
import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from scipy.integrate import quad

from mpsfloe import waves
from mpsfloe.config import CaseError, builtin_cases, load_case, validate_case
from mpsfloe.simulation import Simulation
from mpsfloe.state import FLUID, INFLOW_WALL, PADDLE
from mpsfloe.validation import channel_metrics, crest_heights, read_csv, run_case

pytestmark = pytest.mark.slow    # whole-case simulations: `make test-fast` leaves them out


@pytest.fixture(scope="module")
def channel_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("channel")
    run_case("open_channel", out, ["time.end_time_s=10.0"])
    return out


def test_channel_discharge_depth_and_particle_budget(channel_run):
    r = channel_metrics(channel_run, spin_up_s=1.0)
    # mass conservation through mid-channel: U h within 5 %, averaged over 1-10 s (the
    # start excites a seiche of about 1.8 s that swings the discharge by 20 %; a shorter
    # window holds a fraction of a swing and its mean moves by several per cent)
    assert r.discharge_m2_s == pytest.approx(r.target_discharge_m2_s, rel=0.05)
    # the weir holds the depth: the 0.5 s running mean of the surface within 1 d of 0.2 m
    assert r.depth_running_min_m > r.target_depth_m - r.spacing_m
    assert r.depth_running_max_m < r.target_depth_m + r.spacing_m
    # no pile-up, no drain: the particle count stays within 5 % while the weir spills
    counts = np.array(r.particle_counts)
    assert np.abs(counts / counts[0] - 1).max() < 0.05
    assert r.removed > 100


def test_ids_unique_and_removed_particles_never_return(channel_run):
    r = channel_metrics(channel_run, spin_up_s=1.0)
    assert r.ids_unique
    assert r.removed_ids_returned == 0
    summary = json.loads((channel_run / "summary.json").read_text())
    assert summary["inflow"]["converted_particles"] > 200


def test_inflow_profile_converts_particles_with_their_layer_speed():
    case, _ = load_case("open_channel", ["time.end_time_s=0.5"])
    data = case.model_dump()
    data["inflow"]["velocity_m_s"] = None
    data["inflow"]["profile"] = [[0.0, 0.05], [0.2, 0.15]]   # u = 0.05 + 0.5 y
    sim = Simulation(validate_case(data, "test"))
    inflow = sim.inflow
    block_start = (sim.particles.kind == INFLOW_WALL).sum()
    sim.run()
    s = sim.particles
    block = s.kind == INFLOW_WALL
    # the block keeps its thickness: new rows come with the periodic rebuild, or sooner
    # when a layer falls a whole row behind, so a layer is short of two rows at most
    assert block_start - 2 * inflow.levels_m.size <= block.sum() <= block_start
    # every block particle moves at its layer's speed
    assert s.vel_m_s[block, 0] == pytest.approx(0.05 + 0.5 * s.pos_m[block, 1], rel=1e-9)
    assert inflow.converted > 0


@pytest.fixture(scope="module")
def solitary_run(tmp_path_factory):
    """The built-in solitary_wave case as it stands: the refined scheme with the wave
    cases' corrected pair form and a cap of two spacings, from the square lattice. Its
    crest 1-2 m out is +2.5 to +5.8 % off H (one run; under the
    plain pair form and a 1 cm cap -5.3 to +1.7 % in four runs, the standard scheme -8 to +5 %;
    docs/validation.md, "The wave cases' cap")."""
    out = tmp_path_factory.mktemp("solitary")
    run_case("solitary_wave", out)
    return out


def test_solitary_wave_crest_height_within_10_percent(solitary_run):
    H = 0.06
    crests = crest_heights(solitary_run)
    paddle_x = 0.3
    checked = 0
    for g in crests.values():
        if 1.0 <= g["x_m"] - paddle_x <= 2.0:
            assert g["crest_m"] == pytest.approx(H, rel=0.10), g
            checked += 1
    assert checked >= 2
    # the crest travels at about c = sqrt(g (h + H)): G2 -> G4 (1.0 m) within 10 %
    c = (crests["G4"]["x_m"] - crests["G2"]["x_m"]) / (crests["G4"]["time_s"] - crests["G2"]["time_s"])
    assert c == pytest.approx(waves.solitary_celerity(H, 0.2), rel=0.10)


def test_solitary_paddle_stroke_and_outputs(solitary_run):
    p = read_csv(solitary_run / "paddle.csv")
    assert p["displacement_m"][-1] == pytest.approx(math.sqrt(16 * 0.06 * 0.2 / 3), rel=3e-3)
    assert (p["force_N_per_m"][1:] > 0).all()    # (no pressure is solved before the first step)
    # the push on the paddle at rest (its mean over 0.03-0.1 s, while it has moved less
    # than 0.2 mm) is the hydrostatic rho g h^2 / 2 within 3 % (the claim of
    # docs/validation.md; measured -1.5 % with the corrected pair form, -1.5 to -2.3 % in
    # four runs of the plain one; the first sample, at
    # 0.01 s, is the start's transient, checked with the standard scheme below)
    early = (p["time_s"] >= 0.03 - 1e-9) & (p["time_s"] <= 0.1 + 1e-9)
    assert early.sum() >= 5 and p["displacement_m"][early].max() < 2e-4
    assert p["force_N_per_m"][early].mean() == pytest.approx(1000 * 9.81 * 0.2 ** 2 / 2, rel=0.03)
    g = read_csv(solitary_run / "gauges.csv")
    assert set(g) >= {"time_s", "gauge", "x_m", "y_m", "eta_m", "pressure_Pa"}


def test_paddle_push_at_rest_is_hydrostatic_with_the_standard_scheme(tmp_path):
    """The push on the paddle at rest, its first sample, is rho g h^2 / 2 within 3 % with
    the standard scheme (the claim of docs/validation.md; measured +2.4 %). The refined
    scheme's first sample reads 0.918 of it: its pressure builds up from rest over the
    first steps (0.96 and 0.98 of it at the next two samples, the paddle already moving)."""
    run_case("solitary_wave", tmp_path, ['mps.scheme="standard"', "time.end_time_s=0.02", "output.vtu=false"])
    p = read_csv(tmp_path / "paddle.csv")
    assert p["force_N_per_m"][1] == pytest.approx(1000 * 9.81 * 0.2 ** 2 / 2, rel=0.03)


def test_cnoidal_single_wave_height_and_stroke(tmp_path):
    H, T, h = 0.04, 2.0, 0.2
    run_case("solitary_wave", tmp_path, ["wavemaker.wave=\"cnoidal\"", f"wavemaker.height_m={H}",
                                         f"wavemaker.period_s={T}", "time.end_time_s=2.0",
                                         "output.vtu=false"])
    crests = crest_heights(tmp_path)
    assert crests["G1"]["crest_m"] == pytest.approx(H, rel=0.15)
    wave = waves.cnoidal_wave(H, T, h)
    stroke, _ = quad(lambda t: wave.celerity_m_s * float(waves.single_cnoidal_elevation(t, wave))
                     / (h + float(waves.single_cnoidal_elevation(t, wave))), 0, T, limit=200)
    p = read_csv(tmp_path / "paddle.csv")
    assert p["displacement_m"][-1] == pytest.approx(stroke, rel=1e-3)


def test_an_absorbing_paddle_lets_the_returning_wave_out(tmp_path):
    """wavemaker.absorption (waves.py eq. A1): the solitary wave (H/h = 0.3) comes back
    from the end wall and reaches the paddle at about 4.2 s; the absorbing paddle moves
    back with it, so the crest it sends out again is at most a fifth of the returning one
    at G3 and G4 (validation.paddle_reflection: means over 0.6 s about each crest's
    arrival). Measured at d = 2 cm -0.01 and -0.03 with the wave cases' corrected pair
    form (0.09 and 0.14 under the plain pair form), at d = 1 cm -0.03 and -0.01; a
    paddle that does not absorb sends out 0.92 and 0.95 of it (d = 1 cm). Before anything
    comes back the absorbing paddle makes the crest the paddle without absorption makes:
    at G1 within 3 % (measured -0.9 %). (That crest, three particles high at d = 2 cm,
    reads 1.14 H with the corrected form and 1.00 H with the plain one; the asked height
    is checked at d = 1 cm, test_solitary_wave_crest_height_within_10_percent.)"""
    from mpsfloe.validation import paddle_reflection
    coarse = ["particles.spacing_m=0.02", "output.vtu=false"]
    run_case("solitary_wave", tmp_path / "on", ["wavemaker.absorption=true", "time.end_time_s=5.8", *coarse])
    reflection = paddle_reflection(tmp_path / "on")
    assert set(reflection) == {"G3", "G4"}
    for name, r in reflection.items():
        assert r["back_mean_m"] > 0.02, (name, r)           # the wall's reflection reached the gauge
        assert abs(r["reflection"]) < 0.2, (name, r)
    run_case("solitary_wave", tmp_path / "off", ["wavemaker.absorption=false", "time.end_time_s=2.0", *coarse])
    made = crest_heights(tmp_path / "on")["G1"]["crest_m"]
    assert made == pytest.approx(crest_heights(tmp_path / "off")["G1"]["crest_m"], rel=0.03)


def test_still_paddle_leaves_the_tank_at_rest():
    """A "still" paddle is a wall: it stays where it is, nothing leaks behind it, and the
    water's rms speed over 0.5-1 s (the scheme's own still-water noise, about 0.02 m/s under
    the wave cases' stages) is within 10 % of that of the same tank with a wall in the
    paddle's place (measured +0.9 %): a paddle that pumped or leaked would stir more."""
    import copy
    data = tomllib.loads(builtin_cases()["solitary_wave"].read_text())
    data["wavemaker"]["wave"] = "still"
    for section in (data["domain"], data["solids"][0], data["fluid_regions"][0]):
        section["x_max_m"] = 0.8
    data["time"].update(end_time_s=1.0, max_dt_s=0.001)
    data["gauges"] = []
    walled = copy.deepcopy(data)
    del walled["wavemaker"]
    walled["solids"][0]["x_min_m"] = data["wavemaker"]["x_m"]   # the tank's own wall at the paddle's face

    def rms_speed(case_data):
        sim = Simulation(validate_case(case_data, "still paddle"))
        paddle_x = np.sort(sim.particles.pos_m[sim.particles.kind == PADDLE, 0])
        speeds = []
        while sim.time_s < 1.0 - 1e-12:
            sim.step()
            f = sim.particles.kind == FLUID
            if sim.time_s > 0.5:
                speeds.append(np.sqrt((sim.particles.vel_m_s[f] ** 2).sum(axis=1).mean()))
        s = sim.particles
        assert np.array_equal(np.sort(s.pos_m[s.kind == PADDLE, 0]), paddle_x)   # it did not move
        assert s.pos_m[s.kind == FLUID, 0].min() > 0.3     # nothing leaks behind it
        return float(np.mean(speeds))

    paddle_rms = rms_speed(data)
    wall_rms = rms_speed(walled)
    assert paddle_rms == pytest.approx(wall_rms, rel=0.10)


def test_timeseries_paddle_from_csv(tmp_path):
    t = np.linspace(0, 1, 11)
    (tmp_path / "motion.csv").write_text("time_s,displacement_m\n" +
                                         "".join(f"{a},{0.01 * a}\n" for a in t))
    case, _ = load_case("solitary_wave", ["wavemaker.wave=\"timeseries\"",
                                          f"wavemaker.file=\"{tmp_path / 'motion.csv'}\""])
    from mpsfloe.boundaries import paddle_motion
    motion = paddle_motion(case.wavemaker, 9.81)
    assert motion.displacement(0.5) == pytest.approx(0.005, abs=1e-4)
    assert motion.stroke_m == pytest.approx(0.01)


@pytest.mark.parametrize("override, words", [
    ("wavemaker.height_m=-0.1", "height_m"),
    ("wavemaker.wave=\"cnoidal\"", "period_s"),
    ("wavemaker.x_m=5.0", "wavemaker.x_m"),
    ("gauges.0.x_m=9.0", "gauges.0"),
])
def test_bad_wavemaker_and_gauge_keys(override, words):
    with pytest.raises(CaseError, match=words.replace(".", r"\.")):
        load_case("solitary_wave", [override])


def test_bad_inflow_and_missing_wave_file_exit_2(tmp_path):
    with pytest.raises(CaseError, match="exactly one of velocity_m_s and profile"):
        load_case("open_channel", ["inflow.profile=[[0.0, 0.1], [0.2, 0.1]]"])
    with pytest.raises(CaseError, match="inflow block"):
        load_case("open_channel", ["inflow.x_m=-0.05"])
    r = subprocess.run([sys.executable, "-m", "mpsfloe", "run", "solitary_wave", "--out", str(tmp_path / "r"),
                        "--set", "wavemaker.wave=\"timeseries\"", "--set", "wavemaker.file=\"nope.csv\""],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert "nope.csv" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_wavemaker_inflow_and_bodies_work_together(tmp_path):
    """A floe on the solitary wave (coarse): paddle, gauges and bodies in one run."""
    floe = ('bodies=[{name="floe", length_m=0.1, thickness_m=0.04, center_m=[1.5, 0.1836],'
            ' specific_gravity=0.91}]')
    summary = run_case("solitary_wave", tmp_path, ["particles.spacing_m=0.02", "time.end_time_s=1.5",
                                                  floe])
    b = read_csv(tmp_path / "bodies.csv")
    assert b["x_m"][-1] > b["x_m"][0] + 0.01   # the wave carries the floe shoreward
    assert summary["bodies"] == 1 and summary["paddle"]["stroke_m"] > 0.2
    assert set(summary["particles"]["by_kind"]) == {"fluid", "wall", "dummy", "paddle", "body"}
    floe = floe.replace("1.5, 0.1836", "0.6, 0.1836")
    summary = run_case("open_channel", tmp_path / "channel", ["time.end_time_s=2.0", floe])
    b = read_csv(tmp_path / "channel" / "bodies.csv")
    # it drifts with the current: U t within 15 % (the water over its draft moves at 0.094-0.113
    # m/s over these 2 s, the start's seiche; measured +1.8 %)
    assert b["x_m"][-1] - b["x_m"][0] == pytest.approx(0.1 * 2.0, rel=0.15)
    assert summary["particles"]["removed"]["sink"] > 0


def test_weir_laws_against_their_closed_forms():
    """Rehbock's sharp-crested law at H = 0.1 m over a 0.5 m weir: C_d = 0.611 + 0.08 * 0.2 =
    0.627, q = (2/3) 0.627 sqrt(2 g) 0.1^1.5 = 0.05855 m^2/s; the ideal broad-crested weir
    passing 0.045 m^2/s from 0.45 m deep: E = 1.5 (q^2/g)^(1/3) = 0.08871 m less the approach
    velocity head 0.1^2 / 2g = 0.00051 m. The crest puts the surface back at the depth."""
    from mpsfloe.hydraulics import broad_crested_head_m, sharp_crested_head_m, weir_crest_m
    q = (2 / 3) * 0.627 * np.sqrt(2 * 9.81) * 0.1 ** 1.5
    assert sharp_crested_head_m(q, 0.5) == pytest.approx(0.1, rel=1e-9)
    assert broad_crested_head_m(0.045, 0.45) == pytest.approx(1.5 * (0.045 ** 2 / 9.81) ** (1 / 3) - 0.1 ** 2 / 19.62,
                                                              rel=1e-12)
    crest = weir_crest_m("sharp_crested", 0.135, 0.0, 0.45)
    assert crest + sharp_crested_head_m(0.135, crest) == pytest.approx(0.45, abs=1e-9)


@pytest.mark.parametrize("speed, crest", [(0.1, 0.37), (0.2, 0.32), (0.3, 0.28)])
def test_the_weir_crest_follows_the_inflow(speed, crest):
    """[weir] in channel_current: the crest (and the spill's top) from the inflow's discharge
    by the sharp-crested law, on the nearest face of the d = 1 cm lattice (0.3663, 0.3191 and
    0.2812 m unrounded: hydraulics.weir_crest_m)."""
    case, _ = load_case("channel_current", [f"inflow.velocity_m_s={speed}"])
    weir = next(s for s in case.solids if s.name == "weir")
    assert weir.y_max_m == pytest.approx(crest, abs=1e-12) and case.sinks[0].y_max_m == weir.y_max_m


@pytest.mark.parametrize("override, words", [
    ('weir.solid="nothing"', "weir.solid 'nothing' is not a rectangle solid"),
    ('weir.sinks=["drain"]', "no sink named 'drain'"),
    ("inflow.velocity_m_s=3.0", "too large for this depth"),
])
def test_bad_weir_keys_are_named(override, words):
    with pytest.raises(CaseError, match=words):
        load_case("channel_current", [override])


def _mean_face_loads(case_name: str, faces: dict, t_from_s: float, end_s: float):
    """The mean over t_from_s..end_s of every step's load (F_x, F_y, M) on each face of
    `faces` (name: a mask function of the particles: the first-row wall particles it keeps),
    from the step's wall pressures (loads.wall_load), in the case at rest at d = 1 cm under
    its own (default) scheme; and the run's loads.csv summary per solid over the same window."""
    from mpsfloe.loads import FIRST_ROW_DEPTH_D, face_segments, wall_load
    from mpsfloe.state import THIN_WALL, WALL
    case, _ = load_case(case_name, [f"time.end_time_s={end_s}"])
    sim = Simulation(case)
    sums = {k: np.zeros(3) for k in faces}
    count = 0

    def observe(sim):
        nonlocal count
        if sim.time_s < t_from_s - 1e-9:
            return
        s = sim.particles
        first = np.flatnonzero(((s.kind == WALL) | (s.kind == THIN_WALL))
                               & (sim.geometry.depth_at(s.pos_m) <= FIRST_ROW_DEPTH_D))
        owner, normal = face_segments(sim.geometry, s.pos_m[first])
        j = first[owner]
        for k, pick in faces.items():
            sel = pick(s, j, normal)
            sums[k] += wall_load(s.pos_m[j[sel]], s.pressure_Pa[j[sel]], normal[sel], case.particles.spacing_m,
                                 case.fluid.density_kg_m3, sim.model.gravity_m_s2, (0.0, 0.0))
        count += 1
    sim.run(observe=observe)
    return {k: v / count for k, v in sums.items()}, sim


def test_hydrostatic_loads_on_a_tank_wall_and_its_bed():
    """The water at rest (hydrostatic, H = 0.3 m, 0.5 m wide) pushes the tank's right wall
    out by rho g H^2 / 2 = 441.5 N/m and its bed down by rho g H B = 1471.5 N/m, within 2 %
    (the face pressures from the wall rows, loads.py), over 0.5-1 s."""
    rho_g, H, B = 1000.0 * 9.81, 0.3, 0.5
    loads, sim = _mean_face_loads("hydrostatic", {
        "right wall": lambda s, j, n: (s.solid[j] == 0) & (n[:, 0] < -0.5),
        "bed": lambda s, j, n: (s.solid[j] == 0) & (n[:, 1] > 0.5)}, 0.5, 1.0)
    assert loads["right wall"][0] == pytest.approx(rho_g * H * H / 2, rel=0.02)
    assert abs(loads["right wall"][1]) < 1e-9
    assert loads["bed"][1] == pytest.approx(-rho_g * H * B, rel=0.02)
    # the wall's load acts a third of the way up: its moment about the bed's level, rho g H^3 / 6
    assert -loads["right wall"][2] == pytest.approx(rho_g * H ** 3 / 6, rel=0.03)
    assert sim.loads.names == ["tank"]


def test_the_water_lifts_the_seed_plate_by_its_submerged_underside(tmp_path):
    """plate_at_rest: the plate (0.3 m long) with its underside 2 cm below the still surface
    takes rho g h L = 58.9 N/m up, within 2 %, in loads.csv (mean over 0.5-1 s), with no net
    horizontal force or moment about its centre (the ends' pushes cancel). Its pressure line
    along the underside (pressure_lines.csv) reads rho g h = 196 Pa within 2 % on average
    over its 31 points (as the lift) and within 5 % at each (measured -4.7 to +1.9 %; the tank
    at rest's time-averaged pressure ranges over -1.8 to +3.4 % of the local hydrostatic one
    in its interior, docs/validation.md's still-water table, and this underside is only two
    spacings deep), and the one down the tank's right wall rho g (H - y) within 2 % of rho g
    H at each point."""
    from mpsfloe.validation import read_csv, run_case
    run_case("plate_at_rest", tmp_path, ["time.end_time_s=1.0", "output.vtu=false",
                                         'pressure_lines=[{name="underside", start_m=[0.35, 0.28], end_m=[0.65, 0.28]},'
                                         ' {name="wall", start_m=[1.0, 0.02], end_m=[1.0, 0.28], points=14}]'])
    lines = read_csv(tmp_path / "pressure_lines.csv")
    late = lines["time_s"] >= 0.5
    rho_g = 1000.0 * 9.81
    under = late & (lines["line"] == "underside")
    assert len(np.unique(lines["x_m"][under])) == 31 and np.ptp(lines["s_m"][under]) == pytest.approx(0.3)
    assert lines["pressure_Pa"][under].mean() == pytest.approx(rho_g * 0.02, rel=0.02)
    for x in np.unique(lines["x_m"][under]):
        p = lines["pressure_Pa"][under & (lines["x_m"] == x)].mean()
        assert p == pytest.approx(rho_g * 0.02, rel=0.05), f"underside at x = {x:.3f} m: {p:.1f} Pa"
    wall = late & (lines["line"] == "wall")
    assert len(np.unique(lines["y_m"][wall])) == 14
    for y in np.unique(lines["y_m"][wall]):
        p = lines["pressure_Pa"][wall & (lines["y_m"] == y)].mean()
        assert p == pytest.approx(rho_g * (0.3 - y), abs=0.02 * rho_g * 0.3), f"wall at y = {y:.3f} m: {p:.1f} Pa"
    loads = read_csv(tmp_path / "loads.csv")
    plate = (loads["name"] == "structure") & (loads["time_s"] >= 0.5)
    fy = float(np.mean(loads["fy_N_per_m"][plate]))
    assert fy == pytest.approx(1000.0 * 9.81 * 0.02 * 0.3, rel=0.02)
    assert abs(float(np.mean(loads["fx_N_per_m"][plate]))) < 0.02 * fy
    assert abs(float(np.mean(loads["moment_N"][plate]))) < 0.02 * fy * 0.3
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["loads"]["structure"]["peak_N_per_m"] >= fy
