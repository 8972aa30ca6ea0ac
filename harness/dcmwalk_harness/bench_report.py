"""One Markdown report of every benchmark of `harness/bench` (docs/bench.md is a copy).

Subcommands:
  env     machine and versions → out/bench/env.json (CPU model, cores, kernel, rustc, Pinocchio,
          ProxSuite, iceoryx2)
  render  out/bench/*.json + the IPC benchmark's text → out/bench/REPORT.md

Inputs (all in the bench directory; any may be missing: its section then says "not measured"):
  env.json, tick_latency.json and rust_kernels.json (src/bin/dcmwalk-bench/),
  pinocchio_kernels.json and qp_wbc.json (benches/peers/README.md), ipc.txt (stdout of
  dcmwalk-ipc-bench), lockstep_<wait>.json (plant --summary) with lockstep_<wait>_dcmwalkd.txt
  (dcmwalkd's stdout, its `SUMMARY {json}` line).
Ratios are peer ÷ dcmwalk of the medians: > 1 means dcmwalk is faster.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
NM = "not measured"


# ---------------------------------------------------------------- inputs


def load_json(path: Path):
    """Parsed JSON of `path`, or None when missing or unreadable."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def summary_line(text: str | None):
    """The JSON of the last `SUMMARY {...}` line of a process's stdout, or None."""
    if not text:
        return None
    for line in reversed(text.splitlines()):
        if line.startswith("SUMMARY "):
            try:
                return json.loads(line[len("SUMMARY "):])
            except ValueError:
                return None
    return None


_RT = re.compile(
    r"^(?P<label>\S+->\S+ \S+)\s+n\s+(?P<n>\d+)\s+p50\s+(?P<p50>[\d.]+)\s+p99\s+(?P<p99>[\d.]+)\s+"
    r"p99\.9\s+(?P<p999>[\d.]+)\s+p99\.99\s+(?P<p9999>[\d.]+)\s+max\s+(?P<max>[\d.]+)")
_LOCK = re.compile(r"^lockstep plant\+echo (?P<mode>\S+)\s+ticks (?P<ticks>\S+)\s+answered (?P<answered>\S+)\s+"
                   r"(?P<rate>\S+) ticks/s")


def parse_ipc(text: str | None) -> dict:
    """Round-trip rows {label, n, p50, p99, p999, p9999, max} (µs) and lockstep rows of the
    dcmwalk-ipc-bench output."""
    out = {"round_trips": [], "lockstep": [], "header": None}
    for line in (text or "").splitlines():
        line = line.strip()
        if line.startswith("round trip"):
            out["header"] = line
        m = _RT.match(line)
        if m:
            row = {k: float(v) for k, v in m.groupdict().items() if k != "label"}
            row["label"], row["n"] = m["label"], int(m["n"])
            out["round_trips"].append(row)
        m = _LOCK.match(line)
        if m:
            out["lockstep"].append(dict(m.groupdict()))
    return out


# ---------------------------------------------------------------- numbers


def us(stats, key="median_ns"):
    """µs of a stats object's field (ns), or None."""
    if not isinstance(stats, dict) or stats.get(key) is None:
        return None
    return float(stats[key]) / 1e3


def ratio(peer, ours):
    """peer ÷ ours (None when either is missing or ours is not positive)."""
    if peer is None or ours is None or ours <= 0:
        return None
    return peer / ours


def _num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def fmt(x, nd=2):
    return NM if x is None else f"{x:.{nd}f}"


def fmt_ratio(r):
    return NM if r is None else f"{r:.2f}"


def table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out


def pin_rows(pin_doc) -> dict:
    """Pinocchio kernel stats by name."""
    if not pin_doc:
        return {}
    return {k.get("name"): k for k in pin_doc.get("kernels", [])}


def kernel_rows(rust_doc, pin_doc) -> list[dict]:
    """Per kernel: our medians (alone, from the state), p99, the Pinocchio row and the ratio
    Pinocchio ÷ dcmwalk of the medians (from the state: both start from (q, v))."""
    pins = pin_rows(pin_doc)
    out = []
    for k in (rust_doc or {}).get("kernels", []):
        p = pins.get(k.get("peer"))
        ours = us(k.get("from_state"))
        theirs = us(p)
        out.append({
            "name": k.get("name"), "peer": k.get("peer"), "note": k.get("note", ""),
            "alone_us": us(k.get("alone")), "ours_us": ours, "ours_p99_us": us(k.get("from_state"), "p99_ns"),
            "pin_us": theirs, "pin_p99_us": us(p, "p99_ns"), "ratio": ratio(theirs, ours),
        })
    return out


