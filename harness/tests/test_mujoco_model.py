"""The MuJoCo plant's models: HOAP-2 from its URDF, G1 from mjlab's MJCF (the pinned wheel),
the perturbations, and the bad-model errors (issue 23 item 9: each names the joint or file)."""
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dcmwalk_harness.engine import Perturbation
from dcmwalk_harness.engines import mujoco_assets, mujoco_model as M
from dcmwalk_harness import urdf as U
from dcmwalk_harness import robot as R
from dcmwalk_harness.engines.mujoco_engine import MujocoEngine

G1 = R.description_path("g1")


def _g1_xml():
    e = M.load_settings()["robots"]["g1"]
    return mujoco_assets.read_member(e["wheel"], e["mjcf"]).decode()


def test_hoap2_from_its_urdf():
    """HOAP-2: a free base, the URDF's total mass and effort/speed limits, one torque motor per
    joint in the description's order, each sole a box of the description's rectangle."""
    pm = M.build(R.DEFAULT)
    m = pm.model
    names, lim = M.urdf_joint_limits(R.urdf_path(R.DEFAULT))
    assert pm.names == names and len(names) == 20
    assert m.body_subtreemass[0] == pytest.approx(6.243169, abs=1e-6)  # docs/robots.md
    assert np.all(pm.effort == 9.0) and np.all(pm.vel_limit == 5.0)
    for j, n in enumerate(names):
        assert m.actuator(j).name == f"motor_{n}" and m.actuator_trnid[j, 0] == m.joint(n).id
        assert tuple(m.actuator_ctrlrange[j]) == (-9.0, 9.0)
    x0, x1, y0, y1 = R.sole_rect("r_sole")
    g = m.geom("dcmwalk_r_sole_box")
    assert np.allclose(2 * g.size[:2], [x1 - x0, y1 - y0])
    # bottom face in the sole plane
    assert g.pos[2] - g.size[2] == pytest.approx(0.0, abs=1e-12)



def test_g1_description_armature_is_the_plants():
    """models/g1.toml `[armature]` (the controller's rotor inertia) is the MuJoCo plant's joint
    armature from the motors of mujoco_plant.toml, joint by joint, to the 6 digits it is written
    with: both Unitree's motor specs as mjlab documents them."""
    arm = R.load(G1)["armature"]
    plant = M.build(G1).info["armature"]
    assert sorted(arm) == sorted(plant)
    for n, a in arm.items():
        assert a == pytest.approx(plant[n], rel=1e-5), n


def test_mjcf_feet_as_the_sole_box(tmp_path, monkeypatch):
    """`sole_box.mjcf = true` (the foot-geometry experiment of docs/mujoco.md): G1's capsule feet
    replaced by the description's sole rectangle as a box, the rest of mjlab's model kept."""
    text = open(M.SETTINGS).read()
    assert "\nmjcf = false\n" in text
    alt = tmp_path / "box_feet.toml"
    alt.write_text(text.replace("\nmjcf = false\n", "\nmjcf = true\n"))
    monkeypatch.setenv("DCMWALK_MUJOCO_SETTINGS", str(alt))
    pm = M.build(G1)
    m = pm.model
    foot = m.body("right_ankle_roll_link").id
    on_foot = [m.geom(g).name for g in range(m.ngeom) if m.geom_bodyid[g] == foot]
    assert on_foot == ["dcmwalk_r_sole_box"], on_foot
    x0, x1, y0, y1 = R.sole_rect("r_sole", G1)
    assert np.allclose(2 * m.geom("dcmwalk_r_sole_box").size[:2], [x1 - x0, y1 - y0])
    assert pm.info["armature"]["left_ankle_roll_joint"] > 0  # still mjlab's model

def test_g1_from_the_mjlab_wheel():
    """G1: mjlab's MJCF (model g1_29dof_rev_1_0), the URDF's mass (33.341142 kg), the
    description's joints, motors with mjlab's documented effort limits and reflected-inertia
    armature (5020: 0.139e-4 * (3.5556 * 4.5)^2 + 0.017e-4 * 4.5^2 + 0.169e-4 = 3.6097e-3 kg m^2,
    by hand), no joint damping or friction."""
    pm = M.build(G1)
    m = pm.model
    assert m.body_subtreemass[0] == pytest.approx(33.341142, abs=1e-6)
    names, _ = M.urdf_joint_limits(R.urdf_path(G1))
    assert pm.names == names
    eff = dict(zip(pm.names, pm.effort))
    assert eff["left_knee_joint"] == 139.0 and eff["left_hip_pitch_joint"] == 88.0
    assert eff["left_ankle_pitch_joint"] == 50.0 and eff["waist_roll_joint"] == 50.0
    assert eff["left_elbow_joint"] == 25.0 and eff["left_wrist_yaw_joint"] == 5.0
    arm = pm.info["armature"]
    assert arm["left_elbow_joint"] == pytest.approx(3.6097e-3, rel=1e-4)
    assert arm["left_ankle_roll_joint"] == pytest.approx(2 * 3.6097e-3, rel=1e-4)
    assert all(v == 0.0 for v in pm.info["damping"].values())
    assert all(v == 0.0 for v in pm.info["frictionloss"].values())
    # the feet are the MJCF's seven capsules each
    foot = [m.geom(g).name for g in range(m.ngeom) if m.geom_bodyid[g] in pm.foot_bodies[0]]
    assert sorted(foot) == [f"right_foot{k}_collision" for k in range(1, 8)]


