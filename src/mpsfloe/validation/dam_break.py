"""The dam break: the surge front against Martin & Moyce (1952), the fluid's energy, the far
wall's impact pressure, and the far wall's force against the water's momentum balance."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mpsfloe.config import load_case
from mpsfloe.simulation import Simulation
from mpsfloe.state import FLUID
from mpsfloe.validation.common import REFERENCE_DIR, running_mean


def martin_moyce() -> np.ndarray:
    """Martin & Moyce (1952) surge front, rows of (T, Z/L) (src/mpsfloe/data, digitised from the paper)."""
    text = (REFERENCE_DIR / "martin_moyce_1952_front.csv").read_text()
    rows = [line for line in text.splitlines() if line and not line.startswith("#")]
    return np.array([[float(v) for v in line.split(",")] for line in rows[1:]])


@dataclass
class DamBreakResult:
    spacing_m: float
    column_width_m: float
    T: list = field(default_factory=list)          # t sqrt(2 g / L)
    Z_over_L: list = field(default_factory=list)   # front from the back wall
    particles: int = 0
    steps: int = 0
    wall_s: float = 0.0


def run_dam_break(spacing_m: float = 0.01, T_end: float = 3.2, tank_length_m: float = 2.0,
                  overrides=()) -> DamBreakResult:
    """The built-in dam break in a tank long enough that the front is free up to T_end."""
    import time
    case, _ = load_case("dam_break", [f"particles.spacing_m={spacing_m}",
                                      f"domain.x_max_m={tank_length_m}", f"solids.0.x_max_m={tank_length_m}",
                                      *overrides])
    L = case.fluid_regions[0].x_max_m - case.fluid_regions[0].x_min_m
    scale = np.sqrt(2 * case.fluid.gravity_m_s2 / L)
    sim = Simulation(case, end_time_s=T_end / scale)
    res = DamBreakResult(spacing_m=spacing_m, column_width_m=L, particles=sim.particles.count)

    def observe(sim):
        f = sim.particles.kind == FLUID
        res.T.append(sim.time_s * scale)
        res.Z_over_L.append(float((sim.particles.pos_m[f, 0].max() + spacing_m / 2) / L))

    t0 = time.perf_counter()
    sim.run(observe=observe)
    res.steps = sim.steps
    res.wall_s = time.perf_counter() - t0
    return res


@dataclass
class ImpactResult:
    """The dam break in its own 1 m tank: the fluid's energy and the far wall's pressure."""
    spacing_m: float
    probe_y_m: float
    time_s: list = field(default_factory=list)
    kinetic_J_m: list = field(default_factory=list)     # per metre of width (2D)
    potential_J_m: list = field(default_factory=list)   # m g y, from the bed
    wall_pressure_Pa: list = field(default_factory=list)
    wall_force_N_m: list = field(default_factory=list)    # the far wall's x-force (loads.py)
    section_flux_N_m: list = field(default_factory=list)  # (p + rho u^2) through x = section_x_m
    momentum_beyond_N_s_m: list = field(default_factory=list)   # the water's x-momentum beyond it
    section_x_m: float = math.nan


def far_wall_force_N_m(s, geometry, x_from_m: float, spacing_m: float, density_kg_m3: float,
                       gravity_m_s2) -> float:
    """The x-force per metre of width on the tank's face segments that face -x beyond
    x_from_m (the far wall), as loads.csv computes a solid's load (loads.wall_load)."""
    from mpsfloe.loads import FIRST_ROW_DEPTH_D, face_segments, wall_load
    from mpsfloe.state import WALL
    walls = np.flatnonzero((s.kind == WALL) & (s.pos_m[:, 0] > x_from_m))
    first = walls[geometry.depth_at(s.pos_m[walls]) <= FIRST_ROW_DEPTH_D]
    owner, normal = face_segments(geometry, s.pos_m[first])
    far = normal[:, 0] < -0.5
    j = first[owner[far]]
    return wall_load(s.pos_m[j], s.pressure_Pa[j], normal[far], spacing_m, density_kg_m3, gravity_m_s2,
                     (0.0, 0.0))[0]


def section_momentum(s, x_m: float, spacing_m: float, density_kg_m3: float) -> tuple[float, float]:
    """(the momentum flux through the vertical section x = x_m, the x-momentum of the water
    beyond it), per metre of width: the flux sum (p + rho u_x^2) d over the fluid particles
    within d / 2 of the section (each stands for a strip d high), the momentum sum rho d^2
    u_x over those with x > x_m."""
    f = s.kind == FLUID
    x, u, p = s.pos_m[f, 0], s.vel_m_s[f, 0], s.pressure_Pa[f]
    at = np.abs(x - x_m) < 0.5 * spacing_m
    flux = float(((p[at] + density_kg_m3 * u[at] ** 2) * spacing_m).sum())
    return flux, float(density_kg_m3 * spacing_m ** 2 * u[x > x_m].sum())


