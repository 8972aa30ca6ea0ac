"""pybullet's view of models/hoap2.urdf (URDF_USE_INERTIA_FROM_FILE) against Pinocchio.

Total mass and every link's CoM in world at a few postures (q = 0, the paper's crouch, random
joint angles within limits with a tilted, shifted base). Pinocchio's link CoM = the link frame
placement (oMf) applied to the URDF <inertial> origin. This checks that the plant sees the same
model as the rigid-body layer (whose own numbers are checked against Pinocchio in
tests/integration/rbd_golden.rs).
"""
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "models", "hoap2.urdf")
CROUCH = {
    "r_hip_pitch": -30, "r_knee": 60, "r_ankle_pitch": -30,
    "l_hip_pitch": -30, "l_knee": 60, "l_ankle_pitch": -30,
    "r_shoulder_pitch": 100, "r_elbow_pitch": -30, "l_shoulder_pitch": 100, "l_elbow_pitch": -30,
}


def urdf_links_and_joints():
    root = ET.parse(URDF).getroot()
    com = {}
    for link in root.findall("link"):
        o = link.find("inertial/origin")
        com[link.get("name")] = np.array([float(x) for x in o.get("xyz").split()])
    joints = {}
    for j in root.findall("joint"):
        if j.get("type") == "revolute":
            lim = j.find("limit")
            joints[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return com, joints


def postures(joints):
    rng = np.random.default_rng(7)
    yield np.zeros(3), np.array([0, 0, 0, 1.0]), {}
    yield np.array([0, 0, 0.2102]), np.array([0, 0, 0, 1.0]), {n: math.radians(d) for n, d in CROUCH.items()}
    for _ in range(3):
        ax = rng.normal(size=3)
        ax /= np.linalg.norm(ax)
        ang = rng.uniform(0.5, 2.5)
        quat = np.concatenate([ax * math.sin(ang / 2), [math.cos(ang / 2)]])
        yield rng.uniform(-0.3, 0.3, 3), quat, {n: rng.uniform(lo, hi) for n, (lo, hi) in joints.items()}


@pytest.fixture(scope="module")
def bullet():
    import pybullet as p

    cid = p.connect(p.DIRECT)
    body = p.loadURDF(URDF, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    yield p, cid, body
    p.disconnect(cid)


def test_pybullet_mass_and_link_coms_match_pinocchio(bullet):
    import pinocchio as pin

    p, cid, body = bullet
    com_local, joints = urdf_links_and_joints()
    model = pin.buildModelFromUrdf(URDF, pin.JointModelFreeFlyer())
    data = model.createData()
    n = p.getNumJoints(body, physicsClientId=cid)
    names = {p.getJointInfo(body, i, physicsClientId=cid)[1].decode(): i for i in range(n)}
    link_of = {i: p.getJointInfo(body, i, physicsClientId=cid)[12].decode() for i in range(n)}
    masses = {-1: p.getDynamicsInfo(body, -1, physicsClientId=cid)[0]}
    masses.update({i: p.getDynamicsInfo(body, i, physicsClientId=cid)[0] for i in range(n)})
    m_pin = sum(model.inertias[i].mass for i in range(1, model.njoints))
    total = sum(masses.values())
    assert abs(total - m_pin) < 1e-9
    assert abs(total - 6.2432) < 5e-5  # models/README.md (+4e-6 kg of frame links)

    # Base inertial frame (pybullet places the base by it).
    info = p.getDynamicsInfo(body, -1, physicsClientId=cid)
    loc_pos, loc_orn = info[3], info[4]
    worst = 0.0
    for r_b, quat, theta in postures(joints):
        com_pos, com_orn = p.multiplyTransforms(r_b.tolist(), quat.tolist(), loc_pos, loc_orn)
        p.resetBasePositionAndOrientation(body, com_pos, com_orn, physicsClientId=cid)
        for name, i in names.items():
            p.resetJointState(body, i, theta.get(name, 0.0), physicsClientId=cid)
        q = np.zeros(model.nq)
        q[:3], q[3:7] = r_b, quat
        for name, val in theta.items():
            q[model.joints[model.getJointId(name)].idx_q] = val
        pin.framesForwardKinematics(model, data, q)
        c_sum = np.zeros(3)
        for i in range(-1, n):
            if i == -1:
                c_bullet = np.array(p.getBasePositionAndOrientation(body, physicsClientId=cid)[0])
                link = "base_link"
            else:
                c_bullet = np.array(p.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=cid)[0])
                link = link_of[i]
            c_pin = data.oMf[model.getFrameId(link)].act(com_local[link])
            err = np.linalg.norm(c_bullet - c_pin)
            worst = max(worst, err)
            assert err < 3e-7, (link, c_bullet, c_pin)  # pybullet parses/stores some poses in float32 (6e-8 rel.)
            c_sum += masses[i] * c_bullet
        assert np.linalg.norm(c_sum / total - pin.centerOfMass(model, data, q)) < 3e-7
    print("worst link CoM difference pybullet vs Pinocchio: %.2e m" % worst)
