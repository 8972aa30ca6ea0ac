"""`harness/walk [flat|stairs] [--walk FILE]`: one lockstep walk of the release daemon beside
the pybullet plant, then its figures and summary.json in out/NAME/. `flat` and `stairs` are the
paper's presets; `--walk FILE` walks the `[walk]` table of a TOML file (harness/gaits/*.toml,
docs/walking.md "Gaits as data"). The plan (footsteps, timing, terrain) comes from
`dcmwalk plan --json`: the plant builds its terrain from it and the analysis checks against it.

Two processes on one unique iceoryx2 instance: the plant (`python -m dcmwalk_harness.plant`)
and `target/release/dcmwalkd`. The plant runs for the plan's length + 1 s, then tells the
daemon to stop; both exit cleanly. The daemon records walk.mcap (default; Foxglove opens it,
docs/telemetry.md) or telemetry.csv (`--telemetry-format csv`); the figures and summary.json
are computed from that file. A progress line follows the CSV as it grows (MCAP: elapsed time).
`python -m dcmwalk_harness.walk --help`.
"""
import argparse
import json
import os
import subprocess
import sys
import threading
import time
import tomllib
import uuid

import numpy as np

from . import binaries
from . import limit_report as L
from . import outcome as O
from . import urdf as U
from .angles import angle_between, quat_angle, up_in_base
from .engine import DEFAULT_ENGINE, ENGINES, ROTOR_INERTIA_ENGINES
from .scenarios import PlanError, load_plan
from .telemetry import dcm_error_m, dcm_error_vertical_m

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
DAEMON = binaries.DAEMON
URDF = os.path.join(ROOT, "models", "hoap2.urdf")
DT = 1e-3
# Wrenches below this normal force leave the CoP undefined (ill-conditioned): not counted.
FN_MIN_N = 1.0
# harness/walk's exit codes: the walk passed; it fell or did not finish its plan; the input was
# refused (a walk `dcmwalk plan` refuses, a bad config or robot, a plant setup error); the harness
# failed (no telemetry, a timeout).
EXIT_WALKED, EXIT_FAILED, EXIT_REFUSED, EXIT_HARNESS = 0, 1, 2, 3


class WalkError(RuntimeError):
    """A walk that could not run: the input refused (`exit_code` EXIT_REFUSED) or the harness
    failed (EXIT_HARNESS). The message is one line naming the cause."""

    def __init__(self, msg, exit_code=EXIT_HARNESS):
        super().__init__(msg)
        self.exit_code = exit_code
# The main walk is what a user runs: the plant's realistic sensors (harness/plant.toml) and the
# daemon's defaults (the `robust` gain preset, the kinematic-inertial estimator). `--sensors ideal`
# with `control.preset = "paper"` and `estimator = "ground_truth"` reproduces the paper.
SENSORS_DEFAULT = "realistic"


def build_daemon(quiet=False):
    """`cargo build --release --bin dcmwalkd` (a no-op when up to date): the tests' release
    daemon (their `dcmwalk` is the test profile's, which `cargo test` builds)."""
    out = subprocess.DEVNULL if quiet else None
    subprocess.run(binaries.release_build_command("dcmwalkd"), cwd=ROOT, check=True, stdout=out,
                   stderr=out)
    return DAEMON


def build_binaries(quiet=False):
    """The main job's build: dcmwalkd and dcmwalk in release, one cargo call; `dcmwalk plan` and
    `dcmwalk robot` run that release binary from then on (binaries.build_release)."""
    return binaries.build_release(quiet)


def urdf_limits(path=URDF):
    """(names, effort N·m, velocity rad/s) of the revolute joints, URDF order (the model's)."""
    return U.joint_limits(path)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def dump_toml(d):
    """Minimal TOML writer for nested tables of scalars (the daemon config)."""
    out = []

    def emit(table, name):
        scalars = [(k, v) for k, v in table.items() if not isinstance(v, dict)]
        subs = [(k, v) for k, v in table.items() if isinstance(v, dict)]
        if name and (scalars or not subs):
            out.append(f"[{name}]")
        out.extend(f"{k} = {_toml_value(v)}" for k, v in scalars)
        for k, v in subs:
            emit(v, f"{name}.{k}" if name else k)

    emit(d, "")
    return "\n".join(out) + "\n"


def parse_gains(s):
    """'k_x=30,k_ob=300' -> {'k_x': 30.0, 'k_ob': 300.0}."""
    out = {}
    for item in filter(None, (x.strip() for x in s.split(","))):
        k, _, v = item.partition("=")
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise argparse.ArgumentTypeError(f"gains {s!r}: expected name=value,...") from None
    return out


