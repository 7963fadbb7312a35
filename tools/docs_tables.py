"""Write the measured tables of README.md and docs/validation.md from docs/img/results.json.

`mpsfloe validate` writes results.json; this script (`make docs`) turns it into the
tables between the markers

    <!-- generated from docs/img/results.json: NAME -->
    ...
    <!-- end generated -->

so that no number in them can drift from the measurement. `--check` rewrites nothing
and exits with status 1, naming the stale block, if a file differs from what it would
write (a test runs it in CI).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "img" / "results.json"
BLOCK = re.compile(r"(<!-- generated from docs/img/results\.json: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)"
                   r"(<!-- end generated -->)", re.S)


def pct(x: float, digits: int = 1) -> str:
    return f"{100 * x:+.{digits}f} %"


def span(values, digits: int = 1) -> str:
    lo, hi = min(values), max(values)
    return pct(lo, digits) if round(lo, 3 + digits) == round(hi, 3 + digits) else \
        f"{pct(lo, digits)} to {pct(hi, digits)}"


def wave_depth_m() -> tuple[float, float]:
    """The still-water depth at the paddle and the paddle's x of the built-in solitary_wave case."""
    case = tomllib.loads((ROOT / "src" / "mpsfloe" / "cases" / "solitary_wave.toml").read_text())
    return case["wavemaker"]["depth_m"], case["wavemaker"]["x_m"]


def hydrostatic_rows(h: dict) -> dict:
    H = h["depth_m"]
    mid = [e for e, y in zip(h["pressure_rel_error"], h["bin_centres_m"]) if 0.1 * H < y < 0.7 * H]
    return {"bands": span(mid), "bed": pct(h["bottom_wall_Pa"] / h["bottom_exact_Pa"] - 1),
            "rms": f"{h['final_rms_speed_m_s']:.3f} m/s", "max": f"{h['max_speed_m_s']:.2f} m/s"}


def dam_rows(dams: list[dict]) -> list[tuple[str, str, str]]:
    out = []
    for r in dams:
        T, e = r["T_ref"], r["rel_error"]
        late = [x for t, x in zip(T, e) if t >= 1.8]
        early = [x for t, x in zip(T, e) if 0.85 <= t < 1.8]
        out.append((f"L/d = {r['L_over_d']:g}, {r.get('scheme', 'standard')} scheme", span(early), span(late),
                    f"within {100 * r['rel_error_after_offset_max']:.1f} % at dT = {r['release_offset_T']:g}"))
    return out


def crest_speed_m_s(crests: dict) -> float:
    """Least-squares slope of gauge position against crest arrival time."""
    xs = [c["x_m"] for c in crests.values()]
    ts = [c["time_s"] for c in crests.values()]
    n = len(xs)
    tm, xm = sum(ts) / n, sum(xs) / n
    return sum((t - tm) * (x - xm) for t, x in zip(ts, xs)) / sum((t - tm) ** 2 for t in ts)


def impact_rows(impact: dict) -> list[tuple[str, str, str]]:
    """The dam break's energy and far-wall pressure, one row each, both schemes."""
    if not impact:
        return []
    names = list(impact)
    energy = ", ".join(f"{k} {100 * v['energy_largest_rise']:.2f} %" for k, v in impact.items())
    rough = ", ".join(f"{k} {v['roughness_Pa']:.0f} Pa" for k, v in impact.items())
    first = impact[names[0]]
    return [(f"dam break: fluid energy (d = {first['spacing_m'] * 100:g} cm, to 1.5 s)",
             "never rises", f"largest rise above its lowest so far: {energy} of the start"),
            (f"dam break: far-wall pressure at y = {first['probe_y_m']:g} m", "rise, plateau, decay",
             f"as expected in both schemes; roughness (rms about the 0.1 s mean): {rough}")]


def still_water_rows(sw: dict) -> list[tuple[str, str, str]]:
    """Issue 12's still-water figures, refined against standard."""
    if "standard" not in sw or "refined" not in sw:
        return []
    st, rf = sw["standard"], sw["refined"]
    return [("still water over 4-5 s, hydrostatic tank (d = 1 cm), refined scheme",
             "rms <= 0.01 m/s, largest <= 0.05 m/s; interior pressure <= 2 % rms; bed probe <= 2 % of rho g H",
             f"{rf['rms_speed_m_s']:.4f} m/s rms, {rf['max_speed_m_s']:.3f} m/s at most; "
             f"{100 * rf['pressure_rms_rel_error']:.1f} %; {100 * rf['bed_probe_range_rel']:.1f} % "
             f"(standard: {st['rms_speed_m_s']:.3f}, {st['max_speed_m_s']:.2f} m/s; "
             f"{100 * st['pressure_rms_rel_error']:.1f} %; {100 * st['bed_probe_range_rel']:.0f} %)"),
            ("floe at rest after 1 s (floe_at_rest, d = 1 cm), refined scheme",
             "tilt <= 1 degree, heave within 0.2 d",
             f"{rf['floe_tilt_deg']:.2f} degrees, heave {rf['floe_heave_d'][0]:+.2f} to {rf['floe_heave_d'][1]:+.2f} d, "
             f"drift {100 * rf['floe_drift_m']:.2f} cm (standard: {st['floe_tilt_deg']:.1f} degrees, "
             f"{100 * st['floe_drift_m']:.1f} cm)")]


def paddle_rows(runs: dict) -> list[tuple[str, str, str]]:
    """The short crest of each paddle law at the first gauge."""
    if "linear" not in runs:
        return []
    from mpsfloe import waves
    lin = runs["linear"]
    g = next(iter(lin["gauges"].values()))
    k = waves.linear_wavenumber(lin["period_s"], 0.2)                   # the solitary_wave tank's depth
    second = g["linear_m"] + waves.stokes_bound_second_m(2 * g["linear_m"], k, 0.2)
    row = (f"single short crest (kh = {lin['kh']:.2f}), linear paddle law, {g['distance_m']:g} m out",
           "H, and linear theory from the paddle's motion with the second-order Stokes crest (eq. S2) ± 15 %",
           f"{100 * g['crest_m'] / lin['height_m']:.0f} % of H, {pct(g['crest_m'] / g['linear_m'] - 1)} against linear "
           f"theory, {pct(g['crest_m'] / second - 1)} against its second-order crest")
    if "long_wave" in runs:
        gl = next(iter(runs["long_wave"]["gauges"].values()))
        row = (*row[:2], f"{row[2]} (Goring's law: {100 * gl['crest_m'] / lin['height_m']:.0f} % of H)")
    return [row]


