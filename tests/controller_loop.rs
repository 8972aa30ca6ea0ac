//! The controller against the model's own forward dynamics (no simulator): equilibrium, and the
//! whole flat and stairs plans in closed loop with the DCM tracked within a stated bound.
mod common;
use common::*;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::Support;
use dcmwalk::rbd::{gravity, kinematics, rnea, Data};
use nalgebra::SVector;

fn controller(scenario: Scenario, legs: (f64, f64, f64)) -> (Controller<NJ, NV>, dcmwalk::rbd::RobotState<NJ>) {
    let model = hoap2();
    let s0 = crouch_state(&model, legs);
    let cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    (Controller::new(model, cfg, &s0).expect("setup"), s0)
}

#[test]
fn standing_still_needs_no_momentum_rate_and_gravity_only_torques() {
    let (mut c, s0) = controller(Scenario::Stand, (-30.0, 60.0, -30.0));
    c.tick(0.0, &s0).expect("tick");
    let r = *c.report();
    assert!(r.p_dot_ref_w.norm() < 1e-9, "p_dot_ref = {}", r.p_dot_ref_w);
    assert!(r.l_dot_ref_w.norm() < 1e-12, "l_dot_ref = {}", r.l_dot_ref_w);
    assert!(r.base_residual.norm() < 1e-8, "base residual {}", r.base_residual);
    // Oracle: RNEA at zero acceleration with the same contact wrenches (gravity only).
    let model = hoap2();
    let mut d = Data::<NJ, NV>::new(&model);
    kinematics(&model, &mut d, &s0);
    let f_ext = [
        (model.frame_id("r_sole").unwrap(), r.f_right_w),
        (model.frame_id("l_sole").unwrap(), r.f_left_w),
    ];
    let tau_full = *rnea(&model, &mut d, &SVector::zeros(), &f_ext);
    let g = *gravity(&model, &mut d);
    assert!((tau_full.fixed_rows::<NJ>(6) - r.tau).norm() < 1e-9);
    // The wrenches carry the weight and the base rows of g balance them.
    let fz = r.f_right_w[2] + r.f_left_w[2];
    assert!((fz - c.data().centroidal.mass * 9.81).abs() < 1e-9);
    assert!(tau_full.fixed_rows::<6>(0).norm() < 1e-8, "{}", tau_full.fixed_rows::<6>(0));
    assert!(g.norm() > 1.0);
}

/// Runs a whole plan in closed loop with the model plant; returns (max DCM error, max base residual).
fn closed_loop(scenario: Scenario, legs: (f64, f64, f64)) -> (f64, f64, usize) {
    let (mut c, mut s) = controller(scenario, legs);
    let model = hoap2();
    let (r_sole, l_sole) = (model.frame_id("r_sole").unwrap(), model.frame_id("l_sole").unwrap());
    let mut plant = ModelPlant::new(&model);
    let dt = 1e-3;
    let n = ((c.plan().unwrap().duration() + 0.5) / dt) as usize;
    let (mut e_max, mut res_max) = (0.0f64, 0.0f64);
    let mut steps = 0;
    for k in 0..n {
        let t = k as f64 * dt;
        c.tick(t, &s).unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        let r = *c.report();
        e_max = e_max.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        res_max = res_max.max(r.base_residual.norm());
        steps = steps.max(r.step);
        let contacts: &[_] = match r.support {
            Support::Both => &[r_sole, l_sole],
            Support::Right => &[r_sole],
            Support::Left => &[l_sole],
        };
        let qdd = plant.qdd(&model, &s, &r.tau, contacts);
        integrate(&mut s, &qdd, dt);
    }
    (e_max, res_max, steps)
}

#[test]
fn flat_plan_closed_loop_tracks_the_dcm() {
    let (e, res, steps) = closed_loop(Scenario::Flat, (-30.0, 60.0, -30.0));
    eprintln!("flat: max DCM error {:.3e} m, max base residual {:.2e}, steps {steps}", e, res);
    assert!(e < 2e-3, "DCM error {e}");
    assert!(res < 1e-6, "base residual {res}");
}

#[test]
fn stairs_plan_closed_loop_tracks_the_dcm() {
    let (e, res, steps) = closed_loop(Scenario::Stairs, (-35.0, 70.0, -35.0));
    eprintln!("stairs: max DCM error {:.3e} m, max base residual {:.2e}, steps {steps}", e, res);
    assert!(e < 2e-3, "DCM error {e}");
    assert!(res < 1e-6, "base residual {res}");
}
