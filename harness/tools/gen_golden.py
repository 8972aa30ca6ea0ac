#!/usr/bin/env python3
"""Pinocchio golden values for the Rust rigid-body layer (tests/integration/rbd_golden.rs).

Loads models/hoap2.urdf with a free flyer, draws seeded random states and writes
tests/fixtures/golden_hoap2.json with every quantity converted to OUR conventions
(docs/conventions.md): joint order = URDF revolute order, qd = [v_B; omega_B; theta_dot]
world-aligned, spatial vectors [linear; angular] world-aligned at the frame origin.

Conversions (R = base rotation, S = diag(R, R, E)):
  v_pin = S^T qd;   M = S M_pin S^T;   tau = S tau_pin;   J = J_pin S^T
  vdot_pin = [R^T vdot_B - (R^T w_B) x (R^T v_B); R^T wdot_B; theta_ddot]
Pinocchio's q stores the base quaternion as (x, y, z, w).

Usage: python harness/tools/gen_golden.py [--urdf models/hoap2.urdf | --robot models/g1.toml]
       [--out FILE] [--n 20] [--seed 1]
The committed fixtures: the defaults (tests/fixtures/golden_hoap2.json) and
  --urdf models/hoap2_25.urdf --out tests/fixtures/golden_hoap2_25.json --n 3 --seed 2
With --robot (a robot description, docs/robots.md) the URDF is the description's (package://
resolved in the installed example-robot-data), its extra frames are added to the Pinocchio model,
the frames compared are its feet and hands and the wrenches act at its feet; the fixture names
the description and the package directories. tests/integration/rbd_golden_robots.rs runs this at test time
for G1, Talos and Bolt (no committed fixture).
"""
import argparse
import json
import os
import xml.etree.ElementTree as ET

import sys

import numpy as np
import pinocchio as pin

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
URDF = os.path.join(ROOT, "models", "hoap2.urdf")
OUT = os.path.join(ROOT, "tests", "fixtures", "golden_hoap2.json")
FRAMES = ["r_sole", "l_sole", "r_hand_ee", "l_hand_ee"]
WRENCH_FRAMES = ["r_sole", "l_sole"]


def urdf_joints(path):
    """Revolute joints in file order with limits (our joint order)."""
    out = []
    for j in ET.parse(path).getroot().findall("joint"):
        if j.get("type") in ("revolute", "continuous"):
            lim = j.find("limit")
            out.append((j.get("name"), float(lim.get("lower")), float(lim.get("upper"))))
    return out


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rnd(x):
    """Round to 12 significant digits (compact JSON, far below the 1e-9 test tolerance)."""
    a = np.asarray(x, dtype=float)
    return [float(f"{v:.12g}") for v in a.ravel(order="C")]


def random_rotation(rng):
    """Uniform random rotation, at least 60 deg from the identity."""
    while True:
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        if 2 * np.arccos(min(1.0, abs(q[3]))) > np.radians(60):
            return q  # (x, y, z, w)


def parse_args():
    ap = argparse.ArgumentParser()
    ap.add_argument("--urdf", default=None)
    ap.add_argument("--robot", default=None, help="robot description (models/<robot>.toml)")
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    if args.robot is not None and args.urdf is not None:
        ap.error("give --urdf or --robot, not both")
    return args


def load_model(args):
    """(model, frames compared, wrench frames, description or None, robot module or None)."""
    frames_cmp, wrench_frames, description, robot = FRAMES, WRENCH_FRAMES, None, None
    if args.robot is not None:
        sys.path.insert(0, os.path.join(ROOT, "harness"))
        from dcmwalk_harness import robot

        description = robot.load(args.robot)
        args.urdf = robot.urdf_path(args.robot)
        ee = description["end_effectors"]
        frames_cmp, wrench_frames = ee["feet"] + ee["hands"], ee["feet"]
    elif args.urdf is None:
        args.urdf = URDF
    model = pin.buildModelFromUrdf(args.urdf, pin.JointModelFreeFlyer())
    for f in (description or {}).get("extra_frames", []):
        pid = model.getFrameId(f["parent"])
        assert pid < len(model.frames), f"extra frame parent {f['parent']} not in the URDF"
        pf = model.frames[pid]
        r, p_, y = np.radians(f.get("rpy_deg", [0.0, 0.0, 0.0]))
        local = pin.SE3(pin.rpy.rpyToMatrix(r, p_, y), np.array(f["xyz_m"], dtype=float))
        model.addFrame(pin.Frame(f["name"], pf.parentJoint, pid, pf.placement * local, pin.FrameType.OP_FRAME))
    return model, frames_cmp, wrench_frames, description, robot


