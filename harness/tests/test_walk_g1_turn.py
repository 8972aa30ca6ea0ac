"""G1's 90° turn in place (harness/gaits/g1_turn.toml) on both engines, with the defaults a user
gets (the robust preset with G1's description gains, the kinematic-inertial estimator, the
realistic sensors of harness/plant.toml): pybullet on the controller's own URDF, MuJoCo on
mjlab's MJCF (docs/mujoco.md). It fell at footstep 3 on both while the VRP's constant CoM offset
stayed in world x across the turned soles (docs/walking.md "Turning")."""
import math
import os

import pytest

from dcmwalk_harness import walk as W
from summary_checks import assert_within_joint_limits

G1 = os.path.join(W.ROOT, "models", "g1.toml")
GAIT = os.path.join(W.ROOT, "harness", "gaits", "g1_turn.toml")
ALL_LIMITS = ("position", "velocity", "torque")


@pytest.mark.usefixtures("example_robot_data_share")
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_g1_turns_90_degrees_in_place(release_daemon, tmp_path, engine):
    """The plan to the end (5 footsteps), each touch-down on its side within 5 mm of its
    footstep, the last ones at 90°; no fault, no saturation, no allocation; the DCM on its
    final target; every joint within its position, speed and torque limits."""
    s = W.walk(GAIT, str(tmp_path), plots=False, progress=False, build=False, robot=G1, engine=engine,
               extra_config={"loop": {"sample_timeout_ms": 2000}})
    assert s["robot"] == "g1" and s["engine"] == engine, s
    assert s["setting"].endswith("kinematic_inertial, realistic sensors"), s
    assert not s["fell"] and s["first_fault"] is None, s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"] == 5, s
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"] and td["error_50ms_m"] < 0.005, td
    assert math.isclose(s["touchdowns"][-1]["planned_yaw"], math.pi / 2, abs_tol=1e-9), s["touchdowns"][-1]
    assert s["final_dcm_error_m"] < 0.005 and s["max_base_tilt_deg"] < 1.0, s
    assert s["min_cop_margin_m"] > 0.0, s
    assert s["allocations_in_ticks"] == 0 and s["torque_saturated_ticks"] == 0, s
    assert_within_joint_limits(s, ALL_LIMITS)
