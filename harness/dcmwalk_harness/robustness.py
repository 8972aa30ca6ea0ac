"""`harness/robustness`: a scenario walked over a grid of plant-only perturbations, for each
gain preset and estimator mode; writes out/robustness/ (results.md, results.json, heatmap.png).

Each case is one lockstep walk of the release daemon beside the pybullet plant
(walk.walk: two processes on a unique iceoryx2 instance); the controller is not told of the
perturbation. Cases run on a local process pool sized to the cores (`--jobs`), or as Ray tasks
(`--ray ADDRESS|auto`; Ray is optional, the nodes need this checkout at the same path and the
built daemon). A case that crashes or times out is reported as such, never dropped.
Axes, values and the nominal range: AXES below (docs/robustness.md lists them).
`python -m dcmwalk_harness.robustness --help`.
"""
import argparse
import json
import os
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field

from . import binaries
from . import ipc_types as T
from . import outcome as O
from . import walk as W
from .engine import DEFAULT_ENGINE, ENGINES
from .scenarios import load_plan

# The paper presets the matrix runs (plans from `dcmwalk plan --json`, the one source).
SCENARIOS = ("flat", "stairs")

ROOT = W.ROOT
OUT = os.path.join(ROOT, "out", "robustness")
# The daemon's gain presets (`control.preset`, src/control/mod.rs `GainPreset`): "paper" is
# Table 1 (K_X 300, no stabilizer extras), "robust" the daemon's default. A case's gains dict
# holds the preset under the key "preset" and the [control.gains] overrides beside it.
PRESETS = ("paper", "robust")
ESTIMATORS = ("kinematic_inertial", "ground_truth")
PUSH_DURATION_S = 0.1
# Lockstep results do not depend on the wall clock, so both peers wait long for each other: a
# machine shared by many runs can stall a process for over a second (seen: the daemon's default
# 1 s sample timeout fired on a loaded 2-core VM). A stall that still ends a walk is a crash row.
DAEMON_LOOP = {"loop": {"sample_timeout_ms": 20000}}
PLANT_PEER_TIMEOUT_S = 20.0
# The plant never holds on its own (its restart hold, --hold-after, fires after 0.2 s without an
# answer: a loaded machine is not a dead controller in a lockstep matrix).
PLANT_WAIT_ARGS = ["--peer-timeout", f"{PLANT_PEER_TIMEOUT_S:g}", "--hold-after", "0"]
# Pass: walked every planned step, no fall, no supervisor fault, final DCM error below this.
FINAL_DCM_ERROR_MAX_M = 0.02


def _push(direction, phase, impulse_ns, scenario="flat"):
    """Push of `impulse_ns` N·s over PUSH_DURATION_S at the base-link origin, in the third single
    support (phase "ss": 0.1 s after its start) or the double support after it ("ds")."""
    start, end, _ = load_plan(scenario).single_support_windows()[2]
    t0 = start + 0.1 if phase == "ss" else end
    f = impulse_ns / PUSH_DURATION_S
    fx, fy = (f, 0.0) if direction == "frontal" else (0.0, f)
    return f"{fx:g},{fy:g},0@0,0,0:{t0:.3f}:{PUSH_DURATION_S:g}"


@dataclass(frozen=True)
class Axis:
    """One perturbation: its grid values, the nominal range (inclusive) and how it reaches the plant."""
    name: str
    unit: str
    values: tuple
    nominal: tuple  # (lo, hi): values inside are the nominal range
    flag: str = ""  # plant flag taking the value, or "" for pushes

    def plant(self, v):
        """(plant flags, pushes) of value v."""
        if self.flag:
            return [self.flag, f"{v:g}"], []
        direction, phase = self.name.split("_")[1:3]
        return [], [_push(direction, phase, v)]

    def is_nominal(self, v):
        return self.nominal[0] <= v <= self.nominal[1]


