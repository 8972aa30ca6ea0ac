"""Lockstep walks of the release daemon beside the pybullet plant (harness/walk): the acceptance
of the issue "Lockstep walking in pybullet", one assertion per criterion.

Each walk is two processes on a unique iceoryx2 instance, ~5–15 s wall with the release daemon
(built once by the session fixture; ~3 min cold). `flat` is `harness/walk flat` as a user runs it:
the daemon's defaults (the `robust` gain preset, the kinematic-inertial estimator) on the plant's
realistic sensors, and `stairs` the same. `paper_flat` reproduces the paper: Table 1 (`control.preset =
"paper"`, K_X 300), the simulator's ground-truth base, ideal sensors.

VRP continuity bound: the issue asks for no jump over 1 mm per tick. With the paper's flat
timing the desired VRP crosses ~127 mm (from one sole to the next: 78 mm across, 100 mm
forward) in the 0.1 s double support: 1.27 mm/ms on average and 1.92 mm/ms at the peak of the quintic blend (the feasibility run's "0.96 mm per
0.5 ms" is the same figure). So the bound is 1 mm per tick on stairs (0.2 s double support,
70 mm steps) and 2 mm per tick (= 1 mm per 0.5 ms) on flat ground. A jump — a discontinuity of
the plan — would show as a single-tick step of the size of a foot spacing (tens of mm).
"""
import os
import subprocess
import tomllib

import numpy as np
import pytest

from dcmwalk_harness import robot as robot_description
from dcmwalk_harness import walk as W
from dcmwalk_harness.scenarios import load_plan
from dcmwalk_harness.telemetry import dcm_error_m
from summary_checks import SPEED_AND_TORQUE, assert_within_joint_limits, assert_within_the_plans_limits, plan_exceeds

VRP_JUMP_MAX_M = {"flat": 2e-3, "stairs": 1e-3}
# name -> (scenario, harness walk() settings). "flat" and "stairs" are the defaults (estimator on
# the plant's realistic sensors, seed 0; docs/estimator.md "Measured" has the margins).
WALKS = {
    "flat": ("flat", {}),
    "stairs": ("stairs", {}),
    "paper_flat": ("flat", {"control": {"preset": "paper"}, "sensors": "ideal",
                            "extra_config": {"estimator": "ground_truth"}}),
}


@pytest.fixture(scope="session")
def daemon():
    W.build_daemon(quiet=True)
    assert os.access(W.DAEMON, os.X_OK)
    return W.DAEMON


