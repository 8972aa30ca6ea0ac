"""The robot double: a G1 behind PyPI cyclonedds as the robot and unitree_mujoco present it —
`rt/lowstate` published at the robot's rate (tick in ms, CRC), `rt/lowcmd` read before every
physics step and, when its CRC is right and its `mode_machine` is the robot's, applied with the
motor law τ = tau + kp(q_des − q) + kd(dq_des − dq) at every physics step, in real time
(`--lockstep`: a test mode in simulated time, waiting for each answer). A command with a
wrong CRC or `mode_machine` is counted and ignored (the robot's rule); the last valid command
is held (unitree_mujoco's behaviour). Before the first valid command the double holds its start
posture with its own PD (`--pre-hold-kp/kd`: Unitree's own controller, or a gantry, until the
bridge takes over; 0 = motors off).

Physics: an `engines` engine (the rotor engine for the fault tests, pybullet's G1; h-mujoco's
MuJoCo G1 plugs in with the same members). Faults for the tests (`--fault`, time windows in s):
`bad_crc:T0:T1[:EVERY]` (every EVERY-th state), `freeze_tick:T0:T1` (the tick stops advancing), `silence:T0:T1` (no lowstate),
`mode_machine:T0:V`. At the end (duration, SIGTERM/SIGINT) it writes `--log` (JSON: every
command received, counters, the truth) and prints `DOUBLE {json}`.

    python -m dcmwalk_harness.unitree.double --engine rotor --duration 5 --log /tmp/d.json
"""
import argparse
import json
import os
import signal
import sys
import time

import numpy as np

from . import fastwire as F, interface, idl


def parse_fault(s):
    kind, *rest = s.split(":")
    if kind == "bad_crc" and len(rest) in (2, 3):
        return kind, float(rest[0]), float(rest[1]), int(rest[2]) if len(rest) == 3 else 1
    if kind in ("freeze_tick", "silence") and len(rest) == 2:
        return kind, float(rest[0]), float(rest[1])
    if kind == "mode_machine" and len(rest) == 2:
        return kind, float(rest[0]), int(rest[1])
    raise argparse.ArgumentTypeError(f"--fault {s!r}: want bad_crc:T0:T1[:EVERY], "
                                     "freeze_tick|silence:T0:T1 or mode_machine:T0:VALUE")


def build_parser():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=interface.DEFAULT, help="models/g1_dds.toml")
    ap.add_argument("--engine", choices=("rotor", "pybullet", "mujoco"), default="rotor")
    ap.add_argument("--duration", type=float, default=5.0, help="s of real time")
    ap.add_argument("--rate-hz", type=float, default=None, help="default: the file's rate_hz")
    ap.add_argument("--physics-dt", type=float, default=0.001)
    ap.add_argument("--domain", type=int, default=None, help="default: the file's dds.domain")
    ap.add_argument("--mode-machine", type=int, default=5)
    ap.add_argument("--posture", choices=("crouch", "zero"), default="crouch",
                    help="start posture (the bridge starts only near the crouch)")
    ap.add_argument("--pre-hold-kp", type=float, default=300.0, help="rotor engine's pre-hold PD")
    ap.add_argument("--pre-hold-kd", type=float, default=5.0)
    ap.add_argument("--fault", type=parse_fault, action="append", default=[])
    ap.add_argument("--log", default=None, help="JSON log written at the end")
    ap.add_argument("--lockstep", action="store_true",
                    help="a test of the chain, not the robot: once commanded, wait (up to "
                         "--lockstep-timeout s) for a new valid lowcmd after each lowstate before "
                         "stepping; simulated time, not real time")
    ap.add_argument("--lockstep-delay", type=int, default=0,
                    help="lockstep: apply each command this many periods after the state it answers")
    ap.add_argument("--lockstep-timeout", type=float, default=2.0)
    return ap


