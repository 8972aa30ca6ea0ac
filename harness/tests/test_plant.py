"""The plant without IPC: terrain layout, the pybullet engine (base-link frame conversion, contact
wrenches, settle, perturbations), the sensing of its truth."""
import math
import os

import numpy as np
import pytest

from dcmwalk_harness import plant as P
from dcmwalk_harness import robot as R
from dcmwalk_harness import urdf as U
from dcmwalk_harness.angles import quat_to_matrix, tilt_deg
from dcmwalk_harness.engine import DT, EngineSetup, Perturbation, make_engine
from dcmwalk_harness.engines.pybullet_robot import Robot
from dcmwalk_harness.scenarios import load_plan
from dcmwalk_harness.sensing import Sensing, command_torques, ideal_sensor_model
from dcmwalk_harness.terrain import build_terrain

DEFAULT_URDF = R.urdf_path()


def hoap2(p, cid, urdf=DEFAULT_URDF):
    """HOAP-2 (models/hoap2.toml) from `urdf` in client `cid`."""
    return Robot(p, cid, R.facts(), urdf)


def engine(robot=R.DEFAULT, **pert):
    """A pybullet engine of `robot` on flat ground, with the perturbation fields `pert`."""
    return make_engine("pybullet", EngineSetup(robot=robot, facts=R.facts(robot), perturbation=Perturbation(**pert)))


def sensing(e, model=None):
    return Sensing(model or ideal_sensor_model(e.nj), e.vel_limit, R.facts().gravity_w())

# facts.md "Stairs": tread height (mm) under footstep k = 1..15 (k = 1 ground, up to 120, down).
STAIRS_HEIGHTS_MM = (0, 20, 40, 60, 80, 100, 120, 120, 100, 80, 60, 40, 20, 0, 0)


def test_stairs_layout():
    """The stairs terrain of `dcmwalk plan stairs --json` is facts.md's layout: one box under
    each raised footstep, 9 mm ahead of its sole frame, y = ±0.05 m on the footstep's side."""
    plan = load_plan("stairs")
    mid0 = 0.5 * (np.asarray(plan.raw["initial"][0]["r_sole_w"]) + np.asarray(plan.raw["initial"][1]["r_sole_w"]))
    boxes = plan.terrain
    steps = plan.footsteps
    assert [f["side"] for f in steps[:2]] == ["left", "right"]
    raised = [f for f in steps if f["r_sole_w"][2] > 1e-9]
    assert [f["k"] for f in raised] == list(range(2, 14)) and len(boxes) == 12
    for f, b in zip(raised, boxes):
        k = f["k"]
        assert round(b.height * 1000) == STAIRS_HEIGHTS_MM[k - 1]
        assert b.centre[0] - mid0[0] == pytest.approx(0.07 * k + 0.009)
        assert b.centre[1] - mid0[1] == pytest.approx(-0.05 if f["side"] == "right" else 0.05)
        assert b.centre[2] == pytest.approx(mid0[2])  # standing on the ground
    # no two boxes overlap (x and y intervals both intersecting with positive area)
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            dx = abs(a.centre[0] - b.centre[0]) - a.half_extents[0] - b.half_extents[0]
            dy = abs(a.centre[1] - b.centre[1]) - a.half_extents[1] - b.half_extents[1]
            assert dx >= -1e-12 or dy >= -1e-12, (a, b)


def test_plant_builds_the_plans_terrain():
    """pybullet's bodies are the plan's boxes (AABBs: footprint and height), and flat ground
    has the plane only."""
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        boxes = load_plan("stairs").terrain
        ids = build_terrain(p, cid, boxes, 1.0)
        assert len(ids) == 1 + len(boxes)
        for body, b in zip(ids[1:], boxes):
            lo, hi = p.getAABB(body, physicsClientId=cid)
            want_lo = (b.centre[0] - b.half_extents[0], b.centre[1] - b.half_extents[1], b.centre[2])
            want_hi = (b.centre[0] + b.half_extents[0], b.centre[1] + b.half_extents[1], b.centre[2] + b.height)
            assert np.allclose(lo, want_lo, atol=2e-3) and np.allclose(hi, want_hi, atol=2e-3), (lo, hi, b)
        assert len(build_terrain(p, cid, [], 1.0)) == 1
    finally:
        p.disconnect(cid)


