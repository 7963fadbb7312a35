"""Checkpoints: the complete state of a run, for a bit-identical resume.

A checkpoint is one .npz file in RUN_DIR/checkpoints/, written to a temporary name
and renamed into place, holding every array of the state plus a JSON record of the
scalars (time, step, schedules, counters, output offsets). Checkpoints are taken
right after a rebuild of the particle set (re-sort, fresh neighbour list, fresh
preconditioner), where the step's history is fully in the saved arrays, so a run
resumed from one takes exactly the steps the uninterrupted run took.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

CHECKPOINT_DIR = "checkpoints"


class CheckpointError(RuntimeError):
    """No usable checkpoint (the message says why)."""


def checkpoint_dir(run_dir: Path) -> Path:
    return Path(run_dir) / CHECKPOINT_DIR


def write_checkpoint(run_dir: Path, steps: int, arrays: dict[str, np.ndarray], record: dict,
                     keep: int) -> Path:
    """Write checkpoint `steps` atomically; keep the newest `keep` checkpoints."""
    folder = checkpoint_dir(run_dir)
    folder.mkdir(exist_ok=True)
    path = folder / f"step_{steps:010d}.npz"
    tmp = folder / f".step_{steps:010d}.tmp.npz"
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, record_json=np.frombuffer(json.dumps(record).encode(), dtype=np.uint8),
                     **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    for old in sorted(folder.glob("step_*.npz"))[:-keep]:
        old.unlink()
    return path


def read_checkpoint(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, record) of one checkpoint file; raises CheckpointError if it is damaged."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if k != "record_json"}
            record = json.loads(data["record_json"].tobytes().decode())
    except Exception as exc:  # a truncated or corrupt file: any read error means unusable
        raise CheckpointError(f"checkpoint '{path}' cannot be read ({type(exc).__name__}: {exc})") from None
    return arrays, record


def newest_checkpoint(run_dir: Path) -> tuple[Path, dict[str, np.ndarray], dict]:
    """The newest checkpoint of a run that reads back whole (older ones are the fallback)."""
    folder = checkpoint_dir(run_dir)
    candidates = sorted(folder.glob("step_*.npz"), reverse=True) if folder.is_dir() else []
    problems = []
    for path in candidates:
        try:
            arrays, record = read_checkpoint(path)
            return path, arrays, record
        except CheckpointError as exc:
            problems.append(str(exc))
    if not candidates:
        raise CheckpointError(f"run directory '{run_dir}' holds no checkpoint to resume from")
    raise CheckpointError("; ".join(problems))