# The rigid-body work of one controller tick (src/controller.rs `tick_timed`): kinematics, the two
# sole frames' Jacobian and bias, centroidal (its own subtree inertias: the tick runs no CRBA),
# RNEA; no CRBA, no NLE. (kernel, field, factor): the 4-frame rows count twice the tick's frames.
TICK_SET_OURS = (("kinematics", "from_state", 1.0), ("centroidal", "alone", 1.0),
                 ("frame_jacobian x4", "alone", 0.5), ("frame_bias_acceleration x4", "alone", 0.5),
                 ("rnea", "alone", 1.0))
# Pinocchio calls for the same outputs, each from (q, v) as a user writes them, without the two
# frame Jacobians (no row times them alone): a lower bound of Pinocchio's time for the set.
TICK_SET_PIN = ("fk_qva", "dccrba", "rnea")


def tick_set_row(rust_doc, pin_doc) -> dict:
    """The tick's rigid-body set as a sum of per-kernel medians (µs; not timed as one sequence):
    ours, Pinocchio's lower bound and the ratio (a lower bound too); None where a row is missing."""
    ours_k = {k.get("name"): k for k in (rust_doc or {}).get("kernels", [])}
    parts = [us(ours_k.get(name, {}).get(field)) for name, field, _ in TICK_SET_OURS]
    ours = None if None in parts else sum(f * x for (_, _, f), x in zip(TICK_SET_OURS, parts))
    pins = pin_rows(pin_doc)
    pin_parts = [us(pins.get(name)) for name in TICK_SET_PIN]
    theirs = None if None in pin_parts else sum(pin_parts)
    return {"ours_us": ours, "pin_lower_us": theirs, "ratio_lower": ratio(theirs, ours)}


QP_MODES = ("double_support", "single_support")
STAGE_ORDER = ("dynamics", "plan", "momentum", "distribution", "ik", "torque")


def pipeline_rows(tick_doc, qp_doc) -> list[dict]:
    """Per support mode: our full tick (replay) against the QP controller's total per tick
    (Pinocchio terms + set-up + solve) and against set-up + solve (sum of the medians)."""
    out = []
    for mode in QP_MODES:
        t = ((tick_doc or {}).get("tick") or {}).get(mode)
        q = ((qp_doc or {}).get("modes") or {}).get(mode) or {}
        ours, total = us(t), us(q.get("total"))
        s, v = us(q.get("setup")), us(q.get("solve"))
        setup_solve = None if s is None or v is None else s + v
        py = (((qp_doc or {}).get("python_reference") or {}).get(mode) or {}).get("total")
        out.append({
            "mode": mode, "ours_us": ours, "ours_p99_us": us(t, "p99_ns"),
            "qp_total_us": total, "qp_total_p99_us": us(q.get("total"), "p99_ns"),
            "qp_rbd_us": us(q.get("rbd")), "qp_setup_us": s, "qp_solve_us": v,
            "qp_setup_solve_us": setup_solve, "qp_py_total_us": us(py),
            "ratio_total": ratio(total, ours), "ratio_setup_solve": ratio(setup_solve, ours),
            "ratio_py_total": ratio(us(py), ours), "unsolved": q.get("unsolved"),
            "iterations": (q.get("iterations") or {}).get("median"),
        })
    return out


# ---------------------------------------------------------------- sections


def section_env(env, pin=None) -> list[str]:
    lines = ["## Machine and versions", ""]
    if not env:
        return lines + [f"Machine and versions: {NM} (env.json missing).", ""]
    env = dict(env)
    # The versions the Pinocchio binary reports itself win over the Python package metadata.
    env["pinocchio"] = (pin or {}).get("pinocchio_version") or env.get("pinocchio")
    env["eigen"] = (pin or {}).get("eigen_version") or env.get("eigen")
    keys = [("CPU", "cpu_model"), ("cores (online)", "cores"), ("kernel", "kernel"), ("rustc", "rustc"),
            ("Pinocchio (C++ via the pin wheel)", "pinocchio"), ("Eigen", "eigen"), ("ProxSuite", "proxsuite"),
            ("iceoryx2 (Rust crate)", "iceoryx2_rust"), ("iceoryx2 (Python)", "iceoryx2_python"),
            ("Python", "python"), ("pybullet", "pybullet"), ("load average at start", "loadavg")]
    rows = [[label, env.get(k) if env.get(k) not in (None, "") else NM] for label, k in keys]
    return lines + table(["", ""], rows) + [""]


