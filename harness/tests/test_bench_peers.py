"""Peer benchmarks: the shared states file, the QP's solution, the C++ peers against Pinocchio's
Python bindings. No timing assertions."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import proxsuite  # noqa: F401  (pinned with pin in harness/requirements.txt: missing fails, not skips)
import pytest

from dcmwalk_harness import bench_qp, bench_states
from dcmwalk_harness.angles import quat_angle

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "models" / "hoap2.urdf"
SEED = 7
COUNT = 8


def urdf_limits() -> dict[str, tuple[float, float, float]]:
    """Independent read of the URDF: revolute joint name → (lower, upper, velocity)."""
    out = {}
    for j in ET.parse(URDF).getroot().iter("joint"):
        if j.get("type") == "revolute":
            lim = j.find("limit")
            out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")), float(lim.get("velocity")))
    return out


@pytest.fixture(scope="module")
def model():
    return pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())


@pytest.fixture(scope="module")
def states_doc(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "states.json"
    bench_states.write_states(path, bench_states.generate_states(URDF, COUNT, SEED))
    return path, bench_states.read_states(path)


def test_states_file_sizes_quaternions_limits(states_doc):
    _, doc = states_doc
    limits = urdf_limits()
    assert doc["format"] == "dcmwalk-bench-states/1"
    assert doc["seed"] == SEED and doc["count"] == COUNT == len(doc["states"])
    assert doc["nj"] == 20 and doc["nv"] == 26
    assert doc["joint_names"] == list(limits)  # URDF file order
    assert sorted(doc["pin_joint_names"]) == sorted(limits)
    sizes = {"r_base_w": 3, "quat_base_w": 4, "theta": 20, "v_base_w": 3, "omega_base_w": 3,
             "theta_dot": 20, "a_base_w": 3, "alpha_base_w": 3, "theta_ddot": 20,
             "pin_q": 27, "pin_v": 26, "pin_a": 26}
    for s in doc["states"]:
        for key, n in sizes.items():
            assert len(s[key]) == n, key
            assert all(math.isfinite(x) for x in s[key]), key
        quat = np.array(s["quat_base_w"])
        assert abs(np.linalg.norm(quat) - 1.0) < 1e-12
        angle = quat_angle(quat, [0.0, 0.0, 0.0, 1.0])
        assert angle > 0.5, "base orientation should be far from the identity"
        for name, th, thd in zip(doc["joint_names"], s["theta"], s["theta_dot"]):
            lo, hi, vmax = limits[name]
            assert lo <= th <= hi, name
            assert abs(thd) <= vmax, name
    # Same seed, same file; another seed, other states.
    again = bench_states.generate_states(URDF, COUNT, SEED)
    assert json.loads(json.dumps(again)) == doc
    other = bench_states.generate_states(URDF, COUNT, SEED + 1)
    assert other["states"][0]["theta"] != doc["states"][0]["theta"]


def test_pinocchio_coordinates_match_usual_ones(states_doc, model):
    """pin_q/pin_v/pin_a describe the same motion as the usual coordinates (Pinocchio as oracle)."""
    _, doc = states_doc
    data = model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    base = model.getFrameId("base_link")
    for s in doc["states"]:
        q, v, a = (np.array(s[k]) for k in ("pin_q", "pin_v", "pin_a"))
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(data.oMf[base].translation, s["r_base_w"], atol=1e-12)
        rot = pin.Quaternion(np.array(s["quat_base_w"])).toRotationMatrix()
        np.testing.assert_allclose(data.oMf[base].rotation, rot, atol=1e-12)
        twist = pin.getFrameVelocity(model, data, base, lwa)
        np.testing.assert_allclose(twist.linear, s["v_base_w"], atol=1e-12)
        np.testing.assert_allclose(twist.angular, s["omega_base_w"], atol=1e-12)
        acc = pin.getFrameClassicalAcceleration(model, data, base, lwa)
        np.testing.assert_allclose(acc.linear, s["a_base_w"], atol=1e-11)
        np.testing.assert_allclose(acc.angular, s["alpha_base_w"], atol=1e-11)
        for k, name in enumerate(doc["joint_names"]):
            jm = model.joints[model.getJointId(name)]
            assert q[jm.idx_q] == s["theta"][k]
            assert v[jm.idx_v] == s["theta_dot"][k]
            assert a[jm.idx_v] == s["theta_ddot"][k]


def check_qp_solution(model, q, v, x, contacts):
    """Independent check of a QP solution: RNEA base rows, sole accelerations by second-order
    FK, friction pyramid, unilateral force and CoP from the sole-frame wrench."""
    data = model.createData()
    nv = model.nv
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    a = x[:nv]
    tau = pin.rnea(model, data, q, v, a).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for k, name in enumerate(contacts):
        jk = pin.getFrameJacobian(model, data, model.getFrameId(name), lwa)
        tau -= jk.T @ x[nv + 6 * k : nv + 6 * k + 6]
    assert np.max(np.abs(tau[:6])) < 1e-6, tau[:6]
    pin.forwardKinematics(model, data, q, v, a)
    pin.updateFramePlacements(model, data)
    tol = 1e-7
    for k, name in enumerate(contacts):
        fid = model.getFrameId(name)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector
        assert np.max(np.abs(acc)) < 1e-6, (name, acc)
        rot = data.oMf[fid].rotation
        f = rot.T @ x[nv + 6 * k : nv + 6 * k + 3]
        m = rot.T @ x[nv + 6 * k + 3 : nv + 6 * k + 6]
        assert f[2] >= -tol
        assert abs(f[0]) <= bench_qp.MU * f[2] + tol and abs(f[1]) <= bench_qp.MU * f[2] + tol
        if f[2] > 1e-6:
            x_cop, y_cop = -m[1] / f[2], m[0] / f[2]
            assert bench_qp.COP_X_M[0] - 1e-6 <= x_cop <= bench_qp.COP_X_M[1] + 1e-6
            assert bench_qp.COP_Y_M[0] - 1e-6 <= y_cop <= bench_qp.COP_Y_M[1] + 1e-6


@pytest.mark.parametrize("single_support", [False, True])
def test_qp_solution_satisfies_its_constraints(states_doc, model, single_support):
    import proxsuite

    _, doc = states_doc
    s = doc["states"][0]
    q, v = np.array(s["pin_q"]), np.array(s["pin_v"])
    qp = bench_qp.build_qp(model, model.createData(), q, v, doc["pin_joint_names"], single_support)
    nc = 1 if single_support else 2
    assert qp.h_mat.shape == (26 + 6 * nc,) * 2 and qp.a_eq.shape[0] == 6 + 6 * nc
    assert qp.c_in.shape[0] == 9 * nc
    x, solver = bench_qp.solve_qp(qp)
    assert solver.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    r = bench_qp.residuals(qp, x)
    assert r["dynamics_base_rows"] < 1e-6 and r["contact_acceleration"] < 1e-6
    assert r["inequality_violation"] < 1e-7
    check_qp_solution(model, q, v, x, qp.contacts)
    # The contacts carry load (the tasks ask for momentum change against gravity).
    assert np.linalg.norm(x[26:]) > 1.0
    # Joint torques of the solution equal the RNEA torques minus the contact terms (oracle).
    tau = bench_qp.joint_torques(qp, x)
    data = model.createData()
    tau_rnea = pin.rnea(model, data, q, v, x[:26]).copy()
    pin.computeJointJacobians(model, data, q)
    for k, name in enumerate(qp.contacts):
        jk = pin.getFrameJacobian(model, data, model.getFrameId(name), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        tau_rnea -= jk.T @ x[26 + 6 * k : 32 + 6 * k]
    np.testing.assert_allclose(tau, tau_rnea[6:], atol=1e-8)


def cxx_available() -> str | None:
    """Why the C++ peers cannot be built here, or None."""
    if shutil.which(os.environ.get("CXX", "g++")) is None:
        return "no g++"
    import sysconfig

    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "include"
    for rel in ("pinocchio/config.hpp", "eigen3/Eigen/Core", "urdfdom_headers/urdf_model/model.h",
                "proxsuite/proxqp/dense/dense.hpp"):
        if not (prefix / rel).exists():
            return f"missing header {rel} (pip install -r harness/requirements.txt)"
    return None


@pytest.fixture(scope="module")
def peers_bin():
    why = cxx_available()  # asked for (conftest.py): a missing toolchain fails, not skips
    if why:
        pytest.fail(why)
    r = subprocess.run([str(ROOT / "benches" / "peers" / "build.sh")], cwd=ROOT,
                       env=dict(os.environ, PYTHON=sys.executable), capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return ROOT / "out" / "bench" / "peers-bin"


def test_cpp_kernels_match_pinocchio_python(peers_bin, states_doc, model, tmp_path):
    path, doc = states_doc
    out, dump = tmp_path / "k.json", tmp_path / "dump.json"
    r = subprocess.run([str(peers_bin / "pin_kernels"), "--states", str(path), "--model", str(URDF),
                        "--out", str(out), "--dump", str(dump), "--reps", "50", "--warmup", "5"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    names = {k["name"] for k in res["kernels"]}
    assert {"fk_qv", "frame_jacobians_4", "crba", "rnea", "nle", "ccrba", "dccrba", "com_qv", "tick"} <= names
    assert all(k["samples"] == 50 and k["median_ns"] > 0 for k in res["kernels"] if k["name"] != "timer_overhead")
    d = json.loads(dump.read_text())
    s = doc["states"][0]
    q, v, a = (np.array(s[k]) for k in ("pin_q", "pin_v", "pin_a"))
    data = model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    for name in ("r_sole", "l_sole", "r_hand_ee", "l_hand_ee"):
        fid = model.getFrameId(name)
        np.testing.assert_allclose(d["jac_" + name], pin.getFrameJacobian(model, data, fid, lwa), atol=1e-10)
        np.testing.assert_allclose(d["jdv_" + name], pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector, atol=1e-9)
    m = pin.crba(model, data, q)
    np.testing.assert_allclose(d["M"], np.triu(m) + np.triu(m, 1).T, atol=1e-12)
    np.testing.assert_allclose(d["nle"], pin.nonLinearEffects(model, data, q, v), atol=1e-10)
    np.testing.assert_allclose(d["rnea"], pin.rnea(model, data, q, v, a), atol=1e-9)
    pin.dccrba(model, data, q, v)
    np.testing.assert_allclose(d["Ag"], data.Ag, atol=1e-12)
    np.testing.assert_allclose(d["dAg"], data.dAg, atol=1e-10)
    # Independent oracle for Ȧ_G: central difference of A_G along v.
    eps = 1e-6
    a_plus = pin.computeCentroidalMap(model, model.createData(), pin.integrate(model, q, eps * v))
    a_minus = pin.computeCentroidalMap(model, model.createData(), pin.integrate(model, q, -eps * v))
    np.testing.assert_allclose(d["dAg"], (a_plus - a_minus) / (2 * eps), atol=1e-6)
    pin.centerOfMass(model, data, q, v)
    np.testing.assert_allclose(d["com"], data.com[0], atol=1e-12)
    np.testing.assert_allclose(d["vcom"], data.vcom[0], atol=1e-12)


def test_cpp_qp_matches_python_reference(peers_bin, states_doc, model, tmp_path):
    path, doc = states_doc
    out, dump = tmp_path / "qp.json", tmp_path / "qp_dump.json"
    r = subprocess.run([str(peers_bin / "qp_wbc"), "--states", str(path), "--model", str(URDF),
                        "--out", str(out), "--dump", str(dump), "--reps", str(COUNT), "--warmup", "0"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    d = json.loads(dump.read_text())
    s = doc["states"][0]
    q, v = np.array(s["pin_q"]), np.array(s["pin_v"])
    for single, mode in ((False, "double_support"), (True, "single_support")):
        assert res["modes"][mode]["unsolved"] == 0
        mr = res["modes"][mode]["max_residuals"]
        assert mr["dynamics_base_rows"] < 1e-6 and mr["contact_acceleration"] < 1e-6
        assert mr["inequality_violation"] < 1e-7
        assert d[mode]["state"] == 0 and d[mode]["status_solved"]
        x_cpp = np.array(d[mode]["x"])
        qp = bench_qp.build_qp(model, model.createData(), q, v, doc["pin_joint_names"], single)
        check_qp_solution(model, q, v, x_cpp, qp.contacts)
        x_py, _ = bench_qp.solve_qp(qp)
        # Strictly convex QP: one solution; the two builds of it agree.
        np.testing.assert_allclose(x_cpp, x_py, atol=1e-5 * max(1.0, np.max(np.abs(x_py))))
        np.testing.assert_allclose(d[mode]["tau"], bench_qp.joint_torques(qp, x_cpp), atol=1e-8)


def test_qp_solves_every_state_of_the_default_file(model):
    """The benchmark's own states (default seed): every QP solves in both modes (a false
    infeasibility verdict would make the timing meaningless)."""
    import proxsuite

    doc = bench_states.generate_states(URDF)
    data = model.createData()
    for single in (False, True):
        solver = None
        for s in doc["states"]:
            q, v = np.array(s["pin_q"]), np.array(s["pin_v"])
            qp = bench_qp.build_qp(model, data, q, v, doc["pin_joint_names"], single)
            x, solver = bench_qp.solve_qp(qp, solver)
            assert solver.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
            r = bench_qp.residuals(qp, x)
            assert max(r.values()) < 1e-6, r


def test_pin_robots_times_each_robot_of_the_spec(peers_bin, tmp_path):
    """pin_robots (the per-robot Pinocchio row of harness/bench): one row per spec line with the
    model's nv; an added sole frame on a body; a malformed line is an error naming the line."""
    spec, out = tmp_path / "spec.txt", tmp_path / "r.json"
    # HOAP-2's soles are URDF frames ("-"); the second line adds them again as extra frames.
    spec.write_text(f"hoap2 {URDF} r_sole - 0 0 0 l_sole - 0 0 0\n"
                    f"hoap2x {URDF} rs r_foot 0 0 -0.02 ls l_foot 0 0 -0.02\n")
    r = subprocess.run([str(peers_bin / "pin_robots"), "--spec", str(spec), "--out", str(out), "--reps", "20",
                        "--warmup", "2"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert [(row["robot"], row["nv"]) for row in doc["rows"]] == [("hoap2", 26), ("hoap2x", 26)]
    assert all(row["rbd_sequence"]["samples"] == 20 for row in doc["rows"])
    spec.write_text(f"hoap2 {URDF} r_sole - 0 0\n")
    r = subprocess.run([str(peers_bin / "pin_robots"), "--spec", str(spec), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "spec.txt:1: expected 12 fields" in r.stderr, r.stderr
    spec.write_text(f"hoap2 {URDF} r_sole no_such_link 0 0 0 l_sole - 0 0 0\n")
    r = subprocess.run([str(peers_bin / "pin_robots"), "--spec", str(spec), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "parent body not in model: no_such_link" in r.stderr, r.stderr
