//! Blind terrain in the tick (`control.gains.descent`, src/plan/touchdown.rs `LateFoot`,
//! src/plan/replan_foothold.rs): a swing foot without a measured force at its planned touch-down
//! keeps the single support and descends while the plan's time (and so the desired DCM and VRP)
//! is held; the force ends it and the walk resumes later by the wait; a foot that lands off its
//! planned tread moves the later footsteps to its height; a NaN force (not measured) changes
//! nothing, bit for bit (no wait, no foothold re-plan); the `paper` preset has it off and
//! `robust` on; the tick allocates nothing over a walk
//! with late, landed, missed and re-planned touch-downs.
#[allow(unused_imports)] // `common` re-exports plant helpers this test does not use
use crate::common;

use crate::common::*;
use dcmwalk::alloc_count::{count_in, installed};
use dcmwalk::control::{ControlConfig, Gains};
use dcmwalk::controller::{Controller, Scenario};
use dcmwalk::plan::touchdown::Touchdown;
use dcmwalk::plan::{Side, Support};
use dcmwalk::rbd::{posture, RobotState};

fn state() -> RobotState<NJ> {
    flat_crouch()
}

/// The crouch with the left leg stretched (hip, knee, ankle −27°, 54°, −27°): its sole lower
/// than the right's by `left_drop` (m), the base where the crouch has it.
fn left_foot_lower() -> (RobotState<NJ>, f64) {
    let model = hoap2();
    let mut s = state();
    let joints = [
        ("l_hip_pitch", -27.0),
        ("l_knee", 54.0),
        ("l_ankle_pitch", -27.0),
    ];
    let stretched = posture::posture_from_deg(&model, &joints).unwrap();
    for (name, _) in joints {
        let j = model.joint_index(name).unwrap();
        s.theta[j] = stretched[j];
    }
    let mut c = controller(descent_gains());
    c.tick(0.0, &s).unwrap();
    let r = c.report();
    (s, r.r_sole_right_w.z - r.r_sole_left_w.z)
}

fn descent_gains() -> Gains {
    Gains {
        descent: true,
        ..Gains::robust()
    }
}

/// [`descent_gains`] without the step adjustment: the crouch's DCM is not the plan's, and the
/// adjustment would move the footsteps and re-number them.
fn descent_only() -> Gains {
    Gains {
        step_adjust: false,
        ..descent_gains()
    }
}

fn controller(gains: Gains) -> Controller<NJ, NV> {
    let control = ControlConfig {
        gains,
        ..Default::default()
    };
    hoap2_controller(Scenario::Flat, control).expect("setup")
}

/// (right, left) normal forces: `f` on `side`, 60 N on the other.
fn forces(side: Side, f: f64) -> (f64, f64) {
    match side {
        Side::Right => (f, 60.0),
        Side::Left => (60.0, f),
    }
}

#[test]
fn a_late_foot_keeps_descending_while_the_plan_waits_then_lands() {
    let s = state();
    let mut c = controller(descent_only());
    let w = c.plan().unwrap().swings()[1];
    let dt = 1e-3;
    let mut t = 0.0;
    while t < w.t_touch - dt {
        let (fr, fl) = forces(w.to.side, if t < w.t_lift { 60.0 } else { 0.0 });
        c.set_foot_forces(fr, fl);
        c.tick(t, &s).unwrap();
        t += dt;
    }
    assert_ne!(c.report().support, Support::Both);
    // The first tick at or past the planned touch-down without the force (1 N < 5 N): late.
    let (fr, fl) = forces(w.to.side, 1.0);
    c.set_foot_forces(fr, fl);
    while !matches!(c.report().touchdown, Touchdown::Late { .. }) {
        assert!(t < w.t_touch + dt, "not late at {t}");
        c.tick(t, &s).unwrap();
        t += dt;
    }
    t -= dt;
    let held = *c.report();
    // 120 ms past the planned touch-down, no force: still single support, the desired DCM and
    // VRP held, the swing foot's reference going down (its error grows: the crouch stands still).
    let mut err_prev = held.swing_error_m;
    for k in 1..=120 {
        c.tick(t + k as f64 * dt, &s).unwrap();
        let r = c.report();
        assert!(
            matches!(r.touchdown, Touchdown::Late { .. }),
            "{k}: {:?}",
            r.touchdown
        );
        assert_ne!(r.support, Support::Both, "{k}: the foot is in the air");
        assert_eq!(
            r.r_dcm_des_w, held.r_dcm_des_w,
            "{k}: the desired DCM waits"
        );
        assert_eq!(
            r.r_vrp_des_w, held.r_vrp_des_w,
            "{k}: the desired VRP waits"
        );
        assert_eq!(r.plan_lag_s, 0.0);
        // (The descent, 0.3 m/s after a 20 ms ramp, stops 25 mm down at ~0.1 s.)
        if (30..80).contains(&k) {
            assert!(
                r.swing_error_m > err_prev,
                "{k}: the foot reference descends"
            );
        }
        err_prev = r.swing_error_m;
    }
    t += 121.0 * dt;
    // The force: the touch-down; double support from the planned touch-down on, 121 ms late.
    let (fr, fl) = forces(w.to.side, 30.0);
    c.set_foot_forces(fr, fl);
    c.tick(t, &s).unwrap();
    let r = c.report();
    assert!(
        matches!(r.touchdown, Touchdown::Landed { t_over } if t_over > 0.12),
        "{:?}",
        r.touchdown
    );
    assert_eq!(r.support, Support::Both);
    assert!(
        (r.plan_lag_s - (t - w.t_touch)).abs() < 1e-9,
        "{}",
        r.plan_lag_s
    );
    assert!(
        (r.r_dcm_des_w - held.r_dcm_des_w).norm() < 1e-6,
        "the DCM reference is continuous"
    );
    assert_eq!(
        r.foothold_dz_m, 0.0,
        "the crouch's foot is on its planned tread"
    );
}

