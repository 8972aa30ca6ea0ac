"""Restart mid-walk: the daemon walking the flat walk (the plant's default sensors, the daemon's
default estimator) is SIGKILLed in its first blend, in a later double support and in a single
support; the plant, without an answer for --hold-after (0.2 s), holds on its own (joint damping,
then pybullet's position motors on the last posture), and once at rest (on both feet) sends its
state as a hello each step; a new daemon started at once on the same instance (Scenario Stand)
shakes hands, plans from the current state (each sole as measured) and stands: the plant
finishes its run (>= 3 s after the restart) without falling. Also: a listener wait due in
< 1 us returns (the hold's stall with the realistic sensors)."""
import ctypes
import os
import signal
import sys
import time

from dcmwalk_harness import ipc_types as T
from dcmwalk_harness.fake_plant import Child, daemon_binary
from given_timing import given_timing_args

PY = sys.executable
# Death detection is not under test here: a 30 s sample timeout keeps a plant that a loaded
# machine descheduled (seen here beside parallel builds: > 1 s) from ending the walk, and lets a
# stalled daemon wait out the plant's hold, paced in real time but slower on a loaded machine.
SLOW_OK = ("--sample-timeout-ms", "30000")
# the hold is paced in real time: a loaded machine needs more than the 2 s default between the
# offer and the new daemon's answer (its start-up beside parallel builds)
HOLD = ("--peer-timeout", "10")


def wait_for_support(inst, t_min, t_max, both, timeout_s):
    """Polls the daemon's telemetry for a nominal tick at plan time in [t_min, t_max] whose
    support is both feet (`both`) or one foot; returns that block (None on timeout or when the
    run got past t_max)."""
    from dcmwalk_harness.lockstep import _block_service, _iox

    iox = _iox()
    node = iox.NodeBuilder.new().name(iox.NodeName.new("trs-restart-reader")).create(iox.ServiceType.Ipc)
    svc = _block_service(iox, node, T.service_names(inst)["telemetry"], T.TelemetryBlock)
    sub = svc.subscriber_builder().buffer_size(T.SUBSCRIBER_BUFFER).create()
    b, size = T.TelemetryBlock(), ctypes.sizeof(T.TelemetryBlock)
    t0 = time.perf_counter()
    try:
        while time.perf_counter() - t0 < timeout_s:
            s = sub.receive()
            if s is None:
                time.sleep(0.0002)
                continue
            ctypes.memmove(ctypes.addressof(b), s.payload_ptr, size)
            s.delete()
            if b.t > t_max:
                return None
            if b.t >= t_min and (b.support == T.SUPPORT_BOTH) == both and b.status == 0:
                return b
        return None
    finally:
        sub.delete()
        del svc, node


def test_a_wait_due_in_under_a_microsecond_returns(monkeypatch):
    """iceoryx2 0.10's listener timed_wait of < 1 us never returns (found as the plant's hold
    stalling with the realistic sensors: its real-time pace left waits of a few hundred ns).
    wait_one gives the listener at least lockstep._MIN_WAIT_S: a clock that leaves 0.2 us of a
    0.3 us wait reaches the listener as a 10 us wait."""
    from dcmwalk_harness import lockstep

    seen = []

    class Listener:
        def timed_wait(self, d):
            seen.append(d.as_secs_f64())

    ep = lockstep._Endpoint.__new__(lockstep._Endpoint)
    ep._iox, ep.wait_mode, ep.spin_budget_s, ep._calls = lockstep._iox(), "listener", 0.0, 0
    ep.listener, ep.take_one, ep.check_termination = Listener(), lambda out: False, lambda: None
    clock = iter([0.0, 0.0, 1e-7] + [1.0] * 10)  # t0, the (empty) spin phase, the listener phase
    monkeypatch.setattr(lockstep.time, "perf_counter", lambda: next(clock))
    assert ep.wait_one(None, 3e-7) is False
    assert seen == [lockstep._MIN_WAIT_S] and lockstep._MIN_WAIT_S >= 1e-6