@pytest.fixture
def sim():
    import pybullet as p

    cid = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=cid)
    p.setPhysicsEngineParameter(fixedTimeStep=DT, numSolverIterations=50, numSubSteps=0, physicsClientId=cid)
    yield p, cid
    p.disconnect(cid)


def test_base_link_frame_from_hips(sim):
    """Base-link pose/twist vs an independent oracle: the base origin is the midpoint of the two
    hip joints (link frames of the hip-yaw links), its velocity the finite difference of that."""
    p, cid = sim
    robot = hoap2(p, cid)
    rng = np.random.default_rng(1)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    quat = p.getQuaternionFromAxisAngle(axis.tolist(), 0.7)
    robot.set_state(P.crouch_posture(robot.names), [0.1, -0.2, 1.0], quat)
    p.resetBaseVelocity(robot.body, [0.3, -0.1, 0.2], [1.0, -2.0, 0.5], physicsClientId=cid)
    p.setGravity(0, 0, 0, physicsClientId=cid)
    hips = [robot.link["r_hip_yaw_link"], robot.link["l_hip_yaw_link"]]

    def hip_mid():
        ls = p.getLinkStates(robot.body, hips, computeForwardKinematics=1, physicsClientId=cid)
        return 0.5 * (np.array(ls[0][4]) + np.array(ls[1][4])), np.array(ls[0][5])

    r_b, q_b, r_c = robot.base_link_pose()
    mid, hip_orn = hip_mid()
    assert np.allclose(r_b, mid, atol=1e-9)
    # hip-yaw link frames are parallel to the base at q = 0 and hip yaw is 0 in the crouch
    assert abs(abs(np.dot(q_b, hip_orn)) - 1.0) < 1e-6
    assert np.linalg.norm(r_c - r_b) > 0.05  # the inertial frame really differs
    v_b, w_b = robot.base_link_twist(r_b, r_c)
    # free flight, no gravity: central difference of the origin over one step
    p.stepSimulation(physicsClientId=cid)
    r1 = robot.base_link_pose()[0]
    v1, w1 = robot.base_link_twist(r1, robot.base_link_pose()[2])
    # joints carry no torque, so the internal motion perturbs ω slightly: compare loosely
    assert np.allclose((r1 - r_b) / DT, 0.5 * (v_b + v1), atol=2e-3)
    assert np.linalg.norm(v_b - np.array([0.3, -0.1, 0.2])) > 1e-3  # origin ≠ CoM velocity


def test_settle_and_static_contact_wrench():
    """After the ruckig settle: feet carry the weight (Σ f_z = m g), the CoM ground projection
    from the contact moments equals pybullet's CoM, and a horizontal push is opposed by friction."""
    e = engine()
    p, cid, robot = e.p, e.cid, e.robot
    try:
        q0 = P.crouch_posture(e.names)
        assert e.settle(q0, 0.5, "ruckig") > 0.5
        t = e.truth()
        assert np.max(np.abs(t.q - q0)) < math.radians(0.5)
        assert t.r_base_w[2] == pytest.approx(0.2102, abs=2e-3)
        soles = [pos for pos, _ in t.sole_poses]
        assert t.contact_r == 1 and t.contact_l == 1
        f = t.wrench_r[:3] + t.wrench_l[:3]
        assert f[2] == pytest.approx(e.mass * 9.81, rel=1e-3)
        assert np.hypot(f[0], f[1]) < 1e-2
        # moment balance about the world origin: Σ (r_sole × f + m) + r_com × (m g) = 0
        m_w = sum(np.cross(s, w[:3]) + w[3:] for s, w in zip(soles, (t.wrench_r, t.wrench_l)))
        n = p.getNumJoints(robot.body, physicsClientId=cid)
        masses = [p.getDynamicsInfo(robot.body, i, physicsClientId=cid)[0] for i in range(-1, n)]
        coms = [np.array(p.getBasePositionAndOrientation(robot.body, physicsClientId=cid)[0])] + [
            np.array(p.getLinkState(robot.body, i, computeForwardKinematics=1, physicsClientId=cid)[0])
            for i in range(n)]
        r_com = sum(m * c for m, c in zip(masses, coms)) / sum(masses)
        com_xy_from_wrench = np.array([-m_w[1], m_w[0]]) / f[2]
        assert np.allclose(com_xy_from_wrench, r_com[:2], atol=1e-3)
        e.hold(q0)  # the position servo stays on while pushed
        for _ in range(300):
            e.truth()
            e.apply_push([4.0, -2.0, 0.0], [0.0, 0.0, 0.0])
            e.step()
        t = e.truth()
        f = t.wrench_r[:3] + t.wrench_l[:3]
        assert f[0] == pytest.approx(-4.0, abs=0.05) and f[1] == pytest.approx(2.0, abs=0.05)
    finally:
        e.close()


