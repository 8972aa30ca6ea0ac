"""Per-joint ratios to the robot spec's joint limits over a walk (issue 24 item 4; docs/limits.md
"Report"): the largest position ratio `|q - mid| / half range` (1 at a limit), speed ratio
`|qd| / v_max` and torque ratio `|tau| / effort` of each joint. The limits are the spec's as
Rust resolves them (`dcmwalk robot --json`, `derived.limits`: the URDF's, tightened by the
description's `[limits]`), the joint motion the plant's (its truth, not the estimate), the torque
the daemon's command."""
import numpy as np

from . import robot as R

KINDS = ("position", "velocity", "torque")


def spec_limits(robot=None):
    """(names, lower, upper, velocity, effort) of the spec's joints in joint order (arrays)."""
    rows = R.facts(robot or R.DEFAULT).raw["derived"]["limits"]
    col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
    return ([r["joint"] for r in rows], col("lower_rad"), col("upper_rad"), col("velocity_rad_s"),
            col("effort_nm"))


def joint_ratios(limits, q, qd, tau):
    """{joint: {"position", "velocity", "torque"}}: each the largest over the rows of `q`, `qd`,
    `tau` (ticks x joints, joint order); a joint without a finite position range gets 0."""
    names, lower, upper, vel, eff = limits
    finite = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
    half = np.where(finite, 0.5 * (np.where(finite, upper, 1.0) - np.where(finite, lower, 0.0)), 1.0)
    mid = np.where(finite, 0.5 * (np.where(finite, upper, 0.0) + np.where(finite, lower, 0.0)), 0.0)
    pos = np.where(finite, np.abs(q - mid) / half, 0.0)
    per = {"position": pos.max(axis=0), "velocity": (np.abs(qd) / vel).max(axis=0),
           "torque": (np.abs(tau) / eff).max(axis=0)}
    return {n: {k: float(per[k][j]) for k in KINDS} for j, n in enumerate(names)}


def worst(ratios, n=3):
    """The `n` largest (joint, limit, ratio) over every joint and limit, largest first."""
    rows = [{"joint": j, "limit": k, "ratio": r[k]} for j, r in ratios.items() for k in KINDS]
    return sorted(rows, key=lambda x: -x["ratio"])[:n]

