"""Lockstep walks on the MuJoCo plant (`harness/walk --engine mujoco`, docs/mujoco.md), with the
defaults a user gets: the robust preset, the kinematic-inertial estimator, the realistic sensors
of harness/plant.toml. HOAP-2 flat and stairs, and G1 (mjlab's MJCF, docs/robots.md "G1 on
MuJoCo") walking its flat gait, harness/gaits/g1_flat.toml, which first stands 10 s: the CI runs
of issue 23 item 8."""
import os

import numpy as np
import pytest

from dcmwalk_harness import walk as W
from dcmwalk_harness.scenarios import load_plan
from dcmwalk_harness.telemetry import dcm_error_m
from summary_checks import assert_within_the_plans_limits

G1 = os.path.join(W.ROOT, "models", "g1.toml")
G1_GAIT = os.path.join(W.ROOT, "harness", "gaits", "g1_flat.toml")
G1_STAND_S = 10.0  # harness/gaits/g1_flat.toml `rest_s`


@pytest.fixture(scope="session")
def mujoco_walks(release_daemon, tmp_path_factory):
    """Each walk once (lazily), shared by the tests: "flat", "stairs" (HOAP-2), "g1_flat"."""
    cache = {}

    def get(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(f"mujoco-{name}")
            robot = G1 if name.startswith("g1") else None
            scenario = G1_GAIT if name == "g1_flat" else name
            # A plant step stalled > 100 ms on a loaded 2-core box is not the controller's fault.
            s = W.walk(scenario, str(out), plots=False, progress=False, build=False, robot=robot, engine="mujoco",
                       extra_config={"loop": {"sample_timeout_ms": 2000}})
            cache[name] = (s, W.load_telemetry(os.path.join(out, s["telemetry_file"])))
        return cache[name]

    return get


@pytest.mark.parametrize("scenario", ["flat", "stairs"])
def test_hoap2_walks_on_mujoco(mujoco_walks, scenario):
    """HOAP-2 on MuJoCo, the defaults: the plan to the end, every touch-down within 5 mm of its
    footstep, no fault, no allocation, the DCM on its final target, and within every joint
    limit its plan fits (the stairs' ankle pitches at MuJoCo's soft stops: docs/limits.md "CI
    walks")."""
    s, _ = mujoco_walks(scenario)
    assert s["engine"] == "mujoco" and s["setting"].endswith("kinematic_inertial, realistic sensors"), s
    assert not s["fell"] and s["first_fault"] is None, s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"] == load_plan(scenario).n_footsteps, s
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"] and td["error_50ms_m"] < 0.005, td
    assert s["final_dcm_error_m"] < 0.005 and s["max_base_tilt_deg"] < 3.0, s
    assert s["allocations_in_ticks"] == 0 and s["torque_saturated_ticks"] == 0, s
    assert_within_the_plans_limits(s, load_plan(scenario).fit, engine="mujoco")


def test_g1_walks_its_flat_gait_on_mujoco(mujoco_walks):
    """G1 from mjlab's MJCF (the controller keeps example-robot-data's URDF and adds the motors'
    rotor inertia, models/g1.toml `[armature]`) stands 10 s, then walks its flat gait to the end
    on the estimator and the realistic sensors: no fall, no fault, every touch-down within 5 mm
    of its footstep, the DCM within 5 mm of its reference while standing and on its final
    target, the base upright, every joint within its limits (its plan fits them). Without the armature in the controller it falls at its first
    double support (docs/mujoco.md "G1's flat gait")."""
    s, d = mujoco_walks("g1_flat")
    assert s["robot"] == "g1" and s["engine"] == "mujoco", s
    assert s["setting"].endswith("kinematic_inertial, realistic sensors"), s
    assert not s["fell"] and s["first_fault"] is None, s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"], s
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"] and td["error_50ms_m"] < 0.005, td
    stand = d["t"] < G1_STAND_S
    assert np.count_nonzero(stand) > 9000 and np.all(d["status"] == 0)
    assert np.max(dcm_error_m(W.vec(d, "dcm"), W.vec(d, "dcm_des"))[stand]) < 0.005
    assert s["final_dcm_error_m"] < 0.005 and s["max_base_tilt_deg"] < 1.0, s
    assert s["allocations_in_ticks"] == 0, s
    assert_within_the_plans_limits(s, load_plan(G1_GAIT, robot=G1).fit, engine="mujoco")
