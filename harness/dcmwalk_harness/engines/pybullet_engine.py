"""The pybullet engine of the plant loop (engine.Engine).

Settings (docs/robustness.md; the project's facts): fixedTimeStep 1 ms, 50 solver iterations, no
sub-steps, gravity from the robot facts, restitution 0, no link or joint damping, effective
friction = the terrain's lateralFriction (Bullet multiplies both bodies' coefficients: the feet
get 1.0). The robot: the description's URDF through urdf.plant_urdf (pybullet_robot.Robot).

Perturbations: mass_scale / base_mass_scale scale each link's mass and principal inertia
(changeDynamics); com_offset_m moves every link's inertial origin in the URDF it loads
(urdf.com_offset_urdf, seeded); friction is the terrain's lateralFriction; solver_iterations is
numSolverIterations (None: 50); the joint friction is added to the commanded torques at the true
joint velocity (the hold's damping and position servo get none).
"""
import os
import shutil
import tempfile

import numpy as np

from .. import robot as robot_description
from .. import urdf as U
from ..angles import quat_to_matrix
from ..engine import DT, EngineError, Truth, ruckig_path, saturation
from ..terrain import build_terrain
from .pybullet_robot import Robot

SOLVER_ITERATIONS = 50
FOOT_FRICTION = 1.0


class PybulletEngine:
    """One robot in a pybullet client (DIRECT, or GUI with setup.gui)."""

    name = "pybullet"
    dt = DT
    settle_modes = ("ruckig", "stand")
    can_hold = True

    def __init__(self, setup):
        import pybullet as p

        self.p = p
        self.pert = setup.perturbation
        self.cid = p.connect(p.GUI if setup.gui else p.DIRECT)
        try:
            self._world(setup)
            self.robot = self._load(setup)
        except (RuntimeError, OSError, KeyError, ValueError) as e:
            p.disconnect(self.cid)
            raise EngineError(f"pybullet: {e}") from None
        r = self.robot
        self.names, self.nj = list(r.names), r.nj
        self.effort_limit, self.vel_limit = r.effort, r.vel_limit
        self.lower, self.upper = np.array(r.lower), np.array(r.upper)
        self.base_height_flat_m = r.base_height_flat_m
        self.mass = r.mass
        self._truth = None

    def _world(self, setup):
        p, cid = self.p, self.cid
        iters = self.pert.solver_iterations
        p.setGravity(*setup.facts.gravity_w(), physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=DT, numSolverIterations=SOLVER_ITERATIONS if iters is None else iters,
                                    numSubSteps=0, physicsClientId=cid)
        build_terrain(p, cid, setup.terrain, self.pert.friction, setup.unplanned)

    def _load(self, setup):
        """The robot from the plant URDF (com-offset variant when asked), masses scaled."""
        tmp = tempfile.mkdtemp(prefix="dcmwalk-plant-")
        try:
            src = setup.urdf or robot_description.urdf_path(setup.robot)
            urdf = U.plant_urdf(src, tmp, robot_description.package_dirs(), U.sole_frames(setup.facts))
            if self.pert.com_offset_m > 0:
                com = os.path.join(tmp, os.path.splitext(os.path.basename(src))[0] + "_com.urdf")
                U.com_offset_urdf(urdf, com, self.pert.com_offset_m, self.pert.seed)
                urdf = com
            robot = Robot(self.p, self.cid, setup.facts, urdf, foot_friction=FOOT_FRICTION)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        robot.scale_masses(self.pert.mass_scale, self.pert.base_mass_scale)
        return robot

    # --- phases -----------------------------------------------------------------------------
    def settle(self, q0, settle_s, mode):
        r = self.robot
        self._truth = None
        if mode == "stand":
            r.stand_on_ground(q0)
            return 0.0
        if mode != "ruckig":
            raise EngineError(f"pybullet: settle mode {mode!r} (modes: {', '.join(self.settle_modes)})")
        r.stand_on_ground(np.zeros(self.nj))
        k = 0
        for q, qd in ruckig_path(q0, self.base_height_flat_m):
            r.position_motors(q, qd)
            self.step()
            k += 1
        for _ in range(int(round(settle_s / DT))):
            r.position_motors(q0, np.zeros(self.nj))
            self.step()
            k += 1
        return k * DT

    def release(self):
        self.robot.disable_motors()

    def hold(self, q_hold):
        self.robot.position_motors(q_hold, np.zeros(self.nj))

    def damp(self, kd):
        _, qd = self.robot.joint_state()
        tau, _ = saturation(-kd * qd, self.effort_limit)
        self.robot.torque_motors(tau)

    # --- a tick -----------------------------------------------------------------------------
    def apply_torques(self, tau):
        tau_c, sat = saturation(tau, self.effort_limit)
        self.robot.torque_motors(tau_c + self.pert.joint_friction_torque(self._last().qd))
        return tau_c, sat

    def apply_push(self, force_w, point_b):
        t = self._last()
        point_w = t.r_base_w + quat_to_matrix(t.quat_base_w) @ np.asarray(point_b)
        self.p.applyExternalForce(self.robot.body, -1, list(force_w), point_w.tolist(), self.p.WORLD_FRAME,
                                  physicsClientId=self.cid)

    def step(self):
        self.p.stepSimulation(physicsClientId=self.cid)
        self._truth = None

    def truth(self):
        """The state after the last step (read in the order of the pybullet calls: joints, base,
        soles, contact points)."""
        r = self.robot
        q, qd = r.joint_state()
        r_b, quat_b, r_c = r.base_link_pose()
        v_b, w_b = r.base_link_twist(r_b, r_c)
        soles = r.sole_poses()
        (wr, cr), (wl, cl) = r.foot_wrenches([pos for pos, _ in soles])
        self._truth = Truth(q=q, qd=qd, r_base_w=r_b, quat_base_w=quat_b, v_base_w=v_b, omega_base_w=w_b,
                            wrench_r=wr, wrench_l=wl, contact_r=cr, contact_l=cl, sole_poses=soles)
        return self._truth

    def _last(self):
        return self._truth if self._truth is not None else self.truth()

    def close(self):
        if self.cid is not None:
            self.p.disconnect(self.cid)
            self.cid = None