def write_config(out_dir, config=None, gains=None, control=None, extra=None):
    """Daemon config for this run: the given TOML file, `[control.gains]` and `[control]`
    overridden (and the tables of `extra` merged in). Returns its path, or None when nothing is set."""
    if config is None and not gains and not control and not extra:
        return None
    cfg = {}
    if config is not None:
        with open(config, "rb") as f:
            cfg = tomllib.load(f)
    for k, v in (extra or {}).items():
        if isinstance(v, dict):
            cfg.setdefault(k, {}).update(v)
        else:
            cfg[k] = v
    ctl = cfg.setdefault("control", {})
    ctl.update(control or {})
    if gains:
        ctl.setdefault("gains", {}).update(gains)
    path = os.path.join(out_dir, "dcmwalkd.toml")
    with open(path, "w") as f:
        f.write(dump_toml(cfg))
    return path


def _summary_line(text):
    for line in reversed(text.splitlines()):
        if line.startswith("SUMMARY "):
            return json.loads(line[len("SUMMARY "):])
    return None


def _last_row(path, cols):
    """Last complete CSV row of a growing file as {col: float} (None if not there yet)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - 8192))
            lines = f.read().split(b"\n")
    except OSError:
        return None
    for line in reversed(lines[:-1]):
        parts = line.decode(errors="replace").split(",")
        if len(parts) == len(cols) and parts[0] != "seq":
            try:
                return {c: float(parts[i]) if parts[i] else np.nan for i, c in enumerate(cols)}
            except ValueError:
                return None
    return None


TELEMETRY_FILE = {"mcap": "walk.mcap", "csv": "telemetry.csv"}


def walk_source(walk, config=None):
    """What names the walk: `walk` (preset or file) unless it is the default preset and the
    daemon config has its own `[walk]` / `scenario` (then the config file)."""
    if walk in ("flat", "stairs", "stand") and config is not None:
        with open(config, "rb") as f:
            c = tomllib.load(f)
        if "walk" in c or "scenario" in c:
            return config
    return walk


def run_setting(cfg_path, sensors):
    """'<gain preset> gains, <state source>, <sensors> sensors' of a run (the daemon defaults:
    robust, kinematic_inertial) for the figures' titles and summary.json."""
    cfg = {}
    if cfg_path:
        with open(cfg_path, "rb") as f:
            cfg = tomllib.load(f)
    preset = cfg.get("control", {}).get("preset", "robust")
    k_x = cfg.get("control", {}).get("gains", {}).get("k_x")
    gains = f"{preset} gains" + (f", K_X {k_x:g}" if k_x is not None else "")
    return f"{gains}, {cfg.get('estimator', 'kinematic_inertial')}, {sensors or 'plant-config'} sensors"


def crouch_posture_name(plan, description=None):
    """The robot description's crouch posture (default models/hoap2.toml) the walk was planned
    in: the plan JSON's `crouch` (`dcmwalk plan`), else the description's `default_gait`
    posture. The plant starts in it."""
    from . import robot

    return plan.get("crouch") or robot.load(description or robot.DEFAULT)["default_gait"]


def _run_paths(out_dir, telemetry_format):
    """The files of a run in `out_dir` (the old ones removed)."""
    paths = {k: os.path.join(out_dir, v) for k, v in (
        ("telemetry", TELEMETRY_FILE[telemetry_format]), ("plant_log", "plant_log.npz"),
        ("plant_summary", "plant_summary.json"), ("plant_err", "plant.log"), ("daemon_err", "dcmwalkd.log"),
        ("plan", "plan.json"))}
    for p in paths.values():
        if os.path.exists(p):
            os.remove(p)
    return paths


def _child_env(robot):
    """The children's environment: the harness on PYTHONPATH, this process's `dcmwalk`
    ($DCMWALK_TOOL), and for a `package://` robot the package path the daemon searches."""
    env = binaries.child_env()
    env["PYTHONPATH"] = os.path.join(ROOT, "harness") + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if robot is not None:
        # `package://` URDFs: the daemon searches $DCMWALK_PACKAGE_PATH (docs/robots.md).
        from . import robot as robot_description

        env["DCMWALK_PACKAGE_PATH"] = os.pathsep.join(robot_description.package_dirs())
    return env


def _plant_cmd(sc, paths, duration, instance, push, plant_args, robot, engine):
    # The plant's initial crouch is the one the walk was planned for (plan JSON "crouch").
    crouch = crouch_posture_name(sc.raw, robot)
    cmd = [sys.executable, "-m", "dcmwalk_harness.plant", "--engine", engine, "--scenario", crouch,
           "--plan", paths["plan"], "--duration", f"{duration}", "--instance", instance,
           "--summary", paths["plant_summary"], "--log", paths["plant_log"]]
    if robot is not None:
        cmd += ["--robot", robot]
    for p in push:
        cmd += [f"--push={p}"]  # one token: a push along -x starts with "-"
    return cmd + [str(a) for a in plant_args]


