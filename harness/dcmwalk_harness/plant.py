"""pybullet plant process: steps the physics at 1 kHz in lockstep with a controller over
iceoryx2 (protocol: ipc/README.md). `python -m dcmwalk_harness.plant --help`. The robot is
HOAP-2 by default, any robot description with `--robot models/<robot>.toml` (`Robot`,
`plant_urdf`; docs/robots.md "G1 in pybullet").

Physics settings (shared/docs/facts.md): fixedTimeStep 1 ms, 50 solver iterations, no sub-steps,
gravity -9.81, restitution 0, no link/joint damping, effective friction 1.0 (Bullet multiplies
both bodies' lateralFriction: the feet get 1.0, the terrain `--friction`).
Sensors (encoders, driver velocity, IMU, attitude, F/T, latency) and plant-only perturbations
(masses, CoM offsets, joint friction): harness/plant.toml, `--plant-config`, flags
(sensors.py; docs/robustness.md). The gt_* fields of the sensor block stay exact.

Exit codes: 0 done (or the controller shut down cleanly), 2 bad arguments, 3 the controller
stopped answering (dead or stalled) / link failure, 4 handshake timeout, 5 the robot fell,
130 terminated by a signal.
"""
import argparse
import ctypes
import json
import math
import os
import sys
import time

import numpy as np

from . import ipc_types as T
from . import robot as robot_description
from .terrain import UNPLANNED_HELP, build_terrain, parse_unplanned

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_URDF = os.path.join(ROOT, "models", "hoap2.urdf")
DT = 1e-3
G_W = np.array([0.0, 0.0, -9.81])


EXIT_OK, EXIT_USAGE, EXIT_PEER, EXIT_HANDSHAKE, EXIT_FELL, EXIT_SIGNAL = 0, 2, 3, 4, 5, 130
FALL_BASE_Z = 0.12  # m: HOAP-2's base-link origin this close to the sole level = fallen
HOAP2_BASE_HEIGHT_M = 0.2102  # m: models/hoap2.toml base_height_flat_m (other robots: scaled)
NJ_MAX = T.NJ_MAX  # joints an IPC block carries
FALL_TILT_DEG = 60.0


def crouch_posture(names, scenario="flat", description=robot_description.DEFAULT):
    """Joint vector (rad, URDF order) of the initial walking crouch for `scenario` (its posture
    of the robot description, default models/hoap2.toml, method.md §3)."""
    return np.array(robot_description.crouch_rad(names, scenario, description))


def _unplanned(spec):
    """argparse type of `--unplanned-terrain`: the spec, checked."""
    try:
        parse_unplanned(spec)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return spec


