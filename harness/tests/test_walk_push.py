"""The step adjustment in closed loop (issue 25; docs/step-adjustment.md "On the plant"): the
release daemon beside the pybullet plant with its defaults (`robust`, the kinematic-inertial
estimator on the realistic sensors, seed 0), pushed backwards by 2 N·s (20 N for 0.1 s at the
base origin) late in the third single support of `flat`, as `harness/robustness --disturbance`
places it, on the walk's timing as given (`fit_timing` off: see ON below). Without the adjustment (`control.gains.step_adjust = false`) the walk falls; with it
(on, the footstep moved at most 0.3 m/s) the footstep in the air moves back, the walk finishes
its eight steps, and the telemetry reports the moved footstep. Two walks, ~10–20 s wall each.
"""
import os

import numpy as np
import pytest

from dcmwalk_harness import disturbance as D
from dcmwalk_harness import walk as W

IMPULSE_NS = 2.0
DURATION_S = 0.1
# AdjustReason codes (src/plan/adjust.rs; docs/telemetry.md).
MOVED, RETIMED, REACH = 2, 3, 4
# On the walk's timing as given (`fit_timing` off): the plan fitted to the joint speeds
# (docs/limits.md) has longer single supports, and the 2 N·s push no longer fells it without the
# adjustment, so this test of the adjustment keeps the paper's timing.
ON = {"step_adjust": True, "step_adjust_target_speed": 0.3, "fit_timing": False}
OFF = {"step_adjust": False, "fit_timing": False}


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    """The pushed walk with and without the adjustment, each walked once: (summary, telemetry)."""
    W.build_daemon(quiet=True)
    # `late_ss` of D.push_window, on the plan as given.
    _, end, _ = D.load_plan("flat", fit_timing=False).single_support_windows()[2]
    scenario, t0 = "flat", end - 0.05 - DURATION_S
    ux, uy = D.DIRECTIONS["backward"]
    f = IMPULSE_NS / DURATION_S
    push = f"{ux * f:g},{uy * f:g},0@0,0,0:{t0:.3f}:{DURATION_S:g}"
    runs = {}
    for name, gains in (("on", ON), ("off", OFF)):
        out = str(tmp_path_factory.mktemp(f"push_{name}"))
        s = W.walk(scenario, out, push=[push], gains=gains, plots=False, progress=False, build=False,
                   plant_args=["--seed", "0"])
        runs[name] = (s, W.load_telemetry(os.path.join(out, s["telemetry_file"])), t0)
    return runs


def test_without_the_adjustment_the_push_fells_the_walk(pushed):
    s, d, _ = pushed["off"]
    assert s["fell"] or s["first_fault"] is not None, s
    assert not s["plan_finished"], s
    assert np.all(np.asarray(d["adjust_reason"], float) == 0)


def test_with_the_adjustment_the_walk_finishes(pushed):
    s, _, _ = pushed["on"]
    assert not s["fell"], s
    assert s["first_fault"] is None, s
    assert s["plan_finished"] and s["steps_completed"] == s["steps_planned"] == 8, s
    assert s["allocations_in_ticks"] == 0
    assert s["final_dcm_error_m"] < 0.020


def test_the_moved_footstep_is_in_the_telemetry(pushed):
    _, d, t0 = pushed["on"]
    t = np.asarray(d["t"], float)
    reason = np.asarray(d["adjust_reason"], float)
    moved = np.isin(reason, (MOVED, RETIMED, REACH))
    assert moved.any() and t[moved].min() >= t0, "no move before the push"
    # Moved backwards (the push's way) from the footstep the swing had at the push.
    at_push = np.flatnonzero(t >= t0)[0]
    x = np.asarray(d["adjust_x"], float)
    assert np.nanmin(x[moved]) < x[at_push] - 0.005, (x[at_push], np.nanmin(x[moved]))