AXES = {a.name: a for a in (
    Axis("mass_scale", "x", (0.85, 0.9, 1.1, 1.15), (0.9, 1.1), "--mass-scale"),
    Axis("base_mass_scale", "x", (0.85, 0.9, 1.1, 1.15), (0.9, 1.1), "--base-mass-scale"),
    Axis("com_offset", "m", (0.003, 0.005), (0.0, 0.003), "--com-offset"),
    Axis("friction", "mu", (0.4, 0.6, 1.0), (0.6, 1.0), "--friction"),
    Axis("solver_iterations", "", (5, 10, 20), (20, 50), "--solver-iterations"),
    Axis("joint_damping", "N*m*s/rad", (0.05, 0.1), (0.0, 0.05), "--joint-damping"),
    Axis("joint_coulomb", "N*m", (0.02, 0.05), (0.0, 0.02), "--joint-coulomb"),
    Axis("sensor_noise", "x default", (0.0, 1.0, 3.0), (0.0, 1.0), "--sensor-noise-scale"),
    Axis("sensor_latency", "ticks", (0, 1, 2), (0, 1), "--sensor-latency"),
    Axis("push_lateral_ss", "N*s", (0.5, 1.0, 1.5), (0.0, 1.0)),
    Axis("push_frontal_ss", "N*s", (0.5, 1.0, 1.5), (0.0, 1.0)),
    Axis("push_lateral_ds", "N*s", (0.5, 1.0, 1.5), (0.0, 1.0)),
    Axis("push_frontal_ds", "N*s", (0.5, 1.0, 1.5), (0.0, 1.0)),
)}
# The grid "moderate": a nominal-edge and an extreme value per axis (the run of docs/robustness.md).
MODERATE = {"mass_scale": (0.85, 0.9, 1.1, 1.15), "base_mass_scale": (0.85, 0.9, 1.1, 1.15),
            "com_offset": (0.003, 0.005), "friction": (0.4, 0.6), "solver_iterations": (5, 10, 20),
            "joint_damping": (0.05, 0.1), "joint_coulomb": (0.02, 0.05), "sensor_noise": (0.0, 3.0),
            "sensor_latency": (1, 2), "push_lateral_ss": (0.5, 1.0, 1.5), "push_frontal_ss": (0.5, 1.0, 1.5),
            "push_lateral_ds": (1.0, 1.5), "push_frontal_ds": (1.0, 1.5)}


@dataclass
class Case:
    """One walk: a perturbation (axis = value, or the nominal plant) for one gain preset and estimator."""
    scenario: str
    axis: str  # "nominal" or an AXES key
    value: float
    preset: str
    gains: dict  # [control.gains] overrides; key "preset": control.preset (default: the daemon's)
    estimator: str = "ground_truth"
    sensors: str = "realistic"  # plant sensor mode: "realistic" (harness/plant.toml) or "ideal"
    seed: int = 0
    timeout_s: float = 300.0
    plant_args: list = field(default_factory=list)
    push: list = field(default_factory=list)
    engine: str = DEFAULT_ENGINE
    duration_s: float | None = None  # simulated seconds of the walk (None: the plan's + 1 s)
    robot: str | None = None  # a robot description (None: HOAP-2's); its walk: walk.robot_setup

    @property
    def perturbation(self):
        return "nominal" if self.axis == "nominal" else f"{self.axis}={self.value:g}"

    @property
    def config(self):
        base = f"{self.preset}/{self.estimator}/{self.sensors}"
        return base if self.engine == DEFAULT_ENGINE else f"{self.engine}/{base}"

    @property
    def case_id(self):
        base = f"{self.scenario}-{self.perturbation}-{self.preset}-{self.estimator}-{self.sensors}".replace("=", "_")
        base = base if self.robot is None else f"{W.robot_description_name(self.robot)}-{base}"
        return base if self.engine == DEFAULT_ENGINE else f"{self.engine}-{base}"

    @property
    def nominal_range(self):
        return self.axis == "nominal" or AXES[self.axis].is_nominal(self.value)


def _gain_value(k, v):
    if v in ("true", "false"):
        return v == "true"
    try:
        return float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"gains {k}={v}: expected a number or true/false") from None