def section_tick_native(tick, native) -> list[str]:
    """The same replay built with `-C target-cpu=native` (`tick_latency_native.json`, when
    harness/bench could build it), beside the portable build's p50."""
    if not native:
        return []
    rows = []
    for key, label in [("all", "all ticks"), ("double_support", "double support"), ("single_support", "single support")]:
        a, b = us((tick.get("tick") or {}).get(key)), us((native.get("tick") or {}).get(key))
        rows.append([label, fmt(a), fmt(b), fmt(None if a is None or b is None else 100 * (b - a) / a, 1)])
    return [f"The same replay built with `RUSTFLAGS=\"-C target-cpu=native\"` (this CPU's vector units; the "
            f"same outputs, not the default build: docs/bench.md \"Session 5\"), {native.get('ticks')} ticks, p50 µs:",
            ""] + table(["tick", "portable", "native", "change %"], rows) + [""]


def section_tick(tick, native=None) -> list[str]:
    lines = ["## 1. Tick latency (replay of recorded walks)", ""]
    if not tick:
        return lines + [f"Tick latency: {NM} (tick_latency.json missing).", ""]
    def walked(r):
        if r.get("steps") is None:
            return ""
        done = "plan finished" if r.get("plan_finished") else "plan NOT finished"
        return f", {r['steps']} steps, {done}, max DCM error {fmt(1e3 * r.get('dcm_error_max_m', float('nan')), 3)} mm"

    rec = ", ".join(f"{r['name']} {r['ticks']} ticks ({r['double_support']} double / {r['single_support']} single "
                    f"support{walked(r)})" for r in tick.get("recorded", []))
    pin = tick.get("pinning") or {}
    clk = tick.get("clock") or {}
    where = f"pinned to CPU {pin['cpu']}" if pin.get("cpu") is not None else f"not pinned ({pin.get('warning')})"
    lines += [
        f"Recorded in closed loop with the model plant (`dcmwalk::sim::ModelPlant`, whole plan): {rec}. "
        f"Replayed through a fresh controller per pass, {tick.get('ticks')} ticks per variant, {where}. "
        f"One `Instant::now()` (CLOCK_MONOTONIC) before and one after each `tick`; a clock read costs "
        f"{fmt(clk.get('read_overhead_median_ns'), 0)} ns (median of back-to-back pairs; mean "
        f"{fmt(clk.get('read_overhead_mean_ns'), 1)} ns), included in every figure. µs:",
        "",
    ]
    rows = []
    labels = [("all", "all ticks"), ("double_support", "double support"), ("single_support", "single support"),
              ("flat", "flat walk"), ("stairs", "stairs")]
    for key, label in labels:
        s = (tick.get("tick") or {}).get(key)
        rows.append([label, s.get("samples") if s else NM] + [fmt(us(s, f)) for f in
                    ("median_ns", "p99_ns", "p999_ns", "p9999_ns", "max_ns")])
    est = (tick.get("tick_estimated") or {}).get("all")
    if est:
        rows.append(["estimator update + tick, all ticks", est.get("samples")] + [fmt(us(est, f)) for f in
                    ("median_ns", "p99_ns", "p999_ns", "p9999_ns", "max_ns")])
    rows += steer_rows(tick.get("steer"))
    lines += table(["tick", "n", "p50", "p99", "p99.9", "p99.99", "max"], rows) + [""]
    lines += steer_note(tick.get("steer"))
    lines += section_tick_native(tick, native)
    stages = tick.get("stages") or {}
    timed = (tick.get("tick_timed_total") or {}).get("all")
    lines += [f"Per stage (`tick_timed` with a monotonic `StageClock`: one clock read at each stage's end, "
              f"so 7 per tick; timed tick total p50 {fmt(us(timed))} µs), all ticks, µs:", ""]
    total = sum(us((stages.get(k) or {}).get("all")) or 0.0 for k in stages)
    rows = []
    order = [k for k in STAGE_ORDER if k in stages] + [k for k in stages if k not in STAGE_ORDER]
    for name in order:
        s = stages[name]
        a = s.get("all")
        share = None if not total or us(a) is None else 100 * us(a) / total
        rows.append([name, fmt(us(a)), fmt(us(s.get("double_support"))), fmt(us(s.get("single_support"))),
                     fmt(us(a, "p99_ns")), fmt(us(a, "p999_ns")), fmt(us(a, "max_ns")), fmt(share, 0)])
    lines += table(["stage", "p50", "p50 double", "p50 single", "p99", "p99.9", "max", "% of Σ p50"], rows) + [""]
    return lines + section_pairs(tick)


