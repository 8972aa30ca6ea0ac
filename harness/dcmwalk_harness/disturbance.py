"""The disturbance matrix (issue 25; `harness/robustness --disturbance`): the largest push the walk
survives per direction and phase, and unplanned terrain, on the daemon's defaults.

Pushes: a force at the base-link origin for 0.1 s or 0.05 s, forward / backward / left / right
(world x, y; the walk goes along +x), in the third single support of the flat walk (right
stance, left swinging: "left" is outward, "right" inward), early (0.05 s into it) and late (ending
0.05 s before its touch-down), at the start of the double support after it, and while standing
(the `stand` scenario, at t = 1 s). Each series scans the impulse 1, 2, ... 6 N·s until the first
failure, then halves the bracket to 0.25 N·s; the result is the largest impulse survived,
reported as J, as Δv = J / M and as Δv / sqrt(g z̄) beside IHMC's Atlas figures.
Terrain the plan does not know (plant `--unplanned-terrain`): a step down of 5…20 mm and up of 5,
10 mm at x = 0.259 m (between the soles of footsteps 2 and 3), random 0.05 m tiles of ±3 and
±5 mm, a 3° slope up and down, from x = 0.06 m (just ahead of the initial feet).

A walk passes as in the robustness matrix (robustness.passed); standing, it passes when it does
not fall and ends at rest (final DCM error < 20 mm). Every walk is a row of results.json, none
dropped. `python -m dcmwalk_harness.robustness --disturbance --help`.
"""
import json
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

from . import robustness as R
from .scenarios import load_plan

OUT = os.path.join(R.ROOT, "out", "disturbance")
G = 9.81
DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}
PHASES = ("early_ss", "late_ss", "ds", "standing")
DURATIONS = (0.1, 0.05)
COARSE = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
TOL_NS = 0.25
STAND_PUSH_T = 1.0
STAND_DURATION_S = 4.0
# IHMC's Atlas QuickPushRecoveryWalkingTest (0.05 s pushes in swing; facts.md): Δv (m/s) and
# Δv / sqrt(g · 1 m).
IHMC = {"forward": (0.8, 0.26), "backward": (0.8, 0.26), "left": ("0.5–0.6 (outward)", "0.16–0.19"),
        "right": ("0.3 (inward)", "0.10")}
STEP_EDGE_X = 0.259
TERRAIN_X = 0.06
TERRAIN = (("step_down_5mm", f"step:{STEP_EDGE_X}:-0.005"), ("step_down_10mm", f"step:{STEP_EDGE_X}:-0.010"),
           ("step_down_15mm", f"step:{STEP_EDGE_X}:-0.015"), ("step_down_20mm", f"step:{STEP_EDGE_X}:-0.020"),
           ("step_up_5mm", f"step:{STEP_EDGE_X}:0.005"), ("step_up_10mm", f"step:{STEP_EDGE_X}:0.010"),
           ("tiles_3mm", f"tiles:{TERRAIN_X}:0.003:1"), ("tiles_5mm", f"tiles:{TERRAIN_X}:0.005:1"),
           ("slope_up_3deg", f"slope:{TERRAIN_X}:3"), ("slope_down_3deg", f"slope:{TERRAIN_X}:-3"))


@dataclass
class DCase(R.Case):
    """A disturbance walk: its own label, never in the nominal range."""
    label: str = ""

    @property
    def perturbation(self):
        return self.label

    @property
    def nominal_range(self):
        return False


def push_window(phase, duration, robot=None):
    """(scenario, start time) of a push in `phase`; `robot`: a description (None: HOAP-2's),
    whose walk is its `flat` (walk.robot_setup: G1's harness/gaits/g1_flat.toml)."""
    if phase == "standing":
        return "stand", STAND_PUSH_T
    walk = R.W.robot_setup(robot, "flat")[0] if robot else "flat"
    start, end, _ = load_plan(walk, robot=robot).single_support_windows()[2]
    if phase == "early_ss":
        return "flat", start + 0.05
    if phase == "late_ss":
        return "flat", end - 0.05 - duration
    return "flat", end


def impulse_scale(robot=None):
    """The factor on the impulses scanned (COARSE, TOL_NS) for `robot`: its M sqrt(g z̄) over
    HOAP-2's, so every robot's scan covers the same Δv / sqrt(g z̄) (1 for HOAP-2)."""
    if robot is None:
        return 1.0
    (m, z), (m0, z0) = _walk_facts(robot), _walk_facts(None)
    return m * math.sqrt(z) / (m0 * math.sqrt(z0))


def _gains(preset):
    """(label, gains dict of a Case) of `preset`: a preset name, None (the daemon's default), or a
    `--gains` spec already parsed by robustness.parse_preset ((label, dict))."""
    if isinstance(preset, tuple):
        return preset
    return preset or "default", ({"preset": preset} if preset else {})


