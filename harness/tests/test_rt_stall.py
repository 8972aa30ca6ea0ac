"""Stalls and signals: SIGSTOP/SIGCONT of either process, during the run and during the
handshake, leaves the run going (the interrupted waits are retried on both sides); the stall is
counted (`misses`, `gap_max_us` in SUMMARY); SIGUSR1 during a stall prints a snapshot; a dead
plant is found within the sample timeout. Against the scripted fake plant (fast) and the real
pybullet plant (the flat walk). Unique instance names; the stall lengths (50 ms) are well inside
the timeouts, which are the only time bounds asserted (generous: a loaded 2-core machine)."""
import contextlib
import os
import signal
import sys
import time

import pytest

from dcmwalk_harness.fake_plant import Child, daemon_binary
from given_timing import given_timing_args

PY = sys.executable
STALL_S = 0.05


def instance(name):
    return f"trs-{name}-{os.getpid()}"


def daemon(tmp_path, inst, *extra, name="daemon"):
    # The fake plant has no IMU model: the ground-truth state source.
    argv = [daemon_binary(), "--instance", inst, "--scenario", "stand", "--estimator", "ground_truth", "--no-rt",
            *extra]
    return Child(argv, str(tmp_path), name)


def fake(tmp_path, inst, *extra):
    argv = [PY, "-m", "dcmwalk_harness.fake_plant", "--instance", inst, "--fault", "run", "--good-ticks", "0",
            *extra]
    return Child(argv, str(tmp_path), "fake_plant")


def stall(child, seconds=STALL_S):
    child.signal(signal.SIGSTOP)
    time.sleep(seconds)
    child.signal(signal.SIGCONT)


@pytest.fixture(scope="module", autouse=True)
def built():
    daemon_binary()


@contextlib.contextmanager
def connected(tmp_path, name, *daemon_extra):
    """The daemon and the fake plant on a fresh instance, 0.3 s past "plant connected"; both
    resumed and closed afterwards."""
    inst = instance(name)
    d = daemon(tmp_path, inst, *daemon_extra)
    fp = fake(tmp_path, inst)
    try:
        assert d.wait_stderr("plant connected", 60), d.stderr()
        time.sleep(0.3)
        yield d, fp
    finally:
        for c in (fp, d):
            c.signal(signal.SIGCONT)
            c.close()


def finish(d, fp):
    d.signal(signal.SIGTERM)
    assert d.wait(30) == 0, d.stderr()
    assert fp.wait(30) == 0, f"{fp.stdout()}\n{fp.stderr()}"
    res, summ = fp.json_line("RESULT"), d.json_line("SUMMARY")
    assert res["ok"], res  # every seq answered once, in order, with torques
    assert summ["exit"] == "signal" and summ["first_fault"] is None, summ
    return res, summ


def test_stop_continue_of_either_side_during_the_run(tmp_path):
    with connected(tmp_path, "run", "--sample-timeout-ms", "1000") as (d, fp):
        for _ in range(3):
            stall(d)
            time.sleep(0.2)
            stall(fp)
            time.sleep(0.2)
        res, summ = finish(d, fp)
        # six stalls of >= 50 ms: the longest gap is at least one of them, and each missed
        # at least 40 periods of 1 ms
        assert summ["gap_max_us"] >= 0.8 * STALL_S * 1e6, summ
        assert summ["misses"] >= 6 * 40, summ
        assert res["answers"] == summ["ticks"] + 1


def test_stop_continue_of_either_side_during_the_handshake(tmp_path):
    inst = instance("hs")
    d = daemon(tmp_path, inst, "--sample-timeout-ms", "1000")
    fp = None
    try:
        assert d.wait_stderr("waiting for the plant", 30), d.stderr()
        d.signal(signal.SIGSTOP)  # the daemon frozen in its handshake wait
        fp = fake(tmp_path, inst)
        assert fp.wait_stderr("waiting for the controller", 60), fp.stderr()
        fp.signal(signal.SIGSTOP)  # and the plant frozen in its handshake loop
        time.sleep(0.2)
        d.signal(signal.SIGCONT)
        time.sleep(STALL_S)
        fp.signal(signal.SIGCONT)
        assert fp.wait_stderr("handshake done", 30), fp.stderr()
        assert d.wait_stderr("plant connected", 30), d.stderr()
        time.sleep(0.3)
        finish(d, fp)
    finally:
        for c in (fp, d):
            if c is not None:
                c.signal(signal.SIGCONT)
                c.close()