STEER_ROWS = [("plain", "runtime step, no command (steered walks)"),
              ("receipt", "steer tick: a step command taken"),
              ("swap", "steer tick: a plan swapped in")]


def steer_rows(steer) -> list[list[str]]:
    """The steer-tick rows of the tick table (`tick_latency.json` `steer`: `Runtime::step` in
    closed loop with step commands, each tick its fastest of the repeats); `not measured` rows
    when the file has none (an older binary)."""
    rows = []
    for key, label in STEER_ROWS:
        s = (steer or {}).get(key)
        rows.append([label, s.get("samples") if s else NM] + [fmt(us(s, f)) if s else NM for f in
                    ("median_ns", "p99_ns", "p999_ns", "p9999_ns", "max_ns")])
    return rows


def steer_note(steer) -> list[str]:
    """What the steer rows are, and their worst tick."""
    if not steer:
        return [f"Steer ticks: {NM} (no `steer` in tick_latency.json).", ""]
    w = steer.get("worst") or {}
    runs = ", ".join(f"{s.get('name')} ({s.get('commands')} commands, {s.get('refused')} refused, "
                     f"{s.get('swaps')} swaps)" for s in steer.get("schedules") or [])
    worst = (f"the worst steer tick: {fmt(us(w, 'ns'))} µs, a {w.get('kind')} of the {w.get('schedule')} "
             f"schedule at t = {fmt(_num(w.get('t')), 3)} s" if w else "no steer tick")
    return [f"Steer rows: the library runtime's `Runtime::step` (supervisor, ground-truth state, at most one "
            f"step command per tick, controller: the daemon's tick without its IPC) in closed loop with the "
            f"model plant over the flat walk with step commands — {runs}; each tick its fastest of "
            f"{steer.get('repeats')} runs. A *command taken* validates it and builds its re-plan in that tick; "
            f"a *swap* is a tick whose plan changed (a pending plan swapped in; the velocity mode plans its "
            f"next footsteps there). {worst[0].upper() + worst[1:]}.", ""]


def section_pairs(tick) -> list[str]:
    """The paired, interleaved comparisons of `dcmwalk-bench tick` (`pairs`), when present."""
    pairs = tick.get("pairs") or []
    if not pairs:
        return []
    p0 = pairs[0]
    lines = [f"Paired comparisons in the same process (docs/bench.md \"How each figure is taken\"): variants A and "
             f"B in alternating blocks of {p0.get('block_len')} calls (A first in even blocks, B first in odd ones), "
             f"{p0.get('blocks')} blocks each; each block reduced to its median; *B − A* is the median of the "
             f"per-block differences with its distribution-free 95 % interval (order statistics of the binomial), "
             f"A and B the medians of the block medians. µs:", ""]
    def u(x):
        x = _num(x)
        return None if x is None else x / 1e3

    rows = []
    for p in pairs:
        lo, hi = (list(p.get("diff_ci95_ns") or []) + [None, None])[:2]
        rows.append([str(p.get("name")), fmt(u(p.get("diff_median_ns")), 3), f"{fmt(u(lo), 3)} … {fmt(u(hi), 3)}",
                     fmt(u(p.get("a_median_ns")), 3), fmt(u(p.get("b_median_ns")), 3)])
    return lines + table(["A → B", "B − A", "95 % interval", "A", "B"], rows) + [""]


