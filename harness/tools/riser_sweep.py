"""Riser sweep (docs/walking.md "Stairs of any riser"): the paper's stairs layout (70 mm steps,
6 up, 1 level, 6 down, boxes 0.10 × 0.10 m, 9 mm ahead, y = ±0.05 m) as an explicit `[walk]`
footstep list with riser r = 20, 30, … mm, walked in pybullet until one fails; prints one row per
riser with the first fault, the first joint at a position or torque limit (from the plant's
log) and the limiting figures, and writes `sweep.json`.

    PYTHONPATH=harness python harness/tools/riser_sweep.py [--min-mm 20] [--max-mm 80]
        [--setting ideal|paper|defaults] [--drop 1.0] [--edge-clearance 0.01] [--swing-height 0.01]
        [--no-forward-lift] [--crouch deep|paper] [--keep-going] [--out out/riser_sweep]

Settings: `ideal` (default; the setting of harness/tests/test_gaits.py) = the daemon's robust
gains (K_X 30) with the ground-truth base on ideal sensors; `paper` = the paper's gains (K_X 300),
the ground-truth base, ideal sensors; `defaults` = the daemon's defaults (robust gains,
kinematic-inertial estimator) on the plant's realistic sensors. Every walk gets a 5 s sample
timeout (`[loop] sample_timeout_ms`): a plant stalled by a loaded machine is not a failure.
The walk uses the edge clearance, the CoM drop per tread and the forward lift on steps up
(`edge_clearance`, `tread_com_drop`, `forward_lift`); `--drop 0 --edge-clearance -1
--no-forward-lift` is the paper's swing and CoM height (the sweep before them). The reach,
step-height, swing-height and CoM-offset limits are lifted (`[walk.limits]`) so that the walk,
not the validation, shows what fails; the planned leg extension, swing height, CoM offset and
edge margin are printed beside it.
"""
import argparse
import contextlib
import json
import os
import xml.etree.ElementTree as ET

import numpy as np

from dcmwalk_harness import walk as W
from dcmwalk_harness.scenarios import load_plan

LEVELS = (0, 1, 2, 3, 4, 5, 6, 6, 5, 4, 3, 2, 1, 0, 0)  # tread level under footstep k = 1..15
SETTINGS = {
    "ideal": dict(control=None, sensors="ideal", extra_config={"estimator": "ground_truth"}),
    "paper": dict(control={"preset": "paper"}, sensors="ideal", extra_config={"estimator": "ground_truth"}),
    "defaults": dict(control=None, sensors="realistic", extra_config=None),
}


def stairs_toml(riser, swing_height=0.010, edge_clearance=0.010, drop=1.0, forward_lift=True, crouch="deep",
                step=0.07, box=0.10, ahead=0.009, box_y=0.05, y=0.039, lift_limits=True):
    """The `[walk]` TOML of the paper's stairs layout with riser `riser` (m); `edge_clearance` < 0:
    none (the paper's swing)."""
    out = ["[walk]", "t_step = 0.8", "t_ds = 0.2", f"swing_height = {swing_height}", f"crouch = \"{crouch}\""]
    if edge_clearance >= 0:
        out.append(f"edge_clearance = {edge_clearance}")
    if drop > 0:
        out.append(f"tread_com_drop = {drop}")
    if forward_lift:
        out.append("forward_lift = true")
    if lift_limits:
        out += ["[walk.limits]", "max_leg_extension = 1.0", "max_step_height = 0.2", "max_swing_height = 0.2",
                "max_com_offset = 0.2"]
    out.append("")
    side = "left"
    for k in range(1, len(LEVELS) + 2):
        lvl = LEVELS[min(k, len(LEVELS)) - 1]
        x = step * min(k, len(LEVELS))
        out += ["[[walk.footsteps]]", f"side = \"{side}\"", f"x = {x:.4f}", f"y = {y if side == 'left' else -y}",
                f"z = {riser * lvl:.4f}", ""]
        if lvl > 0:
            out += ["[[walk.terrain]]", f"centre = [{x + ahead:.4f}, {box_y if side == 'left' else -box_y}, 0.0]",
                    f"size = [{box}, {box}]", f"height = {riser * lvl:.4f}", ""]
        side = "right" if side == "left" else "left"
    return "\n".join(out)


@contextlib.contextmanager
def keep_plant_log():
    """`walk.walk` deletes the plant's log (large) after the analysis; the sweep reads it."""
    remove = os.remove
    os.remove = lambda p: None if str(p).endswith("plant_log.npz") else remove(p)
    try:
        yield
    finally:
        os.remove = remove


def position_limits(path=W.URDF):
    """(lower, upper) rad of the revolute joints, URDF order."""
    lo, hi = [], []
    for j in ET.parse(path).getroot().iter("joint"):
        if j.get("type") == "revolute":
            lim = j.find("limit")
            lo.append(float(lim.get("lower")))
            hi.append(float(lim.get("upper")))
    return np.array(lo), np.array(hi)


