"""`mpsfloe validate`: every group's runs at their documented resolutions, their plots and results.json."""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from mpsfloe.config import load_case
from mpsfloe.output.series import read_csv
from mpsfloe.validation.common import plot_gauges, run_case
from mpsfloe.validation.still_water import floe_rest_summary, plot_hydrostatic, plot_still_water, run_floe_at_rest, run_hydrostatic, run_plate_at_rest, still_water_summary
from mpsfloe.validation.dam_break import front_errors, impact_summary, martin_moyce, plot_dam_break, plot_impact, release_offset, run_dam_break, run_dam_break_impact
from mpsfloe.validation.channel import channel_metrics, plot_channel
from mpsfloe.validation.wavemaker import crest_heights, paddle_reflection, plot_absorption, plot_regular_absorption, run_focused_group, run_regular_absorption, run_short_crest
from mpsfloe.validation.flume import plot_second_harmonic, run_flume, run_flume_second_harmonic, second_order_readings
from mpsfloe.validation.sloshing import plot_sloshing, run_sloshing


VALIDATIONS = ("hydrostatic", "still_water", "plate", "impact", "dam_break", "channel", "waves", "flume",
               "flume_depths", "focused_group", "sloshing", "regular_absorption", "second_order", "free_surface")


# the regular waves of `mpsfloe validate --only flume_depths`: the wave_flume's other
# depths (kh = 1.04 is the flume group's), H a third of Miche's limit in its 0.2 m:
# label -> (H, T, overrides); kh = 0.5 is cnoidal (Ursell number 43) and is made as a
# cnoidal train by Goring's law, in the flume lengthened to 6.2 m so that its beach is 3 m
# long (the 1.5 m beach returns 0.09 of this 2.6 m wave; docs/validation.md, "Regular
# waves in a flume")
LONG_BEACH_END_M = 6.2   # the beach runs from 3.2 m, as in the wave_flume, to the new end wall


LONG_BEACH = [f"{key}={LONG_BEACH_END_M}" for key in ("domain.x_max_m", "solids.0.x_max_m", "fluid_regions.0.x_max_m",
                                                      "damping_zones.0.x_end_m")]


FLUME_DEPTH_WAVES = {'kh = 0.5 (H = 5.5 cm, T = 1.866 s), cnoidal train (theory = "long_wave"), a 3 m beach':
                         (0.055, 1.866, ['wavemaker.theory="long_wave"', *LONG_BEACH]),
                     "kh = 2 (H = 2.9 cm, T = 0.646 s)": (0.029, 0.646, []),
                     "kh = 3 (H = 2.0 cm, T = 0.519 s)": (0.020, 0.519, []),
                     "kh = 3, the second-order paddle (wavemaker.order = 2)": (0.020, 0.519, ["wavemaker.order=2"]),
                     "kh = 3, the second-order paddle, d = 0.5 cm": (0.020, 0.519, [
                         "wavemaker.order=2", "particles.spacing_m=0.005", "time.max_dt_s=0.001"])}


# the regular waves of `mpsfloe validate --only second_order` (H a third of Miche's limit
# in the wave_flume's 0.2 m): label -> (T, H, window start, periods, end time); each window
# starts once the free second harmonic has reached the gauges to 3.1 m
SECOND_ORDER_WAVES = {"kh = 0.69 (T = 1.4 s, H = 5.2 cm)": (1.4, 0.052, 7.3, 6, 16.0),
                      "kh = 0.82 (T = 1.2 s, H = 4.9 cm)": (1.2, 0.049, 8.0, 6, 16.0)}


# ... each made by these paddles: label -> (wavemaker.order, wavemaker.second_order_theory)
SECOND_ORDER_PADDLES = {"order 1": (1, "full"), "order 2, long-wave theory": (2, "long_wave"),
                        "order 2, full theory": (2, "full")}


# an earlier refined preset (docs/validation.md): the density source with the
# standard relaxation, the split gradient capped at 4 cm of head, the divergence source
# held at 10 /s; its water held a body of specific gravity 1.2 up
DENSITY_SOURCE_PRESET = ('mps.scheme="refined"', 'mps.source_term="density"', "mps.pressure_relaxation=0.2",
                     "mps.split_head_m=0.04", "mps.space_potential_divergence_limit_1_s=10.0")
# its source with the surface flag and the antisymmetric gradient (the surface-flag preset:
# no cap, no divergence source, which these stages do not read)
SURFACE_FLAG_PRESET = (*DENSITY_SOURCE_PRESET[:3], 'mps.surface="threshold"', 'mps.gradient="antisymmetric"')


