"""A scripted controller in dcmwalkd's place for the bridge's tests (free-running, like the
daemon): answers the hello, then each new sensor block with a MODE_HOLD command holding the
first posture it saw (kp, kd) plus a known feed-forward τ_j = 0.01 (j + 1) in joint order, so a
test can check the joint → motor mapping at the robot double. `--stop-after S`: stops
answering (alive, a stalled daemon). Prints `FAKECTRL {json}` (answers, the first sensor
block's q, its wrenches) at the end.
"""
import argparse
import json
import sys
import time

from .. import ipc_types as T
from ..lockstep import ControllerLink, LinkTerminated

N = 29
KP, KD = 40.0, 1.0


def tau_ff(j):
    return 0.01 * (j + 1)


def answer(link, s, q_hold):
    c = T.CommandBlock()
    c.seq, c.mode, c.n_joints = s.seq, T.MODE_HOLD, N
    T.set_joints(c.tau, [tau_ff(j) for j in range(N)])
    T.set_joints(c.q_ref, q_hold)
    T.set_joints(c.kp, [KP] * N)
    T.set_joints(c.kd, [KD] * N)
    link.send(c)


def run(args):
    out = {"answers": 0, "hellos": 0, "first_q": None, "first_wrench_z": None, "last_seq": 0,
           "stopped_wall": None}
    s = T.SensorBlock()
    q_hold = None
    t0 = time.monotonic()
    with ControllerLink(instance=args.instance, node_name="g1bridge-fakectrl") as link:
        try:
            while time.monotonic() - t0 < args.duration:
                if not link.wait_one(s, 0.05):
                    continue
                if s.flags & T.SENSOR_FLAG_HELLO:
                    hello = T.CommandBlock()
                    hello.flags = T.CMD_FLAG_HELLO
                    link.send(hello)
                    out["hellos"] += 1
                    continue
                if q_hold is None:
                    q_hold = T.joints(s.q, N)
                    out["first_q"] = list(q_hold)
                    out["first_wrench_z"] = [s.wrench_r_sole_w.fm[2], s.wrench_l_sole_w.fm[2]]
                if args.stop_after is not None and time.monotonic() - t0 > args.stop_after:
                    if out["stopped_wall"] is None:
                        out["stopped_wall"] = time.time()
                    continue
                if s.seq > out["last_seq"]:
                    answer(link, s, q_hold)
                    out["answers"] += 1
                    out["last_seq"] = s.seq
        except LinkTerminated:
            pass
    print("FAKECTRL " + json.dumps(out), flush=True)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", required=True)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--stop-after", type=float, default=None)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
