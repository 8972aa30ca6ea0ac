"""The walk as the harness sees it: the resolved plan printed by `dcmwalk plan --json`
(src/plan/walk_config/, the one source of the footstep, timing and terrain rules; the
harness holds no copy), plus the checks of a walk against it (sole rectangle, treads).

A walk is named by a preset (`flat`, `stairs`: the paper's) or a TOML file with a `[walk]`
table (harness/gaits/*.toml). The plan is resolved for the nominal stance (paper crouch, soles
on z = 0); the controller resolves the same walk against the stance it measures at the
hand-over, so presets and gaits (relative to the initial feet) are compared after shifting by
the measured − nominal initial feet midpoint; explicit footstep lists are world coordinates.
"""
import json
import os
import subprocess
from dataclasses import dataclass, field

import numpy as np

from . import binaries

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
PRESETS = {"flat": "flat", "stairs": "stairs", "stand": "stand"}


class PlanError(ValueError):
    """`dcmwalk plan` refused the walk (`reason`: its message on one line; `exit_code`: its exit
    code)."""

    def __init__(self, walk, reason, exit_code):
        reason = " ".join(ln.strip() for ln in reason.splitlines() if ln.strip())
        super().__init__(f"dcmwalk plan {walk}: {reason}")
        self.walk, self.reason, self.exit_code = walk, reason, exit_code


def plan_binary():
    """The `dcmwalk` binary (binaries.tool: the release one after the main job's build, else
    `$DCMWALK_TOOL` or the `test` profile's, built once per process)."""
    return binaries.tool()


@dataclass(frozen=True)
class Box:
    """A static box standing on the ground: bottom-face centre, footprint, height (world, m)."""

    centre: tuple
    size: tuple
    height: float

    @property
    def center(self):
        """Centre of the box volume (pybullet's base position)."""
        return (self.centre[0], self.centre[1], self.centre[2] + 0.5 * self.height)

    @property
    def half_extents(self):
        return (0.5 * self.size[0], 0.5 * self.size[1], 0.5 * self.height)


