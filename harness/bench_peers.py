#!/usr/bin/env python3
"""Peer benchmarks beside the Rust ones: Pinocchio C++ kernels and a TSID-style QP controller.

Subcommands (each idempotent; run from anywhere, paths are relative to the repository root):
  gen-states   seeded random states → out/bench/states.json (read by the peers and the Rust benches)
  build        install harness/requirements.txt into the venv (if needed), compile benches/peers/
  pin-kernels  Pinocchio C++ kernel timings → out/bench/pinocchio_kernels.json
  qp           QP whole-body controller timings (C++, plus the Python reference) → out/bench/qp_wbc.json
  pin-robots   Pinocchio C++ rigid-body sequence per robot description (models/*.toml)
               → out/bench/pinocchio_robots.json (beside dcmwalk-bench-robots' robots.json)
  all          gen-states, build, pin-kernels, qp in order
The venv is $VIRTUAL_ENV, else the running interpreter's. Exit status is non-zero only when
nothing could be measured (a missing dependency, a failed build or run).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "harness"))

try:
    from dcmwalk_harness import bench_states, robot  # noqa: E402
except ModuleNotFoundError as _e:
    print(f"bench_peers: cannot measure: missing Python package {_e.name} "
          "(run with the venv's Python, harness/requirements.txt)", file=sys.stderr)
    sys.exit(2)

OUT = ROOT / "out" / "bench"
STATES = OUT / "states.json"
URDF = ROOT / "models" / "hoap2.urdf"
BIN = OUT / "peers-bin"
REQ_BENCH = ROOT / "harness" / "requirements.txt"
KERNEL_REPS, QP_REPS, PY_REPS, ROBOT_REPS = 50000, 20000, 1000, 20000


class CannotMeasure(RuntimeError):
    """A dependency or a build step is missing: nothing was measured."""


def venv_python() -> str:
    """Python of $VIRTUAL_ENV if set, else the running interpreter."""
    venv = os.environ.get("VIRTUAL_ENV")
    if venv and (Path(venv) / "bin" / "python").exists():
        return str(Path(venv) / "bin" / "python")
    return sys.executable


def pinned(req: Path) -> list[tuple[str, str]]:
    """(name, version) pairs of the `name==version` lines of a requirements file."""
    out = []
    for line in req.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, ver = line.split("==", 1)
            out.append((name.strip(), ver.strip()))
    return out


def ensure_requirements(py: str) -> None:
    """pip-install harness/requirements.txt into `py`'s environment unless already satisfied."""
    check = (
        "import importlib.metadata as m, sys\n"
        "bad = []\n"
        "for n, v in %r:\n"
        "    try:\n"
        "        ok = m.version(n) == v\n"
        "    except m.PackageNotFoundError:\n"
        "        ok = False\n"
        "    bad += [] if ok else [n]\n"
        "sys.exit(1 if bad else 0)\n" % (pinned(REQ_BENCH),)
    )
    if subprocess.run([py, "-c", check]).returncode == 0:
        return
    print(f"== pip install -r {REQ_BENCH.relative_to(ROOT)} into {py}")
    r = subprocess.run([py, "-m", "pip", "install", "-q", "-r", str(REQ_BENCH)])
    if r.returncode != 0:
        raise CannotMeasure(f"pip install -r {REQ_BENCH} failed (exit {r.returncode})")


def cmd_gen_states(args) -> None:
    doc = bench_states.generate_states(URDF, args.count, args.seed)
    out = Path(args.out)
    if out.exists():
        try:
            if json.loads(out.read_text()) == json.loads(json.dumps(doc)):
                print(f"{out}: up to date ({args.count} states, seed {args.seed})")
                return
        except ValueError:
            pass
    bench_states.write_states(out, doc)
    print(f"wrote {out} ({args.count} states, seed {args.seed})")


def ensure_states() -> None:
    if not STATES.exists():
        cmd_gen_states(argparse.Namespace(count=bench_states.DEFAULT_COUNT, seed=bench_states.DEFAULT_SEED, out=str(STATES)))


def cmd_build(args) -> None:
    py = venv_python()
    cxx = os.environ.get("CXX", "g++")
    if shutil.which(cxx) is None:
        raise CannotMeasure(f"no C++ compiler ({cxx}) on PATH")
    ensure_requirements(py)
    env = dict(os.environ, PYTHON=py)
    cmd = [str(ROOT / "benches" / "peers" / "build.sh")] + (["--force"] if getattr(args, "force", False) else [])
    r = subprocess.run(cmd, env=env, cwd=ROOT)
    if r.returncode != 0:
        raise CannotMeasure(f"benches/peers/build.sh failed (exit {r.returncode})")


