"""Gaits as data in pybullet lockstep (docs/walking.md "Gaits as data"): every walk file in
harness/gaits/ is resolved by `dcmwalk plan --json`, walked by the release daemon beside the
plant (`harness/walk --walk FILE`), and checked against that plan: no fall, the plan finished,
every planned footstep reached, every touch-down within 10 mm of its footstep, and within the
joint limits wherever the plan's own check (the timing fit's report) says it fits them.

K_X = 30 s⁻¹ (facts.md: the paper's 300 is fragile; 30 walks the paper's presets as well). The
walks run two at a time (each is a plant and a daemon process; a few simulated seconds each).
"""
import glob
import os
from concurrent.futures import ThreadPoolExecutor

import pytest
from summary_checks import assert_within_the_plans_limits

from dcmwalk_harness import walk as W
from dcmwalk_harness.robot import OTHER_ROBOTS
from dcmwalk_harness.scenarios import load_plan

GAITS_DIR = os.path.join(W.ROOT, "harness", "gaits")
# HOAP-2's gaits: every file but another robot's (`<robot>_*.toml`, e.g. g1_flat.toml: test_walk.py).
GAITS = sorted(n for n in (os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(GAITS_DIR, "*.toml")))
               if not n.startswith(tuple(f"{r}_" for r in OTHER_ROBOTS)))
TOUCHDOWN_MAX_M = 0.010


def gait_file(name):
    return os.path.join(GAITS_DIR, f"{name}.toml")


@pytest.fixture(scope="session")
def gait_walks(tmp_path_factory):
    W.build_daemon(quiet=True)
    for name in GAITS:  # resolve each once (and build the plan tool) before the parallel walks
        load_plan(gait_file(name))

    def one(name):
        out = tmp_path_factory.mktemp(f"gait-{name}")
        # The plan is under test here: the ground-truth base on ideal sensors (the estimator and
        # the realistic sensors are test_walk.py's and test_robustness.py's).
        return name, W.walk(gait_file(name), str(out), gains={"k_x": 30.0}, sensors="ideal",
                            extra_config={"estimator": "ground_truth"}, plots=False, progress=False,
                            build=False)

    with ThreadPoolExecutor(max_workers=2) as ex:
        return dict(ex.map(one, GAITS))


def test_the_gait_set_covers_the_issue():
    """backward, side step, turn 90° in place in >= 4 steps, long and short steps, slow and fast
    periods, narrow width: each present, and each as its file says (from the resolved plan)."""
    for need in ("backward", "side_step", "turn_in_place", "long_steps", "short_steps", "slow", "fast", "narrow"):
        assert need in GAITS, need
    import numpy as np

    turn = load_plan(gait_file("turn_in_place"))
    yaws = [f["yaw"] for f in turn.footsteps]
    assert len(turn.footsteps) >= 5 and np.isclose(yaws[-1], np.pi / 2) and np.isclose(yaws[-2], np.pi / 2)
    back = load_plan(gait_file("backward"))
    assert back.footsteps[-1]["r_sole_w"][0] < -0.2
    side = load_plan(gait_file("side_step"))
    assert side.footsteps[-1]["r_sole_w"][1] > 0.15
    assert load_plan(gait_file("slow")).footsteps[0]["t_step"] > load_plan(gait_file("fast")).footsteps[0]["t_step"] * 2


@pytest.mark.parametrize("name", GAITS)
def test_gait_walks_onto_every_footstep(gait_walks, name):
    s = gait_walks[name]
    assert not s["fell"], s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["first_fault"] is None, s
    assert s["plan_finished"], s
    assert s["steps_planned"] == s["steps_in_plan_json"] == s["steps_completed"], s
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"], td
        assert td["error_m"] < TOUCHDOWN_MAX_M, td
        assert td["error_50ms_m"] < TOUCHDOWN_MAX_M, td
        if "tread_margin_m" in td:
            assert td["tread_margin_m"] > 0.0 and abs(td["height_error_m"]) < 0.003, td
    assert s["allocations_in_ticks"] == 0


@pytest.mark.parametrize("name", GAITS)
def test_gait_stays_within_the_joint_limits_its_plan_fits(gait_walks, name):
    """Issue 24 item 6 (docs/limits.md "Report"): a gait whose fitted plan fits every joint
    limit (`dcmwalk plan --json`'s `fit`) walks within 1.0 of every joint's position, speed and
    torque limit (the plant's joint motion, the commanded torque); one whose plan goes beyond a
    limit (a warning at load) comes to it in the walk too, no further than the plant's stop for
    a position, and within every other limit (summary_checks.beyond_the_plans_limits)."""
    fit = load_plan(gait_file(name)).fit
    assert fit is not None, "the daemon's defaults fit the timing: the plan must say how"
    s = gait_walks[name]
    assert_within_the_plans_limits(s, fit)


STAIRS_GAIT = "stairs_20mm"


def test_stairs_gait_plans_its_edge_clearance_and_com_drop():
    """The stairs gait (the highest riser the sweep walks, docs/walking.md "Stairs of any riser"):
    12 treads of 20 mm risers, every swing's planned edge margin at least its `edge_clearance`,
    the steps up with the forward lift, the CoM lowered on the treads; walked by the test above."""
    import tomllib

    with open(gait_file(STAIRS_GAIT), "rb") as f:
        walk = tomllib.load(f)["walk"]
    plan = load_plan(gait_file(STAIRS_GAIT))
    zs = sorted({round(f["r_sole_w"][2], 6) for f in plan.footsteps})
    assert len(zs) == 7 and abs(zs[1] - zs[0] - 0.020) < 1e-9, zs
    margins = [f["edge_margin"] for f in plan.footsteps if f.get("edge_margin") is not None]
    assert len(margins) >= 12 and min(margins) >= walk["edge_clearance"] - 1e-9, margins
    assert sum(f["swing"] == "forward_lift" for f in plan.footsteps) == 7  # footsteps 2-8
    assert min(f["com_dz"] for f in plan.footsteps) < -0.005