def parse_preset(s):
    """'paper' / 'robust' (PRESETS), 'robust:k_xi=100,cop_hold=true' (a preset with
    [control.gains] overrides) or 'k_x=30,k_ob=300' (overrides of the daemon's default preset)
    -> (label, {"preset": name, gain: value, ...})."""
    name, sep, rest = s.partition(":")
    if not sep and name not in PRESETS:
        name, rest = "", s
    if name and name not in PRESETS:
        raise argparse.ArgumentTypeError(f"gains {s!r}: unknown preset {name!r} (presets: {', '.join(PRESETS)})")
    out = {"preset": name} if name else {}
    for item in filter(None, (x.strip() for x in rest.split(","))):
        k, eq, v = item.partition("=")
        if not eq or not k.strip():
            raise argparse.ArgumentTypeError(f"gains {s!r}: a preset ({', '.join(PRESETS)}) or name=value,...")
        out[k.strip()] = _gain_value(k.strip(), v.strip())
    return s, out


def estimator_config(mode, preset=None):
    """Daemon config tables of a case: the long lockstep waits (DAEMON_LOOP), the state
    source (`estimator = "kinematic_inertial"`, the daemon's default, or `"ground_truth"`) and
    the gain preset (`control.preset`; None = the daemon's default)."""
    cfg = dict(DAEMON_LOOP, estimator=mode)
    if preset:
        cfg["control"] = {"preset": preset}
    return cfg


def make_cases(scenario, grid, presets, estimators, seed=0, timeout_s=300.0, nominal=True, sensors=("realistic",),
               engines=(DEFAULT_ENGINE,)):
    """Every (perturbation value, preset, estimator, sensor mode, engine) of `grid` ({axis:
    values}), plus the nominal plant first. `presets`: [(label, gains)]."""
    pert = [("nominal", 0.0)] if nominal else []
    for name, values in grid.items():
        if name not in AXES:
            raise ValueError(f"unknown perturbation axis {name!r} (axes: {', '.join(AXES)})")
        pert += [(name, v) for v in values]
    cases = []
    for axis, v in pert:
        flags, pushes = ([], []) if axis == "nominal" else AXES[axis].plant(v)
        for label, gains in presets:
            for est in estimators:
                for sm in sensors:
                    if sm not in ("realistic", "ideal"):
                        raise ValueError(f"sensor mode {sm!r}: expected realistic or ideal")
                    if not applies(axis, sm):
                        continue
                    cases += [Case(scenario, axis, v, label, gains, est, sm, seed, timeout_s,
                                   ["--seed", str(seed)] + flags, pushes, eng) for eng in engines]
    return cases


def applies(axis, sensors):
    """Ideal sensors have no noise and no delay to scale: the sensor axes do not apply to them."""
    return not (sensors == "ideal" and axis.startswith("sensor_"))


def passed(s):
    return (not s["fell"] and s["plan_finished"] and s["steps_completed"] >= s["steps_planned"]
            and s.get("first_fault") is None and s["final_dcm_error_m"] < FINAL_DCM_ERROR_MAX_M)


def stalled(s):
    """A walk ended by the harness, not the controller: the plant lost the controller, or the
    daemon's first fault was a missing plant (a stalled plant process)."""
    return s.get("plant_end") == O.END_PEER_LOST or s.get("first_fault_code") == T.STATUS_PLANT_MISSING


