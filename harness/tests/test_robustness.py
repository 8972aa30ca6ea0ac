"""Robustness matrix (harness/robustness): the CI subset of plant-only perturbations that must
pass with a robust gain setting, the case bookkeeping (crash/timeout rows are kept), the
outputs, and the Ray path on a one-node Ray started by the test (skipped when Ray is not installed;
Ray 2.61 has no local_mode any more).

CI subset: the daemon's defaults, the `robust` gain preset (K_X 30, K_v = K_w = 200, CoP hold)
and the kinematic-inertial estimator. Seven flat walks, two at a time, with the default
(realistic) sensors: ~7 s simulated each. The 1 N·s lateral push in single support is the case
the CoP hold decides (without it the robust gains fall: docs/robustness.md).
"""
import json
import os
import sys

import pytest

from dcmwalk_harness import robustness as R
from dcmwalk_harness import walk as W

CI_GAINS = ("robust", {})
CI_ESTIMATOR = "kinematic_inertial"
# Measured with realistic sensors and the estimator: each passes with the robust preset.
CI_GRID = {"base_mass_scale": (1.1,), "mass_scale": (1.1,), "solver_iterations": (10,), "friction": (0.5,),
           "push_lateral_ss": (0.5, 1.0)}


@pytest.fixture(scope="module")
def daemon():
    W.build_daemon(quiet=True)
    return W.DAEMON


@pytest.fixture(scope="module")
def ci_results(daemon, tmp_path_factory):
    cases = R.make_cases("flat", CI_GRID, [CI_GAINS], [CI_ESTIMATOR], timeout_s=240.0)
    out = str(tmp_path_factory.mktemp("robustness"))
    return cases, R.run_cases(cases, out, jobs=2, progress=False), out


def test_ci_subset_passes_with_a_robust_gain(ci_results):
    cases, results, _ = ci_results
    assert len(results) == len(cases) >= 6
    bad = [(r["perturbation"], r["status"], r.get("error") or R.cell(r)) for r in results if r["status"] != "pass"]
    assert not bad, bad
    for r in results:
        assert r["steps"] == "8/8"
        assert r["final_dcm_error_m"] < R.FINAL_DCM_ERROR_MAX_M
        assert r["worst_limit"]["ratio"] > 0.0 and r["worst_limit"]["limit"] in ("position", "velocity", "torque")


def test_the_perturbations_reached_the_plant(ci_results):
    """Each case's plant saw its perturbation (the plant summary echoes the config it used)."""
    _, results, out = ci_results
    by = {r["perturbation"]: r for r in results}
    assert by["base_mass_scale=1.1"]["plant_args"][-2:] == ["--base-mass-scale", "1.1"]
    assert "--friction" in by["friction=0.5"]["plant_args"]
    assert by["push_lateral_ss=0.5"]["push"] == [R._push("lateral", "ss", 0.5)]
    with open(os.path.join(out, "cases", by["base_mass_scale=1.1"]["case_id"], "plant_summary.json")) as f:
        ps = json.load(f)
    assert ps["plant_config"]["perturbation"]["base_mass_scale"] == 1.1
    with open(os.path.join(out, "cases", by["nominal"]["case_id"], "plant_summary.json")) as f:
        nominal = json.load(f)
    assert ps["mass"] > nominal["mass"] * 1.01  # +10 % of the base link (~2.2 kg of ~7)


def test_push_impulse_and_timing():
    s = R._push("frontal", "ds", 1.5)
    f, rest = s.split("@")
    _, start, dur = rest.split(":")
    assert [float(x) for x in f.split(",")] == [15.0, 0.0, 0.0] and float(dur) == 0.1
    ss_start, ss_end, _ = R.load_plan("flat").single_support_windows()[2]
    assert float(start) == pytest.approx(ss_end)  # the double support after that single support
    assert float(R._push("lateral", "ss", 1.0).split(":")[1]) == pytest.approx(ss_start + 0.1)


