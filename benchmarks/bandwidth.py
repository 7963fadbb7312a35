"""What each phase of the step costs against what it would cost at the machine's memory
bandwidth (not a test): `python benchmarks/bandwidth.py`.

First the streaming bandwidth of this machine, a triad a = b + s c run by numba on the
threads numba has, at two sizes: arrays that together fit in the last-level cache (the
reference dam break's working set does: its neighbour list and matrix are a few MB each)
and arrays far larger (main memory). Then the reference dam break (d = 2.5 mm, 0-0.05 s,
the default scheme) with its phase times, and for each phase the bytes it must move at
least: every array a pass streams counted once per pass (the neighbour rows as 32-bit
indices, the matrices as 8 bytes an entry, the per-particle arrays as 8 bytes a value),
gathers of a particle's neighbours counted as hits in cache. The phase's time at the
cache's and at memory's bandwidth is that byte count over each; the ratio of the measured
time to the first is how far the phase is from the machine's limit.

The passes counted are those of step.advance under the refined scheme: the predictor's
strain rate (near rows) and viscous term (full rows), the regulariser (near), the number
density (near), the mixed source's divergence (near), the space potential particles'
coefficient (the full rows of the particles that take one, their share counted from the
run's last step), the assembly (full rows, the slots written, moved to CSR), the gradient (near), the
solver's V-cycle (two smoothing passes over the finest matrix, the restriction and
prolongation, two passes over every coarser level) and CG's own product and vector
updates per iteration, and the neighbour search per rebuild (the candidate slots written,
both lists packed).
"""
from __future__ import annotations

import argparse
import json
import time

from mpsfloe.process import tune_for_runs

tune_for_runs()   # a run's process settings (BLAS on one thread, ...), as the command makes them

import numpy as np  # noqa: E402  (after the settings)
from numba import get_num_threads, njit, prange  # noqa: E402

from mpsfloe.config import load_case  # noqa: E402
from mpsfloe.simulation import Simulation  # noqa: E402

CASE = ("dam_break", ["particles.spacing_m=0.0025"], 0.05)
CACHE_BYTES = 12e6          # three arrays of 4 MB: inside a 32 MB last-level cache
MEMORY_BYTES = 768e6        # three arrays of 256 MB


@njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


