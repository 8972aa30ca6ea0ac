"""dcmwalk-g1bridge against the robot double (PyPI cyclonedds on the loopback interface, the
rotor engine) with a scripted controller in dcmwalkd's place: the joint map by name through a
permuted motor table, the CRCs and `mode_machine`, the start-up gate, and the faults — bad
lowstate CRCs counted and dropped, a stale (frozen) state, a wrong `mode_machine`, the double
stopped and resumed, the controller killed, the bridge stopped — each ending in the bridge's
damping (kp 0, τ 0, kd `damping_kd`) at the double within a bound, never the last torque.

Each test runs its own DDS domain (both sides `--domain`) and iceoryx2 instance. The test
config relaxes `command_stale_ms` / `state_stale_ms` to 100 / 150 ms (the shipped 10 / 20 ms
are for the robot; a loaded 2-core CI machine stalls Python for tens of ms); the faults last
longer than that.
"""
import itertools
import json
import os
import signal
import subprocess
import time

import pytest

from dcmwalk_harness.unitree import fake_controller as FC, interface, launch

CFG = interface.load()
NAMES = interface.joint_names(CFG)  # URDF order = motor order in the shipped table
KD = CFG["safety"]["damping_kd"]
BOUND_S = 0.5  # a fault → damping at the double within this (functional bound, not a timing)
_dom = itertools.count(100 + os.getpid() % 50)


@pytest.fixture(scope="session")
def bridge():
    return launch.build_bridge()


@pytest.fixture(scope="session")
def daemon():
    """target/debug/dcmwalkd of the `test` profile (a no-op after `cargo test`)."""
    subprocess.run(["cargo", "build", "--quiet", "--profile", "test", "--bin", "dcmwalkd"], cwd=launch.ROOT,
                   check=True, timeout=1800)
    return os.path.join(launch.ROOT, "target", "debug", "dcmwalkd")


def _swapped_legs():
    """The shipped table with the legs' motors swapped: a map by position would be caught."""
    m = dict(CFG["motors"])
    for n in NAMES:
        if n.startswith("left_") and ("hip" in n or "knee" in n or "ankle" in n):
            r = "right_" + n[len("left_"):]
            m[n], m[r] = m[r], m[n]
    return m


def run_chain(tmp_path, bridge, duration=6.0, double=(), fake=(), safety=None, motors=None,
              during=None):
    """Double (domain d) → bridge → fake controller; `during(procs)` runs while they do and
    returns the wall time of its event, stored as `event_t` in the double's time base.
    Returns (bridge rc, bridge SUMMARY, bridge stderr, double log, fake output)."""
    dom = str(next(_dom))
    inst = f"g1bt-{os.getpid()}-{dom}"
    cfg = launch.write_config(str(tmp_path / "g1_dds.toml"),
                              {"command_stale_ms": 100, "state_stale_ms": 150,
                               "connect_timeout_ms": 20000, **(safety or {})}, motors)
    log = str(tmp_path / "double.json")
    d = launch.start_double(["--config", cfg, "--domain", dom, "--duration", str(duration + 1.5),
                             "--log", log, *double])
    f = launch.start_fake_controller(["--instance", inst, "--duration", str(duration + 1), *fake])
    b = launch.start_bridge(["--config", cfg, "--domain", dom, "--instance", inst,
                             "--max-seconds", str(duration)], bridge)
    procs = {"double": d, "fake": f, "bridge": b}
    event_wall = None
    try:
        if during:
            event_wall = during(procs)
        b_out, b_err = b.communicate(timeout=duration + 60)
        f_out, _ = f.communicate(timeout=30)
        d_out, _ = d.communicate(timeout=30)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.communicate()
    assert d.returncode == 0, d_out
    with open(log) as fh:
        dlog = json.load(fh)
    dlog["event_t"] = None if event_wall is None else event_wall - dlog["t0_wall"]
    summary = launch.tagged(b_out, "SUMMARY")
    fake_out = launch.tagged(f_out, "FAKECTRL") if "FAKECTRL" in f_out else None
    return b.returncode, summary, b_err, dlog, fake_out


def is_damping(c):
    return (c["crc_ok"] and all(m == 1 for m in c["mode"]) and all(k == 0.0 for k in c["kp"])
            and all(t == 0.0 for t in c["tau"]) and all(abs(k - KD) < 1e-6 for k in c["kd"]))


def is_hold(c):
    return c["crc_ok"] and all(k == FC.KP for k in c["kp"])


def first_damping_after(dlog, t):
    return next((c["t"] for c in dlog["cmds"] if c["t"] >= t and is_damping(c)), None)