# the wave cases' gradient and start (solitary_wave.toml and the others), given to the
# sloshing box (tests/test_config.py checks it against the cases)
WAVE_CASES_GRADIENT = ['mps.scheme="waves"', 'particles.arrangement="square"']


# the sloshing runs of `mpsfloe validate --only sloshing`: label -> (d, overrides)
SLOSHING_RUNS = {"standard, d = 1 cm": (0.01, ['mps.scheme="standard"']),
                 "standard, d = 0.5 cm": (0.005, ['mps.scheme="standard"']),
                 "refined, d = 1 cm": (0.01, ['mps.scheme="refined"']),
                 "refined, the plain pair form, a cap of one spacing and square start, d = 1 cm":
                     (0.01, ['mps.scheme="refined"', "mps.split_head_d=1.0", 'particles.arrangement="square"']),
                 "refined, the wave cases' corrected pair form, a cap of two spacings and square start, d = 1 cm":
                     (0.01, WAVE_CASES_GRADIENT),
                 "the same, d = 0.5 cm": (0.005, WAVE_CASES_GRADIENT),
                 "the same with the corrected divergence model, d = 1 cm":
                     (0.01, [*WAVE_CASES_GRADIENT, 'mps.divergence_model="corrected"']),
                 "the wave_flume's stages and step (the same with the verlet integrator), d = 1 cm":
                     (0.01, [*WAVE_CASES_GRADIENT, 'mps.divergence_model="corrected"', 'time.integrator="verlet"'])}


# the settings of `mpsfloe validate --only free_surface` (issue 41: still water against a
# wave's loss): label -> overrides, each run in the hydrostatic tank and floe_at_rest to 5 s
# and in the sloshing box to 8 s at d = 1 cm
_WAVES_HEX_VERLET = ['mps.scheme="waves"', 'particles.arrangement="hexagonal"', 'time.integrator="verlet"']
_FILTER = 'mps.velocity_filter="biharmonic"'
FREE_SURFACE_RUNS = {
    "refined (euler, hexagonal)": ['mps.scheme="refined"'],
    "refined, verlet": ['mps.scheme="refined"', 'time.integrator="verlet"'],
    "waves (euler, square): the wave cases' today": WAVE_CASES_GRADIENT,
    "waves, hexagonal": ['mps.scheme="waves"', 'particles.arrangement="hexagonal"'],
    "waves, square, verlet": ['mps.scheme="waves"', 'particles.arrangement="square"', 'time.integrator="verlet"'],
    "waves, hexagonal, verlet": _WAVES_HEX_VERLET,
    "waves, hexagonal, verlet, corrected divergence": [*_WAVES_HEX_VERLET, 'mps.divergence_model="corrected"'],
    "waves, hexagonal, verlet, filter 50 /s": [*_WAVES_HEX_VERLET, _FILTER, "mps.velocity_filter_rate_1_s=50.0"],
    "waves, hexagonal, verlet, filter 200 /s": [*_WAVES_HEX_VERLET, _FILTER],
    "waves, hexagonal, verlet, filter 200 /s, corrected divergence":
        [*_WAVES_HEX_VERLET, _FILTER, 'mps.divergence_model="corrected"'],
    "waves, hexagonal, verlet, filter 200 /s, a cap of one spacing": [*_WAVES_HEX_VERLET, _FILTER, "mps.split_head_d=1.0"],
    "waves, hexagonal, verlet, filter 200 /s, relaxation 0.01":
        [*_WAVES_HEX_VERLET, _FILTER, "mps.pressure_relaxation=0.01"],
    "waves, square, verlet, corrected divergence, filter 200 /s (the wave_flume's with the filter)":
        ['mps.scheme="waves"', 'particles.arrangement="square"', 'time.integrator="verlet"',
         'mps.divergence_model="corrected"', _FILTER],
    "waves, square, verlet, corrected divergence, filter 450 /s": [
        'mps.scheme="free_surface"', 'particles.arrangement="square"'],
    "free_surface (waves, hexagonal, verlet, corrected divergence, filter 450 /s)": ['mps.scheme="free_surface"'],
}


