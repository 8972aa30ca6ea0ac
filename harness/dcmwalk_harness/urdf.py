"""URDF reading shared by the plants and the analysis: the joint-order rule (one function), the
joints' limits, and the URDF variants a plant loads (`plant_urdf`, `com_offset_urdf`).

Only the robot's top-level `<joint>` elements are joints: a `<transmission>` holds `<joint>`
elements too (Talos), with neither a type nor a child link."""
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from . import robot as robot_description

MOVING = ("revolute", "continuous")


def joints(root):
    """The robot's `<joint>` elements (children of `<robot>`, file order)."""
    return root.findall("joint")


def joint_order(urdf):
    """The model's joint order (src/model, docs/conventions.md): the revolute and continuous
    joints in URDF file order. `urdf`: a path or a parsed root element."""
    root = ET.parse(urdf).getroot() if isinstance(urdf, (str, os.PathLike)) else urdf
    return [j.get("name") for j in joints(root) if j.get("type") in MOVING]


def joint_limits(urdf):
    """(names, effort N*m, velocity rad/s) of the moving joints, in joint_order."""
    root = ET.parse(urdf).getroot()
    names, eff, vel = [], [], []
    for j in joints(root):
        if j.get("type") in MOVING:
            lim = j.find("limit")
            if lim is None or lim.get("effort") is None or lim.get("velocity") is None:
                raise ValueError(f"{urdf}: joint {j.get('name')!r} has no <limit effort velocity>")
            names.append(j.get("name"))
            eff.append(float(lim.get("effort")))
            vel.append(float(lim.get("velocity")))
    return names, np.array(eff), np.array(vel)


def _drop_mesh_collisions(root):
    changed = False
    for link in root.iter("link"):
        for col in link.findall("collision"):
            if col.find("geometry/mesh") is not None:
                link.remove(col)
                changed = True
    return changed


def _drop_massless_leaves(root):
    """Removes the leaf links on fixed joints without `<inertial>` (and their joints)."""
    js = joints(root)
    parents = {j.find("child").get("link"): j for j in js}
    has_children = {j.find("parent").get("link") for j in js}
    changed = False
    for link in list(root.findall("link")):
        name = link.get("name")
        j = parents.get(name)
        if link.find("inertial") is None and j is not None and j.get("type") == "fixed" and name not in has_children:
            root.remove(link)
            root.remove(j)
            changed = True
    return changed


def _absolute_meshes(root, src, package_dirs):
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


# Thickness of a sole box the plant adds to a foot with no simple collision shape (m; its
# bottom face is the sole plane, so the value only sets the box's inertia-free extent).
SOLE_BOX_THICKNESS_M = 0.01


def plant_urdf(src, out_dir, package_dirs=(), soles=()):
    """The URDF pybullet loads for `src`: `src` itself when it needs no change (HOAP-2), else a
    copy in `out_dir` with (1) every mesh `<collision>` removed (the plant's contacts are the
    URDF's simple shapes: G1's four spheres per foot; pybullet checks no self-collision, and
    mesh collisions are slow), (2) the leaf links on fixed joints without `<inertial>` removed
    (pybullet would load each as 1 kg with unit inertia; the model gives them no mass), (3) a
    foot left without any collision (Talos: mesh soles only) gets the description's sole
    rectangle as a box, bottom face in the sole plane (`soles`: `SoleFrame`s; the MuJoCo plant
    does the same, mujoco_model.replace_foot_geoms), (4) the visual meshes' `package://` /
    relative paths made absolute (for --gui)."""
    tree = ET.parse(src)
    root = tree.getroot()
    changed = _drop_mesh_collisions(root)
    changed = _drop_massless_leaves(root) or changed
    changed = _add_sole_boxes(root, soles) or changed
    if not changed:
        return src
    _absolute_meshes(root, src, package_dirs)
    dst = os.path.join(out_dir, os.path.splitext(os.path.basename(src))[0] + "_plant.urdf")
    tree.write(dst)
    return dst


@dataclass(frozen=True)
class SoleFrame:
    """A sole frame as the plant URDF needs it: the link it is fixed to, its pose there (URDF
    xyz, rpy in rad) and its rectangle (x_min, x_max, y_min, y_max in the sole frame, m)."""

    link: str
    xyz: tuple
    rpy: tuple
    rect: tuple


def sole_frames(facts):
    """The `SoleFrame` of each foot of a description (robot.RobotFacts), feet order: a sole
    frame that is a URDF link is at its origin, an `[[extra_frames]]` entry at its offset."""
    extra = {e["name"]: e for e in facts.raw["robot"].get("extra_frames", [])}
    out = []
    for name in facts.feet:
        rect = robot_description.sole_rect(name, facts.path)
        if name in extra:
            e = extra[name]
            out.append(SoleFrame(e["parent"], tuple(e["xyz_m"]), tuple(math.radians(a) for a in e["rpy_deg"]), rect))
        else:
            out.append(SoleFrame(name, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), rect))
    return tuple(out)


def _rpy_matrix(r, p, y):
    """URDF's rpy: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def rigid_links(root, link):
    """The links welded to `link` by fixed joints (its rigid body), `link` included."""
    js = joints(root)
    parent = {j.find("child").get("link"): j for j in js}
    while link in parent and parent[link].get("type") == "fixed":
        link = parent[link].find("parent").get("link")
    group, todo = [], [link]
    while todo:
        k = todo.pop()
        group.append(k)
        todo += [j.find("child").get("link") for j in js
                 if j.find("parent").get("link") == k and j.get("type") == "fixed"]
    return group


def _add_sole_boxes(root, soles):
    """A box `<collision>` of each sole's rectangle on its link when the foot has no collision."""
    links = {link.get("name"): link for link in root.iter("link")}
    changed = False
    for s in soles:
        if any(links[k].find("collision") is not None for k in rigid_links(root, s.link) if k in links):
            continue
        x0, x1, y0, y1 = s.rect
        h = SOLE_BOX_THICKNESS_M
        c = np.asarray(s.xyz, float) + _rpy_matrix(*s.rpy) @ np.array([(x0 + x1) / 2, (y0 + y1) / 2, h / 2])
        col = ET.SubElement(links[s.link], "collision", name=f"dcmwalk_{s.link}_sole_box")
        ET.SubElement(col, "origin", xyz=" ".join(repr(float(v)) for v in c),
                      rpy=" ".join(repr(float(v)) for v in s.rpy))
        geom = ET.SubElement(col, "geometry")
        ET.SubElement(geom, "box", size=f"{x1 - x0!r} {y1 - y0!r} {h!r}")
        changed = True
    return changed


def com_offset_urdf(src, dst, offset_m, seed):
    """Writes `src` to `dst` with every link's CoM (inertial origin) moved by `offset_m` in a
    random direction (seeded). Returns {link name: offset (3,)} (m)."""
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
