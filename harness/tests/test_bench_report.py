"""The benchmark report generator on small fake inputs: every section present, ratios right,
missing inputs reported as "not measured" (no timing is asserted: the inputs are made up)."""
import json

from pytest import approx

from dcmwalk_harness import bench_report as br


def stats(name, median_ns, p99_ns=None, n=100):
    p99_ns = p99_ns or 1.5 * median_ns
    return {"name": name, "samples": n, "median_ns": median_ns, "p99_ns": p99_ns, "p999_ns": 2 * median_ns,
            "p9999_ns": 3 * median_ns, "mean_ns": median_ns, "min_ns": median_ns / 2, "max_ns": 4 * median_ns}


def split(name, all_ns, ds_ns, ss_ns):
    return {"all": stats(name, all_ns), "double_support": stats(name, ds_ns), "single_support": stats(name, ss_ns),
            "flat": stats(name, all_ns), "stairs": stats(name, all_ns)}


IPC_TEXT = """round trip SensorBlock (1024 B) -> CommandBlock (512 B), same seq; 1000 samples + 10 warm-up
rust->rust spin                n    1000  p50     1.50  p99     2.00  p99.9     3.00  p99.99     4.00  max      5.00 µs
python->rust listener          n    1000  p50    90.25  p99   120.00  p99.9   300.00  p99.99   400.00  max    500.00 µs
lockstep plant+echo spin      ticks 5000  answered 5000  5900.1 ticks/s
"""


def write_all(d):
    (d / "env.json").write_text(json.dumps({"date": "2026-12-13 13:00 UTC", "run": "quick", "cpu_model": "FakeCPU 9000",
                                            "cores": 2, "kernel": "Linux 6.1", "rustc": "rustc 1.89.0",
                                            "proxsuite": "0.8.0", "iceoryx2_rust": "0.10.0"}))
    stages = {k: split(k, 1000, 1100, 900) for k in ("dynamics", "plan", "momentum", "distribution", "ik", "torque")}
    (d / "tick_latency.json").write_text(json.dumps({
        "pinning": {"cpu": 1, "warning": None}, "clock": {"read_overhead_median_ns": 20, "read_overhead_mean_ns": 21},
        "recorded": [{"name": "flat", "ticks": 10, "double_support": 4, "single_support": 6, "steps": 8,
                      "plan_finished": True, "dcm_error_max_m": 1e-4}], "ticks": 100,
        "tick": split("tick", 7000, 8000, 6000), "tick_timed_total": split("t", 7100, 8100, 6100), "stages": stages,
        "tick_estimated": split("e", 7600, 8600, 6600),
        "pairs": [{"name": "estimator: ground truth → estimator", "blocks": 40, "block_len": 250,
                   "a_median_ns": 7000.0, "b_median_ns": 7612.0, "diff_median_ns": 612.0,
                   "diff_ci95_ns": [546.0, 642.0]}]}))
    (d / "rust_kernels.json").write_text(json.dumps({"states": 64, "reps": 100, "warmup": 10,
        "timer_overhead": stats("timer_overhead", 20),
        "kernels": [
            {"name": "crba", "peer": "crba", "note": "n1", "alone": stats("a", 1000), "from_state": stats("f", 2000)},
            {"name": "kinematics", "peer": "fk_qva", "note": "", "alone": None, "from_state": stats("k", 800)},
            {"name": "tick seq", "peer": "tick_reuse", "note": "", "alone": None, "from_state": stats("t", 4000)},
            {"name": "orphan", "peer": "no_such_row", "note": "", "alone": None, "from_state": stats("o", 1)},
        ]}))
    (d / "pinocchio_kernels.json").write_text(json.dumps({"pinocchio_version": "4.1.0", "eigen_version": "3.4.1",
        "kernels": [stats("timer_overhead", 20), stats("crba", 1000), stats("fk_qva", 600), stats("tick_reuse", 12000)]}))
    modes = {m: {"unsolved": 0, "iterations": {"median": 7}, "rbd": stats("rbd", 10000), "setup": stats("s", 5000),
                 "solve": stats("v", 25000), "total": stats("T", total)}
             for m, total in (("double_support", 48000), ("single_support", 30000))}
    (d / "qp_wbc.json").write_text(json.dumps({"modes": modes, "python_reference": {
        "double_support": {"total": stats("py", 400000)}}}))
    (d / "ipc.txt").write_text(IPC_TEXT)
    (d / "lockstep_listener.json").write_text(json.dumps({"ticks": 5000, "answered": 5000, "ticks_per_s": 2912.4,
                                                          "max_tilt_deg": 1.2, "error": None}))
    (d / "lockstep_listener_dcmwalkd.txt").write_text(
        'log line\nSUMMARY {"exit": "plant_done", "compute": {"p50_us": 9.5, "p99_us": 14.0, "max_us": 80.0}, "wake": {"p50_us": 240.0, "p99_us": 900.0}}\n')


SECTIONS = ["## Machine and versions", "## 1. Tick latency", "## 2. Rigid-body kernels", "## 3. Whole pipeline",
            "## 4. IPC", "## Not measured"]