#[test]
fn a_foot_landing_off_its_tread_moves_the_later_footsteps() {
    let (s, drop) = left_foot_lower();
    assert!(drop > 0.004 && drop < 0.03, "left sole {drop} m lower");
    let mut c = controller(descent_only());
    let plan0 = c.plan().unwrap().clone();
    // Footstep 1 is the left foot's (the walk swings the left first).
    let w = plan0.swings()[0];
    assert_eq!(w.to.side, Side::Left);
    c.set_foot_forces(60.0, 60.0);
    let mut t = 0.0;
    while t <= w.t_touch + 2e-3 {
        c.tick(t, &s).unwrap();
        t += 1e-3;
    }
    let r = c.report();
    assert!(
        (r.foothold_dz_m + drop).abs() < 1e-3,
        "re-planned {} m",
        r.foothold_dz_m
    );
    let p = c.current_plan();
    assert_eq!(p.n_steps(), plan0.n_steps() - 1);
    for (a, b) in p.footsteps().iter().zip(&plan0.footsteps()[1..]) {
        assert!((a.r_sole_w.z - b.r_sole_w.z - r.foothold_dz_m).abs() < 1e-12);
    }
    // The walk's timing kept: the next touch-down where it was planned.
    assert!((p.swings()[0].t_touch - plan0.swings()[1].t_touch).abs() < 1e-9);
    assert_eq!(c.steering().completed, 1);
}

/// Not measured (NaN): neither a wait nor a foothold re-plan, even with the left sole lower than
/// its tread at its touch-down (the plan's time is not a sensed contact): bit for bit off.
#[test]
fn a_nan_force_changes_nothing_and_paper_has_it_off() {
    // Three controllers' worth of stack (the crouch's, on, off): a thread with room for them.
    std::thread::Builder::new()
        .stack_size(32 << 20)
        .spawn(nan_force_changes_nothing)
        .expect("thread")
        .join()
        .expect("the comparison's thread");
}

fn nan_force_changes_nothing() {
    assert!(!Gains::paper().descent);
    let (s, _) = left_foot_lower();
    let mut on = controller(descent_gains());
    let mut off = controller(Gains {
        descent: false,
        ..Gains::robust()
    });
    let dur = on.plan().unwrap().duration();
    let mut t = 0.0;
    while t < dur + 0.2 {
        for c in [&mut on, &mut off] {
            c.set_foot_forces(f64::NAN, f64::NAN);
            c.tick(t, &s).unwrap();
        }
        let (a, b) = (on.report(), off.report());
        assert_eq!(a.tau, b.tau, "t = {t}");
        assert_eq!(a.r_dcm_des_w, b.r_dcm_des_w, "t = {t}");
        assert_eq!(a.plan_lag_s, 0.0);
        t += 2e-3;
    }
}

/// Forces that make every touch-down late: 0 N on both feet in the first 0.3 s of every
/// second, the feet loaded otherwise (some holds land, some run past the bound: missed).
#[test]
fn the_tick_with_late_touchdowns_allocates_nothing() {
    assert!(installed(), "the counting allocator must see a Vec");
    let (s, _) = left_foot_lower();
    let mut c = controller(descent_gains());
    let dur = c.plan().unwrap().duration();
    c.tick(0.0, &s).unwrap();
    let (mut late, mut landed, mut missed, mut moved) = (false, false, false, false);
    let mut allocations = 0;
    let mut t = 1e-3;
    while t < dur + 2.0 {
        let f = if t.fract() < 0.3 { 0.0 } else { 60.0 };
        c.set_foot_forces(f, f);
        let (res, n) = count_in(|| c.tick(t, &s));
        res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        allocations += n;
        let r = c.report();
        late |= matches!(r.touchdown, Touchdown::Late { .. });
        landed |= matches!(r.touchdown, Touchdown::Landed { t_over } if t_over > 0.0);
        missed |= r.touchdown == Touchdown::Missed;
        moved |= r.foothold_dz_m != 0.0;
        t += 1e-3;
    }
    assert!(
        late && landed && missed && moved,
        "late {late}, landed {landed}, missed {missed}, moved {moved}"
    );
    assert_eq!(allocations, 0);
    assert!(c.report().finished);
}
