"""Why the plant ended, as data: its SUMMARY `end` (outcome.py), `controller_status`, `fall` and
the exit code, for each way a run ends; a scripted Python controller (this process) drives the
plant (a child process) for the protocol cases, the daemon for the stall the issue found (the
daemon stopped on `plant missing` after a stall of the plant, which then exited 0 with
`error: null`)."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from dcmwalk_harness import ipc_types as T
from dcmwalk_harness import outcome as O
from dcmwalk_harness.fake_plant import Child, daemon_binary
from dcmwalk_harness.lockstep import ControllerLink

PY = sys.executable
HARNESS = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
ENV = dict(os.environ, PYTHONPATH=HARNESS)


def plant(tmp_path, inst, *extra):
    return Child([PY, "-m", "dcmwalk_harness.plant", "--instance", inst, "--init", "direct", "--sensors", "ideal",
                  "--no-fall-stop", "--hold-after", "0", "--peer-timeout", "3", "--handshake-timeout", "60",
                  "--duration", "2", *extra], str(tmp_path), "plant")


def answer(link, seq, status=0, flags=0):
    c = T.CommandBlock()
    c.seq, c.mode, c.status, c.flags, c.n_joints = seq, T.MODE_DAMPING, status, flags, T.NJ
    link.send(c)


def next_sample(link, timeout=60.0):
    s = T.SensorBlock()
    assert link.wait_one(s, timeout), "no sample from the plant"
    return s


def drive(inst, ticks, last_status=None):
    """The controller: answers the hello and `ticks` ticks (nominal damping); then, with
    `last_status`, answers one tick with that status and sends its shutdown flag; else goes silent."""
    with ControllerLink(inst) as link:
        while not next_sample(link).flags & T.SENSOR_FLAG_HELLO:
            pass
        answer(link, 0, flags=T.CMD_FLAG_HELLO)
        n = 0
        while n < ticks + (last_status is not None):
            s = next_sample(link)
            if s.flags & T.SENSOR_FLAG_HELLO or s.seq <= n:
                continue  # a repeated hello, or a sample already answered
            n = s.seq
            answer(link, n, 0 if n <= ticks else last_status)
        if last_status is not None:
            s = next_sample(link)
            assert s.seq == n + 1, s.seq
            answer(link, s.seq, flags=T.CMD_FLAG_SHUTDOWN)
            time.sleep(0.2)  # keep the ports until the plant has read it


@pytest.mark.parametrize("status, end, code", [(0, O.END_CONTROLLER_SHUTDOWN, 0),
                                               (T.STATUS_PLANT_MISSING, O.END_CONTROLLER_FAULT, 6)])
def test_controller_shutdown_reports_its_last_status(tmp_path, status, end, code):
    inst = f"tpe-{status}-{os.getpid()}"
    p = plant(tmp_path, inst)
    try:
        drive(inst, 50, last_status=status)
        assert p.wait(60) == code, p.stderr()
        s = p.json_line("SUMMARY")
        assert s["end"] == end and s["exit"] == code and s["controller_shutdown"], s
        assert s["controller_status"] == status and s["ticks"] == s["answered"] == 51, s
        assert (s["error"] is None) == (status == 0), s
    finally:
        p.close()


def test_silent_controller_is_a_lost_peer(tmp_path):
    inst = f"tpe-silent-{os.getpid()}"
    p = plant(tmp_path, inst, "--peer-timeout", "0.5")
    try:
        drive(inst, 20)
        assert p.wait(60) == O.EXIT_PEER, p.stderr()
        s = p.json_line("SUMMARY")
        assert s["end"] == O.END_PEER_LOST and s["ticks"] == 20 and "seq 21" in s["error"], s
    finally:
        p.close()


def test_setup_errors_end_with_exit_2_and_the_reason(tmp_path):
    for args, reason in ((["--engine", "pinocchio", "--mass-scale", "1.1", "--hold-after", "0"], "mass_scale"),
                         (["--engine", "pinocchio", "--init", "ruckig", "--hold-after", "0"], "--init ruckig"),
                         (["--engine", "pinocchio", "--init", "direct", "--hold-after", "0.2"], "--hold-after 0"),
                         (["--scenario", "stairs", "--plan", str(tmp_path / "missing.json")], "missing.json")):
        r = subprocess.run([PY, "-m", "dcmwalk_harness.plant", "--instance", f"tpe-setup-{os.getpid()}",
                            "--handshake-timeout", "0.1", *args], env=ENV, capture_output=True, text=True, timeout=120)
        assert r.returncode == O.EXIT_USAGE, (args, r.stderr)
        s = json.loads(r.stdout.split("SUMMARY ", 1)[1])
        assert s["end"] == O.END_SETUP and reason in s["error"], (args, s)
        assert "Traceback" not in r.stderr, r.stderr
    r = subprocess.run([PY, "-m", "dcmwalk_harness.plant", "--engine", "bullet"], env=ENV, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "invalid choice: 'bullet'" in r.stderr
    # without --init / --hold-after an engine gets what it supports: Pinocchio placed, no hold
    r = subprocess.run([PY, "-m", "dcmwalk_harness.plant", "--engine", "pinocchio", "--no-terrain",
                        "--instance", f"tpe-defaults-{os.getpid()}", "--handshake-timeout", "0.2"], env=ENV,
                       capture_output=True, text=True, timeout=120)
    s = json.loads(r.stdout.split("SUMMARY ", 1)[1])
    assert r.returncode == O.EXIT_HANDSHAKE and s["end"] == O.END_HANDSHAKE and s["settle_s"] == 0.0, (s, r.stderr)


def test_fall_is_data(tmp_path):
    """Zero torques: HOAP-2 collapses; the plant stops on the fall: end fell, exit 5, `fall` with
    the time and the base height / tilt that tripped it."""
    from dcmwalk_harness.plant_loop import FALL_BASE_Z_FRACTION, FALL_TILT_DEG

    inst = f"tpe-fall-{os.getpid()}"
    p = Child([PY, "-m", "dcmwalk_harness.plant", "--instance", inst, "--init", "direct", "--sensors", "ideal",
               "--duration", "3", "--hold-after", "0"], str(tmp_path), "plant")
    echo = subprocess.Popen([PY, "-m", "dcmwalk_harness.ipc_bench", "--echo", "--instance", inst], env=ENV)
    try:
        assert p.wait(120) == O.EXIT_FELL, p.stderr()
        s = p.json_line("SUMMARY")
        fall = s["fall"]
        assert s["end"] == O.END_FELL and fall is not None and not fall["while_holding"], s
        assert 0.0 < fall["t_s"] < 3.0 and abs(fall["t_s"] - (s["ticks"] - 1) * 1e-3) < 1e-9, s
        assert fall["base_z_m"] < FALL_BASE_Z_FRACTION * 0.2102 or fall["tilt_deg"] > FALL_TILT_DEG, fall
        assert f"fell at t = {fall['t_s']:.3f} s" in s["error"]
        assert echo.wait(20) == 0  # told to stop
    finally:
        p.close()
        if echo.poll() is None:
            echo.kill()
            echo.wait()


def test_daemon_stopping_on_a_stalled_plant_is_a_controller_fault(tmp_path):
    """The issue's case: the plant is stopped longer than the daemon's sample timeout (100 ms);
    the daemon latches `plant missing` (status 10), sends its safe command and its shutdown and
    exits 3; the plant, continued, reports the controller's fault stop (exit 6), not a clean end."""
    inst = f"tpe-stall-{os.getpid()}"
    p = Child([PY, "-m", "dcmwalk_harness.plant", "--instance", inst, "--init", "direct", "--duration", "20",
               "--sensors", "ideal"], str(tmp_path), "plant")
    d = Child([daemon_binary(), "--instance", inst, "--scenario", "stand", "--no-rt", "--sample-timeout-ms", "100"],
              str(tmp_path), "daemon")
    try:
        assert p.wait_stderr("handshake done", 120), p.stderr()
        time.sleep(0.5)
        p.signal(signal.SIGSTOP)
        time.sleep(0.5)
        p.signal(signal.SIGCONT)
        assert d.wait(30) == 3, d.stderr()
        assert p.wait(60) == O.EXIT_CONTROLLER_FAULT, f"{p.stdout()}\n{p.stderr()}"
        s, ds = p.json_line("SUMMARY"), d.json_line("SUMMARY")
        assert ds["exit"] == "plant_missing" and ds["first_fault_code"] == T.STATUS_PLANT_MISSING, ds
        assert s["end"] == O.END_CONTROLLER_FAULT and s["controller_status"] == T.STATUS_PLANT_MISSING, s
        assert "status 10" in s["error"], s
    finally:
        for c in (d, p):
            c.signal(signal.SIGCONT)
            c.close()
