"""`harness/steer`: send step commands to a running dcmwalkd (docs/walking.md "Steering").

    harness/steer --instance X append  --step left,0.10,0.039,0,0 --step right,0.15,-0.039,0,0
    harness/steer --instance X override --step right,0.05,-0.039,0,0 [--t-step 0.6 ...]
    harness/steer --instance X stop
    harness/steer --instance X velocity 0.05 0 0.1      # v_x [m/s], v_y [m/s], yaw rate [rad/s]
    harness/steer --instance X status
    harness/steer --instance X run [--engine pybullet] [--walk stand] [--duration 60]

`run` starts a daemon and a plant on instance X (the release binaries, built first; the plant
at real-time pace, `--engine` its physics) and waits for them: steer it from another shell.

A footstep is `side,x,y,z,yaw_deg` in world coordinates (the sole frame; `dcmwalk plan --json`
prints the planned ones). Each command publishes one `StepCommandBlock` on
dcmwalk/<instance>/steps and then follows the telemetry (dcmwalk/<instance>/telemetry) until the
daemon reports it pending, applied or refused (with the reason). `seq` defaults to the wall
clock in ns (strictly increasing across invocations, as the daemon requires).
"""
import argparse
import ctypes
import math
import os
import sys
import time

from . import ipc_types as T
from .engine import DEFAULT_ENGINE, ENGINES
from .lockstep import _block_service, _iox

MODES = {"append": T.STEP_MODE_APPEND, "override": T.STEP_MODE_OVERRIDE, "stop": T.STEP_MODE_STOP,
         "velocity": T.STEP_MODE_VELOCITY}
SIDES = {"left": T.STEP_SIDE_LEFT, "right": T.STEP_SIDE_RIGHT}
STATES = {T.STEER_NONE: "none", T.STEER_PENDING: "pending", T.STEER_APPLIED: "applied",
          T.STEER_REFUSED: "refused"}


def block(mode, seq, footsteps=(), velocity=(0.0, 0.0, 0.0), version=T.STEP_COMMAND_VERSION):
    """A StepCommandBlock. `footsteps`: dicts with side ('left'/'right' or the code), x, y, z, yaw
    (rad), optional t_step, t_ds, swing_height (absent = the walk's default)."""
    b = T.StepCommandBlock()
    b.seq, b.version, b.mode, b.n_steps = seq, version, MODES.get(mode, mode), len(footsteps)
    for i in range(T.STEPS_MAX):
        b.t_step.v[i] = b.t_ds.v[i] = b.swing_height.v[i] = math.nan
    for i, f in enumerate(footsteps):
        b.side.v[i] = SIDES.get(f["side"], f["side"])
        b.x.v[i], b.y.v[i], b.z.v[i] = f["x"], f["y"], f.get("z", 0.0)
        b.yaw.v[i] = f.get("yaw", 0.0)
        for k in ("t_step", "t_ds", "swing_height"):
            if f.get(k) is not None:
                getattr(b, k).v[i] = f[k]
    b.v_x, b.v_y, b.yaw_rate = velocity
    return b


