"""An independent plant for the controller: Pinocchio's rigid-body dynamics (CRBA, NLE, frame
Jacobians and biases of the `pin` wheel, none of dcmwalk's own code) with rigid unilateral sole
contacts on the ground z = 0, in lockstep with `dcmwalkd` over iceoryx2 (same protocol as the
pybullet plant, ipc/README.md).

Dynamics each 1 ms tick, semi-implicit Euler (`pin.integrate`):

    M a + h = [0; τ] + Σ_k J_kᵀ F_k,    J_k a + J̇_k v = −K_d J_k v − K_p e_k   (k in contact)

`F_k` is the world-aligned wrench on the robot at sole frame k (conventions.md), `e_k` the
position/orientation drift of the sole from where it touched down. Contacts are unilateral: a
sole whose normal force comes out negative is released (solve again without it); a free sole at
or below z = 0 moving down touches down (a sole that touches and would pull in the same tick
stays free: a soft landing approaches the ground over a few ticks). No friction or CoP limit is imposed: the test checks
the wrenches the plant needed against the sole and μ instead.

`python -m dcmwalk_harness.pin_plant --instance X --scenario stand|flat|stairs --duration S
[--log FILE.npz]`; prints `SUMMARY {json}`. Exit codes as the pybullet plant: 0 done, 3 the
controller stopped answering, 4 handshake timeout, 5 the robot fell.
"""
import argparse
import json
import math
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np

from . import ipc_types as T
from . import robot as robot_description

DT = 1e-3
G = 9.81
K_P, K_D = 625.0, 50.0  # contact drift feedback [1/s², 1/s]
EXIT_OK, EXIT_PEER, EXIT_HANDSHAKE, EXIT_FELL = 0, 3, 4, 5
FEET = ("r_sole", "l_sole")


def urdf_joint_names(urdf):
    """Revolute joints in URDF file order (dcmwalk's joint order, docs/conventions.md)."""
    return [j.get("name") for j in ET.parse(urdf).getroot().iter("joint") if j.get("type") in ("revolute", "continuous")]


