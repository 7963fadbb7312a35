import os

import pytest

from mpsfloe.process import tune_for_runs

tune_for_runs()   # what the mpsfloe command sets before numpy loads (process.py)

# Module fixtures that run a whole case. `make test` spreads the tests over the cores
# (pytest-xdist, --dist loadgroup); the tests that share one of these fixtures are put in
# one group, so that one worker runs them and the case is run once. The slow tests are
# handed out first, the modules with the longest ones first (the coarse seed-case runs
# take about 3 minutes each; the resume tests are many short ones that fill the end), so
# that no worker is left with a long one at the end.
SHARED_RUNS = {"hydro", "dam_break", "impact", "channel_run", "solitary_run", "straight", "tank"}
LONGEST_FIRST = ["test_report", "test_boundaries", "test_validation", "test_bodies", "test_ensemble",
                 "test_resume"]


def _hand_out_order(item) -> tuple[int, int]:
    module = item.module.__name__.rsplit(".", 1)[-1]
    rank = LONGEST_FIRST.index(module) if module in LONGEST_FIRST else len(LONGEST_FIRST)
    return (item.get_closest_marker("slow") is None, rank)


def pytest_configure(config):
    """In an xdist worker: its share of the cores, cores // workers threads, for the runs
    in this process (numba) and for the mpsfloe commands it starts (MPSFLOE_THREADS; a
    test's own --threads still fixes its count). Two workers of 2 threads each on 2
    cores run several times slower than one at a time."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "0"))
    if workers > 1:
        import numba
        from mpsfloe.threads import cores_available
        share = max(1, cores_available() // workers)
        numba.set_num_threads(min(share, numba.config.NUMBA_NUM_THREADS))
        os.environ["MPSFLOE_THREADS"] = str(share)


def pytest_collection_modifyitems(config, items):
    items.sort(key=_hand_out_order)
    for item in items:
        shared = sorted(SHARED_RUNS.intersection(item.fixturenames))
        if shared:
            item.add_marker(pytest.mark.xdist_group(f"{item.module.__name__}::{shared[0]}"))


@pytest.fixture(scope="module")
def martin_moyce():
    """Martin & Moyce (1952) surge front: rows of (T, Z/L)."""
    from mpsfloe.validation import martin_moyce as load
    return load()
