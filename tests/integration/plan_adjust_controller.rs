//! The step adjustment in the controller's tick (`control.gains.step_adjust`, on in `robust`):
//! a DCM error the ankles cannot take moves the footstep in the air (reported, the plan
//! changed, the step count unchanged), standing with the DCM outside the feet makes a recovery
//! walk, and none of those ticks allocates; off in `paper`.
#[allow(unused_imports)]
use crate::common;
use crate::common::*;
use dcmwalk::alloc_count::count_in;
use dcmwalk::control::{ControlConfig, GainPreset, Gains};
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::adjust::AdjustReason;
use dcmwalk::rbd::RobotState;
use glam::DVec3;

fn controller(scenario: Scenario, gains: Gains) -> (Controller<NJ, NV>, RobotState<NJ>) {
    let s0 = crouch_state(&hoap2(), (-30.0, 60.0, -30.0));
    let cfg = ControllerConfig {
        scenario,
        control: ControlConfig {
            preset: GainPreset::Robust,
            gains,
            ..Default::default()
        },
        walk: None,
        fitted_timing: None,
    };
    (Controller::new(hoap2_spec(), cfg, &s0).expect("setup"), s0)
}

/// The `robust` gains: the step adjustment on (`control.gains.step_adjust`).
fn adjusting() -> Gains {
    let g = Gains::robust();
    assert!(g.step_adjust, "on in the robust preset");
    g
}

/// The crouch with the base moving at `v` (m/s): a DCM `v / ω` away from the CoM.
fn moving(s0: &RobotState<NJ>, v: DVec3) -> RobotState<NJ> {
    RobotState { v_base_w: v, ..*s0 }
}

#[test]
fn a_dcm_error_in_single_support_moves_the_footstep_without_allocating() {
    let (mut c, s0) = controller(Scenario::Flat, adjusting());
    let plan0 = c.current_plan().clone();
    let sw = plan0.swings()[2];
    // The robot where the plan has its DCM early in the third swing (the crouch moved there),
    // moving outward (+y for the left swing foot) at 0.25 m/s: the DCM 39 mm out.
    let xi = plan0.sample(sw.t_lift + 0.05).xi_w;
    let com0 = plan0.initial_vrp();
    let mut s = moving(&s0, DVec3::new(0.0, 0.25, 0.0));
    s.r_base_w += DVec3::new(xi.x - com0.x, xi.y - com0.y, 0.0);
    c.tick(0.0, &s0).expect("warm-up");
    let mut reasons = Vec::with_capacity(64);
    let mut allocations = 0;
    // The first 0.1 s of the swing (before the capture shortens it).
    let n = 100;
    for k in 0..n {
        let t = sw.t_lift + 1e-3 * k as f64;
        let (r, a) = count_in(|| c.tick(t, &s));
        r.unwrap_or_else(|e| panic!("tick at {t}: {e}"));
        allocations += a;
        let reason = c.report().adjust_reason;
        if reasons.last() != Some(&reason) {
            reasons.push(reason);
        }
    }
    assert_eq!(allocations, 0, "{allocations} allocations in {n} ticks");
    assert!(
        reasons.iter().any(|r| matches!(
            r,
            AdjustReason::Moved | AdjustReason::Retimed | AdjustReason::Reach
        )),
        "{reasons:?}"
    );
    // The footstep in the air moved outward, the plan's with it; the walk's step count and
    // the footstep's number stay.
    let r = *c.report();
    assert!(
        r.adjust_footstep_w.y > sw.to.r_sole_w.y + 0.01,
        "{:?}",
        r.adjust_footstep_w
    );
    let t = sw.t_lift + 0.1;
    let now = c.current_plan().swing_at(t).expect("in the air");
    assert!((now.swing.to.r_sole_w - r.adjust_footstep_w).norm() < 1e-12);
    assert_eq!(r.step, 3);
    assert_eq!(c.steering().planned, plan0.n_steps());
    // The last 20 ms of the swing are frozen: the report gives the footstep the swing has.
    let t = now.swing.t_touch - 0.01;
    c.tick(t, &s).expect("tick");
    let r = *c.report();
    assert_eq!(r.adjust_reason, AdjustReason::Frozen);
    let to = c.current_plan().swing_at(t).expect("in the air").swing;
    assert!((to.to.r_sole_w - r.adjust_footstep_w).norm() < 1e-12);
    assert!((r.adjust_t_touch - to.t_touch).abs() < 1e-12);
}

#[test]
fn standing_with_the_dcm_outside_the_feet_takes_a_step() {
    // On a thread with room for the controller and its re-plans on the stack (the test
    // harness's 2 MiB were short by a few kB in the debug build once `SwingTrajectory` grew).
    std::thread::Builder::new()
        .stack_size(32 << 20)
        .spawn(standing_step)
        .expect("thread")
        .join()
        .expect("the test's thread");
}

fn standing_step() {
    let (mut c, s0) = controller(Scenario::Stand, adjusting());
    c.tick(0.0, &s0).expect("warm-up");
    // Forward at 0.4 m/s: the DCM 63 mm ahead, beyond the toes.
    let s = moving(&s0, DVec3::new(0.4, 0.0, 0.0));
    let (r, allocations) = count_in(|| c.tick(0.5, &s));
    r.expect("tick");
    assert_eq!(allocations, 0);
    assert_eq!(c.report().adjust_reason, AdjustReason::Standing);
    let plan = c.current_plan();
    assert_eq!(
        plan.n_steps(),
        2,
        "a capture step and the other foot beside it"
    );
    assert!(
        plan.footsteps()[0].r_sole_w.x > 0.03,
        "{:?}",
        plan.footsteps()[0]
    );
    // The standing plan before: the DCM inside the feet takes no step.
    let (mut c, s0) = controller(Scenario::Stand, adjusting());
    c.tick(0.5, &moving(&s0, DVec3::new(0.1, 0.0, 0.0)))
        .expect("tick");
    assert_eq!(c.current_plan().n_steps(), 0);
}

#[test]
fn off_in_the_paper_preset() {
    let (mut c, s0) = controller(Scenario::Flat, Gains::paper());
    let sw = c.current_plan().swings()[2];
    let s = moving(&s0, DVec3::new(0.0, 0.25, 0.0));
    for k in 0..100 {
        c.tick(sw.t_lift + 1e-3 * k as f64, &s).expect("tick");
        assert_eq!(c.report().adjust_reason, AdjustReason::Off);
    }
    assert_eq!(c.current_plan().swings()[2], sw);
}
