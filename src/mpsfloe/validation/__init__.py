"""Validation runs against known answers, shared by the tests and `mpsfloe validate`.

- hydrostatic tank: pressure against rho g (H - y), surface level, spurious speed;
- dam break: surge front against Martin & Moyce (1952); in its own tank, the fluid's
  energy (it must never rise) and the far wall's impact pressure;
- open channel: discharge against U h, depth against its target, particle budget;
- waves from the piston, the flume, the sloshing box; `validate_all` for `mpsfloe validate`.

One module per group (still_water, dam_break, channel, wavemaker, flume, sloshing; common; runner: `mpsfloe validate`); every name is also here.
"""
from mpsfloe.validation.common import REFERENCE_DIR, running_mean, run_case, plot_gauges  # noqa: F401
from mpsfloe.validation.still_water import HydrostaticResult, run_hydrostatic, still_water_summary, FloeRestResult, run_floe_at_rest, floe_rest_summary, plot_still_water, PlateResult, run_plate_at_rest, plot_hydrostatic  # noqa: F401
from mpsfloe.validation.dam_break import martin_moyce, DamBreakResult, run_dam_break, ImpactResult, fluid_energy_J_m, run_dam_break_impact, roughness, front_errors, release_offset, plot_dam_break, impact_summary, plot_impact, far_wall_force_N_m, section_momentum, wall_over_momentum_balance  # noqa: F401
from mpsfloe.validation.channel import ChannelResult, water_depth_change_m, channel_metrics, plot_channel  # noqa: F401
from mpsfloe.validation.wavemaker import crest_heights, LOW_SOLITARY_GAUGES_M, run_low_solitary, solitary_fit, crest_kinematics, breaking_onset, run_short_crest, FOCUSED_GROUP, run_focused_group, REFLECTION_HALF_WINDOW_S, paddle_reflection, regular_reflection, REGULAR_ABSORPTION_WALL_M, run_regular_absorption, plot_absorption, plot_regular_absorption  # noqa: F401
from mpsfloe.validation.flume import FLUME_GAUGES, FLUME_PERIODS, flume_established_s, run_flume, flume_harmonics, section_energy_flux_W_m, run_flume_energy_flux, SECOND_HARMONIC_GAUGES_M, second_harmonic_split, run_flume_second_harmonic, _gauge_harmonics, flume_second_harmonic, damped_wavenumber_fit, second_harmonic_against_first_order, second_order_readings, plot_second_harmonic  # noqa: F401
from mpsfloe.validation.sloshing import run_sloshing, sloshing_box_overrides, DEEP_BOX, run_deep_sloshing, sloshing_amplitude, standing_mode_fit, sloshing_decay, plot_sloshing  # noqa: F401
from mpsfloe.validation.runner import VALIDATIONS, LONG_BEACH_END_M, LONG_BEACH, FLUME_DEPTH_WAVES, SECOND_ORDER_WAVES, SECOND_ORDER_PADDLES, DENSITY_SOURCE_PRESET, SURFACE_FLAG_PRESET, WAVE_CASES_GRADIENT, SLOSHING_RUNS, validate_all  # noqa: F401
from mpsfloe.output.series import read_csv  # noqa: F401  (the validations read the runs' CSV series with it)
