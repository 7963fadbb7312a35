"""Validation against known answers (docs/validation.md gives the measured numbers)."""
import json

import numpy as np
import pytest

from mpsfloe import waves
from mpsfloe.validation import (SURFACE_FLAG_PRESET, front_errors, release_offset, run_dam_break, run_hydrostatic,
                                run_short_crest, run_sloshing)

pytestmark = pytest.mark.slow    # whole-case simulations: `make test-fast` leaves them out


@pytest.fixture(scope="module")
def hydro():
    """The standard scheme's tank (the regression guards below are for it; the refined
    scheme has its own tests after them)."""
    return run_hydrostatic(spacing_m=0.01, end_time_s=1.0, overrides=['mps.scheme="standard"'])


def test_hydrostatic_pressure_profile(hydro):
    """Time-averaged pressure within 5 % of rho g (H - y) in the interior (0.1 H < y < 0.7 H),
    and within rho g d of it over the whole depth below the top 3 d.

    The second bound is the resolution of the free surface: a particle method knows
    where its surface is to one spacing d, so a column's pressure to rho g d. Near the
    surface a relative bound cannot hold (rho g (H - y) goes to 0 there)."""
    y = np.array(hydro.bin_centres_m)
    p, exact = np.array(hydro.pressure_Pa), np.array(hydro.exact_Pa)
    rel = (p - exact) / exact
    interior = (y > 0.1 * hydro.depth_m) & (y < 0.7 * hydro.depth_m)
    assert interior.sum() >= 5
    assert np.abs(rel[interior]).max() < 0.05, rel[interior]
    below_top = y < hydro.depth_m - 3 * hydro.spacing_m
    head_of_one_row_Pa = 1000.0 * 9.81 * hydro.spacing_m
    assert below_top.sum() >= 8
    assert np.abs(p - exact)[below_top].max() < head_of_one_row_Pa, (p - exact)[below_top]


def test_hydrostatic_bottom_pressure(hydro):
    """The bed's wall row carries rho g (H + d/2) within 5 %."""
    assert abs(hydro.bottom_wall_Pa / hydro.bottom_exact_Pa - 1) < 0.05


def test_hydrostatic_surface_and_containment(hydro):
    """Surface (top particle row) within 0.5 d of its start over the second half; nothing leaks."""
    half = len(hydro.times_s) // 2
    surface = np.array(hydro.surface_m[half:])
    assert abs(surface.mean() - hydro.depth_m) < 0.5 * hydro.spacing_m
    assert hydro.crossed_wall == 0
    assert not hydro.particle_count_changed


def test_hydrostatic_largest_speed(hydro):
    """Largest spurious speed below 0.5 m/s over the first second at d = 1 cm.

    0.5 m/s within 1 s is the boiling of a tank run without source relaxation and
    collisions (a mark from the project's design notes); with the collision model off this case reaches 0.8 m/s.
    """
    assert max(hydro.max_speed_m_s) < 0.5


def test_hydrostatic_rms_speed_no_worse_than_the_reference_code(hydro):
    """Fluid rms speed at most 0.13 m/s over the first second at d = 1 cm.

    The standard scheme is not quiet: the Koshizuka lab's reference code (MPS-Basic), run
    in this tank at this spacing, reaches 0.094 m/s rms at 1 s and 0.106 m/s at 2 s
    (docs/validation.md). 0.13 m/s is that code's level plus 25 %: a regression guard for
    the standard scheme, not a target (the refined scheme's is 0.01 m/s)."""
    assert max(hydro.rms_speed_m_s) < 0.13


# the surface-flag preset (DS and the antisymmetric gradient with the surface
# flag and the density source, from the square lattice), for the tests of the stages it was
# measured with
PREVIOUS_REFINED = [*SURFACE_FLAG_PRESET, 'particles.arrangement="square"']
# its space potential surface as first built: the paper's zero source and p = 0 sites, no blend
PREVIOUS_SPP = [*SURFACE_FLAG_PRESET, 'mps.surface="spp"', 'particles.arrangement="square"',
                'mps.space_potential_source="zero"', 'mps.space_potential_pressure="zero"',
                "mps.space_potential_blend=[1.0, 1.0]"]


