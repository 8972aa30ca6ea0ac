"""harness/dcmwalk_harness/limit_report.py: the per-joint ratios against values worked by hand,
and the spec's limits as `dcmwalk robot --json` gives them against the URDF's own (HOAP-2's
description tightens none)."""
import numpy as np
import pytest

from summary_checks import (STOP_GIVE, assert_within_joint_limits, assert_within_the_plans_limits,
                            beyond_joint_limits, beyond_the_plans_limits)

from dcmwalk_harness import limit_report as L
from dcmwalk_harness import robot as R
from dcmwalk_harness import urdf as U


def test_ratios_and_worst_by_hand():
    lim = (["a", "b"], np.array([-1.0, -np.inf]), np.array([3.0, np.inf]), np.array([5.0, 2.0]),
           np.array([10.0, 4.0]))
    q = np.array([[1.0, 7.0], [2.5, -9.0], [-0.5, 0.0]])  # a: mid 1, half 2
    qd = np.array([[1.0, -3.0], [-4.0, 0.0], [0.0, 1.0]])
    tau = np.array([[2.0, 1.0], [-12.0, 0.0], [0.0, -2.0]])
    r = L.joint_ratios(lim, q, qd, tau)
    assert r["a"] == {"position": 0.75, "velocity": 0.8, "torque": 1.2}
    assert r["b"] == {"position": 0.0, "velocity": 1.5, "torque": 0.5}
    assert L.worst(r) == [{"joint": "b", "limit": "velocity", "ratio": 1.5},
                          {"joint": "a", "limit": "torque", "ratio": 1.2},
                          {"joint": "a", "limit": "velocity", "ratio": 0.8}]


def test_spec_limits_are_hoap2s_urdf_limits():
    names, lower, upper, vel, eff = L.spec_limits()
    u_names, u_eff, u_vel = U.joint_limits(R.urdf_path(R.DEFAULT))
    assert names == u_names
    assert np.array_equal(vel, u_vel) and np.array_equal(eff, u_eff)
    assert np.all(lower < upper)


def test_the_summary_check_names_what_is_beyond():
    """harness/tests/summary_checks.py, the walking tests' check: passes inside, fails naming the
    joint and limit beyond, ignores the limits not asked for, refuses a summary without ratios."""
    inside = {"joint_limit_ratios": {"a": {"position": 0.5, "velocity": 1.0, "torque": 0.2}}}
    assert_within_joint_limits(inside)
    s = {"joint_limit_ratios": {"a": {"position": 1.2, "velocity": 0.9, "torque": 1.01},
                                "b": {"position": 0.1, "velocity": 1.5, "torque": 0.0}}}
    assert beyond_joint_limits(s) == [("a", "torque", 1.01), ("b", "velocity", 1.5)]
    assert beyond_joint_limits(s, ("position",)) == [("a", "position", 1.2)]
    with pytest.raises(AssertionError, match="b.*velocity"):
        assert_within_joint_limits(s)
    with pytest.raises(ValueError):
        beyond_joint_limits({})


def _fit(beyond=None, speed=0.8, position=0.9):
    peak = lambda r: {"joint": "a", "ratio": r, "footstep": 1}  # noqa: E731
    return {"beyond": beyond, "speed": peak(speed), "position": peak(position), "given_speed_ratio": 1.0,
            "stretched": [], "passes": 1}


def test_the_plan_check_allows_only_what_the_plan_needs():
    """summary_checks.beyond_the_plans_limits: a plan within every limit allows nothing over 1;
    one beyond a speed allows speeds over 1 and positions to the plant's stop, never a torque;
    the plan's limit must be reached by the walk; a preset's position peak over 1 counts."""
    s = {"joint_limit_ratios": {"a": {"position": 1.001, "velocity": 0.9, "torque": 0.3},
                                "b": {"position": 0.5, "velocity": 1.2, "torque": 0.2}}}
    assert beyond_the_plans_limits(s, _fit()) == [("a", "position", 1.001), ("b", "velocity", 1.2)]
    knee = _fit(beyond={"footstep": 2, "joint": "b", "limit": "velocity"}, speed=1.3)
    assert beyond_the_plans_limits(s, knee) == []
    s["joint_limit_ratios"]["a"]["position"] = STOP_GIVE["pybullet"] + 0.001
    assert beyond_the_plans_limits(s, knee) == [("a", "position", STOP_GIVE["pybullet"] + 0.001)]
    assert beyond_the_plans_limits(s, knee, engine="mujoco") == []
    s["joint_limit_ratios"]["b"]["torque"] = 1.1
    assert ("b", "torque", 1.1) in beyond_the_plans_limits(s, knee)
    calm = {"joint_limit_ratios": {"a": {"position": 0.5, "velocity": 0.5, "torque": 0.1},
                                   "b": {"position": 0.5, "velocity": 0.5, "torque": 0.1}}}
    assert beyond_the_plans_limits(calm, knee) == [("b", "velocity", 0.5, "the plan's limit not reached")]
    assert beyond_the_plans_limits(calm, _fit(position=1.06)) == [("a", "position", 0.5, "the plan's limit not reached")]
    with pytest.raises(AssertionError, match="velocity"):
        assert_within_the_plans_limits(calm, knee)
    with pytest.raises(ValueError):
        beyond_the_plans_limits({}, _fit())
