"""dcmwalkd beside the real pybullet plant (two processes, real shared memory, unique instances):
free-running mode (both sides on their own clocks, the daemon on absolute-time sleeps), and a
restart: SIGKILLed daemons leave leftovers that the next daemon's dead-node cleanup removes,
and that daemon completes the handshake with the waiting plant and the run."""
import os
import sys
import time

from dcmwalk_harness.fake_plant import Child, daemon_binary
from given_timing import given_timing_args

PY = sys.executable


def plant(tmp_path, inst, *extra, name="plant"):
    # ideal sensors: the paper's K_X 300 falls with the realistic ones (docs/robustness.md)
    argv = [PY, "-m", "dcmwalk_harness.plant", "--scenario", "flat", "--init", "direct", "--instance", inst,
            "--sensors", "ideal", *extra]
    return Child(argv, str(tmp_path), name)


def daemon(tmp_path, inst, *extra, name="daemon"):
    argv = [daemon_binary(), "--instance", inst, "--scenario", "stand", "--no-rt", *extra]
    return Child(argv, str(tmp_path), name)


def test_free_running_against_the_plant(tmp_path):
    inst = f"tdp-free-{os.getpid()}"
    p = plant(tmp_path, inst, "--run", "free", "--duration", "2", "--deadline-us", "1000")
    d = daemon(tmp_path, inst, "--mode", "free-running")
    try:
        assert p.wait(90) == 0, f"{p.stdout()}\n{p.stderr()}\n--- daemon:\n{d.stderr()}"
        assert d.wait(20) == 0, d.stderr()
        ps, ds = p.json_line("SUMMARY"), d.json_line("SUMMARY")
        assert ps["run"] == "free" and ps["ticks"] == 2000
        assert ds["mode"] == "free-running" and ds["exit"] == "plant_shutdown"
        # every answer the plant applied is one of the daemon's ticks; the rest are misses
        assert ps["answered"] + ps["misses"] == ps["ticks"]
        assert ps["duplicates"] == 0 and ps["unexpected"] == 0
        assert ps["answered"] <= ds["ticks"] <= ps["ticks"]
        assert ds["ticks"] >= 0.5 * ps["ticks"], (ps, ds)
        assert ds["first_fault"] is None, ds  # robot stood: no fall, no bad input
        assert ps["max_tilt_deg"] < 5.0
        # The overrun count is a timing figure (SUMMARY reports it; no test asserts a time).
        assert ds["period_us"] == 1000
        assert ds["wake"]["count"] == ds["ticks"]
    finally:
        d.close()
        p.close()


def test_restart_after_crashed_daemons(tmp_path):
    """Two daemons are SIGKILLed while they wait for the plant (before any hello could reach
    them: the plant is not up yet, so they cannot have answered); the plant then starts and
    waits in its handshake; a third daemon on the same instance cleans the dead nodes' ports
    (without that cleanup the services' MAX_PORTS = 2 would refuse it), answers the hello and
    completes the run. (Stop/continue of either side is tested in test_rt_stall.py, a restart
    mid-walk in test_rt_restart.py.)"""
    inst = f"tdp-restart-{os.getpid()}"
    dead = []
    p = None
    try:
        for k in range(2):
            a = daemon(tmp_path, inst, name=f"killed{k}")
            dead.append(a)
            assert a.wait_stderr("waiting for the plant", 30), a.stderr()
            a.proc.kill()
            a.proc.wait(10)
        p = plant(tmp_path, inst, "--duration", "1", "--handshake-timeout", "60")
        assert p.wait_stderr("pybullet build time", 30), p.stderr()
        time.sleep(1.0)  # direct init: the plant is in its handshake loop by now
        assert "handshake done" not in p.stderr() and p.proc.poll() is None
        b = daemon(tmp_path, inst, name="restarted")
        dead.append(b)
        assert b.wait(60) == 0, b.stderr()
        assert p.wait(60) == 0, f"{p.stdout()}\n{p.stderr()}"
        ps, bs = p.json_line("SUMMARY"), b.json_line("SUMMARY")
        assert ps["ticks"] == ps["answered"] == 1000 and ps["duplicates"] == 0
        assert bs["exit"] == "plant_shutdown" and bs["ticks"] == 1000 and bs["first_fault"] is None
    finally:
        for c in dead:
            c.close()
        if p is not None:
            p.close()