def test_refined_scheme_settles_after_a_perturbation_and_keeps_the_pressure(hydro):
    """mps.scheme = "refined" (the preset, from the hexagonal start) in the same tank,
    started 1 mm/s rms off rest (the ensembles' perturbation). The start's transient (the
    gaps the hexagonal rows leave at the side walls closing: 0.11 m/s at 0.02 s) dies
    out: over 1-1.5 s its fluid rms speed is at most half of what the standard scheme
    keeps from the unperturbed lattice over 0.5-1 s (measured 0.0064 against 0.081 m/s;
    the density-source preset 0.0072; the standard scheme does not settle, 0.11 m/s at 2 s).
    Its time-averaged interior pressure is within 5 % of rho g (H - y), as the standard
    scheme's must be (measured -1.7 to +1.4 %)."""
    refined = run_hydrostatic(spacing_m=0.01, end_time_s=1.5, overrides=[
        'mps.scheme="refined"', "particles.start_velocity_noise_m_s=0.001", "particles.seed=3"])
    def rms_over(res, a, b):
        t, rms = np.array(res.times_s), np.array(res.rms_speed_m_s)
        return np.sqrt(np.mean(rms[(t >= a) & (t <= b)] ** 2))
    assert rms_over(refined, 1.0, 1.5) < 0.5 * rms_over(hydro, 0.5, 1.0), (
        rms_over(refined, 1.0, 1.5), rms_over(hydro, 0.5, 1.0))
    y = np.array(refined.bin_centres_m)
    rel = (np.array(refined.pressure_Pa) - refined.exact_Pa) / np.array(refined.exact_Pa)
    interior = (y > 0.1 * refined.depth_m) & (y < 0.7 * refined.depth_m)
    assert np.abs(rel[interior]).max() < 0.05, rel[interior]


def test_space_potential_surface_steadies_the_bed_pressure():
    """mps.surface = "spp" (space potential particles, no surface flag) as first built
    (PREVIOUS_SPP: the paper's zero source and p = 0 sites, the antisymmetric gradient,
    the square lattice) in the same tank to 1.5 s: the bed probe's pressure varies by at most 15 % of
    rho g H over 1-1.5 s (measured 4.6 %, the same over 1-5 s; 104-127 % with the flag,
    whose flicker makes each step's pressure jump), its rms speed over 1-1.5 s is below
    0.03 m/s (measured 0.022; the previous refined preset's 0.021) and its time-averaged interior
    pressure within 5 % of rho g (H - y) (measured +1.3 to +3.1 %)."""
    from mpsfloe.validation import still_water_summary
    spp = run_hydrostatic(spacing_m=0.01, end_time_s=1.5, overrides=PREVIOUS_SPP)
    figures = still_water_summary(spp, window_s=0.5, settle_s=1.0)
    assert figures["bed_probe_range_rel"] < 0.15, figures
    assert figures["rms_speed_m_s"] < 0.03, figures
    y = np.array(spp.bin_centres_m)
    rel = (np.array(spp.pressure_Pa) - spp.exact_Pa) / np.array(spp.exact_Pa)
    interior = (y > 0.1 * spp.depth_m) & (y < 0.7 * spp.depth_m)
    assert np.abs(rel[interior]).max() < 0.05, rel[interior]