def sloshing_rows(runs: dict) -> list[tuple[str, str, str]]:
    """README rows of the sloshing box: each run's period and damping of its first mode."""
    return [(f"sloshing box, first mode (kh = {r['kh']:.2f}, a = {100 * r['initial_amplitude_m']:.0f} cm), {label}",
             "omega^2 = g k tanh(k h); no damping (water's: under 0.1 % a period)",
             f"omega {pct(r['omega_rel_error'])}; amplitude kept a period {r['decay_per_period']:.2f}")
            for label, r in runs.items()]


def second_order_rows(waves: dict) -> list[tuple[str, str, str]]:
    """README rows of the second-order paddle: per wave and order-2 theory, the free
    second harmonic left as a share of the first-order paddle's (read along all the
    gauges against it), and the bound part against Stokes's."""
    rows = []
    for label, runs in waves.items():
        one = runs.get("order 1")
        for name, two in runs.items():
            if one is None or two["order"] != 2:
                continue
            a, a1 = two["against_first_order"], one["against_first_order"]
            rows.append((f"second-order paddle ({name}), free second harmonic, {label}, "
                         f"d = {100 * two['spacing_m']:g} cm",
                         "at most 10 % of the first-order paddle's; bound part = Stokes's B2",
                         f"{a['free_height_rel']:.3f} +- {a['free_height_se_rel']:.3f} H against "
                         f"{a1['free_height_rel']:.3f} H with order 1 (**{100 * a['free_share']:.0f} %**; theory's "
                         f"first-order value {one['free_first_order_theory_rel']:.3f} H; its own free wave "
                         f"{a['own_free_over_needed']:.2f} of the needed, {a['own_free_phase_error_deg']:+.0f} degrees); "
                         f"bound {two['bound_over_stokes']:.2f} of Stokes's"))
    return rows


