"""mpsfloe from Python: set up a case, run it, read its outputs as pandas DataFrames.

Overrides are keyword arguments whose name is the case key with "__" for each dot
(`particles__spacing_m=0.02` is `--set particles.spacing_m=0.02`), or a dict of dotted keys.
"""
from __future__ import annotations

import json
from pathlib import Path


def _toml(value) -> str:
    """A Python value as a TOML value: numbers, strings, booleans, lists and dicts (inline
    tables), so a whole `bodies` list can be given as Python."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, Path):
        value = str(value)
    return json.dumps(value)   # json's numbers, strings and true/false are TOML's


def _overrides(overrides: dict | None, keys: dict) -> list[str]:
    """--set strings of dotted keys and keyword keys."""
    items = {**(overrides or {}), **{k.replace("__", "."): v for k, v in keys.items()}}
    return [f"{k}={_toml(v)}" for k, v in items.items()]


def load_case(case: str, overrides: dict | None = None, **keys):
    """The validated case (config.schema.Case) of a built-in name or a .toml file, with
    overrides; a bad key or value raises config.CaseError naming it."""
    from mpsfloe.config import load_case as _load
    return _load(case, _overrides(overrides, keys))[0]


def run(case: str, out: str | Path | None = None, end_time_s: float | None = None, overwrite: bool = False,
        report: bool = True, overrides: dict | None = None, **keys) -> Path:
    """Run a case as `mpsfloe run` does (resuming the run in `out` if it holds one of the same
    case and settings, unless overwrite) and return its run directory. Raises RuntimeError
    with the command's message when the run fails."""
    from mpsfloe.process import tune_for_runs
    tune_for_runs()
    from mpsfloe.cli import main
    name = Path(case).stem
    out = Path(out) if out is not None else Path("runs") / name
    argv = ["run", str(case), "--out", str(out), "--quiet", "--overwrite" if overwrite else "--continue"]
    if end_time_s is not None:
        argv += ["--end-time", str(end_time_s)]
    if not report:
        argv.append("--no-report")
    for s in _overrides(overrides, keys):
        argv += ["--set", s]
    status = main(argv)
    if status != 0:
        raise RuntimeError(f"mpsfloe run {case} ended with exit status {status} (its message is above)")
    return out


def _frame(path: Path):
    import pandas as pd
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist (not a run directory, or the run wrote none)")
    return pd.read_csv(path)


def read_bodies(run_dir) -> "pandas.DataFrame":
    """bodies.csv: one row per body per sample (docs/usage.md, "Outputs")."""
    return _frame(Path(run_dir) / "bodies.csv")


def read_gauges(run_dir) -> "pandas.DataFrame":
    """gauges.csv: one row per gauge per sample."""
    return _frame(Path(run_dir) / "gauges.csv")


def read_loads(run_dir) -> "pandas.DataFrame":
    """loads.csv: the water's force and moment on every solid per sample."""
    return _frame(Path(run_dir) / "loads.csv")


def read_contacts(run_dir) -> "pandas.DataFrame":
    """contacts.csv: one row per contact event between a body and another body or a solid
    (contacts.py)."""
    return _frame(Path(run_dir) / "contacts.csv")


def read_modes(run_dir) -> "pandas.DataFrame":
    """modes.csv: each floe's passage at the structure and its mode (written by the report;
    `mpsfloe report RUN_DIR` writes it again)."""
    return _frame(Path(run_dir) / "modes.csv")


def read_summary(run_dir) -> dict:
    """summary.json as a dict."""
    return json.loads((Path(run_dir) / "summary.json").read_text())