def run_binary(name: str, extra: list[str]) -> None:
    exe = BIN / name
    if not exe.exists():
        raise CannotMeasure(f"{exe} missing (run: harness/bench_peers.py build)")
    rel = lambda p: str(Path(p).resolve().relative_to(ROOT))  # noqa: E731 - recorded in the JSON
    r = subprocess.run([str(exe), "--states", rel(STATES), "--model", rel(URDF)] + extra, cwd=ROOT)
    if r.returncode != 0:
        raise CannotMeasure(f"{name} failed (exit {r.returncode})")


def cmd_pin_kernels(args) -> None:
    ensure_states()
    cmd_build(args)
    run_binary("pin_kernels", ["--out", str(OUT / "pinocchio_kernels.json"), "--reps", str(args.reps)])
    print(f"(figures in ns per call in {OUT / 'pinocchio_kernels.json'})")


ROBOTS = ("hoap2",) + robot.OTHER_ROBOTS


def robot_spec_line(name: str) -> str:
    """One line of pin_robots' spec file: NAME URDF, then per foot FRAME PARENT X Y Z (PARENT "-" when
    the URDF has the frame; else the description's `[[extra_frames]]` entry)."""
    path = robot.description_path(name)
    desc = robot.load(path)
    extra = {f["name"]: f for f in desc.get("extra_frames", [])}
    fields = [name, robot.urdf_path(path)]
    for foot in desc["end_effectors"]["feet"]:
        f = extra.get(foot)
        if f is None:
            fields += [foot, "-", "0", "0", "0"]
            continue
        if any(a != 0.0 for a in f["rpy_deg"]):
            raise CannotMeasure(f"{path}: extra frame {foot}: rpy_deg {f['rpy_deg']} not supported by pin_robots "
                                "(only translations)")
        fields += [foot, f["parent"]] + [repr(float(x)) for x in f["xyz_m"]]
    if any(" " in x for x in fields):
        raise CannotMeasure(f"{path}: a path or name with a space: {fields}")
    return " ".join(fields)


def cmd_pin_robots(args) -> None:
    cmd_build(args)
    lines, skipped = [], []
    for name in args.robots:
        try:
            lines.append(robot_spec_line(name))
        except FileNotFoundError as e:  # example-robot-data not installed: the others still run
            skipped.append(f"{name}: {e}")
    for s in skipped:
        print(f"pin-robots: skipped {s}", file=sys.stderr)
    if not lines:
        raise CannotMeasure("no robot description could be resolved")
    spec = OUT / "pin_robots_spec.txt"
    spec.parent.mkdir(parents=True, exist_ok=True)
    spec.write_text("\n".join(lines) + "\n")
    exe = BIN / "pin_robots"
    if not exe.exists():
        raise CannotMeasure(f"{exe} missing (run: harness/bench_peers.py build)")
    out = OUT / "pinocchio_robots.json"
    r = subprocess.run([str(exe), "--spec", str(spec), "--out", str(out), "--reps", str(args.reps)], cwd=ROOT)
    if r.returncode != 0:
        raise CannotMeasure(f"pin_robots failed (exit {r.returncode})")


def stats_ns(name: str, ns: list[float]) -> dict:
    import numpy as np

    a = np.sort(np.asarray(ns, dtype=float))
    pick = lambda p: float(a[min(len(a) - 1, int(np.ceil(p * len(a))) - 1)])  # noqa: E731
    return {
        "name": name,
        "samples": len(a),
        "median_ns": pick(0.5),
        "p99_ns": pick(0.99),
        "mean_ns": float(a.mean()),
        "min_ns": float(a[0]),
        "max_ns": float(a[-1]),
    }


def python_qp_figures(reps: int) -> dict:
    """Times the Python reference (pin + proxsuite bindings) per tick; the call overhead is the
    wall time of init + solve minus ProxSuite's own setup_time + solve_time."""
    import numpy as np
    import pinocchio as pin
    import proxsuite

    from dcmwalk_harness import bench_qp

    doc = bench_states.read_states(STATES)
    model = pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())
    data = model.createData()
    states = [(np.array(s["pin_q"]), np.array(s["pin_v"])) for s in doc["states"]]
    out = {}
    for single in (False, True):
        mode = "single_support" if single else "double_support"
        solver = None
        t_setup, t_solve, t_inner, t_total, worst, unsolved = [], [], [], [], {}, 0
        for k in range(reps + 10):
            q, v = states[k % len(states)]
            t0 = time.perf_counter_ns()
            qp = bench_qp.build_qp(model, data, q, v, doc["pin_joint_names"], single)
            t1 = time.perf_counter_ns()
            if solver is None:
                n, ne, ni = qp.h_mat.shape[0], qp.a_eq.shape[0], qp.c_in.shape[0]
                solver = bench_qp.new_solver(n, ne, ni)
                solver.settings.compute_timings = True
            x, solver = bench_qp.solve_qp(qp, solver)
            t2 = time.perf_counter_ns()
            if k < 10:
                continue
            t_setup.append(t1 - t0)
            t_solve.append(t2 - t1)
            t_inner.append(1e3 * (solver.results.info.setup_time + solver.results.info.solve_time))
            t_total.append(t2 - t0)
            unsolved += solver.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
            for key, val in bench_qp.residuals(qp, x).items():
                worst[key] = max(worst.get(key, 0.0), val)
        overhead = [a - b for a, b in zip(t_solve, t_inner)]
        out[mode] = {
            "rbd_and_setup": stats_ns("python: pinocchio terms + assemble QP", t_setup),
            "solve": stats_ns("python: proxsuite init+solve (wall)", t_solve),
            "solve_inside_proxsuite": stats_ns("proxsuite setup_time+solve_time", t_inner),
            "python_call_overhead": stats_ns("python call overhead of init+solve", overhead),
            "total": stats_ns("python: total per tick", t_total),
            "max_residuals": worst,
            "unsolved": int(unsolved),
        }
    return out