def test_hexagonal_start_has_no_burst_and_keeps_the_floe_level():
    """particles.arrangement = "hexagonal" with the previous refined preset
    (PREVIOUS_REFINED: DS, the antisymmetric gradient, the flag). The square lattice is
    not a stable arrangement under the antisymmetric gradient's pressure-proportional
    pair repulsion, and rearranges in the first 0.1 s (the burst: 0.05-0.15 m/s rms); the
    hexagonal one is. In the hydrostatic tank over 0.3-1 s the rms speed stays under half
    the square lattice's (measured 0.014 against 0.045 m/s; its own start transient, the
    gaps at the side walls closing, is 0.14 m/s at 0.02 s and 0.03 by 0.1 s), and the
    interior pressure within 5 %. The floe of `floe_at_rest` stays within 1 degree of
    level over 1-2 s (measured 0.47 degrees over 1-5 s, 0.45-0.72 in six 1 mm/s starts;
    from the square lattice 1.8-6.1 degrees) and drifts under 0.2 d (0.05 cm)."""
    from mpsfloe.validation import floe_rest_summary, run_floe_at_rest
    hexagonal = [*PREVIOUS_REFINED[:-1], 'particles.arrangement="hexagonal"']
    def rms_over(res, a, b):
        t, rms = np.array(res.times_s), np.array(res.rms_speed_m_s)
        return np.sqrt(np.mean(rms[(t >= a) & (t <= b)] ** 2))
    hexa = run_hydrostatic(spacing_m=0.01, end_time_s=1.0, overrides=hexagonal)
    square = run_hydrostatic(spacing_m=0.01, end_time_s=1.0, overrides=PREVIOUS_REFINED)
    assert rms_over(hexa, 0.3, 1.0) < 0.5 * rms_over(square, 0.3, 1.0), (rms_over(hexa, 0.3, 1.0),
                                                                         rms_over(square, 0.3, 1.0))
    y = np.array(hexa.bin_centres_m)
    rel = (np.array(hexa.pressure_Pa) - hexa.exact_Pa) / np.array(hexa.exact_Pa)
    interior = (y > 0.1 * hexa.depth_m) & (y < 0.7 * hexa.depth_m)
    assert np.abs(rel[interior]).max() < 0.05, rel[interior]
    floe = floe_rest_summary(run_floe_at_rest(0.01, 2.0, hexagonal))
    assert floe["floe_tilt_deg"] < 1.0, floe
    assert floe["floe_drift_m"] < 0.2 * 0.01, floe


def test_space_potential_divergence_source_quiets_the_tank():
    """mps.space_potential_source = "divergence" (the deficient particles' source is
    -div u* / dt in place of zero) with the space potential surface as first built
    (PREVIOUS_SPP), from the square lattice to 1.5 s: over 1-1.5 s its rms speed is under 0.02
    m/s and under that of the paper's zero source in the same tank (measured 0.014
    against 0.022 m/s), and the bed probe's range under 10 % of rho g H (2.5 %)."""
    from mpsfloe.validation import still_water_summary
    def figures(source):
        res = run_hydrostatic(0.01, 1.5, [*PREVIOUS_SPP, f'mps.space_potential_source="{source}"'])
        return still_water_summary(res, window_s=0.5, settle_s=1.0)
    divergence, zero = figures("divergence"), figures("zero")
    assert divergence["rms_speed_m_s"] < min(0.02, zero["rms_speed_m_s"]), (divergence, zero)
    assert divergence["bed_probe_range_rel"] < 0.10, divergence


def test_refined_preset_meets_the_still_water_targets():
    """mps.scheme = "refined" as preset (DS, the split gradient capped at 2 cm of head, the
    mixed source, the space potential surface with the extrapolated pressure, the limited
    divergence source and its blend to the mixed source; the hexagonal start by
    particles.arrangement = "auto"): issue 12's still-water targets, here over 2-3 s
    (docs/validation.md gives 4-5 s). The hydrostatic tank's rms speed at most 0.01 m/s
    and largest 0.05 m/s over 2-3 s, its interior pressure within 2 % rms of
    rho g (H - y) and the bed probe's range after 1 s within 2 % of rho g H; the floe of
    floe_at_rest within 1 degree of level and 0.2 d of its heave over 1-3 s. Measured
    over 4-5 s: 0.0029 m/s, 0.010 m/s, 1.4 %, 1.4 %; 0.49 degrees, -0.16 to -0.05 d (the
    same from a 1 mm/s start)."""
    from mpsfloe.validation import floe_rest_summary, run_floe_at_rest, still_water_summary
    tank = still_water_summary(run_hydrostatic(0.01, 3.0, ['mps.scheme="refined"']), window_s=1.0, settle_s=1.0)
    assert tank["rms_speed_m_s"] <= 0.01, tank
    assert tank["max_speed_m_s"] <= 0.05, tank
    assert tank["pressure_rms_rel_error"] <= 0.02, tank
    assert tank["bed_probe_range_rel"] <= 0.02, tank
    floe = floe_rest_summary(run_floe_at_rest(0.01, 3.0, ['mps.scheme="refined"']))
    assert floe["floe_tilt_deg"] <= 1.0, floe
    assert max(abs(h) for h in floe["floe_heave_d"]) <= 0.2, floe