def push_case(direction, phase, duration, j, preset, estimator, timeout_s, robot=None):
    scenario, t0 = push_window(phase, duration, robot)
    ux, uy = DIRECTIONS[direction]
    f = j / duration
    push = f"{ux * f:g},{uy * f:g},0@0,0,0:{t0:.3f}:{duration:g}"
    label = f"push_{direction}_{phase}_{duration * 1e3:.0f}ms={j:g}"
    name, gains = _gains(preset)
    # Standing, the stand plan has no length: the run lasts STAND_DURATION_S (a push at 1 s and
    # the recovery after it); a walk runs its plan + 1 s.
    duration_s = STAND_DURATION_S if scenario == "stand" else None
    return DCase(scenario, "disturbance", j, name, gains, estimator, "realistic", 0, timeout_s,
                 ["--seed", "0"], [push], duration_s=duration_s, robot=robot, label=label)


def survived(r, standing):
    if r["status"] != "pass" and not standing:
        return False
    if standing:
        return r["status"] in ("pass", "fail") and not r.get("fell") and r.get("first_fault") is None \
            and (r.get("final_dcm_error_m") or 1.0) < R.FINAL_DCM_ERROR_MAX_M
    return True


def run_series(direction, phase, duration, preset, estimator, out_root, timeout_s, robot=None):
    """The coarse scan then the bisection of one series (impulses × impulse_scale(robot)); every
    walk's result."""
    standing = phase == "standing"
    runs = []
    k = impulse_scale(robot)

    def probe(j):
        r = R.run_case(push_case(direction, phase, duration, j, preset, estimator, timeout_s, robot), out_root)
        r["impulse_ns"] = j
        r["survived"] = survived(r, standing)
        runs.append(r)
        return r["survived"]

    lo, hi = 0.0, None
    for j in COARSE:
        if probe(round(j * k, 2)):
            lo = round(j * k, 2)
        else:
            hi = round(j * k, 2)
            break
    while hi is not None and hi - lo > TOL_NS * k:
        mid = round(0.5 * (lo + hi), 2)
        if probe(mid):
            lo = mid
        else:
            hi = mid
    return {"direction": direction, "phase": phase, "duration_s": duration, "largest_survived_ns": lo,
            "first_failed_ns": hi, "impulse_scale": k, "runs": runs}


def terrain_case(name, spec, preset, estimator, timeout_s):
    label, gains = _gains(preset)
    return DCase("flat", "disturbance", 0.0, label, gains, estimator, "realistic", 0, timeout_s,
                 ["--seed", "0", "--unplanned-terrain", spec], [], label=name)


def _walk_facts(robot=None):
    """(M, z̄) of the robot's flat walk: its model's total mass and the CoM height above the
    soles in its `flat` crouch (`dcmwalk robot --json`; HOAP-2: 6.24 kg, 0.240 m)."""
    from . import robot as robot_description

    f = robot_description.facts(robot or robot_description.DEFAULT)
    return f.total_mass_kg, f.raw["derived"]["crouch"]["flat"]["z_bar_m"]


def push_table(series, mass, z_bar):
    v0 = math.sqrt(G * z_bar)
    out = [f"M = {mass:.2f} kg, z̄ = {z_bar:.3f} m, sqrt(g z̄) = {v0:.2f} m/s. "
           "Largest impulse survived (J, Δv = J/M, Δv/sqrt(g z̄)); first failed in brackets.", "",
           "| direction | phase | " + " | ".join(f"{d * 1e3:.0f} ms push" for d in DURATIONS)
           + " | IHMC Atlas Δv (m/s) · Δv/sqrt(g z) |",
           "|---|---|" + "---|" * len(DURATIONS) + "---|"]
    by = {(s["direction"], s["phase"], s["duration_s"]): s for s in series}
    for d in DIRECTIONS:
        for ph in PHASES:
            cells = []
            for dur in DURATIONS:
                s = by.get((d, ph, dur))
                if s is None:
                    cells.append("not run")
                    continue
                j = s["largest_survived_ns"]
                fail = s["first_failed_ns"]
                why = ""
                if fail is not None:
                    r = next((r for r in s["runs"] if r["impulse_ns"] == fail), {})
                    why = f" ({fail:g}: {_why(r)})"
                else:
                    why = f" ({COARSE[-1] * s.get('impulse_scale', 1.0):g} N·s survived)"
                cells.append(f"{j:g} N·s · {j / mass:.2f} m/s · {j / mass / v0:.2f}{why}")
            ihmc = IHMC[d]
            out.append(f"| {d} | {ph} | " + " | ".join(cells) + f" | {ihmc[0]} · {ihmc[1]} |")
    return "\n".join(out) + "\n"


