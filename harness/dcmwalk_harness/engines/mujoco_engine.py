"""The MuJoCo engine of the plant loop (the Engine contract of harness/dcmwalk_harness/engine.py;
model and settings: mujoco_model.py, mujoco_plant.toml, docs/mujoco.md). Usable on its own as
a robot double (construct it from a robot description and/or an MJCF, step it, read the
truth), without the plant loop or IPC.

The state after the step: MuJoCo's mj_step computes the kinematics (site poses, contacts,
sensors) of the state *before* it integrates. The engine splits it: `step()` runs mj_step2 (the
ctrl set since the last step: motor torques or the servo, pushes), keeps the contact forces
that acted over that step, then mj_step1 of the new state (kinematics, contacts, velocities:
no control input enters it). `truth()` thus reads qpos/qvel and the kinematics of the same,
after-step state (harness/tests/test_mujoco_engine.py checks it against a fresh mj_forward), and
the contact wrenches of the step that led to it, as pybullet's getContactPoints after
stepSimulation.

Perturbations (harness/plant.toml [perturbation], plus friction and solver settings): masses,
base mass, CoM offsets on the compiled model (mj_setConst after); joint viscous damping as
MuJoCo joint damping, Coulomb friction as frictionloss; friction as the terrain geoms' (they
have contact priority: every robot-terrain contact takes it); solver iterations/tolerance as
opt.iterations/opt.tolerance (mujoco_model.perturb, build).
"""
import mujoco
import numpy as np

from .. import robot as robot_description
from ..engine import DT, EngineError, EngineSetup, Perturbation, Truth, add_wrench, ruckig_path, saturation
from . import mujoco_model


def _xyzw(q_wxyz):
    return np.array([q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0]])