def test_free_surface_preset_keeps_water_still_and_a_standing_wave_undamped():
    """Issue 41: mps.scheme = "free_surface" (the wave cases' corrected pair form and cap of
    two spacings, the corrected divergence, the verlet step by time.integrator = "auto", the
    hexagonal start, the biharmonic velocity filter at 450 /s) meets issue 12's still-water
    targets, here over 2-3 s, as the refined preset does above, and keeps the sloshing box's
    first mode at linear theory's frequency within 1 % and its decay at most 0.03 /s over 8 s
    (the refined preset's: 0.30 /s). Measured over 4-5 s: 0.0030 m/s, 0.017 m/s, 1.0 %,
    0.9 %; 0.85 degrees, -0.11 to -0.02 d; the mode +0.4 %, 0.022 /s (docs/validation.md,
    "The velocity filter": without the filter this setting's still water is 0.025 m/s rms)."""
    import tempfile
    from pathlib import Path
    from mpsfloe.validation import floe_rest_summary, run_floe_at_rest, run_sloshing, still_water_summary
    preset = ['mps.scheme="free_surface"']
    tank = still_water_summary(run_hydrostatic(0.01, 3.0, preset), window_s=1.0, settle_s=1.0)
    assert tank["rms_speed_m_s"] <= 0.01, tank
    assert tank["max_speed_m_s"] <= 0.05, tank
    assert tank["pressure_rms_rel_error"] <= 0.02, tank
    assert tank["bed_probe_range_rel"] <= 0.02, tank
    floe = floe_rest_summary(run_floe_at_rest(0.01, 3.0, preset))
    assert floe["floe_tilt_deg"] <= 1.0, floe
    assert max(abs(h) for h in floe["floe_heave_d"]) <= 0.2, floe
    with tempfile.TemporaryDirectory() as tmp:
        mode = run_sloshing(Path(tmp) / "box", 0.01, 8.0, preset)
    assert abs(mode["omega_rel_error"]) <= 0.01, mode
    assert mode["sigma_1_s"] <= 0.03, mode


@pytest.fixture(scope="module")
def dam_break():
    return run_dam_break(spacing_m=0.01, T_end=3.2)  # L/d = 25, the case's scheme (refined)


def test_dam_break_front_against_martin_moyce(dam_break, martin_moyce):
    """Front Z/L against Martin & Moyce: within 15 % once the flow is free of the release
    (T >= 1.8); at most 22 % ahead for 0.5 <= T < 1.8; never behind by more than 15 %
    (the refined scheme, the case's, on 2026-12-21: +12.9 to +16.2 % ahead for
    0.85 <= T < 1.8 and +4.3 to +12.6 % after; the standard scheme on 2026-12-20 +14.4 to
    +19.5 % and +7.8 to +12.5 %).

    22 %: the Koshizuka lab's reference code runs 14-19 % ahead of the experiment there
    (Z/L = 1.61 at T = 1.06, 1.97 at 1.42, 2.37 at 1.77, run beside this code on the same
    machine); frictionless particle methods are ahead by this much (docs/validation.md)."""
    T = martin_moyce[:, 0]
    err = front_errors(dam_break, martin_moyce)
    window = (T >= 0.5) & (T <= 3.0)
    early = window & (T < 1.8)
    late = window & (T >= 1.8)
    assert early.sum() >= 3 and late.sum() >= 5
    assert err[early].max() < 0.22, dict(zip(T[early], err[early]))
    assert np.abs(err[late]).max() < 0.15, dict(zip(T[late], err[late]))
    assert err[window].min() > -0.15