@pytest.fixture(scope="session")
def walks(daemon, tmp_path_factory):
    """The two scenarios, each walked once (lazily) and shared by the tests."""
    cache = {}

    def get(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(name)
            scenario, kw = WALKS[name]
            s = W.walk(scenario, str(out), plots=False, progress=False, build=False, **kw)
            cache[name] = (s, W.load_telemetry(os.path.join(out, s["telemetry_file"])))
        return cache[name]

    return get


@pytest.mark.parametrize("scenario", ["flat", "stairs", "paper_flat"])
def test_walks_to_the_end_without_falling(walks, scenario):
    s, _ = walks(scenario)
    assert not s["fell"], s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["first_fault"] is None, s
    assert s["plan_finished"], s
    assert s["steps_planned"] == load_plan(scenario.replace("paper_", "")).n_footsteps == s["steps_in_plan_json"]
    assert s["steps_completed"] == s["steps_planned"], s
    assert s["allocations_in_ticks"] == 0


@pytest.mark.parametrize("scenario", ["flat", "stairs"])
def test_default_walks_inside_the_joint_limits(walks, scenario):
    """The defaults (`robust`: the plan's timing fitted to the joint speeds with its VRP shift,
    the arms held off their stops) keep every joint inside its speed and torque limits (measured
    0.85 / 0.41 flat, 0.85 / 0.45 stairs) and, on the flat walk, inside its position range
    (0.979: the shoulder rolls' crouch). The stairs' plan takes the ankle pitches beyond their
    range (1.06 in the plan; `toe_off` is off and would not bring them inside: docs/limits.md
    "Toe-off"), and the walk holds them at pybullet's stops (1.001), no further (docs/limits.md
    "CI walks")."""
    s, _ = walks(scenario)
    fit = load_plan(scenario).fit
    if scenario == "flat":
        assert not plan_exceeds(fit), fit
    assert_within_joint_limits(s, SPEED_AND_TORQUE)
    assert_within_the_plans_limits(s, fit)


@pytest.mark.parametrize("scenario", ["flat", "stairs"])
def test_final_dcm_on_target(walks, scenario):
    s, d = walks(scenario)
    assert s["final_dcm_error_m"] < 0.020
    # The target is the plan's final DCM: the feet midpoint + the initial CoM offset, at z̄.
    last = load_plan(scenario).planned_footsteps([d["sole_l_x"][0], d["sole_l_y"][0], d["sole_l_z"][0]],
                                                 [d["sole_r_x"][0], d["sole_r_y"][0], d["sole_r_z"][0]])[-1]
    target_x = last[2][0]
    assert abs(d["dcm_des_x"][-1] - (target_x + d["com_x"][0] - 0.5 * (d["sole_l_x"][0] + d["sole_r_x"][0]))) < 1e-6
    assert d["finished"][-1] == 1


@pytest.mark.parametrize("scenario", ["flat", "stairs"])
def test_each_touchdown_on_its_planned_footstep(walks, scenario):
    """Against the plan of `dcmwalk plan --json` (the harness holds no copy of the rule)."""
    s, _ = walks(scenario)
    assert len(s["touchdowns"]) == s["steps_planned"]
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"], td
        assert td["error_m"] < 0.010, td
        assert td["error_50ms_m"] < 0.010, td


def test_stairs_every_sole_fully_on_its_tread(walks):
    s, _ = walks("stairs")
    assert [td["side"] for td in s["touchdowns"]][:2] == ["left", "right"]  # first foot = left
    for td in s["touchdowns"]:
        assert td["tread_margin_m"] > 0.0, td
        assert abs(td["height_error_m"]) < 0.003, td


@pytest.mark.parametrize("scenario", ["flat", "stairs"])
def test_base_tilt_and_vrp_continuity(walks, scenario):
    s, d = walks(scenario)
    assert s["max_base_tilt_deg"] < 5.0
    assert s["max_vrp_jump_m"] <= VRP_JUMP_MAX_M[scenario]
    # The desired VRP really travels foot to foot (the bound above is not vacuous).
    vrp_y = d["vrp_des_y"]
    assert vrp_y.max() > 0.03 and vrp_y.min() < -0.03


def test_plan_json_is_the_paper_layout():
    """The plan the harness reads: 0.10 m steps to 0.70 m, feet together at the end; stairs
    16 footsteps, 120 mm top tread, 1.05 m; flat has no terrain, stairs 12 boxes."""
    flat = load_plan("flat")
    steps = flat.planned_footsteps()
    mid0 = 0.5 * (np.asarray(flat.raw["initial"][0]["r_sole_w"]) + np.asarray(flat.raw["initial"][1]["r_sole_w"]))
    assert [k for k, _, _, _ in steps] == list(range(1, 9))
    assert [sd for _, sd, _, _ in steps][:3] == ["left", "right", "left"]
    assert np.isclose(steps[-1][2][0] - mid0[0], 0.7) and np.isclose(steps[-2][2][0] - mid0[0], 0.7)
    assert flat.terrain == [] and flat.relative
    st = load_plan("stairs")
    assert st.n_footsteps == 16 and np.isclose(st.footsteps[6]["r_sole_w"][2], 0.12)
    assert np.isclose(st.footsteps[-1]["r_sole_w"][0] - mid0[0], 1.05) and len(st.terrain) == 12


def test_lateral_push_in_single_support_survived(walks, tmp_path):
    """facts.md: with K_X 300 a lateral 5 N push at the base for 0.1 s in single support
    survives (10 N falls). Pushed 0.1 s into the third single support (the right stance; its
    window from the plan, whose timing the fit may have stretched: docs/limits.md)."""
    nominal, d0 = walks("flat")
    start, end, stance = load_plan("flat").single_support_windows()[2]
    t_push = start + 0.1
    assert stance == "right" and t_push + 0.1 < end
    s = W.walk("flat", str(tmp_path), push=[f"0,5,0@0,0,0:{t_push:.3f}:0.1"], plots=False, progress=False,
               build=False)
    assert not s["fell"] and s["plan_finished"], s
    assert s["steps_completed"] == s["steps_planned"]
    assert s["final_dcm_error_m"] < 0.020
    assert s["max_touchdown_error_m"] < 0.010
    # The push acted: in the pushed stance phase the lateral DCM error grew over the nominal's.
    d = W.load_telemetry(os.path.join(tmp_path, s["telemetry_file"]))

    def err(dd):
        w = (dd["t"] >= t_push) & (dd["t"] < end)
        return np.max(np.abs(dd["dcm_y"][w] - dd["dcm_des_y"][w]))

    assert err(d) > 2.0 * err(d0), (err(d), err(d0))


def test_paper_preset_reproduces_the_paper_figures(walks):
    """Table 1 on the exact state: DCM tracking within 2 mm (measured ≈ 0.4 mm), tilt ≤ 2°."""
    s, _ = walks("paper_flat")
    assert s["max_dcm_tracking_error_m"] < 2e-3, s
    assert s["max_base_tilt_deg"] < 2.0, s
    assert s["estimator_active"] is False, s


def test_default_walks_on_the_estimator(walks):
    """The main walk reads no ground truth: the estimator ran and stayed close to the truth."""
    s, _ = walks("flat")
    assert s["estimator_active"] is True, s
    assert s["est_max_tilt_error_deg"] < 2.0, s
    assert s["est_base_velocity_rms_error_mps"] < 0.02, s


def test_stairs_estimate_holds_heading_and_height(walks):
    """Stairs on the estimator (docs/estimator.md): the attitude input's heading holds the yaw
    (gyro only: 1.04 deg, and the feet drift 8 mm sideways into the other column of treads) and
    the touch-down anchors at the planned tread heights hold the position (measured 0.24 deg,
    2.2 mm)."""
    s, _ = walks("stairs")
    assert s["estimator_active"] is True, s
    assert s["est_max_orientation_error_deg"] < 0.6, s
    assert s["est_max_base_position_error_m"] < 0.005, s


# --- Unitree G1 (models/g1.toml, example-robot-data): stands, then walks its flat gait ---------

G1 = os.path.join(W.ROOT, "models", "g1.toml")
G1_GAIT = os.path.join(W.ROOT, "harness", "gaits", "g1_flat.toml")  # its default gait: "flat"
needs_g1 = pytest.mark.usefixtures("example_robot_data_share")  # fails without it (conftest.py)
G1_STAND_S = 10.0  # harness/gaits/g1_flat.toml `rest_s`: the time at rest before the first step


@pytest.fixture(scope="session")
def g1_walk(daemon, tmp_path_factory):
    """G1's run (once): it stands G1_STAND_S s under the controller, then walks
    harness/gaits/g1_flat.toml, with the figures; the defaults otherwise (the robust preset with
    the description's gains, the estimator, realistic sensors)."""
    out = tmp_path_factory.mktemp("g1_flat")
    # A plant step stalled > 100 ms (the daemon's default sample timeout) on a loaded 2-core box
    # is not the controller's fault: the lockstep waits up to 2 s here.
    s = W.walk("flat", str(out), progress=False, build=False, robot=G1,
               extra_config={"loop": {"sample_timeout_ms": 2000}})
    return s, W.load_telemetry(os.path.join(out, s["telemetry_file"])), str(out)


@needs_g1
def test_g1_stands_then_walks_without_a_fall_or_a_fault(g1_walk):
    """G1 (29 joints, IPC blocks of 32) in lockstep pybullet on the estimator and the realistic
    sensors: G1_STAND_S s standing under the controller, then its flat gait to the end, one run."""
    s, d, _ = g1_walk
    assert s["robot"] == "g1" and s["setting"].endswith("kinematic_inertial, realistic sensors"), s
    assert not s["fell"], s
    assert s["plant_exit"] == 0 and s["daemon_exit"] == 0, s
    assert s["first_fault"] is None and np.all(d["status"] == 0), s
    assert s["allocations_in_ticks"] == 0 and s["torque_saturated_ticks"] == 0, s
    assert s["max_torque_ratio"] < 1.0 and s["max_joint_velocity_ratio"] < 1.0, s
    assert_within_the_plans_limits(s, load_plan(G1_GAIT, robot=G1).fit)
    assert s["estimator_active"] is True and s["est_max_tilt_error_deg"] < 0.5, s
    assert s["est_base_velocity_rms_error_mps"] < 0.01, s
    # The stand: no footstep before G1_STAND_S, the DCM held on its reference.
    rest = d["t"] < G1_STAND_S
    assert rest.sum() >= round((G1_STAND_S - 0.1) / W.DT) and np.all(d["step"][rest] == 0), s
    err = dcm_error_m(W.vec(d, "dcm"), W.vec(d, "dcm_des"))
    assert np.max(err[rest]) < 0.005, np.max(err[rest])
    assert s["touchdowns"][0]["t"] > G1_STAND_S, s["touchdowns"][0]


@needs_g1
def test_g1_runs_on_its_descriptions_gains(g1_walk, daemon):
    """The run's config names the robot and, on pybullet (no rotor inertia), turns the
    description's armature feed-forward off (walk.engine_gains; docs/mujoco.md "G1's flat
    gait"); the daemon's effective config for it has G1's D_js 30 1/s (models/g1.toml [gains];
    HOAP-2's 100 lets G1 fall: docs/robots.md)."""
    _, _, out = g1_walk
    cfg_path = os.path.join(out, "dcmwalkd.toml")
    with open(cfg_path, "rb") as f:
        cfg = tomllib.load(f)
    assert cfg.get("control", {}).get("gains") == {"armature_ff": False}, cfg
    r = subprocess.run([daemon, "--config", cfg_path, "--print-config"], cwd=W.ROOT,
                       capture_output=True, text=True, check=True)
    assert "models/g1.toml" in r.stdout.splitlines()[0], r.stdout
    d_js = robot_description.load(G1)["gains"]["d_js"]
    assert d_js == 30.0 != robot_description.load()["gains"]["d_js"]
    assert tomllib.loads(r.stdout)["control"]["gains"]["d_js"] == d_js, r.stdout
    assert robot_description.load(G1)["gains"]["armature_ff"] is True
    assert tomllib.loads(r.stdout)["control"]["gains"]["armature_ff"] is False, r.stdout


@needs_g1
def test_armature_feed_forward_only_on_engines_with_rotor_inertia(tmp_path):
    """One fact (engine.ROTOR_INERTIA_ENGINES) read by harness/walk and the bridge's launcher:
    G1's description turns `armature_ff` on; both turn it off on every other engine, and leave a
    caller's explicit setting alone."""
    from dcmwalk_harness.engine import ENGINES, ROTOR_INERTIA_ENGINES
    from dcmwalk_harness.unitree import launch

    assert ROTOR_INERTIA_ENGINES and ROTOR_INERTIA_ENGINES <= set(ENGINES)
    for engine in [*ENGINES, "rotor"]:
        on = engine in ROTOR_INERTIA_ENGINES
        assert W.engine_gains(G1, engine, None) == (None if on else {"armature_ff": False})
        assert W.engine_gains(G1, engine, {"armature_ff": True}) == {"armature_ff": True}
        cfg = tomllib.load(open(launch.daemon_config({"rate_hz": 500}, tmp_path / "d.toml", engine), "rb"))
        assert cfg.get("control", {}).get("gains", {}).get("armature_ff", True) is on, (engine, cfg)


@needs_g1
def test_g1_walks_its_flat_gait_to_the_planned_footsteps(g1_walk):
    """The gait (harness/gaits/g1_flat.toml: 6 footsteps of 0.15 m, 0.8 s, then the feet together,
    0.90 m) as `dcmwalk plan --robot models/g1.toml` resolves it: every touch-down on its planned
    footstep, the DCM at rest on the final target, the base upright, the figures and summary.json
    of a HOAP-2 walk written."""
    s, d, out = g1_walk
    plan = load_plan(G1_GAIT, robot=G1)
    assert s["plan_finished"] and s["steps_planned"] == plan.n_footsteps == 7 == s["steps_completed"], s
    steps = plan.planned_footsteps()
    mid0 = 0.5 * (np.asarray(plan.raw["initial"][0]["r_sole_w"]) + np.asarray(plan.raw["initial"][1]["r_sole_w"]))
    assert np.isclose(steps[-1][2][0] - mid0[0], 0.90) and np.isclose(steps[0][2][0] - mid0[0], 0.15)
    for td in s["touchdowns"]:
        assert td["side"] == td["planned_side"] and td["error_50ms_m"] < 0.005, td
    assert s["final_dcm_error_m"] < 0.005 and s["max_dcm_tracking_error_m"] < 0.03, s
    assert s["max_base_tilt_deg"] < 2.0, s
    # The base travelled the plan's 0.90 m (it is not standing in place).
    travel = d["sole_l_x"][-1] - d["sole_l_x"][0]
    assert abs(travel - 0.90) < 0.01, travel
    written = set(os.listdir(out))
    assert {"summary.json", "walk.mcap", "overview.png", "timeseries.png", "wrenches.png", "ground.png"} <= written
