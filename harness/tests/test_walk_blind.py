"""Blind terrain in closed loop (issue 25 item 2; docs/step-adjustment.md "Blind terrain"): the
release daemon beside the pybullet plant with its defaults (`robust`, the kinematic-inertial
estimator on the realistic sensors, seed 0) and the late foot on (`control.gains.descent =
true`: off by default, docs/step-adjustment.md says why) walks `flat` over a step down the plan
does not know (`--unplanned-terrain step:0.259:-0.015`:
15 mm down between the soles of footsteps 2 and 3, as `harness/robustness --disturbance` places
it). Footstep 3 finds no ground at its planned touch-down: the plan waits while the foot
descends, the foot lands 15 mm down and the later footsteps follow that height; the walk
finishes its eight steps. With the late foot off (the defaults) the same walk falls in its
fourth step (docs/robustness.md "Blind terrain", measured 2026-12-25; 10 mm walks either way
now). One walk, ~10 s wall.
"""
import os

import numpy as np
import pytest

from dcmwalk_harness import disturbance as D
from dcmwalk_harness import walk as W

DROP_M = 0.015
HELD_TICKS_MIN = 20  # the plan held at least 20 ms at once (a flat touch-down waits 2-3 ms)


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    W.build_daemon(quiet=True)
    out = str(tmp_path_factory.mktemp("blind_step_down"))
    terrain = f"step:{D.STEP_EDGE_X}:{-DROP_M}"
    s = W.walk("flat", out, gains={"descent": True}, plots=False, progress=False, build=False,
               plant_args=["--seed", "0", "--unplanned-terrain", terrain])
    return s, W.load_telemetry(os.path.join(out, s["telemetry_file"]))


def test_the_walk_finishes_over_the_unplanned_step_down(walked):
    s, _ = walked
    assert not s["fell"], s
    assert s["first_fault"] is None, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"] == 8, s
    assert s["allocations_in_ticks"] == 0
    assert s["final_dcm_error_m"] < 0.020


def test_the_plan_waited_for_the_late_foot_and_followed_the_ground(walked):
    _, d = walked
    xi_des = np.asarray(d["dcm_des_x"], float)
    support = np.asarray(d["support"], float)
    ok = np.asarray(d["status"], float) == 0  # after a fault the record holds its last report
    # Longest run of ticks in single support with the desired DCM unchanged: the plan's hold.
    same = (np.diff(xi_des) == 0.0) & (support[1:] != 0) & ok[1:]
    runs, n = [], 0
    for x in same:
        n = n + 1 if x else 0
        runs.append(n)
    assert max(runs) >= HELD_TICKS_MIN, max(runs)
    # The desired DCM's height ends the drop lower: the later footsteps followed the ground.
    z = np.asarray(d["dcm_des_z"], float)
    assert z[-1] == pytest.approx(z[0] - DROP_M, abs=0.003), (z[0], z[-1])


def test_the_telemetry_names_the_late_foot_and_the_wait(walked):
    """The telemetry's blind-terrain columns (docs/telemetry.md): a late swing (code 3) that then
    lands (4), the plan's accumulated wait at least the longest hold, and the foothold's height
    off its tread about the drop."""
    _, d = walked
    code = np.asarray(d["touchdown"], float)
    assert (code == 3).any() and (code == 4).any(), sorted(set(code.tolist()))
    assert float(np.asarray(d["plan_lag_s"], float)[-1]) >= HELD_TICKS_MIN * 1e-3
    dz = np.asarray(d["foothold_dz"], float)
    assert float(dz.min()) == pytest.approx(-DROP_M, abs=0.003), float(dz.min())