def wall_over_momentum_balance(res: ImpactResult, t0_s: float, t1_s: float) -> float:
    """The far wall's impulse over (t0, t1] against what the water beyond the section takes
    from the wall by its momentum balance: the flux's impulse through the section less the
    change of the momentum beyond it (no other x-force acts there: the bed's friction is
    left out). 1 for a wall load that closes the balance."""
    t = np.asarray(res.time_s)
    dt = np.diff(t, prepend=t[0])
    w = (t > t0_s) & (t <= t1_s)
    first, last = np.flatnonzero(w)[[0, -1]]
    m = np.asarray(res.momentum_beyond_N_s_m)
    before = max(first - 1, 0)   # the momentum at the window's start: the record before its first
    balance = (np.asarray(res.section_flux_N_m)[w] * dt[w]).sum() - (m[last] - m[before])
    return float((np.asarray(res.wall_force_N_m)[w] * dt[w]).sum() / balance)


def fluid_energy_J_m(s, density_kg_m3: float, spacing_m: float, g_m_s2: float) -> tuple[float, float]:
    """(kinetic, potential) energy of the fluid particles per metre of width: each
    particle carries the mass rho d^2; potential m g y from y = 0 (the bed)."""
    f = s.kind == FLUID
    m = density_kg_m3 * spacing_m ** 2
    v2 = (s.vel_m_s[f] ** 2).sum(axis=1)
    return float(0.5 * m * v2.sum()), float(m * g_m_s2 * s.pos_m[f, 1].sum())


def run_dam_break_impact(spacing_m: float = 0.01, end_time_s: float = 1.5, probe_y_m: float = 0.02,
                         overrides=()) -> ImpactResult:
    """The built-in dam break (1 m tank) to end_time_s: at every step the fluid's energy, the
    pressure at a probe on the far wall's face (x = 1 m, y = probe_y_m), kernel-weighted over
    the fluid and wall particles within re (gauges.point_pressure), the far wall's force and
    the momentum balance of the water beyond x = 0.9 m (wall_over_momentum_balance)."""
    from mpsfloe.gauges import point_pressure
    case, _ = load_case("dam_break", [f"particles.spacing_m={spacing_m}", *overrides])
    sim = Simulation(case, end_time_s=end_time_s)
    x_wall = case.domain.x_max_m
    res = ImpactResult(spacing_m=spacing_m, probe_y_m=probe_y_m, section_x_m=x_wall - 0.1)
    rho, g = case.fluid.density_kg_m3, case.fluid.gravity_m_s2

    def observe(sim):
        k, p = fluid_energy_J_m(sim.particles, rho, spacing_m, g)
        res.time_s.append(sim.time_s)
        res.kinetic_J_m.append(k)
        res.potential_J_m.append(p)
        res.wall_pressure_Pa.append(point_pressure(sim.particles, (x_wall, probe_y_m), sim.model.re_nd_m))
        res.wall_force_N_m.append(far_wall_force_N_m(sim.particles, sim.geometry, x_wall - 0.5, spacing_m, rho,
                                                     sim.model.gravity_m_s2))
        flux, momentum = section_momentum(sim.particles, res.section_x_m, spacing_m, rho)
        res.section_flux_N_m.append(flux)
        res.momentum_beyond_N_s_m.append(momentum)

    observe(sim)
    sim.run(observe=observe)
    return res


def roughness(t_s, p, window_s: float = 0.1, after_s: float = 0.0) -> float:
    """rms of p about its own running mean over window_s, for t >= after_s."""
    t, p = np.asarray(t_s), np.asarray(p, float)
    dev = p - running_mean(t, p, window_s)
    sel = (t >= after_s) & np.isfinite(dev)
    return float(np.sqrt(np.mean(dev[sel] ** 2)))


def front_errors(res: DamBreakResult, reference: np.ndarray) -> np.ndarray:
    """Relative error of the simulated front at each reference time: (Z_sim - Z_ref) / Z_ref."""
    z = np.interp(reference[:, 0], res.T, res.Z_over_L)
    return (z - reference[:, 1]) / reference[:, 1]