def test_standing_through_the_bridge_maps_joints_by_name(tmp_path, bridge):
    motors = _swapped_legs()
    rc, s, err, dlog, fake = run_chain(tmp_path, bridge, duration=5.0, motors=motors)
    assert rc == 0, err
    assert s["commands_applied"] > 200 and s["bad_crc"] == 0, s
    holds = [c for c in dlog["cmds"] if is_hold(c)]
    assert len(holds) > 200, (len(dlog["cmds"]), err)
    names = dlog["names"]  # the double's joints, motor order of `motors`
    urdf = interface.joint_names(CFG)
    for c in holds[-50:]:
        assert c["mode_machine"] == 5 and c["mode_pr"] == 0
        for k, n in enumerate(names):
            # The controller's feed-forward of URDF joint j reaches the motor of that name.
            assert abs(c["tau"][k] - FC.tau_ff(urdf.index(n))) < 1e-6, (n, c["tau"][k])
    # The controller saw the double's posture in URDF order.
    crouch = interface.crouch_by_name(CFG)
    for j, n in enumerate(urdf):
        assert abs(fake["first_q"][j] - crouch[n]) < 0.05, (n, fake["first_q"][j], crouch[n])
    assert dlog["rejected_crc"] == 0 and dlog["rejected_mode_machine"] == 0
    # Shutdown: the last commands are damping.
    assert is_damping(dlog["cmds"][-1]), dlog["cmds"][-1]
    assert s["latency_n"] > 0 and s["latency_p50_us"] > 0


def test_the_g1_double_stands_through_the_bridge_with_dcmwalkd(bridge, daemon):
    """The chain of `python -m dcmwalk_harness.unitree.launch`: the pybullet G1 double, the
    bridge, dcmwalkd free-running at 2 ms on its kinematic-inertial estimator fed without foot
    F/T (the bridge's `tau_est` wrenches): upright, no fault, every process ends cleanly, and
    the estimated foot forces carry the robot's weight. Stale bounds 300 / 500 ms: the Python
    pybullet double stalls for a few hundred ms on a loaded machine (the stale faults have their
    own tests above)."""
    args = launch.build_parser().parse_args([
        "--engine", "pybullet", "--scenario", "stand", "--duration", "3", "--no-build", "--daemon", daemon,
        "--safety", "state_stale_ms=500", "--safety", "command_stale_ms=300"])
    r, d = _launched_upright(args)
    assert d["exit"] == "max_ticks" and d["faulted_ticks"] == 0, d
    b = launch.tagged(r["outs"]["bridge"][1], "SUMMARY")
    weight = r["dlog"]["mass_kg"] * 9.81
    assert abs(b["feet_fz_mean_n"] - weight) < 0.05 * weight, (b["feet_fz_mean_n"], weight)


def test_the_g1_walks_its_flat_gait_through_the_bridge_on_the_mujoco_double(bridge, daemon):
    """The launcher's chain with the MuJoCo G1 double (mjlab's MJCF with the rotor inertias)
    and dcmwalkd free-running at 2 ms, woken by each state, on its estimator without foot F/T:
    harness/gaits/g1_flat.toml (10 s stand, 7 footsteps) walks, every footstep, no fault,
    upright. The double runs its lockstep test mode with one period of delay (it waits for each
    answer and applies it from the next 2 ms period: the latency of the real-time chain at its
    best, here without the machine's scheduling; docs/g1-bridge.md "The tick period"; with two
    periods of delay it falls in the second step)."""
    args = launch.build_parser().parse_args([
        "--engine", "mujoco", "--walk", "harness/gaits/g1_flat.toml", "--duration", "18", "--no-build",
        "--daemon", daemon, "--lockstep-delay", "1",
        "--safety", "state_stale_ms=500", "--safety", "command_stale_ms=500"])
    _, d = _launched_upright(args)
    assert d["exit"] == "max_ticks" and d["first_fault"] is None, d
    assert d["plan_finished"] and d["final_step"] == d["plan_steps"] == 7, d
    assert d["ticks"] == 9000 and d["mode"] == "free-running", d


def _launched_upright(args):
    """The launcher's run of `args`: every process ended 0 and the G1 stayed upright; (the run,
    the daemon's SUMMARY)."""
    r = launch.run_stand(args)
    outs = r["outs"]
    assert {n: rc for n, (rc, _, _) in outs.items()} == {"daemon": 0, "bridge": 0, "double": 0}, \
        {n: e[-800:] for n, (_, _, e) in outs.items()}
    assert r["stood"], r["text"]
    return r, launch.tagged(outs["daemon"][1], "SUMMARY")


def test_bad_lowstate_crcs_are_counted_and_dropped(tmp_path, bridge):
    rc, s, err, dlog, _ = run_chain(tmp_path, bridge, double=["--fault", "bad_crc:2.5:3.5:3"])
    assert rc == 0, err
    assert dlog["crc_corrupted"] > 50
    # Every corrupted state that arrived was counted and dropped (UDP on lo may lose a few).
    assert 0.8 * dlog["crc_corrupted"] <= s["bad_crc"] <= dlog["crc_corrupted"], (s, dlog["crc_corrupted"])
    assert "lowstate dropped: Crc" in err
    assert s["phase"].startswith("safe state") and "Shutdown" in s["phase"], s["phase"]
    # The good two thirds kept it running: holds after the window.
    assert any(is_hold(c) and c["t"] > 3.6 for c in dlog["cmds"]), "commands stopped"


