"""The MuJoCo engine without the plant loop: the state after the step (the same state read two
ways), standing under the servo, contact wrenches, pushes, the hand-over (docs/mujoco.md)."""
import copy

import mujoco
import numpy as np
import pytest

from dcmwalk_harness import robot as R
from dcmwalk_harness.engines.mujoco_engine import MujocoEngine
from dcmwalk_harness.plant import crouch_posture
from dcmwalk_harness.scenarios import load_plan


def _standing(robot="hoap2", terrain=()):
    e = MujocoEngine.for_robot(robot, terrain=terrain)
    q0 = crouch_posture(e.names, "flat", e.description)
    e.stand_on_ground(q0)
    e.hold(q0)
    for _ in range(300):
        e.step()
    return e, q0


def _fresh_kinematics(e):
    """A new MjData with only qpos/qvel copied, and mj_forward: the kinematics of that state."""
    d2 = mujoco.MjData(e.model)
    d2.qpos[:], d2.qvel[:] = e.data.qpos, e.data.qvel
    mujoco.mj_forward(e.model, d2)
    return d2


def test_truth_is_the_state_after_the_step():
    """After step(), the sole poses and base twist of truth() are the kinematics of the new
    qpos/qvel (a fresh mj_forward of them agrees to 1e-12), while plain mj_step leaves its
    kinematics at the state before the step (they differ by the motion of one step)."""
    e, q0 = _standing()
    e.release()
    tau = 0.5 * np.ones(e.nj)  # something moves
    for _ in range(5):
        e.apply_torques(tau)
        e.step()
    tr = e.truth()
    d2 = _fresh_kinematics(e)
    for (p, _), s in zip(tr.sole_poses, e.pm.sole_sites):
        assert np.allclose(p, d2.site_xpos[s], atol=1e-12)
    b = e.pm.base_body
    R_w = d2.xmat[b].reshape(3, 3)
    assert np.allclose(tr.omega_base_w, R_w @ d2.qvel[e.pm.base_dadr + 3:e.pm.base_dadr + 6], atol=1e-12)
    assert np.allclose(tr.r_base_w, d2.xpos[b], atol=1e-12)
    # The other way: mj_step's kinematics lag one step behind its qpos.
    d3 = copy.copy(e.data)
    mujoco.mj_step(e.model, d3)
    d4 = _fresh_kinematics(type("E", (), {"model": e.model, "data": d3})())
    lag = max(np.linalg.norm(d3.site_xpos[s] - d4.site_xpos[s]) for s in e.pm.sole_sites)
    assert lag > 1e-7, "mj_step's site poses should be those of the state before the step"


def test_split_step_integrates_as_mj_step():
    """mj_step2 + mj_step1 (the engine's step) reaches the same qpos/qvel as mj_step from the
    same state and ctrl (the split changes when the kinematics are computed, not the physics)."""
    e, _ = _standing()
    e.release()
    e.apply_torques(np.linspace(-1, 1, e.nj))
    d_ref = copy.copy(e.data)
    mujoco.mj_step(e.model, d_ref)
    e.step()
    assert np.allclose(e.data.qpos, d_ref.qpos, atol=1e-12) and np.allclose(e.data.qvel, d_ref.qvel, atol=1e-10)


@pytest.mark.parametrize("robot", ["hoap2", "g1"])
def test_stands_under_the_servo(robot):
    """In the crouch under the position servo: the weight on the feet (sum of the wrenches'
    normal forces = m g within 0.5 %), both feet in contact, CoP inside each sole rectangle,
    soles on the ground (< 0.5 mm), posture within 0.005 rad."""
    e, q0 = _standing(robot)
    for _ in range(700):
        e.step()
    tr = e.truth()
    fz = tr.wrench_r[2] + tr.wrench_l[2]
    assert fz == pytest.approx(e.mass * 9.81, rel=5e-3)
    assert tr.contact_r and tr.contact_l
    for frame, w, (p, _) in zip(("r_sole", "l_sole"), (tr.wrench_r, tr.wrench_l), tr.sole_poses):
        x0, x1, y0, y1 = R.sole_rect(frame, e.description)
        cop_x, cop_y = -w[4] / w[2], w[3] / w[2]
        assert x0 < cop_x < x1 and y0 < cop_y < y1, (frame, cop_x, cop_y)
        assert abs(p[2]) < 5e-4
    q, _ = e.joint_state()
    assert np.abs(q - q0).max() < 5e-3