def free_surface_summary(overrides, spacing_m: float = 0.01) -> dict:
    """One setting of FREE_SURFACE_RUNS: the still-water figures (still_water_summary,
    floe_rest_summary over 4-5 s and after 1 s) and the sloshing mode's fit."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        slosh = run_sloshing(Path(tmp) / "sloshing", spacing_m, 8.0, overrides)
    return {**still_water_summary(run_hydrostatic(spacing_m, 5.0, overrides)),
            **floe_rest_summary(run_floe_at_rest(spacing_m, 5.0, overrides)),
            "sloshing_sigma_1_s": slosh["sigma_1_s"], "sloshing_omega_rel_error": slosh["omega_rel_error"]}


def validate_all(out_dir: Path, only=None) -> dict:
    """Run the validations (all, or those named in `only`) at their documented
    resolutions; write plots and update results.json in out_dir."""
    import tempfile
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results_path = out_dir / "results.json"
    summary = json.loads(results_path.read_text()) if results_path.exists() else {}
    wanted = set(only or VALIDATIONS)
    reference = martin_moyce()
    if "hydrostatic" in wanted:
        hydro = run_hydrostatic(0.01, 2.0, ['mps.scheme="standard"'])   # the standard scheme's tank
        plot_hydrostatic(hydro, out_dir / "hydrostatic.png")
        summary["hydrostatic"] = {k: v for k, v in asdict(hydro).items() if not isinstance(v, list)} | {
            "pressure_rel_error": ((np.array(hydro.pressure_Pa) - hydro.exact_Pa) / hydro.exact_Pa).tolist(),
            "bin_centres_m": hydro.bin_centres_m, "max_speed_m_s": max(hydro.max_speed_m_s),
            "final_rms_speed_m_s": hydro.rms_speed_m_s[-1]}
    if "still_water" in wanted:
        refined = ['mps.scheme="refined"']
        perturbed = [*refined, "particles.start_velocity_noise_m_s=0.001", "particles.seed=3"]
        # the surface-flag preset: DS and the antisymmetric gradient with the flag
        previous = list(SURFACE_FLAG_PRESET)
        rows = (("standard", ['mps.scheme="standard"'], True), ("refined", refined, True),
                ("refined, 1 mm/s start", perturbed, True),
                ("refined without the blend (the paper's one-sided source at every n* < n0)",
                 [*refined, "mps.space_potential_blend=[1.0, 1.0]"], True),
                ("the density-source preset (density source, 4 cm cap)", list(DENSITY_SOURCE_PRESET), True),
                ("the surface-flag preset (surface flag, antisymmetric gradient), square lattice",
                 [*previous, 'particles.arrangement="square"'], True),
                ("the surface-flag preset, hexagonal start", [*previous, 'particles.arrangement="hexagonal"'], True))
        hydros = {name: run_hydrostatic(0.01, 5.0, over) for name, over, _ in rows}
        floes = {name: run_floe_at_rest(0.01, 5.0, over) for name, over, with_floe in rows if with_floe}
        plot_still_water(hydros, floes, out_dir / "still_water.png")
        summary["still_water"] = {name: still_water_summary(h) | (floe_rest_summary(floes[name]) if name in floes else {})
                                  for name, h in hydros.items()}
    if "plate" in wanted:
        summary["plate"] = {scheme: asdict(run_plate_at_rest(0.01, 2.0, [f'mps.scheme="{scheme}"']))
                            for scheme in ("standard", "refined")}
    if "impact" in wanted:
        impacts = {scheme: run_dam_break_impact(0.01, 1.5, 0.02, [f'mps.scheme="{scheme}"'])
                   for scheme in ("standard", "refined")}
        plot_impact(impacts, out_dir / "dam_break_impact.png")
        summary["impact"] = {k: impact_summary(v) for k, v in impacts.items()}
    if "dam_break" in wanted:
        dams = [run_dam_break(d) for d in (0.01, 0.005)]
        scheme = load_case("dam_break")[0].mps.scheme                  # the case's (the default)
        plot_dam_break(dams, reference, out_dir / "dam_break_front.png")
        summary["dam_break"] = []
        for r in dams:
            offset_T, err_after = release_offset(r, reference)
            summary["dam_break"].append({
                "scheme": scheme,
                "spacing_m": r.spacing_m, "L_over_d": r.column_width_m / r.spacing_m,
                "particles": r.particles, "steps": r.steps, "wall_s": r.wall_s,
                "T_ref": reference[:, 0].tolist(), "rel_error": front_errors(r, reference).tolist(),
                "release_offset_T": offset_T, "rel_error_after_offset_max": float(np.abs(err_after).max())})
    with tempfile.TemporaryDirectory() as tmp:
        if "channel" in wanted:
            run_dir = Path(tmp) / "channel"
            run_case("open_channel", run_dir, ["time.end_time_s=10.0"])
            plot_channel(run_dir, out_dir / "open_channel.png")
            r = channel_metrics(run_dir, spin_up_s=1.0)
            summary["channel"] = {k: v for k, v in asdict(r).items() if k != "particle_counts"} | {
                "particle_count_min": min(r.particle_counts), "particle_count_max": max(r.particle_counts)}
        if "waves" in wanted:
            waves_out = {}
            for key, overrides, H in (
                    ("solitary", [], 0.06),
                    ("cnoidal", ['wavemaker.wave="cnoidal"', "wavemaker.height_m=0.04",
                                 "wavemaker.period_s=2.0", "time.end_time_s=2.0"], 0.04)):
                run_dir = Path(tmp) / key
                run_case("solitary_wave", run_dir, [*overrides, "output.vtu=false"])
                plot_gauges(run_dir, H, out_dir / f"{key}_wave_gauges.png",
                            f"{key} wave from the piston, requested H = {H:g} m, h = 0.2 m, d = 1 cm")
                paddle = read_csv(run_dir / "paddle.csv")
                waves_out[key] = {"height_m": H, "crests": crest_heights(run_dir),
                                  "stroke_m": float(paddle["displacement_m"][-1])}
            summary["waves"] = waves_out
            absorbing = {}
            for label, on in (("absorbing paddle", "true"), ("paddle without absorption", "false")):
                absorbing[label] = Path(tmp) / f"absorption_{on}"
                run_case("solitary_wave", absorbing[label], [f"wavemaker.absorption={on}",
                                                             "time.end_time_s=6.0", "output.vtu=false"])
            plot_absorption(absorbing, out_dir / "paddle_absorption.png")
            summary["paddle_absorption"] = {label: paddle_reflection(d) for label, d in absorbing.items()}
            summary["paddle_theory"] = {th: run_short_crest(Path(tmp) / f"crest_{th}", th)
                                        for th in ("long_wave", "linear")}
        if "flume" in wanted:
            euler = 'time.integrator="euler"'    # the seed's step
            standard = ['mps.scheme="standard"', 'mps.divergence_model="plain"']   # the flume's is the mixed source's
            flumes = (("standard", [*standard, euler]),
                      ("standard, no collisions", [*standard, 'mps.collision="off"', euler]),
                      ("refined", ['mps.scheme="refined"']),
                      ("refined, the euler integrator", ['mps.scheme="refined"', euler]),
                      ("refined, the euler integrator and the plain divergence model",
                       ['mps.scheme="refined"', 'mps.divergence_model="plain"', euler]),
                      ("refined, the plain pair form, a cap of one spacing",
                       ['mps.scheme="refined"', 'mps.split_pair_matrix="plain"', "mps.split_head_d=1.0",
                        'mps.divergence_model="plain"', euler]),
                      ("refined, the plain pair form, the preset's 2 cm cap",
                       ['mps.scheme="refined"', 'mps.split_pair_matrix="plain"', "mps.split_head_d=2.0",
                        'mps.divergence_model="plain"', euler]))
            summary["flume"] = {label: run_flume(Path(tmp) / f"flume_{n}", overrides=over)
                                for n, (label, over) in enumerate(flumes)}
        if "flume_depths" in wanted:
            summary["flume_depths"] = {label: run_flume(Path(tmp) / f"flume_depth_{n}", H, T, over)
                                       for n, (label, (H, T, over)) in enumerate(FLUME_DEPTH_WAVES.items())}
        if "second_order" in wanted:
            second = {}
            for n, (label, (T, H, start, periods, end)) in enumerate(SECOND_ORDER_WAVES.items()):
                dirs = {name: Path(tmp) / f"second_{n}_{m}" for m, name in enumerate(SECOND_ORDER_PADDLES)}
                for name, (order, theory) in SECOND_ORDER_PADDLES.items():
                    run_flume_second_harmonic(dirs[name], order, start, periods, end,
                                              [f"wavemaker.period_s={T}", f"wavemaker.height_m={H}",
                                               f'wavemaker.second_order_theory="{theory}"'])
                second[label] = second_order_readings(dirs, start, periods)
            plot_second_harmonic(second, out_dir / "second_harmonic.png")
            summary["second_order"] = second
        if "focused_group" in wanted:
            summary["focused_group"] = run_focused_group(Path(tmp) / "focused")
        if "sloshing" in wanted:
            runs = {label: Path(tmp) / f"sloshing_{n}" for n, label in enumerate(SLOSHING_RUNS)}
            summary["sloshing"] = {label: run_sloshing(runs[label], d, 8.0, over)
                                   for label, (d, over) in SLOSHING_RUNS.items()}
            plot_sloshing(runs, out_dir / "sloshing.png")
        if "free_surface" in wanted:
            summary["free_surface"] = {label: free_surface_summary(over) for label, over in FREE_SURFACE_RUNS.items()}
        if "regular_absorption" in wanted:
            summary["regular_absorption"] = {
                label: run_regular_absorption(Path(tmp) / f"regular_{on}", on)
                for label, on in (("absorbing paddle", True), ("paddle without absorption", False))}
            plot_regular_absorption(summary["regular_absorption"], out_dir / "regular_absorption.png")
    results_path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary
