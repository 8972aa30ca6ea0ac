"""The two walking scenarios as the harness sees them: the planned footsteps, plan durations,
the sole rectangle and the tread checks of the stairs.

The footstep rule duplicates src/plan/footsteps.rs (`flat`, `stairs`, `straight`) on purpose:
the harness checks the walk against the plan without asking the daemon for it. The rule is
short: footstep k = 1…n at x = x_mid0 + k·L, on its foot's initial y, z = z0 + tread(k), feet
alternating from the left; footstep n + 1 brings the other foot beside footstep n. Initial
feet = the sole frames at the hand-over (the first telemetry row). harness/tests/test_walk.py
checks this copy against the sole positions the lockstep walk reaches (≤ 10 mm at every
touch-down); a change of the Rust rule that this copy misses fails that test.
"""
from dataclasses import dataclass

import numpy as np

from .terrain import STAIRS_HEIGHTS_MM, stairs_layout

# Sole rectangle relative to the sole frame (m): src/plan/footsteps.rs SOLE_*.
SOLE_X_MIN, SOLE_X_MAX, SOLE_HALF_WIDTH = -0.040, 0.058, 0.0315


@dataclass(frozen=True)
class Scenario:
    name: str
    step_length: float  # m
    n_steps: int  # footsteps before the closing one
    t_step: float  # s
    t_ds: float  # s
    t_rest0: float = 0.4  # s standing before the first blend (src/plan/mod.rs PlanParams)
    t_blend_first: float = 0.65  # s

    @property
    def n_footsteps(self):
        return self.n_steps + 1

    @property
    def plan_duration(self):
        """Plan length (s): rest, first blend, one period per footstep (src/plan PlanParams)."""
        return self.t_rest0 + self.t_blend_first + self.n_footsteps * self.t_step

    def tread_height(self, k):
        """Tread height (m) of footstep k (1-based); 0 on flat ground and for the closing step."""
        if self.name != "stairs" or k > len(STAIRS_HEIGHTS_MM):
            return 0.0
        return STAIRS_HEIGHTS_MM[k - 1] * 1e-3

    def single_support_windows(self):
        """(start, end, stance side) of each single support (s, plan time): the DS is centred
        on each VRP transition (α_DS = 0.5); the first swing starts at t_rest0 + t_blend_first."""
        t0 = self.t_rest0 + self.t_blend_first
        out = []
        for k in range(1, self.n_footsteps + 1):
            start = t0 + (k - 1) * self.t_step
            swing = "left" if k % 2 == 1 else "right"
            out.append((start, start + self.t_step - self.t_ds, "right" if swing == "left" else "left"))
        return out


SCENARIOS = {
    "flat": Scenario("flat", 0.10, 7, 0.5, 0.1),
    "stairs": Scenario("stairs", 0.07, 15, 0.8, 0.2),
}


def planned_footsteps(scenario, sole_l0, sole_r0):
    """[(k, side, r_sole_w (3,))] for k = 1…n+1 from the initial sole frames (world, m)."""
    sc = SCENARIOS[scenario] if isinstance(scenario, str) else scenario
    sole_l0, sole_r0 = np.asarray(sole_l0, float), np.asarray(sole_r0, float)
    mid = 0.5 * (sole_l0 + sole_r0)
    steps = []
    for k in range(1, sc.n_footsteps + 1):
        side = "left" if k % 2 == 1 else "right"
        y = (sole_l0 if side == "left" else sole_r0)[1]
        x = mid[0] + sc.step_length * min(k, sc.n_steps)
        steps.append((k, side, np.array([x, y, mid[2] + sc.tread_height(k)])))
    return steps


def sole_corners(r_sole_w):
    """The four corners (x, y) of the sole rectangle at a sole frame (yaw 0: the plan keeps the
    soles at yaw 0 and the swing orientation task holds it)."""
    x, y = r_sole_w[0], r_sole_w[1]
    return np.array([[x + SOLE_X_MIN, y - SOLE_HALF_WIDTH], [x + SOLE_X_MAX, y - SOLE_HALF_WIDTH],
                     [x + SOLE_X_MAX, y + SOLE_HALF_WIDTH], [x + SOLE_X_MIN, y + SOLE_HALF_WIDTH]])


def tread_margin(k, r_sole_w, boxes=None):
    """Signed margin (m) of the sole at footstep k on its tread. On a box: the distance of the
    sole rectangle to the nearest edge of the box top (> 0: fully on it). On the ground: the
    distance to the nearest box footprint (> 0: touches no box). Also returns the tread top z."""
    boxes = stairs_layout() if boxes is None else boxes
    c = sole_corners(r_sole_w)
    lo, hi = c.min(axis=0), c.max(axis=0)
    mine = [b for b in boxes if b.k == k]
    if mine:
        b = mine[0]
        bx, by, bz = b.center
        hx, hy, hz = b.half_extents
        m = min(lo[0] - (bx - hx), (bx + hx) - hi[0], lo[1] - (by - hy), (by + hy) - hi[1])
        return m, bz + hz
    # Ground: separation from every box footprint (axis-aligned rectangles).
    sep = np.inf
    for b in boxes:
        bx, by, _ = b.center
        hx, hy, _ = b.half_extents
        dx = max((bx - hx) - hi[0], lo[0] - (bx + hx))
        dy = max((by - hy) - hi[1], lo[1] - (by + hy))
        sep = min(sep, max(dx, dy))
    return sep, 0.0