def plant_terrain(args):
    """Terrain boxes: the `--plan` JSON's, else the scenario preset's (`dcmwalk plan`)."""
    from .scenarios import WalkPlan, load_plan

    if args.plan:
        with open(args.plan) as f:
            return WalkPlan.from_json(args.plan, json.load(f)).terrain
    return load_plan(args.scenario).terrain if args.scenario == "stairs" else []


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def quat_to_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def plant_urdf(src, out_dir, package_dirs=()):
    """The URDF pybullet loads for `src`: `src` itself when it needs no change (HOAP-2), else a
    copy in `out_dir` with (1) every mesh `<collision>` removed (the plant's contacts are the
    URDF's simple shapes: G1's four spheres per foot; pybullet checks no self-collision, and
    mesh collisions are slow), (2) the leaf links on fixed joints without `<inertial>` removed
    (pybullet would load each as 1 kg with unit inertia: facts.md; the model gives them no
    mass), (3) the visual meshes' `package://` / relative paths made absolute (for --gui)."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(src)
    root = tree.getroot()
    changed = False
    for link in root.iter("link"):
        for col in link.findall("collision"):
            if col.find("geometry/mesh") is not None:
                link.remove(col)
                changed = True
    parents = {j.find("child").get("link"): j for j in root.iter("joint")}
    has_children = {j.find("parent").get("link") for j in root.iter("joint")}
    for link in list(root.iter("link")):
        name = link.get("name")
        j = parents.get(name)
        if link.find("inertial") is None and j is not None and j.get("type") == "fixed" and name not in has_children:
            root.remove(link)
            root.remove(j)
            changed = True
    if not changed:
        return src
    base = os.path.dirname(os.path.abspath(src))
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        if fn.startswith(robot_description.PACKAGE_PREFIX):
            rest = fn[len(robot_description.PACKAGE_PREFIX):]
            hits = [os.path.join(d, rest) for d in package_dirs if os.path.isfile(os.path.join(d, rest))]
            if hits:
                mesh.set("filename", hits[0])
        elif not os.path.isabs(fn):
            mesh.set("filename", os.path.join(base, fn))
    dst = os.path.join(out_dir, os.path.splitext(os.path.basename(src))[0] + "_plant.urdf")
    tree.write(dst)
    return dst


class Robot:
    """A robot of a description (models/<robot>.toml) in one pybullet client: joint bookkeeping
    (the model's order: the URDF's revolute joints in file order, pybullet indices mapped by
    name, fixed joints skipped), base-link frame conversion, sole frames (a URDF link, or an
    `[[extra_frames]]` entry: parent link pose ∘ offset), contact wrenches at the sole frames,
    torque application with the URDF's effort limits. `urdf`: the file to load (default: the
    description's, through `plant_urdf`)."""

    def __init__(self, p, cid, description=robot_description.DEFAULT, urdf=None, foot_friction=1.0):
        import xml.etree.ElementTree as ET

        self.p, self.cid = p, cid
        self.description = description
        desc = robot_description.load(description)
        self._tmp = None
        if urdf is None:
            import tempfile

            src = robot_description.urdf_path(description)
            self._tmp = tempfile.mkdtemp(prefix="dcmwalk-plant-")
            urdf = plant_urdf(src, self._tmp, robot_description.package_dirs())
        self.urdf = urdf
        self.body = p.loadURDF(urdf, [0, 0, 0.5], flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        # The model's joint order: revolute/continuous joints in URDF file order (src/model).
        order = [j.get("name") for j in ET.parse(urdf).getroot().iter("joint")
                 if j.get("type") in ("revolute", "continuous")]
        if self._tmp is not None:
            import shutil

            shutil.rmtree(self._tmp, ignore_errors=True)
        index, self.link, parent, jtype = {}, {}, {}, {}
        for i in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, i, physicsClientId=cid)
            self.link[info[12].decode()] = i
            index[info[1].decode()] = (i, info)
            parent[i], jtype[i] = info[16], info[2]
        self.link.setdefault(p.getBodyInfo(self.body, physicsClientId=cid)[0].decode(), -1)
        self.joints, self.names, self.effort, self.vel_limit, self.lower, self.upper = [], [], [], [], [], []
        for name in order:
            i, info = index[name]
            self.joints.append(i)
            self.names.append(name)
            self.lower.append(info[8])
            self.upper.append(info[9])
            self.effort.append(info[10])
            self.vel_limit.append(info[11])
        self.nj = len(self.joints)
        if self.nj != desc["joint_count"]:
            raise RuntimeError(f"{urdf}: {self.nj} revolute joints, {description} says joint_count = "
                               f"{desc['joint_count']}")
        self.effort = np.array(self.effort)
        self.vel_limit = np.array(self.vel_limit)
        self.base_height_flat_m = desc["crouch"]["base_height_flat_m"]
        # Sole frames (right, left: end_effectors.feet): (pybullet link, offset pose or None).
        extra = {e["name"]: e for e in desc.get("extra_frames", [])}
        self.sole_frames = []
        for name in desc["end_effectors"]["feet"]:
            if name in self.link:
                self.sole_frames.append((self.link[name], None))
            elif name in extra:
                e = extra[name]
                # URDF rpy (R = Rz Ry Rx) is pybullet's Euler convention.
                rpy = [math.radians(a) for a in e["rpy_deg"]]
                self.sole_frames.append((self.link[e["parent"]], (
                    tuple(e["xyz_m"]), p.getQuaternionFromEuler(rpy, physicsClientId=cid))))
            else:
                raise RuntimeError(f"{description}: sole frame {name!r} is neither a link of {urdf} nor an extra frame")
        self.soles = tuple(link for link, _ in self.sole_frames)
        # Contact links of each foot: its rigid body (the links joined to the sole's link by
        # fixed joints), the moving link first.
        children = {}
        for i, pi in parent.items():
            children.setdefault(pi, []).append(i)

        def rigid_group(i):
            while i >= 0 and jtype[i] == p.JOINT_FIXED:
                i = parent[i]
            group, todo = [], [i]
            while todo:
                k = todo.pop(0)
                group.append(k)
                todo += [c for c in children.get(k, []) if jtype[c] == p.JOINT_FIXED]
            return group

        self.contact_links = tuple(rigid_group(link) for link in self.soles)
        self.feet = tuple(g[0] for g in self.contact_links)
        dyn = p.getDynamicsInfo(self.body, -1, physicsClientId=cid)
        # Base inertial frame in the base-link frame (pybullet reports the base at this frame).
        self.base_inertial = (dyn[3], dyn[4])
        self.base_inertial_inv = p.invertTransform(dyn[3], dyn[4])
        self.mass = sum(p.getDynamicsInfo(self.body, i, physicsClientId=cid)[0]
                        for i in range(-1, p.getNumJoints(self.body, physicsClientId=cid)))
        for i in range(-1, p.getNumJoints(self.body, physicsClientId=cid)):
            p.changeDynamics(self.body, i, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             restitution=0.0, physicsClientId=cid)
        for g in self.contact_links:
            for f in g:
                p.changeDynamics(self.body, f, lateralFriction=foot_friction, physicsClientId=cid)
        self.disable_motors()

    # --- motors ---------------------------------------------------------------------------
    def disable_motors(self):
        """Zero-force velocity motors: pybullet's default motors would otherwise hold the joints."""
        self.p.setJointMotorControlArray(self.body, self.joints, self.p.VELOCITY_CONTROL,
                                         forces=[0.0] * self.nj, physicsClientId=self.cid)

    def position_motors(self, q_target, qd_target):
        """pybullet's implicit position motors (settle phase), force limited to the URDF effort."""
        self.p.setJointMotorControlArray(self.body, self.joints, self.p.POSITION_CONTROL,
                                         targetPositions=list(q_target), targetVelocities=list(qd_target),
                                         forces=list(self.effort), physicsClientId=self.cid)

    def apply_torques(self, tau, qd=None):
        """Clips to the URDF effort limits, adds the unmodelled joint friction at the true joint
        velocity `qd` (set_joint_friction); returns (motor torques, saturation bit mask)."""
        tau_c = np.clip(tau, -self.effort, self.effort)
        sat = 0
        for j in np.nonzero(np.abs(tau) > self.effort)[0]:
            sat |= 1 << int(j)
        tau_j = tau_c if qd is None else tau_c + self.joint_friction_torque(qd)
        self.p.setJointMotorControlArray(self.body, self.joints, self.p.TORQUE_CONTROL,
                                         forces=list(tau_j), physicsClientId=self.cid)
        return tau_c, sat

    # --- plant-only perturbations (plant config [perturbation]) ---------------------------
    def set_joint_friction(self, viscous, coulomb, eps):
        """Unmodelled joint friction τ_f = −b·qd − c·tanh(qd/ε) (N·m), added to the motor torques."""
        self.friction = (viscous, coulomb, eps)

    def joint_friction_torque(self, qd):
        b, c, eps = getattr(self, "friction", (0.0, 0.0, 1.0))
        return -b * np.asarray(qd) - c * np.tanh(np.asarray(qd) / eps)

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
        """Base-link origin and quaternion (x,y,z,w) in world: inertial pose · inverse(local inertial)."""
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
            f_tot = np.zeros(3)
            m_tot = np.zeros(3)
            contact = 0
            for c in (c for foot in links
                      for c in p.getContactPoints(bodyA=self.body, linkIndexA=foot, physicsClientId=self.cid)):
                f = c[9] * np.array(c[7]) + c[10] * np.array(c[11]) + c[12] * np.array(c[13])
                f_tot += f
                m_tot += _cross(np.array(c[6]) - r_s, f)
                if c[9] > 0.0:
                    contact = 1
            out.append((np.concatenate([f_tot, m_tot]), contact))
        return out


