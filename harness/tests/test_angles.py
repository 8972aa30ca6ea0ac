"""The Python angle helpers (dcmwalk_harness.angles) against analytic identities and against the
Rust functions (src/geom.rs) through tests/fixtures/angles.json: inputs and Rust's outputs, one
list per function (written and checked by a Rust test, tests/integration/robot_angles.rs), the layout that
test writes:

    {"about": "...",
     "tilt": [{"quat_xyzw": [x, y, z, w], "tilt": θ}, ...],
     "yaw": [{"quat_xyzw": [...], "x_axis_w": [...], "yaw": ψ}, ...],
     "wrap_angle": [{"angle": a, "wrapped": w}, ...],
     "z_bar": [{"com_z": z, "sole_z": [z_r, z_l], "z_bar": z̄}, ...]}
"""
import json
import math
import os

import numpy as np
import pytest

from dcmwalk_harness import angles as A

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
FIXTURE = os.path.join(ROOT, "tests", "fixtures", "angles.json")
REL = 1e-12  # the same formulas in both languages: equal to the last bits but for libm's


def quat(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return [*(math.sin(angle / 2) * axis), math.cos(angle / 2)]


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (1, 1, 0)])
@pytest.mark.parametrize("angle", [0.0, 0.3, 1.2, 2.5])
def test_tilt_of_a_rotation_about_a_horizontal_axis_is_its_angle(axis, angle):
    assert A.tilt_rad(quat(axis, angle)) == pytest.approx(angle, abs=1e-7)
    # a yaw on top changes no tilt
    yawed = A.quat_to_matrix(quat((0, 0, 1), 0.7)) @ A.quat_to_matrix(quat(axis, angle))
    assert math.acos(min(1.0, yawed[2, 2])) == pytest.approx(A.tilt_rad(quat(axis, angle)), abs=1e-7)


@pytest.mark.parametrize("psi", [-3.0, -1.0, 0.0, 0.4, 3.1])
def test_yaw_of_a_rotation_about_z_is_its_angle(psi):
    assert A.yaw_rad(quat((0, 0, 1), psi)) == pytest.approx(psi, abs=1e-12)
    assert A.tilt_rad(quat((0, 0, 1), psi)) == pytest.approx(0.0, abs=1e-7)


def test_wrap_angle_interval_and_period():
    for a in np.linspace(-20.0, 20.0, 401):
        w = A.wrap_angle(a)
        assert -math.pi <= w < math.pi
        assert math.remainder(w - a, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert A.wrap_angle(math.pi) == -math.pi and A.wrap_angle(-math.pi) == -math.pi  # [-pi, pi)
    assert A.wrap_angle(0.0) == 0.0  # exact
    assert A.wrap_angle(1.0) == pytest.approx(1.0, abs=1e-15) and A.wrap_angle(-1.0) == pytest.approx(-1.0, abs=1e-15)
    assert A.wrap_angle(3 * math.pi) == pytest.approx(-math.pi) and A.wrap_angle(-5 * math.pi) == pytest.approx(-math.pi)


def test_tilt_and_yaw_do_not_need_a_unit_quaternion():
    q = np.array(quat((1, 2, 0), 0.4))
    assert A.tilt_rad(3.0 * q) == pytest.approx(A.tilt_rad(q), rel=1e-12) == pytest.approx(0.4)
    q = np.array(quat((0, 0, 1), -2.0))
    assert A.yaw_rad(0.5 * q) == pytest.approx(-2.0, rel=1e-12)


def test_z_bar_is_the_com_height_over_the_soles_mean():
    assert A.z_bar([0.0, 0.0, 0.5], [0.1, -0.05, 0.02], [0.1, 0.05, 0.0]) == pytest.approx(0.49)


def test_quat_angle_and_up_vectors():
    qa, qb = np.array([quat((1, 0, 0), 0.2)]), np.array([quat((0, 0, 1), 0.5)])
    assert A.quat_angle(qa, qa)[0] == pytest.approx(0.0, abs=1e-15)
    assert A.quat_angle(np.array([[0, 0, 0, 1.0]]), qb)[0] == pytest.approx(0.5)
    assert A.quat_angle(qb, -qb)[0] == pytest.approx(0.0, abs=1e-15)  # the same rotation
    assert A.angle_between(A.up_in_base(qa), A.up_in_base(np.array([[0, 0, 0, 1.0]])))[0] == pytest.approx(0.2)


def test_python_angles_equal_the_rust_ones():
    """Every case of the Rust fixture (h-spec's test in tests/ writes it from src/geom.rs)."""
    assert os.path.exists(FIXTURE), f"{FIXTURE} missing: the Rust test that writes it (src/geom.rs) has not run"
    with open(FIXTURE) as f:
        fx = json.load(f)
    fns = {"tilt": (lambda c: A.tilt_rad(c["quat_xyzw"]), "tilt"),
           "yaw": (lambda c: A.yaw_rad(c["quat_xyzw"]), "yaw"),
           "wrap_angle": (lambda c: A.wrap_angle(c["angle"]), "wrapped"),
           "z_bar": (lambda c: A.z_bar([0.0, 0.0, c["com_z"]], [0.0, 0.0, c["sole_z"][0]],
                                       [0.0, 0.0, c["sole_z"][1]]), "z_bar")}
    assert set(fns) <= set(fx), f"fixture lists {sorted(fx)}, want {sorted(fns)}"
    for name, (fn, out) in fns.items():
        assert fx[name], name
        for c in fx[name]:
            assert fn(c) == pytest.approx(c[out], rel=REL, abs=REL), (name, c)