def run_case(case, out_root):
    """One case -> result dict (status "pass" / "fail" / "crash" / "timeout", margins). Never raises."""
    d = Case(**case) if isinstance(case, dict) else case
    out = os.path.join(out_root, "cases", d.case_id)
    res = {"case_id": d.case_id, "perturbation": d.perturbation, "axis": d.axis, "value": d.value,
           "config": d.config, "preset": d.preset, "gains": d.gains, "estimator": d.estimator,
           "sensors": d.sensors, "engine": d.engine,
           "nominal_range": d.nominal_range, "plant_args": d.plant_args, "push": d.push}
    t0 = time.monotonic()
    gains = {k: v for k, v in d.gains.items() if k != "preset"}
    try:
        s = W.walk(d.scenario, out, push=d.push, gains=gains or None, duration=d.duration_s, plots=False,
                   progress=False, build=False, plant_args=PLANT_WAIT_ARGS + list(d.plant_args),
                   timeout_s=d.timeout_s, engine=d.engine, robot=d.robot,
                   extra_config=estimator_config(d.estimator, d.gains.get("preset")), sensors=d.sensors)
        res.update(status="pass" if passed(s) else "fail", fell=s["fell"], fell_at_s=s["fell_at_s"],
                   steps=f"{s['steps_completed']}/{s['steps_planned']}", first_fault=s.get("first_fault"),
                   min_cop_margin_m=s["min_cop_margin_m"], max_tilt_deg=s["max_base_tilt_deg"],
                   final_dcm_error_m=s["final_dcm_error_m"], max_dcm_error_m=s["max_dcm_tracking_error_m"],
                   worst_limit=(s.get("worst_joint_limits") or [None])[0])
        if stalled(s):
            res.update(status="crash", error=f"harness stall (plant end {s.get('plant_end')}, plant exit "
                                             f"{s['plant_exit']}): {s.get('first_fault') or ''}")
        tel = os.path.join(out, "telemetry.csv")
        if os.path.exists(tel):
            os.remove(tel)  # large; the figures are in summary.json
    except TimeoutError as e:
        res.update(status="timeout", error=str(e))
    except Exception as e:  # a crashed case is a result, not a lost row
        res.update(status="crash", error=f"{type(e).__name__}: {e}",
                   traceback=traceback.format_exc(limit=5))
    res["wall_s"] = time.monotonic() - t0
    return res


def _crash(case, e):
    return {"case_id": case.case_id, "perturbation": case.perturbation, "axis": case.axis, "value": case.value,
            "config": case.config, "preset": case.preset, "estimator": case.estimator,
            "nominal_range": case.nominal_range, "status": "crash", "error": f"{type(e).__name__}: {e}"}


