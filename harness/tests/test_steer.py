"""Steering a walk while it runs (docs/walking.md "Steering"): the release daemon walks the paper's
flat preset beside the pybullet plant in lockstep (ideal sensors, the ground-truth base: the
commands are under test, not the estimator), and a `harness/steer` client (dcmwalk_harness.steer)
sends, while it walks: three bad commands (wrong version, a footstep on the other foot, a
repeated seq), an override, an append, a velocity command and a stop. Oracles: the reason codes
of the refusals, the landing of every commanded footstep within 10 mm of the command (x, y; the
daemon's `landing_w`: kinematics of the plant's joint angles on the plant's true base pose), the
velocity steps advancing by v_x t_step, no fall (plant exit 0), both feet down after the stop,
no heap allocation in the daemon's loop.
"""
import math
import os
import threading

import numpy as np
import pytest

from dcmwalk_harness import ipc_types as T
from dcmwalk_harness import walk as W
from dcmwalk_harness.scenarios import load_plan
from dcmwalk_harness.steer import Steer, describe

LANDING_MAX_M = 0.010
V_X = 0.06


def _client(instance, log, out, stop_evt):
    """The steering sequence; `log` collects (completed footstep, landing) pairs, `out` results."""
    st = Steer(instance, node_name=f"test-steer-{os.getpid()}")
    alive = lambda: not stop_evt.is_set()  # noqa: E731
    landings = {}

    def watch(b):
        if b.step_completed and b.step_completed not in landings:
            landings[b.step_completed] = tuple(b.landing_w.v)
        return b

    def until(pred, timeout_s=120.0):
        b = st.wait(lambda b: pred(watch(b)), timeout_s, alive)
        if b is None:
            raise TimeoutError(f"telemetry condition not reached (stage {out.get('stage')}: {describe(st.last)})")
        return b

    def outcome(seq):
        return until(lambda b: b.steer_seq == seq and b.steer_state != T.STEER_NONE)

    try:
        plan = load_plan("flat")
        f = plan.footsteps
        width = f[0]["r_sole_w"][1] - f[1]["r_sole_w"][1]
        # The first footstep (left) lands: its measured landing anchors the commands.
        until(lambda b: b.step_completed >= 1)
        xl, yl = landings[1][0], landings[1][1]
        yr = yl - width
        x2 = xl + (f[1]["r_sole_w"][0] - f[0]["r_sole_w"][0])  # footstep 2 (right), as planned
        # Refusals (the walk goes on unchanged).
        bad = {}
        s = st.command("override", [{"side": "left", "x": x2 + 0.04, "y": yl}], version=99)
        bad["version"] = outcome(s)
        s = st.command("override", [{"side": "left", "x": x2, "y": yr}])
        bad["overlap"] = outcome(s)
        st.command("override", [{"side": "left", "x": x2 + 0.04, "y": yl}], seq=s)  # the same seq again
        bad["seq"] = until(lambda b: b.steer_seq == s and b.steer_reason == T.STEP_REFUSED_SEQ, 10.0)
        out["refused"] = {k: (b.steer_state, b.steer_reason, b.steer_index) for k, b in bad.items()}
        out["stage"] = "override"
        # Override from the next touch-down (footstep 2 lands first): two 40 mm steps.
        ov = [{"side": "left", "x": x2 + 0.04, "y": yl}, {"side": "right", "x": x2 + 0.08, "y": yr}]
        s = st.command("override", ov)
        out["override_state"] = outcome(s).steer_state
        b = until(lambda b: b.steer_seq == s and b.steer_state == T.STEER_APPLIED)
        first_override = b.steps_planned - len(ov) + 1  # the override's footsteps end the plan
        out["stage"] = "append"
        # Append two more (feet together at the end) once the override's first one has landed.
        until(lambda b: b.step_completed >= first_override)
        ap = [{"side": "left", "x": x2 + 0.12, "y": yl}, {"side": "right", "x": x2 + 0.12, "y": yr}]
        s = st.command("append", ap)
        out["append_state"] = outcome(s).steer_state
        b = until(lambda b: b.steer_seq == s and b.steer_state == T.STEER_APPLIED)
        last = b.steps_planned  # the appended footsteps end the plan
        out["append_first"] = last - len(ap) + 1
        out["stage"] = "velocity"
        # Velocity after the walk came to rest on the appended feet.
        until(lambda b: b.step_completed >= last)
        s = st.command("velocity", velocity=(V_X, 0.0, 0.0))
        out["velocity_state"] = outcome(s).steer_state
        until(lambda b: b.steer_seq == s and b.steer_state == T.STEER_APPLIED)
        until(lambda b: b.step_completed >= last + 5)
        out["stage"] = "stop"
        s = st.command("stop")
        until(lambda b: b.steer_seq == s and b.steer_state == T.STEER_APPLIED)
        b = until(lambda b: b.support == T.SUPPORT_BOTH and b.step_started == b.step_completed)
        stopped_at = b.step_completed
        out.update(commands={first_override: ov, out["append_first"]: ap}, last=last, stopped_at=stopped_at,
                   landings=landings)
        log.append("done")
    except Exception as e:  # reported by the test
        out["error"] = repr(e)
    finally:
        out["landings"] = landings
        out["final"] = st.poll()