def _why(r):
    if r.get("status") in ("crash", "timeout"):
        return r["status"]
    if r.get("fell"):
        return f"fell {r.get('fell_at_s') or 0:.2f} s"
    if r.get("first_fault"):
        return f"fault {r['first_fault']}"
    return f"steps {r.get('steps')}, DCM {R._mm(r.get('final_dcm_error_m'))} mm"


def terrain_table(results):
    out = ["| terrain (not in the plan) | result |", "|---|---|"]
    for r in results:
        out.append(f"| {r['perturbation']} | {R.cell(r)} |")
    return "\n".join(out) + "\n"


def run(args):
    out_root = args.out or OUT
    os.makedirs(out_root, exist_ok=True)
    if not args.no_build:
        R.W.build_daemon(quiet=True)
    jobs = args.jobs or os.cpu_count() or 1
    durations = tuple(args.durations or DURATIONS)
    phases = tuple(args.phases or PHASES)
    dirs = tuple(args.directions or DIRECTIONS)
    if getattr(args, "gains", None):
        if len(args.gains) > 1:
            print("harness/robustness --disturbance: one --gains at a time", file=sys.stderr)
            return 2
        args.preset = R.parse_preset(args.gains[0])
    if args.robot and not args.no_terrain:
        print("harness/robustness --disturbance --robot: the terrain rows are HOAP-2's (their edge at "
              f"x = {STEP_EDGE_X} m between its footsteps 2 and 3): add --no-terrain", file=sys.stderr)
        return 2
    terrain_names = tuple(args.terrain or (n for n, _ in TERRAIN))
    series, terrain = [], []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futs = {}
        if not args.no_pushes:
            for d in dirs:
                for ph in phases:
                    for dur in durations:
                        f = pool.submit(run_series, d, ph, dur, args.preset, args.estimator, out_root, args.timeout,
                                        args.robot)
                        futs[f] = ("push", d, ph, dur)
        if not args.no_terrain:
            for name, spec in TERRAIN:
                if name not in terrain_names:
                    continue
                f = pool.submit(R.run_case, terrain_case(name, spec, args.preset, args.estimator, args.timeout),
                                out_root)
                futs[f] = ("terrain", name)
        for f in as_completed(futs):
            key = futs[f]
            try:
                res = f.result()
            except Exception as e:  # a worker died: still a row
                res = {"error": f"{type(e).__name__}: {e}", "status": "crash", "perturbation": str(key),
                       "direction": key[1], "phase": key[2] if len(key) > 2 else "", "runs": [],
                       "largest_survived_ns": 0.0, "first_failed_ns": None, "duration_s": key[-1]}
            (series if key[0] == "push" else terrain).append(res)
            print(f"[disturbance] {key}: {res.get('largest_survived_ns', res.get('status'))}",
                  file=sys.stderr, flush=True)
    mass, z_bar = _walk_facts(args.robot)
    order = {n: i for i, (n, _) in enumerate(TERRAIN)}
    terrain.sort(key=lambda r: order.get(r.get("perturbation"), 99))
    preset = _gains(args.preset)[0] if args.preset else "the daemon default"
    robot = R.W.robot_description_name(args.robot)
    md = ["# Disturbance matrix", "", f"robot: {robot}, gains: {preset}, estimator: "
          f"{args.estimator}, realistic sensors, seed 0, commit {R._commit()}", "", "## Pushes", "",
          push_table(series, mass, z_bar), "## Terrain", "", terrain_table(terrain)]
    with open(os.path.join(out_root, "results.md"), "w") as f:
        f.write("\n".join(md))
    with open(os.path.join(out_root, "results.json"), "w") as f:
        json.dump({"pushes": series, "terrain": terrain, "mass_kg": mass, "z_bar_m": z_bar}, f, indent=1,
                  default=str)
    print("\n".join(md))
    failed_terrain = [r for r in terrain if r.get("status") != "pass"]
    return 0 if not failed_terrain else 1


def add_arguments(ap):
    ap.add_argument("--preset", help="control.preset of every walk (default: the daemon's, robust)")
    ap.add_argument("--robot", help="robot description (default HOAP-2's); its flat walk (G1: "
                    "harness/gaits/g1_flat.toml), its impulses scaled by M sqrt(g z̄) (pushes only)")
    ap.add_argument("--durations", type=float, nargs="+", help="push durations (s; default 0.1 0.05)")
    ap.add_argument("--phases", nargs="+", choices=PHASES)
    ap.add_argument("--directions", nargs="+", choices=tuple(DIRECTIONS))
    ap.add_argument("--no-pushes", action="store_true")
    ap.add_argument("--no-terrain", action="store_true")
    ap.add_argument("--terrain", nargs="+", choices=tuple(n for n, _ in TERRAIN),
                    help="only these terrain rows (default: all); --no-pushes runs the terrain part alone")
