"""The members of an ensemble or a sweep.

An ensemble is N runs of one case that differ only in particles.seed, which draws a
small random start perturbation (particles.start_velocity_noise_m_s by default, see
docs/ensembles.md for why not a jittered lattice). A sweep is an ensemble at every point
of the grid of the varied keys. Member j of grid point i runs in
OUT/point_ii/member_jjj (OUT/member_jjj for a plain ensemble) with seed j + 1.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mpsfloe.config import CaseError, load_case, parse_override, run_setup


@dataclass(frozen=True)
class Perturbation:
    """How the members differ: the rms speed of the start velocity noise and the lattice
    jitter (in spacings), both drawn from the member's seed."""
    velocity_noise_m_s: float = 1e-3
    jitter_d: float = 0.0

    def overrides(self, seed: int) -> list[str]:
        return [f"particles.seed={seed}",
                f"particles.start_velocity_noise_m_s={self.velocity_noise_m_s!r}",
                f"particles.start_jitter_d={self.jitter_d!r}"]


@dataclass(frozen=True)
class Member:
    """One run of the ensemble: grid point, index within the point, seed, swept values,
    its run directory and every --set it runs with."""
    point: int
    index: int
    seed: int
    values: dict[str, Any]
    run_dir: str
    overrides: list[str]
    end_time_s: float
    setup: dict = field(repr=False, compare=False)   # its case.json less the end time

    @property
    def file_stem(self) -> str:
        """The member's name for its log and lock files (point_ii_member_jjj)."""
        return self.label.replace("/", "_")

    @property
    def label(self) -> str:
        return Path(self.run_dir).name if not self.values else \
            f"{Path(self.run_dir).parent.name}/{Path(self.run_dir).name}"


def split_values(text: str) -> list[str]:
    """'0.1,0.2,[1,2]' -> ['0.1', '0.2', '[1,2]']: commas inside brackets or quotes stay."""
    parts, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
            continue
        cur += ch
    parts.append(cur.strip())
    return parts


def parse_vary(items: list[str]) -> list[tuple[str, list[Any]]]:
    """--vary KEY=V1,V2,... (repeatable) -> [(key, [values])]; values read as TOML.
    KEY may join keys that take the same value with '+' (the inflow speed and the
    water's and floes' start speeds: inflow.velocity_m_s+fluid_regions.0.velocity_m_s.0)."""
    vary = []
    for item in items:
        if "=" not in item:
            raise CaseError(f"--vary '{item}': expected KEY.PATH=V1,V2,...")
        key, raw = item.split("=", 1)
        key = key.strip()
        texts = [t for t in split_values(raw) if t]
        if not key:
            raise CaseError(f"--vary '{item}': empty key")
        if not texts:
            raise CaseError(f"--vary {key}: no values (give KEY=V1,V2,...)")
        if any(key == k for k, _ in vary):
            raise CaseError(f"--vary {key} is given twice")
        vary.append((key, [parse_override(f"{key}={t}")[1] for t in texts]))
    return vary


def grid(vary: list[tuple[str, list[Any]]]) -> list[dict[str, Any]]:
    """Every combination of the varied values, the last key varying fastest."""
    if not vary:
        return [{}]
    keys = [k for k, _ in vary]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(v for _, v in vary))]


def _settings(key: str, value: Any) -> list[str]:
    """KEY=VALUE for --set, one for each of the keys joined by '+' (a JSON literal is a
    TOML literal for numbers, strings, booleans and lists)."""
    return [f"{k.strip()}={json.dumps(value)}" for k in key.split("+")]


def plan(case_arg: str, out: Path, members: int, overrides: list[str],
         vary: list[tuple[str, list[Any]]], perturbation: Perturbation) -> list[Member]:
    """The members, each validated as the case it will run (a bad key or value fails here,
    before anything runs, with the loader's message)."""
    if members < 1:
        raise CaseError(f"--members {members}: give at least 1")
    if members > 1 and perturbation.velocity_noise_m_s == 0.0 and perturbation.jitter_d == 0.0:
        raise CaseError("--noise 0 and --jitter 0: the members would be identical runs; "
                        "give a perturbation")
    planned = []
    points = grid(vary)
    for i, values in enumerate(points):
        point_dir = out / f"point_{i:02d}" if vary else out
        settings = [item for k, v in values.items() for item in _settings(k, v)]
        for j in range(members):
            sets = [*overrides, *settings, *perturbation.overrides(j + 1)]
            try:
                case, _ = load_case(case_arg, sets)
            except CaseError as exc:
                where = f" (at {', '.join(settings)})" if settings else ""
                raise CaseError(f"{exc}{where}") from None
            setup = run_setup(case.model_dump(mode="json"))
            planned.append(Member(i, j, j + 1, values, str(point_dir / f"member_{j:03d}"), sets,
                                  case.time.end_time_s, setup))
    return planned


def lattice_notes(case_arg: str, members: list[Member]) -> list[str]:
    """The geometry's moved-edge warnings (geometry.snapped_edges) of each grid point's
    first member, each once, with the grid point it first comes from: a swept edge
    that falls between lattice faces is built where the next face is, so two grid
    points can build the same solid (at d = 2 cm, a plate's underside asked at 0.43
    and at 0.44 m are both built at 0.44 m)."""
    from mpsfloe.geometry import build_geometry
    notes: dict[str, str] = {}
    for m in members:
        if m.index != 0:
            continue
        case, _ = load_case(case_arg, m.overrides)
        for w in build_geometry(case).snapped:
            notes.setdefault(w, ", ".join(f"{k} = {v}" for k, v in m.values.items()))
    return [f"at {where}: {w}" if where else w for w, where in notes.items()]


def conflicting(member: Member) -> str | None:
    """A reason why member's run directory cannot hold this member (it holds a run with
    other settings), or None."""
    case_json = Path(member.run_dir) / "case.json"
    if not case_json.exists():
        return None
    try:
        data = json.loads(case_json.read_text())
    except (OSError, ValueError):
        return None   # a run that never wrote its case: it starts afresh
    stored = run_setup(data)
    if stored is None:
        return f"{member.run_dir} holds a run this version of mpsfloe cannot read (its case.json)"
    if stored != member.setup:
        diff = sorted(k for k in set(stored) | set(member.setup) if stored.get(k) != member.setup.get(k))
        return f"{member.run_dir} holds a run with other settings (in {', '.join(diff)})"
    return None