class Steer:
    """Publisher on the steps service and subscriber on the telemetry of one daemon instance
    (keep it in function scope: iceoryx2 objects at module level leak shared memory)."""

    def __init__(self, instance=T.DEFAULT_INSTANCE, node_name="dcmwalk-steer"):
        self.iox = iox = _iox()
        self.names = T.service_names(instance)
        self.node = iox.NodeBuilder.new().name(iox.NodeName.new(node_name)).create(iox.ServiceType.Ipc)
        self.pub = _block_service(iox, self.node, self.names["steps"], T.StepCommandBlock).publisher_builder().create()
        svc = _block_service(iox, self.node, self.names["telemetry"], T.TelemetryBlock)
        self.sub = svc.subscriber_builder().buffer_size(T.SUBSCRIBER_BUFFER).create()
        self.last = None
        self._seq = time.time_ns()

    def next_seq(self):
        self._seq = max(self._seq + 1, time.time_ns())
        return self._seq

    def send(self, b):
        """Publishes `b`; returns its seq."""
        self.pub.send_copy(b)
        return b.seq

    def command(self, mode, footsteps=(), velocity=(0.0, 0.0, 0.0), seq=None, version=T.STEP_COMMAND_VERSION):
        return self.send(block(mode, self.next_seq() if seq is None else seq, footsteps, velocity, version))

    def poll(self):
        """The newest TelemetryBlock received so far (None before the first)."""
        while True:
            s = self.sub.receive()
            if s is None:
                return self.last
            b = T.TelemetryBlock()
            ctypes.memmove(ctypes.addressof(b), s.payload_ptr, ctypes.sizeof(b))
            s.delete()
            self.last = b

    def wait(self, pred, timeout_s=30.0, alive=lambda: True):
        """Polls the telemetry until `pred(block)`; returns that block, or None on timeout or when
        `alive()` turns false."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s and alive():
            b = self.poll()
            if b is not None and pred(b):
                return b
            time.sleep(0.0005)
        return None

    def outcome(self, seq, timeout_s=10.0):
        """The telemetry block that reports command `seq` pending, applied or refused."""
        return self.wait(lambda b: b.steer_seq == seq and b.steer_state != T.STEER_NONE, timeout_s)


def describe(b):
    if b is None:
        return "no telemetry"
    s = f"seq {b.steer_seq}: {STATES.get(b.steer_state, b.steer_state)}"
    if b.steer_state == T.STEER_REFUSED:
        s += f" ({T.STEP_REFUSED_NAME.get(b.steer_reason, b.steer_reason)}"
        s += f", footstep {b.steer_index})" if b.steer_index else ")"
    s += f"; footsteps started {b.step_started}, completed {b.step_completed}, planned {b.steps_planned}"
    if b.step_completed:
        s += " (last landing {:.4f} {:.4f} {:.4f} m)".format(*b.landing_w.v)
    return s


def parse_step(text):
    w = text.split(",")
    if len(w) != 5 or w[0] not in SIDES:
        raise argparse.ArgumentTypeError(f"footstep {text!r}: want side,x,y,z,yaw_deg (side left|right)")
    x, y, z, yaw = (float(v) for v in w[1:])
    return {"side": w[0], "x": x, "y": y, "z": z, "yaw": math.radians(yaw)}


def run_walk(a):
    """`run`: the daemon and the real-time plant on `a.instance` until the walk's duration;
    exit 0 when both ended cleanly, 1 otherwise, 2 when the walk was refused."""
    from . import walk as W
    from .scenarios import PlanError, load_plan

    W.build_binaries(quiet=True)
    try:
        plan = load_plan(a.walk)
    except (PlanError, FileNotFoundError) as e:
        print(f"harness/steer: {e}", file=sys.stderr)
        return 2
    out = a.out or os.path.join(W.ROOT, "out", f"steer-{a.instance}")
    os.makedirs(out, exist_ok=True)
    print(f"steer: {a.walk} on instance {a.instance!r} ({a.engine}), {a.duration:g} s; telemetry in {out}",
          file=sys.stderr, flush=True)
    pe, ps, de, ds, _ = W.run_processes(a.walk, out, duration=a.duration, instance=a.instance, progress=False,
                                        plant_args=["--realtime", "--sensors", a.sensors], plan=plan,
                                        engine=a.engine, timeout_s=60.0 + 2.0 * a.duration)
    print(f"plant: exit {pe}, end {(ps or {}).get('end')}; daemon: exit {de}, {(ds or {}).get('exit')}")
    return 0 if pe == 0 and de == 0 else 1


def build_parser():
    ap = argparse.ArgumentParser(prog="harness/steer", description=__doc__.split("\n")[0])
    ap.add_argument("--instance", default=T.DEFAULT_INSTANCE)
    ap.add_argument("--timeout", type=float, default=10.0, help="wait for the outcome this long [s]")
    sp = ap.add_subparsers(dest="cmd", required=True)
    for m in ("append", "override"):
        p = sp.add_parser(m)
        p.add_argument("--step", type=parse_step, action="append", required=True, help="side,x,y,z,yaw_deg")
        p.add_argument("--t-step", type=float, help="step period of every footstep [s] (default: the walk's)")
        p.add_argument("--t-ds", type=float, help="double support of every footstep [s]")
        p.add_argument("--swing-height", type=float, help="swing apex of every footstep [m]")
    sp.add_parser("stop")
    v = sp.add_parser("velocity")
    v.add_argument("v_x", type=float)
    v.add_argument("v_y", type=float)
    v.add_argument("yaw_rate", type=float)
    sp.add_parser("status")
    r = sp.add_parser("run", help="start a daemon and a real-time plant on --instance")
    r.add_argument("--engine", choices=sorted(ENGINES), default=DEFAULT_ENGINE, help="the plant's physics engine")
    r.add_argument("--walk", default="stand", help="preset (stand, flat, stairs) or a [walk] TOML file")
    r.add_argument("--duration", type=float, default=60.0, help="simulated (= wall) seconds")
    r.add_argument("--sensors", choices=("realistic", "ideal"), default="realistic")
    r.add_argument("--out", help="telemetry folder (default out/steer-INSTANCE)")
    return ap


def main(argv=None):
    a = build_parser().parse_args(argv)
    if a.cmd == "run":
        return run_walk(a)
    st = Steer(a.instance)
    if a.cmd == "status":
        b = st.wait(lambda b: True, a.timeout)
        print(describe(b))
        return 0 if b is not None else 1
    steps, vel = (), (0.0, 0.0, 0.0)
    if a.cmd in ("append", "override"):
        steps = [dict(f, t_step=a.t_step, t_ds=a.t_ds, swing_height=a.swing_height) for f in a.step]
    if a.cmd == "velocity":
        vel = (a.v_x, a.v_y, a.yaw_rate)
    seq = st.command(a.cmd, steps, vel)
    b = st.outcome(seq, a.timeout)
    print(describe(b))
    if b is None:
        return 1
    return 2 if b.steer_state == T.STEER_REFUSED else 0


if __name__ == "__main__":
    sys.exit(main())