class Double:
    """One robot double: the engine, its DDS ports, the command law, the log."""

    def __init__(self, args, cfg):
        from cyclonedds.core import Policy, Qos
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self.args, self.cfg = args, cfg
        self.names = interface.joint_names(cfg)
        self.motor = np.array([cfg["motors"][n] for n in self.names])
        crouch = interface.crouch_by_name(cfg)
        q0 = [crouch[n] if args.posture == "crouch" else 0.0 for n in self.names]
        self.period = 1.0 / (args.rate_hz or cfg["rate_hz"])
        self.substeps = max(1, round(self.period / args.physics_dt))
        self.engine = make_engine(args.engine, self.names, q0, self.period / self.substeps)
        domain = cfg["dds"]["domain"] if args.domain is None else args.domain
        self.dp = DomainParticipant(domain)
        t_state = Topic(self.dp, cfg["dds"]["lowstate_topic"], idl.LowState_)
        t_cmd = Topic(self.dp, cfg["dds"]["lowcmd_topic"], idl.LowCmd_)
        self.writer = DataWriter(self.dp, t_state, qos=Qos(Policy.Reliability.BestEffort,
                                                           Policy.History.KeepLast(1)))
        self.reader = DataReader(self.dp, t_cmd, qos=Qos(Policy.Reliability.BestEffort,
                                                         Policy.History.KeepLast(64)))
        self.flat = F.lowstate_flat(idl.zero_lowstate())
        self.mode_machine = args.mode_machine
        n = len(self.names)
        # Until the first valid command: the start posture held by the engine's own position
        # motors (pybullet) or by the double's PD.
        self.holding = hasattr(self.engine, "hold")
        if self.holding:
            self.engine.hold(np.array(q0))
            self.cmd = (np.zeros(n),) * 6
        else:
            self.cmd = (np.ones(n), np.array(q0), np.zeros(n), np.zeros(n),
                        np.full(n, args.pre_hold_kp), np.full(n, args.pre_hold_kd))
        self.pending = []
        self.log = {"cmds": [], "truth": [], "states_sent": 0, "applied": 0, "crc_corrupted": 0,
                    "rejected_crc": 0, "rejected_mode_machine": 0, "stopped_at": None}

    def fault(self, kind, t):
        """The active fault of `kind` at `t`: the new mode_machine, bad_crc's EVERY, True."""
        for f in self.args.fault:
            if f[0] == kind and kind == "mode_machine" and t >= f[1]:
                return f[2]
            if f[0] == kind and f[1] <= t < f[2]:
                return f[3] if kind == "bad_crc" else True
        return None

    def read_commands(self, t):
        from cyclonedds._clayer import ddspy_take
        from cyclonedds.core import InstanceState, SampleState, ViewState

        mask = SampleState.Any | ViewState.Any | InstanceState.Any
        ret = ddspy_take(self.reader._ref, mask, 64)
        for data, info in ([] if isinstance(ret, int) else ret):
            if not info.valid_data:
                continue
            flat, crc_ok = F.lowcmd_from_payload(data)
            rec = {"t": t, "crc_ok": crc_ok, "mode_pr": flat[0], "mode_machine": flat[1]}
            for k, name in enumerate(("mode", "q", "dq", "tau", "kp", "kd")):
                rec[name] = [flat[F.CMD_MOTOR0 + F.CMD_MOTOR_LEN * m + k] for m in self.motor]
            self.log["cmds"].append(rec)
            rec["applied"] = False
            if not crc_ok:
                self.log["rejected_crc"] += 1
            elif rec["mode_machine"] != self.mode_machine:
                self.log["rejected_mode_machine"] += 1
            else:
                rec["applied"] = True
                self.log["applied"] += 1
                if self.holding:
                    self.engine.release()
                    self.holding = False
                cmd = tuple(np.array(rec[k], dtype=float) for k in ("mode", "q", "dq", "tau", "kp", "kd"))
                self.pending.append(cmd)
                # Lockstep's delay line: the command of `--lockstep-delay` periods ago.
                if len(self.pending) > (self.args.lockstep_delay if self.args.lockstep else 0):
                    self.cmd = self.pending.pop(0)

    def torque(self, q, dq):
        mode, q_des, dq_des, tau, kp, kd = self.cmd
        return (mode > 0) * (tau + kp * (q_des - q) + kd * (dq_des - dq))

    def publish(self, t, tick):
        from cyclonedds._clayer import ddspy_write

        f = self.flat
        f[F.ST_TICK], f[F.ST_MODE_MACHINE] = tick, self.mode_machine
        q, dq = self.engine.joint_state()
        quat, gyro, acc = self.engine.imu()
        f[F.ST_IMU:F.ST_IMU + 10] = [float(x) for x in (*quat, *gyro, *acc)]
        tau = self.torque(q, dq)
        for k, m in enumerate(self.motor):
            i = F.ST_MOTOR0 + F.ST_MOTOR_LEN * m
            f[i], f[i + 1], f[i + 2], f[i + 4] = 1, float(q[k]), float(dq[k]), float(tau[k])
        payload = F.seal_lowstate(f)
        every = self.fault("bad_crc", t)
        if every and self.log["states_sent"] % every == 0:
            payload = payload[:-4] + bytes([payload[-4] ^ 1]) + payload[-3:]
            self.log["crc_corrupted"] += 1
        ddspy_write(self.writer._ref, payload)
        self.log["states_sent"] += 1

    def step(self):
        """One physics step under the command held now."""
        q, dq = self.engine.joint_state()
        self.engine.step(self.torque(q, dq))

    def wait_command(self, t):
        """Lockstep: reads lowcmds until a new valid one came (or the timeout), once commanded."""
        n0 = self.log["applied"]
        if not self.args.lockstep or n0 == 0:
            return
        t_end = time.monotonic() + self.args.lockstep_timeout
        while self.log["applied"] == n0 and time.monotonic() < t_end:
            time.sleep(5e-5)
            self.read_commands(t)

    def run(self, stop):
        """Every physics step (`--physics-dt`) in real time: the newest lowcmd read, one step;
        every `substeps`-th a lowstate (unitree_mujoco's: the physics applies the latest command
        at each of its steps, the state goes out at the robot's rate)."""
        tick, k = 0, 0
        dt = self.period / self.substeps
        print("DOUBLE-READY", flush=True)  # t = 0 of the log (launchers wait for this line)
        self.t0 = time.monotonic()
        self.log["t0_wall"] = time.time()
        while not stop["flag"]:
            t = time.monotonic() - self.t0
            if t >= self.args.duration:
                break
            mm = self.fault("mode_machine", t)
            if mm is not None:
                self.mode_machine = mm
            self.read_commands(t)
            self.step()
            k += 1
            if k % self.substeps == 0:
                tick = self.advance(tick, t)
                self.period_end(t, tick, k // self.substeps)
            if self.args.lockstep and self.log["applied"] > 0:
                continue
            delay = self.t0 + k * dt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.1:
                k = int((time.monotonic() - self.t0) / dt)  # fell behind: skip

    def advance(self, tick, t):
        """The lowstate tick (ms) after one period, unless frozen by a fault."""
        return tick if self.fault("freeze_tick", t) else (tick + round(self.period * 1000)) % (1 << 32)

    def period_end(self, t, tick, n):
        """The lowstate (and, in lockstep, the wait for its answer); the truth every 50 periods."""
        if not self.fault("silence", t):
            self.publish(t, tick)
            self.wait_command(t)
        if n % 50 == 1:  # the engine's time `t` and the log's (wall) time `t_log`
            self.log["truth"].append({"t_log": t, **self.engine.truth()})


def make_engine(name, names, q0, dt):
    from . import engines

    if name == "pybullet":
        return engines.PybulletEngine(names, q0, dt=dt)
    if name == "mujoco":
        return engines.MujocoDoubleEngine(names, q0, dt=dt)
    return engines.RotorEngine(names, q0, dt=dt)


def main(argv=None):
    args = build_parser().parse_args(argv)
    interface.set_cyclone_loopback()
    cfg = interface.load(args.config)
    stop = {"flag": False}

    def on_signal(*_):
        stop["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    d = Double(args, cfg)
    d.run(stop)
    log = d.log
    summary = {k: log[k] for k in ("states_sent", "applied", "crc_corrupted", "rejected_crc",
                                   "rejected_mode_machine")}
    summary["cmds"] = len(log["cmds"])
    summary["truth_last"] = log["truth"][-1] if log["truth"] else None
    if args.log:
        tmp = args.log + ".tmp"
        with open(tmp, "w") as f:
            json.dump({"names": d.names, "mass_kg": d.engine.mass_kg, **log}, f)
        os.replace(tmp, args.log)
    print("DOUBLE " + json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