class PinPlant:
    """The robot as Pinocchio's free-flyer model with rigid unilateral sole contacts."""

    def __init__(self, urdf, posture="flat"):
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
        self.model.gravity.linear = np.array([0.0, 0.0, -G])
        self.data = self.model.createData()
        names = urdf_joint_names(urdf)
        if len(names) != T.NJ:
            raise RuntimeError(f"{urdf}: {len(names)} revolute joints, this plant runs HOAP-2's {T.NJ}")
        # dcmwalk joint k ↔ Pinocchio q index / v index
        self.iq = np.array([self.model.joints[self.model.getJointId(n)].idx_q for n in names])
        self.iv = np.array([self.model.joints[self.model.getJointId(n)].idx_v for n in names])
        self.fid = [self.model.getFrameId(f) for f in FEET]
        self.lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        nv = self.model.nv
        self.q = pin.neutral(self.model)
        self.q[self.iq] = robot_description.crouch_rad(names, posture)
        self.v = np.zeros(nv)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        z = np.mean([self.data.oMf[f].translation[2] for f in self.fid])
        self.q[2] -= z  # soles on z = 0, base upright
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.anchor = [self._pose(k) for k in range(2)]  # both soles in contact
        self.wrench = [np.zeros(6), np.zeros(6)]
        self.touchdowns = 0  # contact state changes from one tick to the next
        self.liftoffs = 0

    def _pose(self, k):
        m = self.data.oMf[self.fid[k]]
        return m.translation.copy(), m.rotation.copy()

    def state(self):
        """(q, qd in dcmwalk order, r_base_w, quat_base_w xyzw, v_base_w, omega_base_w)."""
        q, v = self.q, self.v
        rot = self.pin.Quaternion(q[3:7]).toRotationMatrix()
        return q[self.iq], v[self.iv], q[:3].copy(), q[3:7].copy(), rot @ v[:3], rot @ v[3:6]

    def _solve(self, tau_full, active):
        """KKT solve: (a, [F_k]) for the active contacts."""
        pin, model, data = self.pin, self.model, self.data
        nv = model.nv
        M = np.triu(data.M) + np.triu(data.M, 1).T
        n = nv + 6 * len(active)
        kkt = np.zeros((n, n))
        rhs = np.zeros(n)
        kkt[:nv, :nv] = M
        rhs[:nv] = tau_full - data.nle
        for i, k in enumerate(active):
            f = self.fid[k]
            J = pin.getFrameJacobian(model, data, f, self.lwa)
            gamma = pin.getFrameClassicalAcceleration(model, data, f, self.lwa).vector
            vel = pin.getFrameVelocity(model, data, f, self.lwa).vector
            p, R = self._pose(k)
            p0, R0 = self.anchor[k]
            e = np.concatenate([p - p0, pin.log3(R @ R0.T)])
            r = slice(nv + 6 * i, nv + 6 * i + 6)
            kkt[r, :nv] = J
            kkt[:nv, r] = -J.T
            rhs[r] = -gamma - K_D * vel - K_P * e
        sol = np.linalg.solve(kkt, rhs)
        return sol[:nv], [sol[nv + 6 * i: nv + 6 * i + 6] for i in range(len(active))]

    def step(self, tau):
        """One tick under joint torques `tau` (dcmwalk order)."""
        pin, model, data = self.pin, self.model, self.data
        q, v = self.q, self.v
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        before = self.contacts()
        for k in range(2):  # touch-down: a free sole at or below the ground, moving down
            if self.anchor[k] is None:
                p, R = self._pose(k)
                vz = pin.getFrameVelocity(model, data, self.fid[k], self.lwa).linear[2]
                if p[2] <= 0.0 and vz <= 0.0:
                    self.anchor[k] = (np.array([p[0], p[1], 0.0]), R)
        tau_full = np.zeros(model.nv)
        tau_full[self.iv] = tau
        while True:
            active = [k for k in range(2) if self.anchor[k] is not None]
            a, forces = self._solve(tau_full, active)
            pulled = [k for k, f in zip(active, forces) if f[2] < 0.0]
            if not pulled:
                break
            for k in pulled:  # unilateral: a sole that would pull the ground lets go
                self.anchor[k] = None
        after = self.contacts()
        self.touchdowns += sum(a > b for a, b in zip(after, before))
        self.liftoffs += sum(a < b for a, b in zip(after, before))
        self.wrench = [np.zeros(6), np.zeros(6)]
        for k, f in zip(active, forces):
            self.wrench[k] = f
        self.v = v + DT * a
        self.q = pin.integrate(model, q, DT * self.v)
        return a

    def contacts(self):
        return [int(self.anchor[k] is not None) for k in range(2)]


def fill(s, plant, seq, t, flags):
    q, qd, r_b, quat, v_b, w_b = plant.state()
    rot = plant.pin.Quaternion(quat).toRotationMatrix()
    s.seq, s.t_sim, s.flags, s.n_joints = seq, t, flags, len(q)
    T.set_joints(s.q, q)
    T.set_joints(s.qd, qd)
    s.imu_quat_w.xyzw[:] = quat.tolist()
    s.imu_omega_imu.v[:] = (rot.T @ w_b).tolist()
    s.wrench_r_sole_w.fm[:] = plant.wrench[0].tolist()
    s.wrench_l_sole_w.fm[:] = plant.wrench[1].tolist()
    s.contact_r, s.contact_l = plant.contacts()
    s.gt_r_base_w.v[:] = r_b.tolist()
    s.gt_quat_base_w.xyzw[:] = quat.tolist()
    s.gt_v_base_w.v[:] = v_b.tolist()
    s.gt_omega_base_w.v[:] = w_b.tolist()
    return qd, r_b, rot