class MujocoEngine:
    """A robot description on MuJoCo (engine.Engine). `setup.model`: an MJCF to use instead of
    the robot's own MuJoCo model (mujoco_plant.toml `[robots.<name>]`, else its URDF); its
    joints are checked against the description. `settings`: mujoco_plant.toml's content
    (default: the file). Without the plant loop: `MujocoEngine.for_robot("g1")`."""

    name = "mujoco"
    settle_modes = ("ruckig", "stand")
    can_hold = True

    def __init__(self, setup: EngineSetup, settings=None):
        pert = setup.perturbation
        if setup.unplanned is not None:
            raise EngineError("--unplanned-terrain: pybullet only (the MuJoCo model has no unplanned terrain yet)")
        try:
            self.pm = mujoco_model.build(setup.robot, urdf=setup.urdf, mjcf=setup.model, terrain=setup.terrain,
                                         friction=pert.friction, solver_iterations=pert.solver_iterations,
                                         solver_tolerance=pert.solver_tolerance, settings=settings,
                                         gravity_m_s2=setup.facts.gravity_m_s2)
        except mujoco_model.ModelError as e:
            raise EngineError(str(e)) from None
        links = mujoco_model.urdf_inertial_links(self.pm.info["urdf"]) if self.pm.info["from_urdf"] else None
        mujoco_model.perturb(self.pm, pert, links)
        self.description = setup.robot
        self.model, self.data = self.pm.model, mujoco.MjData(self.pm.model)
        m = self.model
        if abs(m.opt.timestep - DT) > 1e-15:
            raise EngineError(f"mujoco_plant.toml physics.timestep_s = {m.opt.timestep}: the tick is {DT} s")
        self.dt = DT
        self.names = list(self.pm.names)
        if tuple(self.names) != tuple(setup.facts.joint_order):
            raise EngineError(f"{self.pm.source}: joints {self.names} are not the description's "
                              f"{list(setup.facts.joint_order)}")
        self.nj = len(self.names)
        self.effort_limit = self.pm.effort.copy()
        self.vel_limit = self.pm.vel_limit.copy()
        jid = [m.joint(n).id for n in self.names]
        self.lower, self.upper = m.jnt_range[jid, 0].copy(), m.jnt_range[jid, 1].copy()
        self.mass = float(m.body_subtreemass[0])
        self.base_height_flat_m = setup.facts.base_height_flat_m
        self._foot_of_geom = np.full(m.ngeom, -1)
        for k, bodies in enumerate(self.pm.foot_bodies):
            for g in range(m.ngeom):
                if m.geom_bodyid[g] in bodies:
                    self._foot_of_geom[g] = k
        self._wrench = [np.zeros(6), np.zeros(6)]
        self._contact = [0, 0]
        self._f6 = np.zeros(6)
        self.release()
        mujoco.mj_forward(m, self.data)

    @classmethod
    def for_robot(cls, robot="hoap2", mjcf=None, terrain=(), perturbation=Perturbation(), urdf=None, settings=None):
        """The engine of a robot (a name: models/<name>.toml, or a description path) on its own,
        e.g. as a robot double (no plant loop, no IPC)."""
        if not str(robot).endswith(".toml"):
            robot = robot_description.description_path(robot)
        setup = EngineSetup(robot=robot, facts=robot_description.facts(robot), urdf=urdf, model=mjcf,
                            terrain=tuple(terrain), perturbation=perturbation)
        return cls(setup, settings)

    # --- state -------------------------------------------------------------------------------
    def set_state(self, q, r_base_w, quat_base_xyzw=(0, 0, 0, 1)):
        """Joints and base-link pose, zero velocities, kinematics of that state."""
        d, pm = self.data, self.pm
        d.qvel[:] = 0.0
        d.qpos[pm.qadr] = q
        a = pm.base_qadr
        d.qpos[a:a + 3] = r_base_w
        x, y, z, w = quat_base_xyzw
        d.qpos[a + 3:a + 7] = [w, x, y, z]
        d.ctrl[:] = 0.0
        d.xfrc_applied[:] = 0.0
        mujoco.mj_forward(self.model, d)
        self._wrench, self._contact = [np.zeros(6), np.zeros(6)], [0, 0]

    def joint_state(self):
        return self.data.qpos[self.pm.qadr].copy(), self.data.qvel[self.pm.dadr].copy()

    def sole_poses(self):
        """[(origin (3,), quaternion x,y,z,w)] of the sole frames (right, left), world."""
        out = []
        for s in self.pm.sole_sites:
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, self.data.site_xmat[s])
            out.append((self.data.site_xpos[s].copy(), _xyzw(q)))
        return out

    def stand_on_ground(self, q, ground_z=0.0):
        """The joints `q`, base upright, lowered until the lower sole is on z = ground_z."""
        self.set_state(q, [0.0, 0.0, 1.0])
        z = min(p[2] for p, _ in self.sole_poses())
        self.set_state(q, [0.0, 0.0, 1.0 - z + ground_z])

    def truth(self):
        """The state after the last step (the module docstring): joints, base-link pose and
        twist (world), the contact wrenches of that step about the sole origins (world axes),
        contact flags, sole poses."""
        d, pm = self.data, self.pm
        q, qd = self.joint_state()
        a, v = pm.base_qadr, pm.base_dadr
        R = d.xmat[pm.base_body].reshape(3, 3)
        return Truth(q=q, qd=qd, r_base_w=d.qpos[a:a + 3].copy(), quat_base_w=_xyzw(d.qpos[a + 3:a + 7]),
                     v_base_w=d.qvel[v:v + 3].copy(), omega_base_w=R @ d.qvel[v + 3:v + 6],
                     wrench_r=self._wrench[0].copy(), wrench_l=self._wrench[1].copy(),
                     contact_r=self._contact[0], contact_l=self._contact[1], sole_poses=self.sole_poses())

    def _contact_wrenches(self):
        """Per foot: [f; m] on the robot (world axes, about the sole origin at the step's start)
        summed over its geoms' contacts, and whether any pushes (normal force > 0); plain floats
        (engine.add_wrench)."""
        m, d = self.model, self.data
        w, on = [[0.0] * 6, [0.0] * 6], [0, 0]
        n = d.ncon
        if n:
            con = d.contact
            k1, k2 = self._foot_of_geom[con.geom1].tolist(), self._foot_of_geom[con.geom2].tolist()
            frames, points = con.frame.tolist(), con.pos.tolist()
            soles = [d.site_xpos[s].tolist() for s in self.pm.sole_sites]
            for i in range(n):
                if k1[i] < 0 and k2[i] < 0:
                    continue
                mujoco.mj_contactForce(m, d, i, self._f6)
                f_n, f_a, f_b = self._f6[:3].tolist()
                # The contact frame's rows: normal (geom1 -> geom2), two tangents; the force is
                # geom1's on geom2: +f on the foot that is geom2, -f on the foot that is geom1.
                r = frames[i]
                f = [f_n * r[j] + f_a * r[3 + j] + f_b * r[6 + j] for j in range(3)]
                for k, sign in ((k2[i], 1.0), (k1[i], -1.0)):
                    if k >= 0:
                        add_wrench(w[k], sign, f, points[i], soles[k])
                        on[k] |= int(f_n > 0.0)
        return [np.array(w[0]), np.array(w[1])], on

    # --- actuation ---------------------------------------------------------------------------
    def _servo_on(self, on):
        """The position servos (actuator group SERVO_GROUP) on or off; the motors stay on (with
        zero ctrl while the servo holds, unless damp() sets them)."""
        m = self.model
        if on:
            m.opt.disableactuator &= ~(1 << mujoco_model.SERVO_GROUP)
        else:
            m.opt.disableactuator |= 1 << mujoco_model.SERVO_GROUP

    def release(self):
        """Hand-over: from now on only the commanded motor torques act."""
        self._servo_on(False)
        self.data.ctrl[:self.nj] = 0.0

    def hold(self, q_hold):
        """The position servo on `q_hold` (implicit damping, force limited to the effort)."""
        self._servo_target(q_hold)

    def _servo_target(self, q_ref, qd_ref=None):
        """Servo on (q_ref, qd_ref): kp (q_ref - q) + kv (qd_ref - qd) = kp ctrl - kp q - kv qd with
        ctrl = q_ref + kv/kp qd_ref."""
        self._servo_on(True)
        self.data.ctrl[:self.nj] = 0.0
        ctrl = np.asarray(q_ref, dtype=float)
        if qd_ref is not None:
            m = self.model
            ctrl = ctrl - m.actuator_biasprm[self.nj:, 2] / m.actuator_gainprm[self.nj:, 0] * np.asarray(qd_ref)
        self.data.ctrl[self.nj:] = ctrl

    def damp(self, kd):
        """Joint damping torque -kd*qd (the current velocity) for the next step, on the motors."""
        _, qd = self.joint_state()
        self.apply_torques(-kd * qd)

    def apply_torques(self, tau):
        """Motor torques for the next step, clipped to the effort limits. Returns (applied, the
        saturation bit mask). The joint-friction perturbation acts in the model (joint damping,
        frictionloss: mujoco_model.perturb), not as a torque added here."""
        tau_c, sat = saturation(np.asarray(tau, dtype=float), self.effort_limit)
        self.data.ctrl[:self.nj] = tau_c
        return tau_c, sat

    def apply_push(self, force_w, point_b):
        """A world force at a base-link point (m, base frame) for the next step."""
        d, b = self.data, self.pm.base_body
        p_w = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.asarray(point_b, dtype=float)
        f = np.asarray(force_w, dtype=float)
        d.xfrc_applied[b, :3] += f
        d.xfrc_applied[b, 3:] += np.cross(p_w - d.xipos[b], f)

    # --- time --------------------------------------------------------------------------------
    def step(self):
        """Advance dt: mj_step2 with the ctrl and pushes set, the step's contact wrenches, then
        mj_step1 of the new state (its kinematics and contacts; truth() reads them)."""
        m, d = self.model, self.data
        mujoco.mj_step2(m, d)
        self._wrench, self._contact = self._contact_wrenches()
        d.xfrc_applied[:] = 0.0  # pushes and motor torques act on one step (the contract)
        d.ctrl[:self.nj] = 0.0
        mujoco.mj_step1(m, d)

    def settle(self, q0, settle_s, mode="ruckig"):
        """The initial posture. 'stand': `q0` set, soles on the ground, zero velocity (0 s);
        'ruckig': from the zero posture on the ground to `q0` along engine.ruckig_path under
        the position servo (its velocity fed forward), then `settle_s` held there. Returns the
        simulated seconds used; the servo stays on until release()."""
        if mode == "stand":
            self.stand_on_ground(q0)
            return 0.0
        if mode != "ruckig":
            raise EngineError(f"settle mode {mode!r}: the MuJoCo engine has {', '.join(self.settle_modes)}")
        self.stand_on_ground(np.zeros(self.nj))
        k = 0
        for q_ref, qd_ref in ruckig_path(q0, self.base_height_flat_m, self.dt):
            self._servo_target(q_ref, qd_ref)
            self.step()
            k += 1
        self.hold(q0)
        for _ in range(int(round(settle_s / self.dt))):
            self.step()
            k += 1
        return k * self.dt

    def close(self):
        """Nothing to free (the model and data are Python objects)."""
