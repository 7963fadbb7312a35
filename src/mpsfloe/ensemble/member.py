"""One member of an ensemble, as a Dask task: run it (or resume it, or skip it when it
is finished) as an `mpsfloe run` process, and return its small record.

The process gets NUMBA_NUM_THREADS before numba loads, runs in its own process group (a
Ctrl-C at the terminal reaches the ensemble, which stops the members one signal each)
and, on Linux, gets SIGTERM when the worker that started it dies (it then writes a
checkpoint and stops). A lock on OUT/locks/<member>.lock, held by the process, makes a
rescheduled copy of the task wait for the old process to finish its checkpoint.
"""
from __future__ import annotations

import ctypes
import fcntl
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from mpsfloe.ensemble.plan import Member
from mpsfloe.threads import cores_available

# exit status of `mpsfloe run` -> the member's status
STATUS = {0: "done", 2: "failed", 3: "failed", 130: "interrupted", 143: "interrupted"}
ANGLE_SAMPLES = 300   # the angle series in a record, decimated to at most this many samples
POLL_S = 2.0          # how often a task looks at its member process and the stop event


def _die_with_parent() -> None:
    """In the child: SIGTERM when the worker thread that started it dies (Linux prctl)."""
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def finished(member: Member) -> bool:
    """The member's run reached its end time (its summary says so)."""
    try:
        summary = json.loads((Path(member.run_dir) / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return summary.get("simulated_time_s", 0.0) >= member.end_time_s - 1e-9


def resumable(run_dir: Path) -> bool:
    return (run_dir / "case.json").exists() and any((run_dir / "checkpoints").glob("step_*.npz"))


def command(case_arg: str, member: Member, threads: int | None = None) -> list[str]:
    """The `mpsfloe run` command line of a member: resume its run if it has a checkpoint,
    else start afresh (replacing what a run that never checkpointed left); a fixed
    thread count (the member does not change it by the load)."""
    run_dir = Path(member.run_dir)
    cmd = [sys.executable, "-m", "mpsfloe", "run", case_arg, "--out", str(run_dir), "--quiet", "--no-report",
           "--continue" if resumable(run_dir) else "--overwrite"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    for s in member.overrides:
        cmd += ["--set", s]
    return cmd


def last_error(log: Path) -> str:
    """The run's own message from the end of its log ('mpsfloe: run failed: ...')."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    for ln in reversed(lines):
        if ln.startswith("mpsfloe:"):
            return ln
    return lines[-1] if lines else ""


def record(member: Member, status: str, exit_code: int | None, message: str, skipped: bool) -> dict:
    """The member's small record: its floes' modes and decimated angle series, its wall
    time and status (no particle data)."""
    from mpsfloe.analysis import analyse, read_bodies
    run_dir = Path(member.run_dir)
    rec = {"point": member.point, "member": member.index, "seed": member.seed, "values": member.values,
           "run_dir": str(run_dir), "status": status, "exit_code": exit_code, "message": message,
           "skipped": skipped, "wall_time_s": math.nan, "simulated_time_s": math.nan,
           "floes": [], "angles": {}}
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
        rec["wall_time_s"], rec["simulated_time_s"] = summary["wall_time_s"], summary["simulated_time_s"]
    except (OSError, ValueError, KeyError):
        pass
    if status == "done":
        results, _ = analyse(run_dir)
        rec["floes"] = [asdict(r) for r in results]
        if (run_dir / "bodies.csv").exists():
            for k, s in read_bodies(run_dir / "bodies.csv").items():
                step = max(1, math.ceil(len(s["time_s"]) / ANGLE_SAMPLES))
                rec["angles"][str(k)] = [np.round(s["time_s"][::step], 4).tolist(),
                                         np.round(s["angle_deg"][::step] - s["angle_deg"][0], 2).tolist()]
    return rec


def _lock(path: Path, stop) -> int | None:
    """Open and lock path (waiting for an older process of this member to let go); None
    if the ensemble is stopped meanwhile."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except BlockingIOError:
            if stop():
                os.close(fd)
                return None
            time.sleep(POLL_S)


def run_member(case_arg: str, member: Member, out: str, threads: int | None, names: dict) -> dict:
    """The Dask task: run one member to its end time and return its record.

    names: the Dask Event that stops the ensemble and the Queue that hears of starts."""
    from distributed import Event, Queue, get_worker
    stop_event, starts = Event(names["stop"]), Queue(names["starts"])
    if finished(member):
        return record(member, "done", 0, "", skipped=True)
    stop = stop_event.is_set
    fd = _lock(Path(out) / "locks" / f"{member.file_stem}.lock", stop)
    if fd is None:
        return record(member, "interrupted", None, "stopped before it started", skipped=False)
    try:
        if finished(member):   # finished by the process this copy waited for
            return record(member, "done", 0, "", skipped=True)
        if stop():
            return record(member, "interrupted", None, "stopped before it started", skipped=False)
        if threads is None:   # a --scheduler worker: its machine's cores over its task slots
            threads = max(1, cores_available() // max(1, get_worker().state.nthreads))
        env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
        log = Path(out) / "logs" / f"{member.file_stem}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a") as fh:
            cmd = command(case_arg, member, threads)
            fh.write(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} {' '.join(cmd)}\n")
            fh.flush()
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env,
                                    process_group=0, pass_fds=(fd,),
                                    preexec_fn=_die_with_parent if sys.platform == "linux" else None)
            starts.put({"member": member.label, "time": time.time()})
            signalled = False
            while proc.poll() is None:
                if not signalled and stop():
                    proc.send_signal(signal.SIGINT)   # one signal: it stops at its next checkpoint
                    signalled = True
                time.sleep(POLL_S)
        code = proc.returncode
        status = STATUS.get(code, "failed")
        if status == "done" and not finished(member):
            status = "failed"
        message = "" if status == "done" else (last_error(log) or f"exit status {code}")
        return record(member, status, code, message, skipped=False)
    finally:
        os.close(fd)
