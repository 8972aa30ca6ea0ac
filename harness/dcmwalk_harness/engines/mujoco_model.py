"""The MuJoCo plant's model: a robot description (models/<robot>.toml) built into an MjModel
with MjSpec, its terrain, physics settings and actuators (settings: mujoco_plant.toml,
docs/mujoco.md).

Two sources of the robot:
- the description's URDF (HOAP-2, Talos): MuJoCo's URDF import, the root link on a free joint
  (the import welds it to the world), fixed links kept as bodies (`fusestatic` off: the sole
  links stay), mesh geoms dropped (the import leaves `package://` unresolved; the pybullet plant
  drops mesh collisions too), each foot's collision replaced by the description's sole
  rectangle as a box; effort and speed limits from the URDF;
- another model file, an MJCF (G1: mjlab's, `[robots.<name>]` of mujoco_plant.toml, or any
  file given with `mjcf=`): its own free joint, inertias and collision geoms; its joints must
  be the description's (names, order, axes and positions at the zero posture), checked
  against the description's URDF built the same way, else ModelError naming the joint.
Both get torque motors in the description's joint order (actuator j drives joint j, ctrl
range the effort limit) and position servos (actuator group 1, disabled unless the engine
settles or holds).
"""
import math
import os
import re
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

from . import mujoco_assets
from .. import robot as robot_description
from .. import urdf as urdf_rules

SETTINGS = os.path.join(os.path.dirname(__file__), "mujoco_plant.toml")
SERVO_GROUP = 1
# Collision bits: robot geoms collide with terrain geoms only (self_collision = false).
_ROBOT_BITS, _TERRAIN_BITS = 2, 1
# Joint axes / anchors of an MJCF and of the description agree within these (zero posture).
AXIS_TOL = 1e-3  # |a_mjcf - a_urdf| (unit vectors)
ANCHOR_TOL_M = 2e-3


class ModelError(ValueError):
    """A robot model MuJoCo cannot load, or whose joints are not the description's: the
    message names the file and the joint (or the field)."""


def load_settings(path=None):
    """mujoco_plant.toml, or the file `$DCMWALK_MUJOCO_SETTINGS` names (a whole copy of it, for
    experiments on the engine's settings: docs/mujoco.md)."""
    path = path or os.environ.get("DCMWALK_MUJOCO_SETTINGS") or SETTINGS
    with open(path, "rb") as f:
        return tomllib.load(f)


@dataclass
class PlantModel:
    """A compiled plant: the MjModel and the description's bookkeeping on it."""

    model: mujoco.MjModel
    names: list            # joint names, the description's order
    qadr: np.ndarray       # qpos index of each joint
    dadr: np.ndarray       # qvel index of each joint
    effort: np.ndarray     # N m
    vel_limit: np.ndarray  # rad/s
    base_body: int
    base_qadr: int         # qpos index of the free joint (position, then w x y z)
    base_dadr: int
    sole_sites: tuple      # (right, left) site ids (end_effectors.feet order)
    foot_bodies: tuple     # (right, left) sets of body ids: each foot's rigid body
    robot_geoms: np.ndarray
    source: str            # what the robot was built from
    info: dict = field(default_factory=dict)  # armature, damping, friction per joint, sources


# --- the description's URDF ------------------------------------------------------------------
def urdf_joint_limits(urdf):
    """(names in the description's joint order, {joint: (effort N m, velocity rad/s)}) of a URDF
    (urdf.joint_limits: the one joint-order rule)."""
    try:
        names, eff, vel = urdf_rules.joint_limits(urdf)
    except (OSError, ValueError, ET.ParseError) as e:
        raise ModelError(f"{urdf}: {e}") from None
    return names, {n: (float(a), float(b)) for n, a, b in zip(names, eff, vel)}


def urdf_inertial_links(urdf):
    """Link names with an `<inertial><origin>`, in URDF file order (the pybullet plant's
    CoM-offset draw order, urdf.com_offset_urdf)."""
    return [ln.get("name") for ln in ET.parse(urdf).getroot().iter("link")
            if ln.find("inertial/origin") is not None]


def _drop_meshes(spec, source):
    for g in list(spec.geoms):
        if g.type == mujoco.mjtGeom.mjGEOM_MESH:
            if not g.parent.explicitinertial and g.parent.name != "world":
                raise ModelError(f"{source}: body {g.parent.name!r} takes its inertia from its mesh geoms "
                                 "(the plant drops meshes); give it an <inertial>")
            spec.delete(g)
    for m in list(spec.meshes):
        spec.delete(m)