def test_dam_break_front_is_the_experiment_released_later(dam_break, martin_moyce):
    """The early gap is a start-time offset: one shift dT of the simulated curve brings
    every experimental point with T >= 0.8 within 5 % (refined, 2026-12-21: dT = 0.21,
    within 3.4 %; standard, 2026-12-20: dT = 0.25). A front that ran too fast or
    too slow, or accelerated wrongly, could not be aligned so (docs/validation.md)."""
    dT, err = release_offset(dam_break, martin_moyce)
    assert 0.0 < dT < 0.5
    assert np.abs(err).max() < 0.05, (dT, err)


def test_dam_break_front_speed(dam_break, martin_moyce):
    """The front speed dZ/dT over 1.2 <= T <= 3 within 10 % of the experiment's."""
    T, Z = martin_moyce[:, 0], martin_moyce[:, 1]
    sel = (T >= 1.15) & (T <= 3.0)
    ref_speed = np.polyfit(T[sel], Z[sel], 1)[0]
    t = np.array(dam_break.T)
    z = np.array(dam_break.Z_over_L)
    m = (t >= 1.15) & (t <= 3.0)
    sim_speed = np.polyfit(t[m], z[m], 1)[0]
    assert abs(sim_speed / ref_speed - 1) < 0.10, (sim_speed, ref_speed)


def test_dam_break_front_at_twice_the_resolution(martin_moyce):
    """L/d = 50 (d = 5 mm, the case's scheme): the same checks as at L/d = 25. The front is at
    most 22 % ahead for 0.5 <= T < 1.8, one start-time offset aligns every point with T >= 0.8
    within 5 %, and its speed over 1.2 <= T <= 3 is within 10 %. Once free of the release
    (T >= 1.8) it runs up to 15.6 % ahead (2026-12-21: +7.9 to +15.6 %), past the 15 % that
    L/d = 25 meets: the known deviation of a frictionless method, which the finer lattice's
    smaller numerical friction shows more (the experiment's bed friction is not modelled);
    it is held at 17 %, and never behind by more than 15 %."""
    run = run_dam_break(spacing_m=0.005, T_end=3.2)
    T = martin_moyce[:, 0]
    err = front_errors(run, martin_moyce)
    window = (T >= 0.5) & (T <= 3.0)
    early, late = window & (T < 1.8), window & (T >= 1.8)
    assert err[early].max() < 0.22, dict(zip(T[early], err[early]))
    assert np.abs(err[late]).max() < 0.17, dict(zip(T[late], err[late]))
    assert err[window].min() > -0.15
    dT, aligned = release_offset(run, martin_moyce)
    assert 0.0 < dT < 0.5 and np.abs(aligned).max() < 0.05, (dT, aligned)
    Z, sel = martin_moyce[:, 1], (T >= 1.15) & (T <= 3.0)
    t, z = np.array(run.T), np.array(run.Z_over_L)
    m = (t >= 1.15) & (t <= 3.0)
    assert abs(np.polyfit(t[m], z[m], 1)[0] / np.polyfit(T[sel], Z[sel], 1)[0] - 1) < 0.10