def kill_walker_then_stand(tmp_path, tag, t_min, t_max, both):
    """The flat walk (plant: default sensors; daemon: default estimator) until a tick of the
    given support in plan time [t_min, t_max], then kill -9 and a new daemon (Scenario Stand)
    at once. Returns (plant, stander, the telemetry block at the kill, plant exit code)."""
    inst = f"trs-restart-{tag}-{os.getpid()}"
    # --hold-after 1 s: the kill starts the one hold; a daemon descheduled for > 0.2 s (the
    # default) on a loaded machine would start more (survived: the stall test below)
    p = Child([PY, "-m", "dcmwalk_harness.plant", "--scenario", "flat", "--duration", "7", "--instance", inst,
               "--hold-after", "1.0", *HOLD], str(tmp_path), "plant")
    d1 = Child([daemon_binary(), "--instance", inst, "--scenario", "flat", "--no-rt", *SLOW_OK,
                *given_timing_args(tmp_path)], str(tmp_path), "walker")
    d2 = None
    try:
        assert p.wait_stderr("handshake done", 120), p.stderr()
        b = wait_for_support(inst, t_min, t_max, both, 60)
        assert b is not None, d1.stderr()
        d1.proc.send_signal(signal.SIGKILL)
        d1.proc.wait(10)
        d2 = Child([daemon_binary(), "--instance", inst, "--scenario", "stand", "--no-rt", *SLOW_OK], str(tmp_path),
                   "stander")
        # Restarted "at once": the new daemon is up and waiting for the plant before the held
        # plant offers its state (an order of events, not a wall time: the offer comes
        # --hold-after + --hold-damping + --hold-settle of real-time-paced plant steps after the
        # last answer, the daemon's start takes a fraction of that).
        assert d2.wait_stderr("dcmwalkd: waiting for the plant", 60), d2.stderr()
        assert "offering the state" not in p.stderr(), p.stderr()
        code = p.wait(120)
        d2.wait(30)
        return p, d2, b, code
    finally:
        for c in (d2, d1, p):
            if c is not None:
                c.close()


def assert_stood(p, d2, b, code):
    assert code == 0, f"{p.stdout()}\n{p.stderr()}\n--- stander:\n{d2.stderr()}"
    assert d2.proc.returncode == 0, d2.stderr()
    ps, ds = p.json_line("SUMMARY"), d2.json_line("SUMMARY")
    assert ps["holds"] == 1 and ps["hold_ticks"] > 0, ps
    assert "controller answered the handshake" in p.stderr()
    # the new daemon stood the rest of the run: >= 3 s of 1 ms ticks, no fault, upright
    assert ds["exit"] == "plant_shutdown" and ds["first_fault"] is None, ds
    assert ds["ticks"] >= 3000 and ps["answered"] >= ds["ticks"], (ps, ds)
    assert ps["ticks"] == 7000 and ps["max_tilt_deg"] < 10.0, ps
    assert b.seq < 7000 - 3000


def test_kill_9_in_the_first_blend_then_a_new_daemon_stands(tmp_path):
    # the walk's first blend (plan time 0.4-1.05 s, both feet): the DCM already moving
    # towards the first stance foot, both soles flat
    assert_stood(*kill_walker_then_stand(tmp_path, "blend", 0.6, 1.0, True))


def test_kill_9_in_a_later_double_support_then_a_new_daemon_stands(tmp_path):
    # a later double support (after two steps): the held soles end a few mm apart in height,
    # the new daemon stands on them as measured (Controller::new, STAND_MAX_SOLE_DZ_M)
    assert_stood(*kill_walker_then_stand(tmp_path, "later", 2.0, 4.5, True))


def test_kill_9_in_single_support_then_a_new_daemon_stands(tmp_path):
    # single support (one foot swinging): the held robot comes to rest on both feet (the swing
    # foot lands while it rocks), then offers its state; the new daemon stands on it
    assert_stood(*kill_walker_then_stand(tmp_path, "single", 2.0, 4.5, False))


def test_a_daemon_stalled_longer_than_hold_after_continues_after_the_hold(tmp_path):
    """SIGSTOP of the standing daemon for 0.5 s (> --hold-after): the plant holds; the daemon,
    continued, answers the tick it had pending (late, during the hold) and the hellos; the plant
    takes that late answer as the tick's and goes on with the next seq: no repeated seq, no fault."""
    inst = f"trs-restart-stall-{os.getpid()}"
    p = Child([PY, "-m", "dcmwalk_harness.plant", "--scenario", "flat", "--duration", "4", "--instance", inst,
               *HOLD], str(tmp_path), "plant")
    d = Child([daemon_binary(), "--instance", inst, "--scenario", "stand", "--no-rt", *SLOW_OK], str(tmp_path),
              "stander")
    try:
        assert p.wait_stderr("handshake done", 120), p.stderr()
        assert wait_for_support(inst, 1.0, 3.0, True, 60) is not None, d.stderr()
        d.proc.send_signal(signal.SIGSTOP)
        time.sleep(0.5)
        d.proc.send_signal(signal.SIGCONT)
        assert p.wait(120) == 0, f"{p.stdout()}\n{p.stderr()}\n--- stander:\n{d.stderr()}"
        assert d.wait(30) == 0, d.stderr()
        ps, ds = p.json_line("SUMMARY"), d.json_line("SUMMARY")
        # one hold per stop (more if the loaded machine deschedules the daemon for > 0.2 s)
        assert ps["holds"] >= 1 and "(and tick" in p.stderr(), p.stderr()
        assert ds["first_fault"] is None and ds["exit"] == "plant_shutdown", ds
        assert ps["ticks"] == 4000 and ps["answered"] == 4000 and ps["max_tilt_deg"] < 10.0, ps
    finally:
        for c in (d, p):
            c.close()
