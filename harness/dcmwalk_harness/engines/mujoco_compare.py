"""The controller's model against the MuJoCo plant's: `python -m
dcmwalk_harness.engines.mujoco_compare [ROBOT]` prints docs/robots.md's table ("G1 on MuJoCo:
the two models"). The controller's side is the description's URDF (what models/<robot>.toml
names; compiled by MuJoCo with the fixed links fused into their moving link, so both sides
are rigid bodies); the plant's is mujoco_model.build (mjlab's MJCF for G1)."""
import argparse
import sys

import mujoco
import numpy as np

from .. import robot as robot_description
from . import mujoco_model as M


def _tensor(m, b):
    """Inertia tensor of body b about its CoM in the body frame (kg m^2)."""
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, m.body_iquat[b])
    r = r.reshape(3, 3)
    return r @ np.diag(m.body_inertia[b]) @ r.T


def controller_model(description):
    spec = M.urdf_spec(robot_description.urdf_path(description))
    spec.compiler.fusestatic = True
    return spec.compile()


def body_differences(ref, plant):
    """[(body, mass ref, mass plant, |dCoM| m, max |dI| kg m^2, max |I| ref)] of the moving
    bodies both models have, and the names only one has."""
    rb = {ref.body(i).name: i for i in range(1, ref.nbody)}
    pb = {plant.body(i).name: i for i in range(1, plant.nbody)}
    rows = []
    for n, a in rb.items():
        if n in pb:
            b = pb[n]
            rows.append((n, float(ref.body_mass[a]), float(plant.body_mass[b]),
                         float(np.linalg.norm(plant.body_ipos[b] - ref.body_ipos[a])),
                         float(np.abs(_tensor(plant, b) - _tensor(ref, a)).max()), float(np.abs(_tensor(ref, a)).max())))
    return rows, sorted(set(rb) - set(pb)), sorted(set(pb) - set(rb))


def foot_geometry(m, bodies):
    """('7 capsule r 10 mm' style summary, (x min, x max, y min, y max, lowest z)) of a foot's
    collision geoms in its body frame (m): capsule axis end points and sphere centres, the
    lowest point one radius below them (boxes: their corners)."""
    kinds, pts, low = {}, [], []
    for g in range(m.ngeom):
        if m.geom_bodyid[g] not in bodies or not m.geom_contype[g]:
            continue
        t = mujoco.mjtGeom(m.geom_type[g])
        size = m.geom_size[g]
        key = (t.name.replace("mjGEOM_", "").lower(), round(float(size[0]) * 1e3, 1))
        kinds[key] = kinds.get(key, 0) + 1
        r = np.zeros(9)
        mujoco.mju_quat2Mat(r, m.geom_quat[g])
        r = r.reshape(3, 3)
        c = m.geom_pos[g]
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            ends = [c + r[:, 2] * size[1], c - r[:, 2] * size[1]]
            low += [e[2] - size[0] for e in ends]
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            ends = [c + r @ (np.array([sx, sy, sz]) * size) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
            low += [e[2] for e in ends]
        else:
            ends = [c]
            low.append(c[2] - size[0])
        pts += ends
    p = np.array(pts)
    desc = ", ".join(f"{n} {k}{' half-size' if k == 'box' else ' r'} {s} mm" for (k, s), n in sorted(kinds.items()))
    return desc, (p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max(), min(low))


def joint_differences(ref_limits, pm):
    """[(joint, URDF effort, plant effort, URDF speed, plant speed, plant armature)]."""
    names, lim = ref_limits
    return [(n, lim[n][0], float(e), lim[n][1], float(v), pm.info["armature"][n])
            for n, e, v in zip(names, pm.effort, pm.vel_limit)]


def table(robot="g1"):
    """docs/robots.md's comparison as Markdown lines."""
    description = robot_description.description_path(robot)
    ref = controller_model(description)
    pm = M.build(description)
    plant = pm.model
    out = [f"| | controller (`{robot_description.load(description)['urdf']}`) | plant ({pm.source}) |",
           "|---|---|---|",
           f"| total mass | {ref.body_subtreemass[0]:.6f} kg | {plant.body_subtreemass[0]:.6f} kg |"]
    rows, only_ref, only_plant = body_differences(ref, plant)
    same = [r for r in rows if abs(r[1] - r[2]) < 1e-6 and r[3] < 1e-6 and r[4] <= 1e-4 * r[5]]
    out.append(f"| moving bodies | {len(rows) + len(only_ref)} | {len(rows) + len(only_plant)}: {len(same)} of them "
               "the same (mass and CoM to 1e-6, inertia to 1e-4 of its largest element) |")
    for n, m0, m1, dc, di, i0 in rows:
        if (n, m0, m1, dc, di, i0) not in same:
            out.append(f"| {n} | {m0:.4f} kg | {m1:.4f} kg; CoM {1e3 * dc:.2f} mm away; inertia "
                       f"max diff {di:.2e} kg m² ({100 * di / i0:.2f} % of its largest) |")
    jd = joint_differences(M.urdf_joint_limits(robot_description.urdf_path(description)), pm)
    diff = [r for r in jd if r[1] != r[2] or r[3] != r[4]]
    for n, e0, e1, v0, v1, _ in diff:
        out.append(f"| {n} limits | {e0:g} N m, {v0:g} rad/s | {e1:g} N m, {v1:g} rad/s |")
    arms = sorted({round(r[5], 7) for r in jd})
    out.append(f"| joint armature | none | {len(arms)} values, {arms[0]:.4g}…{arms[-1]:.4g} kg m² "
               f"({pm.info['joint_data']}) |")
    out.append(f"| joint damping / friction | {_dyn(ref)} | {_dyn(plant)} |")
    for k, side in enumerate(("right", "left")):
        rf = M.rigid_bodies(ref, ref.body(plant.body(min(pm.foot_bodies[k])).name).id)
        g0, e0 = foot_geometry(ref, rf)
        g1, e1 = foot_geometry(plant, pm.foot_bodies[k])
        out.append(f"| {side} foot contact (in its body frame) | {g0}; x {e0[0]:.3f}…{e0[1]:.3f}, "
                   f"y {e0[2]:.3f}…{e0[3]:.3f}, "
                   f"lowest z {e0[4]:.3f} m | {g1}; x {e1[0]:.3f}…{e1[1]:.3f}, y {e1[2]:.3f}…{e1[3]:.3f}, "
                   f"lowest z {e1[4]:.3f} m |")
    return out


def _dyn(m):
    hinge = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    dof = m.jnt_dofadr[hinge]
    return f"max {m.dof_damping[dof].max():g} N m s/rad, {m.dof_frictionloss[dof].max():g} N m"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dcmwalk_harness.engines.mujoco_compare", description=__doc__)
    ap.add_argument("robot", nargs="?", default="g1")
    a = ap.parse_args(argv)
    print("\n".join(table(a.robot)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