def test_cli_run_writes_outputs(tmp_path):
    """A short run through the CLI leaves the VTU series, the .pvd and summary.json."""
    from mpsfloe.cli import main
    out = tmp_path / "run"
    rc = main(["run", "dam_break", "--out", str(out), "--end-time", "0.04", "--quiet",
               "--set", "particles.spacing_m=0.025", "--set", "output.interval_s=0.02",
               "--set", 'particles.arrangement="square"'])   # the column's 10 x 20 lattice points (either scheme)
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["particles"]["by_kind"]["fluid"] == 200
    assert summary["steps"] > 0 and summary["particle_steps_per_s"] > 0
    assert abs(summary["simulated_time_s"] - 0.04) < 1e-12
    pvd = (out / "particles.pvd").read_text()
    assert pvd.count("<DataSet") == 3
    import meshio
    mesh = meshio.read(out / "particles_00002.vtu")
    for name in ("id", "kind", "body", "velocity", "pressure", "number_density"):
        assert name in mesh.point_data
    assert (mesh.point_data["kind"] == 0).sum() == 200


def test_cli_refuses_existing_run(tmp_path):
    from mpsfloe.cli import main
    out = tmp_path / "run"
    args = ["run", "dam_break", "--out", str(out), "--end-time", "0.002", "--quiet",
            "--set", "particles.spacing_m=0.025"]
    assert main(args) == 0
    assert main(args) == 2
    assert main(args + ["--overwrite"]) == 0


@pytest.fixture(scope="module")
def impact():
    from mpsfloe.validation import impact_summary, run_dam_break_impact
    return impact_summary(run_dam_break_impact(0.01, 1.5, 0.02))     # the case's scheme (refined)


def test_dam_break_energy_never_rises(impact):
    """Kinetic + potential energy of the fluid may only fall (viscosity, DS, the
    projection, particles leaving the tank): its largest rise above the lowest value so
    far stays below 0.5 % of the start (the refined scheme, the case's: 0.16 %, and
    0.05-0.17 % from eight 0.1 mm/s starts; with the space potential surface's divergence
    source held at 10 /s in place of 3 /s, a wall jet's deficient particles fed it
    0.13-0.78 %, a round-off lottery; the standard scheme below)."""
    assert impact["energy_largest_rise"] < 5e-3
    assert impact["energy_end_J_m"] < 0.6 * impact["energy_start_J_m"]   # the surge dissipates


def test_refined_dam_break_is_no_worse_than_standard(dam_break, martin_moyce):
    """Issue 12: the refined scheme's front (the case's) no further ahead of Martin &
    Moyce than the standard scheme's at any point of 0.85 <= T < 1.85 (measured +13.6,
    +16.2, +14.5, +12.9, +12.6 % against +16.9, +19.5, +17.1, +15.4, +14.4 %), and the
    standard scheme's energy in the impact tank never rising by more than 0.5 % of the
    start either (measured 0.05-0.14 %)."""
    from mpsfloe.validation import impact_summary, run_dam_break_impact
    T = martin_moyce[:, 0]
    early = (T >= 0.85) & (T < 1.85)
    standard = front_errors(run_dam_break(0.01, 2.0, overrides=['mps.scheme="standard"']), martin_moyce)
    refined = front_errors(dam_break, martin_moyce)
    assert (refined[early] <= standard[early]).all(), (refined[early], standard[early])
    energy = impact_summary(run_dam_break_impact(0.01, 1.5, 0.02, ['mps.scheme="standard"']))
    assert energy["energy_largest_rise"] < 5e-3, energy


def test_dam_break_impact_pressure_rises_plateaus_and_decays(impact):
    """The far-wall probe (y = 2 cm) is dry until the surge arrives (about 0.33 s), then
    sees a peak of several rho g H, then a plateau that decays as the water runs back."""
    w = impact["window_mean_Pa"]
    assert 0.25 < impact["arrival_s"] < 0.40
    assert impact["peak_Pa"] > 2.0 * 1000 * 9.81 * 0.5            # the impact, above twice rho g 2L
    assert w["0.3-0.5"] > w["0.5-0.7"] > w["1-1.5"] > 0.0
    assert 0.2 * 1000 * 9.81 * 0.5 < w["0.7-1"] < 1000 * 9.81 * 0.5   # the plateau: a fraction of rho g 2L


