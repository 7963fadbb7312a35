"""The command line: mpsfloe run | report | cases | check | validate | ensemble | sweep.

Exit status: 0 success, 2 bad input (case file or arguments), 3 the run failed,
130 / 143 stopped by SIGINT (Ctrl-C) / SIGTERM after writing a checkpoint.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from mpsfloe.config import CaseError, builtin_cases, load_case, run_setup

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3


class ArgParser(argparse.ArgumentParser):
    def error(self, message):
        print(f"mpsfloe: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def _parser() -> argparse.ArgumentParser:
    from mpsfloe import __version__
    p = ArgParser(prog="mpsfloe", description="MPS particle simulator for floating bodies at coastal structures")
    p.add_argument("--version", action="version", version=f"mpsfloe {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=ArgParser)
    run = sub.add_parser("run", help="run a case (built-in name or TOML file)")
    run.add_argument("case", nargs="?", help="built-in case name (see 'mpsfloe cases') or path to a .toml file")
    run.add_argument("--resume", type=Path, metavar="RUN_DIR",
                     help="continue the run in RUN_DIR from its newest good checkpoint")
    run.add_argument("--out", type=Path, help="run directory (default runs/CASE)")
    run.add_argument("--end-time", type=float, help="override time.end_time_s")
    run.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override any case key, e.g. --set particles.spacing_m=0.02")
    run.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    run.add_argument("--continue", dest="continue_run", action="store_true",
                     help="if --out holds a run of this case, resume it; else start one ('make run')")
    run.add_argument("--threads", type=int, metavar="N",
                     help="threads to run on (default: the cores other processes leave free, "
                          "looked at again every few seconds; also MPSFLOE_THREADS; "
                          "NUMBA_NUM_THREADS bounds it)")
    run.add_argument("--quiet", action="store_true", help="no progress display")
    run.add_argument("--no-report", action="store_true", help="skip the report at the end of the run")
    rep = sub.add_parser("report", help="analyse a run: modes.csv, pictures, animation, report.html")
    rep.add_argument("run_dir", type=Path)
    rep.add_argument("--no-animation", action="store_true", help="skip the animation (faster)")
    sub.add_parser("cases", help="list the built-in cases")
    keys = sub.add_parser("keys", help="the reference of the case keys: every section, or one")
    keys.add_argument("section", nargs="?", help="a section of the case file, e.g. mps or solids")
    keys.add_argument("--markdown", action="store_true", help="the whole reference as docs/reference.md has it")
    check = sub.add_parser("check", help="validate a case and report its particle counts, without running")
    check.add_argument("case")
    check.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    check.add_argument("--preview", type=Path, metavar="DIR",
                       help="write DIR/preview.vtu (the particles before the run) and DIR/preview.png "
                            "(the geometry with every solid, body, region and gauge labelled)")
    val = sub.add_parser("validate", help="run the validation cases and write plots and results.json")
    val.add_argument("--out", type=Path, default=Path("runs/validation"),
                     help="folder for the plots and results.json (default runs/validation; "
                          "--out docs/img updates the documentation's, then 'make docs')")
    val.add_argument("--only", action="append", choices=["hydrostatic", "still_water", "plate", "impact", "dam_break",
                                                       "channel", "waves", "flume", "flume_depths", "focused_group",
                                                       "sloshing", "regular_absorption", "second_order",
                                                       "free_surface"],
                     help="run only these validations (repeatable); results.json keeps the others")
    for name, what in (("ensemble", "N runs of a case that differ in their seed, on Dask"),
                       ("sweep", "an ensemble at every point of a grid of case keys, on Dask")):
        ens = sub.add_parser(name, help=what)
        ens.add_argument("case", help="built-in case name or path to a .toml file")
        if name == "sweep":
            ens.add_argument("--vary", action="append", required=True, metavar="KEY.PATH=V1,V2,...",
                             help="a case key and its values (repeatable: the grid of all of them)")
        ens.add_argument("--members", type=int, default=8 if name == "ensemble" else 4,
                         help="members per grid point (default %(default)s)")
        ens.add_argument("--noise", type=float, default=1e-3, metavar="M_S",
                         help="rms speed of each member's random start velocity (default %(default)g m/s)")
        ens.add_argument("--jitter", type=float, default=0.0, metavar="D",
                         help="lattice jitter in spacings (default 0: it kicks the water, docs/ensembles.md)")
        ens.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                         help="override a case key for every member")
        ens.add_argument("--out", type=Path, help=f"folder of the members and results (default runs/CASE_{name})")
        ens.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
        ens.add_argument("--threads-per-worker", type=int, metavar="T",
                         help="numba threads of each member (default: the cores over the workers)")
        ens.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use this running Dask scheduler")
        ens.add_argument("--quiet", action="store_true", help="no progress display")
    return p


def _load(name, overrides, end_time=None):
    if end_time is not None:
        overrides = [*overrides, f"time.end_time_s={end_time!r}"]
    case, _ = load_case(name, overrides)
    return case


def cmd_cases() -> int:
    import tomllib
    for name, path in builtin_cases().items():
        data = tomllib.loads(path.read_text())
        print(f"{name:20s} {data.get('case', {}).get('description', '')}")
    return 0


def cmd_check(args) -> int:
    from mpsfloe.bodies import place_bodies
    from mpsfloe.boundaries import place_boundaries
    from mpsfloe.geometry import build_geometry
    from mpsfloe.model import Model
    case = _load(args.case, args.set)
    geo = _build(case, build_geometry)
    paddle, _, notes = _build(case, lambda c: place_boundaries(geo, c, c.fluid.gravity_m_s2, Model.from_case(c).n0_nd))
    geo.warnings.extend(notes)
    _build(case, lambda c: place_bodies(geo, c))
    for w in geo.warnings:
        print(f"warning: {w}", file=sys.stderr)
    counts = geo.particles.counts_by_kind()
    print(f"{case.case.name}: {geo.particles.count} particles " +
          ", ".join(f"{k} {v}" for k, v in counts.items()))
    if paddle is not None:
        print(f"wavemaker: {paddle.motion.description}")
    from mpsfloe.state import FLUID
    from mpsfloe.wave_target import describe_target
    target, breaks = _build(case, lambda c: describe_target(c, geo.particles.pos_m[geo.particles.kind == FLUID]))
    if target:
        print(target)
    if breaks:
        print(f"warning: wave target: {breaks}", file=sys.stderr)
    if args.preview is not None:
        from mpsfloe.report import write_preview
        try:
            vtu, png, _ = write_preview(case, geo.particles, args.preview)
        except OSError as exc:
            print(f"mpsfloe: error: the preview cannot be written in '{args.preview}': {exc}", file=sys.stderr)
            return EXIT_RUN_FAILED
        print(f"preview: {png}, {vtu}")
    return 0


def _build(case, builder):
    try:
        return builder(case)
    except ValueError as exc:
        raise CaseError(f"case '{case.case.name}': {exc}") from None


def cmd_validate(args) -> int:
    import json
    from mpsfloe.validation import validate_all
    summary = validate_all(args.out, args.only)
    print(json.dumps(summary, indent=1))
    return 0


def cmd_ensemble(args) -> int:
    from mpsfloe.ensemble.driver import ClusterChoice, SchedulerError, run_ensemble, write_outputs
    from mpsfloe.ensemble.plan import Perturbation, conflicting, grid, lattice_notes, parse_vary, plan
    for flag, value in (("--workers", args.workers), ("--threads-per-worker", args.threads_per_worker)):
        if value is not None and value < 1:
            raise CaseError(f"{flag} {value}: give at least 1")
    vary = parse_vary(args.vary) if args.command == "sweep" else []
    perturbation = Perturbation(args.noise, args.jitter)
    case = _load(args.case, args.set)
    out = args.out or Path("runs") / f"{case.case.name}_{args.command}"
    case_arg = str(Path(args.case).resolve()) if Path(args.case).suffix == ".toml" else args.case
    members = plan(case_arg, out.resolve(), args.members, args.set, vary, perturbation)
    for note in lattice_notes(case_arg, members):
        print(f"warning: {note}", flush=True)
    from mpsfloe.wave_target import shared_paddle_heights
    members, status = _calibrated(case, lambda c: shared_paddle_heights(members, case_arg, say=_say_now))
    if status is not None:
        return status
    conflicts = [c for m in members if (c := conflicting(m))]
    if conflicts:
        more = f" (and {len(conflicts) - 1} more)" if len(conflicts) > 1 else ""
        raise CaseError(f"{conflicts[0]}{more}; give another --out, or delete it to start afresh")
    out.mkdir(parents=True, exist_ok=True)
    choice = ClusterChoice(args.scheduler, args.workers, args.threads_per_worker)
    print(f"{case.case.name}: {len(members)} members ({len(grid(vary))} grid points x {args.members}) "
          f"-> {out}", flush=True)
    try:
        records, stopped_by, _ = run_ensemble(case_arg, members, out.resolve(), choice, progress=not args.quiet)
    except SchedulerError as exc:
        print(f"mpsfloe: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    summary = write_outputs(out, case.case.name, records, grid(vary), args.members, vary,
                            {"velocity_noise_m_s": args.noise, "jitter_d": args.jitter})
    for pt in summary["points"]:
        label = ", ".join(f"{k} = {v}" for k, v in pt["values"].items())
        under = (f"all floes under p = {pt['all_under']['p']:.2f} ({pt['all_under']['low']:.2f}-"
                 f"{pt['all_under']['high']:.2f})" if pt["floes"] else "no floes")
        print(f"{label + ': ' if label else ''}{pt['finished']}/{pt['members']} finished; {under}")
        for f in pt["floes"]:
            m = f["modes"][f["most_likely_mode"]]
            print(f"  floe {f['body']}: most likely {f['most_likely_mode']} (p = {m['p']:.2f}, "
                  f"{m['low']:.2f}-{m['high']:.2f}); goes under p = {f['goes_under']['p']:.2f}")
    print(f"results: {out / 'ensemble.html'}, {out / 'members.csv'}, {out / 'ensemble.json'}")
    if stopped_by:
        print("mpsfloe: stopped; run the same command again to continue (finished members are kept, "
              "interrupted ones resume from their checkpoints)", file=sys.stderr)
        return 128 + stopped_by
    failed = [r for r in records if r["status"] != "done"]
    if failed:
        print(f"mpsfloe: {len(failed)} member{'s' if len(failed) > 1 else ''} did not finish (see "
              f"members.csv and {out / 'logs'}); the others are in the results", file=sys.stderr)
        return EXIT_RUN_FAILED
    return 0


def _thread_share(option):
    """The run's ThreadShare; numba's pool sized to its largest count before numba loads."""
    import os
    from mpsfloe.threads import ThreadsError, ThreadShare, requested_threads, thread_limit
    try:
        fixed, _ = requested_threads(option)
        limit = thread_limit()
    except ThreadsError as exc:
        raise CaseError(str(exc)) from None
    if "numba" not in sys.modules:
        os.environ.setdefault("NUMBA_NUM_THREADS", str(max(fixed or 0, limit)))
    return ThreadShare(fixed, cores=limit)


def cmd_run(args) -> int:
    threads = _thread_share(args.threads)
    from mpsfloe.checkpoint import CheckpointError
    from mpsfloe.simulation import RunError, RunInterrupted, Simulation, prepare_run_dir
    from mpsfloe.wave_target import HARMONIC_PERIODS, find_paddle_height, report_gauge_heights, report_target
    if (args.case is None) == (args.resume is None):
        raise CaseError("give either a case to run or --resume RUN_DIR")
    if args.continue_run and args.case is not None and not args.overwrite:
        case = _load(args.case, args.set, args.end_time)
        out = args.out or Path("runs") / case.case.name
        stored = _resumable_run(out)
        if stored is not None:
            if run_setup(stored) != run_setup(_with_found_paddle_height(case.model_dump(mode="json"), stored)):
                raise CaseError(f"'{out}' holds a run of {stored['case']['name']} with other settings; "
                                "give --overwrite ('make run FRESH=1') to replace it, or another --out")
            print(f"{out} holds a run of {case.case.name}: resuming it (start afresh with "
                  "--overwrite, or 'make run FRESH=1')", flush=True)
            args.resume, args.case, args.set = out, None, []
    if args.resume is not None:
        sim = _resume(args)
        out = args.resume
        print(f"{sim.case.case.name}: resuming at t = {sim.time_s:.4f} s (step {sim.steps}) from "
              f"{sim.resumed_from}, to t = {sim.end_time_s:g} s", flush=True)
    else:
        case = _load(args.case, args.set, args.end_time)
        out = args.out or Path("runs") / case.case.name
        try:
            out = prepare_run_dir(out, args.overwrite)
        except RunError as exc:
            print(f"mpsfloe: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        found, status = _calibrated(case, lambda c: find_paddle_height(c, out, say=_say_now, progress=not args.quiet))
        if status is not None:
            return status
        case = found[0]
        sim = _build(case, lambda c: Simulation(c, out))
        counts = sim.particles.counts_by_kind()
        print(f"{case.case.name}: {sim.particles.count} particles "
              f"({', '.join(f'{k} {v}' for k, v in counts.items())}), d = {case.particles.spacing_m:g} m, "
              f"to t = {sim.end_time_s:g} s -> {out}", flush=True)
    for w in sim.geometry.warnings:
        print(f"warning: {w}", file=sys.stderr)
    sim.threads = threads
    try:
        summary = sim.run(progress=not args.quiet)
    except RunError as exc:
        print(f"mpsfloe: run failed: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except RunInterrupted as exc:
        print(f"mpsfloe: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except CheckpointError as exc:
        print(f"mpsfloe: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    print(f"done: {summary['steps']} steps in {summary['wall_time_s']:.1f} s "
          f"({summary['ms_per_step']:.1f} ms/step, {summary['particle_steps_per_s']:.3g} particle-steps/s); "
          f"outputs in {out}", flush=True)
    target = report_target(out)
    if target is not None and not target["passed"]:
        print(f"wave target: the run ended before the wave passed x = {target['target_x_m']:g} m (about "
              f"{target['measured_until_s']:.2f} s); nothing to compare with the {target['asked_m']:g} m asked yet",
              flush=True)
    elif target is not None:
        print(f"wave target: {target['measured_m']:.4f} m measured at x = {target['target_x_m']:g} m, "
              f"{100 * target['ratio']:.0f} % of the {target['asked_m']:g} m asked (paddle height "
              f"{target['paddle_height_m']:.4f} m, {target['method']})", flush=True)
    heights = report_gauge_heights(out)
    if heights is not None and heights["gauges"]:
        print(f"wave heights over the last {HARMONIC_PERIODS} periods, crest to trough, as shares of the "
              f"{heights['asked_m']:g} m asked: " + ", ".join(
                  f"{name} (x = {v['x_m']:g} m) {v['ratio']:.3f}" + ("" if v["established"] else " (still the ramp)")
                  for name, v in heights["gauges"].items()), flush=True)
    if not args.no_report:
        return _report(out, animation=True)
    return 0


def _say_now(line: str) -> None:
    print(line, flush=True)


def _calibrated(case, calibrate):
    """(calibrate(case), None), or (None, the exit status) when a calibration run of the
    wave target (mpsfloe.wave_target) was stopped or failed; bad input raises CaseError."""
    from mpsfloe.errors import RunError, RunInterrupted
    try:
        return _build(case, calibrate), None
    except RunInterrupted as exc:
        print(f"mpsfloe: the calibration of the wave target was stopped ({signal.Signals(exc.signum).name}); "
              "run the same command again to start it afresh", file=sys.stderr)
        return None, 128 + exc.signum
    except RunError as exc:
        print(f"mpsfloe: a calibration run of the wave target failed: {exc}", file=sys.stderr)
        return None, EXIT_RUN_FAILED


def _with_found_paddle_height(fresh: dict, stored: dict) -> dict:
    """A fresh case (as JSON) with the paddle height a stored run found for the same
    wave target (mpsfloe.wave_target), so that the two compare as the same run."""
    w, old = fresh.get("wavemaker"), stored.get("wavemaker")
    if w and old and w.get("target_x_m") is not None and w.get("paddle_height_m") is None:
        w["paddle_height_m"] = old.get("paddle_height_m")
    return fresh


def _report(run_dir: Path, animation: bool) -> int:
    from mpsfloe.report import make_report
    if not (run_dir / "case.json").exists():
        raise CaseError(f"'{run_dir}' is not a run directory (no case.json)")
    try:
        result = make_report(run_dir, animation=animation)
    except OSError as exc:
        print(f"mpsfloe: error: the report cannot be written in '{run_dir}': {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    for m in result["modes"]:
        sub = f"submerged at {m['submerged_at_s']:.2f} s (#{m['order']})" if m["order"] else "not submerged"
        print(f"  floe {m['body']}: {m['mode']:13s} peak {m['peak_angle_deg']:+6.0f} deg, "
              f"turned back {m['turn_back_deg']:4.0f} deg, {sub}, "
              f"net dx {m['net_dx_m']:+.3f} m")
    c = result["contact"]
    if c is not None:
        print(f"  closest approach in the snapshots: floe-floe {c['floe_floe_d']:.2f} d, floe-wall {c['floe_wall_d']:.2f} d")
    print(f"report: {result['report']}")
    return 0


def _resumable_run(run_dir: Path) -> dict | None:
    """The case (case.json) of the run in run_dir if it can be resumed (it has a
    checkpoint), else None."""
    import json
    try:
        stored = json.loads((run_dir / "case.json").read_text())
    except (OSError, ValueError):
        return None
    return stored if any((run_dir / "checkpoints").glob("step_*.npz")) else None


# --set on resume may change the model and the outputs, not the particles or the geometry
GEOMETRY_SECTIONS = ("particles", "domain", "fluid_regions", "solids", "bodies", "inflow",
                     "wavemaker", "sinks", "damping_zones", "gauges")


def _resume(args):
    """A Simulation rebuilt from RUN_DIR/case.json (plus --set, --end-time), loaded with
    the newest good checkpoint."""
    import json
    from mpsfloe.checkpoint import CheckpointError
    from mpsfloe.config import load_case_data
    from mpsfloe.simulation import Simulation
    case_file = args.resume / "case.json"
    try:
        data = json.loads(case_file.read_text())
    except (OSError, ValueError) as exc:
        raise CaseError(f"--resume {args.resume}: cannot read {case_file} ({exc})") from None
    for item in args.set:
        key = item.split("=", 1)[0].strip()
        if key.split(".", 1)[0] in GEOMETRY_SECTIONS:
            raise CaseError(f"--resume {args.resume}: --set {key} would change the particles or the "
                            "geometry of the run it resumes; start a new run for that (model, time "
                            "and output keys may change on resume)")
    overrides = list(args.set)
    if args.end_time is not None:
        overrides.append(f"time.end_time_s={args.end_time!r}")
    case = load_case_data(data, str(case_file), overrides)
    sim = _build(case, lambda c: Simulation(c, args.resume))
    try:
        sim.resume()
    except CheckpointError as exc:
        raise CaseError(f"--resume {args.resume}: {exc}") from None
    return sim


def cmd_keys(args) -> int:
    """The case keys' reference (config.reference): one section, or every section's keys."""
    from mpsfloe.config.reference import reference_markdown, section_markdown, sections
    if args.markdown:
        print(reference_markdown(), end="")
    elif args.section is None:
        print("sections: " + ", ".join(sections()) + "\n('mpsfloe keys SECTION' for its keys; docs/reference.md)")
    elif args.section.strip("[]") not in sections():
        raise CaseError(f"unknown section '{args.section}'; the sections are: {', '.join(sections())}")
    else:
        print(section_markdown(args.section.strip("[]")), end="")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "cases":
            return cmd_cases()
        if args.command == "keys":
            return cmd_keys(args)
        if args.command == "check":
            return cmd_check(args)
        if args.command == "validate":
            return cmd_validate(args)
        if args.command in ("ensemble", "sweep"):
            return cmd_ensemble(args)
        if args.command == "report":
            return _report(args.run_dir, animation=not args.no_animation)
        return cmd_run(args)
    except CaseError as exc:
        print(f"mpsfloe: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("mpsfloe: interrupted at once; the run keeps its last checkpoint "
              "(resume with 'mpsfloe run --resume RUN_DIR')", file=sys.stderr)
        return 130