def _daemon_cmd(scenario, paths, instance, config_path, telemetry_format):
    cmd = [DAEMON, "--instance", instance, "--telemetry", paths["telemetry"],
           "--telemetry-format", telemetry_format, "--no-rt"]
    if config_path:
        cmd += ["--config", config_path]
    if scenario in ("flat", "stairs", "stand"):
        cmd += ["--scenario", scenario]
    elif os.path.abspath(scenario) != os.path.abspath(config_path or ""):
        cmd += ["--walk", scenario]
    return cmd


def _progress_line(sc, paths, duration, telemetry_format, cols, t_start):
    """One progress line (the CSV's last row, or the elapsed time); returns the CSV columns."""
    if cols is None and telemetry_format == "csv" and os.path.exists(paths["telemetry"]):
        with open(paths["telemetry"]) as f:
            head = f.readline().strip()
        cols = head.split(",") if head.endswith("tau_19") or "tau_" in head else None
    row = _last_row(paths["telemetry"], cols) if cols else None
    if row:
        err = float(dcm_error_m([row["dcm_x"], row["dcm_y"]], [row["dcm_des_x"], row["dcm_des_y"]])) * 1e3
        sup = {0: "both ", 1: "left ", 2: "right"}.get(int(row["support"]), "?")
        print(f"\r[walk {sc.name}] t {row['t']:6.2f}/{duration:.2f} s  step {int(row['step'])}/"
              f"{sc.n_footsteps}  stance {sup}  |DCM err| {err:6.2f} mm  status {int(row['status'])}",
              end="", file=sys.stderr, flush=True)
    else:
        what = "plant settling" if telemetry_format == "csv" else "running, recording walk.mcap"
        print(f"\r[walk {sc.name}] {what} ({time.monotonic() - t_start:4.1f} s)",
              end="", file=sys.stderr, flush=True)
    return cols


def _follow(procs, progress_line, timeout_s):
    """Waits for both children, a progress line every 0.25 s; TimeoutError after `timeout_s`.
    Our own children are ended by handle on the way out."""
    t_start = time.monotonic()
    try:
        while any(pr.poll() is None for pr in procs):
            time.sleep(0.25)
            if time.monotonic() - t_start > timeout_s:
                raise TimeoutError(f"walk did not end within {timeout_s:.0f} s")
            progress_line()
    finally:
        for pr in procs:  # our own children only, by handle
            if pr.poll() is None:
                pr.terminate()
                try:
                    pr.wait(5)
                except subprocess.TimeoutExpired:
                    pr.kill()
                    pr.wait()


def config_fit_timing(cfg_path, key="fit_timing"):
    """Whether the daemon config `cfg_path` fits the step timing (`control.gains.fit_timing`,
    or another plan switch `key`: `toe_off`), else off for `control.preset = "paper"`; None: it
    does not say (no config: the robot's default gains decide, as in `dcmwalk plan`)."""
    if not cfg_path:
        return None
    with open(cfg_path, "rb") as f:
        control = tomllib.load(f).get("control", {})
    fit = control.get("gains", {}).get(key)
    if fit is not None:
        return bool(fit)
    return False if control.get("preset") == "paper" else None


def run_processes(scenario, out_dir, push=(), config_path=None, duration=None, instance=None,
                  progress=True, timeout_s=None, plant_args=(), plan=None, telemetry_format="mcap",
                  robot=None, engine=DEFAULT_ENGINE):
    """Starts the plant and the daemon, follows the telemetry, waits for both. `scenario`: a
    preset name, a walk file, or the daemon config itself (when it holds the walk). `plant_args`:
    more plant flags (e.g. ["--mass-scale", "1.1"]). `robot`: a robot description (default
    HOAP-2's; the daemon config must name the same, `write_config(robot=...)`); `engine`: the
    plant's (engine.ENGINES). Returns (plant exit, plant summary, daemon exit, daemon summary,
    paths)."""
    sc = plan or load_plan(scenario, fit_timing=config_fit_timing(config_path),
                           toe_off=config_fit_timing(config_path, "toe_off"))
    duration = sc.duration + 1.0 if duration is None else duration
    instance = instance or f"walk-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    paths = _run_paths(out_dir, telemetry_format)
    env = _child_env(robot)
    with open(paths["plan"], "w") as f:
        json.dump(sc.raw, f)
    plant_cmd = _plant_cmd(sc, paths, duration, instance, push, plant_args, robot, engine)
    daemon_cmd = _daemon_cmd(scenario, paths, instance, config_path, telemetry_format)
    outs, t_start, cols = {}, time.monotonic(), [None]

    def progress_line():
        if progress:
            cols[0] = _progress_line(sc, paths, duration, telemetry_format, cols[0], t_start)

    with open(paths["plant_err"], "w") as perr, open(paths["daemon_err"], "w") as derr:
        plant = subprocess.Popen(plant_cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=perr, text=True)
        daemon = subprocess.Popen(daemon_cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=derr, text=True)
        threads = [threading.Thread(target=lambda n=n, pr=pr: outs.__setitem__(n, pr.stdout.read()), daemon=True)
                   for n, pr in (("plant", plant), ("daemon", daemon))]
        for th in threads:
            th.start()
        try:
            _follow([plant, daemon], progress_line, timeout_s or (60.0 + 20.0 * duration))
        finally:
            for th in threads:
                th.join(5)
    if progress:
        print(file=sys.stderr)
    return plant.returncode, _summary_line(outs.get("plant", "")), daemon.returncode, \
        _summary_line(outs.get("daemon", "")), paths