def _fake_case(tmp_path, value=1.15):
    return R.Case("flat", "mass_scale", value, "robust", {})


def test_crash_and_timeout_are_rows_not_dropped(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("no telemetry (plant exit 2)")

    monkeypatch.setattr(W, "walk", boom)
    r = R.run_case(_fake_case(tmp_path), str(tmp_path))
    assert r["status"] == "crash" and "no telemetry" in r["error"] and r["perturbation"] == "mass_scale=1.15"

    def slow(*a, **k):
        raise TimeoutError("walk did not end within 5 s")

    monkeypatch.setattr(W, "walk", slow)
    r2 = R.run_case(_fake_case(tmp_path, 0.85), str(tmp_path))
    assert r2["status"] == "timeout"
    # A stall is told by data: the daemon's first fault code (plant missing) or the plant's end
    # (the controller lost), never by the fault's text.
    base = {"plant_exit": 6, "fell": False, "fell_at_s": None, "plan_finished": False, "steps_completed": 3,
            "steps_planned": 8, "first_fault": "(any text)", "first_fault_code": 10, "plant_end": "controller_fault",
            "min_cop_margin_m": 0.0, "max_base_tilt_deg": 1.0, "final_dcm_error_m": 0.0,
            "max_dcm_tracking_error_m": 0.0}
    for summary, status in ((base, "crash"), (dict(base, first_fault_code=0, plant_end="peer_lost", plant_exit=3), "crash"),
                            (dict(base, first_fault_code=7, first_fault="plant missing"), "fail")):
        monkeypatch.setattr(W, "walk", lambda *a, s=summary, **k: s)
        r3 = R.run_case(_fake_case(tmp_path, 0.9), str(tmp_path))
        assert r3["status"] == status, (summary, r3)
        assert status != "crash" or "harness stall" in r3["error"]
    assert R.estimator_config("ground_truth")["loop"]["sample_timeout_ms"] > 1000
    md = R.table([r, r2])
    assert "**CRASH**" in md and "**TIMEOUT**" in md


def test_a_crashing_case_in_the_pool_keeps_its_row(tmp_path):
    good = _fake_case(tmp_path)
    bad = R.Case("nowhere", "nominal", 0.0, "paper", {})  # unknown scenario: walk raises in the worker
    res = R.run_cases([bad], str(tmp_path), jobs=1, progress=False)
    assert len(res) == 1 and res[0]["status"] == "crash" and "nowhere" in res[0]["error"]
    assert good.nominal_range is False and R.Case("flat", "mass_scale", 1.1, "p", {}).nominal_range


def test_outputs_table_json_heatmap(tmp_path):
    rows = [
        {"perturbation": "nominal", "config": "paper/ground_truth/realistic", "nominal_range": True, "status": "pass",
         "steps": "8/8", "fell_at_s": None, "min_cop_margin_m": -0.001, "max_tilt_deg": 2.0, "final_dcm_error_m": 0.001,
         "worst_limit": {"joint": "r_knee", "limit": "velocity", "ratio": 0.934}},
        {"perturbation": "friction=0.4", "config": "paper/ground_truth/realistic", "nominal_range": False, "status": "fail",
         "steps": "2/8", "fell_at_s": 2.1, "min_cop_margin_m": 0.004, "max_tilt_deg": 61.0, "final_dcm_error_m": 0.2},
        {"perturbation": "friction=0.4", "config": "kx30/ground_truth/realistic", "nominal_range": False, "status": "timeout"},
    ]
    R.write_outputs(rows, str(tmp_path), {"scenario": "flat", "date": "today", "commit": "abc"})
    md = (tmp_path / "results.md").read_text()
    assert "| nominal | nominal | pass 8/8 · CoP -1.0 · tilt 2.0 · DCM 1.0 · lim 0.93 r_knee v | not run |" in md
    assert "**FAIL** 2/8 fell 2.10 s" in md and "**TIMEOUT**" in md and "| **passed** | | 1/2 | 0/1 |" in md
    assert json.loads((tmp_path / "results.json").read_text())["results"][2]["status"] == "timeout"
    assert (tmp_path / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a second run's results merge in beside the first (one cell replaced, one added)
    later = tmp_path / "later"
    R.write_outputs([dict(rows[2], status="pass", steps="8/8", fell_at_s=None, min_cop_margin_m=0.01,
                          max_tilt_deg=1.0, final_dcm_error_m=0.001),
                     dict(rows[0], config="kx30/ground_truth/ideal")], str(later),
                    {"scenario": "flat", "date": "tomorrow", "commit": "def"})
    merged = tmp_path / "merged"
    res = R.merge([str(tmp_path / "results.json"), str(later / "results.json")], str(merged))
    assert len(res) == 4
    md = (merged / "results.md").read_text()
    assert "today, tomorrow" in md and "**TIMEOUT**" not in md and "kx30/ground_truth/ideal" in md


def test_bad_grid_and_gains_are_clear_errors():
    with pytest.raises(Exception, match="masss"):
        R.parse_grid(["masss=1"])
    with pytest.raises(Exception, match="k_x=abc"):
        R.parse_preset("k_x=abc")
    with pytest.raises(ValueError, match="bogus"):
        R.make_cases("flat", {"bogus": (1,)}, [("paper", {})], ["ground_truth"])
    ideal = R.make_cases("flat", {"sensor_noise": (3.0,), "friction": (0.4,)}, [("paper", {})], ["ground_truth"],
                         sensors=["realistic", "ideal"])
    assert [(c.perturbation, c.sensors) for c in ideal] == [
        ("nominal", "realistic"), ("nominal", "ideal"), ("sensor_noise=3", "realistic"),
        ("friction=0.4", "realistic"), ("friction=0.4", "ideal")]  # no sensor axis on ideal sensors
    assert R.parse_preset("paper") == ("paper", {"preset": "paper"}) and R.parse_preset("k_x=30") == ("k_x=30", {"k_x": 30.0})
    assert R.parse_preset("robust:cop_hold=false,k_xi=5") == (
        "robust:cop_hold=false,k_xi=5", {"preset": "robust", "cop_hold": False, "k_xi": 5.0})
    with pytest.raises(Exception, match="stiff"):
        R.parse_preset("stiff:k_x=1")
    with pytest.raises(Exception, match="cop_hold"):
        R.parse_preset("robust:cop_hold=maybe")
    # The preset reaches the daemon config as control.preset, the rest as [control.gains].
    assert R.estimator_config("ground_truth", "paper")["control"] == {"preset": "paper"}
    assert "control" not in R.estimator_config("kinematic_inertial")
    assert R.split_grid({"mass_scale": (0.85, 0.9), "friction": (0.4,)}, True) == {"mass_scale": (0.9,)}
    assert R.PLANT_WAIT_ARGS[-2:] == ["--hold-after", "0"]
    assert R.main(["--grid", "nope=1", "--no-build"]) == 2


def test_ray_local_cluster(tmp_path):
    ray = pytest.importorskip("ray")
    bad = R.Case("nowhere", "nominal", 0.0, "paper", {})
    try:
        res = R.run_cases([bad, bad], str(tmp_path), jobs=1, ray_address="local", progress=False)
    finally:
        ray.shutdown()
    assert [r["status"] for r in res] == ["crash", "crash"]


def test_ray_missing_is_a_clear_error(tmp_path, capsys, monkeypatch):
    """Without Ray (its import made to fail, whether or not it is installed): exit 2 naming it."""
    monkeypatch.setitem(sys.modules, "ray", None)
    assert R.main(["--no-build", "--ray", "auto", "--grid", "friction=0.4", "--out", str(tmp_path)]) == 2
    assert "Ray is not installed" in capsys.readouterr().err