def section_kernels(rust, pin) -> list[str]:
    lines = ["## 2. Rigid-body kernels vs Pinocchio C++ (same URDF, same random states)", ""]
    if not rust and not pin:
        return lines + [f"Kernels: {NM} (rust_kernels.json and pinocchio_kernels.json missing).", ""]
    if not rust:
        lines += [f"dcmwalk kernels: {NM} (rust_kernels.json missing)."]
    if not pin:
        lines += [f"Pinocchio kernels: {NM} (pinocchio_kernels.json missing)."]
    src = rust or pin
    lines += [
        f"{src.get('states', '?')} states of out/bench/states.json, {src.get('reps', '?')} calls per kernel cycling "
        f"through them after {src.get('warmup', '?')} untimed calls, each call between two clock reads "
        f"(dcmwalk timer overhead {fmt(us((rust or {}).get('timer_overhead'), 'median_ns'), 3)} µs, Pinocchio "
        f"{fmt(us(pin_rows(pin).get('timer_overhead')), 3)} µs, included). Pinocchio "
        f"{(pin or {}).get('pinocchio_version', NM)}, Eigen {(pin or {}).get('eigen_version', NM)}, no -march=native "
        "(the wheel's ABI). *alone*: our kernel after an untimed `kinematics` of the same state; *from (q, v)*: "
        "`kinematics` + the kernel, the work Pinocchio's call does from (q, v). Ratio = Pinocchio ÷ dcmwalk "
        "(from (q, v)), medians: > 1 means dcmwalk is faster. µs:",
        "",
    ]
    rows = []
    for r in kernel_rows(rust, pin):
        rows.append([r["name"], fmt(r["alone_us"], 3) if r["alone_us"] is not None else "—",
                     f"{fmt(r['ours_us'], 3)} / {fmt(r['ours_p99_us'], 3)}", f"`{r['peer']}`",
                     f"{fmt(r['pin_us'], 3)} / {fmt(r['pin_p99_us'], 3)}", fmt_ratio(r["ratio"]), r["note"]])
    if not rust and pin:
        for name, p in pin_rows(pin).items():
            rows.append([NM, "—", NM, f"`{name}`", f"{fmt(us(p), 3)} / {fmt(us(p, 'p99_ns'), 3)}", NM, ""])
    lines += table(["dcmwalk kernel", "alone p50", "from (q, v) p50 / p99", "Pinocchio", "Pinocchio p50 / p99",
                    "ratio", "what differs"], rows)
    lines += ["", "No ratio is given for *alone*: every Pinocchio call includes its own forward pass, so our "
              "kernel without `kinematics` has no Pinocchio counterpart.", ""]
    t = tick_set_row(rust, pin)
    lines += [
        "The per-tick sequence above is the full set (CRBA and NLE included). The tick itself runs less: "
        "kinematics, the two soles' Jacobian and bias, centroidal (with its own subtree inertias), RNEA. Its "
        "figure is a sum of the medians above (kinematics from (q, v); centroidal and RNEA alone; half of the "
        "4-frame rows), not timed as one sequence; Pinocchio's is fk_qva + dccrba + rnea, each from (q, v), "
        "without the two frame Jacobians, so it and the ratio are lower bounds. µs:",
        "",
    ]
    lines += table(["rigid-body set", "dcmwalk p50", "Pinocchio p50", "ratio"], [
        ["the tick's (sum of per-kernel medians)", fmt(t["ours_us"], 3),
         "≥ " + fmt(t["pin_lower_us"], 3) if t["pin_lower_us"] is not None else NM,
         "≥ " + f"{math.floor(t['ratio_lower'] * 100) / 100:.2f}" if t["ratio_lower"] is not None else NM],
    ])
    lines += [""]
    return lines