def first_limits(log_path, t_from, margin_rad=np.radians(0.1), tau_frac=0.99):
    """From the plant's log: the first leg joint within `margin_rad` of a position limit after
    `t_from` (s), and the first joint at ≥ `tau_frac` of its torque limit (the arms rest on
    their shoulder-roll limits in the crouch)."""
    names, effort, _ = W.urdf_limits()
    lo, hi = position_limits()
    log = dict(np.load(log_path))
    t, q, tau = log["t"], log["q"], log["tau"]
    out = {}
    late = t > t_from
    leg = np.array([any(k in n for k in ("hip", "knee", "ankle")) for n in names])
    at_pos = late[:, None] & leg[None, :] & ((q <= lo + margin_rad) | (q >= hi - margin_rad))
    at_tau = late[:, None] & (np.abs(tau) >= tau_frac * effort)
    for key, hit in (("joint_limit", at_pos), ("torque_limit", at_tau)):
        rows = np.flatnonzero(hit.any(axis=1))
        if len(rows):
            i = rows[0]
            j = int(np.flatnonzero(hit[i])[0])
            out[key] = {"joint": names[j], "t_s": round(float(t[i]), 3), "deg": round(float(np.degrees(q[i, j])), 1)}
    return out


def failed(s):
    return s["fell"] or not s["plan_finished"] or s["first_fault"] is not None


def t_failure(s):
    """The first fault's or the fall's time (s), whichever is earlier."""
    return min(x for x in (s.get("first_fault_t_s"), s["fell_at_s"], float("inf")) if x is not None)


def limiting_factor(s, limits):
    """The first failure of a walk: the daemon's first fault, the fall, and the first joint that
    reached a position or torque limit in the 0.5 s before it (None when it walked)."""
    if not failed(s):
        return None
    before = {k: v for k, v in limits.items() if v["t_s"] <= t_failure(s)}
    return {"first_fault": s["first_fault"], "first_fault_t_s": s.get("first_fault_t_s"),
            "fell_at_s": s["fell_at_s"], "steps": f"{s['steps_completed']}/{s['steps_planned']}", **before}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--min-mm", type=int, default=20)
    ap.add_argument("--max-mm", type=int, default=80)
    ap.add_argument("--setting", choices=sorted(SETTINGS), default="ideal")
    ap.add_argument("--drop", type=float, default=1.0, help="tread_com_drop (0: the paper's CoM height)")
    ap.add_argument("--edge-clearance", type=float, default=0.010, help="m; < 0: none (the paper's swing)")
    ap.add_argument("--swing-height", type=float, default=0.010)
    ap.add_argument("--no-forward-lift", action="store_true", help="steps up with the paper's lift-across-lower")
    ap.add_argument("--crouch", choices=("deep", "paper"), default="deep")
    ap.add_argument("--keep-going", action="store_true", help="do not stop at the first failing riser")
    ap.add_argument("--out", default=os.path.join(W.ROOT, "out", "riser_sweep"))
    a = ap.parse_args()
    W.build_binaries(quiet=True)
    setting = SETTINGS[a.setting]
    rows = []
    for mm in range(a.min_mm, a.max_mm + 1, 10):
        d = os.path.join(a.out, a.setting, f"r{mm}")
        os.makedirs(d, exist_ok=True)
        f = os.path.join(d, "walk.toml")
        with open(f, "w") as fh:
            fh.write(stairs_toml(mm * 1e-3, a.swing_height, a.edge_clearance, a.drop, not a.no_forward_lift, a.crouch))
        plan = load_plan(f)
        steps = plan.raw["footsteps"]
        # Lockstep: a plant stalled by a loaded machine is not the walk's failure.
        extra = {**(setting["extra_config"] or {}), "loop": {"sample_timeout_ms": 5000}}
        with keep_plant_log():
            s = W.walk(f, d, plots=False, progress=False, build=False, control=setting["control"],
                       sensors=setting["sensors"], extra_config=extra)
        log_path = os.path.join(d, "plant_log.npz")
        t_from = t_failure(s) - 0.5 if failed(s) else 0.1
        limits = first_limits(log_path, t_from) if os.path.exists(log_path) else {}
        if os.path.exists(log_path):
            os.remove(log_path)
        row = {"riser_mm": mm, "setting": s["setting"], "leg_ext": plan.raw["max_leg_extension"],
               "min_edge_margin_planned_m": min((x["edge_margin"] for x in steps if x.get("edge_margin") is not None),
                                                default=None),
               "max_swing_height_m": max(x["swing_height"] for x in steps),
               "min_com_dz_m": min(x["com_dz"] for x in steps),
               "fell": s["fell"], "fell_at_s": s["fell_at_s"], "plan_finished": s["plan_finished"],
               "steps": f"{s['steps_completed']}/{s['steps_planned']}",
               "first_fault": s["first_fault"], "first_fault_t_s": s.get("first_fault_t_s"),
               "max_tau_ratio": s["max_torque_ratio"], "max_tau_joint": s["max_torque_joint"],
               "max_qd_ratio": s["max_joint_velocity_ratio"], "max_qd_joint": s.get("max_joint_velocity_joint"),
               "min_tread_margin_m": s.get("min_tread_margin_m"), "max_touchdown_error_m": s["max_touchdown_error_m"],
               "max_tilt_deg": s["max_base_tilt_deg"], "limits_reached": limits,
               "limiting": limiting_factor(s, limits)}
        rows.append(row)
        print(json.dumps(row), flush=True)
        if row["limiting"] is not None and not a.keep_going:
            break
    with open(os.path.join(a.out, a.setting, "sweep.json"), "w") as fh:
        json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