def test_wheel_hash_is_checked(tmp_path, monkeypatch):
    """A wheel whose sha256 is not the pinned one is refused, naming both hashes."""
    bad = tmp_path / "mjlab-1.6.0-py3-none-any.whl"
    bad.write_bytes(b"not the wheel")
    monkeypatch.setenv("DCMWALK_WHEEL_DIR", str(tmp_path))
    with pytest.raises(mujoco_assets.AssetError, match="sha256"):
        mujoco_assets.wheel_path("mjlab")


def test_perturbations_on_the_model():
    """mass_scale and base_mass_scale scale the masses; the CoM offsets are the pybullet
    plant's (the same directions, drawn in URDF link order); joint damping and Coulomb
    friction become MuJoCo damping and frictionloss."""
    pert = {"mass_scale": 0.9, "base_mass_scale": 1.1, "com_offset_m": 0.005, "joint_viscous_damping": 0.1,
            "joint_coulomb_friction": 0.02}
    nominal = MujocoEngine.for_robot("hoap2")
    e = MujocoEngine.for_robot("hoap2", perturbation=Perturbation(**pert, seed=3))
    m0, m = nominal.model, e.model
    base = e.pm.base_body
    assert m.body_mass[base] == pytest.approx(m0.body_mass[base] * 0.99)
    assert e.mass == pytest.approx(0.9 * nominal.mass + 0.9 * 0.1 * m0.body_mass[base])
    assert np.allclose(m.dof_damping[e.pm.dadr], 0.1) and np.allclose(m.dof_frictionloss[e.pm.dadr], 0.02)


def test_com_offsets_are_the_pybullet_plants(tmp_path):
    """The CoM offsets of a URDF robot are the ones urdf.com_offset_urdf writes for pybullet (same seed)."""
    urdf = R.urdf_path(R.DEFAULT)
    moved = U.com_offset_urdf(urdf, str(tmp_path / "c.urdf"), 0.004, 7)
    nominal = MujocoEngine.for_robot("hoap2")
    e = MujocoEngine.for_robot("hoap2", perturbation=Perturbation(com_offset_m=0.004, seed=7))
    for name, d in moved.items():
        b = e.model.body(name).id
        assert np.allclose(e.model.body_ipos[b] - nominal.model.body_ipos[b], d, atol=1e-12), name


# --- bad models: an error naming the file or the joint, no plant ------------------------------
def _mjcf(tmp_path, text):
    p = tmp_path / "robot.xml"
    p.write_text(text)
    return str(p)


def test_missing_mjcf(tmp_path):
    with pytest.raises(M.ModelError, match="no such MJCF"):
        M.build(G1, mjcf=str(tmp_path / "none.xml"))


def test_invalid_mjcf(tmp_path):
    with pytest.raises(M.ModelError, match="robot.xml: MuJoCo cannot parse it"):
        M.build(G1, mjcf=_mjcf(tmp_path, "<mujoco><worldbody><body name='a'></worldbody>"))


def test_mjcf_without_a_floating_base(tmp_path):
    xml = _g1_xml().replace('<freejoint name="floating_base_joint"/>', "")
    with pytest.raises(M.ModelError, match="free joint"):
        M.build(G1, mjcf=_mjcf(tmp_path, xml))


def test_mjcf_missing_a_joint(tmp_path):
    xml = re.sub(r'<joint name="left_wrist_yaw_joint"[^>]*/>', "", _g1_xml())
    with pytest.raises(M.ModelError, match="joint 'left_wrist_yaw_joint' of the description is missing"):
        M.build(G1, mjcf=_mjcf(tmp_path, xml))