class Hoap2(Robot):
    """HOAP-2 (models/hoap2.toml) from `urdf` (default: the repository's)."""

    def __init__(self, p, cid, urdf=DEFAULT_URDF, foot_friction=1.0):
        super().__init__(p, cid, robot_description.DEFAULT, urdf, foot_friction)


def com_offset_urdf(src, dst, offset_m, seed):
    """Writes `src` to `dst` with every link's CoM (inertial origin) moved by `offset_m` in a
    random direction (seeded). Returns {link name: offset (3,)} (m)."""
    import xml.etree.ElementTree as ET

    rng = np.random.default_rng([seed, 100])
    tree = ET.parse(src)
    moved = {}
    for link in tree.getroot().iter("link"):
        org = link.find("inertial/origin")
        if org is None:
            continue
        d = rng.normal(0.0, 1.0, 3)
        d *= offset_m / np.linalg.norm(d)
        xyz = np.array([float(x) for x in org.get("xyz", "0 0 0").split()]) + d
        org.set("xyz", " ".join(repr(float(x)) for x in xyz))
        moved[link.get("name")] = d
    tree.write(dst)
    return moved


def plant_config_from_args(args):
    """The plant config: harness/plant.toml, `--plant-config`, then the flags that were given."""
    from .sensors import load_config

    over = {}
    for flag, field in (("sensors", "sensors.mode"), ("sensor_noise_scale", "sensors.noise_scale"),
                        ("sensor_latency", "sensors.latency_ticks"), ("mass_scale", "perturbation.mass_scale"),
                        ("base_mass_scale", "perturbation.base_mass_scale"),
                        ("com_offset", "perturbation.com_offset_m"),
                        ("joint_damping", "perturbation.joint_viscous_damping"),
                        ("joint_coulomb", "perturbation.joint_coulomb_friction")):
        v = getattr(args, flag, None)
        if v is not None:
            over[field] = v
    return load_config(args.plant_config, over)


def parse_push(s):
    """'fx,fy,fz@px,py,pz:start:duration' (N, base-link frame point in m, s since hand-over)."""
    try:
        force, rest = s.split("@")
        point, start, dur = rest.split(":")
        f = [float(x) for x in force.split(",")]
        pt = [float(x) for x in point.split(",")]
        if len(f) != 3 or len(pt) != 3:
            raise ValueError
        return {"force_w": np.array(f), "point_b": np.array(pt), "start": float(start), "duration": float(dur)}
    except ValueError:
        raise argparse.ArgumentTypeError(f"push {s!r}: expected fx,fy,fz@px,py,pz:start:duration") from None