def run(args):
    from .lockstep import PlantLink
    from .plant import command_torques

    urdf = args.urdf or robot_description.urdf_path()
    plant = PinPlant(urdf, "stairs" if args.scenario == "stairs" else "flat")
    summary = {"scenario": args.scenario, "ticks": 0, "answered": 0, "touchdowns": 0, "liftoffs": 0,
               "max_tilt_deg": 0.0, "controller_shutdown": False, "exit": EXIT_OK, "error": None,
               "mass": float(plant.pin.computeTotalMass(plant.model))}
    n_ticks = int(round(args.duration / DT))
    log = {k: np.zeros((n_ticks,) + sh) for k, sh in (
        ("t", ()), ("r_base_w", (3,)), ("wrench_r", (6,)), ("wrench_l", (6,)), ("contact", (2,)),
        ("a_base", (6,)), ("sole_r", (3,)), ("sole_l", (3,)), ("rot_sole", (2, 3, 3)))}
    link = PlantLink(args.instance, "listener", node_name="dcmwalk-pin-plant")
    s, c = T.SensorBlock(), T.CommandBlock()
    try:
        fill(s, plant, 0, 0.0, T.SENSOR_FLAG_HELLO)
        if not link.handshake(s, args.handshake_timeout, c):
            summary["exit"], summary["error"] = EXIT_HANDSHAKE, "no controller answered the handshake"
            return summary
        print(f"pin_plant: handshake done, instance {args.instance!r}", file=sys.stderr, flush=True)
        t_loop = time.perf_counter()
        for n in range(1, n_ticks + 1):
            t = (n - 1) * DT
            qd, r_b, rot = fill(s, plant, n, t, 0)
            link.send(s)
            got = False
            t_wait = time.perf_counter()
            while True:
                left = args.peer_timeout - (time.perf_counter() - t_wait)
                if left <= 0 or not link.wait_one(c, left):
                    break
                if c.flags & T.CMD_FLAG_SHUTDOWN:
                    summary["controller_shutdown"] = True
                    break
                if c.seq == n:
                    got = True
                    break
            if summary["controller_shutdown"]:
                break
            if not got:
                summary["exit"], summary["error"] = EXIT_PEER, f"controller did not answer seq {n}"
                return summary
            summary["answered"] += 1
            q = T.joints(s.q, s.n_joints)
            a = plant.step(command_torques(c, np.array(q), qd))
            i = n - 1
            log["t"][i] = t
            log["r_base_w"][i] = r_b
            # log row i: the wrenches that acted during tick seq n (the controller's command n)
            log["wrench_r"][i], log["wrench_l"][i] = plant.wrench
            log["contact"][i] = plant.contacts()
            log["a_base"][i] = a[:6]
            (log["sole_r"][i], log["rot_sole"][i, 0]), (log["sole_l"][i], log["rot_sole"][i, 1]) = plant._pose(0), plant._pose(1)
            summary["ticks"] = n
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, rot[2, 2]))))
            summary["max_tilt_deg"] = max(summary["max_tilt_deg"], tilt)
            if r_b[2] < 0.12 or tilt > 60.0:
                summary["exit"], summary["error"] = EXIT_FELL, f"robot fell at t = {t:.3f} s"
                break
        summary["wall_s"] = time.perf_counter() - t_loop
        summary["touchdowns"], summary["liftoffs"] = plant.touchdowns, plant.liftoffs
        return summary
    finally:
        if not summary["controller_shutdown"]:
            bye = T.SensorBlock()
            bye.seq, bye.flags = summary["ticks"] + 1, T.SENSOR_FLAG_SHUTDOWN
            try:
                link.send(bye)
            except Exception:
                pass
        link.close()
        if args.log:
            k = summary["ticks"]
            np.savez_compressed(args.log, **{key: v[:k] for key, v in log.items()})
        print("SUMMARY " + json.dumps(summary), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instance", required=True)
    ap.add_argument("--scenario", choices=("stand", "flat", "stairs"), default="stand",
                    help="initial crouch (stairs: the stairs posture; the ground stays flat)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s")
    ap.add_argument("--urdf", default=None, help="default: the robot description's URDF")
    ap.add_argument("--log", default=None, help="write the per-tick log (npz)")
    ap.add_argument("--handshake-timeout", type=float, default=60.0)
    ap.add_argument("--peer-timeout", type=float, default=10.0)
    args = ap.parse_args(argv)
    return run(args)["exit"]


if __name__ == "__main__":
    sys.exit(main())
