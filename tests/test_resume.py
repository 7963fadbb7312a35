"""Runs that never lose work: checkpoints, bit-identical resume, signals, kill -9,
the watchdog, and outputs that are never half-written."""
import errno
import os
import shutil
import signal
import subprocess
import sys
import time

import meshio
import numpy as np
import pytest

from mpsfloe.checkpoint import newest_checkpoint, read_checkpoint
from mpsfloe.config import load_case
from mpsfloe.errors import RunError
from mpsfloe.output.series import read_csv
from mpsfloe.simulation import Simulation, prepare_run_dir
from mpsfloe.state import BODY, FLUID

pytestmark = pytest.mark.slow    # whole-case simulations: `make test-fast` leaves them out

FLOE = ('bodies=[{name="floe", length_m=0.1, thickness_m=0.04, center_m=[0.6, 0.1836],'
        ' specific_gravity=0.91}]')
# a coarse channel with inflow, weir, sink, gauges and a floe, 2 s
RUN = ["open_channel", "--quiet", "--set", "time.end_time_s=2.0", "--set", FLOE,
       "--set", "checkpoint.interval_s=0.25", "--set", "output.interval_s=0.25"]
COMPARED = ("bodies.csv", "gauges.csv", "inflow.csv", "loads.csv", "contacts.csv", "particles.pvd")