def test_all_inputs_every_section_and_the_ratios(tmp_path):
    write_all(tmp_path)
    text = br.render(tmp_path)
    for s in SECTIONS:
        assert s in text, s
    assert "FakeCPU 9000" in text and "4.1.0" in text and "3.4.1" in text
    assert "Everything above was measured" in text
    rows = {(r["name"], r["peer"]): r for r in br.kernel_rows(
        json.loads((tmp_path / "rust_kernels.json").read_text()),
        json.loads((tmp_path / "pinocchio_kernels.json").read_text()))}
    assert rows[("crba", "crba")]["ratio"] == approx(0.5)  # Pinocchio 1.0 µs ÷ ours (from the state) 2.0 µs
    assert rows[("kinematics", "fk_qva")]["ratio"] == approx(0.75)
    assert rows[("tick seq", "tick_reuse")]["ratio"] == approx(3.0)
    assert rows[("orphan", "no_such_row")]["ratio"] is None
    pipe = {r["mode"]: r for r in br.pipeline_rows(json.loads((tmp_path / "tick_latency.json").read_text()),
                                                   json.loads((tmp_path / "qp_wbc.json").read_text()))}
    assert pipe["double_support"]["ratio_total"] == approx(6.0)  # 48 µs ÷ 8 µs
    assert pipe["single_support"]["ratio_total"] == approx(5.0)  # 30 µs ÷ 6 µs
    assert pipe["double_support"]["ratio_setup_solve"] == approx(30.0 / 8.0)
    assert pipe["double_support"]["ratio_py_total"] == approx(50.0)
    assert pipe["single_support"]["ratio_py_total"] is None
    # The ratios reach the table.
    assert "| 0.50 |" in text and "| 3.00 |" in text and "| 6.00 |" in text and "| 5.00 |" in text
    assert "| rust->rust spin | 1000 | 1.50 | 2.00 | 3.00 | 4.00 | 5.00 |" in text
    assert "| python->rust listener | 1000 | 90.25 |" in text
    assert "| spin | 5000 | 5000 | 5900 |" in text  # lockstep of the IPC benchmark
    assert "| listener | 2912 | 5000 | 5000 | 1.20 | none | 9.50 | 14.00 | 80.00 | 240.00 | 900.00 |" in text
    assert "pinned to CPU 1" in text
    assert "flat 10 ticks (4 double / 6 single support, 8 steps, plan finished, max DCM error 0.100 mm)" in text
    assert text.index("| dynamics |") < text.index("| plan |") < text.index("| ik |") < text.index("| torque |")
    # The estimator's row and the paired comparison (µs, 3 decimals, its interval).
    assert "| estimator update + tick, all ticks | 100 | 7.60 |" in text
    assert "| estimator: ground truth → estimator | 0.612 | 0.546 … 0.642 | 7.000 | 7.612 |" in text
    assert "blocks of 250 calls" in text and "40 blocks each" in text


def test_tick_set_is_the_sum_of_the_tick_kernels():
    rust = {"kernels": [
        {"name": "kinematics", "alone": None, "from_state": stats("k", 800)},
        {"name": "centroidal", "alone": stats("c", 1000), "from_state": stats("c", 1800)},
        {"name": "frame_jacobian x4", "alone": stats("j", 800), "from_state": stats("j", 1600)},
        {"name": "frame_bias_acceleration x4", "alone": stats("b", 100), "from_state": stats("b", 900)},
        {"name": "rnea", "alone": stats("r", 400), "from_state": stats("r", 1200)},
        {"name": "crba", "alone": stats("m", 5000), "from_state": stats("m", 5800)},
    ]}
    pin = {"kernels": [stats("fk_qva", 1500), stats("dccrba", 4000), stats("rnea", 2500), stats("crba", 1)]}
    t = br.tick_set_row(rust, pin)
    assert t["ours_us"] == approx(0.8 + 1.0 + 0.4 + 0.05 + 0.4)  # no CRBA: the tick does not run it
    assert t["pin_lower_us"] == approx(8.0) and t["ratio_lower"] == approx(8.0 / 2.65)
    assert br.tick_set_row({"kernels": rust["kernels"][1:]}, pin)["ours_us"] is None
    text = "\n".join(br.section_kernels(rust, pin))
    assert "| the tick's (sum of per-kernel medians) | 2.650 | ≥ 8.000 | ≥ 3.01 |" in text  # 3.019 rounded down


def test_empty_directory_reports_not_measured(tmp_path):
    text = br.render(tmp_path)
    for s in SECTIONS:
        assert s in text, s
    for f in ("env.json", "tick_latency.json", "rust_kernels.json", "pinocchio_kernels.json", "qp_wbc.json",
              "ipc.txt", "lockstep_<wait>.json"):
        assert f"- `{f}`: not measured" in text, f
    assert "Tick latency: not measured" in text
    assert "IPC round trips: not measured" in text