class Golden:
    """The model and the index maps between Pinocchio's ordering and ours."""

    def __init__(self, model, joints, frames_cmp, wrench_frames):
        self.model, self.data, self.joints = model, model.createData(), joints
        self.frames_cmp, self.wrench_frames = frames_cmp, wrench_frames
        self.nj, self.nv = len(joints), model.nv
        assert self.nv == self.nj + 6
        # Our joint k -> Pinocchio q / v index.
        self.iq = [model.joints[model.getJointId(n)].idx_q for n, _, _ in joints]
        self.iv = [model.joints[model.getJointId(n)].idx_v for n, _, _ in joints]
        # P maps Pinocchio v-ordering to ours: x_ours = P x_pin (base rows unchanged).
        self.P = np.zeros((self.nv, self.nv))
        self.P[:6, :6] = np.eye(6)
        for k, i in enumerate(self.iv):
            self.P[6 + k, i] = 1.0
        self.fids = {f: model.getFrameId(f) for f in frames_cmp}
        assert all(i < len(model.frames) for i in self.fids.values()), self.fids
        self.mass = sum(model.inertias[i].mass for i in range(1, model.njoints))

    def sample(self, rng):
        """A seeded random state (inputs rounded first, so the stored state is the one evaluated)."""
        quat = np.array(rnd(random_rotation(rng)))
        quat /= np.linalg.norm(quat)
        st = {"quat": quat, "r_b": np.array(rnd(rng.uniform(-0.5, 0.5, 3) + np.array([0, 0, 0.25])))}
        st["theta"] = np.array(rnd([rng.uniform(lo, hi) for _, lo, hi in self.joints]))
        st["v_b"], st["w_b"] = np.array(rnd(rng.normal(0, 0.5, 3))), np.array(rnd(rng.normal(0, 1.5, 3)))
        st["theta_dot"] = np.array(rnd(rng.uniform(-3, 3, self.nj)))
        st["qdd"] = np.array(rnd(np.concatenate([rng.normal(0, 2, 3), rng.normal(0, 5, 3),
                                                 rng.normal(0, 20, self.nj)])))
        st["wrenches"] = {f: np.array(rnd(np.concatenate([rng.normal(0, 20, 3), rng.normal(0, 1, 3)])))
                          for f in self.wrench_frames}
        return st

    def set_state(self, st):
        """Pinocchio's q, v and the conversions of this state (docstring of the module)."""
        R = pin.Quaternion(st["quat"][3], st["quat"][0], st["quat"][1], st["quat"][2]).toRotationMatrix()
        q = np.zeros(self.model.nq)
        q[:3], q[3:7], q[self.iq] = st["r_b"], st["quat"], st["theta"]
        v = np.zeros(self.nv)
        v[:3], v[3:6], v[self.iv] = R.T @ st["v_b"], R.T @ st["w_b"], st["theta_dot"]
        # Our generalized force from Pinocchio's: tau_ours = P S_pin tau_pin (S in pin ordering).
        Sv = np.eye(self.nv)
        Sv[:3, :3] = R
        Sv[3:6, 3:6] = R
        self.R, self.q, self.v, self.st = R, q, v, st
        self.conv_f = self.P @ Sv  # tau_ours = conv_f tau_pin
        self.conv_j = Sv.T @ self.P.T  # J_ours = J_pin conv_j (since v_pin = Sv^T P^T qd)
        self.a0 = self.vdot_pin(np.zeros(self.nv))

    def vdot_pin(self, qdd_ours):
        R, st = self.R, self.st
        a = np.zeros(self.nv)
        a[:3] = R.T @ qdd_ours[:3] - np.cross(R.T @ st["w_b"], R.T @ st["v_b"])
        a[3:6] = R.T @ qdd_ours[3:6]
        a[self.iv] = qdd_ours[6:]
        return a

    def kinematics(self):
        pin.forwardKinematics(self.model, self.data, self.q, self.v, self.a0)
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, self.q)

    def frames(self):
        model, data, st = self.model, self.data, self.st
        self.kinematics()
        out = {}
        for f in self.frames_cmp:
            fid = self.fids[f]
            M_f = data.oMf[fid]
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED) @ self.conv_j
            acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            qd = np.concatenate([st["v_b"], st["w_b"], st["theta_dot"]])
            assert np.allclose(J @ qd, vel.vector, atol=1e-12)
            out[f] = {
                "translation": rnd(M_f.translation),
                "rotation": rnd(M_f.rotation),  # row-major
                "velocity": rnd(vel.vector),
                "jacobian": rnd(J),
                "bias_acc": rnd(np.concatenate([acc.linear, acc.angular])),
            }
        return out

    def dynamics(self):
        """(M, tau, tau_ext, nle, gravity) in our conventions, checked against each other."""
        model, data, q, v, qdd = self.model, self.data, self.q, self.v, self.st["qdd"]
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        M = self.conv_f @ Mp @ self.conv_f.T
        tau = self.conv_f @ pin.rnea(model, data, q, v, self.vdot_pin(qdd))
        # External wrenches: world-aligned [f; m] at the frame origin -> local force at the joint.
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        tau_check = tau.copy()
        self.kinematics()
        for f, w in self.st["wrenches"].items():
            fid = self.fids[f]
            jid = model.frames[fid].parentJoint
            oMi = data.oMi[jid]
            p_f = data.oMf[fid].translation
            m_j = w[3:] + np.cross(p_f - oMi.translation, w[:3])
            fext[jid] = fext[jid] + pin.Force(oMi.rotation.T @ w[:3], oMi.rotation.T @ m_j)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED) @ self.conv_j
            tau_check -= J.T @ w
        tau_ext = self.conv_f @ pin.rnea(model, data, q, v, self.vdot_pin(qdd), fext)
        assert np.allclose(tau_ext, tau_check, atol=1e-9), np.abs(tau_ext - tau_check).max()
        nle = self.conv_f @ pin.rnea(model, data, q, v, self.a0)
        grav = self.conv_f @ pin.computeGeneralizedGravity(model, data, q)
        assert np.allclose(M @ qdd + nle, tau, atol=1e-9)
        return M, tau, tau_ext, nle, grav

    def centroidal(self):
        """(CoM, its velocity and bias acceleration, J_com, A_M, h_g, dh_g at qdd_M = 0)."""
        model, data, q, v, nv = self.model, self.data, self.q, self.v, self.nv
        com = pin.centerOfMass(model, data, q, v, self.a0)
        v_com = data.vcom[0].copy()
        a_com_bias = data.acom[0].copy()
        J_com = pin.jacobianCenterOfMass(model, data, q) @ self.conv_j
        # Centroidal: Pinocchio's Ag (about the CoM, world axes, w.r.t. v_pin) -> usual -> quasi.
        pin.ccrba(model, data, q, v)
        Ag = data.Ag.copy() @ self.conv_j
        hg = data.hg.copy()
        T = np.eye(nv)
        T[:3, :] = J_com
        A_M = Ag @ np.linalg.inv(T)
        assert np.allclose(A_M[:3, :3], self.mass * np.eye(3), atol=1e-12)
        assert np.allclose(A_M[:3, 3:], 0, atol=1e-12)
        assert np.allclose(A_M[3:, :3], 0, atol=1e-12)
        # c_m: dhg at qdd_M = 0, i.e. qdd = T^-1 (0 - Tdot qd) = [-a_com_bias; 0; 0].
        qdd_m0 = np.zeros(nv)
        qdd_m0[:3] = -a_com_bias
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, self.vdot_pin(qdd_m0))
        dhg = data.dhg.copy()
        assert np.allclose(dhg.linear, 0, atol=1e-9)
        return com, v_com, a_com_bias, J_com, A_M, hg, dhg

    def case(self, rng):
        st = self.sample(rng)
        self.set_state(st)
        frames = self.frames()
        M, tau, tau_ext, nle, grav = self.dynamics()
        com, v_com, a_com_bias, J_com, A_M, hg, dhg = self.centroidal()
        return {
            "r_base_w": rnd(st["r_b"]),
            "quat_base_w": [float(x) for x in st["quat"]],
            "theta": rnd(st["theta"]),
            "v_base_w": rnd(st["v_b"]),
            "omega_base_w": rnd(st["w_b"]),
            "theta_dot": rnd(st["theta_dot"]),
            "qdd": rnd(st["qdd"]),
            "wrenches": {f: rnd(w) for f, w in st["wrenches"].items()},
            "frames": frames,
            "mass_matrix_upper": rnd(M[np.triu_indices(self.nv)]),
            "rnea": rnd(tau),
            "rnea_ext": rnd(tau_ext),
            "nle": rnd(nle),
            "gravity": rnd(grav),
            "r_com_w": rnd(com),
            "v_com_w": rnd(v_com),
            "a_com_bias_w": rnd(a_com_bias),
            "com_jacobian": rnd(J_com),
            "a_m": rnd(A_M),
            "l_c": rnd(hg.angular),
            "p_lin": rnd(hg.linear),
            "c_m": rnd(dhg.angular),
        }


def main():
    args = parse_args()
    model, frames_cmp, wrench_frames, description, robot = load_model(args)
    joints = urdf_joints(args.urdf)
    g = Golden(model, joints, frames_cmp, wrench_frames)
    rng = np.random.default_rng(args.seed)
    cases = [g.case(rng) for _ in range(args.n)]
    out = {
        "generator": "harness/tools/gen_golden.py (Pinocchio %s)" % pin.__version__,
        "urdf": os.path.relpath(os.path.abspath(args.urdf), ROOT),
        "layout": "matrices row-major (mass_matrix_upper: upper triangle row by row); "
        "spatial vectors [linear; angular], world-aligned; quat (x, y, z, w)",
        "joint_names": [n for n, _, _ in joints],
        "frames": frames_cmp,
        "wrench_frames": wrench_frames,
        "mass": g.mass,
        "cases": cases,
    }
    if description is not None:
        out["robot"] = os.path.abspath(args.robot)
        out["package_dirs"] = robot.package_dirs()
        out["urdf"] = os.path.abspath(args.urdf)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(out, fh, separators=(",", ":"))
    print("wrote %s (%d cases, %d bytes)" % (args.out, len(cases), os.path.getsize(args.out)))


if __name__ == "__main__":
    main()
