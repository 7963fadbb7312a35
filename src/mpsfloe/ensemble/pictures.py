"""ensemble.html and its pictures: per grid point, the mode probabilities of each floe
(with their Wilson intervals), the submergence times, every member's rotation angles
overlaid; for a sweep, the regime map over the varied keys."""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from mpsfloe.config import MODE_NAMES
from mpsfloe.ensemble.stats import pooled_under
from mpsfloe.output.files import atomic_write_text
from mpsfloe.report import FLOE_COLOURS, _plt

MODE_COLOURS = {"under-turning": "#d62728", "half-turning": "#ff7f0e", "sliding": "#2ca02c",
                "not submerged": "#9e9e9e", "carried over": "#1f77b4"}


def plot_modes(stats: dict, path: Path, title: str) -> None:
    """Stacked bars: each floe's probability of each mode; whiskers: the Wilson interval
    of the probability of going under."""
    plt = _plt()
    floes = stats["floes"]
    fig, ax = plt.subplots(figsize=(max(5, 1.1 * len(floes) + 2), 4))
    x = np.arange(len(floes))
    bottom = np.zeros(len(floes))
    for m in MODE_NAMES:
        p = np.array([f["modes"][m]["p"] for f in floes])
        if p.any():
            ax.bar(x, p, bottom=bottom, color=MODE_COLOURS[m], label=m, width=0.7)
        bottom += p
    under = [f["goes_under"] for f in floes]
    ax.errorbar(x + 0.42, [u["p"] for u in under],
                yerr=[[u["p"] - u["low"] for u in under], [u["high"] - u["p"] for u in under]],
                fmt="k.", capsize=3, label="goes under (95 % interval)")
    ax.set_xticks(x, [str(f["body"]) for f in floes])
    ax.set_xlabel("floe")
    ax.set_ylabel(f"probability ({stats['finished']} members)")
    ax.set_ylim(0, 1.05)
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_submergence(records: list[dict], path: Path, title: str) -> None:
    """Every member's submergence time of each floe (one dot per member)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    rng = np.random.default_rng(0)
    for r in records:
        for f in r["floes"]:
            if math.isfinite(f["submerged_at_s"]) and not f["carried_over"]:
                ax.plot(f["body"] + rng.uniform(-0.15, 0.15), f["submerged_at_s"], "o", ms=5, alpha=0.7,
                        color=MODE_COLOURS[f["mode"]])
    ax.set_xlabel("floe")
    ax.set_ylabel("submerged at (s)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_angles(records: list[dict], path: Path, title: str) -> None:
    """Each floe's rotation angle against time, every member overlaid."""
    plt = _plt()
    bodies = sorted({int(k) for r in records for k in r["angles"]})
    if not bodies:
        return
    cols = min(3, len(bodies))
    rows = math.ceil(len(bodies) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.6 * rows), squeeze=False, sharex=True)
    for ax, b in zip(axes.flat, bodies):
        for r in records:
            if str(b) in r["angles"]:
                t, a = r["angles"][str(b)]
                ax.plot(t, a, color=FLOE_COLOURS[(b - 1) % 10], alpha=0.5, lw=0.8)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"floe {b}", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(bodies):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("angle (deg)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_regime_map(summary: dict, path: Path, title: str, reference: list | None = None) -> bool:
    """The probability that a floe goes under (over all floes and members) at every grid
    point, with the most likely mode written in each cell: a map over two varied keys, a
    curve over one, on which `reference` points (value, probability, label), a published
    result, are drawn as stars. False (nothing drawn) for more keys or none."""
    keys = list(summary["vary"])
    if not 1 <= len(keys) <= 2:
        return False
    plt = _plt()

    def p_under(pt):
        return pooled_under(pt)["p"]

    def likely(pt):
        counts = {m: sum(f["modes"][m]["count"] for f in pt["floes"]) for m in MODE_NAMES}
        return max(counts, key=counts.get) if any(counts.values()) else "–"

    points = summary["points"]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    if len(keys) == 1:
        values = [pt["values"][keys[0]] for pt in points]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        xs = values if numeric else list(range(len(values)))   # lists, strings: one place each
        probs = [pooled_under(pt) for pt in points]
        ax.errorbar(xs, [p["p"] for p in probs], yerr=[[p["p"] - p["low"] if p["of"] else 0 for p in probs],
                                                         [p["high"] - p["p"] if p["of"] else 0 for p in probs]],
                    fmt="o-", capsize=3, label="95 % Wilson interval")
        for x, pt in zip(xs, points):
            ax.annotate(likely(pt), (x, p_under(pt)), fontsize=7, xytext=(3, 5), textcoords="offset points")
        for x, p, label in reference or []:
            ax.plot(x, p, "*", color="tab:red", ms=13, label=label)
        if reference:
            ax.legend(fontsize=7, loc="center right")
        if not numeric:
            ax.set_xticks(xs, [str(v) for v in values])
        ax.set_xlabel(keys[0])
        ax.set_ylabel("probability that a floe goes under")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    else:
        xv, yv = summary["vary"][keys[1]], summary["vary"][keys[0]]
        grid = np.full((len(yv), len(xv)), math.nan)
        for pt in points:
            i, j = yv.index(pt["values"][keys[0]]), xv.index(pt["values"][keys[1]])
            grid[i, j] = p_under(pt)
            ax.text(j, i, f"{grid[i, j]:.2f}\n{likely(pt)}", ha="center", va="center", fontsize=7)
        im = ax.imshow(grid, origin="lower", cmap="Blues", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(xv)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xv])
        ax.set_yticks(range(len(yv)), [f"{v:g}" if isinstance(v, float) else str(v) for v in yv])
        ax.set_xlabel(keys[1])
        ax.set_ylabel(keys[0])
        fig.colorbar(im, ax=ax, label="probability that a floe goes under")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _point_label(values: dict) -> str:
    return ", ".join(f"{k} = {v}" for k, v in values.items()) or "all members"