def test_torque_saturation_and_modes():
    e = engine()
    try:
        tau = np.zeros(20)
        tau[3], tau[19] = 12.0, -9.5
        applied, sat = e.apply_torques(tau)
        assert sat == (1 << 3) | (1 << 19)
        assert applied[3] == 9.0 and applied[19] == -9.0
    finally:
        e.close()
    from dcmwalk_harness import ipc_types as T

    c = T.CommandBlock()
    c.mode = T.MODE_HOLD
    c.q_ref.v[0], c.kp.v[0], c.kd.v[0], c.tau.v[0] = 0.1, 10.0, 0.5, 1.0
    q, qd = np.zeros(20), np.zeros(20)
    qd[0] = 2.0
    assert command_torques(c, q, qd)[0] == pytest.approx(1.0 + 1.0 - 1.0)
    c.mode = T.MODE_DAMPING
    assert command_torques(c, q, qd)[0] == pytest.approx(-1.0)


def test_crouch_postures():
    names = ["r_hip_pitch", "r_knee", "r_ankle_pitch", "l_shoulder_pitch", "l_elbow_pitch", "r_hip_roll"]
    q = P.crouch_posture(names, "stairs")
    assert np.allclose(np.degrees(q), [-35, 70, -35, 100, -30, 0])


def test_parse_push():
    push = P.parse_push("3,0,-1@0,0.01,0.1:0.5:0.1")
    assert list(push["force_w"]) == [3, 0, -1] and list(push["point_b"]) == [0, 0.01, 0.1]
    assert push["start"] == 0.5 and push["duration"] == 0.1
    import argparse

    with pytest.raises(argparse.ArgumentTypeError):
        P.parse_push("3,0@0,0,0:1:1")


# --- sensors in the plant, plant-only perturbations -------------------------------------------
def test_ideal_imu_is_base_axes_gyro_and_specific_force():
    """Ideal sensors on a tilted, spinning, unstepped robot: gyro = R^T ω, accelerometer =
    R^T (a − g) with a = 0 on the first sample, i.e. R^T (0, 0, 9.81); the joints are exact."""
    from dcmwalk_harness import ipc_types as T

    e = engine()
    try:
        p, cid = e.p, e.cid
        quat = p.getQuaternionFromEuler([0.3, -0.2, 0.5])
        e.robot.set_state(P.crouch_posture(e.names), [0.0, 0.0, 1.0], quat)
        p.resetBaseVelocity(e.robot.body, [0.0, 0.0, 0.0], [0.4, -1.0, 0.2], physicsClientId=cid)
        s = T.SensorBlock()
        t = e.truth()
        Rm = sensing(e).fill(s, t, 1, 0.0, 0, np.zeros(T.NJ), 0, 0)
        assert np.allclose(s.imu_omega_imu.v[:], Rm.T @ np.array([0.4, -1.0, 0.2]), atol=1e-12)
        assert np.allclose(s.imu_acc_imu.v[:], Rm.T @ np.array([0.0, 0.0, 9.81]), atol=1e-12)
        assert np.allclose(s.imu_quat_w.xyzw[:], quat) and np.array_equal(np.array(T.joints(s.q, T.NJ)), t.q)
        # IPC v4: the block says how many joint values are valid, the rest are zero.
        assert s.n_joints == T.NJ and not any(s.q.v[T.NJ:]) and not any(s.qd.v[T.NJ:])
    finally:
        e.close()


def test_realistic_sensors_differ_from_the_truth_kept_in_gt():
    from dcmwalk_harness import ipc_types as T
    from dcmwalk_harness.sensors import SensorModel, load_config

    e = engine()
    try:
        e.robot.set_state(P.crouch_posture(e.names), [0.0, 0.0, 1.0])
        s = T.SensorBlock()
        t = e.truth()
        sensing(e, SensorModel(load_config(), 0, T.NJ, DT)).fill(s, t, 1, 0.0, 0, np.zeros(T.NJ), 0, 0)
        res = 2 * math.pi / 65536
        dq = np.array(T.joints(s.q, s.n_joints)) - t.q
        assert np.all(np.abs(dq) < res / 2 + 5 * 2e-5) and np.any(dq != 0)
        assert not np.allclose(s.imu_omega_imu.v[:], 0.0, atol=1e-6)
        assert np.allclose(s.gt_r_base_w.v[:], t.r_base_w)
    finally:
        e.close()