@njit(parallel=True, cache=True, fastmath=True)
def _chain(a, reps):
    for b in prange(a.shape[0] // 32):
        block = a[32 * b:32 * b + 32]
        for _ in range(reps):
            for k in range(32):          # 32 independent chains: the vector units kept full
                block[k] = block[k] * 0.999999 + 1e-6


def chain_gflop_s(repeats: int = 5) -> float:
    """Arithmetic alone: 256 multiply-adds on each of 65,536 values, 32 independent ones at
    a time (so the vector units, not their latency, set the pace; the values stay in the
    first-level cache), the best of `repeats`, in 1e9 multiply-adds a second: how the
    threads' compute adds up, apart from memory."""
    a = np.ones(65536)
    _chain(a, 4)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        _chain(a, 256)
        best = min(best, time.perf_counter() - t0)
    return a.shape[0] * 256 / best / 1e9


def triad_gb_s(total_bytes: float, repeats: int) -> float:
    """The best of `repeats` triads over three float64 arrays of total_bytes together,
    counted as 24 bytes an element (two reads, one write)."""
    n = int(total_bytes / 24)
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    _triad(a, b, c, 0.5)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        _triad(a, b, c, 0.5)
        best = min(best, time.perf_counter() - t0)
    return 24 * n / best / 1e9


def _timed(run) -> float:
    t0 = time.perf_counter()
    run()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.parse_args(argv)
    threads = get_num_threads()
    compute = chain_gflop_s()
    cache_bw = triad_gb_s(CACHE_BYTES, 200)
    memory_bw = triad_gb_s(MEMORY_BYTES, 5)

    name, overrides, end = CASE
    case, _ = load_case(name, overrides)
    warm = Simulation(case, end_time_s=end)
    for _ in range(3):
        warm.step()
    sim = Simulation(case, end_time_s=end)
    summary = sim.run(progress=False)
    steps = summary["steps"]
    phases = summary["ms_per_step_by_phase"]
    iterations = summary["ppe_iterations"]["mean"]

    s = sim.particles
    n = s.count
    full, near = sim.nlist.idx.shape[0], sim.nlist.near.idx.shape[0]
    from mpsfloe.step import free_surface, pressure_system
    from mpsfloe.state import roles
    role = roles(s.kind)
    surface, virtual = free_surface(s, role, sim.scheme, sim.model, sim.nlist)
    ppe = pressure_system(s, role, surface, virtual, sim.scheme, sim.model, sim.nlist, sim.dts[-1],
                          sim.solver.smoother_radius_m)
    A, smoother = ppe.matrix, ppe.smoother
    nu, nnz, nnz_smooth = A.shape[0], A.indices.shape[0], smoother.indices.shape[0]
    coarse = sim.solver.preconditioner.A[1:]
    levels_nnz = [M.indices.shape[0] + M.diag.shape[0] for M in coarse]
    levels_n = [M.diag.shape[0] for M in coarse]
    transfer = sum(P.indices.shape[0] for P in (*sim.solver.preconditioner.P, *sim.solver.preconditioner.R))
    spp_share = float((virtual.laplacian_a > 0).mean()) if virtual is not None else 0.0
    rebuilds = sim.nlist.builds / max(steps, 1)
    candidates = 25 * full / (np.pi * (sim.nlist.radius_m / sim.nlist.search_cell_m) ** 2) if full else 0

    B = 8.0                     # a float64 value
    vec = B * n                 # one per-particle array
    bytes_ = {
        # the candidate slots written (two lists), both lists packed (read, write), per rebuild;
        # the displacement check of every ensure (positions and their copy, five a step)
        "search": rebuilds * (8 * candidates + 8 * (full + near)) + 5 * 4 * vec,
        # near passes: strain, regulariser, number density, divergence, gradient; full passes:
        # viscous, the space potential's rows; each reads its rows and positions (two values)
        # and writes about two values a particle
        "kernels": 5 * 4 * near + (1 + spp_share) * 4 * full + 7 * 4 * vec,
        # the full rows read, every entry's column and value written to its slot, then moved
        # (read, write) to CSR; the diagonal, source and counts
        "assembly": 4 * full + 8 * nnz + 16 * nnz + 6 * B * nu,
        # per iteration: the V-cycle (two passes over the smoother's matrix, restriction and
        # prolongation, two over each coarser level) and CG's product over the matrix, with
        # about 16 vector passes
        "solve": iterations * (2 * (8 * nnz_smooth + 3 * B * nu) + 8 * transfer + sum(2 * 8 * z for z in levels_nnz)
                               + 8 * nnz + 16 * B * nu),
    }
    # two passes alone, repeated over the same arrays (warm in cache): the solver's product
    # and the number density, each against its own bytes at the cache's bandwidth
    from mpsfloe.kernels.operators import number_density
    from mpsfloe.kernels.sparse import split_matvec_dot
    x, out = np.ones(nu), np.empty(nu)
    alone = {"CG product (split_matvec_dot)": (lambda: split_matvec_dot(A.diag, A.indptr, A.indices, A.data, x, out),
                                               8 * nnz + 3 * B * nu, nnz),
             "number density (near rows)": (lambda: number_density(s.pos_m, sim.nlist.near.ptr, sim.nlist.near.idx,
                                                                   sim.model.re_nd_m), 4 * near + 3 * vec, near)}
    passes = []
    for label, (run, nbytes, entries) in alone.items():
        run()
        best = min(_timed(run) for _ in range(30))
        passes.append({"pass": label, "ms": 1e3 * best, "ns_per_entry": 1e9 * best / entries,
                       "times_cache_bound": best / (nbytes / (cache_bw * 1e9))})
    rows = []
    for phase in ("search", "kernels", "assembly", "solve"):
        ms = phases[phase]
        at_cache = bytes_[phase] / (cache_bw * 1e9) * 1e3
        at_memory = bytes_[phase] / (memory_bw * 1e9) * 1e3
        rows.append({"phase": phase, "ms": ms, "MB": bytes_[phase] / 1e6, "ms_at_cache_bw": at_cache,
                     "ms_at_memory_bw": at_memory, "times_cache_bound": ms / at_cache})
    print(f"on {threads} thread{'s' if threads > 1 else ''}: triad {cache_bw:.1f} GB/s in cache "
          f"({CACHE_BYTES / 1e6:.0f} MB), {memory_bw:.1f} GB/s from memory ({MEMORY_BYTES / 1e6:.0f} MB); "
          f"multiply-adds {compute:.2f} G/s")
    print(f"{name} {' '.join(overrides)} to {end} s: {n} particles, {steps} steps, {full / n:.1f} list and "
          f"{near / n:.1f} near pairs a particle, {100 * spp_share:.0f} % of the particles with a space potential "
          f"coefficient, {nnz / nu:.1f} matrix entries a row ({nnz_smooth / nu:.1f} in the "
          f"smoother), coarse levels {levels_n}, {iterations:.1f} CG iterations, {rebuilds:.2f} list rebuilds a step")
    print(f"{'phase':10s} | {'ms/step':>8s} | {'MB/step':>8s} | {'ms at cache bw':>14s} | {'ms at memory bw':>15s} | "
          f"{'x cache bound':>13s}")
    for r in rows:
        print(f"{r['phase']:10s} | {r['ms']:8.1f} | {r['MB']:8.1f} | {r['ms_at_cache_bw']:14.2f} | "
              f"{r['ms_at_memory_bw']:15.2f} | {r['times_cache_bound']:13.1f}")
    for r in passes:
        print(f"alone, in cache: {r['pass']}: {r['ms']:.3f} ms, {r['ns_per_entry']:.2f} ns an entry, "
              f"{r['times_cache_bound']:.1f} x its cache bound")
    print(json.dumps({"passes": passes, "threads": threads, "chain_G_per_s": compute, "cache_GB_s": cache_bw, "memory_GB_s": memory_bw, "particles": n,
                      "steps": steps, "cg_iterations": iterations, "rebuilds_per_step": rebuilds, "phases": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
