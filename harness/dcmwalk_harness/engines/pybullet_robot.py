"""A robot of a description in one pybullet client: joint bookkeeping, base-link frame
conversion, sole frames, contact wrenches, motors (used by pybullet_engine.PybulletEngine).

pybullet pitfalls handled here: with URDF_USE_INERTIA_FROM_FILE the base pose pybullet reports
is the base's principal-inertia frame (link = inertial · local_inertial⁻¹, v = v_com + ω × (r_link
− r_com)); its default velocity motors hold the joints until disabled; `resetJointState` does
not check limits (pybullet enforces them when stepping)."""
import math

import numpy as np

from .. import urdf as U
from ..engine import add_wrench


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class Robot:
    """The robot of `facts` (robot.RobotFacts) loaded from `urdf` into pybullet client `cid`:
    the model's joint order (the URDF's revolute joints in file order, pybullet indices mapped by
    name, fixed joints skipped), sole frames (a URDF link, or an `[[extra_frames]]` entry: parent
    link pose ∘ offset), the contact links of each foot, the URDF's effort and velocity limits."""

    def __init__(self, p, cid, facts, urdf, foot_friction=1.0):
        self.p, self.cid, self.facts, self.urdf = p, cid, facts, urdf
        self.body = p.loadURDF(urdf, [0, 0, 0.5], flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        index, parent, jtype = self._joint_table()
        self._joints(U.joint_order(urdf), index)
        self.base_height_flat_m = facts.base_height_flat_m
        self.sole_frames = self._sole_frames()
        self.soles = tuple(link for link, _ in self.sole_frames)
        self.contact_links = tuple(_rigid_group(link, parent, jtype, p.JOINT_FIXED) for link in self.soles)
        self.feet = tuple(g[0] for g in self.contact_links)
        dyn = p.getDynamicsInfo(self.body, -1, physicsClientId=cid)
        # Base inertial frame in the base-link frame (pybullet reports the base at this frame).
        self.base_inertial = (dyn[3], dyn[4])
        self.base_inertial_inv = p.invertTransform(dyn[3], dyn[4])
        self.mass = self.total_mass()
        self._zero_damping(foot_friction)
        self.disable_motors()

    def _joint_table(self):
        p, cid = self.p, self.cid
        index, self.link, parent, jtype = {}, {}, {}, {}
        for i in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, i, physicsClientId=cid)
            self.link[info[12].decode()] = i
            index[info[1].decode()] = (i, info)
            parent[i], jtype[i] = info[16], info[2]
        self.link.setdefault(p.getBodyInfo(self.body, physicsClientId=cid)[0].decode(), -1)
        return index, parent, jtype

    def _joints(self, order, index):
        self.joints, self.names, effort, vel, lower, upper = [], [], [], [], [], []
        for name in order:
            i, info = index[name]
            self.joints.append(i)
            self.names.append(name)
            lower.append(info[8])
            upper.append(info[9])
            effort.append(info[10])
            vel.append(info[11])
        self.nj = len(self.joints)
        if tuple(self.names) != self.facts.joint_order:
            raise RuntimeError(f"{self.urdf}: joints {self.names} differ from {self.facts.path}'s model "
                               f"({list(self.facts.joint_order)})")
        self.lower, self.upper = lower, upper
        self.effort, self.vel_limit = np.array(effort), np.array(vel)

    def _sole_frames(self):
        """(pybullet link, offset pose or None) of each foot's sole frame, the facts' feet order."""
        extra = {e["name"]: e for e in self.facts.raw["robot"].get("extra_frames", [])}
        out = []
        for name in self.facts.feet:
            if name in self.link:
                out.append((self.link[name], None))
            elif name in extra:
                e = extra[name]
                # URDF rpy (R = Rz Ry Rx) is pybullet's Euler convention.
                rpy = [math.radians(a) for a in e["rpy_deg"]]
                out.append((self.link[e["parent"]], (
                    tuple(e["xyz_m"]), self.p.getQuaternionFromEuler(rpy, physicsClientId=self.cid))))
            else:
                raise RuntimeError(f"{self.facts.path}: sole frame {name!r} is neither a link of {self.urdf} "
                                   "nor an extra frame")
        return out

    def _zero_damping(self, foot_friction):
        p, cid = self.p, self.cid
        for i in range(-1, p.getNumJoints(self.body, physicsClientId=cid)):
            p.changeDynamics(self.body, i, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             restitution=0.0, physicsClientId=cid)
        for g in self.contact_links:
            for f in g:
                p.changeDynamics(self.body, f, lateralFriction=foot_friction, physicsClientId=cid)

    # --- motors ---------------------------------------------------------------------------
    def disable_motors(self):
        """Zero-force velocity motors: pybullet's default motors would otherwise hold the joints."""
        self.p.setJointMotorControlArray(self.body, self.joints, self.p.VELOCITY_CONTROL,
                                         forces=[0.0] * self.nj, physicsClientId=self.cid)

    def position_motors(self, q_target, qd_target):
        """pybullet's implicit position motors (settle, hold), force limited to the URDF effort."""
        self.p.setJointMotorControlArray(self.body, self.joints, self.p.POSITION_CONTROL,
                                         targetPositions=list(q_target), targetVelocities=list(qd_target),
                                         forces=list(self.effort), physicsClientId=self.cid)

    def torque_motors(self, tau):
        """Joint torques for the next step (no clipping here)."""
        self.p.setJointMotorControlArray(self.body, self.joints, self.p.TORQUE_CONTROL,
                                         forces=list(tau), physicsClientId=self.cid)

    # --- masses -----------------------------------------------------------------------------
    def scale_masses(self, mass_scale, base_mass_scale):
        """Every link's mass and principal inertia × mass_scale, the base link's × base_mass_scale
        on top (a uniform density change: CoM and inertia axes stay)."""
        p, cid = self.p, self.cid
        for i in range(-1, p.getNumJoints(self.body, physicsClientId=cid)):
            k = mass_scale * (base_mass_scale if i == -1 else 1.0)
            if k == 1.0:
                continue
            dyn = p.getDynamicsInfo(self.body, i, physicsClientId=cid)
            p.changeDynamics(self.body, i, mass=dyn[0] * k, localInertiaDiagonal=[k * x for x in dyn[2]],
                             physicsClientId=cid)
        self.mass = self.total_mass()

    def total_mass(self):
        return sum(self.p.getDynamicsInfo(self.body, i, physicsClientId=self.cid)[0]
                   for i in range(-1, self.p.getNumJoints(self.body, physicsClientId=self.cid)))

    # --- state ----------------------------------------------------------------------------
    def joint_state(self):
        st = self.p.getJointStates(self.body, self.joints, physicsClientId=self.cid)
        return np.array([s[0] for s in st]), np.array([s[1] for s in st])

    def base_link_pose(self):
        """Base-link origin and quaternion (x,y,z,w) in world, and the base CoM: inertial pose ·
        inverse(local inertial)."""
        p_c, q_c = self.p.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)
        pos, orn = self.p.multiplyTransforms(p_c, q_c, *self.base_inertial_inv)
        return np.array(pos), np.array(orn), np.array(p_c)

    def base_link_twist(self, r_base_w, r_com_w):
        """(v of the base-link origin, ω), world: v = v_com + ω × (r_base − r_com)."""
        v_c, w = self.p.getBaseVelocity(self.body, physicsClientId=self.cid)
        w = np.array(w)
        return np.array(v_c) + _cross(w, r_base_w - r_com_w), w

    def set_state(self, q, r_base_w, quat_base_w=(0, 0, 0, 1)):
        """Joints and base-link pose, zero velocities (no limit check: pybullet enforces them when stepping)."""
        for j, qj in zip(self.joints, q):
            self.p.resetJointState(self.body, j, float(qj), 0.0, physicsClientId=self.cid)
        pos, orn = self.p.multiplyTransforms(list(r_base_w), list(quat_base_w), *self.base_inertial)
        self.p.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=self.cid)
        self.p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)

    def sole_positions(self):
        return [r for r, _ in self.sole_poses()]

    def sole_poses(self):
        """[(origin (3,), quaternion x,y,z,w)] of the sole frames (right, left), world."""
        ls = self.p.getLinkStates(self.body, list(self.soles), computeForwardKinematics=1, physicsClientId=self.cid)
        out = []
        for s, (_, off) in zip(ls, self.sole_frames):
            pos, orn = (s[4], s[5]) if off is None else self.p.multiplyTransforms(s[4], s[5], *off)
            out.append((np.array(pos), np.array(orn)))
        return out

    def stand_on_ground(self, q, ground_z=0.0):
        """Sets the joints, base upright, and lowers the base until the lower sole is on z = ground_z."""
        self.set_state(q, [0.0, 0.0, 0.5])
        z = min(s[2] for s in self.sole_positions())
        self.set_state(q, [0.0, 0.0, 0.5 - z + ground_z])

    def foot_wrenches(self, sole_w=None):
        """Per foot ([f; m] world-aligned about the sole-frame origin, contact flag): sum over
        getContactPoints of normal force along the normal on B (pointing to the robot) plus both
        lateral friction forces, at the contact position on the terrain."""
        p = self.p
        if sole_w is None:
            sole_w = self.sole_positions()
        out = []
        for links, r_s in zip(self.contact_links, sole_w):
            r_s = [float(x) for x in r_s]
            w = [0.0] * 6
            contact = 0
            for c in (c for foot in links
                      for c in p.getContactPoints(bodyA=self.body, linkIndexA=foot, physicsClientId=self.cid)):
                (n0, n1, n2), (a0, a1, a2), (b0, b1, b2) = c[7], c[11], c[13]
                fn, fa, fb = c[9], c[10], c[12]
                f = (fn * n0 + fa * a0 + fb * b0, fn * n1 + fa * a1 + fb * b1, fn * n2 + fa * a2 + fb * b2)
                add_wrench(w, 1.0, f, c[6], r_s)
                contact |= int(fn > 0.0)
            out.append((np.array(w), contact))
        return out


def _rigid_group(i, parent, jtype, fixed):
    """Contact links of a foot: its rigid body (the links joined to link `i` by fixed joints),
    the moving link first."""
    children = {}
    for k, pk in parent.items():
        children.setdefault(pk, []).append(k)
    while i >= 0 and jtype[i] == fixed:
        i = parent[i]
    group, todo = [], [i]
    while todo:
        k = todo.pop(0)
        group.append(k)
        todo += [c for c in children.get(k, []) if jtype[c] == fixed]
    return group