def test_sigusr1_snapshot_during_a_stall(tmp_path):
    import json

    with connected(tmp_path, "usr1", "--sample-timeout-ms", "1000") as (d, fp):
        fp.signal(signal.SIGSTOP)  # the daemon now waits for a sample
        time.sleep(0.01)
        d.signal(signal.SIGUSR1)
        t0 = time.perf_counter()
        while "SNAPSHOT " not in d.stdout() and time.perf_counter() - t0 < 0.5:
            time.sleep(0.005)
        fp.signal(signal.SIGCONT)
        snaps = [ln for ln in d.stdout().splitlines() if ln.startswith("SNAPSHOT ")]
        assert len(snaps) == 1, d.stdout()
        snap = json.loads(snaps[0][9:])
        time.sleep(0.3)
        res, summ = finish(d, fp)
        assert 0 < snap["ticks"] < summ["ticks"]
        assert "misses" in snap and "gap_max_us" in snap and snap["heap_in_loop"] == 0


def test_dead_plant_found_within_the_default_sample_timeout(tmp_path):
    """kill -9 of the plant: the daemon's default sample timeout (100 ms) ends the run with the
    safe command, `plant_missing` and exit 3; the wall bound asserted is generous."""
    with connected(tmp_path, "dead") as (d, fp):
        fp.proc.kill()
        t0 = time.perf_counter()
        assert d.wait(30) == 3, d.stderr()
        wall = time.perf_counter() - t0
        summ = d.json_line("SUMMARY")
        assert summ["exit"] == "plant_missing" and summ["first_fault_code"] == 10, summ
        assert "no sensor sample within 100 ms" in d.stderr()
        assert wall < 5.0, wall


def test_flat_walk_survives_stalls_of_either_side(tmp_path):
    """The real plant and the daemon walk the flat walk in lockstep with default timeouts
    (sample 100 ms, plant hold after 0.2 s); each side is stopped for 50 ms twice, with a
    SIGUSR1 to the daemon during a plant stall: the walk finishes, every tick answered once,
    no fault, no hold, the stalls counted."""
    inst = instance("walk")
    p = Child([PY, "-m", "dcmwalk_harness.plant", "--scenario", "flat", "--duration", "6", "--instance", inst],
              str(tmp_path), "plant")
    d = Child([daemon_binary(), "--instance", inst, "--scenario", "flat", "--no-rt", *given_timing_args(tmp_path)],
              str(tmp_path), "daemon")
    try:
        assert p.wait_stderr("handshake done", 120), p.stderr()
        time.sleep(0.3)
        for k in range(2):
            stall(d)
            time.sleep(0.3)
            p.signal(signal.SIGSTOP)
            time.sleep(0.01)
            if k == 0:
                d.signal(signal.SIGUSR1)
            time.sleep(STALL_S - 0.01)
            p.signal(signal.SIGCONT)
            time.sleep(0.3)
        assert p.wait(120) == 0, f"{p.stdout()}\n{p.stderr()}\n--- daemon:\n{d.stderr()}"
        assert d.wait(30) == 0, d.stderr()
        ps, ds = p.json_line("SUMMARY"), d.json_line("SUMMARY")
        assert ps["ticks"] == ps["answered"] == ds["ticks"] == 6000, (ps, ds)
        assert ps["holds"] == 0 and ps["max_tilt_deg"] < 5.0
        assert ds["first_fault"] is None and ds["plan_finished"], ds
        assert ds["gap_max_us"] >= 0.8 * STALL_S * 1e6 and ds["misses"] >= 4 * 40, ds
        assert any(ln.startswith("SNAPSHOT ") for ln in d.stdout().splitlines())
    finally:
        for c in (d, p):
            c.signal(signal.SIGCONT)
            c.close()