# The commands under test on pybullet with ideal sensors and the ground-truth base (CI); and the
# same sequence on MuJoCo with the daemon's and the plant's defaults (the kinematic-inertial
# estimator, realistic sensors: issue 23's steering run; 6 s idle but once 9.5 min beside a full
# check, so by hand: `DCMWALK_STEER_SETTINGS=mujoco-defaults pytest harness/tests/test_steer.py`).
SETTINGS = {
    "pybullet-ideal": ("pybullet", {"estimator": "ground_truth"}, ["--sensors", "ideal"]),
    "mujoco-defaults": ("mujoco", {}, []),
}


def _settings():
    names = os.environ.get("DCMWALK_STEER_SETTINGS", "pybullet-ideal").split(",")
    unknown = [n for n in names if n not in SETTINGS]
    if unknown:
        raise ValueError(f"DCMWALK_STEER_SETTINGS: unknown {unknown}; known: {sorted(SETTINGS)}")
    return names


@pytest.fixture(scope="module", params=_settings())
def steered(request, tmp_path_factory):
    engine, daemon_extra, plant_args = SETTINGS[request.param]
    W.build_daemon(quiet=True)
    plan = load_plan("flat")
    out_dir = str(tmp_path_factory.mktemp("steer"))
    # A generous sample timeout: the client's polling shares the cores with the lockstep pair.
    cfg = W.write_config(out_dir, gains={"k_x": 30.0},
                         extra={**daemon_extra, "loop": {"sample_timeout_ms": 5000}})
    instance = f"steer-{os.getpid()}"
    log, out, stop_evt = [], {}, threading.Event()
    th = threading.Thread(target=_client, args=(instance, log, out, stop_evt), daemon=True)
    th.start()
    try:
        pe, ps, de, ds, paths = W.run_processes("flat", out_dir, config_path=cfg, duration=10.5, instance=instance,
                                                progress=False, plant_args=plant_args, plan=plan, engine=engine)
    finally:
        stop_evt.set()
        th.join(10)
    return dict(out, pe=pe, ps=ps, de=de, ds=ds, paths=paths, log=log)


def test_the_walk_survives_the_commands(steered):
    assert steered.get("error") is None, steered.get("error")
    assert steered["log"] == ["done"]
    assert steered["pe"] == 0, steered["ps"]
    assert steered["de"] == 0, steered["ds"]
    assert steered["ds"]["heap_in_loop"] == 0


def test_bad_commands_are_refused_with_their_reason(steered):
    r = steered["refused"]
    assert r["version"] == (T.STEER_REFUSED, T.STEP_REFUSED_VERSION, 0)
    assert r["overlap"] == (T.STEER_REFUSED, T.STEP_REFUSED_OVERLAP, 1)
    assert r["seq"] == (T.STEER_REFUSED, T.STEP_REFUSED_SEQ, 0)


def test_commanded_footsteps_land_where_commanded(steered):
    land = steered["landings"]
    n = 0
    for first, steps in steered["commands"].items():
        for k, f in enumerate(steps):
            got = land[first + k]
            err = math.hypot(got[0] - f["x"], got[1] - f["y"])
            print(f"footstep {first + k} ({f['side']}): landing error {err * 1e3:.2f} mm")
            assert err < LANDING_MAX_M, (first + k, got, f)
            n += 1
    assert n == 4


def test_velocity_steps_advance_by_v_t_step(steered):
    land = steered["landings"]
    # The velocity steps take the walk's t_step as given (the plan-time fit stretches the
    # planned footsteps only: docs/limits.md).
    t_step = load_plan("flat", fit_timing=False).footsteps[0]["t_step"]
    last = steered["last"]
    xs = [land[k][0] for k in range(last + 1, steered["stopped_at"] + 1)]
    assert len(xs) >= 5
    adv = np.diff(xs)
    print("velocity footstep advances [mm]:", np.round(adv * 1e3, 2))
    assert np.all(np.abs(adv - V_X * t_step) < LANDING_MAX_M), adv
