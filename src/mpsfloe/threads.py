"""How many threads a run takes: its share of the cores that other processes leave free.

Two numba-parallel runs that each take every core run several times slower each (a
parallel loop waits at its end for the thread the other run has taken off a core;
README). So a run measures, at its start and every CHECK_S seconds of wall time at a
checkpoint point, how many of its cores (its CPU affinity) other processes keep busy,
and runs on the rest (at least one thread), saying so in one line when that changes.
`--threads N` (or MPSFLOE_THREADS) fixes the count instead, as the ensemble does for its
members; NUMBA_NUM_THREADS, if set, bounds it (numba's pool). The thread count changes the
speed, never the result (kernels/sparse.py).
"""
from __future__ import annotations

import os
import time

CHECK_S = 5.0   # seconds of wall time between two looks at the machine's load


class ThreadsError(ValueError):
    """A thread count that is not a positive integer."""


def cores_available() -> int:
    """The cores this process may run on (its CPU affinity)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _positive(var: str) -> int | None:
    text = os.environ.get(var)
    if not text:
        return None
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ThreadsError(f"{var}={text!r}: give a positive integer")
    return n


def requested_threads(option: int | None) -> tuple[int | None, str]:
    """The fixed thread count asked for, and by what (None: choose by the load):
    --threads, then MPSFLOE_THREADS."""
    if option is not None:
        if option < 1:
            raise ThreadsError(f"--threads {option}: give at least 1")
        return option, "--threads"
    n = _positive("MPSFLOE_THREADS")
    return (n, "MPSFLOE_THREADS") if n is not None else (None, "")


def thread_limit() -> int:
    """The most threads a run may take: its cores, bounded by NUMBA_NUM_THREADS if set."""
    bound = _positive("NUMBA_NUM_THREADS")
    return min(cores_available(), bound) if bound is not None else cores_available()


def cpu_share(cores: int, others_busy: float) -> int:
    """Threads for a run on `cores` cores of which other processes keep `others_busy`
    busy (in cores): the free cores, rounded to the nearest, at least 1."""
    return max(1, min(cores, int(cores - others_busy + 0.5)))


def _sample(cpus: list[int]) -> tuple[float, float, float]:
    """(wall time, busy CPU seconds of the given cpus, this process's CPU seconds)."""
    import psutil
    per_cpu = psutil.cpu_times(percpu=True)
    busy = 0.0
    for i in cpus:
        t = per_cpu[i] if i < len(per_cpu) else per_cpu[-1]
        busy += sum(t) - t.idle - getattr(t, "iowait", 0.0)
    own = psutil.Process().cpu_times()
    return time.perf_counter(), busy, own.user + own.system


def set_numba_threads(threads: int) -> int:
    """Run numba's parallel loops on `threads` (at most its pool); the count set."""
    import numba
    threads = min(threads, numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(threads)
    return threads


class ThreadShare:
    """The run's thread count: fixed, or its share of the cores, looked at again every
    CHECK_S seconds (maybe_adjust)."""

    def __init__(self, fixed: int | None = None, cores: int | None = None, sample=None, set_threads=None):
        self.cores = cores or thread_limit()
        self._set_threads = set_threads or set_numba_threads
        self._clock = time.perf_counter    # the samples' first entry is this clock
        self.fixed = fixed
        self.threads = fixed or self.cores
        try:
            self.cpus = sorted(os.sched_getaffinity(0))
        except AttributeError:
            self.cpus = list(range(self.cores))
        self._sample = sample or (lambda: _sample(self.cpus))
        self._last = None
        self.changes = 0

    def others_busy(self, before, after) -> float:
        """Cores kept busy by other processes between two samples."""
        wall = after[0] - before[0]
        if wall <= 0:
            return 0.0
        return max(0.0, ((after[1] - before[1]) - (after[2] - before[2])) / wall)

    def start(self, settle_s: float = 0.5) -> str | None:
        """Look at the load for settle_s and take the run's share; a line to print when
        that is less than every core."""
        if self.fixed is not None:
            return self._apply(self.fixed, None)
        first = self._sample()
        time.sleep(settle_s)
        self._last = self._sample()
        others = self.others_busy(first, self._last)
        return self._apply(cpu_share(self.cores, others), others)

    def maybe_adjust(self) -> str | None:
        """At a checkpoint point: CHECK_S after the last look, look again; a line to
        print when the thread count changes."""
        if self.fixed is not None or self._last is None or self._clock() - self._last[0] < CHECK_S:
            return None
        now = self._sample()
        others = self.others_busy(self._last, now)
        self._last = now
        share = cpu_share(self.cores, others)
        return self._apply(share, others) if share != self.threads else None

    def _apply(self, threads: int, others: float | None) -> str | None:
        threads = self._set_threads(threads)
        changed = threads != self.threads
        self.threads = threads
        if others is None:
            return None
        if changed:
            self.changes += 1
        if changed or threads < self.cores:
            busy = f"other processes keep {others:.1f} of the {self.cores} cores busy"
            return (f"threads: {busy}: running on {threads} (fix it with --threads N)" if threads < self.cores
                    else f"threads: the cores are free again: running on {threads}")
        return None