def load_telemetry(path):
    """The telemetry table (CSV column names) of a CSV or MCAP file: one code path after this."""
    from .telemetry import read_table

    return read_table(path)


def vec(d, name):
    return np.stack([d[f"{name}_x"], d[f"{name}_y"], d[f"{name}_z"]], axis=1)


def touchdowns(d):
    """(row index, swing side) of each touch-down: single support → both in the plan's support."""
    s = d["support"].astype(int)
    out = []
    for i in np.nonzero((s[1:] == 0) & (s[:-1] != 0))[0] + 1:
        out.append((int(i), "left" if s[i - 1] == 2 else "right"))
    return out


def liftoffs(d):
    """(last double-support row, lifting side) of each lift-off: both → single support."""
    s = d["support"].astype(int)
    return [(int(i), "left" if s[i + 1] == 2 else "right") for i in np.nonzero((s[:-1] == 0) & (s[1:] != 0))[0]]


def _cop_margin_measured(w, r_sole, sole):
    """CoP margin (m) of measured wrenches [f; m] (world-aligned ≈ sole frame: flat soles, yaw
    0; `sole` = (x_min, x_max, half_width) of the plan JSON)."""
    SOLE_X_MIN, SOLE_X_MAX, SOLE_HALF_WIDTH = sole
    fz = w[:, 2]
    ok = fz > FN_MIN_N
    cx = np.where(ok, -w[:, 4] / np.where(ok, fz, 1.0), np.nan)
    cy = np.where(ok, w[:, 3] / np.where(ok, fz, 1.0), np.nan)
    return np.minimum.reduce([cx - SOLE_X_MIN, SOLE_X_MAX - cx, cy + SOLE_HALF_WIDTH, SOLE_HALF_WIDTH - cy])


def _nanmin(a):
    a = np.asarray(a, float)
    return float(np.nanmin(a)) if np.isfinite(a).any() else None


def _nanmax(a):
    a = np.asarray(a, float)
    return float(np.nanmax(a)) if np.isfinite(a).any() else None


def estimator_errors(d):
    """Base estimate (`est_*` columns) vs ground truth (`gt_*`) over the nominal ticks: max
    orientation error and max tilt (roll/pitch only, yaw excluded) error (deg), base velocity
    RMS error (m/s), base position drift over the walk (|error at the end − error at the
    start|, m) and the max position error (m). Empty when the telemetry has no such columns."""
    names = d.dtype.names or ()
    if "est_r_x" not in names or "gt_r_x" not in names:
        return {}
    ok = d["status"] == 0
    if not np.any(ok):
        return {}
    q = lambda p: np.stack([d[f"{p}_q_{a}"] for a in "xyzw"], axis=1)[ok]
    r_err = (vec(d, "est_r") - vec(d, "gt_r"))[ok]
    v_err = (vec(d, "est_v") - vec(d, "gt_v"))[ok]
    u_est, u_gt = up_in_base(q("est")), up_in_base(q("gt"))
    return {
        "estimator_active": bool(np.any(r_err != 0.0) or np.any(q("est") != q("gt"))),
        "est_max_orientation_error_deg": float(np.max(np.degrees(quat_angle(q("est"), q("gt"))))),
        "est_max_tilt_error_deg": float(np.degrees(np.max(angle_between(u_est, u_gt)))),
        "est_base_velocity_rms_error_mps": float(np.sqrt(np.mean(np.sum(v_err ** 2, axis=1)))),
        "est_base_position_drift_m": float(np.linalg.norm(r_err[-1] - r_err[0])),
        "est_max_base_position_error_m": float(np.max(np.linalg.norm(r_err, axis=1))),
    }


