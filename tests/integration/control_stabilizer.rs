//! The stabilizer extras of the controller (not in the paper; off in the `paper` preset): the
//! landing rule (an early touch-down measured by the F/T makes the rest of the single support
//! double support), the CoP hold of the reference VRP, the DCM integral, and their config errors.
#[allow(unused_imports)] // `common` re-exports plant helpers this test does not use
use crate::common;

use crate::common::*;
use dcmwalk::control::dcm::cop_shift;
use dcmwalk::control::{ControlConfig, Gains};
use dcmwalk::controller::{Controller, Scenario, SetupError};
use dcmwalk::plan::Support;
use dcmwalk::rbd::RobotState;

fn state() -> RobotState<NJ> {
    flat_crouch()
}

fn controller(gains: Gains) -> Result<Controller<NJ, NV>, SetupError> {
    let control = ControlConfig {
        gains,
        ..Default::default()
    };
    hoap2_controller(Scenario::Flat, control)
}

/// Planned lift-off and touch-down of the first footstep.
fn first_swing(c: &Controller<NJ, NV>) -> (f64, f64) {
    let sw = &c.plan().expect("a walking plan").swings()[0];
    (sw.t_lift, sw.t_touch)
}

#[test]
fn an_early_touchdown_in_the_window_makes_double_support_until_the_step_ends() {
    let s = state();
    // The walk's timing as given: 20 ms after lift-off the fit's longer first swing has moved
    // the foot by less than the 0.1 mm this test needs to tell the swing from standing.
    let landing = Gains {
        landing: true,
        cop_hold: false,
        fit_timing: false,
        ..Gains::robust()
    };
    let mut c = controller(landing).unwrap();
    let (t_lift, t_touch) = first_swing(&c);
    c.tick(0.0, &s).unwrap();
    let swing_fz = |c: &Controller<NJ, NV>| match c.report().support {
        Support::Right => c.report().f_left_w[2],
        Support::Left => c.report().f_right_w[2],
        Support::Both => f64::NAN,
    };
    // Loaded before the window: the planned swing (the swing foot gets no wrench).
    c.set_foot_forces(50.0, 50.0);
    c.tick(t_lift + 0.02, &s).unwrap();
    assert_ne!(c.report().support, Support::Both);
    assert!(!c.report().early_touchdown);
    assert_eq!(swing_fz(&c), 0.0);
    assert!(
        c.report().swing_error_m > 1e-4,
        "the crouch is not on the swing trajectory"
    );
    let t = t_touch - 0.03;
    // In the window: not measured (NaN) or below the threshold is no touch-down.
    for f in [f64::NAN, 5.0] {
        c.set_foot_forces(f, f);
        c.tick(t, &s).unwrap();
        assert!(!c.report().early_touchdown, "force {f}");
    }
    c.set_foot_forces(50.0, 50.0);
    c.tick(t, &s).unwrap();
    let r = c.report();
    assert!(r.early_touchdown);
    assert_ne!(
        r.support,
        Support::Both,
        "the report keeps the plan's support"
    );
    // Both feet are contacts of task 1 (no swing task); the lever rule's share of the landed
    // foot follows the desired VRP (still at the stance foot: 0), so the load moves over smoothly.
    assert_eq!(r.swing_error_m, 0.0, "no swing task after the touch-down");
    assert_eq!(swing_fz(&c), 0.0);
    // Latched for the rest of the step, even when the force drops.
    c.set_foot_forces(0.0, 0.0);
    c.tick(t_touch - 0.01, &s).unwrap();
    assert!(c.report().early_touchdown);
    // Off (the paper preset): the same forces change nothing.
    let mut off = controller(Gains::paper()).unwrap();
    off.set_foot_forces(50.0, 50.0);
    off.tick(t, &s).unwrap();
    assert!(!off.report().early_touchdown);
    assert!(off.report().swing_error_m > 1e-4);
}

/// Horizontal position of `p` in the frame of the stance sole (yaw 0 on the paper's walk).
fn in_sole(c: &Controller<NJ, NV>, p: &nalgebra::Vector3<f64>) -> (f64, f64) {
    let r = c.report();
    let sole = match r.support {
        Support::Right => r.r_sole_right_w,
        _ => r.r_sole_left_w,
    };
    (p.x - sole.x, p.y - sole.y)
}