def write_html(out: Path, summary: dict, records: list[dict]) -> Path:
    """ensemble.html in out, with its pictures beside it."""
    sections = []
    if plot_regime_map(summary, out / "regime_map.png", f"{summary['case']}: regime map"):
        sections.append('<h2>Regime map</h2><img src="regime_map.png" style="max-width:100%">')
    for pt in summary["points"]:
        i = pt["point"]
        recs = [r for r in records if r["point"] == i and r["status"] == "done"]
        label = _point_label(pt["values"])
        names = {k: f"{k}_{i:02d}.png" for k in ("modes", "submergence", "angles")}
        if pt["floes"]:
            plot_modes(pt, out / names["modes"], f"modes: {label}")
            plot_submergence(recs, out / names["submergence"], f"submergence times: {label}")
            plot_angles(recs, out / names["angles"], f"rotation, every member: {label}")
        rows = "".join(
            f"<tr><td>{f['body']}</td><td>{f['most_likely_mode']}</td>"
            + "".join(f"<td>{f['modes'][m]['p']:.2f} ({f['modes'][m]['low']:.2f}-{f['modes'][m]['high']:.2f})</td>"
                      for m in MODE_NAMES)
            + f"<td>{_fmt_spread(f['submerged_at_s'])}</td></tr>" for f in pt["floes"])
        head = "".join(f"<th>{m}</th>" for m in MODE_NAMES)
        all_under, order = pt["all_under"], pt["order"]
        imgs = "".join(f'<img src="{n}" style="max-width:100%">' for n in names.values() if (out / n).exists())
        failed = f", {pt['failed']} failed" if pt["failed"] else ""
        sections.append(
            f"<h2>{html.escape(label)}</h2><p>{pt['finished']} of {pt['members']} members finished{failed}. "
            f"All floes go under: {_fmt_prop(all_under)}. The most common order "
            f"({' '.join(map(str, order['most_common'])) or 'none'}): {_fmt_prop(order['same_as_most_common'])}.</p>"
            f"<table><tr><th>floe</th><th>most likely</th>{head}<th>submerged at (s)</th></tr>{rows}</table>{imgs}")
    failed = [r for r in records if r["status"] != "done"]
    if failed:
        items = "".join(f"<li>{html.escape(r['run_dir'])}: {r['status']}: {html.escape(r['message'])}</li>"
                        for r in failed)
        sections.append(f"<h2>Members that did not finish</h2><ul>{items}</ul>")
    pert = summary["perturbation"]
    text = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>mpsfloe ensemble: {html.escape(summary['case'])}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}</style></head><body>
<h1>Ensemble of {html.escape(summary['case'])}</h1>
<p>{summary['members_per_point']} members per point, differing in their seed: start velocity noise
{pert['velocity_noise_m_s']:g} m/s rms, lattice jitter {pert['jitter_d']:g} d.
Probabilities with their 95 % Wilson intervals. Data: <a href="members.csv">members.csv</a>,
<a href="ensemble.json">ensemble.json</a>. {'' if summary['complete'] else '<b>Incomplete:</b> rerun the command to finish it.'}</p>
{''.join(sections)}
</body></html>
"""
    path = out / "ensemble.html"
    atomic_write_text(path, text)
    return path


def _fmt_prop(p: dict) -> str:
    return "–" if not p["of"] else f"{p['p']:.2f} ({p['low']:.2f}-{p['high']:.2f}, {p['count']} of {p['of']})"


def _fmt_spread(s: dict) -> str:
    return "–" if not s["n"] else f"{s['mean']:.2f} ± {s['std']:.2f} (n = {s['n']})"


def dumps(data) -> str:
    """JSON with NaN written as null."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    return json.dumps(clean(data), indent=1) + "\n"