def _touchdown_records(plan, d, sole_l, sole_r):
    """Each touch-down against its planned footstep (and the tread, on terrain)."""
    planned = plan.planned_footsteps(sole_l[0], sole_r[0])
    boxes = plan.boxes_shifted(sole_l[0], sole_r[0])
    td = []
    for j, (i, side) in enumerate(touchdowns(d)[:len(planned)]):
        k, pside, r_plan, yaw = planned[j]
        r = (sole_l if side == "left" else sole_r)[i]
        i50 = min(i + 50, len(d) - 1)
        r50 = (sole_l if side == "left" else sole_r)[i50]
        rec = {"k": k, "side": side, "planned_side": pside, "t": float(d["t"][i]),
               "planned_m": r_plan.tolist(), "planned_yaw": yaw, "measured_m": r.tolist(),
               "error_m": float(np.linalg.norm(r - r_plan)), "error_50ms_m": float(np.linalg.norm(r50 - r_plan))}
        if boxes:
            m, top = plan.tread_margin(r50, yaw, boxes)
            rec["tread_margin_m"] = float(m)
            rec["height_error_m"] = float(r50[2] - top)
        td.append(rec)
    return td, boxes


def _run_figures(plan, d, td, plant_exit, plant_sum, daemon_exit, daemon_sum):
    """The run's outcome (from both summaries) and the counts."""
    ds, ps = daemon_sum or {}, plant_sum or {}
    return {
        "scenario": plan.name,
        "preset": plan.preset,
        "fell": ps.get("end") == O.END_FELL,
        "plant_exit": plant_exit,
        "daemon_exit": daemon_exit,
        "fell_at_s": O.fell_at(ps),
        "first_fault": ds.get("first_fault"),
        "first_fault_t_s": float(d["t"][np.argmax(d["status"] != 0)]) if np.any(d["status"] != 0) else None,
        "plan_finished": bool(ds.get("plan_finished", False)),
        "steps_planned": int(ds.get("plan_steps", plan.n_footsteps)),
        "steps_in_plan_json": plan.n_footsteps,
        "steps_completed": len(td),
    }


def _tracking_figures(d, td, names, effort, plant_sum, daemon_sum):
    """DCM, VRP, CoP, friction and torque figures of the telemetry; the timing of both sides."""
    ds, ps = daemon_sum or {}, plant_sum or {}
    dcm, dcm_des = vec(d, "dcm"), vec(d, "dcm_des")
    vrp_des, vrp_ref = vec(d, "vrp_des"), vec(d, "vrp_ref")
    tau = np.stack([d[f"tau_{j}"] for j in range(len(names))], axis=1)
    # Commanded-wrench figures over the nominal ticks only (after a fault the report is stale).
    nominal = d["status"] == 0
    fn = {f: np.where((d[f"fn_{f}"] > FN_MIN_N) & nominal, 1.0, np.nan) for f in ("r", "l")}
    compute = ds.get("compute") or {}
    return {
        "final_dcm_error_m": float(dcm_error_m(dcm[-1], dcm_des[-1])),
        "max_dcm_tracking_error_m": float(np.max(dcm_error_m(dcm, dcm_des))),
        "max_dcm_vertical_error_m": float(np.max(dcm_error_vertical_m(dcm, dcm_des))),
        "max_touchdown_error_m": max((r["error_m"] for r in td), default=None),
        "max_touchdown_error_50ms_m": max((r["error_50ms_m"] for r in td), default=None),
        "max_base_tilt_deg": ps.get("max_tilt_deg"),
        "max_vrp_jump_m": float(np.max(np.linalg.norm(np.diff(vrp_des, axis=0), axis=1))),
        "max_ref_vrp_jump_m": float(np.max(np.linalg.norm(np.diff(vrp_ref, axis=0), axis=1))),
        "min_cop_margin_m": _nanmin([d["cop_margin_r"] * fn["r"], d["cop_margin_l"] * fn["l"]]),
        "max_friction_usage": _nanmax([d["friction_r"] * fn["r"], d["friction_l"] * fn["l"]]),
        "max_torque_nm": float(np.max(np.abs(tau))),
        "max_torque_ratio": float(np.max(np.abs(tau) / effort)),
        "max_torque_joint": names[int(np.argmax(np.max(np.abs(tau) / effort, axis=0)))],
        "max_base_row_residual": float(np.nanmax(d["base_residual"])),
        "ticks": int(ds.get("ticks", len(d))),
        "sim_ticks_per_s": ps.get("ticks_per_s"),
        "tick_us_p50": compute.get("p50_us"),
        "tick_us_p99": compute.get("p99_us"),
        "tick_us_max": compute.get("max_us"),
        "overruns": ds.get("overruns"),
        "allocations_in_ticks": ds.get("allocations_in_ticks"),
        "torque_saturated_ticks": ps.get("sat_ticks"),
    }


