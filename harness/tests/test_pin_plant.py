"""The controller against an independent plant: dcmwalkd in lockstep with Pinocchio's forward
dynamics (`dcmwalk_harness.pin_plant`: the plant loop on the Pinocchio engine, the `pin` wheel's
CRBA, NLE, Jacobians, rigid unilateral sole contacts). tests/integration/controller_loop.rs closes the loop
over dcmwalk's own model (a self-consistency check); here no dcmwalk rigid-body code computes the
plant.

The plant's log row i is tick i + 1 as it was sent: the state after step i, and the contact
wrenches that acted during step i, i.e. those the controller's command i (telemetry row i - 1)
produced.

- standing: the torques the controller sends, applied to Pinocchio's dynamics, give back the
  contact wrenches it commanded and zero acceleration (the KKT solution is unique, so this holds
  only if the controller's dynamics are Pinocchio's), and the robot does not move;
- the flat walk: the plan finishes, every footstep is touched down once, the DCM is tracked, and
  the wrenches the rigid contacts needed stay inside the sole and the friction cone.
"""
import json
import os
import sys

import numpy as np
import pytest

from dcmwalk_harness import ipc_types as T
from dcmwalk_harness import robot
from dcmwalk_harness.angles import quat_to_matrix
from dcmwalk_harness.fake_plant import Child, daemon_binary
from given_timing import given_timing_args
from dcmwalk_harness.telemetry import dcm_error_m, read_csv

PY = sys.executable


def lockstep(tmp_path, scenario, duration):
    """Runs dcmwalkd (scenario) beside the Pinocchio plant; (plant summary, daemon summary,
    plant log, telemetry columns)."""
    inst = f"tpp-{scenario}-{os.getpid()}"
    csv, log = tmp_path / "tel.csv", tmp_path / "plant.npz"
    plant_scenario = "flat" if scenario == "stand" else scenario
    p = Child([PY, "-m", "dcmwalk_harness.pin_plant", "--instance", inst, "--scenario", plant_scenario,
               "--duration", str(duration), "--log", str(log)], str(tmp_path), "pin_plant")
    # The Pinocchio plant gives no accelerometer: the ground-truth state source; the paper's
    # gains (Table 1, K_X 300): this checks the method itself against an independent plant, on
    # the walk's timing as given (given_timing.py) and with the paper's damped-only arms: the
    # `robust` preset's arm hold (`limit_avoidance`, `k_theta` 50: docs/limits.md) moves each
    # shoulder roll out of its avoidance band at the start, which the at-rest bounds below see.
    cfg = given_timing_args(tmp_path)
    with open(cfg[1], "a") as f:
        f.write("limit_avoidance = false\nk_theta = 0.0\n")
    d = Child([daemon_binary(), "--instance", inst, "--scenario", scenario, "--telemetry", str(csv), "--no-rt",
               "--estimator", "ground_truth", "--k-x", "300", *cfg],
              str(tmp_path), "daemon")
    try:
        assert p.wait(300) == 0, f"{p.stdout()}\n{p.stderr()}\n--- daemon:\n{d.stderr()}"
        assert d.wait(30) == 0, d.stderr()
        ps, ds = p.json_line("SUMMARY"), d.json_line("SUMMARY")
    finally:
        d.close()
        p.close()
    return ps, ds, dict(np.load(log)), read_csv(csv)


def commanded_wrenches(tel):
    return (np.stack([tel[f"fr_{c}"] for c in ("fx", "fy", "fz", "mx", "my", "mz")], axis=1),
            np.stack([tel[f"fl_{c}"] for c in ("fx", "fy", "fz", "mx", "my", "mz")], axis=1))


def test_standing_on_pinocchio_dynamics_gives_the_commanded_wrenches(tmp_path):
    ps, ds, log, tel = lockstep(tmp_path, "stand", 2.0)
    n = 2000
    assert ps["ticks"] == ps["answered"] == ds["ticks"] == n and ds["first_fault"] is None
    assert ps["liftoffs"] == 0 and ps["touchdowns"] == 0
    assert np.all(tel["seq"] == np.arange(1, n + 1))
    # Plant row i + 1 holds the wrenches that telemetry row i's command produced.
    fr, fl = commanded_wrenches(tel)
    weight = float(np.sum(fr[0, 2] + fl[0, 2]))
    assert weight == pytest.approx(ps["mass"] * 9.81, rel=2e-6)  # the CSV has 7 digits
    err = max(np.max(np.abs(log["wrench_r"][1:] - fr[:-1])), np.max(np.abs(log["wrench_l"][1:] - fl[:-1])))
    assert err < 1e-6 * weight, f"plant vs commanded wrench differ by {err:.3e} N (weight {weight:.2f} N)"
    # zero acceleration: the base stays at rest (|v| after 2 s of |a| < 1e-6 m/s² would be < 2e-6)
    v_max = max(np.max(np.abs(log["v_base_w"])), np.max(np.abs(log["omega_base_w"])))
    assert v_max < 2e-6, v_max
    drift = np.max(np.linalg.norm(log["r_base_w"] - log["r_base_w"][0], axis=1))
    assert drift < 1e-6, f"base moved {drift:.2e} m"
    e = dcm_error_m(np.stack([tel["dcm_x"], tel["dcm_y"]], 1), np.stack([tel["dcm_des_x"], tel["dcm_des_y"]], 1))
    assert np.max(e) < 1e-6