def section_pipeline(tick, qp) -> list[str]:
    lines = ["## 3. Whole pipeline vs a QP whole-body controller", ""]
    if not tick and not qp:
        return lines + [f"Pipeline comparison: {NM} (tick_latency.json and qp_wbc.json missing).", ""]
    if not tick:
        lines += [f"dcmwalk tick: {NM} (tick_latency.json missing)."]
    if not qp:
        lines += [f"QP controller: {NM} (qp_wbc.json missing)."]
    lines += [
        "dcmwalk: the full tick of the replay (rigid-body terms, plan, DCM, distribution, IK, torques) by support "
        "phase of the recorded walks. QP: the TSID-style weighted QP of benches/peers (Pinocchio terms, set-up of "
        "H, g, A, b, C, l, u, ProxSuite dense `init` + `solve`, no warm start) on the random states. "
        "Ratio = QP ÷ dcmwalk of the medians. µs:",
        "",
    ]
    rows = []
    for r in pipeline_rows(tick, qp):
        rows.append([r["mode"].replace("_", " "), f"{fmt(r['ours_us'])} / {fmt(r['ours_p99_us'])}",
                     fmt(r["qp_rbd_us"]), fmt(r["qp_setup_us"]), fmt(r["qp_solve_us"]),
                     f"{fmt(r['qp_total_us'])} / {fmt(r['qp_total_p99_us'])}", fmt_ratio(r["ratio_total"]),
                     fmt_ratio(r["ratio_setup_solve"]), fmt(r["qp_py_total_us"]), fmt_ratio(r["ratio_py_total"]),
                     NM if r["unsolved"] is None else r["unsolved"]])
    lines += table(["support", "dcmwalk tick p50 / p99", "QP rbd p50", "QP set-up p50", "QP solve p50",
                    "QP total p50 / p99", "ratio total", "ratio set-up+solve", "QP Python total p50",
                    "ratio Python", "QP unsolved"], rows) + [""]
    return lines


def section_ipc(ipc_text, lockstep: dict) -> list[str]:
    lines = ["## 4. IPC (iceoryx2) and the lockstep rate with pybullet", ""]
    ipc = parse_ipc(ipc_text)
    if not ipc["round_trips"]:
        lines += [f"IPC round trips: {NM} (ipc.txt missing or without result lines).", ""]
    else:
        lines += [f"`dcmwalk-ipc-bench`: {ipc['header'] or 'round trip sensor → command, same seq'}. "
                  "The pinger plays the plant, the Rust echo the controller. µs:", ""]
        rows = [[r["label"], r["n"], fmt(r["p50"]), fmt(r["p99"]), fmt(r["p999"]), fmt(r["p9999"]), fmt(r["max"])]
                for r in ipc["round_trips"]]
        lines += table(["pinger→echo, wait", "n", "p50", "p99", "p99.9", "p99.99", "max"], rows) + [""]
    if ipc["lockstep"]:
        lines += ["Lockstep, pybullet plant + the benchmark's echo (hold command), from dcmwalk-ipc-bench:", ""]
        lines += table(["wait", "ticks", "answered", "ticks/s"],
                       [[r["mode"], r["ticks"], r["answered"], fmt(_num(r["rate"]), 0)] for r in ipc["lockstep"]]) + [""]
    lines += ["Lockstep, pybullet plant + `dcmwalkd` (the real controller, flat walk, `--no-rt`):", ""]
    rows = []
    for mode, (plant, daemon) in sorted(lockstep.items()):
        comp = (daemon or {}).get("compute") or {}
        wake = (daemon or {}).get("wake") or {}
        rows.append([mode, fmt((plant or {}).get("ticks_per_s"), 0), (plant or {}).get("ticks", NM),
                     (plant or {}).get("answered", NM), fmt((plant or {}).get("max_tilt_deg")),
                     ((plant or {}).get("error") or "none") if plant else NM,
                     fmt(comp.get("p50_us")), fmt(comp.get("p99_us")), fmt(comp.get("max_us")),
                     fmt(wake.get("p50_us")), fmt(wake.get("p99_us"))])
    if not rows:
        rows = [[NM] * 11]
    lines += table(["wait", "ticks/s", "ticks", "answered", "max tilt °", "plant error",
                    "dcmwalkd compute p50 µs", "compute p99", "compute max", "wait for sample p50", "wait p99"],
                   rows)
    lines += ["", "*compute*: dcmwalkd's own histogram of sample received → command sent; *wait for sample*: the "
              "time it waited for each sensor sample (the plant's pybullet step and its IPC), µs.", ""]
    return lines