def urdf_spec(urdf):
    """MjSpec of a URDF: root link on a free joint `root`, fixed links kept, meshes dropped."""
    if not os.path.isfile(urdf):
        raise ModelError(f"{urdf}: no such URDF")
    try:
        spec = mujoco.MjSpec.from_file(urdf)
    except Exception as e:
        raise ModelError(f"{urdf}: MuJoCo cannot parse it: {e}") from None
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    roots = [b for b in spec.worldbody.bodies]
    if len(roots) != 1:
        raise ModelError(f"{urdf}: {len(roots)} root links, expected one")
    roots[0].add_freejoint().name = "root"
    _drop_meshes(spec, urdf)
    return spec


def compile_spec(spec, source):
    try:
        return spec.compile()
    except Exception as e:
        raise ModelError(f"{source}: MuJoCo cannot compile it: {e}") from None


def joint_frames(model, names=None):
    """{joint: (axis_w, anchor_w)} of the hinge joints at the zero posture, base at the origin."""
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            a = model.jnt_qposadr[j]
            d.qpos[a:a + 7] = [0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_kinematics(model, d)
    mujoco.mj_comPos(model, d)
    out = {}
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            out[model.joint(j).name] = (d.xaxis[j].copy(), d.xanchor[j].copy())
    return out


def hinge_names(model):
    return [model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]


def reference_model(description, urdf=None):
    """The description's URDF compiled by MuJoCo (what the MJCF's joints are checked against,
    and the controller side of docs/robots.md's model table)."""
    urdf = urdf or robot_description.urdf_path(description)
    return compile_spec(urdf_spec(urdf), urdf), urdf


def check_joints(mjcf_model, ref_model, names, source):
    """The MJCF's hinge joints must be the description's: the same names in the same order,
    each axis and anchor the same at the zero posture. ModelError naming the first joint that
    is missing, extra, out of order, or has another axis or position."""
    have = hinge_names(mjcf_model)
    missing = [n for n in names if n not in have]
    if missing:
        raise ModelError(f"{source}: joint {missing[0]!r} of the description is missing"
                         + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
    extra = [n for n in have if n not in names]
    if extra:
        raise ModelError(f"{source}: joint {extra[0]!r} is not in the description"
                         + (f" (and {len(extra) - 1} more)" if len(extra) > 1 else ""))
    for i, (a, b) in enumerate(zip(have, names)):
        if a != b:
            raise ModelError(f"{source}: joint {a!r} is at index {i}, the description has {b!r} there "
                             f"(joint order must be the description's)")
    fm, fr = joint_frames(mjcf_model), joint_frames(ref_model)
    for n in names:
        (am, pm), (ar, pr) = fm[n], fr[n]
        if np.linalg.norm(am - ar) > AXIS_TOL:
            raise ModelError(f"{source}: joint {n!r} axis {np.round(am, 4).tolist()} (world, zero posture), "
                             f"the description's is {np.round(ar, 4).tolist()}")
        if np.linalg.norm(pm - pr) > ANCHOR_TOL_M:
            raise ModelError(f"{source}: joint {n!r} is {1e3 * np.linalg.norm(pm - pr):.1f} mm from the "
                             f"description's (zero posture)")


# --- MJCF robots --------------------------------------------------------------------------------
def mjcf_spec(path=None, text=None, source=None):
    """MjSpec of an MJCF (a file, or its text): meshes and pure-visual geoms dropped."""
    source = source or path
    if text is None:
        if not os.path.isfile(path):
            raise ModelError(f"{path}: no such MJCF")
        with open(path, "rb") as f:
            text = f.read().decode(errors="replace")
    try:
        spec = mujoco.MjSpec.from_string(text)
    except Exception as e:
        raise ModelError(f"{source}: MuJoCo cannot parse it: {e}") from None
    _drop_meshes(spec, source)
    for g in list(spec.geoms):
        if g.contype == 0 and g.conaffinity == 0 and g.parent.name != "world":
            spec.delete(g)
    for a in list(spec.actuators):
        spec.delete(a)
    for s in list(spec.sensors):
        spec.delete(s)
    return spec


def reflected_inertia(rotor_inertia, stage_ratios):
    """Armature of a motor with two planetary stages: J0 (r1 r2)^2 + J1 r2^2 + J2 (kg m^2)."""
    j0, j1, j2 = rotor_inertia
    r1, r2 = stage_ratios
    return j0 * (r1 * r2) ** 2 + j1 * r2 ** 2 + j2


def motor_table(entry, names, source):
    """{joint: (effort, velocity, armature)} from a `[robots.<name>]` entry's actuators."""
    out = {}
    for act in entry["actuators"]:
        mt = entry["motor_types"][act["motor"]]
        k = act["motors"]
        arm = k * reflected_inertia(mt["rotor_inertia_kgm2"], mt["stage_ratios"])
        for n in names:
            if any(re.fullmatch(p, n) for p in act["joints"]):
                if n in out:
                    raise ModelError(f"{source}: joint {n!r} matches two actuator entries")
                out[n] = (k * mt["effort_nm"], mt["velocity_rad_s"], arm)
    for n in names:
        if n not in out:
            raise ModelError(f"{source}: joint {n!r} matches no actuator entry")
    return out


def free_base(spec, source):
    """The body on the model's one free joint (a child of the world)."""
    free = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
    if len(free) != 1 or free[0].parent.parent.name != "world":
        raise ModelError(f"{source}: expected one free joint on a child of the world (the floating base), "
                         f"found {len(free)}")
    return free[0].parent


# --- soles, feet, collisions ----------------------------------------------------------------------
def _rpy_quat(rpy_deg):
    """URDF rpy (R = Rz Ry Rx) as a MuJoCo quaternion (w, x, y, z)."""
    r, p, y = (math.radians(a) for a in rpy_deg)
    qx = np.array([math.cos(r / 2), math.sin(r / 2), 0, 0])
    qy = np.array([math.cos(p / 2), 0, math.sin(p / 2), 0])
    qz = np.array([math.cos(y / 2), 0, 0, math.sin(y / 2)])
    t, q = np.zeros(4), np.zeros(4)
    mujoco.mju_mulQuat(t, qz, qy)
    mujoco.mju_mulQuat(q, t, qx)
    return q


def add_sole_sites(spec, desc, source):
    """A site per sole frame of the description (end_effectors.feet): at a body of that name
    (a URDF link) or at an `[[extra_frames]]` entry's parent body and offset. Returns the names."""
    extra = {e["name"]: e for e in desc.get("extra_frames", [])}
    names = []
    for frame in desc["end_effectors"]["feet"]:
        body = spec.body(frame)
        if body is not None:
            site = body.add_site(pos=[0, 0, 0])
        elif frame in extra:
            e = extra[frame]
            body = spec.body(e["parent"])
            if body is None:
                raise ModelError(f"{source}: no body {e['parent']!r} (the parent of sole frame {frame!r})")
            site = body.add_site(pos=list(e["xyz_m"]), quat=list(_rpy_quat(e["rpy_deg"])))
        else:
            raise ModelError(f"{source}: sole frame {frame!r} is neither a body nor an extra frame")
        site.name = f"dcmwalk_{frame}"
        names.append(site.name)
    return names


def rigid_bodies(model, body):
    """The rigid body of `body`: up to the first ancestor with a joint, then every descendant
    welded to it (no joint)."""
    while model.body_jntnum[body] == 0 and model.body_parentid[body] != 0:
        body = model.body_parentid[body]
    group, todo = {body}, [body]
    while todo:
        b = todo.pop()
        for c in np.nonzero(model.body_parentid == b)[0]:
            if c != b and model.body_jntnum[c] == 0 and c not in group:
                group.add(int(c))
                todo.append(int(c))
    return group


def replace_foot_geoms(spec, desc, sites, settings):
    """URDF robots: each foot's collision geoms (on its rigid body) replaced by one box, the
    description's sole rectangle, `sole_box.thickness_m` thick, bottom face in the sole plane."""
    tmp = spec.compile()
    h = settings["sole_box"]["thickness_m"]
    for frame, site_name in zip(desc["end_effectors"]["feet"], sites):
        sid = tmp.site(site_name).id
        group = rigid_bodies(tmp, tmp.site_bodyid[sid])
        names = {tmp.body(b).name for b in group}
        for g in list(spec.geoms):
            if g.parent.name in names:
                spec.delete(g)
        x0, x1, y0, y1 = robot_description.sole_rect(frame, desc["_path"])
        site = spec.site(site_name)
        body = site.parent
        # The box in the site's frame: the site is at the sole origin with the sole's axes.
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(site.quat, dtype=float))
        c = np.asarray(site.pos, dtype=float) + rot.reshape(3, 3) @ np.array([(x0 + x1) / 2, (y0 + y1) / 2, h / 2])
        g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[(x1 - x0) / 2, (y1 - y0) / 2, h / 2],
                          pos=c.tolist(), quat=list(site.quat))
        g.name, g.density = f"dcmwalk_{frame}_box", 0.0


