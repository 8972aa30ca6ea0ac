"""Other humanoids from example-robot-data (issue 15): for the descriptions models/{g1,talos,bolt}.toml,
`dcmwalk robot --json` and dcmwalk_harness.robot read the same file and find the same URDF
(`package://` in the installed example-robot-data), and the facts Rust derives (mass, joint order,
per crouch posture the base height above the soles, z̄, ω_X) agree with Pinocchio's model of that
URDF with the description's extra frames. `dcmwalk model` picks the instantiation from the URDF's
joint count and names the supported counts for any other."""
import json
import math
import os
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from dcmwalk_harness import robot
from dcmwalk_harness.urdf import joint_order as urdf_joint_names

JOINTS = {"g1": 29, "talos": 32, "bolt": 6}


def rust_robot(cli, name, *extra):
    r = subprocess.run([cli, "robot", "--robot", robot.description_path(name), "--json", *extra],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def pin_model(name):
    """Pinocchio's free-flyer model of the description's URDF with its extra frames."""
    d = robot.load(robot.description_path(name))
    model = pin.buildModelFromUrdf(robot.urdf_path(robot.description_path(name)), pin.JointModelFreeFlyer())
    for f in d.get("extra_frames", []):
        pid = model.getFrameId(f["parent"])
        pf = model.frames[pid]
        rpy = np.radians(f.get("rpy_deg", [0.0, 0.0, 0.0]))
        local = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(f["xyz_m"], dtype=float))
        model.addFrame(pin.Frame(f["name"], pf.parentJoint, pid, pf.placement * local, pin.FrameType.OP_FRAME))
    return d, model


@pytest.mark.parametrize("name", sorted(JOINTS))
def test_description_rust_python_and_pinocchio_agree(dcmwalk_cli, name):
    share = robot.example_robot_data_share()
    assert share is not None, "example-robot-data is not installed (harness/requirements.txt)"
    rust = rust_robot(dcmwalk_cli, name, "--package-path", share)
    d, model = pin_model(name)
    assert rust["robot"] == d  # every section, value for value
    der = rust["derived"]
    urdf = robot.urdf_path(robot.description_path(name))
    assert os.path.samefile(der["urdf"], urdf)
    names = urdf_joint_names(urdf)
    assert len(names) == JOINTS[name] == d["joint_count"]
    assert der["joint_order"] == names
    assert der["total_mass_kg"] == pytest.approx(pin.computeTotalMass(model), rel=1e-12)
    damped = {j for g in d["tasks"]["damped"] for j in d["joint_groups"][g]}
    assert der["damped_joints"] == [n for n in names if n in damped]
    data = model.createData()
    feet = d["end_effectors"]["feet"]
    for posture, p in der["crouch"].items():
        theta = robot.crouch_rad(names, posture, robot.description_path(name))
        np.testing.assert_array_equal(p["theta_rad"], theta)
        q = pin.neutral(model)
        for n, th in zip(names, theta):
            q[model.joints[model.getJointId(n)].idx_q] = th
        pin.framesForwardKinematics(model, data, q)
        z_sole = np.mean([data.oMf[model.getFrameId(f)].translation[2] for f in feet])
        z_com = pin.centerOfMass(model, data, q)[2]
        assert p["base_height_above_soles_m"] == pytest.approx(-z_sole, abs=1e-12)
        assert p["z_bar_m"] == pytest.approx(z_com - z_sole, abs=1e-12)
        assert p["omega_x"] == pytest.approx(math.sqrt(9.81 / p["z_bar_m"]), rel=1e-12)
        # The crouch keeps the soles level (base upright): each sole's z axis is the world's (not
        # for Bolt: point feet without ankles, its foot frames turn with the shanks).
        for f in feet if name != "bolt" else []:
            assert data.oMf[model.getFrameId(f)].rotation[:, 2] == pytest.approx([0, 0, 1], abs=1e-3), (posture, f)
    # The file's stated base height is the kinematics' to 0.05 mm.
    assert der["crouch"]["flat"]["base_height_above_soles_m"] == pytest.approx(d["crouch"]["base_height_flat_m"],
                                                                               abs=5e-5)


