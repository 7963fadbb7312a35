"""Where a step's time goes, kernel by kernel and the solver part by part (not a test):
`python benchmarks/breakdown.py [CASE] [--set KEY=VALUE ...] [--steps N]`.

Runs the case (by default the reference dam break, d = 2.5 mm) for a few steps to compile
and settle, then N steps under cProfile, and prints each numba kernel's time a step (its
calls' own time: a kernel is one call that does not return to Python) and the solver's
parts: the AMG hierarchy's build, the V-cycle's smoothing and its restriction and
prolongation, CG's own products and vector updates. Under the profiler a step runs a little
slower than alone (about a microsecond a call, some thousand calls a step).
"""
from __future__ import annotations

import argparse
import cProfile
import pstats
from pathlib import Path

from mpsfloe.process import tune_for_runs

tune_for_runs()   # a run's process settings (BLAS on one thread, ...), as the command makes them

from mpsfloe.config import load_case  # noqa: E402  (after the settings)
from mpsfloe.simulation import Simulation  # noqa: E402

# the solver's parts: (label, the functions whose own time it is)
SOLVER_PARTS = (
    ("AMG hierarchy build", None),          # AMGPreconditioner.__init__, cumulative
    ("V-cycle: Jacobi smoothing", ("split_smooth_from_zero", "split_jacobi")),
    ("V-cycle: restriction, prolongation", ("csr_matvec", "csr_matvec_add")),
    ("CG: products (A p, the residual)", ("split_matvec_dot", "split_residual")),
    ("CG: vector updates and dots", ("cg_step", "dot", "cg_direction")),
)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case", nargs="?", default="dam_break")
    p.add_argument("--set", action="append", default=None, metavar="KEY=VALUE")
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--warmup", type=int, default=45)
    args = p.parse_args(argv)
    overrides = args.set if args.set is not None else (["particles.spacing_m=0.0025"] if args.case == "dam_break"
                                                       else [])
    case, _ = load_case(args.case, overrides)
    sim = Simulation(case, end_time_s=1e9)
    for _ in range(args.warmup):
        sim.step()
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(args.steps):
        sim.step()
    profile.disable()
    stats = pstats.Stats(profile).stats
    total_s = next(v[3] for (f, _, name), v in stats.items() if name == "step" and f.endswith("simulation.py"))

    def own(name: str) -> float:
        return sum(v[2] for (f, _, n), v in stats.items() if n == name and "mpsfloe" in f)

    def cumulative(name: str, file: str) -> float:
        return sum(v[3] for (f, _, n), v in stats.items() if n == name and f.endswith(file))

    kernels = sorted(((f"{Path(f).stem}.{n}", v[2]) for (f, _, n), v in stats.items()
                      if "mpsfloe/kernels" in f or (f.endswith("pressure.py") and n in ("_fill_rows", "_compact"))),
                     key=lambda kv: -kv[1])
    per = 1e3 / args.steps
    print(f"{args.case} {' '.join(overrides)}: {sim.particles.count} particles, {args.steps} steps after "
          f"{args.warmup}, {per * total_s:.1f} ms a step under the profiler")
    print(f"{'kernel (numba)':40s} | ms/step")
    for name, t in kernels:
        if per * t >= 0.05:
            print(f"{name:40s} | {per * t:7.2f}")
    print(f"{'solver part':40s} | ms/step")
    for label, names in SOLVER_PARTS:
        t = cumulative("__init__", "pressure.py") if names is None else sum(own(n) for n in names)
        print(f"{label:40s} | {per * t:7.2f}")
    solve = cumulative("solve", "pressure.py")
    print(f"{'the solve in all':40s} | {per * solve:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