def _dynamics(e):
    p, cid, body = e.p, e.cid, e.robot.body
    return [p.getDynamicsInfo(body, i, physicsClientId=cid) for i in range(-1, p.getNumJoints(body, physicsClientId=cid))]


def test_mass_scales_change_the_pybullet_masses():
    a, b = engine(), engine(mass_scale=0.85, base_mass_scale=1.15)
    try:
        d0, d1 = _dynamics(a), _dynamics(b)
        m0, m1 = [d[0] for d in d0], [d[0] for d in d1]
        assert m1[0] == pytest.approx(m0[0] * 0.85 * 1.15)
        assert np.allclose(m1[1:], np.array(m0[1:]) * 0.85)
        assert np.allclose(d1[0][2], np.array(d0[0][2]) * 0.85 * 1.15)
        assert np.allclose(d1[5][2], np.array(d0[5][2]) * 0.85)
        assert b.mass == pytest.approx(a.mass * 0.85 + m0[0] * 0.85 * 0.15)
    finally:
        a.close()
        b.close()


def test_com_offset_moves_every_link_com(tmp_path):
    dst = tmp_path / "hoap2_com.urdf"
    moved = U.com_offset_urdf(DEFAULT_URDF, str(dst), 0.005, seed=3)
    assert len(moved) == 25 and all(np.linalg.norm(d) == pytest.approx(0.005) for d in moved.values())
    assert U.com_offset_urdf(DEFAULT_URDF, str(tmp_path / "again.urdf"), 0.005, seed=3).keys() == moved.keys()
    a, b = engine(), engine(com_offset_m=0.005, seed=3)  # the engine's perturbation: the same URDF edit
    try:
        for i, (da, db) in enumerate(zip(_dynamics(a), _dynamics(b))):
            assert np.linalg.norm(np.array(db[3]) - np.array(da[3])) == pytest.approx(0.005, rel=1e-6), i
    finally:
        a.close()
        b.close()


def test_joint_friction_torques_slow_a_free_joint():
    """Zero gravity, a spinning joint, zero motor torque: viscous damping b makes the velocity
    decay ~exp(−b t / I); without it the velocity stays; Coulomb friction slows it too."""

    def final_speed(b, c):
        e = engine(joint_viscous_damping=b, joint_coulomb_friction=c, coulomb_velocity_eps=0.01)
        try:
            p, cid, robot = e.p, e.cid, e.robot
            p.setGravity(0, 0, 0, physicsClientId=cid)
            j = e.names.index("r_elbow_pitch")
            q = np.zeros(20)
            q[j] = 0.5 * (e.lower[j] + e.upper[j])  # mid-range: no limit within 0.1 s
            robot.set_state(q, [0.0, 0.0, 1.0])
            p.resetJointState(robot.body, robot.joints[j], q[j], 1.0, physicsClientId=cid)
            for _ in range(100):
                e.truth()
                e.apply_torques(np.zeros(20))
                e.step()
            return abs(e.truth().qd[j])
        finally:
            e.close()

    free, damped, coulomb = final_speed(0.0, 0.0), final_speed(0.1, 0.0), final_speed(0.0, 0.05)
    assert free > 0.8
    assert damped < 0.5 * free and coulomb < 0.5 * free
    pert = Perturbation(joint_viscous_damping=0.1, joint_coulomb_friction=0.05, coulomb_velocity_eps=0.01)
    tau = pert.joint_friction_torque(np.array([1.0, -1.0, 0.0]))
    assert np.allclose(tau, [-0.1 - 0.05 * math.tanh(100), 0.1 + 0.05 * math.tanh(100), 0.0])


# --- Unitree G1 (models/g1.toml, example-robot-data): the plant built from a robot description ---

G1 = os.path.join(R.MODELS, "g1.toml")
needs_erd = pytest.mark.usefixtures("example_robot_data_share")  # fails without it (conftest.py)


def _urdf_masses(path):
    """{link: mass} of the links with an <inertial> (the URDF's own numbers, not pybullet's)."""
    import xml.etree.ElementTree as ET

    return {l.get("name"): float(l.find("inertial/mass").get("value"))
            for l in ET.parse(path).getroot().iter("link") if l.find("inertial") is not None}