def _plant_log_figures(s, plan, d, plant_log, names, vel_lim, sole_l, sole_r, lo):
    """Joint speeds and the measured (engine contact) wrenches of the plant's per-tick log."""
    qd = plant_log["qd"]
    ratio = np.abs(qd) / vel_lim
    s["max_joint_velocity_ratio"] = float(ratio.max())
    s["max_joint_velocity_joint"] = names[int(np.argmax(ratio.max(axis=0)))]
    # Measured wrenches, aligned by seq: plant row n-1 = seq n.
    idx = np.clip(d["seq"].astype(int) - 1, 0, len(plant_log["t"]) - 1)
    wr, wl = plant_log["wrench_r"][idx], plant_log["wrench_l"][idx]
    s["min_cop_margin_measured_m"] = _nanmin([_cop_margin_measured(wr, sole_r, plan.sole),
                                              _cop_margin_measured(wl, sole_l, plan.sole)])
    lift_m = [float((wr if side == "right" else wl)[i, 2]) for i, side in lo]
    s["max_liftoff_load_measured_n"] = max(lift_m, default=None)


def _limit_figures(s, d, plant_log, names, robot):
    """Each joint's largest ratio to its position, velocity and torque limit (limit_report) and
    the worst three: the plant's joint motion, the commanded torque of each telemetry row."""
    idx = np.clip(d["seq"].astype(int) - 1, 0, len(plant_log["t"]) - 1)
    tau = np.stack([d[f"tau_{j}"] for j in range(len(names))], axis=1)
    r = L.joint_ratios(L.spec_limits(robot), plant_log["q"][idx], plant_log["qd"][idx], tau)
    s["joint_limit_ratios"] = r
    s["worst_joint_limits"] = L.worst(r)


def analyze(plan, d, plant_exit, plant_sum, daemon_exit, daemon_sum, plant_log=None, urdf=URDF, robot=None):
    """summary.json figures of one walk against its `scenarios.WalkPlan` (docs/walking.md);
    `urdf`: the robot's (joint names and limits); `robot`: its description (None: HOAP-2's), whose
    spec's limits the per-joint ratios are taken to."""
    names, effort, vel_lim = urdf_limits(urdf)
    sole_l, sole_r = vec(d, "sole_l"), vec(d, "sole_r")
    td, boxes = _touchdown_records(plan, d, sole_l, sole_r)
    s = _run_figures(plan, d, td, plant_exit, plant_sum, daemon_exit, daemon_sum)
    s.update(_tracking_figures(d, td, names, effort, plant_sum, daemon_sum))
    lo = liftoffs(d)
    lift = [float((d["fr_fz"] if side == "right" else d["fl_fz"])[i]) for i, side in lo]
    s["max_liftoff_load_n"] = max(lift, default=None)
    if plant_log is not None:
        _plant_log_figures(s, plan, d, plant_log, names, vel_lim, sole_l, sole_r, lo)
        _limit_figures(s, d, plant_log, names, robot)
    else:
        s["max_joint_velocity_ratio"] = None
    if boxes:
        s["min_tread_margin_m"] = min((r["tread_margin_m"] for r in td), default=None)
        s["max_tread_height_error_m"] = max((abs(r["height_error_m"]) for r in td), default=None)
    s.update(estimator_errors(d))
    s["touchdowns"] = td
    return s


def robot_setup(robot, scenario):
    """For a robot description other than HOAP-2's: (its walk, its daemon config tables). The
    walk: `scenario` unless it is a preset and harness/gaits/<robot name>_<preset>.toml exists
    (G1's flat walk: harness/gaits/g1_flat.toml, scaled to its size; docs/robots.md). The config:
    `[model] robot` only (dcmwalkd takes the robot's `[gains]` and `[safety]` from its
    description: docs/daemon.md "Robot defaults")."""
    from . import robot as robot_description

    desc = robot_description.load(robot)
    gait = os.path.join(ROOT, "harness", "gaits", f"{desc['name']}_{scenario}.toml")
    walk_name = gait if scenario in ("flat", "stairs", "stand") and os.path.exists(gait) else scenario
    return walk_name, {"model": {"robot": os.path.abspath(robot)}}


def robot_description_name(robot):
    """The description's `name` (hoap2 when None)."""
    from . import robot as robot_description

    return robot_description.load(robot or robot_description.DEFAULT)["name"]


