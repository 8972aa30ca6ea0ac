"""PAL Talos (example-robot-data's talos_reduced.urdf, 32 joints, 90 kg) walks its flat gait
(harness/gaits/talos_flat.toml: the paper's flat walk scaled to its size) on both engines with
the defaults a user gets (the robust preset, the kinematic-inertial estimator, the realistic
sensors of harness/plant.toml), on HOAP-2's gains: no tuning of its own. The pybullet plant
gives its mesh-only feet the description's sole boxes (urdf.plant_urdf; before, Talos fell
through the ground in the settle); MuJoCo's plant does the same (docs/mujoco.md)."""
import os

import pytest

from dcmwalk_harness import walk as W
from summary_checks import assert_within_joint_limits

TALOS = os.path.join(W.ROOT, "models", "talos.toml")


@pytest.mark.usefixtures("example_robot_data_share")
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_talos_walks_its_flat_gait(release_daemon, tmp_path, engine):
    """The plan to the end (7 footsteps), each touch-down on its side within 5 mm of its
    footstep; no fault, no saturation, no allocation; the DCM within 25 mm of its reference and
    on its final target; the base upright; every joint within its speed and torque limits."""
    s = W.walk("flat", str(tmp_path), plots=False, progress=False, build=False, robot=TALOS, engine=engine,
               extra_config={"loop": {"sample_timeout_ms": 2000}})
    assert s["robot"] == "talos" and s["engine"] == engine, s
    assert s["setting"].endswith("kinematic_inertial, realistic sensors"), s
    assert not s["fell"] and s["first_fault"] is None, s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"] == 7, s
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"] and td["error_50ms_m"] < 0.005, td
    assert s["max_dcm_tracking_error_m"] < 0.025 and s["final_dcm_error_m"] < 0.005, s
    assert s["max_base_tilt_deg"] < 1.0 and s["min_cop_margin_m"] > 0.0, s
    assert s["allocations_in_ticks"] == 0 and s["torque_saturated_ticks"] == 0, s
    assert_within_joint_limits(s)