def build_parser():
    ap = argparse.ArgumentParser(prog="python -m dcmwalk_harness.plant", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", choices=("flat", "stairs"), default="flat",
                    help="initial crouch; terrain too unless --plan is given")
    ap.add_argument("--plan", help="terrain from this `dcmwalk plan --json` file (default: the scenario's preset)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds after the hand-over")
    ap.add_argument("--gui", action="store_true", help="pybullet GUI (off by default)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sensor noise and the CoM-offset directions")
    ap.add_argument("--log", help="per-tick log (.npz)")
    ap.add_argument("--summary", help="write the JSON summary to this file too (it always goes to stdout)")
    ap.add_argument("--friction", type=float, default=1.0, help="terrain lateralFriction (feet 1.0: effective = this)")
    ap.add_argument("--unplanned-terrain", type=_unplanned, help=UNPLANNED_HELP)
    ap.add_argument("--solver-iterations", type=int, default=50)
    ap.add_argument("--push", type=parse_push, action="append", default=[],
                    help="external force on the base: fx,fy,fz@px,py,pz:start:duration (world N, base-frame m, s); repeatable")
    ap.add_argument("--run", choices=("lockstep", "free"), default="lockstep",
                    help="lockstep: step only after the answer; free: step at the deadline, a late answer is a miss")
    ap.add_argument("--deadline-us", type=float, default=1000.0, help="free-running: wait for the answer this long")
    ap.add_argument("--peer-timeout", type=float, default=2.0,
                    help="s without an answer before the plant declares the controller dead (exit 3)")
    ap.add_argument("--hold-after", type=float, default=0.2,
                    help="lockstep: s without the answer before the plant holds on its own (damping, then a "
                         "position hold of the last posture) and waits for a controller's handshake; 0 = never")
    ap.add_argument("--hold-damping", type=float, default=0.02, help="hold: s of joint damping before the position hold")
    ap.add_argument("--hold-kd", type=float, default=0.05, help="hold: joint damping (N m s/rad; <= 0.05, facts.md)")
    ap.add_argument("--hold-settle", type=float, default=0.3,
                    help="hold: s of position hold before the plant offers its state to a new controller (hello)")
    ap.add_argument("--handshake-timeout", type=float, default=30.0, help="s to wait for the controller at start")
    ap.add_argument("--instance", default=T.DEFAULT_INSTANCE, help="service instance (dcmwalk/<instance>/...)")
    ap.add_argument("--wait", choices=("listener", "spin", "hybrid"), default="listener")
    ap.add_argument("--spin-budget-us", type=float, default=50.0, help="hybrid: busy-poll time before sleeping")
    ap.add_argument("--init", choices=("ruckig", "direct"), default="ruckig",
                    help="ruckig: zero posture -> crouch under pybullet position motors, settle, hand over; "
                         "direct: crouch set directly, soles on the ground, zero velocity")
    ap.add_argument("--settle", type=float, default=0.5, help="ruckig: s held at the crouch before the hand-over")
    # Sensors and plant-only perturbations: every setting in harness/plant.toml; the flags
    # override the main ones (default: the config's value).
    ap.add_argument("--plant-config", help="plant config TOML (fields of harness/plant.toml to override)")
    ap.add_argument("--sensors", choices=("realistic", "ideal"), help="ideal: exact values, no delay")
    ap.add_argument("--sensor-noise-scale", type=float, help="x every sensor noise/bias/offset/drift")
    ap.add_argument("--sensor-latency", type=int, help="sensor delay line, ticks (0...3)")
    ap.add_argument("--mass-scale", type=float, help="every link's mass and inertia x this")
    ap.add_argument("--base-mass-scale", type=float, help="the base link's mass and inertia x this")
    ap.add_argument("--com-offset", type=float, help="every link's CoM moved this far (m), seeded direction")
    ap.add_argument("--joint-damping", type=float, help="unmodelled joint viscous damping (N*m*s/rad)")
    ap.add_argument("--joint-coulomb", type=float, help="unmodelled joint Coulomb friction (N*m)")
    ap.add_argument("--robot", default=robot_description.DEFAULT,
                    help="robot description (models/<robot>.toml; default HOAP-2's, docs/robots.md)")
    ap.add_argument("--urdf", help="URDF to load instead of the description's (same joints)")
    ap.add_argument("--no-fall-stop", action="store_true", help="keep running after a fall (default: exit 5)")
    return ap


# The hold's "at rest" before it offers its state: base speed below these for HOLD_QUIET_S.
HOLD_QUIET_V = 0.005  # m/s
HOLD_QUIET_W = 0.05  # rad/s
HOLD_QUIET_S = 0.2
HOLD_QUIET_MAX_S = 2.0  # offer anyway this long after --hold-settle