def test_package_path_from_the_environment_and_its_error(dcmwalk_cli):
    share = robot.example_robot_data_share()
    env = {**os.environ, "DCMWALK_PACKAGE_PATH": os.pathsep.join(["/nonexistent", share])}
    r = subprocess.run([dcmwalk_cli, "robot", "--robot", robot.description_path("bolt"), "--json"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["derived"]["joint_order"][0] == "FL_HAA"
    env["DCMWALK_PACKAGE_PATH"] = "/nonexistent"
    r = subprocess.run([dcmwalk_cli, "robot", "--robot", robot.description_path("bolt")], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and r.stdout == ""
    assert "`urdf`" in r.stderr and "/nonexistent" in r.stderr and "--package-path" in r.stderr, r.stderr


@pytest.mark.parametrize("name", sorted(JOINTS))
def test_model_command_detects_the_joint_count(dcmwalk_cli, name):
    urdf = robot.urdf_path(robot.description_path(name))
    r = subprocess.run([dcmwalk_cli, "model", urdf], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert f"({JOINTS[name]} joints" in r.stdout
    _, model = pin_model(name)
    mass = float(r.stdout.split("total mass: ")[1].split()[0])
    assert mass == pytest.approx(pin.computeTotalMass(model), abs=5e-7)
    r = subprocess.run([dcmwalk_cli, "model", urdf, "--joints", "20"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and f"found {JOINTS[name]}, expected 20" in r.stderr, r.stderr


def test_model_command_names_the_supported_counts(dcmwalk_cli):
    # talos_full_v2: 44 revolute joints (hands and all), no compiled instantiation.
    urdf = os.path.join(robot.example_robot_data_share(), "example-robot-data", "robots", "talos_data", "robots",
                        "talos_full_v2.urdf")
    assert len(urdf_joint_names(urdf)) == 44
    r = subprocess.run([dcmwalk_cli, "model", urdf], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and r.stdout == ""
    assert "44 revolute joints" in r.stderr and "[6, 20, 25, 29, 32]" in r.stderr, r.stderr


def test_plan_command_resolves_another_robots_walk_in_its_crouch(dcmwalk_cli):
    """`dcmwalk plan --robot` loads G1 from its description: the walk's stance is G1's in its
    crouch (the soles 0.237 m apart, as Pinocchio places them), the plan's sole is G1's
    `[[contacts]]` rectangle; Bolt (6 joints: no controller) is refused naming the counts."""
    env = dict(os.environ, DCMWALK_PACKAGE_PATH=robot.example_robot_data_share())
    g1 = robot.description_path("g1")
    r = subprocess.run([dcmwalk_cli, "plan", "--robot", g1, "--json"], capture_output=True, text=True,
                       timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    plan = json.loads(r.stdout)
    x_min, x_max, y_min, y_max = robot.sole_rect("r_sole", g1)
    assert plan["sole"] == {"x_min": x_min, "x_max": x_max, "half_width": y_max} and y_min == -y_max
    assert plan["crouch_legs_deg"] is None and len(plan["footsteps"]) == 8
    d, model = pin_model("g1")
    data = model.createData()
    names = urdf_joint_names(robot.urdf_path(g1))
    q = pin.neutral(model)
    for n, th in zip(names, robot.crouch_rad(names, "flat", g1)):
        q[model.joints[model.getJointId(n)].idx_q] = th
    pin.framesForwardKinematics(model, data, q)
    width = data.oMf[model.getFrameId("l_sole")].translation[1] - data.oMf[model.getFrameId("r_sole")].translation[1]
    left, right = (f["r_sole_w"] for f in plan["initial"])
    assert left[1] - right[1] == pytest.approx(width, abs=1e-9)
    r = subprocess.run([dcmwalk_cli, "plan", "--robot", robot.description_path("bolt"), "--json"],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 1 and "6 revolute joints" in r.stderr and "[20, 25, 29, 32]" in r.stderr, r.stderr


@pytest.fixture(scope="module")
def bench_robots(tmp_path_factory):
    """dcmwalk-bench-robots (test profile) run briefly on the four descriptions: its JSON."""
    subprocess.run(["cargo", "build", "--quiet", "--profile", "test", "--bin", "dcmwalk-bench-robots"],
                   cwd=robot.ROOT, check=True, timeout=900)
    out = tmp_path_factory.mktemp("bench_robots") / "robots.json"
    exe = os.path.join(robot.ROOT, "target", "debug", "dcmwalk-bench-robots")
    r = subprocess.run([exe, "--ticks", "300", "--package-path", robot.example_robot_data_share(), "--out", str(out)],
                       cwd=robot.ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def test_bench_rows_per_robot_and_the_model_plant_walk(bench_robots):
    rows = {r["robot"]: r for r in bench_robots["rows"]}
    assert list(rows) == ["hoap2", "g1", "talos", "bolt"]
    for name in ("hoap2", "g1", "talos"):
        r, rec = rows[name], rows[name]["recorded"]
        # The paper's flat walk (8 steps, 0.70 m) in the model plant, whole plan, no stop.
        assert rec["stopped"] is None and rec["plan_finished"] and rec["steps"] == 8, (name, rec)
        assert rec["base_travel_m"][0] == pytest.approx(0.70, abs=0.02), (name, rec)
        assert r["tick"]["samples"] == 300 and r["rbd_sequence"]["samples"] == 300
    assert rows["bolt"]["rbd_sequence"]["samples"] == 300 and "tick" not in rows["bolt"]
    assert "6 revolute joints" in rows["bolt"]["tick_not_measured"] and "[20, 25, 29, 32]" in rows["bolt"][
        "tick_not_measured"]


def test_bench_report_has_the_per_robot_rows(bench_robots):
    from dcmwalk_harness import bench_report

    text = "\n".join(bench_report.section_robots(bench_robots))
    for name in ("hoap2", "g1", "talos", "bolt"):
        assert f"| {name} |" in text, text
    assert text.count("plan finished") == 3 and "tick not measured" in text
    assert "robots.json missing" in "\n".join(bench_report.section_robots(None))
