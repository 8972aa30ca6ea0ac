"""The HOAP-2 fact tables (models/hoap2/*.csv) and the URDFs generated from them.

- the committed URDFs are what harness/tools/gen_urdf.py writes from the tables;
- the tables' own figures (forward kinematics of the CSV rows, `gen_urdf.py --figures`) are the
  ones models/README.md states: total mass, CoM height above the soles per standing posture;
- Pinocchio on the generated URDFs (an independent implementation of the kinematics and the
  mass properties) gives the tables' figures, and pybullet loads the 20-joint URDF with its mass;
- the tables agree with each other (the 20-joint base link is the locked upper body of the
  25-joint variant) and with models/hoap2.toml (the sole rectangles).
"""
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "harness", "tools"))
import gen_urdf  # noqa: E402

FACTS = os.path.join(ROOT, "models", "hoap2")
URDF = os.path.join(ROOT, "models", "hoap2.urdf")
MODELS = {"hoap2": ("hoap2.urdf", "joints.csv", "links.csv"),
          "hoap2_25": ("hoap2_25.urdf", "joints_25.csv", "links_25.csv")}

# models/README.md "Figures": mass [kg] and CoM height above the soles [m] per posture of
# gen_urdf.POSTURES, as measured when the tables were collected (5 decimals).
README_FIGURES = {
    "hoap2": (6.2432, {"zero": 0.27110, "arms_down": 0.26047, "bent": 0.25005, "bent_arms_down": 0.23942,
                       "paper": 0.24006}),
    "hoap2_25": (6.3376, {"zero": 0.27276, "arms_down": 0.25928, "bent": 0.25162, "bent_arms_down": 0.23815,
                          "paper": 0.23889}),
}
POSTURE_DEG = {key: deg for key, _, deg in gen_urdf.POSTURES}
# Four frame links (soles, hand tips) of 1e-6 kg each, which the tables do not have.
FRAME_MASS = 4 * gen_urdf.FRAME_MASS


def test_urdf_matches_fact_tables():
    gen = os.path.join(ROOT, "harness", "tools", "gen_urdf.py")
    r = subprocess.run([sys.executable, gen, "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("name", sorted(MODELS))
def test_table_figures_are_the_documented_ones(name):
    _, jf, lf = MODELS[name]
    figs = gen_urdf.figures(FACTS, jf, lf)
    mass, heights = README_FIGURES[name]
    assert sorted(figs) == sorted(heights)
    for key, f in figs.items():
        assert f["mass_kg"] == pytest.approx(mass, abs=5e-5), key
        assert f["com_height_m"] == pytest.approx(heights[key], abs=5e-6), key


@pytest.mark.parametrize("name", sorted(MODELS))
def test_pinocchio_on_the_urdf_gives_the_table_figures(name):
    import pinocchio as pin

    urdf, jf, lf = MODELS[name]
    # free flyer (a fixed base puts the root link's inertia on the universe, which the CoM
    # skips); q starts at pin.neutral: the base upright at the origin
    model = pin.buildModelFromUrdf(os.path.join(ROOT, "models", urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    soles = [model.getFrameId(f) for f in ("r_sole", "l_sole")]
    for key, f in gen_urdf.figures(FACTS, jf, lf).items():
        q = pin.neutral(model)
        for joint, rad in gen_urdf.posture(POSTURE_DEG[key]).items():
            q[model.joints[model.getJointId(joint)].idx_q] = rad
        com = pin.centerOfMass(model, data, q)
        pin.updateFramePlacements(model, data)
        sole_z = np.mean([data.oMf[s].translation[2] for s in soles])
        mass = sum(i.mass for i in model.inertias)
        assert mass == pytest.approx(f["mass_kg"] + FRAME_MASS, abs=1e-12), key
        # the frame links' 4e-6 kg move the CoM by < 1e-6 m
        np.testing.assert_allclose(com, f["com_m"], atol=1e-6, err_msg=key)
        assert com[2] - sole_z == pytest.approx(f["com_height_m"], abs=1e-6), key


def test_pybullet_total_mass():
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        b = p.loadURDF(URDF, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = p.getNumJoints(b, physicsClientId=cid)
        total = sum(p.getDynamicsInfo(b, i, physicsClientId=cid)[0] for i in range(-1, n))
        assert total == pytest.approx(README_FIGURES["hoap2"][0] + FRAME_MASS, abs=5e-5)
        assert n == 24
    finally:
        p.disconnect(cid)


def test_base_link_is_the_locked_upper_body_of_the_25_joint_variant():
    """links.csv's base_link (mass, CoM, inertia about the CoM) = the composite of pelvis, torso,
    neck and head of links_25.csv at q = 0 (models/README.md "Sources and the choices": the V6
    file's own tensor cannot be reproduced from its parts)."""
    joints = gen_urdf.read_csv(os.path.join(FACTS, "joints_25.csv"))
    links = {r["name"]: r for r in gen_urdf.read_csv(os.path.join(FACTS, "links_25.csv"))}
    pose = gen_urdf.link_poses(joints, links, {})
    mass, com, inertia = gen_urdf.mass_properties(links, pose, only={"pelvis", "torso", "neck_link", "head"})
    base = {r["name"]: r for r in gen_urdf.read_csv(os.path.join(FACTS, "links.csv"))}["base_link"]
    assert mass == pytest.approx(float(base["mass_kg"]), abs=1e-9)
    np.testing.assert_allclose(com, [float(base[k]) for k in ("com_x", "com_y", "com_z")], atol=1e-9)
    want = {k: float(base[k]) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    got = {"ixx": inertia[0][0], "iyy": inertia[1][1], "izz": inertia[2][2], "ixy": inertia[0][1],
           "ixz": inertia[0][2], "iyz": inertia[1][2]}
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-5, abs=1e-10), k  # the table's 6 digits


def test_description_soles_are_the_table_rectangles():
    """models/hoap2.toml's [[contacts]] rectangles are contact.csv's sole-frame rows."""
    with open(os.path.join(ROOT, "models", "hoap2.toml"), "rb") as fh:
        desc = tomllib.load(fh)
    rows = {r["frame"].split()[0]: r for r in gen_urdf.read_csv(os.path.join(FACTS, "contact.csv"))}
    assert sorted(c["frame"] for c in desc["contacts"]) == ["l_sole", "r_sole"]
    for c in desc["contacts"]:
        row = rows[c["frame"]]
        for k in ("x_min", "x_max", "y_min", "y_max"):
            assert c[k + "_m"] == float(row[k]), (c["frame"], k)