def settle_ruckig(p, cid, robot, q_goal, settle_s):
    """Zero posture -> `q_goal` along a jerk-limited ruckig trajectory under pybullet's implicit
    position motors, then `settle_s` holding it. Returns the simulated seconds used."""
    from ruckig import InputParameter, OutputParameter, Result, Ruckig

    n = robot.nj
    robot.stand_on_ground(np.zeros(n))
    otg = Ruckig(n, DT)
    inp, out = InputParameter(n), OutputParameter(n)
    inp.current_position = [0.0] * n
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = list(q_goal)
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    # HOAP-2's limits, slower for a larger robot by the time scale of dynamic similarity,
    # sqrt(size ratio) (G1: x 0.55; at HOAP-2's 1 rad/s it tips over its heels crouching).
    ts = math.sqrt(HOAP2_BASE_HEIGHT_M / robot.base_height_flat_m)
    inp.max_velocity = [1.0 * ts] * n
    inp.max_acceleration = [4.0 * ts * ts] * n
    inp.max_jerk = [40.0 * ts * ts * ts] * n
    k = 0
    while True:
        res = otg.update(inp, out)
        robot.position_motors(out.new_position, out.new_velocity)
        p.stepSimulation(physicsClientId=cid)
        k += 1
        out.pass_to_input(inp)
        if res == Result.Finished:
            break
        if res != Result.Working:
            raise RuntimeError(f"ruckig failed: {res}")
    for _ in range(int(round(settle_s / DT))):
        robot.position_motors(q_goal, np.zeros(n))
        p.stepSimulation(physicsClientId=cid)
        k += 1
    return k * DT


def ideal_sensor_model(n_joints=T.NJ):
    """The sensor models with `sensors.mode = "ideal"`: exact values, no delay."""
    from .sensors import SensorModel, load_config

    return SensorModel(load_config(overrides={"sensors.mode": "ideal"}), 0, n_joints, DT)


class Sensing:
    """Builds SensorBlocks from the pybullet state (IMU at the base-link origin, base axes): the
    true values go through the sensor models (sensors.SensorModel, plant config); the gt_*
    fields carry the truth of this tick, for evaluation."""

    def __init__(self, robot, model):
        self.robot, self.model = robot, model
        self.v_prev = None
        self.q_meas = self.qd_meas = None

    def fill(self, s, seq, t, flags, tau_meas, sat, misses):
        """Fills `s`; returns the true (q, qd, r_base_w, R_base_w); the measured joints are
        in self.q_meas, self.qd_meas."""
        r = self.robot
        q, qd = r.joint_state()
        r_b, quat_b, r_c = r.base_link_pose()
        v_b, w_b = r.base_link_twist(r_b, r_c)
        R = quat_to_matrix(quat_b)
        a_b = np.zeros(3) if self.v_prev is None else (v_b - self.v_prev) / DT
        self.v_prev = v_b
        (wr, cr), (wl, cl) = r.foot_wrenches()
        m = self.model.measure({"q": q, "qd": qd, "gyro": R.T @ w_b, "acc": R.T @ (a_b - G_W),
                                "quat": quat_b, "wrench_r": wr, "wrench_l": wl})
        self.q_meas, self.qd_meas = m["q"], m["qd"]
        self.wrench_true = (wr, wl)
        s.seq, s.t_sim, s.flags, s.n_joints = seq, t, flags, len(q)
        T.set_joints(s.q, m["q"])
        T.set_joints(s.qd, m["qd"])
        T.set_joints(s.tau_meas, tau_meas)
        s.imu_quat_w.xyzw[:] = m["quat"].tolist()
        s.imu_omega_imu.v[:] = m["gyro"].tolist()
        s.imu_acc_imu.v[:] = m["acc"].tolist()
        s.wrench_r_sole_w.fm[:] = m["wrench_r"].tolist()
        s.wrench_l_sole_w.fm[:] = m["wrench_l"].tolist()
        s.contact_r, s.contact_l = cr, cl
        s.tau_sat_mask = sat
        mask = 0
        for j in np.nonzero(np.abs(qd) > r.vel_limit)[0]:
            mask |= 1 << int(j)
        s.qd_limit_mask = mask
        s.misses = misses
        s.gt_r_base_w.v[:] = r_b.tolist()
        s.gt_quat_base_w.xyzw[:] = quat_b.tolist()
        s.gt_v_base_w.v[:] = v_b.tolist()
        s.gt_omega_base_w.v[:] = w_b.tolist()
        return q, qd, r_b, R


def command_torques(c, q, qd):
    """Joint torques of a CommandBlock evaluated on the state (q, qd) the plant sent (its first
    len(q) joint values)."""
    n = len(q)
    tau = np.array(T.joints(c.tau, n))
    if c.mode == T.MODE_TORQUE:
        return tau
    kd = np.array(T.joints(c.kd, n))
    if c.mode == T.MODE_DAMPING:
        return -kd * qd
    if c.mode == T.MODE_HOLD:
        return tau + np.array(T.joints(c.kp, n)) * (np.array(T.joints(c.q_ref, n)) - q) - kd * qd
    return np.zeros(n)


