"""Throughput benchmarks (not tests): `make bench`.

dam_break_ref: the Koshizuka lab's reference dam break, refined: a 0.25 m x 0.5 m
column in a 1.0 m x 0.6 m tank at d = 2.5 mm (about 20,000 fluid particles),
simulated from 0 to 0.2 s with the default scheme (refined); dam_break_standard the same
with mps.scheme = "standard" (Koshizuka & Oka 1996, the reference code's).
bodies_*: the body module's cost. channel: the
open_channel case at d = 4 mm (about 21,000 particles) with inflow, weir and sink,
whose `boundaries` phase is the cost of the inflow and outflow. scaling_*: the reference
dam break's first 0.05 s at three spacings (the step's cost per particle as the count
grows four and sixteen times). shared_machine: the
start of the reference dam break run as `mpsfloe run` alone, then twice at once, each
choosing its threads by the load (mpsfloe.threads): the speed of each against alone.
Prints one table, then one JSON object as the last line.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mpsfloe.process import tune_for_runs

tune_for_runs()   # a run's process settings (BLAS on one thread, ...), as the command makes them

from mpsfloe.config import load_case  # noqa: E402  (after the settings)
from mpsfloe.simulation import Simulation  # noqa: E402


def bench_case(name: str, overrides: list[str], end_time_s: float, warmup_steps: int = 3) -> dict:
    case, _ = load_case(name, overrides)
    # compile the kernels outside the timed run
    warm = Simulation(case, end_time_s=end_time_s)
    for _ in range(warmup_steps):
        warm.step()
    sim = Simulation(case, end_time_s=end_time_s)
    t0 = time.perf_counter()
    summary = sim.run(progress=False)
    wall = time.perf_counter() - t0
    phases = summary["ms_per_step_by_phase"]
    return {
        "case": name,
        "particles": summary["particles"]["total"],
        "fluid": summary["particles"]["by_kind"].get("fluid", 0),
        "steps": summary["steps"],
        "simulated_s": summary["simulated_time_s"],
        "wall_s": wall,
        "ms_per_step": 1e3 * wall / summary["steps"],
        "ms_search": phases["search"], "ms_kernels": phases["kernels"],
        "ms_assembly": phases["assembly"], "ms_solve": phases["solve"], "ms_bodies": phases["bodies"],
        "ms_boundaries": phases["boundaries"],
        "ppe_iterations_mean": summary["ppe_iterations"]["mean"],
        "particle_steps_per_s": summary["particles"]["total"] * summary["steps"] / wall,
        "simulated_s_per_wall_s": summary["simulated_time_s"] / wall,
    }


def _floes(count: int) -> str:
    """`count` small floes (2.5 cm x 1 cm, s.g. 0.91) in rows inside the water column."""
    per_row = 8
    rows = -(-count // per_row)
    return "bodies=[" + ",".join(
        f'{{name="f{r}", length_m=0.025, thickness_m=0.01, center_m=[0.02, {0.03 + 0.03 * r:.3f}],'
        f' specific_gravity=0.91, count={min(per_row, count - r * per_row)}, pitch_m=[0.03, 0.0]}}'
        for r in range(rows)) + "]"


BENCHES = {
    "dam_break_ref": ("dam_break", ["particles.spacing_m=0.0025"], 0.2),
    # the same with the seed's scheme (the standard collision, the surface flag, the
    # density source, the minimum-pressure gradient; the square lattice)
    "dam_break_standard": ("dam_break", ["particles.spacing_m=0.0025", 'mps.scheme="standard"'], 0.2),
    # the body module's cost: the same start of the dam break with 0, 6 and 100 bodies
    "bodies_0": ("dam_break", ["particles.spacing_m=0.0025"], 0.02),
    "bodies_6": ("dam_break", ["particles.spacing_m=0.0025", _floes(6)], 0.02),
    "bodies_100": ("dam_break", ["particles.spacing_m=0.0025", _floes(100)], 0.02),
    "channel": ("open_channel", ["particles.spacing_m=0.004"], 0.3),
    # how the step's cost grows with the particle count: the reference dam break's first
    # 0.05 s at d = 5, 2.5 and 1.25 mm (about 6k, 24k and 94k particles)
    "scaling_5mm": ("dam_break", ["particles.spacing_m=0.005"], 0.05),
    "scaling_2.5mm": ("dam_break", ["particles.spacing_m=0.0025"], 0.05),
    "scaling_1.25mm": ("dam_break", ["particles.spacing_m=0.00125"], 0.05),
}
SCALING = ("scaling_5mm", "scaling_2.5mm", "scaling_1.25mm")


def scaling(rows: list[dict]) -> dict | None:
    """The scaling rows' ms a step per thousand particles, the largest over the smallest
    of them (linear growth: 1), and their CG iterations a step."""
    rows = [r for r in rows if r["bench"] in SCALING]
    if len(rows) < 2:
        return None
    per_k = {r["bench"]: 1e3 * r["ms_per_step"] / r["particles"] for r in rows}
    return {"ms_per_step_per_1000_particles": per_k, "spread": max(per_k.values()) / min(per_k.values()),
            "ppe_iterations": {r["bench"]: r["ppe_iterations_mean"] for r in rows}}


SHARED = ("dam_break", ["particles.spacing_m=0.0025"], 0.05)


def _cli_runs(count: int, out: Path) -> list[dict]:
    """`count` runs of SHARED started at once as mpsfloe processes; their summaries."""
    name, overrides, end = SHARED
    procs = []
    for k in range(count):
        args = [sys.executable, "-m", "mpsfloe", "run", name, "--out", str(out / f"run{k}"), "--overwrite",
                "--quiet", "--no-report", "--end-time", str(end)]
        for o in overrides:
            args += ["--set", o]
        procs.append(subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    summaries = []
    for k, p in enumerate(procs):
        _, err = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"shared_machine run {k} failed: {err}")
        summaries.append(json.loads((out / f"run{k}" / "summary.json").read_text()))
    return summaries


def bench_shared() -> dict:
    """ms/step of a run alone and of two runs started at once (each against alone)."""
    with tempfile.TemporaryDirectory() as tmp:
        _cli_runs(1, Path(tmp))                     # compile and cache the kernels
        alone = _cli_runs(1, Path(tmp))[0]
        pair = _cli_runs(2, Path(tmp))
    return {"bench": "shared_machine", "ms_per_step_alone": alone["ms_per_step"],
            "threads_alone": alone["threads"]["final"],
            "ms_per_step_together": [s["ms_per_step"] for s in pair],
            "threads_together": [s["threads"]["final"] for s in pair],
            "speed_vs_alone": [alone["ms_per_step"] / s["ms_per_step"] for s in pair]}


def table(rows: list[dict], shared: dict | None, grow: dict | None = None) -> str:
    """The benchmarks as one table (ms per step by phase, PPE iterations, throughput)."""
    head = ("bench", "particles", "steps", "wall s", "ms/step", "search", "kernels", "assembly", "solve",
            "bodies", "bound.", "PPE it", "p-steps/s")
    lines = [" | ".join(f"{h:>9s}" if i else f"{h:18s}" for i, h in enumerate(head))]
    for r in rows:
        cells = [f"{r['bench']:18s}", f"{r['particles']:9d}", f"{r['steps']:9d}", f"{r['wall_s']:9.1f}",
                 f"{r['ms_per_step']:9.1f}", *(f"{r[k]:9.1f}" for k in ("ms_search", "ms_kernels", "ms_assembly",
                                                                       "ms_solve", "ms_bodies")),
                 f"{r['ms_boundaries']:9.2f}", f"{r['ppe_iterations_mean']:9.1f}", f"{r['particle_steps_per_s']:9.3g}"]
        lines.append(" | ".join(cells))
    if shared is not None:
        lines.append(f"shared_machine: alone {shared['ms_per_step_alone']:.1f} ms/step on "
                     f"{shared['threads_alone']} threads; two at once "
                     + ", ".join(f"{m:.1f} ms/step on {t} thread{'s' if t > 1 else ''} ({v:.2f} x alone)"
                                 for m, t, v in zip(shared["ms_per_step_together"], shared["threads_together"],
                                                    shared["speed_vs_alone"])))
    if grow is not None:
        lines.append("scaling: ms a step per 1000 particles " + ", ".join(
            f"{k.split('_')[1]} {v:.2f} ({grow['ppe_iterations'][k]:.1f} CG it.)"
            for k, v in grow["ms_per_step_per_1000_particles"].items())
            + f"; largest / smallest {grow['spread']:.2f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--only", choices=sorted([*BENCHES, "shared_machine"]), action="append")
    args = p.parse_args(argv)
    rows, shared = [], None
    for key in args.only or [*BENCHES, "shared_machine"]:
        if key == "shared_machine":
            shared = bench_shared()
            continue
        name, overrides, end = BENCHES[key]
        r = bench_case(name, overrides, end)
        r["bench"] = key
        rows.append(r)
        print(f"{key}: {r['wall_s']:.1f} s", file=sys.stderr, flush=True)
    grow = scaling(rows)
    print(table(rows, shared, grow), flush=True)
    record = rows[0] if rows else {}
    print(json.dumps({**record, "benchmarks": rows, "shared_machine": shared, "scaling": grow}
                     if len(rows) != 1 or shared else record))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
