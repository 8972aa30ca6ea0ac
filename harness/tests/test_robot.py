"""One robot description for Rust and Python: `dcmwalk robot --json` (src/robot/) and
dcmwalk_harness.robot read models/hoap2.toml alike; the facts Rust derives from it (mass, z̄,
ω_X, base height) agree with Pinocchio; the harness's users of the facts take them from there."""
import json
import math
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from dcmwalk_harness import bench_qp, robot
from dcmwalk_harness.urdf import joint_order as urdf_joint_names
from dcmwalk_harness.plant import crouch_posture


@pytest.fixture(scope="module")
def rust(dcmwalk_cli):
    out = subprocess.run([dcmwalk_cli, "robot", "--robot", robot.DEFAULT, "--json"], capture_output=True,
                         text=True, timeout=120, check=True).stdout
    return json.loads(out)


def test_rust_and_python_read_the_same_description(rust):
    d = rust["derived"]
    assert rust["robot"] == robot.load()  # every section, value for value
    names = urdf_joint_names(robot.urdf_path())
    assert d["joint_order"] == names
    for posture in ("flat", "stairs"):
        np.testing.assert_array_equal(d["crouch"][posture]["theta_rad"], robot.crouch_rad(names, posture))
        np.testing.assert_array_equal(crouch_posture(names, posture), robot.crouch_rad(names, posture))
    for c in rust["robot"]["contacts"]:
        assert robot.sole_rect(c["frame"]) == (c["x_min_m"], c["x_max_m"], c["y_min_m"], c["y_max_m"])
    assert (bench_qp.COP_X_M, bench_qp.COP_Y_M, bench_qp.MU) == ((-0.040, 0.058), (-0.0315, 0.0315), 1.0)
    assert d["damped_joints"] == [n for n in names if "shoulder" in n or "elbow" in n]


def test_derived_facts_agree_with_pinocchio(rust):
    d = rust["derived"]
    model = pin.buildModelFromUrdf(robot.urdf_path(), pin.JointModelFreeFlyer())
    data = model.createData()
    assert d["total_mass_kg"] == pytest.approx(pin.computeTotalMass(model), rel=1e-12)
    names = urdf_joint_names(robot.urdf_path())
    for posture, p in d["crouch"].items():
        q = pin.neutral(model)
        for n, th in zip(names, robot.crouch_rad(names, posture)):
            q[model.joints[model.getJointId(n)].idx_q] = th
        pin.framesForwardKinematics(model, data, q)
        z_sole = np.mean([data.oMf[model.getFrameId(f)].translation[2] for f in ("r_sole", "l_sole")])
        z_com = pin.centerOfMass(model, data, q)[2]
        assert p["base_height_above_soles_m"] == pytest.approx(-z_sole, abs=1e-12)
        assert p["z_bar_m"] == pytest.approx(z_com - z_sole, abs=1e-12)
        assert p["omega_x"] == pytest.approx(math.sqrt(9.81 / p["z_bar_m"]), rel=1e-12)
    # the file's stated base height (used by the pybullet tests) is the kinematics' to 0.05 mm
    assert d["crouch"]["flat"]["base_height_above_soles_m"] == pytest.approx(robot.base_height_flat_m(), abs=5e-5)


def test_unknown_posture_and_frame_are_named():
    with pytest.raises(KeyError, match="no crouch posture 'run'.*flat, stairs"):
        robot.crouch_deg("run")
    with pytest.raises(KeyError, match="no contact frame 'r_hand'"):
        robot.sole_rect("r_hand")


def test_cli_refuses_a_bad_description_naming_the_field(dcmwalk_cli, tmp_path):
    bad = tmp_path / "bad.toml"
    text = open(robot.DEFAULT).read().replace("max_tilt_deg = 30.0", "max_tilt_deg = 120.0")
    bad.write_text(text.replace('urdf = "hoap2.urdf"', f'urdf = "{robot.urdf_path()}"'))
    r = subprocess.run([dcmwalk_cli, "robot", "--robot", str(bad), "--json"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1 and r.stdout == ""
    assert "`safety.max_tilt_deg`" in r.stderr and "(0, 90]" in r.stderr, r.stderr


def test_facts_read_the_feet_in_either_json_shape():
    """robot.facts reads `dcmwalk robot --json` in one place: the resolved feet (frame and side,
    right first) when the JSON has them, else the description's end_effectors.feet."""
    raw = {"derived": {"joint_order": ["a"], "gravity_m_s2": 9.81, "total_mass_kg": 1.0, "crouch": {}},
           "robot": {"name": "x", "end_effectors": {"feet": ["r_sole", "l_sole"]},
                     "crouch": {"base_height_flat_m": 0.2}}}
    assert robot._facts_of("x.toml", raw).feet == ("r_sole", "l_sole")
    raw["derived"]["feet"] = [{"frame": "left_foot", "side": "left"}, {"frame": "right_foot", "side": "right"}]
    f = robot._facts_of("x.toml", raw)
    assert f.feet == ("right_foot", "left_foot") and f.gravity_w() == [0.0, 0.0, -9.81]


def test_facts_are_rusts_view_of_the_description(rust):
    f = robot.facts()
    assert list(f.joint_order) == rust["derived"]["joint_order"] == urdf_joint_names(robot.urdf_path())
    assert f.feet == ("r_sole", "l_sole") and f.gravity_m_s2 == rust["derived"]["gravity_m_s2"]
    assert f.crouch("flat") == rust["derived"]["crouch"]["flat"]["theta_rad"]
    with pytest.raises(KeyError, match="no crouch posture 'run'"):
        f.crouch("run")
