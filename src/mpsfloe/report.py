"""The run report: pictures, an animation, modes.csv and report.html in the run directory.

`mpsfloe report RUN_DIR` (also run at the end of every `mpsfloe run`) writes:

* angles.png: each floe's rotation angle against time (the paper's Figs. 4, 7, 8);
* trajectories.png: floe centroid paths with the solids' outlines (Fig. 9);
* frame_TTTTT.png: particle snapshots at [report] frame_times_s, coloured by kind, each
  floe in its own colour with its number (Figs. 3, 5, 6);
* animation.mp4 (ffmpeg from imageio-ffmpeg; animation.gif if that is missing);
* passage_K.png: each floe's passage at the structure (its rotation, three snapshots);
* loads.png: the water's force on every solid against time (loads.csv, loads.py);
* pressure_line_<name>.png: each pressure line's pressure along it against time
  (pressure_lines.csv, gauges.py);
* contacts.png: the contact events, each at its peak force over its duration (contacts.csv,
  contacts.py);
* gauges.png: the surface elevation at every gauge against time (gauges.csv);
* modes.csv (mpsfloe.analysis) and report.html, which gathers all of it.
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from mpsfloe.analysis import FloeResult, Structure, Thresholds, analyse, closest_approach, read_bodies, write_modes_csv
from mpsfloe.output.files import atomic_write_text
from mpsfloe.state import KIND_NAMES, OBSTACLE, has

KIND_COLOURS = {0: "#9ecae1", 1: "#636363", 2: "#bdbdbd", 3: "#31a354", 4: "#e6550d", 6: "#636363"}
FLOE_COLOURS = ["#d62728", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf",
                "#bcbd22", "#1f77b4", "#7f7f7f"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def solid_outlines(case: dict) -> list[tuple[str, np.ndarray]]:
    """(name, polygon) of every solid of a case dict, for drawing."""
    out = []
    for s in case.get("solids", []):
        if s["type"] in ("polygon", "circle"):
            v = np.asarray(s["vertices_m"], float)
            out.append((s.get("name", ""), np.vstack([v, v[:1]])))
        else:
            x0, x1, y0, y1 = s["x_min_m"], s["x_max_m"], s["y_min_m"], s["y_max_m"]
            if s["type"] == "tank":   # the inner outline: left wall, bed, right wall
                out.append((s.get("name", ""), np.array([[x0, y1], [x0, y0], [x1, y0], [x1, y1]])))
            else:
                out.append((s.get("name", ""), np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])))
    return out


def write_preview(case, particles, out_dir: Path) -> tuple[Path, Path, list[str]]:
    """`mpsfloe check CASE --preview DIR`: the particles before the run (preview.vtu) and a
    picture of the geometry (preview.png) with every solid, body, fluid region, sink, damping
    zone, gauge, the inflow and the wavemaker labelled. Returns the two paths and the labels."""
    from matplotlib import patheffects
    from mpsfloe.output.vtk import write_vtu
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    vtu = out_dir / "preview.vtu"
    write_vtu(vtu, particles)
    data = case.model_dump(mode="json")
    plt = _plt()
    dom = case.domain
    width, height = dom.x_max_m - dom.x_min_m, dom.y_max_m - dom.y_min_m
    fig, ax = plt.subplots(figsize=(12, max(2.5, 12 * height / width + 1.0)))
    colour = np.array([KIND_COLOURS.get(k, "#000000") for k in range(len(KIND_NAMES))], dtype=object)
    ax.scatter(particles.pos_m[:, 0], particles.pos_m[:, 1], s=(72 * 12 / width * case.particles.spacing_m) ** 2 * 0.5,
               c=list(colour[np.clip(particles.kind, 0, len(KIND_NAMES) - 1)]), marker="s", linewidths=0)
    labels = []
    halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]

    def label(x, y, text, colour="k"):
        ax.text(x, y, text, ha="center", va="center", fontsize=8, color=colour, zorder=6, path_effects=halo)
        labels.append(text)

    for name, poly in solid_outlines(data):
        ax.plot(poly[:, 0], poly[:, 1], color="0.2", lw=1)
        label(poly[:, 0].mean(), poly[:, 1].max() + 0.02 * height, f"solid '{name}'")
    for k, r in enumerate(case.fluid_regions):
        if r.type == "rectangle":
            label(0.5 * (r.x_min_m + r.x_max_m), 0.5 * (r.y_min_m + r.y_max_m), f"water '{r.name or k}'", "#1f5fa0")
        else:
            v = np.asarray(r.vertices_m)
            label(v[:, 0].mean(), v[:, 1].mean(), f"water '{r.name or k}'", "#1f5fa0")
    for k, sink in enumerate(case.sinks):
        x = 0.5 * (sink.x_min_m + sink.x_max_m) if sink.type == "rectangle" else np.mean([v[0] for v in sink.vertices_m])
        y = 0.5 * (sink.y_min_m + sink.y_max_m) if sink.type == "rectangle" else np.mean([v[1] for v in sink.vertices_m])
        label(x, y, f"sink '{sink.name or k}'", "#a03010")
    for k, z in enumerate(case.damping_zones):
        ax.axvspan(min(z.x_start_m, z.x_end_m), max(z.x_start_m, z.x_end_m), color="#e0c090", alpha=0.3)
        label(0.5 * (z.x_start_m + z.x_end_m), dom.y_max_m - 0.08 * height, f"beach '{z.name or k}'", "#806020")
    body = particles.body
    names = [b.name or f"body{k}" for k, b in enumerate(case.bodies) for _ in range(b.count)]
    for k in range(len(names)):
        sel = body == k
        if sel.any():
            c = particles.pos_m[sel].mean(axis=0)
            label(c[0], c[1] + 0.04 * height, f"{k + 1} {names[k]}" if len(names) > 1 else names[k], FLOE_COLOURS[k % 10])
    for k, g in enumerate(case.gauges):
        ax.axvline(g.x_m, color="#2a8a2a", lw=0.8, ls="--")
        label(g.x_m, dom.y_min_m + (0.12 + 0.06 * (k % 3)) * height, f"gauge '{g.name or k}'", "#2a8a2a")
        if g.y_m is not None:
            ax.plot(g.x_m, g.y_m, "x", color="#2a8a2a")
    if case.inflow is not None:
        label(case.inflow.x_m, case.inflow.y_min_m + case.inflow.depth_m + 0.04 * height, "inflow", "#7030a0")
    if case.wavemaker is not None:
        label(case.wavemaker.x_m, case.wavemaker.y_max_m + 0.03 * height, "wavemaker", "#7030a0")
    ax.set_xlim(dom.x_min_m, dom.x_max_m)
    ax.set_ylim(dom.y_min_m, dom.y_max_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    counts = particles.counts_by_kind()
    ax.set_title(f"{case.case.name}: {particles.count} particles (" + ", ".join(f"{k} {v}" for k, v in counts.items())
                 + f"), d = {case.particles.spacing_m:g} m", fontsize=9)
    fig.tight_layout()
    png = out_dir / "preview.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return vtu, png, labels


def plot_angles(series: dict, path: Path, title: str) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, s in sorted(series.items()):
        ax.plot(s["time_s"], s["angle_deg"] - s["angle_deg"][0], color=FLOE_COLOURS[(k - 1) % 10],
                label=f"{k}")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rotation angle (deg, counterclockwise +)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(title="floe", ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _series_table(path: Path) -> dict | None:
    """A run's CSV series as columns, or None if it is missing or empty."""
    from mpsfloe.output.series import read_csv
    if not path.exists():
        return None
    table = read_csv(path)
    return table or None   # no rows: no columns