@dataclass
class WalkPlan:
    """`dcmwalk plan --json` as an object; `name` is the preset or the walk file."""

    name: str
    raw: dict
    footsteps: list = field(default_factory=list)
    terrain: list = field(default_factory=list)

    @classmethod
    def from_json(cls, name, raw):
        boxes = [Box(tuple(b["centre"]), tuple(b["size"]), float(b["height"])) for b in raw["terrain"]]
        return cls(name, raw, raw["footsteps"], boxes)

    @property
    def preset(self):
        return self.raw.get("preset")

    @property
    def fit(self):
        """The timing fit's report (`dcmwalk plan --json`'s `fit`; docs/limits.md "At plan time"):
        None when the timing is not fitted; its `beyond` names the footstep, joint and limit
        the fitted plan still goes beyond (None: within every limit)."""
        return self.raw.get("fit")

    @property
    def n_footsteps(self):
        return len(self.footsteps)

    @property
    def duration(self):
        """Plan length (s): the DCM at rest on the final VRP; 0 when standing."""
        return self.raw.get("duration") or 0.0

    @property
    def relative(self):
        """Presets and gaits follow the measured initial feet; footstep lists are world."""
        return self.raw.get("frame") != "world"

    @property
    def sole(self):
        s = self.raw["sole"]
        return s["x_min"], s["x_max"], s["half_width"]

    def single_support_windows(self):
        """(lift-off, touch-down, stance side) of each swing (s, plan time)."""
        return [(f["t_lift"], f["t_touch"], "right" if f["side"] == "left" else "left") for f in self.footsteps]

    def planned_footsteps(self, sole_l0=None, sole_r0=None):
        """[(k, side, r_sole_w (3,), yaw)]; shifted by the measured − nominal initial midpoint
        for a relative walk when the measured initial sole frames are given."""
        shift = np.zeros(3)
        if self.relative and sole_l0 is not None:
            nominal = 0.5 * (np.asarray(self.raw["initial"][0]["r_sole_w"]) + np.asarray(self.raw["initial"][1]["r_sole_w"]))
            shift = 0.5 * (np.asarray(sole_l0, float) + np.asarray(sole_r0, float)) - nominal
        return [(f["k"], f["side"], np.asarray(f["r_sole_w"], float) + shift, float(f["yaw"])) for f in self.footsteps]

    def boxes_shifted(self, sole_l0=None, sole_r0=None):
        """Terrain in the frame of the controller's plan (shifted like `planned_footsteps`)."""
        if not (self.relative and sole_l0 is not None):
            return list(self.terrain)
        nominal = 0.5 * (np.asarray(self.raw["initial"][0]["r_sole_w"]) + np.asarray(self.raw["initial"][1]["r_sole_w"]))
        s = 0.5 * (np.asarray(sole_l0, float) + np.asarray(sole_r0, float)) - nominal
        return [Box((b.centre[0] + s[0], b.centre[1] + s[1], b.centre[2]), b.size, b.height) for b in self.terrain]

    def sole_corners(self, r_sole_w, yaw=0.0):
        """The four corners (x, y) of the sole rectangle at a sole frame with `yaw`."""
        x_min, x_max, hw = self.sole
        c, s = np.cos(yaw), np.sin(yaw)
        local = np.array([[x_min, -hw], [x_max, -hw], [x_max, hw], [x_min, hw]])
        return np.asarray(r_sole_w[:2]) + local @ np.array([[c, s], [-s, c]])

    def tread_margin(self, r_sole_w, yaw=0.0, boxes=None):
        """(margin, tread top z) of a sole. On a box (the highest under the sole): distance of the
        sole rectangle to the nearest edge of the box top (> 0: fully on it). On the ground:
        separation from every box footprint (> 0: touches no box); inf without boxes."""
        boxes = self.terrain if boxes is None else boxes
        c = self.sole_corners(r_sole_w, yaw)
        lo, hi = c.min(axis=0), c.max(axis=0)
        under = [b for b in boxes if np.any((np.abs(c[:, 0] - b.centre[0]) < b.half_extents[0])
                                            & (np.abs(c[:, 1] - b.centre[1]) < b.half_extents[1]))]
        if under and r_sole_w[2] > 0.5 * max(b.height for b in under):
            b = max(under, key=lambda b: b.height)
            bx, by = b.centre[0], b.centre[1]
            hx, hy = b.half_extents[0], b.half_extents[1]
            m = min(lo[0] - (bx - hx), (bx + hx) - hi[0], lo[1] - (by - hy), (by + hy) - hi[1])
            return m, b.centre[2] + b.height
        sep = np.inf
        for b in boxes:
            bx, by = b.centre[0], b.centre[1]
            hx, hy = b.half_extents[0], b.half_extents[1]
            dx = max((bx - hx) - hi[0], lo[0] - (bx + hx))
            dy = max((by - hy) - hi[1], lo[1] - (by + hy))
            sep = min(sep, max(dx, dy))
        return sep, 0.0


def plan_args(walk):
    """`dcmwalk plan` arguments of a walk name (preset) or a TOML file."""
    if walk in PRESETS:
        return [PRESETS[walk]]
    if not os.path.exists(walk):
        raise FileNotFoundError(f"walk {walk!r}: neither a preset ({', '.join(PRESETS)}) nor a file")
    return ["--config", os.path.abspath(walk)]


_CACHE = {}


def load_plan(walk, urdf=None, robot=None, fit_timing=None, toe_off=None):
    """The resolved plan of `walk` (preset name or TOML file), from `dcmwalk plan --json`;
    `robot`: a robot description (default HOAP-2's; its `package://` URDF found as
    robot.package_dirs()); `fit_timing`: the step timing fitted to the joint speeds
    (`control.gains.fit_timing`, docs/limits.md; None: the robot's default gains, as the daemon
    without a config); `toe_off`: the trailing foot's toe-off (`control.gains.toe_off`; None
    likewise)."""
    key = (walk, urdf, robot, fit_timing, toe_off)
    if key not in _CACHE:
        cmd = [plan_binary(), "plan", *plan_args(walk), "--json"]
        if fit_timing is not None:
            cmd += ["--fit-timing", "true" if fit_timing else "false"]
        if toe_off is not None:
            cmd += ["--toe-off", "true" if toe_off else "false"]
        if urdf:
            cmd += ["--urdf", urdf]
        env = None
        if robot:
            from . import robot as robot_description

            cmd += ["--robot", os.path.abspath(robot)]
            env = dict(os.environ, DCMWALK_PACKAGE_PATH=os.pathsep.join(robot_description.package_dirs()))
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120, env=env)
        if r.returncode != 0:
            raise PlanError(walk, r.stderr.strip(), r.returncode)
        _CACHE[key] = WalkPlan.from_json(walk, json.loads(r.stdout))
    return _CACHE[key]