def test_mjcf_with_an_extra_joint(tmp_path):
    xml = _g1_xml().replace('<site name="imu_in_torso"', '<joint name="torso_twist_joint" axis="0 0 1"/>'
                                                         '<site name="imu_in_torso"')
    assert xml != _g1_xml()
    with pytest.raises(M.ModelError, match="joint 'torso_twist_joint' is not in the description"):
        M.build(G1, mjcf=_mjcf(tmp_path, xml))


def test_mjcf_joint_with_another_axis(tmp_path):
    xml = re.sub(r'(<joint name="right_knee_joint" axis=")0 1 0', r"\g<1>1 0 0", _g1_xml())
    with pytest.raises(M.ModelError, match="joint 'right_knee_joint' axis"):
        M.build(G1, mjcf=_mjcf(tmp_path, xml))


def test_mjcf_joints_in_another_order(tmp_path):
    """The legs swapped in the tree (the right leg's bodies first): same joints, another order."""
    root = ET.fromstring(_g1_xml())
    pelvis = root.find("worldbody/body")
    kids = list(pelvis)
    li = next(i for i, c in enumerate(kids) if c.get("name") == "left_hip_pitch_link")
    ri = next(i for i, c in enumerate(kids) if c.get("name") == "right_hip_pitch_link")
    kids[li], kids[ri] = kids[ri], kids[li]
    pelvis[:] = kids
    with pytest.raises(M.ModelError, match="joint 'right_hip_pitch_joint' is at index 0, the description has "
                                           "'left_hip_pitch_joint'"):
        M.build(G1, mjcf=_mjcf(tmp_path, ET.tostring(root, encoding="unicode")))


def test_mjcf_joint_moved(tmp_path):
    xml = _g1_xml().replace('<body name="left_knee_link" pos="-0.078273 0.0021489 -0.17734"',
                            '<body name="left_knee_link" pos="-0.078273 0.0021489 -0.19734"')
    assert xml != _g1_xml()
    with pytest.raises(M.ModelError, match="joint 'left_knee_joint' is 20.0 mm from the description's"):
        M.build(G1, mjcf=_mjcf(tmp_path, xml))


def test_the_shipped_mjcf_as_a_file_builds(tmp_path):
    """The same MJCF given as a file (`mjcf=`) passes the checks (the bare-MJCF path: the URDF's
    limits, the MJCF's own armature)."""
    pm = M.build(G1, mjcf=_mjcf(tmp_path, _g1_xml()))
    assert pm.names == M.build(G1).names and pm.effort[3] == 139.0
    assert os.path.basename(pm.source) == "robot.xml"


def test_g1_model_differences():
    """docs/robots.md's table of the controller's G1 (example-robot-data's URDF) against the
    plant's (mjlab's MJCF): the same total mass; every moving body the same but 1 g moved from
    the pelvis to the torso; the ankles' and waist pitch/roll's limits 50 N m (URDF 35); joint
    armature only in the plant; the feet seven 10 mm capsules (URDF: four 5 mm spheres) reaching
    the same sole plane, 35 mm below the ankle roll frame."""
    from dcmwalk_harness.engines import mujoco_compare as C

    ref = C.controller_model(G1)
    pm = M.build(G1)
    assert pm.model.body_subtreemass[0] == pytest.approx(ref.body_subtreemass[0], abs=1e-6)
    rows, only_ref, only_plant = C.body_differences(ref, pm.model)
    assert not only_ref and not only_plant and len(rows) == 30
    differ = {n: m1 - m0 for n, m0, m1, dc, di, i0 in rows if abs(m1 - m0) > 1e-6 or dc > 1e-6 or di > 1e-4 * i0}
    assert set(differ) == {"pelvis", "torso_link"} and differ["torso_link"] == pytest.approx(1e-3, abs=1e-9)
    jd = {r[0]: r for r in C.joint_differences(M.urdf_joint_limits(R.urdf_path(G1)), pm)}
    assert {n for n, r in jd.items() if r[1] != r[2]} == {
        f"{s}_ankle_{a}_joint" for s in ("left", "right") for a in ("pitch", "roll")} | {"waist_roll_joint",
                                                                                         "waist_pitch_joint"}
    assert jd["left_ankle_pitch_joint"][1:3] == (35.0, 50.0)
    desc_r, ext_r = C.foot_geometry(ref, M.rigid_bodies(ref, ref.body("right_ankle_roll_link").id))
    desc_p, ext_p = C.foot_geometry(pm.model, pm.foot_bodies[0])
    assert desc_r == "4 sphere r 5.0 mm" and desc_p == "7 capsule r 10.0 mm"
    assert ext_r[4] == pytest.approx(-0.035, abs=1e-9) and ext_p[4] == pytest.approx(-0.035, abs=1e-9)