def robot_rows(doc, pin_doc) -> list[dict]:
    """One dict per robot of robots.json, with Pinocchio's rigid-body sequence (pinocchio_robots.json,
    benches/peers/pin_robots.cpp) and the ratio Pinocchio ÷ ours of the medians (None when a side is missing)."""
    pin = {r.get("robot"): r.get("rbd_sequence") for r in (pin_doc or {}).get("rows", [])}
    out = []
    for r in (doc or {}).get("rows", []):
        seq, peer = r.get("rbd_sequence") or {}, pin.get(r.get("robot")) or {}
        out.append({**r, "pin_sequence": peer or None, "ratio": ratio(us(peer), us(seq))})
    return out


def section_robots(doc, pin_doc=None) -> list[str]:
    """Per-robot rows (dcmwalk-bench-robots, docs/robots.md): tick and rigid-body sequence, beside
    Pinocchio's sequence per robot (benches/peers/pin_robots.cpp)."""
    lines = ["## Per robot (dcmwalk-bench-robots)", ""]
    if not doc:
        return lines + [f"Per-robot rows: {NM} (robots.json missing).", ""]
    lines += [
        "Each robot description's crouch, the paper's flat walk recorded in closed loop with the model plant and "
        "replayed (as section 1); the rigid-body sequence of the dynamics stage (kinematics, CRBA, nonlinear "
        "effects, CoM and its Jacobian, centroidal, the feet's Jacobians and bias accelerations) on seeded random "
        "states; Pinocchio's: the same quantities from its C++ calls (forwardKinematics with velocities, "
        "computeJointJacobians, 2 × getFrameJacobian + getFrameClassicalAcceleration, crba, nonLinearEffects, "
        "jacobianCenterOfMass, dccrba; benches/peers/pin_robots.cpp). Ratio = Pinocchio ÷ ours (> 1: ours faster). µs:",
        "",
    ]
    rows = []
    for r in robot_rows(doc, pin_doc):
        rec = r.get("recorded") or {}
        if "tick" in r:
            done = "finished" if rec.get("plan_finished") else f"NOT finished ({rec.get('stopped')})"
            note = (f"{rec.get('steps')} steps, plan {done}, base travel x "
                    f"{fmt((rec.get('base_travel_m') or [float('nan')])[0], 3)} m")
        else:
            note = f"tick not measured: {r.get('tick_not_measured')}"
        tick = r.get("tick") or {}
        seq = r.get("rbd_sequence") or {}
        pin = r.get("pin_sequence")
        rows.append([r.get("robot", "?"), str(r.get("joints")), fmt(us(tick)), fmt(us(tick, "p99_ns")),
                     fmt(us(seq)), fmt(us(seq, "p99_ns")), fmt(us(pin)), fmt(r["ratio"]), note])
    lines += table(["robot", "joints", "tick p50", "tick p99", "rbd sequence p50", "rbd sequence p99",
                    "Pinocchio sequence p50", "ratio", "walk"], rows)
    return lines + [""]


def missing(bench: Path) -> list[str]:
    want = ["env.json", "tick_latency.json", "rust_kernels.json", "pinocchio_kernels.json", "qp_wbc.json", "ipc.txt"]
    out = [f for f in want if not (bench / f).exists()]
    if not list(bench.glob("lockstep_*.json")):
        out.append("lockstep_<wait>.json")
    return out


def section_g1bridge(rows) -> list[str]:
    """The G1 bridge's state → command latency (dcmwalk_harness/unitree/bench.py)."""
    lines = ["G1 bridge (`dcmwalk-g1bridge`, docs/g1-bridge.md): robot double at 500 Hz over DDS on lo, "
             "lowstate received → lowcmd sent for the command answering it, µs:", ""]
    body = [[r["controller"], r["n"], fmt(r["p50_us"]), fmt(r["p99_us"]), fmt(r["max_us"])] for r in rows or []]
    return lines + table(["controller", "n", "p50", "p99", "max"], body or [[NM] * 5]) + [""]


def read_lockstep(bench: Path) -> dict:
    out = {}
    for p in sorted(bench.glob("lockstep_*.json")):
        mode = p.stem[len("lockstep_"):]
        d = bench / f"lockstep_{mode}_dcmwalkd.txt"
        out[mode] = (load_json(p), summary_line(d.read_text() if d.exists() else None))
    return out