@needs_erd
def test_g1_plant_urdf_joint_order_sole_frames_and_mass(tmp_path):
    """G1's plant URDF keeps only simple collision shapes (the foot spheres) and drops the four
    inertia-less sensor frames (1 kg each in pybullet); the joints are the model's 29 in URDF
    order, the total mass the URDF's, the sole frames 35 mm below the ankle roll links."""
    import xml.etree.ElementTree as ET

    src = R.urdf_path(G1)
    dst = U.plant_urdf(src, str(tmp_path), R.package_dirs())
    assert dst != src and U.plant_urdf(DEFAULT_URDF, str(tmp_path)) == DEFAULT_URDF
    root = ET.parse(dst).getroot()
    kept = [(l.get("name"), c.find("geometry")[0].tag) for l in root.iter("link") for c in l.findall("collision")]
    spheres = [name for name, tag in kept if tag == "sphere"]
    assert all(tag != "mesh" for _, tag in kept)
    assert sorted(spheres) == ["left_ankle_roll_link"] * 4 + ["right_ankle_roll_link"] * 4  # the contacts
    assert len(kept) == 12  # and the shoulders' four cylinders
    e = engine(G1)
    try:
        p, cid, robot = e.p, e.cid, e.robot
        order = [j.get("name") for j in ET.parse(src).getroot().iter("joint") if j.get("type") == "revolute"]
        assert e.nj == 29 and e.names == order
        assert e.mass == pytest.approx(sum(_urdf_masses(src).values()), rel=1e-12)
        assert e.effort_limit[e.names.index("left_knee_joint")] == 139.0
        robot.set_state(np.zeros(29), [0.0, 0.0, 1.0])
        for (r_s, q_s), ankle in zip(e.truth().sole_poses, ("right_ankle_roll_link", "left_ankle_roll_link")):
            st = p.getLinkState(robot.body, robot.link[ankle], computeForwardKinematics=1, physicsClientId=cid)
            assert np.allclose(r_s, np.array(st[4]) + [0.0, 0.0, -0.035], atol=1e-12)
            assert np.allclose(q_s, st[5], atol=1e-12)
    finally:
        e.close()


@needs_erd
def test_g1_stands_under_the_position_hold():
    """The plant proved without a controller: from the zero posture, ruckig to G1's crouch under
    pybullet's position motors, then 3 s of holding it. The contact spheres put the sole frames on
    the ground, the base stays at the description's height above the soles, the feet carry the
    weight with the CoP inside the sole rectangle, and the base does not move."""
    e = engine(G1)
    try:
        q0 = P.crouch_posture(e.names, "flat", G1)
        e.settle(q0, 0.5, "ruckig")
        r0 = e.truth().r_base_w
        e.hold(q0)
        for _ in range(3000):
            e.step()
        t = e.truth()
        assert np.max(np.abs(t.q - q0)) < math.radians(0.5)
        soles = [pos for pos, _ in t.sole_poses]
        assert max(abs(s[2]) for s in soles) < 1e-3
        assert t.r_base_w[2] - soles[0][2] == pytest.approx(R.base_height_flat_m(G1), abs=2e-3)
        assert np.linalg.norm(t.r_base_w - r0) < 5e-3
        assert tilt_deg(t.quat_base_w) < 1.0
        x_min, x_max, y_min, y_max = R.sole_rect("r_sole", G1)
        fz = 0.0
        for w, c in ((t.wrench_r, t.contact_r), (t.wrench_l, t.contact_l)):
            assert c == 1
            fz += w[2]
            cop = np.array([-w[4], w[3]]) / w[2]
            assert x_min < cop[0] < x_max and y_min < cop[1] < y_max, cop
        assert fz == pytest.approx(e.mass * 9.81, rel=1e-3)
    finally:
        e.close()


def test_extra_frame_rpy_is_pybullets_euler_convention(sim):
    """The plant turns an `[[extra_frames]]` rpy into a quaternion with pybullet's Euler
    convention: the rotation is URDF's R = Rz(yaw) Ry(pitch) Rx(roll) (Pinocchio's rpyToMatrix)."""
    import pinocchio as pin

    p, cid = sim
    rpy = np.radians([20.0, -35.0, 110.0])
    R = quat_to_matrix(p.getQuaternionFromEuler(rpy.tolist(), physicsClientId=cid))
    assert np.allclose(R, pin.rpy.rpyToMatrix(*rpy), atol=1e-12)