def _is_default_robot(robot):
    from . import robot as robot_description

    return robot is None or os.path.abspath(robot) == os.path.abspath(robot_description.DEFAULT)


def _robot_tables(robot, scenario, extra_config):
    """(walk, daemon config tables, URDF, robot or None) of the run's robot."""
    if _is_default_robot(robot):
        return scenario, extra_config, URDF, None
    from . import robot as robot_description

    scenario, tables = robot_setup(robot, scenario)
    for k, v in (extra_config or {}).items():  # the caller's tables over the robot's
        if isinstance(v, dict) and isinstance(tables.get(k), dict):
            tables[k] = {**tables[k], **v}
        else:
            tables[k] = v
    return scenario, tables, robot_description.urdf_path(robot), robot


def engine_gains(robot, engine, gains):
    """The caller's gain overrides, with the joint armature feed-forward (`armature_ff`) off on
    an engine whose plant has no rotor inertia (not in `engine.ROTOR_INERTIA_ENGINES`) for a
    robot whose description turns it on, unless the caller's gains set it."""
    if engine in ROTOR_INERTIA_ENGINES or _is_default_robot(robot) or "armature_ff" in (gains or {}):
        return gains
    from . import robot as robot_description

    if robot_description.load(robot).get("gains", {}).get("armature_ff"):
        return {**(gains or {}), "armature_ff": False}
    return gains


def _check_ran(paths, pe, ps, de):
    """WalkError when the plant refused its setup or no telemetry was written."""
    if (ps or {}).get("end") == O.END_SETUP:
        raise WalkError(f"plant: {ps['error']}", EXIT_REFUSED)
    if not os.path.exists(paths["telemetry"]) or os.path.getsize(paths["telemetry"]) == 0:
        raise WalkError(f"no telemetry (plant exit {pe}, daemon exit {de}); see {paths['plant_err']}, "
                        f"{paths['daemon_err']}")


def walk(scenario, out_dir, push=(), config=None, gains=None, control=None, duration=None,
         plots=True, progress=True, build=True, plant_args=(), timeout_s=None, extra_config=None,
         sensors=SENSORS_DEFAULT, telemetry_format="mcap", robot=None, engine=DEFAULT_ENGINE):
    """One walk end to end; writes walk.mcap (or telemetry.csv), summary.json and the PNGs into
    out_dir, all figures from that file (`summary["telemetry_file"]` names it). `scenario`: a
    preset (flat, stairs) or a TOML file with a `[walk]` table; `build`: the main job's build
    first (build_binaries); `plant_args`: more plant flags; `timeout_s`: TimeoutError after this
    wall time; `extra_config`: more daemon config tables ({"table": {...}}, merged over
    `config`); `sensors`: the plant's sensor mode ("realistic" / "ideal"; None: the plant
    config's); `robot`: a robot description (default HOAP-2's; another robot: `robot_setup`);
    `engine`: the plant's physics engine (engine.ENGINES). Raises WalkError when the walk is
    refused (`dcmwalk plan`, the plant's setup) or the harness fails."""
    os.makedirs(out_dir, exist_ok=True)
    if build:
        build_binaries(quiet=not progress)
    scenario, extra_config, urdf, robot = _robot_tables(robot, scenario, extra_config)
    gains = engine_gains(robot, engine, gains)
    cfg_path = write_config(out_dir, config, gains, control, extra_config)
    source = walk_source(scenario, cfg_path)
    try:
        plan = load_plan(source, robot=robot, toe_off=config_fit_timing(cfg_path, "toe_off"))
    except (PlanError, FileNotFoundError) as e:
        raise WalkError(str(e), EXIT_REFUSED) from None
    plant_args = (["--sensors", sensors] if sensors else []) + list(plant_args)
    pe, ps, de, ds, paths = run_processes(source, out_dir, push, cfg_path, duration, progress=progress,
                                          timeout_s=timeout_s, plant_args=plant_args, plan=plan,
                                          telemetry_format=telemetry_format, robot=robot, engine=engine)
    _check_ran(paths, pe, ps, de)
    d = load_telemetry(paths["telemetry"])
    log = dict(np.load(paths["plant_log"])) if os.path.exists(paths["plant_log"]) else None
    s = analyze(plan, d, pe, ps, de, ds, log, urdf, robot)
    s.update(robot=robot_description_name(robot), engine=engine, plant_end=(ps or {}).get("end"),
             setting=run_setting(cfg_path, sensors), push=list(push), plant_args=[str(a) for a in plant_args],
             config=cfg_path and os.path.relpath(cfg_path, out_dir), telemetry_file=os.path.basename(paths["telemetry"]),
             telemetry_dropped=(ds or {}).get("telemetry_dropped"), daemon_end=(ds or {}).get("exit"),
             first_fault_code=(ds or {}).get("first_fault_code"))
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(s, f, indent=1)
    if os.path.exists(paths["plant_log"]):
        os.remove(paths["plant_log"])  # large; its figures are in summary.json
    if plots:
        from . import plots as P
        P.all_plots(plan, d, log, s, out_dir)
    return s