def test_release_leaves_only_the_motors():
    """After release() the servos exert nothing: with zero motor torque the actuator forces
    are zero and the robot sags (it is not held)."""
    e, q0 = _standing()
    e.release()
    for _ in range(200):
        e.apply_torques(np.zeros(e.nj))
        e.step()
    assert np.abs(e.data.qfrc_actuator).max() == 0.0
    q, _ = e.joint_state()
    assert np.abs(q - q0).max() > 0.05


def test_torques_clipped_to_the_effort_limits():
    e = MujocoEngine.for_robot("hoap2")
    tau = np.zeros(e.nj)
    tau[3], tau[5] = 20.0, -9.0
    applied, sat = e.apply_torques(tau)
    assert applied[3] == 9.0 and applied[5] == -9.0 and sat == 1 << 3


def test_push_changes_the_momentum_by_the_impulse():
    """A push for one step of a robot in the air: the linear momentum changes by (F + m g) dt,
    the angular momentum about the CoM by ((p - r_com) x F) dt."""
    e = MujocoEngine.for_robot("hoap2")
    e.set_state(np.zeros(e.nj), [0, 0, 1.0])
    m, d = e.model, e.data
    mujoco.mj_subtreeVel(m, d)
    p0, l0 = e.mass * d.subtree_linvel[0].copy(), d.subtree_angmom[0].copy()
    f, point_b = np.array([3.0, -2.0, 1.0]), np.array([0.02, 0.01, 0.05])
    p_w = d.xpos[e.pm.base_body] + d.xmat[e.pm.base_body].reshape(3, 3) @ point_b
    r_com = d.subtree_com[0].copy()
    e.apply_push(f, point_b)
    e.step()
    mujoco.mj_subtreeVel(m, d)
    dp = e.mass * d.subtree_linvel[0] - p0
    assert np.allclose(dp, (f + e.mass * np.array([0, 0, -9.81])) * e.dt, atol=1e-6)
    assert np.allclose(d.subtree_angmom[0] - l0, np.cross(p_w - r_com, f) * e.dt, atol=1e-6)
    e.step()  # the push lasts one step
    mujoco.mj_subtreeVel(m, d)
    assert np.allclose(e.mass * d.subtree_linvel[0] - p0 - dp, e.mass * np.array([0, 0, -9.81]) * e.dt, atol=1e-6)


def test_stairs_terrain_is_the_plans_boxes():
    """The terrain geoms are the plan's boxes (centre and half extents) on the ground plane."""
    boxes = load_plan("stairs").terrain
    e = MujocoEngine.for_robot("hoap2", terrain=boxes)
    m = e.model
    assert m.geom("ground").type == mujoco.mjtGeom.mjGEOM_PLANE
    for i, b in enumerate(boxes):
        g = m.geom(f"terrain_box_{i}")
        assert np.allclose(g.pos, b.center) and np.allclose(g.size, b.half_extents)


def test_the_factory_builds_it_and_names_an_unknown_engine():
    """`--engine mujoco` is the factory's MujocoEngine; an unknown name is an EngineError that
    lists the engines."""
    from dcmwalk_harness.engine import EngineError, EngineSetup, make_engine

    setup = EngineSetup(robot=R.DEFAULT, facts=R.facts(R.DEFAULT))
    e = make_engine("mujoco", setup)
    assert isinstance(e, MujocoEngine) and e.nj == 20 and e.mass == pytest.approx(6.243169, abs=1e-6)
    with pytest.raises(EngineError, match=r"unknown engine 'mujocoo' \(engines: .*mujoco"):
        make_engine("mujocoo", setup)