def set_collisions(spec, settings):
    """Robot geoms: terrain contacts only (self-collision too when `physics.self_collision`)."""
    aff = _TERRAIN_BITS | (_ROBOT_BITS if settings["physics"]["self_collision"] else 0)
    for g in spec.geoms:
        if g.parent.name != "world":
            g.contype, g.conaffinity, g.condim = _ROBOT_BITS, aff, 3


def add_terrain(spec, boxes, friction, settings):
    """The ground plane (z = 0) and one static box per `scenarios.Box`: priority 1, so every
    robot-terrain contact takes their friction, condim, solref and solimp."""
    ph = settings["physics"]
    wb = spec.worldbody
    geoms = [wb.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], pos=[0, 0, 0], name="ground")]
    for i, b in enumerate(boxes):
        geoms.append(wb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(b.half_extents), pos=list(b.center),
                                 name=f"terrain_box_{i}"))
    for g in geoms:
        g.contype, g.conaffinity, g.condim, g.priority = _TERRAIN_BITS, _ROBOT_BITS, 3, 1
        g.friction = [friction, 0.0, 0.0]
        g.solref = list(ph["contact_solref"])
        g.solimp = list(ph["contact_solimp"])


def set_options(spec, settings, gravity_m_s2, iterations=None, tolerance=None):
    ph = settings["physics"]
    o = spec.option
    o.timestep = ph["timestep_s"]
    o.integrator = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[ph["integrator"]]
    o.cone = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}[ph["cone"]]
    o.impratio = ph["impratio"]
    o.solver = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG,
                "pgs": mujoco.mjtSolver.mjSOL_PGS}[ph["solver"]]
    o.iterations = int(iterations if iterations is not None else ph["iterations"])
    o.tolerance = float(tolerance if tolerance is not None else ph["tolerance"])
    o.gravity = [0.0, 0.0, -gravity_m_s2]