def test_frozen_state_latches_damping(tmp_path, bridge):
    rc, s, err, dlog, _ = run_chain(tmp_path, bridge, double=["--fault", "freeze_tick:3.0:3.6"])
    assert rc == 0, err
    assert s["stale_ticks"] > 50 and "StateLost" in s["phase"], s
    t = first_damping_after(dlog, 3.0)
    assert t is not None and t < 3.0 + BOUND_S, t
    after = [c for c in dlog["cmds"] if c["t"] > t]
    assert after and all(is_damping(c) for c in after), "latched: never the controller's torque again"


def test_wrong_mode_machine_latches_damping_with_the_new_value(tmp_path, bridge):
    rc, s, err, dlog, _ = run_chain(tmp_path, bridge, double=["--fault", "mode_machine:3.0:6"])
    assert rc == 0, err
    assert "ModeMachine { from: 5, to: 6 }" in s["phase"], s["phase"]
    t = first_damping_after(dlog, 3.0)
    assert t is not None and t < 3.0 + BOUND_S
    late = [c for c in dlog["cmds"] if c["t"] > t + 0.1]
    # The damping carries the robot's new value, so the robot takes it.
    assert late and all(is_damping(c) and c["mode_machine"] == 6 and c["applied"] for c in late)
    # Before the switch the controller's commands carried 5 and were applied.
    assert any(is_hold(c) and c["mode_machine"] == 5 and c["applied"] for c in dlog["cmds"] if c["t"] < 3.0)


def _at(t_s, action):
    """`during`: `action(procs)` `t_s` after the start; its wall time."""
    def during(procs):
        time.sleep(t_s)
        t = time.time()
        action(procs)
        return t
    return during


def _stop_resume(name, for_s):
    def action(procs):
        procs[name].send_signal(signal.SIGSTOP)
        time.sleep(for_s)
        procs[name].send_signal(signal.SIGCONT)
    return action


def test_double_stopped_and_resumed_gets_damping(tmp_path, bridge):
    rc, s, err, dlog, _ = run_chain(tmp_path, bridge, during=_at(3.0, _stop_resume("double", 0.4)))
    assert rc == 0, err
    assert "StateLost" in s["phase"] and s["state_gap_max_ms"] > 300, s
    # After the resume the double only ever applies damping (the bridge sent it meanwhile).
    ev = dlog["event_t"]
    t = first_damping_after(dlog, ev)
    # the double was stopped for 0.4 s from the event: its first damping is logged after the resume
    assert t is not None and t >= ev + 0.2, (t, ev)
    assert all(is_damping(c) for c in dlog["cmds"] if c["t"] > t)


def test_killed_controller_gives_damping_within_the_bound(tmp_path, bridge):
    rc, s, err, dlog, _ = run_chain(tmp_path, bridge, during=_at(3.0, lambda p: p["fake"].kill()))
    assert rc == 0, err
    ev = dlog["event_t"]
    assert any(is_hold(c) for c in dlog["cmds"] if c["t"] < ev), "running before the kill"
    t = first_damping_after(dlog, ev)
    assert t is not None and t < ev + BOUND_S, (t, ev)
    assert not any(is_hold(c) for c in dlog["cmds"] if c["t"] > t), "the last torque came back"
    assert s["damping_sent"] > 100 and "Shutdown" in s["phase"], s


def test_stalled_controller_gives_damping(tmp_path, bridge):
    rc, s, err, dlog, fake = run_chain(tmp_path, bridge, fake=["--stop-after", "3.0"])
    assert rc == 0, err
    ev = fake["stopped_wall"] - dlog["t0_wall"]
    t = first_damping_after(dlog, ev)
    assert t is not None and t < ev + BOUND_S, (t, ev)
    assert not any(is_hold(c) for c in dlog["cmds"] if c["t"] > t)


def test_bridge_sigterm_ends_in_damping(tmp_path, bridge):
    rc, s, err, dlog, _ = run_chain(tmp_path, bridge,
                                    during=_at(3.0, lambda p: p["bridge"].send_signal(signal.SIGTERM)))
    assert rc == 0, err
    assert s["exit"] == "shutdown"
    ev = dlog["event_t"]
    t = first_damping_after(dlog, ev)
    assert t is not None and t < ev + BOUND_S, (t, ev)
    assert is_damping(dlog["cmds"][-1])


def test_start_up_gate_refuses_a_posture_far_from_the_crouch(tmp_path, bridge):
    rc, s, err, dlog, fake = run_chain(tmp_path, bridge, duration=4.0, double=["--posture", "zero"],
                                       safety={"connect_timeout_ms": 2500})
    assert rc == 4, (rc, err)
    assert "start-up refused: joint" in err and "from the crouch" in err, err
    assert s["exit"] == "no_robot" and s["states_ok"] > 100
    assert dlog["cmds"] == [], "gated: the bridge sent nothing"
    assert fake is None or fake["hellos"] == 0