def test_dam_break_far_wall_load_closes_the_momentum_balance_as_d_shrinks(impact):
    """Issue 42: the far wall's force (loads.py: its face pressures) against the momentum
    balance of the water beyond x = 0.9 m (the flux of p + rho u^2 through that section less
    the change of the water's momentum beyond it), as impulses over 0.3-1.0 s. The wall reads
    high by an error of the discretisation, which halves with d (measured 1.182, 1.119 and
    1.063 at d = 2, 1 and 0.5 cm; 1.063 at 1 cm with the whole pressure in the split
    gradient's momentum-conserving pair form: docs/validation.md). So: at d = 1 cm within
    15 % of the balance, and its excess at most 0.8 times that at 2 cm (a wall load missing
    a face, at the wrong depth or of the wrong sign does not converge)."""
    from mpsfloe.validation import impact_summary, run_dam_break_impact
    fine = impact["wall_over_momentum_balance"]["0.3-1"]
    coarse = impact_summary(run_dam_break_impact(0.02, 1.0, 0.04))["wall_over_momentum_balance"]["0.3-1"]
    assert abs(fine - 1.0) <= 0.15, (fine, coarse)
    assert abs(fine - 1.0) <= 0.8 * abs(coarse - 1.0), (fine, coarse)


def test_linear_paddle_theory_delivers_a_short_crest(tmp_path):
    """wavemaker.theory = "linear" (waves.py eq. L1): one crest of H = 3 cm, T = 0.6 s
    (kh = 2.28, far from a long wave) in the flat solitary_wave tank, d = 1 cm. Linear
    theory fed with the paddle's recorded motion gives H at the paddle, and the MPS crest
    0.5 m out is at least 75 % of H (measured 94 % with the wave cases' corrected pair
    form; 85 % under the plain pair form and a 1 cm cap, 85 % with the
    standard scheme; with Goring's law 47-49 %) and within 15 % of the crest of a
    second-order Stokes wave whose first harmonic is linear theory's crest there (eq. S2:
    +14 % on linear theory at kh = 2.28; measured +9 %; the plain form -2 %, the standard
    scheme -2 %, a crest the scheme had damped)."""
    r = run_short_crest(tmp_path / "crest", "linear")
    assert r["linear_at_paddle_m"] == pytest.approx(0.03, rel=0.03)
    g1 = r["gauges"]["G1"]
    assert g1["crest_m"] >= 0.75 * 0.03, g1
    k = waves.linear_wavenumber(0.6, 0.2)
    second_order_crest = g1["linear_m"] + waves.stokes_bound_second_m(2 * g1["linear_m"], k, 0.2)
    assert abs(g1["crest_m"] / second_order_crest - 1.0) < 0.15, g1


def test_sloshing_mode_has_linear_theorys_period_and_never_grows(tmp_path):
    """The standard scheme in the built-in sloshing box (L = 0.6 m, h = 0.2 m, kh = 1.05,
    a = 2 cm) at d = 1 cm for five periods, from three 1 mm/s starts (seeds 1-3): the
    first mode's frequency, averaged over the three, within 5 % of linear theory's
    omega^2 = g k tanh(k h). The particles know the box's length to d and its depth to
    d/2, which alone moves omega by 1.3 % and 0.7 %; the bound is twice that. A single
    run is a round-off lottery: measured +3.1, +3.0 and +1.9 % (mean 2.7 %) from the
    three starts and +5.2 % from rest on 2026-12-20 (+0.9 to +2.4 % in earlier
    runs, with other dependency versions); the refined preset gives +9.3 %. Each run's
    amplitude, period by period, never above where it started: the scheme may damp the
    mode, it must not feed it. Its decay (sigma 0.3-0.9 /s, about the flume's) is
    reported in docs/validation.md."""
    runs = [run_sloshing(tmp_path / f"slosh{seed}", 0.01, 5.0, [
        'mps.scheme="standard"', "particles.start_velocity_noise_m_s=0.001", f"particles.seed={seed}"])
        for seed in (1, 2, 3)]
    assert abs(np.mean([r["omega_rel_error"] for r in runs])) < 0.05, runs
    for r in runs:
        assert r["initial_amplitude_m"] == pytest.approx(0.02, abs=0.005)
        assert max(r["period_amplitudes_m"]) < r["initial_amplitude_m"], r
        assert r["sigma_1_s"] > 0.0, r