def cmd_qp(args) -> None:
    ensure_states()
    cmd_build(args)
    out = OUT / "qp_wbc.json"
    run_binary("qp_wbc", ["--out", str(out), "--reps", str(args.reps)])
    try:
        py = python_qp_figures(args.py_reps)
    except Exception as e:  # noqa: BLE001 - the C++ figures stand without the Python reference
        print(f"python reference skipped: {type(e).__name__}: {e}", file=sys.stderr)
        return
    doc = json.loads(out.read_text())
    doc["python_reference"] = py
    out.write_text(json.dumps(doc, indent=1))
    print(f"Python reference (pin + proxsuite bindings), {args.py_reps} ticks")
    print(f"{'':34s} {'median µs':>10s} {'p99 µs':>10s}")
    for mode, figs in py.items():
        for key in ("rbd_and_setup", "solve", "solve_inside_proxsuite", "python_call_overhead", "total"):
            s = figs[key]
            print(f"{mode[:6] + ' ' + key:34s} {s['median_ns'] / 1e3:10.3f} {s['p99_ns'] / 1e3:10.3f}")
        r = figs["max_residuals"]
        print(f"{mode}: unsolved {figs['unsolved']}; max residuals: dynamics base rows "
              f"{r['dynamics_base_rows']:.2e}, contact acc {r['contact_acceleration']:.2e}, "
              f"inequality violation {r['inequality_violation']:.2e}")
    print(f"updated {out}")


def cmd_all(args) -> None:
    cmd_gen_states(argparse.Namespace(count=args.count, seed=args.seed, out=str(STATES)))
    cmd_build(argparse.Namespace(force=False))
    cmd_pin_kernels(argparse.Namespace(reps=args.kernel_reps))
    cmd_qp(argparse.Namespace(reps=args.qp_reps, py_reps=args.py_reps))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("gen-states", help="write out/bench/states.json")
    for sp in (g, sub.add_parser("all", help="gen-states, build, pin-kernels, qp")):
        sp.add_argument("--count", type=int, default=bench_states.DEFAULT_COUNT)
        sp.add_argument("--seed", type=int, default=bench_states.DEFAULT_SEED)
    g.add_argument("--out", default=str(STATES))
    sub.add_parser("build", help="install bench requirements, compile benches/peers").add_argument("--force", action="store_true")
    sub.add_parser("pin-kernels", help="Pinocchio C++ kernel timings")
    sub.add_parser("qp", help="QP whole-body controller timings")
    pr = sub.add_parser("pin-robots", help="Pinocchio C++ rigid-body sequence per robot description")
    pr.add_argument("--reps", type=int, default=ROBOT_REPS)
    pr.add_argument("--robots", nargs="+", default=list(ROBOTS), help="description names (models/NAME.toml)")
    sub.choices["pin-kernels"].add_argument("--reps", type=int, default=KERNEL_REPS)
    sub.choices["qp"].add_argument("--reps", type=int, default=QP_REPS)
    sub.choices["qp"].add_argument("--py-reps", type=int, default=PY_REPS)
    sub.choices["all"].add_argument("--kernel-reps", type=int, default=KERNEL_REPS)
    sub.choices["all"].add_argument("--qp-reps", type=int, default=QP_REPS)
    sub.choices["all"].add_argument("--py-reps", type=int, default=PY_REPS)
    args = p.parse_args(argv)
    handlers = {"gen-states": cmd_gen_states, "build": cmd_build, "pin-kernels": cmd_pin_kernels, "qp": cmd_qp, "pin-robots": cmd_pin_robots,
                "all": cmd_all}
    try:
        handlers[args.cmd](args)
    except CannotMeasure as e:
        print(f"bench_peers: cannot measure: {e}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as e:
        print(f"bench_peers: cannot measure: missing Python package {e.name} (install harness/requirements.txt)", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