def build_parser():
    ap = argparse.ArgumentParser(prog="harness/walk", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default="flat", choices=("flat", "stairs", "stand"),
                    help="the paper's preset walks, or standing (with --duration; ignored with --walk)")
    ap.add_argument("--walk", help="TOML file with a [walk] table (harness/gaits/*.toml)")
    ap.add_argument("--push", action="append", default=[],
                    help="plant push fx,fy,fz@px,py,pz:start:duration (world N, base-frame m, s); repeatable")
    ap.add_argument("--config", help="daemon TOML config (e.g. [control] distribution = \"uniform\")")
    ap.add_argument("--gains", type=parse_gains, help="gain overrides, e.g. k_x=30,k_ob=300")
    ap.add_argument("--duration", type=float, help="simulated seconds (default: plan + 1 s)")
    ap.add_argument("--out", help="output folder (default out/SCENARIO)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--no-build", action="store_true", help="use target/release/dcmwalkd as it is")
    ap.add_argument("--sensors", choices=("realistic", "ideal"), default=SENSORS_DEFAULT,
                    help=f"plant sensors (default {SENSORS_DEFAULT}; realistic: harness/plant.toml)")
    ap.add_argument("--telemetry-format", choices=sorted(TELEMETRY_FILE), default="mcap",
                    help="walk.mcap (default, Foxglove; docs/telemetry.md) or telemetry.csv")
    ap.add_argument("--robot", help="robot description (default models/hoap2.toml; models/g1.toml: "
                                    "Unitree G1, its flat walk harness/gaits/g1_flat.toml; docs/robots.md)")
    ap.add_argument("--engine", choices=sorted(ENGINES), default=DEFAULT_ENGINE,
                    help=f"the plant's physics engine (default {DEFAULT_ENGINE})")
    return ap


KEYS = ("fell", "steps_planned", "steps_completed", "final_dcm_error_m", "max_touchdown_error_m",
        "max_base_tilt_deg", "max_vrp_jump_m", "min_cop_margin_m", "max_friction_usage", "max_torque_ratio",
        "max_joint_velocity_ratio", "max_base_row_residual", "sim_ticks_per_s", "tick_us_p50", "tick_us_p99",
        "tick_us_max", "overruns", "allocations_in_ticks", "est_max_orientation_error_deg", "est_max_tilt_error_deg",
        "est_base_velocity_rms_error_mps", "est_base_position_drift_m")


def main(argv=None):
    """harness/walk: exit 0 walked, 1 fell or did not finish, 2 refused input, 3 harness failure
    (the EXIT_* codes), the reason of 2 and 3 on one stderr line."""
    a = build_parser().parse_args(argv)
    name = os.path.splitext(os.path.basename(a.walk))[0] if a.walk else a.scenario
    if not a.walk and not _is_default_robot(a.robot):
        name = f"{robot_description_name(a.robot)}_{name}"
    out = a.out or os.path.join(ROOT, "out", name)
    if a.no_build and os.path.exists(binaries.RELEASE_TOOL):
        binaries.use_release_tool()  # "as it is", like the daemon
    try:
        s = walk(a.walk or a.scenario, out, a.push, a.config, a.gains, None, a.duration, plots=not a.no_plots,
                 build=not a.no_build, sensors=a.sensors, telemetry_format=a.telemetry_format, robot=a.robot,
                 engine=a.engine)
    except (WalkError, TimeoutError) as e:
        print(f"harness/walk: {e}", file=sys.stderr)
        return getattr(e, "exit_code", EXIT_HARNESS)
    for k in KEYS:
        v = s.get(k)
        print(f"  {k:28s} {v:.4g}" if isinstance(v, float) else f"  {k:28s} {v}")
    for i, w in enumerate(s.get("worst_joint_limits") or []):
        print(f"  {'worst joint limit ' + str(i + 1):28s} {w['ratio']:.3g} {w['limit']} {w['joint']}")
    print(f"wrote {os.path.relpath(out, os.getcwd())}/ (summary.json, {s['telemetry_file']}, *.png)")
    return EXIT_FAILED if s["fell"] or not s["plan_finished"] else EXIT_WALKED


if __name__ == "__main__":
    sys.exit(main())