#[test]
fn the_cop_hold_keeps_the_commanded_cop_on_the_inset_sole() {
    // The robot standing still while the plan walks: the DCM error grows, the VRP runs out.
    let s = state();
    let hold = Gains::robust();
    assert!(hold.cop_hold, "the robust preset holds the CoP");
    let mut free = controller(Gains {
        cop_hold: false,
        ..hold
    })
    .unwrap();
    let mut held = controller(hold).unwrap();
    let (t_lift, t_touch) = first_swing(&free);
    let sole = common::hoap2_sole();
    let d = hold.cop_hold_inset;
    let mut n_held = 0;
    for k in 0..20 {
        let t = t_lift + (t_touch - t_lift) * (k as f64 + 0.5) / 20.0;
        free.tick(t, &s).unwrap();
        held.tick(t, &s).unwrap();
        // The CoP the held wrench asks for: the VRP shifted by the angular-momentum rate.
        let f_z = held.data().centroidal.mass * common::G;
        let cop = held.report().r_vrp_ref_w + cop_shift(&held.report().l_dot_ref_w, f_z);
        let (x, y) = in_sole(&held, &cop);
        let tol = 1e-12;
        assert!(
            x >= sole.x_min + d - tol
                && x <= sole.x_max - d + tol
                && y >= sole.y_min + d - tol
                && y <= sole.y_max - d + tol,
            "t {t}: held VRP at ({x}, {y}) in the sole"
        );
        let cop_free = free.report().r_vrp_ref_w + cop_shift(&free.report().l_dot_ref_w, f_z);
        let (xf, yf) = in_sole(&free, &cop_free);
        let outside = xf < sole.x_min + d
            || xf > sole.x_max - d
            || yf < sole.y_min + d
            || yf > sole.y_max - d;
        assert_eq!(held.report().vrp_held, outside, "t {t}: ({xf}, {yf})");
        n_held += usize::from(outside);
        assert!(!free.report().vrp_held);
    }
    assert!(
        n_held > 0,
        "the test walk never ran the VRP out of the sole"
    );
}

#[test]
fn the_dcm_integral_grows_with_the_error_and_reports_its_bound() {
    let s = state();
    let g = Gains {
        k_xi: 100.0,
        xi_leak: 0.0,
        xi_max: 2e-4,
        cop_hold: false, // a held VRP would freeze the integral
        ..Gains::robust()
    };
    let mut c = controller(g).unwrap();
    let mut sat_at = None;
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        c.tick(t, &s).unwrap();
        let r = c.report();
        if r.dcm_integral_saturated && sat_at.is_none() {
            sat_at = Some(t);
        }
        assert!(r.dcm_integral_w.x.abs() <= g.xi_max && r.dcm_integral_w.y.abs() <= g.xi_max);
    }
    assert!(
        sat_at.is_some(),
        "a robot standing still behind the plan saturates the integral"
    );
    // The paper preset has none.
    let mut p = controller(Gains::paper()).unwrap();
    p.tick(0.0, &s).unwrap();
    p.tick(0.5, &s).unwrap();
    assert_eq!(p.report().dcm_integral_w, nalgebra::Vector3::zeros());
    assert!(!p.report().dcm_integral_saturated && !p.report().vrp_held);
}

#[test]
fn bad_stabilizer_settings_are_setup_errors_naming_the_gain() {
    for (g, word) in [
        (
            Gains {
                k_xi: -1.0,
                ..Gains::robust()
            },
            "gains.k_xi",
        ),
        (
            Gains {
                xi_max: f64::NAN,
                ..Gains::robust()
            },
            "gains.xi_max",
        ),
        (
            Gains {
                cop_hold_inset: 0.04,
                ..Gains::robust()
            },
            "cop_hold_inset",
        ),
    ] {
        let e = controller(g).err().expect("a setup error").to_string();
        assert!(e.contains(word), "{e}");
    }
}