def add_actuators(spec, names, effort, settings):
    """Torque motor j on joint j (ctrl range = the effort limit), then a position servo per joint
    in actuator group SERVO_GROUP (kp = effort / position_error_at_effort_rad, kv = kp *
    damping_time_s, force limited to the effort)."""
    sv = settings["servo"]
    for n, e in zip(names, effort):
        a = spec.add_actuator(name=f"motor_{n}", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.ctrlrange = [-e, e]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for n, e in zip(names, effort):
        kp = e / sv["position_error_at_effort_rad"]
        a = spec.add_actuator(name=f"servo_{n}", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm[0] = kp
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm[0:3] = [0.0, -kp, -kp * sv["damping_time_s"]]
        a.forcerange = [-e, e]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.group = SERVO_GROUP


# --- the plant ------------------------------------------------------------------------------------
def robot_entry(desc, settings):
    """`[robots.<name>]` of mujoco_plant.toml for the description's robot, or None (URDF)."""
    return settings.get("robots", {}).get(desc["name"])


@dataclass
class RobotSource:
    """A robot's model before the plant's additions: its spec and the joint data."""

    spec: object
    desc: dict
    names: list
    effort: np.ndarray
    vel_limit: np.ndarray
    armature: dict
    source: str
    from_urdf: bool
    urdf: str
    info: dict


def robot_source(description, urdf=None, mjcf=None, settings=None):
    """The robot of a description: the MJCF given, else its `[robots.<name>]` MJCF (unless a
    `urdf` is given), else the description's URDF (or `urdf`)."""
    settings = settings or load_settings()
    desc = dict(robot_description.load(description), _path=description)
    ref_urdf = urdf or robot_description.urdf_path(description)
    names, lim = urdf_joint_limits(ref_urdf)
    if len(names) != desc["joint_count"]:
        raise ModelError(f"{ref_urdf}: {len(names)} revolute joints, {description} says joint_count = "
                         f"{desc['joint_count']}")
    effort = np.array([lim[n][0] for n in names])
    vel = np.array([lim[n][1] for n in names])
    entry = robot_entry(desc, settings) if urdf is None else None
    if mjcf is None and entry is None:
        return RobotSource(urdf_spec(ref_urdf), desc, names, effort, vel, {}, ref_urdf, True, ref_urdf,
                           {"joint_data": "the URDF's limits and dynamics"})
    if mjcf is not None:
        spec, source = mjcf_spec(path=mjcf), mjcf
    else:
        text = mujoco_assets.read_member(entry["wheel"], entry["mjcf"]).decode()
        spec, source = mjcf_spec(text=text, source=entry["source"]), entry["source"]
    base = free_base(spec, source)
    ref, _ = reference_model(description, ref_urdf)
    if base.name != ref.body(1).name:
        raise ModelError(f"{source}: the floating base is body {base.name!r}, the description's root link is "
                         f"{ref.body(1).name!r}")
    check_joints(compile_spec(spec.copy(), source), ref, names, source)
    armature, info = {}, {"joint_data": "the URDF's limits; the MJCF's armature, damping, friction"}
    if entry is not None and mjcf is None:
        table = motor_table(entry, names, source)
        effort = np.array([table[n][0] for n in names])
        vel = np.array([table[n][1] for n in names])
        armature = {n: table[n][2] for n in names}
        info = {"joint_data": entry["source_actuators"]}
    return RobotSource(spec, desc, names, effort, vel, armature, source, False, ref_urdf, info)


def build(description=robot_description.DEFAULT, urdf=None, mjcf=None, terrain=(), friction=1.0,
          solver_iterations=None, solver_tolerance=None, settings=None, gravity_m_s2=9.81):
    """The compiled plant of a robot description on a terrain (scenarios.Box list). The
    perturbations of the masses and joints: `perturb`. ModelError on a bad model."""
    settings = settings or load_settings()
    rs = robot_source(description, urdf, mjcf, settings)
    spec = rs.spec
    sites = add_sole_sites(spec, rs.desc, rs.source)
    if settings["sole_box"]["enabled"] and (rs.from_urdf or settings["sole_box"]["mjcf"]):
        replace_foot_geoms(spec, rs.desc, sites, settings)
    for n, a in rs.armature.items():
        spec.joint(n).armature = a
    set_collisions(spec, settings)
    add_terrain(spec, terrain, friction, settings)
    set_options(spec, settings, gravity_m_s2, solver_iterations, solver_tolerance)
    add_actuators(spec, rs.names, rs.effort, settings)
    base = free_base(spec, rs.source).name
    m = compile_spec(spec, rs.source)
    jid = [m.joint(n).id for n in rs.names]
    dof = m.jnt_dofadr[jid]
    sole = tuple(m.site(s).id for s in sites)
    feet = tuple(frozenset(rigid_bodies(m, m.site_bodyid[s])) for s in sole)
    bid = m.body(base).id
    free = m.body_jntadr[bid]
    info = dict(rs.info, urdf=rs.urdf, from_urdf=rs.from_urdf,
                armature={n: float(m.dof_armature[a]) for n, a in zip(rs.names, dof)},
                damping={n: float(m.dof_damping[a]) for n, a in zip(rs.names, dof)},
                frictionloss={n: float(m.dof_frictionloss[a]) for n, a in zip(rs.names, dof)})
    return PlantModel(m, rs.names, m.jnt_qposadr[jid].copy(), dof.copy(), rs.effort, rs.vel_limit, bid,
                      int(m.jnt_qposadr[free]), int(m.jnt_dofadr[free]), sole, feet,
                      np.nonzero(m.geom_bodyid != 0)[0], rs.source, info)


def com_offsets(link_names, offset_m, seed):
    """{link: offset (3,)} of length `offset_m` in seeded random directions, drawn in the order of
    `link_names` (the pybullet plant's draw: urdf.com_offset_urdf, the same generator)."""
    rng = np.random.default_rng([seed, 100])
    out = {}
    for n in link_names:
        d = rng.normal(0.0, 1.0, 3)
        out[n] = d * offset_m / np.linalg.norm(d)
    return out


def perturb(pm, pert, urdf_links=None):
    """Plant-only model errors (engine.Perturbation) on the compiled model, then mj_setConst:
    every body's mass and inertia x mass_scale (the base x base_mass_scale on top); every body's
    CoM moved by com_offset_m (seeded directions, drawn in `urdf_links` order for a URDF robot as
    the pybullet plant does, else in body order); joint viscous damping added to the joints' own
    (MuJoCo integrates it implicitly) and Coulomb friction as MuJoCo's frictionloss (a
    dry-friction constraint, not pybullet's tanh(qd/eps) torque)."""
    m = pm.model
    for b in range(1, m.nbody):
        k = pert.mass_scale * (pert.base_mass_scale if b == pm.base_body else 1.0)
        m.body_mass[b] *= k
        m.body_inertia[b] *= k
    if pert.com_offset_m > 0:
        bodies = {m.body(b).name: b for b in range(1, m.nbody)}
        order = urdf_links if urdf_links is not None else list(bodies)
        for n, d in com_offsets(order, pert.com_offset_m, pert.seed).items():
            if n in bodies:
                # body_ipos is in the body frame, as the URDF inertial origin in the link frame.
                m.body_ipos[bodies[n]] += d
    for a in pm.dadr:
        m.dof_damping[a] += pert.joint_viscous_damping
        m.dof_frictionloss[a] += pert.joint_coulomb_friction
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)