def test_partial_inputs_give_not_measured_cells(tmp_path):
    write_all(tmp_path)
    for f in ("qp_wbc.json", "pinocchio_kernels.json", "lockstep_listener.json"):
        (tmp_path / f).unlink()
    (tmp_path / "ipc.txt").write_text("garbage\n")
    text = br.render(tmp_path)
    assert "QP controller: not measured" in text
    assert "Pinocchio kernels: not measured" in text
    assert "IPC round trips: not measured" in text
    assert all(r["ratio"] is None for r in br.kernel_rows(json.loads((tmp_path / "rust_kernels.json").read_text()), None))
    assert all(r["ratio_total"] is None for r in br.pipeline_rows(
        json.loads((tmp_path / "tick_latency.json").read_text()), None))
    assert "- `qp_wbc.json`: not measured" in text and "- `tick_latency.json`" not in text
    # A corrupt file counts as missing, not as a crash.
    (tmp_path / "tick_latency.json").write_text("{not json")
    assert "Tick latency: not measured" in br.render(tmp_path)


def test_ratio_and_docs_copy():
    assert br.ratio(3.0, 1.5) == 2.0
    assert br.ratio(None, 1.0) is None and br.ratio(1.0, 0.0) is None
    doc = "# Benchmarks\n\nhow to run\n"
    once = br.with_report(doc, "# dcmwalk benchmarks\n\n## 1. Tick\nrow\n")
    assert once.startswith("# Benchmarks\n\nhow to run\n\n" + br.DOCS_MARKER)
    assert "\n## dcmwalk benchmarks\n" in once and "\n### 1. Tick\n" in once
    twice = br.with_report(once, "# other\n")
    assert twice.count(br.DOCS_MARKER) == 1 and "### 1. Tick" not in twice and "## other" in twice


def test_robot_rows_put_pinocchio_beside_ours(tmp_path):
    ours = {"rows": [
        {"robot": "hoap2", "joints": 20, "rbd_sequence": stats("s", 4000), "tick": stats("t", 5000),
         "recorded": {"steps": 8, "plan_finished": True, "base_travel_m": [0.3, 0, 0]}},
        {"robot": "bolt", "joints": 6, "rbd_sequence": stats("s", 1000), "tick_not_measured": "IK rows"},
    ]}
    pin = {"rows": [{"robot": "hoap2", "nv": 26, "rbd_sequence": stats("p", 10000)}]}
    rows = {r["robot"]: r for r in br.robot_rows(ours, pin)}
    assert rows["hoap2"]["ratio"] == approx(2.5)  # Pinocchio 10 µs ÷ ours 4 µs
    assert rows["bolt"]["ratio"] is None and rows["bolt"]["pin_sequence"] is None
    text = "\n".join(br.section_robots(ours, pin))
    assert "| hoap2 | 20 | 5.00 | 7.50 | 4.00 | 6.00 | 10.00 | 2.50 |" in text
    assert "| bolt | 6 | not measured | not measured | 1.00 | 1.50 | not measured | not measured |" in text
    # Without the peer's file every Pinocchio cell says so.
    assert "| 4.00 | 6.00 | not measured | not measured |" in "\n".join(br.section_robots(ours, None))


def test_native_build_row_beside_the_portable_one(tmp_path):
    write_all(tmp_path)
    assert "target-cpu=native" not in br.render(tmp_path)  # optional: absent, no row
    (tmp_path / "tick_latency_native.json").write_text(json.dumps({
        "ticks": 100, "tick": split("tick", 6300, 7600, 5400)}))
    text = br.render(tmp_path)
    assert "target-cpu=native" in text
    # all ticks: portable 7.00 µs, native 6.30 µs: −10.0 %.
    assert "| all ticks | 7.00 | 6.30 | -10.0 |" in text
    assert "| single support | 6.00 | 5.40 | -10.0 |" in text


def test_steer_rows_sit_beside_the_plain_tick_and_name_the_worst(tmp_path):
    """The steer ticks of `tick_latency.json` (`steer`) are rows of the tick table with their
    worst case named; without them the rows say "not measured"."""
    write_all(tmp_path)
    doc = json.loads((tmp_path / "tick_latency.json").read_text())
    doc["steer"] = {"repeats": 3, "plain": stats("p", 6000), "receipt": stats("r", 90000),
                    "swap": stats("s", 40000),
                    "worst": {"kind": "receipt", "schedule": "append", "t": 6.25, "ns": 360000},
                    "schedules": [{"name": "append", "commands": 1, "refused": 0, "swaps": 2}]}
    lines = br.section_tick(doc)
    row = next(ln for ln in lines if ln.startswith("| steer tick: a step command taken"))
    assert "90.00" in row and "360.00" in row, row
    assert any(ln.startswith("| runtime step, no command") for ln in lines)
    assert any("worst steer tick: 360.00 µs, a receipt of the append schedule at t = 6.250 s" in ln
               for ln in lines), lines
    del doc["steer"]
    lines = br.section_tick(doc)
    row = next(ln for ln in lines if ln.startswith("| steer tick: a plan swapped in"))
    assert br.NM in row and any("Steer ticks: not measured" in ln for ln in lines)