def test_port_limit_refuses_a_third_live_daemon(tmp_path):
    """The control of the restart test: with two daemons alive (waiting) on an instance, a third
    is refused at setup (exit 5, the port limit named), so the restart above only passes because
    the dead daemons' ports were cleaned up."""
    inst = f"tdp-limit-{os.getpid()}"
    alive = []
    try:
        for k in range(2):
            a = daemon(tmp_path, inst, "--connect-timeout-ms", "20000", name=f"alive{k}")
            alive.append(a)
            assert a.wait_stderr("waiting for the plant", 30), a.stderr()
        c = daemon(tmp_path, inst, "--connect-timeout-ms", "2000", name="third")
        alive.append(c)
        assert c.wait(30) == 5, c.stderr()
        assert "ExceedsMaxSupported" in c.stderr(), c.stderr()
    finally:
        for a in alive:
            a.close()


def test_lockstep_flat_walk_end_to_end(tmp_path):
    """The launch of docs/daemon.md: the plant (ruckig hand-over) and the daemon walk the
    paper's flat walk in lockstep; every seq answered once, no fault, the plan finished, the
    CSV complete and the allocation split exact."""
    import json

    inst = f"tdp-walk-{os.getpid()}"
    csv = tmp_path / "walk.csv"
    p = Child([PY, "-m", "dcmwalk_harness.plant", "--scenario", "flat", "--duration", "6", "--instance", inst,
               "--sensors", "ideal"],  # the paper's K_X 300 falls with realistic sensors (docs/robustness.md)
              str(tmp_path), "plant")
    # 1 s sample timeout: death detection is not under test here (test_rt_stall.py), and a
    # loaded machine can deschedule the Python plant for more than the 100 ms default
    # The paper's controller (Table 1, ground-truth base) on ideal sensors: its figures below.
    d = Child([daemon_binary(), "--instance", inst, "--scenario", "flat", "--telemetry", str(csv), "--no-rt",
               "--sample-timeout-ms", "1000", "--estimator", "ground_truth", "--k-x", "300",
               *given_timing_args(tmp_path)],
              str(tmp_path), "daemon")
    try:
        assert p.wait(120) == 0, f"{p.stdout()}\n{p.stderr()}\n--- daemon:\n{d.stderr()}"
        assert d.wait(30) == 0, d.stderr()
        ps, ds = p.json_line("SUMMARY"), d.json_line("SUMMARY")
        assert ps["ticks"] == ps["answered"] == ds["ticks"] == 6000
        assert ps["max_tilt_deg"] < 5.0
        assert ds["first_fault"] is None and ds["plan_finished"] and ds["final_step"] == ds["plan_steps"] == 8
        assert ds["heap_in_loop"] == 0 and 2 * ds["ticks"] <= ds["slab_in_loop"] <= 2 * ds["ticks"] + 40
        assert ds["telemetry_rows"] == 6000 and ds["telemetry_dropped"] == 0
        r = Child([PY, "-m", "dcmwalk_harness.telemetry", "csv", str(csv)], str(tmp_path), "csv")
        assert r.wait(60) == 0, r.stderr()
        figs = json.loads(r.stdout())
        assert figs["ticks"] == 6000 and figs["finished"] and figs["faulted_ticks"] == 0
        assert figs["dcm_err_max_mm"] < 2.0
        # The commanded CoP stays within 2 mm of the sole rectangle (measured: >= -0.97 mm for
        # 3 ticks at the end of the first single support, >= +0.3 mm otherwise; docs/daemon.md).
        assert figs["cop_margin_min_mm"] > -2.0, figs
    finally:
        d.close()
        p.close()