def mpsfloe(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "mpsfloe", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def last_time(csv_path) -> float:
    try:
        lines = csv_path.read_text().splitlines()
        return float(lines[-1].split(",")[0]) if len(lines) > 1 else 0.0
    except (OSError, ValueError, IndexError):
        return 0.0


def wait_until(predicate, proc, timeout_s=300):
    t0 = time.time()
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout_s
        time.sleep(0.05)


def assert_same_outputs(a, b):
    for name in COMPARED:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    vtus = sorted(p.name for p in a.glob("particles_*.vtu"))
    assert vtus == sorted(p.name for p in b.glob("particles_*.vtu"))
    for name in vtus:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight")
    p = mpsfloe("run", *RUN, "--out", str(out))
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    return out


def test_sigterm_checkpoint_and_resume_are_bit_identical(straight, tmp_path):
    out = tmp_path / "run"
    p = mpsfloe("run", *RUN, "--out", str(out))
    wait_until(lambda: last_time(out / "bodies.csv") >= 1.0, p)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err
    assert "resume with" in err and "Traceback" not in err
    assert not (out / "summary.json").exists()          # it did stop before the end
    path, _, record = newest_checkpoint(out)
    assert 1.0 <= record["time_s"] < 2.0
    r = mpsfloe("run", "--resume", str(out), "--quiet")
    _, err = r.communicate(timeout=600)
    assert r.returncode == 0, err
    assert_same_outputs(straight, out)


def test_kill_9_then_resume_finishes_identically(straight, tmp_path):
    out = tmp_path / "run"
    p = mpsfloe("run", *RUN, "--out", str(out))
    ckpts = out / "checkpoints"
    # wait for a checkpoint after t = 0 (steps > 0), then kill without warning
    wait_until(lambda: any(c.name != "step_0000000000.npz" for c in ckpts.glob("step_*.npz")), p)
    time.sleep(0.5)
    p.kill()
    p.wait(timeout=60)
    assert not (out / "summary.json").exists()          # killed in the middle of the run
    r = mpsfloe("run", "--resume", str(out), "--quiet")
    _, err = r.communicate(timeout=600)
    assert r.returncode == 0, err
    assert_same_outputs(straight, out)


def test_sigint_exits_130_with_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    p = mpsfloe("run", "hydrostatic", "--quiet", "--out", str(out), "--set", "particles.spacing_m=0.02")
    wait_until(lambda: len(list(out.glob("particles_*.vtu"))) >= 2, p)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    _, _, record = newest_checkpoint(out)
    assert record["time_s"] > 0
    # a second run into the same directory is refused without --overwrite or --resume
    q = mpsfloe("run", "hydrostatic", "--quiet", "--out", str(out))
    _, err = q.communicate(timeout=60)
    assert q.returncode == 2 and "--overwrite" in err


def test_damaged_newest_checkpoint_falls_back_to_the_previous(tmp_path):
    case, _ = load_case("hydrostatic", ["particles.spacing_m=0.02", "time.end_time_s=0.3",
                                        "checkpoint.interval_s=0.1", "checkpoint.keep=3"])
    out = prepare_run_dir(tmp_path / "run", overwrite=False)
    Simulation(case, out).run()
    newest = sorted((out / "checkpoints").glob("step_*.npz"))[-1]
    newest.write_bytes(newest.read_bytes()[:100])          # truncated, as by a crash
    path, _, record = newest_checkpoint(out)
    assert path != newest and record["time_s"] == pytest.approx(0.2)


# ------------------------------------------------------------------ the watchdog

def run_with_fault(tmp_path, case_name, fault, overrides=(), at_step=12):
    """Run a case that `fault(sim)` breaks on purpose at a given step; returns the RunError."""
    case, _ = load_case(case_name, ["particles.spacing_m=0.02", "time.end_time_s=0.5",
                                    "checkpoint.interval_s=0.05", *overrides])
    out = prepare_run_dir(tmp_path / "run", overwrite=False)
    sim = Simulation(case, out)
    move = sim.move_boundaries

    def faulty(dt):
        move(dt)
        if sim.steps == at_step:
            fault(sim)

    sim.move_boundaries = faulty
    with pytest.raises(RunError) as info:
        sim.run()
    message = str(info.value)
    assert "step" in message and "t = " in message and "resume with" in message
    assert len(message.splitlines()) == 1
    _, arrays, record = newest_checkpoint(out)       # the last good checkpoint loads
    assert np.isfinite(arrays["particles.pos_m"]).all() and record["steps"] <= at_step
    failure = list(out.glob("failure_step_*.vtu"))
    assert len(failure) == 1 and meshio.read(failure[0]).points.shape[0] > 0
    return message


def first_fluid(sim):
    return int(np.flatnonzero(sim.particles.kind == FLUID)[0])


def test_watchdog_non_finite_values(tmp_path):
    def fault(sim):
        sim.particles.vel_m_s[first_fluid(sim)] = np.nan
    msg = run_with_fault(tmp_path, "hydrostatic", fault)
    assert "non-finite" in msg and "time.courant" in msg


def test_watchdog_particle_crossing_a_wall(tmp_path):
    def fault(sim):
        sim.particles.pos_m[first_fluid(sim)] = (0.25, -0.05)    # inside the tank's bed
    msg = run_with_fault(tmp_path, "hydrostatic", fault)
    assert "crossed a wall" in msg and "ids" in msg


def test_watchdog_particle_leaving_the_domain(tmp_path):
    def fault(sim):
        sim.particles.pos_m[first_fluid(sim)] = (0.25, 0.9)      # above the domain
    msg = run_with_fault(tmp_path, "hydrostatic", fault)
    assert "left the domain" in msg


def test_watchdog_body_overlapping_a_wall(tmp_path):
    def fault(sim):
        s = sim.particles
        body = s.kind == BODY
        s.pos_m[body, 1] -= 0.32
        sim.bodies.centroid_m[:, 1] -= 0.32                       # the floe into the bed
    msg = run_with_fault(tmp_path, "floe_at_rest", fault)
    assert "body 'floe' overlaps a wall" in msg


def test_watchdog_speed_limit(tmp_path):
    def fault(sim):
        sim.particles.vel_m_s[first_fluid(sim)] = (0.0, 40.0)
    msg = run_with_fault(tmp_path, "hydrostatic", fault)
    assert "exceeds watchdog.speed_factor" in msg


def test_watchdog_unconverged_solve_and_huge_step_via_cli(tmp_path):
    # d = 2.5 cm divides the dam break's column (0.25 x 0.5 m), so the run has no lattice
    # warning and its stderr is the failure's one line
    for k, (overrides, words) in enumerate([
            (["--set", "solver.max_iterations=1"], "did not converge"),
            (["--set", "time.fixed_dt_s=0.05"], "try a smaller time.courant")]):
        out = tmp_path / f"run{k}"
        p = mpsfloe("run", "dam_break", "--quiet", "--out", str(out), "--end-time", "1.0",
                    "--set", "particles.spacing_m=0.025", *overrides)
        _, err = p.communicate(timeout=300)
        assert p.returncode == 3, err
        assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
        newest_checkpoint(out)


# ------------------------------------------------------------------ full disk

def test_full_disk_stops_cleanly_without_partial_files(tmp_path, monkeypatch):
    import mpsfloe.output.vtk as vtk
    real_write = vtk.meshio.write
    calls = {"n": 0}

    def write_then_fail(path, mesh, **kw):
        calls["n"] += 1
        if calls["n"] >= 4:      # the disk fills while the 4th snapshot is written
            with open(path, "wb") as fh:
                fh.write(b"<VTKFile half")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_write(path, mesh, **kw)

    monkeypatch.setattr(vtk.meshio, "write", write_then_fail)
    case, _ = load_case("floe_at_rest", ["particles.spacing_m=0.02", "time.end_time_s=1.0"])
    out = prepare_run_dir(tmp_path / "run", overwrite=False)
    with pytest.raises(RunError, match="No space left on device") as info:
        Simulation(case, out).run()
    assert "half-written" in str(info.value) and "resume with" in str(info.value)
    files = sorted(p.name for p in out.iterdir())
    assert not [f for f in files if f.startswith(".")], files          # no temporaries left
    assert "particles_00003.vtu" not in files
    for vtu in out.glob("particles_*.vtu"):
        meshio.read(vtu)                                                 # every final file is whole
    lines = (out / "bodies.csv").read_text().splitlines()
    assert all(len(line.split(",")) == 12 for line in lines)


def test_unwritable_output_path_exits_3(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "particles_00001.vtu").mkdir()      # the second snapshot cannot take its name
    p = mpsfloe("run", "hydrostatic", "--quiet", "--out", str(out), "--end-time", "0.3",
                "--set", "particles.spacing_m=0.02")
    _, err = p.communicate(timeout=120)
    assert p.returncode == 3, err
    assert "cannot write the outputs" in err and "Traceback" not in err


def _tiny_run(out, *extra):
    from mpsfloe.cli import main
    return main(["run", "dam_break", "--out", str(out), "--quiet", "--no-report",
                 "--set", "particles.spacing_m=0.025", "--end-time", "0.01", *extra])


def test_a_run_ends_with_a_checkpoint_that_a_longer_resume_goes_on_from(tmp_path, capsys):
    from mpsfloe.cli import main
    out = tmp_path / "run"
    assert _tiny_run(out) == 0
    path, arrays, record = newest_checkpoint(out)
    assert record["time_s"] == pytest.approx(0.01, abs=1e-12)
    assert main(["run", "--resume", str(out), "--quiet", "--no-report", "--end-time", "0.02"]) == 0
    assert "resuming at t = 0.0100 s" in capsys.readouterr().out


def test_resume_refuses_a_set_that_changes_the_geometry(tmp_path, capsys):
    from mpsfloe.cli import main
    out = tmp_path / "run"
    assert _tiny_run(out) == 0
    capsys.readouterr()
    rc = main(["run", "--resume", str(out), "--quiet", "--set", "particles.spacing_m=0.02",
               "--end-time", "0.02"])
    err = capsys.readouterr().err
    assert rc == 2 and "particles.spacing_m" in err and "geometry" in err
    assert main(["run", "--resume", str(out), "--quiet", "--no-report", "--end-time", "0.02",
                 "--set", "time.courant=0.1"]) == 0          # a model key may change


def test_continue_resumes_a_run_of_the_same_case_and_never_replaces_another(tmp_path, capsys):
    """What `make run` does: the second call resumes the first run (here, one stopped
    short of its end) instead of deleting it; a directory holding another case's run is
    refused, not emptied."""
    from mpsfloe.cli import main
    out = tmp_path / "run"
    assert _tiny_run(out, "--continue") == 0
    assert "resuming" not in capsys.readouterr().out
    assert main(["run", "dam_break", "--out", str(out), "--quiet", "--no-report", "--continue",
                 "--set", "particles.spacing_m=0.025", "--end-time", "0.02"]) == 0
    assert "holds a run of dam_break: resuming it" in capsys.readouterr().out
    assert newest_checkpoint(out)[2]["time_s"] == pytest.approx(0.02, abs=1e-12)
    for other in (["hydrostatic"], ["dam_break", "--set", "mps.ds_distance_d=0.7"]):
        assert main(["run", *other, "--out", str(out), "--quiet", "--continue",
                     "--set", "particles.spacing_m=0.025", "--end-time", "0.03"]) == 2
        assert "with other settings" in capsys.readouterr().err
    assert (out / "case.json").exists()


def test_summary_after_resumes_counts_every_invocation(tmp_path):
    """A run in three invocations (end time 0.01, resumed to 0.02, then to 0.03) reports the
    steps, samples, phase times and build counts of all three, as a straight run does."""
    import json
    from mpsfloe.cli import main
    straight, pieces = tmp_path / "straight", tmp_path / "pieces"
    assert _tiny_run(straight, "--end-time", "0.03") == 0
    assert _tiny_run(pieces) == 0

    def totals(summary):
        """Wall time and each phase's seconds over every invocation so far."""
        steps = summary["steps"]
        return summary["wall_time_s"], {k: v * steps / 1e3 for k, v in summary["ms_per_step_by_phase"].items()}

    parts = [totals(json.loads((pieces / "summary.json").read_text()))]
    for end in ("0.02", "0.03"):
        assert main(["run", "--resume", str(pieces), "--quiet", "--no-report", "--end-time", end]) == 0
        parts.append(totals(json.loads((pieces / "summary.json").read_text())))
    a, b = (json.loads((d / "summary.json").read_text()) for d in (straight, pieces))
    for key in ("steps", "simulated_time_s", "body_samples", "gauge_samples"):
        assert b[key] == a[key], key
    # every run writes its end state: the end at 0.01 s, off the 0.02 s schedule, is one more
    assert b["snapshots"] == a["snapshots"] + 1
    # an invocation adds its time to the ones before it: the wall time and every phase's time
    # grow from one to the next (an invocation that started its clocks afresh would report
    # its own time alone, about the previous total's half or third)
    for (wall0, phases0), (wall1, phases1) in zip(parts, parts[1:]):
        assert wall1 > wall0
        assert sum(phases1.values()) > sum(phases0.values())
        for k in phases0:
            assert phases1[k] >= phases0[k], k
    for s in (a, b):
        phases = sum(s["ms_per_step_by_phase"].values())
        assert 0.0 < phases <= s["ms_per_step"] * 1.001
    assert b["neighbor_list_builds"] >= a["neighbor_list_builds"]   # not the last invocation's alone
    assert b["preconditioner_builds"] >= a["preconditioner_builds"]


def test_eta_uses_the_pace_of_this_invocation():
    from mpsfloe.progress import eta_s
    # resumed at 4 s; 10 s of wall time for 1 s of simulated time; 5 s left: 50 s
    assert eta_s(10.0, 4.0, 5.0, 10.0) == pytest.approx(50.0)
    assert eta_s(0.0, 4.0, 4.0, 10.0) == 0.0


TINY_PLATE = os.path.join(os.path.dirname(__file__), "cases", "tiny_plate.toml")


def _threads_run(out, threads, *extra):
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    args = extra or ("run", TINY_PLATE, "--out", str(out), "--quiet", "--no-report", "--set",
                     "time.end_time_s=0.2", "--set", "checkpoint.interval_s=0.1", "--set", "output.interval_s=0.05")
    proc = mpsfloe(*args, "--threads", str(threads), env=env)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err


def _same_files(a, b):
    names = sorted(p.name for p in a.iterdir() if p.suffix in (".vtu", ".csv", ".pvd"))
    assert "bodies.csv" in names and len(names) >= 6
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_results_do_not_depend_on_the_thread_count_even_across_a_resume(tmp_path):
    """The same run with 2 threads and with 1 is identical byte for byte; so is the
    1-thread run resumed from its checkpoint after t = 0.1 s with 2 threads (the sums of the solver are taken
    over fixed blocks, kernels/sparse.py)."""
    two, one = tmp_path / "two", tmp_path / "one"
    _threads_run(two, 2)
    _threads_run(one, 1)
    _same_files(two, one)
    newest = sorted((one / "checkpoints").glob("step_*.npz"))[-1]
    newest.unlink()                                  # the end checkpoint: resume from t = 0.1 s
    assert 0.1 <= newest_checkpoint(one)[2]["time_s"] < 0.2     # the first checkpoint point after 0.1 s
    _threads_run(one, 2, "run", "--resume", str(one), "--quiet", "--no-report")
    _same_files(two, one)


def test_a_format_3_checkpoint_resumes_to_the_result_of_a_straight_run(tmp_path):
    """tests/data/checkpoint_v3: tiny_plate (output.vtu off, 0.2 s) stopped at t = 0.08 s
    by mpsfloe 066eb47, whose checkpoints were of format 3 (before the parts).

    Loaded by this mpsfloe, every particle and body array and the clock are the file's,
    bit for bit. Resumed, the run ends with the rows and times of this mpsfloe's straight
    run, every body column within 1e-3 of its largest value: the first 0.08 s were
    computed by 066eb47's solver (double-precision matrix, another AMG), whose rounding
    differs from this one's by the solver's tolerance, which moves the columns by up to
    2.5e-5 of their scale over the run (the torque, measured); a state restored wrongly
    (a lost velocity or body state) moves them by far more."""
    import json
    import shutil
    from pathlib import Path
    from mpsfloe.checkpoint import upgrade_record
    from mpsfloe.config import load_case_data
    from mpsfloe.simulation import Simulation
    fixture = Path(__file__).parent / "data" / "checkpoint_v3"
    resumed = tmp_path / "resumed"
    shutil.copytree(fixture, resumed)
    _, arrays, record = newest_checkpoint(resumed)
    assert record["version"] == 3
    loaded = tmp_path / "loaded"
    shutil.copytree(fixture, loaded)
    sim = Simulation(load_case_data(json.loads((loaded / "case.json").read_text()), "case.json", []), loaded)
    sim.resume()
    assert sim.time_s == upgrade_record(record)["time_s"]
    for name, value in arrays.items():
        part, field = name.split(".", 1)
        if part in ("particles", "bodies"):
            got = getattr(sim.particles if part == "particles" else sim.bodies, field)
            assert np.array_equal(got, value), name
    straight = tmp_path / "straight"
    case = Path(__file__).parent / "cases" / "tiny_plate.toml"
    for args in (["run", str(case), "--out", str(straight), "--set", "time.end_time_s=0.2",
                  "--set", "output.vtu=false", "--set", "checkpoint.interval_s=0.05",
                  "--set", "checkpoint.keep=10", "--set", 'mps.scheme="standard"'],   # the fixture's scheme
                 ["run", "--resume", str(resumed)]):
        p = mpsfloe(*args, "--quiet", "--no-report")
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    a, b = read_csv(resumed / "bodies.csv"), read_csv(straight / "bodies.csv")
    assert list(a) == list(b)
    for key in ("time_s", "body", "name"):
        assert (a[key] == b[key]).all(), key
    for key in set(a) - {"time_s", "body", "name"}:
        assert np.abs(a[key] - b[key]).max() <= 1e-3 * np.abs(b[key]).max(), key
    assert newest_checkpoint(resumed)[2]["version"] == 4


# two floes in the tank at rest (d = 2 cm): "thrown" is launched at 3 m/s up and out over the
# wall (it leaves through the domain's top, 0.5 m, at about 0.08 s), "stays" floats
THROWN = ('bodies=[{name="thrown", length_m=0.1, thickness_m=0.04, center_m=[0.45, 0.29],'
          ' specific_gravity=0.91, velocity_m_s=[1.0, 3.0]},'
          ' {name="stays", length_m=0.1, thickness_m=0.04, center_m=[0.15, 0.2836], specific_gravity=0.91}]')
THROW = ["floe_at_rest", "--quiet", "--no-report", "--set", "particles.spacing_m=0.02", "--set", THROWN,
         "--set", 'domain.on_exit="remove"', "--set", "output.interval_s=0.05",
         "--set", "checkpoint.interval_s=0.05", "--set", "checkpoint.keep=10", "--end-time", "0.3"]


def test_a_body_thrown_out_of_the_tank_ends_its_record_not_the_run(tmp_path):
    """Under on_exit = "remove" a floe whose centroid leaves the domain is taken out (its
    particles removed); the run goes on to its end, the other floe's record runs to the end,
    the thrown one's stops where it left; summary.json and modes.csv say when and where;
    under on_exit = "error" it stays an error. A resume from a checkpoint after the removal
    ends byte for byte as the straight run."""
    from mpsfloe.analysis import analyse
    from mpsfloe.cli import main
    out = tmp_path / "straight"
    assert main(["run", *THROW, "--out", str(out)]) == 0
    summary = __import__("json").loads((out / "summary.json").read_text())
    (left,) = summary["bodies_left"]
    assert left["name"] == "thrown" and 0.05 < left["time_s"] < 0.15 and left["y_m"] > 0.5
    assert summary["simulated_time_s"] == pytest.approx(0.3)
    b = read_csv(out / "bodies.csv")
    assert b["time_s"][b["body"] == 2].max() == pytest.approx(0.3)
    assert b["time_s"][b["body"] == 1].max() <= left["time_s"]
    assert summary["particles"]["by_kind"]["body"] == 5 * 2          # the floe that stayed: 5 x 2 particles
    results, _ = analyse(out)
    assert results[0].mode == "left the domain" and results[0].left_at_s == pytest.approx(left["time_s"])
    assert results[1].mode == "not submerged" and np.isnan(results[1].left_at_s)
    # resume from a periodic checkpoint after the floe left (the newer ones removed)
    part = tmp_path / "part"
    shutil.copytree(out, part)
    (part / "summary.json").unlink()
    ckpts = sorted((part / "checkpoints").glob("step_*.npz"))
    times = [read_checkpoint(c)[1]["time_s"] for c in ckpts]
    after = [c for c, t in zip(ckpts, times) if left["time_s"] < t < 0.25]
    assert after, times
    for c in ckpts[ckpts.index(after[0]) + 1:]:
        c.unlink()
    assert main(["run", "--resume", str(part), "--quiet", "--no-report"]) == 0
    for name in ("bodies.csv", "particles.pvd", "particles_00006.vtu"):
        assert (out / name).read_bytes() == (part / name).read_bytes(), name
    assert (__import__("json").loads((part / "summary.json").read_text())["bodies_left"]
            == summary["bodies_left"])
    # under "error" the same throw stops the run, naming the body
    err = tmp_path / "err"
    assert main(["run", *[a if a != 'domain.on_exit="remove"' else 'domain.on_exit="error"' for a in THROW],
                 "--out", str(err)]) == 3
