"""Physics behind the robot double: the small interface `Engine` (joint state, IMU, step with
joint torques, ground truth) and two engines: `RotorEngine` (every joint an independent
damped rotor on a fixed, upright base: the trivial engine of the fault tests) and
`PybulletEngine` (the pybullet G1 of `engines.pybullet_robot.Robot`, floating base on the
ground) and `MujocoDoubleEngine` (the MuJoCo plant's G1, mjlab's MJCF with the motors' armature).
"""
import numpy as np

from .. import angles

G = 9.81


class RotorEngine:
    """Joint j: I q̈ = τ − b q̇ (I = 0.05 kg m², b = 0.01), base fixed and upright."""

    def __init__(self, names, q0, dt=0.001, inertia=0.05, friction=0.01):
        self.names, self.dt = list(names), dt
        self.q = np.array(q0, dtype=float)
        self.dq = np.zeros(len(names))
        self.inertia, self.friction = inertia, friction
        self.mass_kg = float("nan")  # no body: no weight on the feet
        self.t = 0.0

    def joint_state(self):
        return self.q.copy(), self.dq.copy()

    def imu(self):
        """quaternion (w, x, y, z), gyro and specific force in IMU axes."""
        return np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, G])

    def step(self, tau):
        acc = (np.asarray(tau) - self.friction * self.dq) / self.inertia
        self.dq += acc * self.dt
        self.q += self.dq * self.dt
        self.t += self.dt

    def truth(self):
        return {"t": self.t, "base_height_m": float("nan"), "tilt_deg": 0.0}


class PybulletEngine:
    """The G1 of `engines.pybullet_robot.Robot` (the plants' robot: the description's facts, its
    URDF through urdf.plant_urdf) in pybullet (DIRECT), set in the crouch on the ground."""

    def __init__(self, names, q0, dt=0.001, description=None):
        import shutil
        import tempfile

        import pybullet as pb
        from .. import robot as robot_description, urdf as U
        from ..engines.pybullet_robot import Robot

        self.pb, self.dt, self.names = pb, dt, list(names)
        self.cid = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, -G, physicsClientId=self.cid)
        pb.setTimeStep(dt, physicsClientId=self.cid)
        self._plane()
        desc = description or robot_description.description_path("g1")
        facts = robot_description.facts(desc)
        tmp = tempfile.mkdtemp(prefix="dcmwalk-double-")
        try:
            urdf = U.plant_urdf(robot_description.urdf_path(desc), tmp, robot_description.package_dirs())
            self.robot = Robot(pb, self.cid, facts, urdf)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        order = [self.robot.names.index(n) for n in names]
        self.order = np.array(order)
        q_urdf = np.zeros(len(names))
        q_urdf[self.order] = q0
        self.robot.stand_on_ground(q_urdf)
        self.robot.disable_motors()
        self.mass_kg = self.robot.total_mass()
        self.v_prev, self.t_prev = np.zeros(3), None
        self.t = 0.0

    def _plane(self):
        pb = self.pb
        col = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=self.cid)
        pb.createMultiBody(0, col, physicsClientId=self.cid)

    def joint_state(self):
        q, dq = self.robot.joint_state()
        return np.asarray(q)[self.order], np.asarray(dq)[self.order]

    def imu(self):
        r, quat, rc = self.robot.base_link_pose()
        v, w = self.robot.base_link_twist(r, rc)
        R = np.array(self.pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        # The origin's acceleration over the time since the last call (a publish period).
        dt = self.dt if self.t_prev is None or self.t <= self.t_prev else self.t - self.t_prev
        a = np.zeros(3) if self.t_prev is None else (np.asarray(v) - self.v_prev) / dt
        self.v_prev, self.t_prev = np.asarray(v), self.t
        f = R.T @ (a + np.array([0.0, 0.0, G]))
        x, y, z, qw = quat
        return np.array([qw, x, y, z]), R.T @ np.asarray(w), f

    def hold(self, q):
        """pybullet's implicit position motors on `q` (Unitree's own stand until the bridge
        takes over; an explicit PD at these gains is unstable on the light wrist and ankle-roll
        links without the motors' armature)."""
        qu = np.zeros(len(self.names))
        qu[self.order] = q
        self.robot.position_motors(qu, np.zeros(len(self.names)))

    def release(self):
        self.robot.disable_motors()

    def step(self, tau):
        t = np.zeros(len(self.names))
        t[self.order] = tau
        self.robot.torque_motors(t)
        self.pb.stepSimulation(physicsClientId=self.cid)
        self.t += self.dt

    def truth(self):
        r, quat, _ = self.robot.base_link_pose()
        return {"t": self.t, "base_height_m": float(r[2]), "tilt_deg": angles.tilt_deg(quat)}


class MujocoDoubleEngine:
    """The G1 of the MuJoCo plant (engines.mujoco_engine.MujocoEngine: mjlab's MJCF with the
    motors' armature, docs/mujoco.md) on the ground, set in the crouch; the same members as
    `PybulletEngine`. Its physics step is the plant's 1 ms (the double's `--physics-dt`)."""

    def __init__(self, names, q0, dt=0.001, description=None):
        from .. import robot as robot_description
        from ..engines.mujoco_engine import MujocoEngine

        self.engine = MujocoEngine.for_robot(description or robot_description.description_path("g1"))
        if abs(dt - self.engine.dt) > 1e-12:
            raise ValueError(f"the MuJoCo double steps {self.engine.dt} s, not {dt} s (--physics-dt)")
        self.dt, self.names = dt, list(names)
        self.order = np.array([self.engine.names.index(n) for n in names])
        q_model = np.zeros(len(names))
        q_model[self.order] = q0
        self.engine.stand_on_ground(q_model)
        self.engine.release()
        self.mass_kg = self.engine.mass
        self.v_prev, self.t_prev = np.zeros(3), None
        self.t = 0.0

    def joint_state(self):
        q, dq = self.engine.joint_state()
        return q[self.order], dq[self.order]

    def imu(self):
        tr = self.engine.truth()
        x, y, z, qw = tr.quat_base_w
        R = angles.quat_to_matrix(tr.quat_base_w)
        dt = self.dt if self.t_prev is None or self.t <= self.t_prev else self.t - self.t_prev
        a = np.zeros(3) if self.t_prev is None else (tr.v_base_w - self.v_prev) / dt
        self.v_prev, self.t_prev = tr.v_base_w.copy(), self.t
        return np.array([qw, x, y, z]), R.T @ tr.omega_base_w, R.T @ (a + np.array([0.0, 0.0, G]))

    def hold(self, q):
        """The plant's position servo on `q` (Unitree's own stand until the bridge takes over)."""
        qm = np.zeros(len(self.names))
        qm[self.order] = q
        self.engine.hold(qm)

    def release(self):
        self.engine.release()

    def step(self, tau):
        t = np.zeros(len(self.names))
        t[self.order] = tau
        self.engine.apply_torques(t)
        self.engine.step()
        self.t += self.dt

    def truth(self):
        tr = self.engine.truth()
        return {"t": self.t, "base_height_m": float(tr.r_base_w[2]), "tilt_deg": angles.tilt_deg(tr.quat_base_w)}