def test_verlet_integrator_keeps_a_deep_standing_wave(tmp_path):
    """The deep box (validation.DEEP_BOX: kh = 2.99, a = 2 cm, d = 1 cm, 4 s) with the
    wave_flume's stages at its 2 ms step, under each time integrator. The seed's euler
    step solves the pressure at the step's end positions, which costs the mode
    omega^2 dt / 2 = 0.073 /s of decay (docs/physics.md, "The time integrator"); measured
    0.110 /s under euler and 0.021 /s under verlet (2026-12-22). Bounds: verlet below
    0.04 /s and at least half the integrator's loss below euler; both within 1 % of linear
    theory's omega; under verlet the last period's amplitude below the first's (the mode
    is not fed)."""
    from mpsfloe.validation import WAVE_CASES_GRADIENT, run_deep_sloshing
    stages = [*WAVE_CASES_GRADIENT, 'mps.divergence_model="corrected"', "time.max_dt_s=0.002"]
    runs = {name: run_deep_sloshing(tmp_path / name, 4.0, [*stages, f'time.integrator="{name}"'])
            for name in ("euler", "verlet")}
    euler, verlet = runs["euler"], runs["verlet"]
    loss_1_s = verlet["omega_linear_rad_s"] ** 2 * 0.002 / 2.0
    assert verlet["sigma_1_s"] < 0.04, verlet
    assert euler["sigma_1_s"] - verlet["sigma_1_s"] > 0.5 * loss_1_s, runs
    for r in runs.values():
        assert abs(r["omega_rel_error"]) < 0.01, r
    assert verlet["period_amplitudes_m"][-1] < verlet["period_amplitudes_m"][0], verlet


def test_split_gradient_takes_most_of_the_antisymmetric_period_error_off(tmp_path):
    """The same box with the previous refined preset's gradient (PREVIOUS_REFINED)
    replaced by gradient = "split"
    (the antisymmetric form up to rho g x 4 cm, the corrected difference form above):
    omega within 10 % of linear theory, where the antisymmetric form's stiffness in
    proportion to the pressure gives +16-19 % (docs/validation.md, "Sloshing"); the cap
    leaves the stiffness of the top 4 cm, measured +6.7 to +8.0 % over five runs that
    differ in round-off or a 1 mm/s start. The amplitude never grows."""
    r = run_sloshing(tmp_path / "slosh", 0.01, 5.0, [*PREVIOUS_REFINED, 'mps.gradient="split"'])
    assert abs(r["omega_rel_error"]) < 0.10, r
    assert max(r["period_amplitudes_m"]) < r["initial_amplitude_m"], r


@pytest.mark.parametrize("stage", ['mps.source_term="hs"', 'mps.source_term="ecs"', 'mps.laplacian="hl"'])
def test_the_optional_stages_hold_water_at_rest(stage):
    """HS (Khayyer & Gotoh's higher-order source), ECS (their error-compensating source) and HL
    (the higher-order Laplacian), each in place of the default's stage, run the hydrostatic
    tank for 1 s at d = 2 cm and hold its interior pressure (0.1 H < y < 0.7 H, time-averaged)
    within 10 % of rho g (H - y) (measured +3 to +6 %; the default +4 to +5 % there), so a
    wrong sign or scale of the stage shows."""
    h = run_hydrostatic(0.02, 1.0, [stage])
    y = np.array(h.bin_centres_m)
    err = (np.array(h.pressure_Pa) - h.exact_Pa) / np.array(h.exact_Pa)
    mid = (y > 0.1 * h.depth_m) & (y < 0.7 * h.depth_m)
    assert mid.any() and np.abs(err[mid]).max() < 0.10, err[mid]