def test_a_bad_model_is_an_engine_error(tmp_path):
    """A bad MJCF reaches the loop as EngineError (the plant's setup error), naming the file."""
    from dcmwalk_harness.engine import EngineError

    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco>")
    with pytest.raises(EngineError, match="bad.xml: MuJoCo cannot parse it"):
        MujocoEngine.for_robot("g1", mjcf=str(bad))


@pytest.mark.parametrize("robot", ["hoap2", "g1"])
def test_rigid_body_dynamics_agree_with_pybullet(robot, tmp_path, monkeypatch):
    """Two engines as each other's oracle: the same robot (its URDF on both: for G1 MuJoCo's
    URDF build, the mjlab MJCF's armature left out) in the air, the same random posture, base
    pose and joint torques: one step's joint accelerations agree to 1e-6 of the largest,
    the base's angular acceleration to 1e-5 rad/s^2, the sole poses to 1 um."""
    from dcmwalk_harness.engine import EngineSetup, make_engine
    from dcmwalk_harness.engines import mujoco_model as M

    text = open(M.SETTINGS).read()
    only = tmp_path / "urdf_only.toml"  # no [robots.*]: every robot from its URDF, its own collisions
    only.write_text(text[:text.index("[robots.g1]")].replace("enabled = true", "enabled = false"))
    monkeypatch.setenv("DCMWALK_MUJOCO_SETTINGS", str(only))
    desc = R.description_path(robot)
    setup = EngineSetup(robot=desc, facts=R.facts(desc))
    pb, mj = make_engine("pybullet", setup), make_engine("mujoco", setup)
    try:
        assert pb.names == mj.names
        rng = np.random.default_rng(1)
        q = np.clip(rng.normal(0, 0.3, pb.nj), pb.lower + 0.1, pb.upper - 0.1)
        tau = rng.normal(0, 1, pb.nj) * pb.effort_limit * 0.05
        quat = np.array([0.1, -0.05, 0.2, 1.0]) / np.linalg.norm([0.1, -0.05, 0.2, 1.0])
        pb.robot.set_state(q, [0, 0, 2.0], quat)
        mj.set_state(q, [0, 0, 2.0], quat)
        acc = []
        for e in (pb, mj):
            e.release()
            t0 = e.truth()
            e.apply_torques(tau)
            e.step()
            t1 = e.truth()
            acc.append(((t1.qd - t0.qd) / e.dt, (t1.omega_base_w - t0.omega_base_w) / e.dt, t1.sole_poses))
        assert np.abs(acc[0][0] - acc[1][0]).max() < 1e-6 * np.abs(acc[0][0]).max()
        assert np.abs(acc[0][1] - acc[1][1]).max() < 1e-5
        for (p0, _), (p1, _) in zip(acc[0][2], acc[1][2]):
            assert np.linalg.norm(p0 - p1) < 1e-6
    finally:
        pb.close()
        mj.close()


def test_the_robot_doubles_mujoco_engine_stands_in_the_crouch():
    """unitree.engines.MujocoDoubleEngine (the G1 double of issue 26 on this plant): joints in
    the double's order (any permutation of the description's), the crouch held by the plant's
    servo for 0.3 s: base upright and still, the IMU at rest (quaternion upright, gyro ~0,
    specific force ~ +g up)."""
    from dcmwalk_harness.unitree.engines import G, MujocoDoubleEngine

    desc = R.description_path("g1")
    names = list(reversed(R.facts(desc).joint_order))
    q0 = crouch_posture(names, "flat", desc)
    e = MujocoDoubleEngine(names, q0)
    e.hold(q0)
    for _ in range(300):
        e.step(np.zeros(len(names)))
    q, _ = e.joint_state()
    assert np.abs(q - q0).max() < 0.01
    quat, gyro, f = e.imu()
    e.step(np.zeros(len(names)))
    quat, gyro, f = e.imu()
    assert abs(quat[0]) > 0.9999 and np.abs(gyro).max() < 0.01
    assert abs(f[2] - G) < 0.1 and np.abs(f[:2]).max() < 0.1
    tr = e.truth()
    assert tr["tilt_deg"] < 0.5 and tr["base_height_m"] > 0.6