def plot_gauges(run_dir: Path, path: Path, title: str) -> bool:
    """gauges.png: the surface elevation at every gauge against time (gauges.csv); False if none."""
    table = _series_table(run_dir / "gauges.csv")
    if table is None:
        return False
    plt = _plt()
    names = list(dict.fromkeys(table["gauge"]))
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.2 + 1.1 * len(names)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        sel = table["gauge"] == name
        ax.plot(table["time_s"][sel], 100 * table["eta_m"][sel], lw=0.8)
        x = table["x_m"][sel][0]
        ax.set_ylabel(f"{name}\n(x = {x:g} m)", fontsize=7)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0, 0].set_title(f"{title}: surface elevation eta (cm)", fontsize=9)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def plot_loads(run_dir: Path, path: Path, title: str) -> bool:
    """loads.png: the water's force on every solid against time (loads.csv); False if none."""
    table = _series_table(run_dir / "loads.csv")
    if table is None:
        return False
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name in dict.fromkeys(table["name"]):
        sel = table["name"] == name
        for ax, column in zip(axes, ("fx_N_per_m", "fy_N_per_m")):
            ax.plot(table["time_s"][sel], table[column][sel], lw=1, label=name)
    axes[0].set_ylabel("F_x (N/m)")
    axes[1].set_ylabel("F_y (N/m)")
    axes[1].set_xlabel("t (s)")
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def plot_pressure_lines(run_dir: Path, out_dir: Path, title: str) -> list[Path]:
    """pressure_line_<name>.png: each pressure line's pressure over time (x) and along the
    line (y, from its start), pressure_lines.csv; none without pressure lines."""
    table = _series_table(run_dir / "pressure_lines.csv")
    if table is None:
        return []
    plt = _plt()
    paths = []
    for name in dict.fromkeys(table["line"]):
        sel = table["line"] == name
        times, along = np.unique(table["time_s"][sel]), np.unique(table["s_m"][sel])
        if len(times) < 2:
            continue
        grid = np.full((len(along), len(times)), np.nan)
        grid[np.searchsorted(along, table["s_m"][sel]), np.searchsorted(times, table["time_s"][sel])] = \
            table["pressure_Pa"][sel]
        fig, ax = plt.subplots(figsize=(8, 3.5))
        mesh = ax.pcolormesh(times, along, grid, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="p (Pa)")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"distance along '{name}' (m)")
        ax.set_title(f"{title}: pressure along '{name}'")
        fig.tight_layout()
        path = out_dir / f"pressure_line_{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_contacts(run_dir: Path, path: Path, title: str) -> bool:
    """contacts.png: every contact event (contacts.csv) as a bar over its duration at the
    height of its peak force, one colour per body and one marker per obstacle; False if the
    run logged none."""
    table = _series_table(run_dir / "contacts.csv")
    if table is None:
        return False
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    bodies = list(dict.fromkeys(table["body"]))
    obstacles = list(dict.fromkeys(table["obstacle"]))
    markers = "os^vD<>p*h"
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    shown = set()
    for k in range(len(table["start_s"])):
        b, o = bodies.index(table["body"][k]), obstacles.index(table["obstacle"][k])
        colour, peak = colours[b % len(colours)], table["peak_force_N_per_m"][k]
        ax.plot([table["start_s"][k], table["end_s"][k]], [peak, peak], color=colour, lw=2, alpha=0.6)
        label = f"{table['body'][k]} - {table['obstacle'][k]}"
        ax.plot(table["peak_time_s"][k], peak, markers[o % len(markers)], color=colour, ms=5,
                label=None if label in shown else label)
        shown.add(label)
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("peak contact force (N/m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def plot_trajectories(series: dict, case: dict, path: Path, title: str) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 3.6))
    for name, poly in solid_outlines(case):
        ax.plot(poly[:, 0], poly[:, 1], color="0.3", lw=1.2)
    for k, s in sorted(series.items()):
        c = FLOE_COLOURS[(k - 1) % 10]
        ax.plot(s["x_m"], s["y_m"], color=c, lw=1, label=f"{k}")
        ax.plot(s["x_m"][0], s["y_m"][0], "o", color=c, ms=4)
        ax.plot(s["x_m"][-1], s["y_m"][-1], "s", color=c, ms=4)
    xs = np.concatenate([s["x_m"] for s in series.values()])
    ys = np.concatenate([s["y_m"] for s in series.values()])
    pad = 0.15
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(max(ys.min() - pad, case["domain"]["y_min_m"]), ys.max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title + " (o start, ■ end)")
    ax.legend(title="floe", ncol=6, fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def snapshots(run_dir: Path) -> list[tuple[float, Path]]:
    """(time, file) of the run's VTU snapshots, from particles.pvd."""
    import re
    pvd = run_dir / "particles.pvd"
    if not pvd.exists():
        return []
    return [(float(t), run_dir / f) for t, f in
            re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd.read_text())]


def draw_frame(ax, vtu: Path, time_s: float, series: dict, view, title: str,
               marker_pt2: float | None = None) -> float:
    """Particles of one snapshot coloured by kind, floes by number, with labels, on axes
    whose limits are the view. The markers are squares one particle spacing wide: their
    size in points^2 is measured from the axes once (a draw of the figure) unless
    marker_pt2 gives it. Returns the marker size, for the next frames of the same axes."""
    import meshio
    from matplotlib import patheffects
    m = meshio.read(vtu)
    pts, kind, body = m.points[:, :2], m.point_data["kind"], m.point_data["body"]
    colour = np.array([KIND_COLOURS.get(int(k), "#000000") for k in range(len(KIND_NAMES))], dtype=object)
    c = colour[np.clip(kind, 0, len(KIND_NAMES) - 1)].astype(object)
    floe = body >= 0
    c[floe] = [FLOE_COLOURS[int(b) % 10] for b in body[floe]]
    (x0, x1), (y0, y1) = view
    inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    if marker_pt2 is None:
        fig = ax.figure
        fig.canvas.draw()
        width_pt = ax.get_window_extent().width * 72.0 / fig.dpi
        walls = has(kind, OBSTACLE) & (body < 0)
        spacing = float(np.median(np.abs(np.diff(np.unique(np.round(pts[walls, 0], 9)))))) if walls.sum() > 1 else 0.01
        marker_pt2 = (0.9 * spacing * width_pt / (x1 - x0)) ** 2
    ax.scatter(pts[inside, 0], pts[inside, 1], s=marker_pt2, c=list(c[inside]), marker="s", linewidths=0)
    for k, s in series.items():
        i = int(np.argmin(np.abs(s["time_s"] - time_s)))
        if x0 <= s["x_m"][i] <= x1:
            # a white outline keeps the number readable over the plate's and the water's particles
            ax.text(s["x_m"][i], s["y_m"][i] + 0.04, str(k), ha="center", va="bottom", fontsize=8,
                    color=FLOE_COLOURS[(k - 1) % 10], weight="bold", zorder=5,
                    path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")])
    ax.set_title(f"{title}   t = {time_s:.2f} s", fontsize=9)
    ax.tick_params(labelsize=7)
    return marker_pt2


def frame_view(case: dict) -> tuple[tuple[float, float], tuple[float, float]]:
    """The frames' window: [report] view_x_m, view_y_m, or the whole domain."""
    d = case["domain"]
    rep = case.get("report") or {}
    return (tuple(rep.get("view_x_m") or (d["x_min_m"], d["x_max_m"])),
            tuple(rep.get("view_y_m") or (d["y_min_m"], d["y_max_m"])))


def write_frames(run_dir: Path, case: dict, series: dict, times: list[float]) -> list[Path]:
    """frame_TTTTT.png at the snapshots nearest `times` (T in ms)."""
    plt = _plt()
    snaps = snapshots(run_dir)
    if not snaps:
        return []
    view = frame_view(case)
    width = view[0][1] - view[0][0]
    height = view[1][1] - view[1][0]
    out = []
    for t in times:
        ts, f = min(snaps, key=lambda s: abs(s[0] - t))
        fig, ax = plt.subplots(figsize=(11, max(1.8, 11 * height / width + 0.8)))
        draw_frame(ax, f, ts, series, view, case["case"]["name"])
        fig.tight_layout()
        path = run_dir / f"frame_{int(round(ts * 1000)):06d}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return sorted(set(out))


def write_passages(run_dir: Path, series: dict, results: list[FloeResult], st: Structure | None) -> list[Path]:
    """passage_K.png for every floe K that came to the structure: its rotation against time
    with the passage shaded (docs/results.md, "How a mode is read") over three snapshots, at
    the passage's start, when it has turned through half its peak, and at its end, in a
    window about the face."""
    plt = _plt()
    snaps = snapshots(run_dir)
    if st is None or not snaps:
        return []
    out = []
    for r in results:
        if not math.isfinite(r.passage_start_s):
            continue
        s = series[r.body]
        t, a = s["time_s"], s["angle_deg"]
        start = int(np.argmin(np.abs(t - r.passage_start_s)))
        end = int(np.argmin(np.abs(t - r.passage_end_s)))
        rel = np.abs(a - a[start])[start:end + 1]
        half = start + int(np.argmax(rel >= 0.5 * rel.max())) if rel.max() > 0 else (start + end) // 2
        fig = plt.figure(figsize=(11, 5.4))
        ax = fig.add_subplot(2, 1, 1)
        ax.plot(t, a - a[0], color=FLOE_COLOURS[(r.body - 1) % 10])
        ax.axvspan(t[start], t[end], color="0.85", label="passage")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("rotation (deg)")
        ax.set_title(f"floe {r.body}: {r.mode} (peak {r.peak_angle_deg:+.0f} deg, turned back "
                     f"{r.turn_back_deg:.0f}, at the end {r.final_angle_deg:+.0f})", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        view = ((st.face_m - 0.25, st.face_m + 0.25), (st.underside_m - 0.2, st.top_m + 0.08))
        size = None
        for n, i in enumerate((start, half, end)):
            ts, f = min(snaps, key=lambda sn: abs(sn[0] - t[i]))
            axf = fig.add_subplot(2, 3, 4 + n)
            size = draw_frame(axf, f, ts, {r.body: s}, view, ("passage start", "half the peak rotation", "passage end")[n], size)
        fig.tight_layout()
        path = run_dir / f"passage_{r.body}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        out.append(path)
    return out


def _clear_frame(ax) -> None:
    """Take a frame's particles, floe numbers and title off the axes."""
    for artist in [*ax.collections, *ax.texts]:
        artist.remove()
    ax.set_title("")


def write_animation(run_dir: Path, case: dict, series: dict, max_frames: int) -> Path | None:
    """animation.mp4 of the snapshots (animation.gif without ffmpeg); None without snapshots."""
    import imageio.v2 as imageio
    plt = _plt()
    snaps = snapshots(run_dir)
    if len(snaps) < 2:
        return None
    step = max(1, math.ceil(len(snaps) / max_frames))
    snaps = snaps[::step]
    view = frame_view(case)
    width = view[0][1] - view[0][0]
    height = view[1][1] - view[1][0]
    fig, ax = plt.subplots(figsize=(10, max(1.8, 10 * height / width + 0.8)), dpi=100)
    images = []
    marker_pt2 = background = None
    for t, f in snaps:
        if background is None:
            # the axes, their ticks and the layout are drawn once, from the first frame, and
            # kept as the background (drawing the ticks took two thirds of a frame): each
            # frame draws only its particles, the floes' numbers and the title over it
            draw_frame(ax, f, t, series, view, case["case"]["name"])
            fig.tight_layout()
            _clear_frame(ax)
            fig.canvas.draw()
            background = fig.canvas.copy_from_bbox(fig.bbox)
        else:
            _clear_frame(ax)
        # the marker size is measured on the laid-out axes, at the first frame
        marker_pt2 = draw_frame(ax, f, t, series, view, case["case"]["name"], marker_pt2)
        fig.canvas.restore_region(background)
        for artist in [*ax.collections, *ax.texts, ax.title]:
            ax.draw_artist(artist)
        img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
        images.append(img[: img.shape[0] // 2 * 2, : img.shape[1] // 2 * 2])
    plt.close(fig)
    fps = max(2, min(25, round(len(snaps) / max(snaps[-1][0] - snaps[0][0], 1e-9) / 2)))
    try:
        import imageio_ffmpeg  # noqa: F401  (ships the ffmpeg binary)
        path = run_dir / "animation.mp4"
        tmp = run_dir / ".animation.tmp.mp4"
        imageio.mimwrite(tmp, images, fps=fps, codec="libx264", quality=7, macro_block_size=2)
    except (ImportError, RuntimeError, OSError):
        path = run_dir / "animation.gif"
        tmp = run_dir / ".animation.tmp.gif"
        imageio.mimwrite(tmp, images, duration=1.0 / fps, loop=0)
    tmp.replace(path)
    return path


def _fmt(v, unit="", digits=3):
    if isinstance(v, float):
        return "–" if math.isnan(v) else f"{v:.{digits}g}{unit}"
    return html.escape(str(v))


def write_html(run_dir: Path, case: dict, summary: dict, results: list[FloeResult],
               st: Structure | None, images: dict[str, list[Path]], animation: Path | None,
               contact: dict | None) -> Path:
    report = case.get("report") or {}
    paper_modes = report.get("paper_modes") or []
    rows = []
    for r in results:
        paper = paper_modes[r.body - 1] if r.body - 1 < len(paper_modes) else "–"
        paper_cell = f"<td>{html.escape(paper)}</td>" if paper_modes else ""
        rows.append(f"<tr><td>{r.body}</td><td><b>{r.mode}</b></td>{paper_cell}"
                    f"<td>{_fmt(r.passage_start_s, ' s')} – {_fmt(r.passage_end_s, ' s')}</td>"
                    f"<td>{_fmt(r.submerged_at_s, ' s')}</td><td>{r.order or '–'}</td>"
                    f"<td>{r.peak_angle_deg:.0f}°</td><td>{r.turn_back_deg:.0f}°</td><td>{r.final_angle_deg:.0f}°</td>"
                    f"<td>{r.net_dx_m:+.3f} m ({r.net_dx_over_length:+.2f} L)</td>"
                    f"<td>{'yes' if r.carried_over else 'no'}</td></tr>")
    counts = summary.get("particles", {})
    params = [("case", case["case"]["name"]), ("description", case["case"].get("description", "")),
              ("particle spacing", f"{case['particles']['spacing_m']:g} m"),
              ("end time", f"{case['time']['end_time_s']:g} s"),
              ("particles at start", ", ".join(f"{k} {v}" for k, v in counts.get("initial_by_kind", {}).items())),
              ("particles at end", ", ".join(f"{k} {v}" for k, v in counts.get("by_kind", {}).items())),
              ("removed", json.dumps(counts.get("removed", {}))),
              ("steps", summary.get("steps", "–")),
              ("simulated time", f"{summary.get('simulated_time_s', math.nan):.3f} s"),
              ("wall time", f"{summary.get('wall_time_s', math.nan):.0f} s"),
              ("ms per step", f"{summary.get('ms_per_step', math.nan):.1f}"),
              ("particle-steps per second", f"{summary.get('particle_steps_per_s', math.nan):.3g}")]
    if case.get("wavemaker"):
        params.append(("wavemaker", (summary.get("paddle") or {}).get("motion", "")))
        target = summary.get("wave_target")
        if target and not target.get("passed", True):
            params.append(("wave target", f"{target['asked_m']:g} m asked at x = {target['target_x_m']:g} m; "
                                          "the run ended before the wave passed there"))
        elif target:
            params.append(("wave target", f"{target['asked_m']:g} m asked at x = {target['target_x_m']:g} m; "
                                          f"{target['measured_m']:.4f} m measured there ({100 * target['ratio']:.0f} %) "
                                          f"with the paddle driven for {target['paddle_height_m']:.4f} m "
                                          f"({target['method']}; wave_target.json)"))
    heights = summary.get("wave_heights")
    if heights and heights["gauges"]:
        params.append(("wave heights (crest to trough)", ", ".join(
            f"{name} {v['ratio']:.3f}" + ("" if v["established"] else " (ramp)") for name, v in heights["gauges"].items())
            + f" of the {heights['asked_m']:g} m asked, over {heights['window_s'][0]:.2f}-{heights['window_s'][1]:.2f} s"))
    if case.get("inflow"):
        params.append(("inflow", f"{case['inflow'].get('velocity_m_s') or 'profile'} m/s over "
                                 f"{case['inflow']['depth_m']:g} m"))
    if contact is not None:
        params.append(("closest approach (snapshots)",
                       f"floe-floe {contact['floe_floe_d']:.2f} d, floe-wall {contact['floe_wall_d']:.2f} d "
                       "(particles 1 d apart in contact; much less means bodies interpenetrate)"))
    for solid, peak in (summary.get("loads") or {}).items():
        if peak.get("peak_time_s") is not None:
            params.append((f"largest load on '{solid}'", f"{peak['peak_N_per_m']:.1f} N/m "
                           f"({peak['peak_fx_N_per_m']:+.1f}, {peak['peak_fy_N_per_m']:+.1f}) at {peak['peak_time_s']:.2f} s"))
    largest = (summary.get("contacts") or {}).get("largest")
    if largest is not None:
        params.append(("largest contact force", f"{largest['peak_force_N_per_m']:.1f} N/m, "
                       f"{largest['body']} on {largest['obstacle']} at {largest['peak_time_s']:.3f} s "
                       f"({summary['contacts']['events']} contact events)"))
    if summary.get("bodies_left"):
        params.append(("left the domain", "; ".join(
            f"{b['name']} at {b['time_s']:.3f} s, from ({b['x_m']:.2f}, {b['y_m']:.2f}) m" for b in summary["bodies_left"])))
    if st is not None:
        params.append(("structure", f"'{st.name}': x {st.x_min_m:g}-{st.x_max_m:g} m, underside "
                                    f"{st.underside_m:g} m, top {st.top_m:g} m"))
    th = Thresholds.of(case)
    param_rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{_fmt(v)}</td></tr>" for k, v in params)

    def imgs(key):
        return "".join(f'<img src="{p.name}" style="max-width:100%">' for p in images.get(key, []))

    video = ""
    if animation is not None:
        video = (f'<video src="{animation.name}" controls loop style="max-width:100%"></video>'
                 if animation.suffix == ".mp4" else f'<img src="{animation.name}" style="max-width:100%">')
    pressure_lines = (f'<h2>Pressure lines</h2>{imgs("pressure_lines")}<p>Data: '
                      '<a href="pressure_lines.csv">pressure_lines.csv</a>.</p>') if images.get("pressure_lines") else ""
    text = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>mpsfloe report: {html.escape(case['case']['name'])}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}</style></head><body>
<h1>{html.escape(case['case']['name'])}</h1>
<h2>Case and run</h2><table>{param_rows}</table>
<h2>Floe modes</h2>
<table><tr><th>floe</th><th>this run</th>{'<th>paper</th>' if paper_modes else ''}<th>passage</th><th>fully under at</th><th>order</th>
<th>peak angle</th><th>turned back</th><th>angle at the end</th><th>net displacement</th><th>carried over</th></tr>{''.join(rows)}</table>
{f"<p>Paper: {html.escape(report['paper_result'])}</p>" if report.get('paper_result') else ''}
<p>Criteria (docs/results.md, "How a mode is read"): the passage runs from the floe's first
approach within one spacing of the structure's face until every particle of it is past the face and
below the underside (fully under); the angles are its rotation over the passage, followed
until the turn the floe is in when it goes fully under ends.
Under-turning: a peak of at least {th.under_turning_deg:g}° without turning back;
half-turning: a peak of at least {th.half_turning_deg:g}°, then a turn back of at least
{100 * th.turn_back_share:.0f} % of it; sliding: neither; not submerged: never fully under (a floe that
dips under the face and comes back out); carried over: reached the shore side beyond the plate
without going under it. Data: <a href="modes.csv">modes.csv</a>, <a href="bodies.csv">bodies.csv</a>.</p>
<h2>Rotation angles</h2>{imgs('angles')}
<h2>Passages at the structure</h2>{imgs('passages') or '<p>No floe came to the structure.</p>'}
<h2>Trajectories</h2>{imgs('trajectories')}
<h2>Gauges</h2>{imgs('gauges') or '<p>No gauges in this case.</p>'}
<h2>Loads on the structures</h2>{imgs('loads') or '<p>No loads recorded.</p>'}
<p>Per unit width, from the water's pressure on each solid's faces (<a href="loads.csv">loads.csv</a>;
docs/usage.md).</p>
{pressure_lines}
<h2>Contacts</h2>{imgs('contacts') or '<p>No body touched another body or a solid.</p>'}
<p>Each contact event of the rigid body contact, its bar over its duration at its peak force
(<a href="contacts.csv">contacts.csv</a>: its impulse and peak force; docs/usage.md).</p>
<h2>Snapshots</h2>{imgs('frames')}
<h2>Animation</h2>{video}
</body></html>
"""
    path = run_dir / "report.html"
    atomic_write_text(path, text)
    return path


def make_report(run_dir: Path, animation: bool = True) -> dict:
    """Analyse a run and write every report artifact; returns what was written."""
    run_dir = Path(run_dir)
    case = json.loads((run_dir / "case.json").read_text())
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    results, st = analyse(run_dir)
    write_modes_csv(results, run_dir / "modes.csv")
    images: dict[str, list[Path]] = {}
    series = read_bodies(run_dir / "bodies.csv") if (run_dir / "bodies.csv").exists() else {}
    name = case["case"]["name"]
    if series:
        plot_angles(series, run_dir / "angles.png", f"{name}: floe rotation")
        plot_trajectories(series, case, run_dir / "trajectories.png", f"{name}: floe trajectories")
        images["angles"] = [run_dir / "angles.png"]
        images["trajectories"] = [run_dir / "trajectories.png"]
    if plot_loads(run_dir, run_dir / "loads.png", f"{name}: loads on the solids"):
        images["loads"] = [run_dir / "loads.png"]
    lines = plot_pressure_lines(run_dir, run_dir, name)
    if lines:
        images["pressure_lines"] = lines
    if plot_contacts(run_dir, run_dir / "contacts.png", f"{name}: contact events"):
        images["contacts"] = [run_dir / "contacts.png"]
    if plot_gauges(run_dir, run_dir / "gauges.png", name):
        images["gauges"] = [run_dir / "gauges.png"]
    report_cfg = case.get("report") or {}
    times = report_cfg.get("frame_times_s") or list(np.linspace(0, summary.get("simulated_time_s", 0), 5))
    images["frames"] = write_frames(run_dir, case, series, times)
    images["passages"] = write_passages(run_dir, series, results, st) if series else []
    movie = write_animation(run_dir, case, series, report_cfg.get("animation_max_frames", 150)) if animation else None
    contact = (closest_approach([f for _, f in snapshots(run_dir)], case["particles"]["spacing_m"])
               if case.get("bodies") else None)   # no bodies: no approach to measure
    page = write_html(run_dir, case, summary, results, st, images, movie, contact)
    return {"modes": [r.__dict__ for r in results], "report": str(page), "contact": contact,
            "animation": str(movie) if movie else None,
            "frames": [str(p) for p in images["frames"]]}