def run_cases(cases, out_root, jobs=None, ray_address=None, progress=True):
    """Runs the cases (process pool of `jobs` workers, or Ray tasks); results in case order."""
    results = [None] * len(cases)
    done = 0

    def report(i, r):
        nonlocal done
        results[i] = r
        done += 1
        if progress:
            print(f"[robustness {done}/{len(cases)}] {r['perturbation']:28s} {r['config']:24s} {r['status']}",
                  file=sys.stderr, flush=True)

    if ray_address:
        try:
            import ray
        except ImportError:
            raise RuntimeError("--ray: Ray is not installed in this venv (it is optional: pip install ray)") from None

        if not ray.is_initialized():
            # The workers run this process's `dcmwalk` (binaries.tool), never a build of their own.
            env = {"env_vars": {binaries.TOOL_ENV: binaries.tool()}}
            if ray_address == "local":  # a single-node Ray started here (Ray >= 2.4x has no local_mode)
                ray.init(num_cpus=jobs or os.cpu_count() or 1, include_dashboard=False, runtime_env=env)
            else:
                ray.init(address=ray_address, runtime_env=env)
        task = ray.remote(num_cpus=1)(run_case)
        refs = {task.remote(asdict(c), out_root): i for i, c in enumerate(cases)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            i = refs[ready[0]]
            try:
                report(i, ray.get(ready[0]))
            except Exception as e:  # the task itself died (worker lost): still a row
                report(i, _crash(cases[i], e))
        return results
    jobs = jobs or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futs = {pool.submit(run_case, c, out_root): i for i, c in enumerate(cases)}
        for f in as_completed(futs):
            i = futs[f]
            try:
                report(i, f.result())
            except Exception as e:  # the worker process died
                report(i, _crash(cases[i], e))
    return results


def _mm(x):
    return "—" if x is None else f"{x * 1e3:.1f}"


def _deg(x):
    return "—" if x is None else f"{x:.1f}"


def _limit(w):
    """The walk's largest ratio to a joint limit (limit_report.worst), e.g. `lim 0.93 r_knee v`."""
    if not w:
        return ""
    return f" · lim {w['ratio']:.2f} {w['joint']} {w['limit'][0]}"


def cell(r):
    """Table cell: status and the margins (min CoP margin mm, max tilt °, final DCM error mm) and,
    when the walk has the plant's log, its largest ratio to a joint limit (p/v/t: position,
    velocity, torque)."""
    if r["status"] in ("crash", "timeout"):
        return f"**{r['status'].upper()}**"
    tag = "pass" if r["status"] == "pass" else "**FAIL**"
    fell = f" fell {r['fell_at_s']:.2f} s" if r.get("fell_at_s") is not None else ""
    return (f"{tag} {r['steps']}{fell} · CoP {_mm(r['min_cop_margin_m'])} · tilt {_deg(r['max_tilt_deg'])}"
            f" · DCM {_mm(r['final_dcm_error_m'])}{_limit(r.get('worst_limit'))}")


def table(results):
    """Markdown: one row per perturbation (nominal range first), one column per preset/estimator."""
    configs = list(dict.fromkeys(r["config"] for r in results))
    rows = list(dict.fromkeys(r["perturbation"] for r in results))
    by = {(r["perturbation"], r["config"]): r for r in results}
    nominal = {r["perturbation"]: r["nominal_range"] for r in results}
    rows.sort(key=lambda p: (not nominal[p], p != "nominal"))
    out = ["| perturbation | range | " + " | ".join(configs) + " |",
           "|---|---|" + "---|" * len(configs)]
    for p in rows:
        cells = [cell(by[(p, c)]) if (p, c) in by else
                 "n/a" if not applies(p.split("=")[0], c.rsplit("/", 1)[-1]) else "not run" for c in configs]
        out.append(f"| {p} | {'nominal' if nominal[p] else 'extreme'} | " + " | ".join(cells) + " |")
    n = {c: sum(1 for r in results if r["config"] == c and r["status"] == "pass") for c in configs}
    tot = {c: sum(1 for r in results if r["config"] == c) for c in configs}
    out.append("| **passed** | | " + " | ".join(f"{n[c]}/{tot[c]}" for c in configs) + " |")
    return "\n".join(out) + "\n\nCell: status, steps completed/planned, min CoP margin (mm, commanded), " \
        "max base tilt (°), final DCM error (mm), the largest ratio to a joint limit (p position, v velocity, " \
        "t torque; 1 = at the limit) and its joint.\n"


def heatmap(results, path, dpi=130):
    """PNG: rows = perturbations, columns = preset/estimator × (min CoP margin, max tilt, final
    DCM error); colour = pass (green) / fail (red) / crash or timeout (grey), the margin written in."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    configs = list(dict.fromkeys(r["config"] for r in results))
    rows = list(dict.fromkeys(r["perturbation"] for r in results))
    nominal = {r["perturbation"]: r["nominal_range"] for r in results}
    rows.sort(key=lambda p: (not nominal[p], p != "nominal"))
    by = {(r["perturbation"], r["config"]): r for r in results}
    metrics = (("CoP mm", "min_cop_margin_m", 1e3), ("tilt °", "max_tilt_deg", 1.0), ("DCM mm", "final_dcm_error_m", 1e3))
    ncol = len(configs) * len(metrics)
    colour = {"pass": (0.55, 0.82, 0.55), "fail": (0.93, 0.45, 0.42), "crash": (0.6, 0.6, 0.6),
              "timeout": (0.6, 0.6, 0.6), None: (1, 1, 1)}
    img = np.ones((len(rows), ncol, 3))
    fig, ax = plt.subplots(figsize=(max(4.0, 1.2 + 0.75 * ncol), max(2.2, 1.3 + 0.32 * len(rows))))
    for i, p in enumerate(rows):
        for j, c in enumerate(configs):
            r = by.get((p, c))
            st = r["status"] if r else None
            for k, (_, key, scale) in enumerate(metrics):
                col = j * len(metrics) + k
                img[i, col] = colour[st]
                if r is None:
                    txt = "—"
                elif st in ("crash", "timeout"):
                    txt = st if k == 0 else ""
                else:
                    v = r.get(key)
                    txt = "—" if v is None else f"{v * scale:.1f}"
                ax.text(col, i, txt, ha="center", va="center", fontsize=7)
    ax.imshow(img, aspect="auto", interpolation="nearest")
    ax.set_xticks(range(ncol))
    ax.set_xticklabels([m[0] for _ in configs for m in metrics], fontsize=7)
    for j, c in enumerate(configs):
        ax.text(j * len(metrics) + 1, -0.7, c.replace("/", "\n"), ha="center", va="bottom", fontsize=8,
                fontweight="bold")
        if j:
            ax.axvline(j * len(metrics) - 0.5, color="k", lw=1.5)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([p + ("" if nominal[p] else "  (extreme)") for p in rows], fontsize=7)
    n_nom = sum(1 for p in rows if nominal[p])
    if 0 < n_nom < len(rows):
        ax.axhline(n_nom - 0.5, color="k", lw=1.5, ls="--")
    fig.suptitle("green pass · red fail · grey crash/timeout\ndashed line: end of the nominal range",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def write_outputs(results, out_root, meta):
    os.makedirs(out_root, exist_ok=True)
    with open(os.path.join(out_root, "results.json"), "w") as f:
        json.dump({"meta": meta, "results": results}, f, indent=1, default=str)
    with open(os.path.join(out_root, "results.md"), "w") as f:
        f.write(f"# Robustness matrix: {meta['scenario']}, {meta['date']}, commit {meta['commit']}\n\n")
        f.write(table(results))
    heatmap(results, os.path.join(out_root, "heatmap.png"))


def _commit():
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def split_grid(grid, nominal):
    """The values of `grid` inside (nominal=True) or outside the nominal range, per axis."""
    out = {k: tuple(v for v in vs if AXES[k].is_nominal(v) == nominal) for k, vs in grid.items()}
    return {k: vs for k, vs in out.items() if vs}


def parse_grid(items):
    """['mass_scale=0.85,1.15', 'friction=0.4'] -> {axis: values}; 'moderate' / 'full' presets,
    'moderate-nominal' / 'moderate-extreme': its nominal-range / extreme values only."""
    grid = {}
    for it in items:
        if it in ("moderate-nominal", "moderate-extreme"):
            grid.update(split_grid(MODERATE, it.endswith("nominal")))
        elif it == "moderate":
            grid.update(MODERATE)
        elif it == "full":
            grid.update({a.name: a.values for a in AXES.values()})
        else:
            name, _, vals = it.partition("=")
            if name not in AXES or not vals:
                raise argparse.ArgumentTypeError(f"grid {it!r}: expected AXIS=v1,v2 with AXIS one of {', '.join(AXES)}")
            try:
                grid[name] = tuple(float(v) for v in vals.split(","))
            except ValueError:
                raise argparse.ArgumentTypeError(f"grid {it!r}: values must be numbers") from None
    return grid


def build_parser():
    ap = argparse.ArgumentParser(prog="harness/robustness", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default="flat", choices=sorted(SCENARIOS))
    ap.add_argument("--gains", action="append", default=[],
                    help=f"gain preset ({', '.join(PRESETS)}), PRESET:k_xi=100,cop_hold=true, or overrides of the "
                         "daemon's default k_x=30,...; repeatable (default: robust, paper)")
    ap.add_argument("--estimator", action="append", default=[], help="estimator mode (kinematic_inertial, ground_truth); repeatable (default: both)")
    ap.add_argument("--sensors", action="append", default=[], choices=("realistic", "ideal"),
                    help="plant sensor mode; repeatable (default realistic: harness/plant.toml)")
    ap.add_argument("--grid", action="append", default=[],
                    help="AXIS=v1,v2, 'moderate' (default), 'moderate-nominal', 'moderate-extreme' or 'full'; repeatable. Axes: " + ", ".join(AXES))
    ap.add_argument("--no-nominal", action="store_true", help="leave out the unperturbed case")
    ap.add_argument("--seed", type=int, default=0, help="plant seed (sensor noise, CoM-offset directions)")
    ap.add_argument("--engine", action="append", default=[], choices=sorted(ENGINES),
                    help=f"the plant's physics engine; repeatable: the cases on each (default {DEFAULT_ENGINE})")
    ap.add_argument("--jobs", type=int, help="parallel cases (default: the number of cores)")
    ap.add_argument("--ray", metavar="ADDRESS", help="run the cases as Ray tasks: a cluster address, 'auto', or 'local' (a one-node Ray started here)")
    ap.add_argument("--timeout", type=float, default=300.0, help="wall seconds per case before it is a timeout")
    ap.add_argument("--out", default=OUT, help="output folder (default out/robustness)")
    ap.add_argument("--no-build", action="store_true", help="use target/release/dcmwalkd as it is")
    ap.add_argument("--merge", nargs="+", metavar="RESULTS_JSON",
                    help="run nothing: write the outputs of these results.json files together")
    ap.add_argument("--disturbance", action="store_true",
                    help="the disturbance matrix instead (pushes per direction and phase, unplanned terrain; "
                         "dcmwalk_harness/disturbance.py): out/disturbance/")
    from . import disturbance

    disturbance.add_arguments(ap)
    return ap


def merge(paths, out_root):
    """One table / JSON / heat map from several runs' results.json (later runs win per cell)."""
    rows, metas = {}, []
    for path in paths:
        with open(path) as f:
            d = json.load(f)
        metas.append(d["meta"])
        for r in d["results"]:
            if applies(r.get("axis", r["perturbation"].split("=")[0]), r.get("sensors", "realistic")):
                rows[(r["perturbation"], r["config"])] = r
    meta = dict(metas[0], runs=metas, date=", ".join(dict.fromkeys(m["date"] for m in metas)),
                commit=", ".join(dict.fromkeys(m["commit"] for m in metas)))
    results = list(rows.values())
    write_outputs(results, out_root, meta)
    return results


def main(argv=None):
    a = build_parser().parse_args(argv)
    if a.disturbance:
        from . import disturbance

        a.out = disturbance.OUT if a.out == OUT else a.out
        a.estimator = (a.estimator or ["kinematic_inertial"])[0]
        return disturbance.run(a)
    if a.merge:
        print(table(merge(a.merge, a.out)))
        return 0
    try:
        presets = [parse_preset(g) for g in (a.gains or ["robust", "paper"])]
        grid = parse_grid(a.grid or ["moderate"])
    except argparse.ArgumentTypeError as e:
        print(f"harness/robustness: {e}", file=sys.stderr)
        return 2
    if not a.no_build:
        W.build_binaries(quiet=True)
    cases = make_cases(a.scenario, grid, presets, a.estimator or list(ESTIMATORS), a.seed, a.timeout,
                       nominal=not a.no_nominal, sensors=a.sensors or ["realistic"],
                       engines=a.engine or [DEFAULT_ENGINE])
    t0 = time.monotonic()
    try:
        results = run_cases(cases, a.out, a.jobs, a.ray)
    except RuntimeError as e:
        print(f"harness/robustness: {e}", file=sys.stderr)
        return 2
    meta = {"scenario": a.scenario, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "commit": _commit(), "grid": grid, "presets": dict(presets), "seed": a.seed,
            "engines": a.engine or [DEFAULT_ENGINE],
            "wall_s": time.monotonic() - t0, "pass_rule": f"no fall, every planned step, no supervisor fault, "
                                                          f"final DCM error < {FINAL_DCM_ERROR_MAX_M * 1e3:g} mm"}
    write_outputs(results, a.out, meta)
    print(table(results))
    print(f"wrote {os.path.relpath(a.out, os.getcwd())}/ (results.md, results.json, heatmap.png)")
    return 0 if all(r["status"] == "pass" for r in results if r["nominal_range"]) else 1


if __name__ == "__main__":
    sys.exit(main())
