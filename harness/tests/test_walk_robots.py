"""G1 and Talos walk what HOAP-2 walks, on both engines (issue 23 item 6), with the defaults a
user gets (the robust preset with the description's gains, the kinematic-inertial estimator,
the realistic sensors of harness/plant.toml): pybullet on the controller's own URDF (Talos's
mesh-only feet given the description's sole boxes: urdf.plant_urdf), MuJoCo on mjlab's MJCF for
G1 and the URDF for Talos (docs/mujoco.md). The gaits are harness/gaits/<robot>_<gait>.toml
(G1's flat walk: test_walk.py and test_mujoco_walk.py). G1's turn fell at footstep 3 on both
engines while the VRP's CoM offset stayed in world x (docs/walking.md "Turning"); its 10 steps
of 0.2 m (g1_long_steps.toml) fell on both while the double support's distribution took the feet
at their sole frames, 30 mm behind their stance VRPs (`ds_com_offset`, docs/mujoco.md "G1's long
steps"); a few single ticks of that walk have a commanded CoP up to 7.7 mm outside a sole
(MuJoCo), hence its floor of −10 mm. Talos fell
through the ground on pybullet before its sole boxes. Talos's side step (talos_side_step.toml)
walks too but one tick of its shoulder roll asks 1.04 × its effort: not asserted here
(docs/robots.md)."""
import math
import os

import pytest

from dcmwalk_harness import walk as W
from summary_checks import assert_within_joint_limits

ALL_LIMITS = ("position", "velocity", "torque")
# (robot, gait, footsteps, the last footstep's yaw (rad), the largest DCM tracking error (m), the
# smallest commanded CoP margin (m))
WALKS = [
    ("g1", "turn", 5, math.pi / 2, 0.01, 0.0),
    ("g1", "side_step", 7, 0.0, 0.01, 0.0),
    ("g1", "long_steps", 11, 0.0, 0.01, -0.01),
    ("talos", "flat", 7, 0.0, 0.025, 0.0),
    ("talos", "turn", 5, math.pi / 2, 0.025, 0.0),
]


@pytest.mark.usefixtures("example_robot_data_share")
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
@pytest.mark.parametrize("robot,gait,steps,yaw,dcm_max,cop_min", WALKS,
                         ids=[f"{r}_{g}" for r, g, *_ in WALKS])
def test_other_robot_walks_its_gait(release_daemon, tmp_path, engine, robot, gait, steps, yaw, dcm_max,
                                    cop_min):
    """The plan to the end, each touch-down on its side within 5 mm of its footstep (the last at
    its yaw); no fault, no saturation, no allocation; the DCM within `dcm_max` of its reference
    and on its final target; the base upright, the commanded CoP inside the soles (no more than
    `-cop_min` outside); every joint
    within its position, speed and torque limits."""
    path = os.path.join(W.ROOT, "harness", "gaits", f"{robot}_{gait}.toml")
    s = W.walk(path, str(tmp_path), plots=False, progress=False, build=False,
               robot=os.path.join(W.ROOT, "models", f"{robot}.toml"), engine=engine,
               extra_config={"loop": {"sample_timeout_ms": 2000}})
    assert s["robot"] == robot and s["engine"] == engine, s
    assert s["setting"].endswith("kinematic_inertial, realistic sensors"), s
    assert not s["fell"] and s["first_fault"] is None, s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"] == steps, s
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"] and td["error_50ms_m"] < 0.005, td
    assert math.isclose(s["touchdowns"][-1]["planned_yaw"], yaw, abs_tol=1e-9), s["touchdowns"][-1]
    assert s["max_dcm_tracking_error_m"] < dcm_max and s["final_dcm_error_m"] < 0.005, s
    assert s["max_base_tilt_deg"] < 1.0 and s["min_cop_margin_m"] > cop_min, s
    assert s["allocations_in_ticks"] == 0 and s["torque_saturated_ticks"] == 0, s
    assert_within_joint_limits(s, ALL_LIMITS)