def run(args) -> int:
    import pybullet as p

    from .lockstep import LinkTerminated, PlantLink
    from .sensors import ConfigError, SensorModel

    try:
        pcfg = plant_config_from_args(args)
    except ConfigError as e:
        print(f"plant: error: {e}", file=sys.stderr, flush=True)
        return EXIT_USAGE
    pert = pcfg["perturbation"]
    cid = p.connect(p.GUI if args.gui else p.DIRECT)
    summary = {"scenario": args.scenario, "run": args.run, "wait": args.wait, "ticks": 0, "answered": 0,
               "duplicates": 0, "late": 0, "unexpected": 0, "misses": 0, "hello_answers": 0,
               "sat_ticks": 0, "qd_limit_ticks": 0, "min_base_z": None, "max_tilt_deg": 0.0,
               "controller_shutdown": False, "holds": 0, "hold_ticks": 0, "interrupts": 0,
               "exit": EXIT_OK, "error": None}
    link = None
    try:
        p.setGravity(*G_W, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=DT, numSolverIterations=args.solver_iterations,
                                    numSubSteps=0, physicsClientId=cid)
        build_terrain(p, cid, plant_terrain(args), args.friction, args.unplanned_terrain)
        summary["unplanned_terrain"] = args.unplanned_terrain
        import shutil
        import tempfile

        tmp = tempfile.mkdtemp(prefix="dcmwalk-plant-")
        src = args.urdf or robot_description.urdf_path(args.robot)
        urdf = plant_urdf(src, tmp, robot_description.package_dirs())
        if pert["com_offset_m"] > 0:
            com = os.path.join(tmp, os.path.splitext(os.path.basename(src))[0] + "_com.urdf")
            com_offset_urdf(urdf, com, pert["com_offset_m"], args.seed)
            urdf = com
        robot = Robot(p, cid, args.robot, urdf, foot_friction=1.0)
        shutil.rmtree(tmp, ignore_errors=True)
        nj = robot.nj
        if nj > NJ_MAX:
            raise RuntimeError(f"{urdf}: {nj} joints, the IPC blocks carry at most {NJ_MAX}")
        # Fallen: the base-link origin this close to the sole level (HOAP-2's 0.12 m, scaled).
        fall_base_z = FALL_BASE_Z * robot.base_height_flat_m / HOAP2_BASE_HEIGHT_M
        robot.scale_masses(pert["mass_scale"], pert["base_mass_scale"])
        robot.set_joint_friction(pert["joint_viscous_damping"], pert["joint_coulomb_friction"],
                                 pert["coulomb_velocity_eps"])
        summary["plant_config"] = pcfg
        q0 = crouch_posture(robot.names, args.scenario, args.robot)
        if args.init == "ruckig":
            summary["settle_s"] = settle_ruckig(p, cid, robot, q0, args.settle)
        else:
            robot.stand_on_ground(q0)
            summary["settle_s"] = 0.0
        robot.disable_motors()  # hand-over: from here on only the commanded torques act
        ground_z = min(r[2] for r in robot.sole_positions())
        summary["base_z_handover"] = float(robot.base_link_pose()[0][2] - ground_z)
        summary["mass"] = robot.mass

        link = PlantLink(args.instance, args.wait, args.spin_budget_us * 1e-6)
        sens = Sensing(robot, SensorModel(pcfg, args.seed, nj, DT))
        s, c = T.SensorBlock(), T.CommandBlock()
        free = args.run == "free"
        base_flags = T.SENSOR_FLAG_FREE_RUNNING if free else 0

        sens.fill(s, 0, 0.0, base_flags | T.SENSOR_FLAG_HELLO, np.zeros(nj), 0, 0)
        t_hs = time.perf_counter()
        if not link.handshake(s, args.handshake_timeout, c):
            summary["exit"], summary["error"] = EXIT_HANDSHAKE, "no controller answered the handshake"
            return EXIT_HANDSHAKE
        summary["handshake_s"] = time.perf_counter() - t_hs
        print(f"plant: handshake done, instance {args.instance!r}, {args.run}, wait {args.wait}",
              file=sys.stderr, flush=True)

        n_ticks = int(round(args.duration / DT))
        answered = bytearray(n_ticks + 2)
        log = None
        if args.log:
            log = {k: np.zeros((n_ticks,) + sh) for k, sh in (
                ("t", ()), ("q", (nj,)), ("qd", (nj,)), ("tau", (nj,)), ("r_base_w", (3,)),
                ("quat_base_w", (4,)), ("v_base_w", (3,)), ("omega_base_w", (3,)), ("wrench_r", (6,)),
                ("wrench_l", (6,)), ("contact", (2,)), ("answered", ()), ("compute_ns", ()))}
        tau_meas = np.zeros(nj)
        sat = 0
        last_cmd = T.CommandBlock()  # zero damping until the first answer
        last_answer_t = time.perf_counter()
        deadline_s = args.deadline_us * 1e-6
        hold = not free and args.hold_after > 0
        t_held = 0.0  # simulated time spent holding (no controller), shifts t of the later ticks
        t_loop = time.perf_counter()

        def hold_until_handshake(t, n):
            """No controller answers: step on at real-time pace on our own, joint damping for
            --hold-damping s, then pybullet's position motors on the last posture (the safe hold:
            facts.md); after --hold-settle s of that, once the robot is at rest (the walk's
            momentum gone: a held robot rocks onto one foot and back, and a state taken then
            is single support) or HOLD_QUIET_MAX_S later, send the current state as a hello
            each step. Returns the simulated seconds held once a controller
            answers a hello (it planned from that state) with the late answer to tick `n` of a
            stalled (not dead) controller that came back, if one came (else None); or an exit code
            (no controller within --peer-timeout, or a fall)."""
            summary["holds"] += 1
            hs = T.SensorBlock()
            q_hold, _ = robot.joint_state()
            k, pace, offered, quiet_k, t_offer = 0, time.perf_counter(), False, 0, 0.0
            late = None  # the answer to tick n, when the controller was stalled, not dead
            print(f"plant: no answer for {args.hold_after:.3g} s at t = {t:.3f} s: holding, waiting for a controller",
                  file=sys.stderr, flush=True)
            while True:
                q_k, qd_k = robot.joint_state()
                if k * DT < args.hold_damping:
                    robot.apply_torques(-args.hold_kd * qd_k)
                elif k * DT - DT < args.hold_damping:
                    robot.position_motors(q_hold, np.zeros(nj))
                p.stepSimulation(physicsClientId=cid)
                k += 1
                summary["hold_ticks"] += 1
                _, _, r_h, R_h = sens.fill(hs, 0, t + k * DT, base_flags | T.SENSOR_FLAG_HELLO, np.zeros(nj), 0,
                                           summary["misses"])
                if not args.no_fall_stop and (r_h[2] - ground_z < fall_base_z
                                              or math.degrees(math.acos(max(-1.0, min(1.0, R_h[2, 2])))) > FALL_TILT_DEG):
                    summary["error"] = f"robot fell while holding at t = {t + k * DT:.3f} s"
                    return EXIT_FELL
                # At rest: the base's speed below HOLD_QUIET_V / HOLD_QUIET_W since HOLD_QUIET_S.
                quiet_k = quiet_k + 1 if (np.linalg.norm(hs.gt_v_base_w.v[:]) < HOLD_QUIET_V
                                          and np.linalg.norm(hs.gt_omega_base_w.v[:]) < HOLD_QUIET_W) else 0
                settled = k * DT >= args.hold_damping + args.hold_settle and (
                    quiet_k * DT >= HOLD_QUIET_S or k * DT >= args.hold_damping + args.hold_settle + HOLD_QUIET_MAX_S)
                if offered or settled:
                    if not offered:
                        offered, t_offer = True, time.perf_counter()
                        zr, zl = (float(r[2]) for r in robot.sole_positions())
                        fr, fl = (float(w[2]) for w in sens.wrench_true)
                        print(f"plant: held {k} steps, offering the state (soles z {zr * 1e3:.2f} / {zl * 1e3:.2f} mm, "
                              f"normal force {fr:.1f} / {fl:.1f} N, right / left)", file=sys.stderr, flush=True)
                    link.send(hs)
                # Real-time pace, but never behind it by more than a step: a step slower than DT
                # (the realistic sensor models, a loaded machine) must not leave the pace in the
                # past, where the wait below would never run and no answer would be read.
                pace = max(pace + DT, time.perf_counter() - DT)
                while True:
                    # Every step reads what came in (a zero wait when the pace is due), so an
                    # answer is seen however slow the step is.
                    if not link.wait_one(c, max(0.0, pace - time.perf_counter())):
                        break
                    if c.seq == n and not c.flags & (T.CMD_FLAG_HELLO | T.CMD_FLAG_SHUTDOWN):
                        late = T.CommandBlock.from_buffer_copy(c)
                    if c.seq == 0 and c.flags & T.CMD_FLAG_HELLO:
                        robot.disable_motors()  # hand-over again: only commanded torques from here
                        print(f"plant: controller answered the handshake after {k} hold steps"
                              + (f" (and tick {n}, late)" if late is not None else ""), file=sys.stderr, flush=True)
                        return k * DT, late
                # --peer-timeout counts from the offer: before it no controller can answer (and
                # the way to rest, at most HOLD_QUIET_MAX_S of plant time, may take longer).
                if offered and time.perf_counter() - t_offer > args.peer_timeout:
                    summary["error"] = (f"controller dead or stalled: no answer within {args.peer_timeout:.3g} s "
                                        f"of the offer (held {k} steps)")
                    return EXIT_PEER

        for n in range(1, n_ticks + 1):
            t = (n - 1) * DT + t_held
            q, qd, r_b, R = sens.fill(s, n, t, base_flags, tau_meas, sat, summary["misses"])
            link.send(s)
            got = False
            wait_s = deadline_s if free else (args.hold_after if hold else args.peer_timeout)
            t_wait = time.perf_counter()
            while True:
                left = wait_s - (time.perf_counter() - t_wait)
                if not (left > 0 and link.wait_one(c, left)):
                    if not hold:
                        break
                    # Lockstep, no answer: hold until a (new) controller shakes hands, then
                    # send this tick again with the state reached.
                    res = hold_until_handshake(t, n)
                    if isinstance(res, int):
                        summary["exit"] = res
                        return res
                    held_s, late = res
                    if late is not None:
                        # A stalled controller answered tick n during the hold: that answer
                        # (for the held posture, the state of tick n) is this tick's; sending
                        # tick n again would repeat a seq it has answered. Its clock goes on
                        # from tick n (the held time is not added: its estimator integrates
                        # one tick per sample, and the held posture is the state of tick n).
                        ctypes.memmove(ctypes.addressof(c), ctypes.addressof(late), ctypes.sizeof(c))
                        got = True
                        break
                    t_held += held_s
                    t = (n - 1) * DT + t_held
                    q, qd, r_b, R = sens.fill(s, n, t, base_flags, tau_meas, sat, summary["misses"])
                    link.send(s)
                    t_wait = time.perf_counter()
                    continue
                if c.flags & T.CMD_FLAG_SHUTDOWN:
                    summary["controller_shutdown"] = True
                    break
                if c.seq == n:
                    got = True
                    break
                if c.seq == 0:
                    summary["hello_answers"] += 1
                elif c.seq < n and answered[c.seq]:
                    summary["duplicates"] += 1
                elif c.seq < n:
                    summary["late"] += 1
                else:
                    summary["unexpected"] += 1
            if summary["controller_shutdown"]:
                break
            now = time.perf_counter()
            if got:
                answered[n] = 1
                summary["answered"] += 1
                last_answer_t = now
                last_cmd, c = c, last_cmd
                cmd = last_cmd
            else:
                if not free or now - last_answer_t > args.peer_timeout:
                    summary["exit"] = EXIT_PEER
                    summary["error"] = (f"controller did not answer seq {n} within "
                                        f"{args.peer_timeout:.3g} s: dead or stalled")
                    return EXIT_PEER
                summary["misses"] += 1
                cmd = last_cmd  # zero-order hold of the last answer
            tau_meas, sat = robot.apply_torques(command_torques(cmd, sens.q_meas, sens.qd_meas), qd)
            for push in args.push:
                if push["start"] <= t < push["start"] + push["duration"]:
                    p.applyExternalForce(robot.body, -1, push["force_w"].tolist(),
                                         (r_b + R @ push["point_b"]).tolist(), p.WORLD_FRAME, physicsClientId=cid)
            if log is not None:
                i = n - 1
                log["t"][i] = t
                log["q"][i], log["qd"][i], log["tau"][i] = q, qd, tau_meas
                log["r_base_w"][i] = r_b
                log["quat_base_w"][i] = s.gt_quat_base_w.xyzw[:]
                log["v_base_w"][i] = s.gt_v_base_w.v[:]
                log["omega_base_w"][i] = s.gt_omega_base_w.v[:]
                log["wrench_r"][i], log["wrench_l"][i] = sens.wrench_true  # true, not the F/T reading
                log["contact"][i] = (s.contact_r, s.contact_l)
                log["answered"][i] = got
                log["compute_ns"][i] = cmd.compute_ns if got else -1
            p.stepSimulation(physicsClientId=cid)
            summary["ticks"] = n
            summary["sat_ticks"] += sat != 0
            summary["qd_limit_ticks"] += s.qd_limit_mask != 0
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, R[2, 2]))))
            summary["max_tilt_deg"] = max(summary["max_tilt_deg"], tilt)
            zb = float(r_b[2])
            summary["min_base_z"] = zb if summary["min_base_z"] is None else min(summary["min_base_z"], zb)
            if not args.no_fall_stop and (zb - ground_z < fall_base_z or tilt > FALL_TILT_DEG):
                summary["exit"], summary["error"] = EXIT_FELL, f"robot fell at t = {t:.3f} s"
                break
        summary["interrupts"] = link.interrupts
        wall = time.perf_counter() - t_loop
        summary["wall_s"] = wall
        summary["ticks_per_s"] = summary["ticks"] / wall if wall > 0 else None
        # Clean shutdown: tell the controller, then catch late duplicates for a moment.
        s.seq, s.flags = summary["ticks"] + 1, base_flags | T.SENSOR_FLAG_SHUTDOWN
        if not summary["controller_shutdown"]:
            link.send(s)
            t_end = time.perf_counter()
            while time.perf_counter() - t_end < 0.05:
                if not link.wait_one(c, 0.01):
                    continue
                if c.flags & T.CMD_FLAG_SHUTDOWN:
                    continue
                if 0 < c.seq <= n_ticks and answered[c.seq]:
                    summary["duplicates"] += 1
        if log is not None:
            k = summary["ticks"]
            np.savez_compressed(args.log, **{key: v[:k] for key, v in log.items()})
        return summary["exit"]
    except LinkTerminated as e:
        summary["exit"], summary["error"] = EXIT_SIGNAL, f"terminated by a signal: {e}"
        if link is not None:  # tell the controller, so it stops cleanly too
            bye = T.SensorBlock()
            bye.seq, bye.flags = summary["ticks"] + 1, T.SENSOR_FLAG_SHUTDOWN
            try:
                link.send(bye)
            except Exception:
                pass
        return EXIT_SIGNAL
    finally:
        if link is not None:
            link.close()
        p.disconnect(cid)
        line = json.dumps(summary)
        print("SUMMARY " + line, flush=True)
        if summary["error"]:
            print(f"plant: error: {summary['error']}", file=sys.stderr, flush=True)
        if args.summary:
            with open(args.summary, "w") as f:
                f.write(line + "\n")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