def sole_margin_and_friction(w, rot):
    """(CoP margin m, friction usage) of world-aligned sole wrenches `w` (n, 6) at sole frames
    of rotation `rot` (n, 3, 3): in the sole frame, against the robot description's rectangle."""
    x0, x1, y0, y1 = robot.sole_rect()
    f = np.einsum("nji,nj->ni", rot, w[:, :3])
    m = np.einsum("nji,nj->ni", rot, w[:, 3:])
    fz = f[:, 2]
    cop_x, cop_y = -m[:, 1] / fz, m[:, 0] / fz
    margin = np.minimum.reduce([cop_x - x0, x1 - cop_x, cop_y - y0, y1 - cop_y])
    return margin, np.hypot(f[:, 0], f[:, 1]) / fz


def test_flat_walk_on_pinocchio_dynamics(tmp_path):
    ps, ds, log, tel = lockstep(tmp_path, "flat", 6.0)
    assert ps["exit"] == 0 and ps["end"] == "done" and ps["ticks"] == ps["answered"] == ds["ticks"] == 6000
    assert ds["first_fault"] is None and ds["plan_finished"], ds
    steps = ds["plan_steps"]
    assert ds["final_step"] == steps == 8
    # each footstep touched down once (the last one brings the feet together), none lost
    assert ps["touchdowns"] == steps and ps["liftoffs"] == steps, ps
    assert ps["max_tilt_deg"] < 2.0
    e = dcm_error_m(np.stack([tel["dcm_x"], tel["dcm_y"]], 1), np.stack([tel["dcm_des_x"], tel["dcm_des_y"]], 1))
    print(json.dumps({"dcm_err_max_mm": float(e.max() * 1e3), "final_mm": float(e[-1] * 1e3)}))
    assert e.max() < 5e-4, f"DCM error {e.max() * 1e3:.3f} mm"  # measured 0.017 mm
    assert e[-1] < 1e-4
    # Where the plant's contacts are the plan's support (all but the ticks around a touch-down
    # or lift-off), Pinocchio's contact wrenches are the ones the controller commanded (plant
    # row i + 1: what telemetry row i's command produced).
    log = {k: v[1:] for k, v in log.items()}
    tel = {k: v[:-1] for k, v in tel.items()}
    sup, c = tel["support"], log["contact"]
    want = {T.SUPPORT_BOTH: (1, 1), T.SUPPORT_RIGHT: (1, 0), T.SUPPORT_LEFT: (0, 1)}  # (right, left)
    same = np.array([tuple(ci) == want[int(si)] for si, ci in zip(sup, c.astype(int))])
    assert same.mean() > 0.95, same.mean()  # measured 0.98
    fr, fl = commanded_wrenches(tel)
    dw = np.maximum(np.abs(log["wrench_r"] - fr).max(axis=1), np.abs(log["wrench_l"] - fl).max(axis=1))[same]
    weight = ps["mass"] * 9.81
    assert dw.max() < 1e-2 * weight and np.median(dw) < 1e-3 * weight, (dw.max(), np.median(dw))
    # The wrenches the rigid contacts needed: CoP inside the sole, within the friction cone.
    mu = robot.friction_mu()
    for k, w in ((0, log["wrench_r"]), (1, log["wrench_l"])):
        loaded = (log["contact"][:, k] > 0) & (w[:, 2] > 1.0)
        rot = np.array([quat_to_matrix(q) for q in log["sole_quat_w"][loaded, k]])
        margin, usage = sole_margin_and_friction(w[loaded], rot)
        assert margin.min() > -1e-3, f"sole {k}: CoP {-margin.min() * 1e3:.2f} mm outside"
        assert usage.max() < mu


def test_pinocchio_engine_push_is_the_point_jacobians_transpose():
    """The engine's push at a base-frame point, as a generalized force, equals J_pᵀ f with J_p
    Pinocchio's Jacobian of that point (a frame added at it) in world axes; the engine refuses
    what it does not model (terrain, perturbations, a position hold)."""
    import pinocchio as pin

    from dcmwalk_harness.engine import EngineError, EngineSetup, Perturbation, make_engine
    from dcmwalk_harness.plant import crouch_posture
    from dcmwalk_harness.scenarios import load_plan

    facts = robot.facts()
    e = make_engine("pinocchio", EngineSetup(robot=robot.DEFAULT, facts=facts))
    e.settle(crouch_posture(e.names), 0.0, "stand")
    t = e.truth()
    assert t.contact_r == t.contact_l == 1 and abs(np.mean([p[2] for p, _ in t.sole_poses])) < 1e-12
    e.q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.2, -0.3, 0.9)).coeffs()  # a turned, tilted base
    f_w, p_b = np.array([3.0, -1.0, 2.0]), np.array([0.02, -0.01, 0.05])
    e.apply_push(f_w, p_b)
    model = e.model.copy()
    base = model.getJointId("root_joint")
    fid = model.addFrame(pin.Frame("push", base, 0, pin.SE3(np.eye(3), p_b), pin.FrameType.OP_FRAME))
    data = model.createData()
    J = pin.computeFrameJacobian(model, data, e.q, fid, pin.LOCAL_WORLD_ALIGNED)
    assert np.allclose(e.f_push, (J.T @ np.concatenate([f_w, np.zeros(3)]))[:6], atol=1e-12)
    e.step()
    assert np.all(e.f_push == 0.0)  # for one step only
    for setup, what in ((EngineSetup(robot=robot.DEFAULT, facts=facts, terrain=tuple(load_plan("stairs").terrain)),
                         "terrain"),
                        (EngineSetup(robot=robot.DEFAULT, facts=facts, perturbation=Perturbation(friction=0.5)),
                         "friction")):
        with pytest.raises(EngineError, match=what):
            make_engine("pinocchio", setup)
    with pytest.raises(EngineError, match="no position hold"):
        e.hold(e.truth().q)