# --- URDFs the plant loads: transmissions (Talos) -----------------------------------------------

TRANSMISSION_URDF = """<robot name="two_links">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="arm.stl"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="3"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="arm"/><child link="tip"/></joint>
  <transmission name="shoulder_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
</robot>
"""


def test_transmission_joints_are_not_robot_joints(tmp_path):
    """A `<transmission>` holds a `<joint>` without a type or child (Talos): the joint order and
    the plant URDF take only the robot's own joints (issue 23: the plant crashed on it)."""
    import xml.etree.ElementTree as ET

    src = tmp_path / "two_links.urdf"
    src.write_text(TRANSMISSION_URDF)
    assert U.joint_order(str(src)) == ["shoulder"]
    names, effort, vel = U.joint_limits(str(src))
    assert names == ["shoulder"] and list(effort) == [5.0] and list(vel) == [3.0]
    dst = U.plant_urdf(str(src), str(tmp_path))
    root = ET.parse(dst).getroot()
    assert [j.get("name") for j in U.joints(root)] == ["shoulder"]  # the massless leaf on its fixed joint dropped
    assert [link.get("name") for link in root.findall("link")] == ["base", "arm"]
    assert root.find("link[@name='arm']/collision") is None  # the mesh collision dropped
    assert root.find("transmission/joint").get("name") == "shoulder"  # kept as it was


TALOS = os.path.join(R.MODELS, "talos.toml")


@needs_erd
def test_talos_plant_loads_its_urdf_with_transmissions(tmp_path):
    """Talos (example-robot-data's talos_reduced.urdf, `<transmission>` elements): the plant URDF
    is written and the pybullet engine loads it with the description's joints."""
    import xml.etree.ElementTree as ET

    src = R.urdf_path(TALOS)
    assert ET.parse(src).getroot().findall("transmission"), "the test needs a URDF with transmissions"
    U.plant_urdf(src, str(tmp_path), R.package_dirs())
    e = engine(TALOS)
    try:
        assert tuple(e.names) == R.facts(TALOS).joint_order == tuple(U.joint_order(src))
        assert e.mass == pytest.approx(R.facts(TALOS).total_mass_kg, rel=1e-9)
    finally:
        e.close()


@needs_erd
def test_a_foot_without_simple_collisions_stands_on_its_sole_box(tmp_path):
    """Talos's feet collide only through meshes, which the plant URDF drops: each sole link gets
    the description's sole rectangle as a box, bottom face in the sole plane (without it Talos
    fell through the ground in the settle); G1's feet keep their spheres and get no box. In
    its crouch on the ground, held by the position motors, Talos carries its weight on the two
    boxes."""
    import xml.etree.ElementTree as ET

    f = R.facts(TALOS)
    root = ET.parse(U.plant_urdf(R.urdf_path(TALOS), str(tmp_path), R.package_dirs(), U.sole_frames(f))).getroot()
    for frame, sole in zip(f.feet, U.sole_frames(f)):
        boxes = [c for c in root.find(f"link[@name='{sole.link}']").findall("collision")
                 if c.find("geometry/box") is not None]
        assert len(boxes) == 1, frame
        x0, x1, y0, y1 = R.sole_rect(frame, TALOS)
        size = [float(v) for v in boxes[0].find("geometry/box").get("size").split()]
        xyz = [float(v) for v in boxes[0].find("origin").get("xyz").split()]
        assert size == pytest.approx([x1 - x0, y1 - y0, U.SOLE_BOX_THICKNESS_M])
        assert xyz == pytest.approx([(x0 + x1) / 2, (y0 + y1) / 2, U.SOLE_BOX_THICKNESS_M / 2])
    g1 = ET.parse(U.plant_urdf(R.urdf_path(G1), str(tmp_path), R.package_dirs(), U.sole_frames(R.facts(G1))))
    assert not [c for c in g1.getroot().iter("collision") if c.find("geometry/box") is not None]
    e = engine(TALOS)
    try:
        q0 = np.array(f.crouch("flat"))
        e.settle(q0, 0.0, "stand")
        e.hold(q0)
        z0 = e.truth().r_base_w[2]
        for _ in range(300):
            e.step()
        t = e.truth()
        assert t.wrench_r[2] + t.wrench_l[2] == pytest.approx(e.mass * f.gravity_m_s2, rel=0.02)
        assert t.contact_r and t.contact_l and abs(t.r_base_w[2] - z0) < 0.005
    finally:
        e.close()
