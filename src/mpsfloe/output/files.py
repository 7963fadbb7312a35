"""Run directories, and files that are never half-written (written to a temporary
name, then renamed)."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from mpsfloe.errors import RunError

RUN_MARKERS = ("summary.json", "case.json", "particles.pvd")


def prepare_run_dir(out_dir: Path, overwrite: bool) -> Path:
    """Create the run directory; refuse one that holds another run unless overwrite
    (then it is emptied: a run directory only ever holds one run)."""
    out_dir = Path(out_dir)
    if out_dir.exists() and any((out_dir / m).exists() for m in RUN_MARKERS):
        if not overwrite:
            raise RunError(f"run directory '{out_dir}' holds another run: "
                           "give --overwrite to replace it, or choose another --out")
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir


def atomic_write_text(path: Path, text: str) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():   # the write failed: leave no temporary behind
            tmp.unlink()


def atomic_write_json(path: Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")