def readme_validation(res: dict) -> str:
    h = hydrostatic_rows(res["hydrostatic"])
    dams = dam_rows(res["dam_break"])
    ch = res["channel"]
    depth, paddle_x = wave_depth_m()
    sol = res["waves"]["solitary"]
    far = {k: c for k, c in sol["crests"].items() if 1.0 - 1e-9 <= c["x_m"] - paddle_x <= 2.0 + 1e-9}
    sol_err = ", ".join(pct(c["crest_m"] / sol["height_m"] - 1) for c in far.values())
    c_theory = math.sqrt(9.81 * (depth + sol["height_m"]))
    cn = res["waves"]["cnoidal"]
    first = min(cn["crests"].values(), key=lambda c: c["x_m"])
    rows = [
        ("n0, lambda on the lattice", "6.5397 / 1.3884, 18.9764 / 2.4485", "to 1e-4"),
        ("Laplacian of x^2 + y^2, gradient of a linear field", "4, the slope", "to 1e-9"),
        (f"hydrostatic pressure, 0.1 H < y < 0.7 H (d = {res['hydrostatic']['spacing_m'] * 100:g} cm, "
         "time average)", "rho g (H - y)", h["bands"]),
        ("bed pressure", "rho g (H + d/2)", h["bed"]),
        ("spurious speed in still water, standard scheme", "0 (the reference C++ code: 0.094-0.106 m/s rms)",
         f"{h['rms']} rms at the end, {h['max']} at most"),
        *[(f"dam-break front, 0.85 <= T < 1.8, {label}", "Martin & Moyce (1952)", f"{early} (ahead)")
          for label, early, _, _ in dams],
        *[(f"dam-break front, T >= 1.8, {label}", "Martin & Moyce (1952)", f"{late}")
          for label, _, late, _ in dams],
        *[(f"dam-break front with one start-time offset, T >= 0.8, {label}", "Martin & Moyce (1952)", off)
          for label, _, _, off in dams],
        *impact_rows(res.get("impact", {})),
        *still_water_rows(res.get("still_water", {})),
        *paddle_rows(res.get("paddle_theory", {})),
        ("floe draft at d = 1 cm and 0.5 cm", "3.64 cm", "within 0.3 d"),
        ("free flight of a spinning floe", "x0 + v t + g t^2/2, theta0 + omega t", "to 1e-9"),
        ("wave theory: Goring stroke, cnoidal limits m -> 0 and m -> 1, Biesel, dispersion", "closed forms",
         "to 1e-3 or better"),
        (f"channel discharge at mid-channel (d = {ch['spacing_m'] * 100:g} cm)",
         f"U h = {ch['target_discharge_m2_s']:.3g} m²/s", pct(ch["discharge_m2_s"] / ch["target_discharge_m2_s"] - 1)),
        ("depth upstream of the weir (0.5 s running mean)", f"{ch['target_depth_m']:g} m ± d",
         f"{ch['depth_running_min_m']:.3f}-{ch['depth_running_max_m']:.3f} m"),
        (f"solitary wave crest 1-2 m from the paddle (H = {sol['height_m']:g} m, h = {depth:g} m)",
         "H ± 10 %; crest speed sqrt(g (h + H)) ± 10 %",
         f"{sol_err}; speed {pct(crest_speed_m_s(sol['crests']) / c_theory - 1)}"),
        (f"single cnoidal wave (H = {cn['height_m']:g} m), first gauge", "H ± 15 %",
         pct(first["crest_m"] / cn["height_m"] - 1)),
        ("paddle stroke", "integral of c eta / (h + eta)", "to 1e-3"),
        *sloshing_rows(res.get("sloshing", {})),
        *second_order_rows(res.get("second_order", {})),
    ]
    lines = ["| check | reference | result |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(lines) + "\n"


def readme_status(res: dict) -> str:
    """README's status table: one short row per area (cells under 200 characters), its
    numbers from results.json; the full table is docs/validation.md's."""
    sw = res["still_water"]["refined"]
    dams = [r for r in res["dam_break"] if r["L_over_d"] == 25]
    early = [x for t, x in zip(dams[0]["T_ref"], dams[0]["rel_error"]) if 0.85 <= t < 1.8] if dams else []
    flume = res["flume"]["refined"]
    heights = [g["height"] for g in flume["gauges"].values()]
    depth, paddle_x = wave_depth_m()
    sol = res["waves"]["solitary"]
    far = [c["crest_m"] / sol["height_m"] for c in sol["crests"].values() if 1.0 - 1e-9 <= c["x_m"] - paddle_x <= 2.0 + 1e-9]
    ch = res["channel"]
    rows = [
        ("still water, the default scheme (d = 1 cm, 4-5 s)",
         f"{sw['rms_speed_m_s']:.4f} m/s rms, {sw['max_speed_m_s']:.3f} m/s at most; pressure {100 * sw['pressure_rms_rel_error']:.1f} % rms; "
         f"a floe at rest within {sw['floe_tilt_deg']:.2f} degrees"),
        ("dam-break front against Martin & Moyce (L/d = 25)",
         f"{span(early)} ahead for 0.85 <= T < 1.8; within {100 * dams[0]['rel_error_after_offset_max']:.1f} % "
         f"with one start offset of dT = {dams[0]['release_offset_T']:g}" if dams else "not measured"),
        (f"regular waves, kh = {flume['kh']:.2f}, wave_flume (verlet step)",
         f"{min(heights):.3f}-{max(heights):.3f} H at the four gauges A-D (within 5 %: {sum(abs(h - 1) <= 0.05 for h in heights)} of {len(heights)})"),
        (f"solitary wave H/h = {sol['height_m'] / depth:g}, 1-2 m out", ", ".join(f"{x:.3f}" for x in far) + " H"),
        (f"open channel: discharge, depth (d = {ch['spacing_m'] * 100:g} cm)",
         f"{pct(ch['discharge_m2_s'] / ch['target_discharge_m2_s'] - 1)} of U h; depth "
         f"{ch['depth_running_min_m']:.3f}-{ch['depth_running_max_m']:.3f} m for {ch['target_depth_m']:g} m"),
    ]
    lines = ["| validation | today's result |", "|---|---|"]
    lines += [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines) + "\n"


def validation_measured(res: dict) -> str:
    h = res["hydrostatic"]
    lines = [f"Hydrostatic tank, d = {h['spacing_m'] * 100:g} cm, H = {h['depth_m']:g} m, the time-averaged "
             "pressure in 3 d bands against rho g (H - y):", "",
             "| band centre y (m) | " + " | ".join(f"{y:.3f}" for y in h["bin_centres_m"]) + " |",
             "|---" * (len(h["bin_centres_m"]) + 1) + "|",
             "| error | " + " | ".join(pct(e) for e in h["pressure_rel_error"]) + " |", "",
             f"Bed wall row {h['bottom_wall_Pa']:.0f} Pa against {h['bottom_exact_Pa']:.0f} Pa "
             f"({pct(h['bottom_wall_Pa'] / h['bottom_exact_Pa'] - 1)}); largest fluid speed "
             f"{h['max_speed_m_s']:.2f} m/s, rms {h['final_rms_speed_m_s']:.3f} m/s at the end.", "",
             "Dam-break front against Martin & Moyce (1952), relative error (positive: ahead):", ""]
    dams = res["dam_break"]
    T = dams[0]["T_ref"]
    lines += ["| T | " + " | ".join(f"{t:g}" for t in T) + " |", "|---" * (len(T) + 1) + "|"]
    for r in dams:
        lines.append(f"| L/d = {r['L_over_d']:g} ({r['particles']} particles, {r.get('scheme', 'standard')} scheme) | "
                     + " | ".join(pct(e) for e in r["rel_error"]) + " |")
    lines.append("")
    depth, paddle_x = wave_depth_m()
    lines += ["Waves from the piston (h = {:g} m): crest height and arrival at each gauge:".format(depth), "",
              "| wave | requested H | " + " | ".join(
                  f"{c['x_m'] - paddle_x:g} m" for c in res["waves"]["solitary"]["crests"].values())
              + " | crest speed | stroke |",
              "|---" * (len(res["waves"]["solitary"]["crests"]) + 4) + "|"]
    for key, w in res["waves"].items():
        speed = crest_speed_m_s(w["crests"])
        cells = " | ".join(f"{c['crest_m']:.4f} m ({pct(c['crest_m'] / w['height_m'] - 1)}), {c['time_s']:.2f} s"
                           for c in w["crests"].values())
        lines.append(f"| {key} | {w['height_m']:g} m | {cells} | {speed:.3f} m/s "
                     f"(sqrt(g (h + H)) {math.sqrt(9.81 * (depth + w['height_m'])):.3f}) | {w['stroke_m']:.4f} m |")
    if "impact" in res:
        lines += ["", "Dam break in its own 1 m tank (d = 1 cm): the fluid's energy and the pressure at a probe "
                  "on the far wall (docs/img/dam_break_impact.png):", "",
                  "| scheme | energy: largest rise | end / start | arrival | peak | 0.3-0.5 s | 0.5-0.7 s | "
                  "0.7-1 s | 1-1.5 s | roughness |", "|---" * 10 + "|"]
        for name, v in res["impact"].items():
            w = v["window_mean_Pa"]
            lines.append(f"| {name} | {100 * v['energy_largest_rise']:.3f} % | "
                         f"{v['energy_end_J_m'] / v['energy_start_J_m']:.3f} | {v['arrival_s']:.3f} s | "
                         f"{v['peak_Pa'] / 1e3:.1f} kPa at {v['peak_s']:.3f} s | "
                         + " | ".join(f"{w[k]:.0f} Pa" for k in ("0.3-0.5", "0.5-0.7", "0.7-1", "1-1.5"))
                         + f" | {v['roughness_Pa']:.0f} Pa |")
    ch = res["channel"]
    lines += ["", f"Open channel (d = {ch['spacing_m'] * 100:g} cm): discharge {ch['discharge_m2_s']:.4f} m²/s "
              f"against {ch['target_discharge_m2_s']:.4f} ({pct(ch['discharge_m2_s'] / ch['target_discharge_m2_s'] - 1)}); "
              f"mean depth {ch['depth_mean_m']:.4f} m against {ch['target_depth_m']:g} m; {ch['removed']} particles "
              f"removed by the sink, {ch['particle_count_min']}-{ch['particle_count_max']} in the channel."]
    return "\n".join(lines) + "\n"


def still_water_table(res: dict) -> str:
    """Issue 12's still-water figures for each scheme (validation.still_water_summary,
    floe_rest_summary), with the targets in the header."""
    sw = res.get("still_water")
    if not sw:
        return "(not measured yet: run `mpsfloe validate --only still_water`)\n"
    lines = ["| hydrostatic tank and floe_at_rest, d = 1 cm, to 5 s | rms speed, 4-5 s (target <= 0.01 m/s) "
             "| largest speed, 4-5 s (<= 0.05 m/s) | interior pressure, rms error (<= 2 %) | bed probe range "
             "after 1 s (<= 2 % of rho g H) | bed wall row | floe tilt after 1 s (<= 1 degree) "
             "| floe heave after 1 s (within 0.2 d) | floe drift |", "|---" * 9 + "|"]
    for name, v in sw.items():
        floe = (f"{v['floe_tilt_deg']:.2f} degrees | {v['floe_heave_d'][0]:+.2f} to {v['floe_heave_d'][1]:+.2f} d | "
                f"{100 * v['floe_drift_m']:.2f} cm") if "floe_tilt_deg" in v else "– | – | –"
        lines.append(f"| {name} | {v['rms_speed_m_s']:.4f} m/s | {v['max_speed_m_s']:.3f} m/s | "
                     f"{100 * v['pressure_rms_rel_error']:.1f} % ({span(v['pressure_rel_error_range'])}) | "
                     f"{100 * v['bed_probe_range_rel']:.1f} % | {pct(v['bed_wall_rel_error'])} | {floe} |")
    return "\n".join(lines) + "\n"


def free_surface_table(res: dict) -> str:
    """Issue 41's trade-off: for each setting of validation.FREE_SURFACE_RUNS, the still-water
    figures against their targets beside the sloshing mode's decay (<= 0.03 /s)."""
    fs = res.get("free_surface")
    if not fs:
        return "(not measured yet: run `mpsfloe validate --only free_surface`)\n"
    lines = ["| d = 1 cm | rms speed, 4-5 s (<= 0.01 m/s) | largest (<= 0.05 m/s) | interior pressure (<= 2 %) "
             "| bed probe range (<= 2 %) | floe tilt (<= 1 degree) | floe heave (within 0.2 d) "
             "| sloshing decay (<= 0.03 /s) | sloshing omega against linear theory |", "|---" * 9 + "|"]
    for name, v in fs.items():
        lines.append(f"| {name} | {v['rms_speed_m_s']:.4f} | {v['max_speed_m_s']:.3f} | "
                     f"{100 * v['pressure_rms_rel_error']:.1f} % | {100 * v['bed_probe_range_rel']:.1f} % | "
                     f"{v['floe_tilt_deg']:.2f} | {v['floe_heave_d'][0]:+.2f} to {v['floe_heave_d'][1]:+.2f} d | "
                     f"{v['sloshing_sigma_1_s']:.3f} /s | {pct(v['sloshing_omega_rel_error'])} |")
    return "\n".join(lines) + "\n"


def paddle_theory_table(res: dict) -> str:
    """The short crest from each paddle law (validation.run_short_crest)."""
    runs = res.get("paddle_theory")
    if not runs:
        return "(not measured yet: run `mpsfloe validate --only waves`)\n"
    first = next(iter(runs.values()))
    g = first["gauges"]
    lines = [f"A single crest of H = {first['height_m']:g} m, T = {first['period_s']:g} s (kh = {first['kh']:.2f}) "
             f"asked for at the paddle, d = {first['spacing_m'] * 100:g} cm; the MPS crest at each gauge beside "
             "linear theory's from the paddle's recorded motion:", "",
             "| paddle theory | linear theory at the paddle | " + " | ".join(
                 f"{k} ({v['distance_m']:g} m): MPS / linear theory" for k, v in g.items()) + " |",
             "|---" * (len(g) + 2) + "|"]
    for name, r in runs.items():
        H = r["height_m"]
        cells = " | ".join(f"{v['crest_m']:.4f} m ({100 * v['crest_m'] / H:.0f} % of H) / {v['linear_m']:.4f} m"
                           for v in r["gauges"].values())
        lines.append(f"| {name} | {r['linear_at_paddle_m']:.4f} m ({100 * r['linear_at_paddle_m'] / H:.0f} %) | {cells} |")
    return "\n".join(lines) + "\n"


def paddle_absorption_table(res: dict) -> str:
    """The solitary wave sent out again by the paddle, with and without absorption
    (validation.paddle_reflection)."""
    runs = res.get("paddle_absorption")
    if not runs:
        return "(not measured yet: run `mpsfloe validate --only waves`)\n"
    names = list(next(iter(runs.values())))
    lines = ["| paddle | " + " | ".join(f"{n}: back from the wall / sent out again (mean eta) | {n}: ratio"
                                      for n in names) + " |", "|---" * (2 * len(names) + 1) + "|"]
    for label, r in runs.items():
        lines.append(f"| {label} | " + " | ".join(
            f"{1000 * r[n]['back_mean_m']:.1f} / {1000 * r[n]['again_mean_m']:.1f} mm | **{r[n]['reflection']:.2f}**"
            for n in names) + " |")
    return "\n".join(lines) + "\n"


def regular_absorption_table(res: dict) -> str:
    """Regular waves against a vertical end wall, with and without the paddle's
    absorption (validation.run_regular_absorption, regular_reflection)."""
    runs = res.get("regular_absorption")
    if not runs:
        return "(not measured yet: run `mpsfloe validate --only regular_absorption`)\n"
    first = next(iter(runs.values()))
    lines = [f"At gauge A (0.7 m from the paddle), two-period windows: the paddle's own wave G over "
             f"{first['clean_from_s']:.1f}-{first['back_at_s']:.1f} s, the means <I>, <R> over the windows "
             f"from {first['steady_from_s']:.1f} s on; by the wall (W), the first harmonic period by period "
             "over the last 20 periods:", "",
             "| paddle | G | abs(<I>) / G - 1 | wall's abs(<R> / <I>) at A | paddle's reflection K_p (eq. K1) | "
             "height by the wall: mean, spread, trend over the 20 periods |", "|---|---|---|---|---|---|"]
    for label, r in runs.items():
        env = r["envelope_m"]
        lines.append(f"| {label} | {100 * r['generated_m']:.2f} cm | {pct(r['incident_change'])} | "
                     f"{r['wall_reflection']:.2f} | **{r['paddle_reflection']:.2f}** +- {r['paddle_reflection_se']:.2f} | "
                     f"{100 * sum(env) / len(env):.2f} cm, {100 * r['envelope_spread']:.0f} %, "
                     f"{pct(r['envelope_trend'], 0)} |")
    return "\n".join(lines) + "\n"


def gauges_within_5_percent(run: dict) -> list[str]:
    """The gauges of a run_flume result whose height is within 5 % of the asked H."""
    return [n for n, v in run["gauges"].items() if abs(v["height"] - 1.0) <= 0.05]


def flume_table(res: dict) -> str:
    """Regular waves in the flume with a beach, per scheme (validation.run_flume)."""
    runs = res.get("flume")
    if not runs:
        return "(not measured yet: run `mpsfloe validate --only flume`)\n"
    first = next(iter(runs.values()))
    names = list(first["gauges"])
    lines = [f"H = {first['height_m']:g} m, T = {first['period_s']:g} s (kh = {first['kh']:.2f}), "
             f"d = {100 * first['spacing_m']:g} cm, over {first['window_s'][0]:g}-{first['window_s'][1]:g} s: "
             "at each gauge the wave's height, crest to trough of the record rebuilt from its first three "
             "harmonics, as a share of H, and in brackets its first harmonic's (the third-order Stokes wave of "
             f"height H has {first['stokes_first']:.3f}, eq. S3), then the incident first harmonic and the "
             "reflection coefficient from A and B:", "",
             "| scheme | " + " | ".join(f"{n} ({v['x_m']:.2f} m)" for n, v in first["gauges"].items())
             + " | incident | reflection | gauges within 5 % of H |", "|---" * (len(names) + 4) + "|"]
    for label, r in runs.items():
        within = gauges_within_5_percent(r)
        lines.append(f"| {label} | " + " | ".join(f"{v['height']:.3f} ({v['first']:.3f})" for v in r["gauges"].values())
                     + f" | {r['incident']:.3f} | {r['reflection']:.2f} | {', '.join(within) or 'none'} |")
    return "\n".join(lines) + "\n"


def flume_depths_table(res: dict) -> str:
    """Regular waves at the flume's other depths (validation.FLUME_DEPTH_WAVES, run_flume)."""
    runs = res.get("flume_depths")
    if not runs:
        return "(not measured yet: run `mpsfloe validate --only flume_depths`)\n"
    lines = ["The wave_flume's stages and step, H a third of Miche's limit, over five periods once the train "
             "is established at D: at each gauge the wave's height, crest to trough of the record rebuilt from its "
             "first three harmonics, as a share of H, and in brackets its first harmonic's, then the incident first "
             "harmonic and the reflection coefficient from A and B (B a quarter wavelength behind A):", "",
             "| wave | kh | d | window | A | B | C | D | incident | reflection | gauges within 5 % of H |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in runs.items():
        within = gauges_within_5_percent(r)
        lines.append(f"| {label} | {r['kh']:.2f} | {100 * r['spacing_m']:g} cm | "
                     f"{r['window_s'][0]:.2f}-{r['window_s'][1]:.2f} s | "
                     + " | ".join(f"{v['height']:.3f} ({v['first']:.3f}) at {v['x_m']:.2f} m"
                                  for v in r["gauges"].values())
                     + f" | {r['incident']:.3f} | {r['reflection']:.2f} | {', '.join(within) or 'none'} |")
    return "\n".join(lines) + "\n"


def second_order_table(res: dict) -> str:
    """The free and bound second harmonics with each paddle of validation's
    SECOND_ORDER_PADDLES (run_flume_second_harmonic, second_order_readings)."""
    waves = res.get("second_order")
    if not waves:
        return "(not measured yet: run `mpsfloe validate --only second_order`)\n"
    spacing_cm = 100 * next(iter(next(iter(waves.values())).values()))["spacing_m"]
    lines = [f"Regular waves in the wave_flume (h = 0.2 m, d = {spacing_cm:g} cm, H a third of Miche's limit), "
             "gauges every 0.1 m from 0.4 to 3.1 m: the second harmonic's bound part against the second-order "
             "Stokes wave's, and its free part at the paddle's face (+- its standard error), read along all the "
             "gauges against the first-order paddle's run (the first harmonic fitted as damped incident and "
             "reflected trains, the free train's wavenumber and damping fitted on the first-order run; "
             "validation.second_harmonic_against_first_order), with a second-order paddle as a share of the "
             "first-order one's and what its own second-order motion made of the free wave it was to cancel; "
             "beside it the free harmonic a first-order paddle makes in theory (the full second-order theory's, "
             "waves.py eq. W4) and the fit's rms residual, the gauges' noise at 2 omega:", "",
             "| wave | paddle | window | bound / Stokes | free harmonic | share of order 1's | own free wave / "
             "needed, phase | first-order theory's free harmonic | residual |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, runs in waves.items():
        for name, r in runs.items():
            a = r["against_first_order"]
            share = f"**{100 * a['free_share']:.0f} %**" if "free_share" in a else "100 %"
            own = (f"{a['own_free_over_needed']:.2f}, {a['own_free_phase_error_deg']:+.0f} degrees"
                   if "own_free_over_needed" in a else "")
            lines.append(f"| {label} | {name} | {a['window_s'][0]:g}-{a['window_s'][1]:g} s | "
                         f"{r['bound_over_stokes']:.2f} | {a['free_height_rel']:.3f} +- {a['free_height_se_rel']:.3f} H | "
                         f"{share} | {own} | {r['free_first_order_theory_rel']:.3f} H | {a['residual_rel']:.3f} H |")
    return "\n".join(lines) + "\n"


def focused_group_table(res: dict) -> str:
    """The focused group made by wave = "elevation" (validation.run_focused_group)."""
    r = res.get("focused_group")
    if not r:
        return "(not measured yet: run `mpsfloe validate --only focused_group`)\n"
    lines = [f"A = {100 * r['amplitude_m']:g} cm, {r['components']} components over {r['f_min_hz']:g}-"
             f"{r['f_max_hz']:g} Hz, focused {r['focus_distance_m']:g} m from the paddle at "
             f"{r['focus_time_s']:g} s, d = {100 * r['spacing_m']:g} cm: the largest elevation at each gauge "
             "and its time, MPS beside linear theory from the paddle's recorded motion:", "",
             "| gauge | MPS crest | linear theory | MPS / linear | MPS time | linear time |",
             "|---|---|---|---|---|---|"]
    for name, g in r["gauges"].items():
        lines.append(f"| {name} ({g['distance_m']:g} m) | {1000 * g['crest_m']:.1f} mm | {1000 * g['linear_m']:.1f} mm | "
                     f"{g['crest_m'] / g['linear_m']:.2f} | {g['crest_time_s']:.2f} s | {g['linear_time_s']:.2f} s |")
    return "\n".join(lines) + "\n"


def sloshing_table(res: dict) -> str:
    """The sloshing box's first mode per scheme and spacing (validation.run_sloshing)."""
    runs = res.get("sloshing")
    if not runs:
        return "(not measured yet: run `mpsfloe validate --only sloshing`)\n"
    first = next(iter(runs.values()))
    lines = [f"L = {first['length_m']:g} m, h = {first['depth_m']:g} m (kh = {first['kh']:.2f}), a = "
             f"{100 * first['initial_amplitude_m']:.1f} cm at rest, over 8 s; linear theory's omega = "
             f"{first['omega_linear_rad_s']:.3f} rad/s:", "",
             "| run | omega against linear theory | fitted a0 | sigma | amplitude kept a period | "
             "as a progressive wave's decay sigma / c_g |", "|---|---|---|---|---|---|"]
    for label, r in runs.items():
        lines.append(f"| {label} | {pct(r['omega_rel_error'])} | {100 * r['fit_amplitude_m']:.2f} cm | "
                     f"{r['sigma_1_s']:.2f} /s | {r['decay_per_period']:.2f} | {r['spatial_decay_1_m']:.2f} /m |")
    return "\n".join(lines) + "\n"


ONSET = ROOT / "docs" / "img" / "onset"


def onset_table(res: dict, name: str = "floe_at_plate") -> str:
    """docs/results.md's onset map of a sweep over the inflow speed: its ensemble.json, kept
    as docs/img/onset/NAME.json (runs/ is not in the repository). Per speed: the members
    finished, the probability that the floe goes under with its 95 % Wilson interval, the
    modes, the time from the passage's start to fully under; then the onset speed, also as
    the floe's densimetric Froude number U / sqrt(g t (1 - s)) and the depth's U / sqrt(g H)."""
    path = ONSET / f"{name}.json"
    if not path.exists():
        return "(no sweep recorded yet)\n"
    ens = json.loads(path.read_text())
    case = tomllib.loads((ROOT / "src" / "mpsfloe" / "cases" / f"{ens['case']}.toml").read_text())
    key = next(iter(ens["vary"])).split("+")[0]
    body = case["bodies"][0]
    t, s = body["thickness_m"], body["specific_gravity"]
    H = case["inflow"]["depth_m"]
    lines = ["| inflow (m/s) | members finished | goes under: p (95 % interval) | modes | passage to fully under (s) |",
             "|---|---|---|---|---|"]
    for pt in ens["points"]:
        u = next(iter(pt["values"].values()))
        g = pt.get("goes_under") or {"count": 0, "of": 0, "p": math.nan, "low": 0.0, "high": 1.0}
        modes = {}
        for f in pt["floes"]:
            for m, prob in f["modes"].items():
                if prob["count"]:
                    modes[m] = modes.get(m, 0) + prob["count"]
        times = [f.get("time_to_submerge_s", {}) for f in pt["floes"]]
        tt = ", ".join(f"{x['mean']:.2f} ± {x['std']:.2f}" for x in times if x.get("n"))
        p_text = (f"{g['p']:.2f} ({g['low']:.2f}-{g['high']:.2f}), {g['count']} of {g['of']}" if g["of"] else "–")
        lines.append(f"| {u:g} | {pt['finished']} of {pt['members']} | {p_text} | "
                     f"{', '.join(f'{m} {c}' for m, c in modes.items()) or '–'} | {tt or '–'} |")
    onset = (ens.get("onset") or {}).get("pooled")
    lines.append("")
    if onset:
        U = onset["value"]
        lines.append(f"Onset ({key}, the lowest speed with p >= 0.5): **{U:g} m/s** (not at {onset['below']:g} m/s), "
                     f"U / sqrt(g t (1 - s)) = {U / math.sqrt(9.81 * t * (1 - s)):.2f} (t = {t:g} m, s = {s:g}), "
                     f"U / sqrt(g H) = {U / math.sqrt(9.81 * H):.3f} (H = {H:g} m)."
                     + ("" if ens.get("complete") else " The sweep is not complete: members are still to run."))
    else:
        lines.append("No speed swept so far reaches p >= 0.5." + ("" if ens.get("complete") else
                                                                  " The sweep is not complete: members are still to run."))
    return "\n".join(lines) + "\n"


# the plate's underside below still water (m) -> the sweep at the onset speed that holds it:
# its ensemble.json kept in docs/img/onset (the 2 cm plate is the corner-fix rerun's 0.20 m/s point)
DRAFT_SWEEPS = {0.01: "floe_at_plate_draft1", 0.02: "floe_at_plate_fix", 0.03: "floe_at_plate_draft3"}
DRAFT_SPEED_M_S = 0.2


def draft_table() -> str:
    """docs/results.md's table of the plate's depth: one floe at the onset speed with the
    plate's underside 1, 2 and 3 cm below still water (the plate 4 cm thick throughout):
    members, the probability of going under (95 % Wilson interval), the modes, the time
    from the passage's start to fully under."""
    lines = ["| underside below still water | members finished | goes under: p (95 % interval) | modes | "
             "passage to fully under (s) |", "|---|---|---|---|---|"]
    for depth_m, name in DRAFT_SWEEPS.items():
        ens = kept_sweep(name)
        if ens is None:
            lines.append(f"| {100 * depth_m:g} cm | not run yet | | | |")
            continue
        pt = next(p for p in ens["points"] if abs(next(iter(p["values"].values())) - DRAFT_SPEED_M_S) < 1e-9)
        lines.append(f"| {100 * depth_m:g} cm | {one_floe_cells(pt)} |")
    return "\n".join(lines) + "\n"


def kept_sweep(name: str) -> dict | None:
    """A sweep's ensemble.json kept as docs/img/onset/NAME.json, or None before it has run."""
    path = ONSET / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def one_floe_cells(pt: dict) -> str:
    """A one-floe sweep point's table cells: members finished, the probability of going under
    (95 % Wilson interval), the modes, the time from the passage's start to fully under."""
    f = pt["floes"][0] if pt["floes"] else None
    g = f["goes_under"] if f else {"of": 0}
    modes = ", ".join(f"{m} {v['count']}" for m, v in f["modes"].items() if v["count"]) if f else ""
    t = f.get("time_to_submerge_s", {}) if f else {}
    return (f"{pt['finished']} of {pt['members']} | "
            + (f"{g['p']:.2f} ({g['low']:.2f}-{g['high']:.2f}), {g['count']} of {g['of']} | " if g["of"] else "– | ")
            + f"{modes or '–'} | " + (f"{t['mean']:.2f} ± {t['std']:.2f}" if t.get("n") else "–"))


# the floe's thickness (m) -> its sweep over the inflow speed (the floe 10 cm long, s.g. 0.91,
# centred at its draft; the 4 cm floe is the corner-fix rerun's), kept in docs/img/onset
THICKNESS_SWEEPS = {0.02: "floe_at_plate_thick2", 0.04: "floe_at_plate_fix", 0.08: "floe_at_plate_thick8"}


def thickness_table() -> str:
    """docs/results.md's table of the floe's thickness: per thickness and speed the members,
    the probability of going under (95 % Wilson interval), the modes and the time from the
    passage's start to fully under; then each thickness's onset as U and as the densimetric
    Froude number U / sqrt(g t (1 - s)), the scaling a floe's buoyancy against the current's
    drag and suction suggests (constant if the onset goes as sqrt(t))."""
    lines = ["| thickness | inflow (m/s) | members finished | goes under: p (95 % interval) | modes | "
             "passage to fully under (s) |", "|---|---|---|---|---|---|"]
    onsets = []
    for t_m, name in THICKNESS_SWEEPS.items():
        ens = kept_sweep(name)
        if ens is None:
            lines.append(f"| {100 * t_m:g} cm | not run yet | | | | |")
            continue
        for pt in ens["points"]:
            lines.append(f"| {100 * t_m:g} cm | {next(iter(pt['values'].values())):g} | {one_floe_cells(pt)} |")
        onset = (ens.get("onset") or {}).get("pooled")
        done = "" if ens.get("complete") else " (members still to run)"
        if onset:
            U = onset["value"]
            below = f", not at {onset['below']:g}" if onset.get("below") is not None else ", the lowest speed swept"
            onsets.append(f"{100 * t_m:g} cm: {U:g} m/s{below}, U / sqrt(g t (1 - s)) = "
                          f"{U / math.sqrt(9.81 * t_m * (1 - 0.91)):.2f}{done}")
        else:
            onsets.append(f"{100 * t_m:g} cm: no speed swept reaches p >= 0.5{done}")
    return "\n".join(lines) + "\n\nOnset (the lowest speed with p >= 0.5): " + "; ".join(onsets) + ".\n"


def _under(row: dict) -> bool:
    """A members.csv floe row went fully under the structure (ensemble.stats.submerged)."""
    return row["submerged_at_s"] != "" and row["carried_over"] != "true"


def paper_sequence(rows: list[dict]) -> dict[str, bool]:
    """Which parts of the seed paper's sequence (docs/seed_paper.md) one member of the six-floe
    row shows, from its members.csv rows (one a floe): every floe under; floe 1
    under-turning; floes 2 and 3 half-turning; floe 6 under before 4 and 5; floe 5 last,
    sliding."""
    floe = {int(r["body"]): r for r in rows}
    under = {b: _under(r) for b, r in floe.items()}
    at = {b: float(floe[b]["submerged_at_s"]) for b in floe if under[b]}
    mode = {b: r["mode"] for b, r in floe.items()}
    return {"all six under": all(under.values()) and len(floe) == 6,
            "1 under-turning": mode.get(1) == "under-turning",
            "2 and 3 half-turning": mode.get(2) == mode.get(3) == "half-turning",
            "6 before 4 and 5": 6 in at and all(at[6] < at.get(b, math.inf) for b in (4, 5)),
            "5 last, sliding": mode.get(5) == "sliding" and 5 in at and at[5] == max(at.values())}


def row_table(res: dict, name: str = "channel_current") -> str:
    """docs/results.md's map of the six-floe row over the inflow speed, from the sweep's
    ensemble.json and members.csv kept as docs/img/onset/NAME.json and NAME_members.csv. Per
    speed: the members finished, the floes under per member, the probability that all six
    go under and that a floe does (pooled, with 95 % Wilson intervals), each floe's count of
    going under, the modes, the most common order; then how many members show each part of
    the paper's sequence (paper_sequence)."""
    from mpsfloe.ensemble.stats import pooled_under
    path, members_path = ONSET / f"{name}.json", ONSET / f"{name}_members.csv"
    if not path.exists() or not members_path.exists():
        return "(no sweep recorded yet)\n"
    ens = json.loads(path.read_text())
    with members_path.open() as f:
        members = [r for r in csv.DictReader(f) if r["status"] == "done"]
    by_member: dict[tuple, list] = {}
    for r in members:
        by_member.setdefault((int(r["point"]), int(r["member"])), []).append(r)
    lines = ["| inflow (m/s) | members finished | floes under, each member | all six under: p (95 %) | "
             "a floe under: p (95 %) | floes 1-6 under | modes | most common order |",
             "|---|---|---|---|---|---|---|---|"]
    parts = {}
    for pt in ens["points"]:
        u = next(iter(pt["values"].values()))
        mine = [rows for (p, _), rows in sorted(by_member.items()) if p == pt["point"]]
        counts = [sum(_under(r) for r in rows) for rows in mine]
        a, pooled = pt["all_under"], pooled_under(pt)
        each = " / ".join(str(f["goes_under"]["count"]) for f in pt["floes"]) if pt["floes"] else "–"
        modes = {}
        for f in pt["floes"]:
            for m, prob in f["modes"].items():
                if prob["count"]:
                    modes[m] = modes.get(m, 0) + prob["count"]
        order = "-".join(str(b) for b in pt["order"]["most_common"]) if pt.get("order") else ""
        lines.append(f"| {u:g} | {pt['finished']} of {pt['members']} | {', '.join(map(str, counts)) or '–'} | "
                     + (f"{a['p']:.2f} ({a['low']:.2f}-{a['high']:.2f}) | " if a["of"] else "– | ")
                     + (f"{pooled['p']:.2f} ({pooled['low']:.2f}-{pooled['high']:.2f}) | " if pooled["of"] else "– | ")
                     + f"{each} | {', '.join(f'{m} {c}' for m, c in modes.items()) or '–'} | {order or 'none'} |")
        for rows in mine:
            for part, shown in paper_sequence(rows).items():
                parts.setdefault(part, [0, 0])
                parts[part][0] += shown
                parts[part][1] += 1
    lines.append("")
    lines.append("The paper's sequence, part by part, in the members finished (all speeds): "
                 + "; ".join(f"{part}: {k} of {n}" for part, (k, n) in parts.items()) + "."
                 + ("" if ens.get("complete") else " The sweep is not complete: members are still to run."))
    return "\n".join(lines) + "\n"


# the seed paper's result on the onset map: its row of six floes all go under at 0.1 m/s
# (docs/seed_paper.md); the map's case is one floe, so the star is the paper's row, not its case
PAPER_POINTS = {"floe_at_plate": [(0.1, 1.0, "the paper: its row of six floes all under (channel_current)")],
                "channel_current": [(0.1, 1.0, "the paper: all six under")]}


def onset_figure(name: str = "floe_at_plate") -> Path | None:
    """docs/img/onset/NAME_map.png: the sweep's regime curve (ensemble.pictures) from its kept
    ensemble.json, with the paper's point (PAPER_POINTS) on it."""
    path = ONSET / f"{name}.json"
    if not path.exists():
        return None
    from mpsfloe.ensemble.pictures import plot_regime_map
    out = ONSET / f"{name}_map.png"
    plot_regime_map(json.loads(path.read_text()), out, f"{name}: does the floe go under?", PAPER_POINTS.get(name))
    return out


TARGETS = {"status": (ROOT / "README.md", readme_status),
           "onset": (ROOT / "docs" / "results.md", onset_table),
           "onset_no_sps": (ROOT / "docs" / "results.md", lambda res: onset_table(res, "floe_at_plate_no_sps")),
           "onset_fix": (ROOT / "docs" / "results.md", lambda res: onset_table(res, "floe_at_plate_fix")),
           "row_map": (ROOT / "docs" / "results.md", row_table),
           "plate_draft": (ROOT / "docs" / "results.md", lambda res: draft_table()),
           "floe_thickness": (ROOT / "docs" / "results.md", lambda res: thickness_table()),
           "validation": (ROOT / "docs" / "validation.md", readme_validation),
           "measured": (ROOT / "docs" / "validation.md", validation_measured),
           "still_water": (ROOT / "docs" / "validation.md", still_water_table),
           "paddle_theory": (ROOT / "docs" / "validation.md", paddle_theory_table),
           "paddle_absorption": (ROOT / "docs" / "validation.md", paddle_absorption_table),
           "flume": (ROOT / "docs" / "validation.md", flume_table),
           "flume_depths": (ROOT / "docs" / "validation.md", flume_depths_table),
           "second_order": (ROOT / "docs" / "validation.md", second_order_table),
           "regular_absorption": (ROOT / "docs" / "validation.md", regular_absorption_table),
           "focused_group": (ROOT / "docs" / "validation.md", focused_group_table),
           "sloshing": (ROOT / "docs" / "validation.md", sloshing_table),
           "free_surface": (ROOT / "docs" / "validation.md", free_surface_table)}


def render(path: Path, res: dict) -> str:
    text = path.read_text()

    def fill(m):
        name = m.group("name")
        if name not in TARGETS or TARGETS[name][0] != path:
            raise SystemExit(f"{path}: unknown generated block '{name}'")
        return m.group(1) + TARGETS[name][1](res) + m.group(4)
    return BLOCK.sub(fill, text)


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only check that the tables are current")
    args = p.parse_args(argv)
    res = json.loads(RESULTS.read_text())
    stale = []
    for path in sorted({t[0] for t in TARGETS.values()}):
        new = render(path, res)
        if new != path.read_text():
            stale.append(path)
            if not args.check:
                path.write_text(new)
    if args.check and stale:
        print("stale generated tables in " + ", ".join(_name(p) for p in stale)
              + ": run 'make docs'", file=sys.stderr)
        return 1
    if not args.check:
        figures = [f for f in (onset_figure(), onset_figure("channel_current")) if f]
        print("updated " + (", ".join(_name(p) for p in stale) or "nothing")
              + (f"; drew {', '.join(_name(f) for f in figures)}" if figures else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