def render(bench: Path) -> str:
    bench = Path(bench)
    env = load_json(bench / "env.json")
    tick = load_json(bench / "tick_latency.json")
    rust = load_json(bench / "rust_kernels.json")
    pin = load_json(bench / "pinocchio_kernels.json")
    qp = load_json(bench / "qp_wbc.json")
    ipc_p = bench / "ipc.txt"
    ipc_text = ipc_p.read_text() if ipc_p.exists() else None
    run = (env or {}).get("run", "?")
    lines = [
        "# dcmwalk benchmarks side by side",
        "",
        f"Written by `harness/bench` ({run} run, {(env or {}).get('date', 'date unknown')}). All figures come from one "
        "run on one machine. **Noisy**: a 2-vCPU VM shared with other jobs during the run (other builds and "
        "benchmarks), so tails (p99.9 and above, max) mostly measure interruptions, not the code; medians are the "
        "figures to compare.",
        "",
    ]
    lines += section_env(env, pin)
    lines += section_tick(tick, load_json(bench / "tick_latency_native.json"))
    lines += section_kernels(rust, pin)
    lines += section_pipeline(tick, qp)
    lines += section_ipc(ipc_text, read_lockstep(bench))
    lines += section_g1bridge(load_json(bench / "g1bridge.json"))
    lines += section_robots(load_json(bench / "robots.json"), load_json(bench / "pinocchio_robots.json"))
    miss = missing(bench)
    lines += ["## Not measured", ""]
    lines += [f"- `{m}`: {NM}" for m in miss] if miss else ["Everything above was measured in this run."]
    return "\n".join(lines) + "\n"


DOCS_MARKER = "<!-- Below: a copy of out/bench/REPORT.md, written by harness/bench --update-docs. -->"


def with_report(doc: str, report: str) -> str:
    """`doc` up to and including its marker line (appended when absent), then `report` with its
    headings one level down."""
    head = doc.split(DOCS_MARKER, 1)[0].rstrip("\n")
    body = "\n".join("#" + l if l.startswith("#") else l for l in report.splitlines())
    return f"{head}\n\n{DOCS_MARKER}\n\n{body}\n"


# ---------------------------------------------------------------- env


def _cmd(args: list[str]) -> str | None:
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=30).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _pkg(name: str) -> str | None:
    try:
        import importlib.metadata as m

        return m.version(name)
    except Exception:  # noqa: BLE001 - a missing package is "not measured"
        return None


def _lock_version(crate: str) -> str | None:
    try:
        text = (ROOT / "Cargo.lock").read_text()
    except OSError:
        return None
    m = re.search(r'\[\[package\]\]\nname = "%s"\nversion = "([^"]+)"' % re.escape(crate), text)
    return m.group(1) if m else None


def gather_env(run: str) -> dict:
    cpu = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        load = None
    return {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "run": run,
        "cpu_model": cpu or platform.processor() or None,
        "cores": os.cpu_count(),
        "kernel": f"{platform.system()} {platform.release()}",
        "rustc": _cmd(["rustc", "--version"]),
        "pinocchio": _pkg("pin"),
        "proxsuite": _pkg("proxsuite"),
        "iceoryx2_rust": _lock_version("iceoryx2"),
        "iceoryx2_python": _pkg("iceoryx2"),
        "python": platform.python_version(),
        "pybullet": _pkg("pybullet"),
        "loadavg": load,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cmd", choices=("env", "render"))
    ap.add_argument("--bench-dir", default=str(ROOT / "out" / "bench"))
    ap.add_argument("--run", default="full", help="env: 'full' or 'quick'")
    ap.add_argument("--out", help="render: output file (default BENCH_DIR/REPORT.md)")
    ap.add_argument("--docs", help="render: replace the part of this file below its marker line with the report")
    args = ap.parse_args(argv)
    bench = Path(args.bench_dir)
    bench.mkdir(parents=True, exist_ok=True)
    if args.cmd == "env":
        env = gather_env(args.run)
        (bench / "env.json").write_text(json.dumps(env, indent=1))
        print(json.dumps(env, indent=1))
        return 0
    if args.docs:
        docs = Path(args.docs)
        docs.write_text(with_report(docs.read_text() if docs.exists() else "", render(bench)))
        print(f"updated {docs}")
        return 0
    out = Path(args.out) if args.out else bench / "REPORT.md"
    out.write_text(render(bench))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
