"""Scripted fake plant for the daemon's fault tests: the lockstep protocol of the real plant
(same `PlantLink`, same ctypes blocks), but the sensor blocks come from a script instead of the
physics: a good standing state (the real plant's `--init direct` hand-over: crouch joints, upright
base lowered until the soles touch the ground, zero velocity, built with pybullet without
stepping), then one injected fault, then good samples again (or the fault repeated).

It checks the daemon's answers and exits 0 when they are as specified, 1 otherwise (the reason on
stderr and in the JSON result):
- every good tick before the fault is answered with its seq, `MODE_TORQUE`, status 0;
- the faulty tick is answered with `MODE_DAMPING`, status = the fault's code, kd = safe damping;
- later ticks keep `MODE_DAMPING` with that status, kd = safe damping up to `safe_damping_ms`
  ticks after the fault (the faulty tick counts as the first), kd = 0 after;
- `plant_missing`: the plant goes silent; the daemon must send a damping command with status
  10 and then its shutdown flag within the timeout.
- `run`: good samples until the daemon sends its shutdown flag (SIGINT/SIGTERM tests): every
  answer is TORQUE except the last, the daemon's final safe (damping) command.

`python -m dcmwalk_harness.fake_plant --help`. Exit codes: 0 as expected, 1 an answer differs,
2 bad arguments, 3 the daemon did not answer in time, 4 handshake timeout.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

from . import ipc_types as T

# fault name -> (status code the daemon must send, text its stderr must contain)
FAULTS = {
    "nan_q": (1, "sensor field `q` is NaN or infinite"),
    "inf_base": (1, "sensor field `gt_r_base_w` is NaN or infinite"),
    "qd_out_of_range": (2, "sensor field `qd` out of range"),
    "quat_norm": (2, "sensor field `gt_quat_base_w (norm)` out of range"),
    "joint_count": (3, "sensor field `n_joints` = 25: the model has 20 joints"),
    "stale_seq": (4, "repeats or goes back"),
    "seq_gap": (5, "skips ticks"),
    "joint_limit": (6, "joint 3 at"),
    "tilted": (7, "robot fallen: base tilt"),
    "com_drop": (8, "robot fallen: CoM"),
    "plant_missing": (10, "plant missing"),
}


def standing_state():
    """SensorBlock (seq 0, HELLO) of the real plant's direct hand-over (the pybullet engine placed
    in the crouch, not stepped; ideal sensors), plus the joint limits."""
    import numpy as np

    from . import robot
    from .engine import EngineSetup, make_engine
    from .plant import crouch_posture
    from .sensing import Sensing, ideal_sensor_model

    facts = robot.facts()
    e = make_engine("pybullet", EngineSetup(robot=robot.DEFAULT, facts=facts))
    try:
        e.settle(crouch_posture(e.names, "flat"), 0.0, "stand")
        s = T.SensorBlock()
        Sensing(ideal_sensor_model(e.nj), e.vel_limit, facts.gravity_w()).fill(
            s, e.truth(), 0, 0.0, T.SENSOR_FLAG_HELLO, np.zeros(e.nj), 0, 0)
        return s, [float(x) for x in e.lower], [float(x) for x in e.upper]
    finally:
        e.close()


def inject(s, fault, upper):
    """Applies `fault` to the sample `s` in place (values only; seq faults are the caller's)."""
    if fault == "nan_q":
        s.q.v[3] = math.nan
    elif fault == "inf_base":
        s.gt_r_base_w.v[2] = math.inf
    elif fault == "qd_out_of_range":
        s.qd.v[5] = 1.0e3
    elif fault == "quat_norm":
        s.gt_quat_base_w.xyzw[:] = [0.0, 0.0, 0.0, 2.0]
    elif fault == "joint_count":
        s.n_joints = 25
    elif fault == "joint_limit":
        s.q.v[3] = upper[3] + 0.2
    elif fault == "tilted":
        a = math.radians(45.0) / 2
        s.gt_quat_base_w.xyzw[:] = [math.sin(a), 0.0, 0.0, math.cos(a)]
        s.imu_quat_w.xyzw[:] = [math.sin(a), 0.0, 0.0, math.cos(a)]
    elif fault == "com_drop":
        s.gt_r_base_w.v[2] -= 0.12


class Script:
    def __init__(self, link, good, args):
        self.link, self.good, self.args = link, good, args
        self.cmd = T.CommandBlock()
        self.answers = []  # (sent seq, answer seq, mode, status, kd[0], flags)
        self.error = None

    def sample(self, seq, fault=None):
        s = T.SensorBlock.from_buffer_copy(bytes(self.good))
        s.seq, s.t_sim, s.flags = seq, max(seq - 1, 0) * 1e-3, 0
        if fault:
            inject(s, fault, self.upper)
        return s

    def exchange(self, s, timeout=None):
        """Sends `s`, waits for the command with its seq (or a shutdown); returns it or None."""
        self.link.send(s)
        t0 = time.perf_counter()
        timeout = self.args.answer_timeout if timeout is None else timeout
        while True:
            left = timeout - (time.perf_counter() - t0)
            if left <= 0 or not self.link.wait_one(self.cmd, left):
                return None
            c = self.cmd
            if c.flags & T.CMD_FLAG_SHUTDOWN or c.seq == s.seq:
                rec = (s.seq, c.seq, c.mode, c.status, c.kd.v[0], c.flags)
                if not c.flags & T.CMD_FLAG_SHUTDOWN:
                    self.answers.append(rec)
                return c

    def fail(self, msg):
        if self.error is None:
            self.error = msg
        return False

    def expect(self, c, seq, mode, status, kd=None):
        if c is None:
            return self.fail(f"no answer to seq {seq} within {self.args.answer_timeout} s")
        if c.flags & T.CMD_FLAG_SHUTDOWN:
            return self.fail(f"daemon shut down instead of answering seq {seq}")
        if c.mode != mode or c.status != status:
            return self.fail(f"seq {seq}: mode {c.mode} status {c.status}, expected mode {mode} status {status}")
        n = self.good.n_joints
        if c.n_joints != n:
            return self.fail(f"seq {seq}: command n_joints {c.n_joints}, the plant's robot has {n}")
        if kd is not None and any(abs(k - kd) > 1e-12 for k in T.joints(c.kd, n)):
            return self.fail(f"seq {seq}: kd {c.kd.v[0]}, expected {kd}")
        if any(x != 0.0 for v in (c.tau, c.kd, c.kp, c.q_ref) for x in v.v[n:]):
            return self.fail(f"seq {seq}: joint values past n_joints = {n} are not zero")
        return True


def _run_until_shutdown(sc, link, args, result, seq):
    """`run`: good samples until the daemon's shutdown flag (or max_ticks); then the answers'
    modes are checked."""
    torque = T.MODE_TORQUE
    while sc.error is None and seq < args.max_ticks:
        seq += 1
        c = sc.exchange(sc.sample(seq))
        if c is None:
            sc.fail(f"no answer to seq {seq}")
        elif c.flags & T.CMD_FLAG_SHUTDOWN:
            result["shutdown_seq"] = seq
            break
    result["ticks"] = seq
    modes = [a[2] for a in sc.answers]
    by_daemon = "shutdown_seq" in result  # else: max_ticks reached, we shut down
    if not by_daemon:
        modes = modes + [T.MODE_DAMPING]
    if sc.error is None and (not modes or modes[-1] != T.MODE_DAMPING):
        sc.fail(f"last answer mode {modes[-1] if modes else None}, expected the safe damping command")
    elif sc.error is None and any(m != torque for m in modes[:-1]):
        sc.fail("a nominal tick was not answered with MODE_TORQUE")
    elif sc.error is None:
        seqs = [a[0] for a in sc.answers]
        if seqs != list(range(1, len(seqs) + 1)):
            sc.fail("answers are not one per seq in order")
    result["final_kd"] = sc.answers[-1][4] if sc.answers else None
    return seq


def _go_silent(sc, link, args, result, seq, code):
    """`plant_missing`: silent; the daemon must notice within its sample timeout and send a safe
    command with the fault's status, then its shutdown flag."""
    t0 = time.perf_counter()
    got_safe = shut = False
    c = sc.cmd
    while time.perf_counter() - t0 < args.answer_timeout and not shut:
        if not link.wait_one(c, 0.1):
            continue
        if c.flags & T.CMD_FLAG_SHUTDOWN:
            shut = True
        elif c.mode == T.MODE_DAMPING and c.status == code and c.seq == seq + 1:
            got_safe = True
            result["missing_after_s"] = time.perf_counter() - t0
    if not got_safe:
        sc.fail("no damping command with status 10 after the plant went silent")
    elif not shut:
        sc.fail("no shutdown flag after the plant went silent")
    return seq


def _inject_fault(sc, args, result, seq, code):
    """A value or seq fault at the next tick, then the damping answers it must get."""
    if args.fault == "stale_seq":
        fault_seq, s = seq, sc.sample(seq)
    elif args.fault == "seq_gap":
        seq += 3
        fault_seq, s = seq, sc.sample(seq)
    else:
        seq += 1
        fault_seq, s = seq, sc.sample(seq, args.fault)
    result["fault_seq"] = fault_seq
    sc.expect(sc.exchange(s), fault_seq, T.MODE_DAMPING, code, args.safe_damping)
    persist = args.persist and args.fault not in ("stale_seq", "seq_gap")
    for k in range(2, args.after_ticks + 2):
        if sc.error:
            break
        seq += 1
        kd = args.safe_damping if k <= args.safe_damping_ms else 0.0
        s = sc.sample(seq, args.fault if persist else None)
        sc.expect(sc.exchange(s), seq, T.MODE_DAMPING, code, kd)
    return seq


def _script(sc, link, args, result):
    """The good ticks, then the fault's script; returns the last seq sent."""
    seq = 0
    for _ in range(args.good_ticks):
        seq += 1
        sc.expect(sc.exchange(sc.sample(seq)), seq, T.MODE_TORQUE, 0)
    if args.fault == "run":
        return _run_until_shutdown(sc, link, args, result, seq)
    if args.fault not in FAULTS:
        sc.fail(f"unknown fault {args.fault!r}")
        return seq
    if sc.error is not None:
        return seq
    code = FAULTS[args.fault][0]
    if args.fault == "plant_missing":
        return _go_silent(sc, link, args, result, seq, code)
    return _inject_fault(sc, args, result, seq, code)


def run(args):
    from .lockstep import PlantLink

    good, _lower, upper = standing_state()
    result = {"fault": args.fault, "ok": False, "error": None, "answers": 0, "exit": 0}
    link = PlantLink(args.instance, "listener", node_name="dcmwalk-fake-plant")
    try:
        print("fake_plant: waiting for the controller", file=sys.stderr, flush=True)
        if not link.handshake(good, args.handshake_timeout):
            result.update(error="no controller answered the handshake", exit=4)
            return result
        print("fake_plant: handshake done", file=sys.stderr, flush=True)
        sc = Script(link, good, args)
        sc.upper = upper
        seq = _script(sc, link, args, result)
        result["answers"] = len(sc.answers)
        result["interrupts"] = link.interrupts
        result["error"] = sc.error
        result["ok"] = sc.error is None
        result["exit"] = 0 if sc.error is None else 1
        if args.fault != "plant_missing" and "shutdown_seq" not in result:
            bye = T.SensorBlock()
            bye.seq, bye.flags = seq + 1, T.SENSOR_FLAG_SHUTDOWN
            link.send(bye)
        return result
    finally:
        link.close()


def build_parser():
    ap = argparse.ArgumentParser(prog="python -m dcmwalk_harness.fake_plant", description=__doc__.split("\n")[0])
    ap.add_argument("--instance", required=True)
    ap.add_argument("--fault", required=True, help=f"one of {sorted(FAULTS)} or 'run'")
    ap.add_argument("--good-ticks", type=int, default=20, help="nominal ticks before the fault")
    ap.add_argument("--after-ticks", type=int, default=80, help="ticks after the fault")
    ap.add_argument("--persist", action="store_true", help="keep the value fault in the later samples")
    ap.add_argument("--safe-damping", type=float, default=0.05, help="the daemon's safety.safe_damping")
    ap.add_argument("--safe-damping-ms", type=int, default=500, help="the daemon's safety.safe_damping_ms")
    ap.add_argument("--max-ticks", type=int, default=60000, help="run: stop after this many ticks")
    ap.add_argument("--answer-timeout", type=float, default=5.0, help="s to wait for each answer")
    ap.add_argument("--handshake-timeout", type=float, default=20.0)
    ap.add_argument("--json", help="write the result here too (always printed as RESULT {json})")
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    res = run(args)
    line = json.dumps(res)
    print("RESULT " + line, flush=True)
    if res["error"]:
        print(f"fake_plant: error: {res['error']}", file=sys.stderr, flush=True)
    if args.json:
        with open(args.json, "w") as f:
            f.write(line + "\n")
    return res["exit"]


if __name__ == "__main__":
    sys.exit(main())


# --- test support: the daemon binary and a child-process wrapper (used by harness/tests) ---------

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
def daemon_binary():
    """Path of dcmwalkd for the tests (binaries.test_daemon: `$DCMWALK_DAEMON`, else the `test`
    profile's target/debug/dcmwalkd, built once per process)."""
    from . import binaries

    return binaries.test_daemon()


class Child:
    """A child process with stdout/stderr in files; killed (SIGKILL) on close if still running."""

    def __init__(self, argv, log_dir, name, env=None):
        self.name = name
        self.out_path = os.path.join(log_dir, f"{name}.out")
        self.err_path = os.path.join(log_dir, f"{name}.err")
        full_env = dict(os.environ)
        full_env["PYTHONPATH"] = os.path.join(ROOT, "harness") + os.pathsep + full_env.get("PYTHONPATH", "")
        full_env.update(env or {})
        self.proc = subprocess.Popen(argv, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=open(self.out_path, "w"),
                                     stderr=open(self.err_path, "w"), env=full_env)

    def wait(self, timeout):
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.close()
            raise AssertionError(f"{self.name} did not exit within {timeout} s:\n{self.stderr()}")

    def wait_stderr(self, needle, timeout):
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < timeout:
            if needle in self.stderr():
                return True
            if self.proc.poll() is not None:
                return needle in self.stderr()
            time.sleep(0.02)
        return False

    def signal(self, sig):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)

    def stdout(self):
        with open(self.out_path) as f:
            return f.read()

    def stderr(self):
        with open(self.err_path) as f:
            return f.read()

    def json_line(self, prefix):
        """The last `PREFIX {json}` line of stdout as a dict (None when absent)."""
        lines = [ln for ln in self.stdout().splitlines() if ln.startswith(prefix + " ")]
        return json.loads(lines[-1][len(prefix) + 1:]) if lines else None

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