def release_offset(res: DamBreakResult, reference: np.ndarray, T_min: float = 0.8,
                   max_offset: float = 0.5) -> tuple[float, np.ndarray]:
    """The start-time offset dT that best aligns the simulated front with the experiment.

    Compares Z_sim(T - dT) with Z_exp(T) at the reference times T >= T_min, for dT in
    [0, max_offset] on a 0.005 grid, and keeps the dT of least rms relative error. An
    experiment whose column is released later than its clock's zero (a gate or a
    diaphragm that takes time to clear) shows up as dT > 0 with a small remaining error;
    a model whose front moves at the wrong speed cannot be aligned by any dT.
    Returns (dT, the relative errors at those times after the shift).
    """
    T = reference[:, 0]
    sel = T >= T_min
    best = (np.inf, 0.0, None)
    for dT in np.arange(0.0, max_offset + 1e-12, 0.005):
        z = np.interp(T[sel] - dT, res.T, res.Z_over_L)
        err = (z - reference[sel, 1]) / reference[sel, 1]
        rms = float(np.sqrt(np.mean(err ** 2)))
        if rms < best[0]:
            best = (rms, float(dT), err)
    return best[1], best[2]


def plot_dam_break(results: list[DamBreakResult], reference: np.ndarray, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(reference[:, 0], reference[:, 1], "ko", label="Martin & Moyce (1952)")
    ax.fill_between(reference[:, 0], 0.85 * reference[:, 1], 1.15 * reference[:, 1], color="0.9",
                    label="±15 %")
    for r in results:
        ax.plot(r.T, r.Z_over_L, label=f"mpsfloe, L/d = {r.column_width_m / r.spacing_m:.0f}")
    ax.set_xlabel("T = t sqrt(2g/L)")
    ax.set_ylabel("Z / L")
    ax.set_xlim(0, 3.2)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def impact_summary(res: ImpactResult) -> dict:
    """The impact run in numbers: energy (its largest rise above the lowest so far, as a
    fraction of the start), the probe's arrival (first p > 100 Pa), peak, window means and
    roughness (rms about the 0.1 s running mean, from the arrival on)."""
    t = np.asarray(res.time_s)
    energy = np.asarray(res.kinetic_J_m) + np.asarray(res.potential_J_m)
    p = np.asarray(res.wall_pressure_Pa, float)
    wet = np.nan_to_num(p) > 100.0
    arrival = float(t[np.argmax(wet)]) if wet.any() else math.nan
    windows = [(0.3, 0.5), (0.5, 0.7), (0.7, 1.0), (1.0, 1.5)]
    return {"spacing_m": res.spacing_m, "probe_y_m": res.probe_y_m, "energy_start_J_m": float(energy[0]),
            "energy_end_J_m": float(energy[-1]),
            "energy_largest_rise": float((energy - np.minimum.accumulate(energy)).max() / energy[0]),
            "arrival_s": arrival, "peak_Pa": float(np.nanmax(p)), "peak_s": float(t[np.nanargmax(p)]),
            "window_mean_Pa": {f"{a:g}-{b:g}": float(np.nanmean(p[(t >= a) & (t < b)])) for a, b in windows
                               if ((t >= a) & (t < b)).any()},
            "roughness_Pa": roughness(t, p, 0.1, arrival if math.isfinite(arrival) else 0.0),
            "wall_over_momentum_balance": {f"{a:g}-{b:g}": wall_over_momentum_balance(res, a, b)
                                           for a, b in [*windows[:3], (0.3, 1.0)] if t[-1] >= b}}


def plot_impact(results: dict[str, ImpactResult], path: Path) -> None:
    """Energy and far-wall pressure of the dam break, one line per scheme."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for k, (name, r) in enumerate(results.items()):
        colour = f"C{k}"
        t = np.asarray(r.time_s)
        e = np.asarray(r.kinetic_J_m) + np.asarray(r.potential_J_m)
        a.plot(t, e / e[0], color=colour, label=name)
        p = np.asarray(r.wall_pressure_Pa, float)
        b.plot(t, p / 1e3, color=colour, lw=0.5, alpha=0.35, label=f"{name}")
        b.plot(t, running_mean(t, p, 0.1) / 1e3, color=colour, lw=2.0, label=f"{name}, 0.1 s mean")
    a.set_xlabel("t (s)")
    a.set_ylabel("fluid energy / its start (kinetic + potential)")
    a.grid(alpha=0.3)
    a.legend()
    b.set_xlabel("t (s)")
    b.set_ylabel(f"far-wall pressure at y = {next(iter(results.values())).probe_y_m:g} m (kPa)")
    b.set_ylim(-1, 12)
    b.grid(alpha=0.3)
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
