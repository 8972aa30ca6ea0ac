//! Blind terrain's pure pieces (src/plan/touchdown.rs): the late foot's bounded descent is C²
//! (finite differences, and at rest where the swing ends), never faster than its bound, stops at
//! its depth; the touch-down tracker classifies early, on-time, late and missed contacts and
//! latches a contact for its step. In the tick's terms ([`LateFoot`]): a late foot holds the
//! plan's time (the desired DCM and VRP unchanged) while its descent goes on, the measured force
//! resumes the plan at the planned touch-down, a NaN force changes nothing; the foothold re-plan
//! (src/plan/replan_foothold.rs) moves the later footsteps to the measured height with the
//! desired DCM state and the VRP continuous at the swap. Foot damping (src/control/foot_damping.rs) on a model of a
//! sole pressed on tilted ground converges like the closed-form first-order system.

#[allow(unused_imports)]
use crate::common;

use dcmwalk::control::foot_damping::{FootDamping, FootDampingGains};
use dcmwalk::plan::touchdown::{
    Descent, LateFoot, Touchdown, TouchdownLimits, TouchdownTracker, HOLD_BEFORE_TOUCH_S,
};
use dcmwalk::plan::{flat, FlatParams, Plan, PlanParams, Side, StepTiming, Support};
use nalgebra::Vector3;

fn check_descent(d: &Descent) {
    let t_end = d.duration();
    assert!(t_end > 0.0);
    let h = 1e-6;
    let n = 400;
    let mut v_peak: f64 = 0.0;
    for k in 0..=n {
        let t = -0.05 + (t_end + 0.1) * k as f64 / n as f64;
        let (m, c, p) = (d.at(t - h), d.at(t), d.at(t + h));
        assert!(((p[0] - m[0]) / (2.0 * h) - c[1]).abs() < 1e-6, "ż at {t}");
        assert!(
            ((p[1] - m[1]) / (2.0 * h) - c[2]).abs() < 1e-4 * (1.0 + c[2].abs()),
            "z̈ at {t}"
        );
        assert!(c[0] <= 0.0 && c[0] >= -d.depth_max - 1e-15, "z at {t}");
        assert!(c[1] <= 0.0, "the foot never goes back up ({t})");
        v_peak = v_peak.max(-c[1]);
    }
    assert!(v_peak <= d.v_max + 1e-12, "{v_peak}");
    // At rest where the swing ends (t = 0) and where the descent ends.
    assert_eq!(d.at(0.0), [0.0, 0.0, 0.0]);
    let end = d.at(t_end);
    assert!((end[0] + d.depth_max).abs() < 1e-12 && end[1].abs() < 1e-12 && end[2].abs() < 1e-9);
    assert_eq!(d.at(t_end + 1.0), [-d.depth_max, 0.0, 0.0]);
    // Continuity at the ramp ends (one-sided differences of z agree).
    for t in [d.t_ramp, t_end - d.t_ramp, t_end] {
        let (b, f) = (
            (d.at(t)[0] - d.at(t - h)[0]) / h,
            (d.at(t + h)[0] - d.at(t)[0]) / h,
        );
        assert!((b - f).abs() < 1e-5, "ż jumps at {t}");
        let (b, f) = (
            (d.at(t)[1] - d.at(t - h)[1]) / h,
            (d.at(t + h)[1] - d.at(t)[1]) / h,
        );
        assert!((b - f).abs() < 1e-2, "z̈ jumps at {t}");
    }
}

#[test]
fn the_descent_is_c2_bounded_and_stops_at_its_depth() {
    // Cruise at v_max (25 mm at 0.1 m/s, 30 ms ramps), and a depth too small for it.
    let full = Descent {
        v_max: 0.1,
        t_ramp: 0.03,
        depth_max: 0.025,
    };
    check_descent(&full);
    // 0.03 s ramps, 0.22 s cruise: 0.28 s.
    assert!((full.duration() - 0.28).abs() < 1e-12);
    let shallow = Descent {
        v_max: 0.1,
        t_ramp: 0.03,
        depth_max: 0.002,
    };
    check_descent(&shallow);
    assert!((shallow.duration() - 0.06).abs() < 1e-12);
    assert_eq!(
        Descent {
            depth_max: 0.0,
            ..full
        }
        .at(0.1),
        [0.0, 0.0, 0.0]
    );
}

fn limits() -> TouchdownLimits {
    TouchdownLimits {
        force_n: 5.0,
        early_window_s: 0.1,
        descent: Descent {
            v_max: 0.1,
            t_ramp: 0.03,
            depth_max: 0.025,
        },
        wait_max_s: 0.05,
    }
}

#[test]
fn touchdowns_are_early_on_time_late_or_missed() {
    let lim = limits();
    let t_touch = 2.0;
    // A brush before the window is no contact; in the window it is an early one, latched.
    let mut tr = TouchdownTracker::default();
    assert_eq!(tr.update(3, 1.8, t_touch, 20.0, &lim), Touchdown::Swinging);
    assert_eq!(
        tr.update(3, 1.92, t_touch, 1.0, &lim),
        Touchdown::Descending
    );
    assert_eq!(
        tr.update(3, 1.95, t_touch, 8.0, &lim),
        Touchdown::Early { t: 1.95 }
    );
    assert_eq!(
        tr.update(3, 2.1, t_touch, 0.0, &lim),
        Touchdown::Early { t: 1.95 }
    );
    // The next step starts afresh.
    assert_eq!(tr.update(4, 2.1, 2.5, 0.0, &lim), Touchdown::Swinging);
    // Late: no force at the planned time; the contact when it comes.
    let mut tr = TouchdownTracker::default();
    assert_eq!(
        tr.update(1, 2.0, t_touch, 0.5, &lim),
        Touchdown::Late { t_over: 0.0 }
    );
    assert!(!Touchdown::Late { t_over: 0.1 }.is_contact());
    let late = tr.update(1, 2.12, t_touch, 6.0, &lim);
    assert!(matches!(late, Touchdown::Landed { t_over } if (t_over - 0.12).abs() < 1e-12));
    assert!(late.is_contact());
    assert_eq!(tr.update(1, 2.2, t_touch, 0.0, &lim), late);
    // On time.
    let mut tr = TouchdownTracker::default();
    assert_eq!(
        tr.update(1, 2.0, t_touch, 9.0, &lim),
        Touchdown::Landed { t_over: 0.0 }
    );
    // Missed: past the descent (0.28 s) and the wait (0.05 s).
    let mut tr = TouchdownTracker::default();
    assert!(matches!(
        tr.update(1, 2.32, t_touch, 0.0, &lim),
        Touchdown::Late { .. }
    ));
    assert_eq!(tr.update(1, 2.34, t_touch, 0.0, &lim), Touchdown::Missed);
    assert_eq!(tr.update(1, 2.5, t_touch, 50.0, &lim), Touchdown::Missed);
    // Not measured (NaN): the plan's timing, never early, never late.
    let mut tr = TouchdownTracker::default();
    assert_eq!(
        tr.update(1, 1.95, t_touch, f64::NAN, &lim),
        Touchdown::Descending
    );
    assert_eq!(
        tr.update(1, 2.0, t_touch, f64::NAN, &lim),
        Touchdown::Landed { t_over: 0.0 }
    );
}

#[test]
fn foot_damping_turns_the_sole_onto_tilted_ground() {
    // A sole on ground tilted by α (roll 3°, pitch −2°) with rotational contact stiffness k_c:
    // the measured moment exceeds the commanded one by k_c (α − θ). The law then is the ODE
    // θ̇ = A k_c (α − θ) − θ/T: θ(t) = θ∞ (1 − e^{−λt}), λ = A k_c + 1/T, θ∞ = A k_c α / λ.
    let g = FootDampingGains {
        admittance: 0.5,
        leak_s: 2.0,
        max_rad: 0.2,
    };
    let (k_c, alpha) = (20.0, [3f64.to_radians(), -2f64.to_radians()]);
    let tau_des = [0.3, -0.1];
    let dt = 1e-3;
    let mut fd = FootDamping::default();
    let lambda = g.admittance * k_c + 1.0 / g.leak_s;
    for k in 1..=1500 {
        let meas = [0, 1].map(|a| tau_des[a] + k_c * (alpha[a] - fd.theta[a]));
        fd.update(&meas, &tau_des, dt, &g);
        let t = k as f64 * dt;
        for (theta, alpha) in fd.theta.iter().zip(alpha) {
            let inf = g.admittance * k_c * alpha / lambda;
            let want = inf * (1.0 - (-lambda * t).exp());
            assert!((theta - want).abs() < 0.01 * alpha.abs(), "{t}: {fd:?}");
        }
    }
    assert!(!fd.saturated);
    // The bound, and a non-finite measurement leaves θ as it is.
    let tight = FootDampingGains { max_rad: 0.01, ..g };
    let mut fd = FootDamping::default();
    for _ in 0..1000 {
        fd.update(&[1.0, -1.0], &[0.0, 0.0], dt, &tight);
    }
    assert_eq!(fd.theta, [0.01, -0.01]);
    assert!(fd.saturated && fd.theta_dot == [0.0, 0.0]);
    let before = fd.theta;
    fd.update(&[f64::NAN, 0.0], &[0.0, 0.0], dt, &tight);
    assert_eq!(fd.theta, before);
    // No leak: the integral of the error.
    let free = FootDampingGains {
        leak_s: f64::INFINITY,
        ..g
    };
    let mut fd = FootDamping::default();
    for _ in 0..100 {
        fd.update(&[0.2, 0.0], &[0.0, 0.1], dt, &free);
    }
    assert!((fd.theta[0] - 0.5 * 0.2 * 0.1).abs() < 1e-12);
    assert!((fd.theta[1] + 0.5 * 0.1 * 0.1).abs() < 1e-12);
}

fn flat_plan() -> (Plan, PlanParams, Vec<StepTiming>) {
    let params = PlanParams::flat(0.240, 9.81);
    let initial = common::hoap2_initial_feet();
    let c0 = initial.midpoint_w() + Vector3::new(-0.0123, 0.0004, 0.240);
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let timing = vec![StepTiming::uniform(&params); steps.len()];
    let plan = Plan::with_timing(&params, &initial, &steps, &timing, &c0).unwrap();
    (plan, params, timing)
}

/// The normal forces (right, left) with `f` on the foot of `side` and 60 N on the other.
fn forces(side: Side, f: f64) -> [f64; 2] {
    match side {
        Side::Right => [f, 60.0],
        Side::Left => [60.0, f],
    }
}

#[test]
fn a_late_foot_holds_the_plan_descends_and_lands() {
    let (plan, _, _) = flat_plan();
    let lim = limits();
    let w = plan.swings()[2];
    let mut late = LateFoot::default();
    let dt = 1e-3;
    // In the air to the planned touch-down: the plan's own time.
    let mut t = w.t_touch - 0.05;
    while t < w.t_touch {
        let st = late.plan_time(&plan, 0, t, &forces(w.to.side, 0.0), &lim);
        assert_eq!(st.t_plan, t);
        assert!(st.late.is_none());
        t += dt;
    }
    // No force: held just before the touch-down, single support, the foot going down.
    let held = plan.sample(w.t_touch - HOLD_BEFORE_TOUCH_S);
    assert_ne!(held.support, Support::Both);
    let mut z_prev = 0.0;
    let t_land = w.t_touch + 0.15;
    while t < t_land {
        let st = late.plan_time(&plan, 0, t, &forces(w.to.side, 1.0), &lim);
        assert!(
            matches!(st.touchdown, Touchdown::Late { .. }),
            "{t}: {st:?}"
        );
        assert_eq!(st.t_plan, w.t_touch - HOLD_BEFORE_TOUCH_S, "the plan waits");
        let s = plan.sample(st.t_plan);
        assert_eq!(s.xi_w, held.xi_w);
        assert_eq!(s.r_vrp_w, held.r_vrp_w);
        let d = st.late.unwrap();
        assert!(
            d[0] <= z_prev && d[1] >= -lim.descent.v_max - 1e-12,
            "{t}: {d:?}"
        );
        z_prev = d[0];
        t += dt;
    }
    assert!(z_prev < -0.01, "descended {z_prev} m in 0.15 s");
    // The force: the touch-down; the plan resumes at the planned touch-down, later by the wait.
    let st = late.plan_time(&plan, 0, t, &forces(w.to.side, 20.0), &lim);
    assert!(
        matches!(st.touchdown, Touchdown::Landed { t_over } if (t_over - (t - w.t_touch)).abs() < 1e-12)
    );
    assert!((st.t_plan - w.t_touch).abs() < 1e-12);
    assert!((late.lag_s - (t - w.t_touch)).abs() < 1e-12);
    assert_eq!(plan.sample(st.t_plan).support, Support::Both);
    // The walk goes on at the plan's time less the wait, the next touch-down on time.
    let lag = late.lag_s;
    let next = plan.swings()[3];
    for k in 1..=100 {
        let tk = t + k as f64 * dt;
        let st = late.plan_time(&plan, 0, tk, &forces(next.to.side, 0.0), &lim);
        assert!((st.t_plan - (tk - lag)).abs() < 1e-12 && st.late.is_none());
    }
    let st = late.plan_time(
        &plan,
        0,
        next.t_touch + lag,
        &forces(next.to.side, 30.0),
        &lim,
    );
    assert!(matches!(st.touchdown, Touchdown::Landed { t_over } if t_over.abs() < 1e-9));
    assert_eq!(late.lag_s, lag);
}

#[test]
fn a_missed_foot_lets_the_plan_go_on_and_a_nan_force_changes_nothing() {
    let (plan, _, _) = flat_plan();
    let lim = limits();
    let w = plan.swings()[1];
    let mut late = LateFoot::default();
    let bound = lim.descent.duration() + lim.wait_max_s;
    let mut t = w.t_touch;
    let mut last = None;
    while t < w.t_touch + bound + 0.01 {
        last = Some(late.plan_time(&plan, 0, t, &forces(w.to.side, 0.0), &lim));
        t += 1e-3;
    }
    let st = last.unwrap();
    assert_eq!(st.touchdown, Touchdown::Missed);
    assert!(st.late.is_none());
    assert!(
        late.lag_s > bound && late.lag_s < bound + 0.01,
        "{}",
        late.lag_s
    );
    // NaN (not measured): every tick of the walk at the plan's time, nothing held.
    let mut late = LateFoot::default();
    let mut t = 0.0;
    while t < plan.duration() + 0.5 {
        let st = late.plan_time(&plan, 0, t, &[f64::NAN; 2], &lim);
        assert_eq!(st.t_plan, t);
        assert!(st.late.is_none() && st.touchdown != Touchdown::Missed);
        t += 1e-3;
    }
    assert_eq!(late.lag_s, 0.0);
}

#[test]
fn the_foothold_replan_moves_the_later_footsteps_with_the_dcm_continuous() {
    let (plan, params, timing) = flat_plan();
    let k = 2;
    let dz = -0.015;
    let (new, _) = plan.replan_foothold(k, dz, &params, &timing).unwrap();
    assert_eq!(new.n_steps(), plan.n_steps() - k - 1);
    for (a, b) in new.footsteps().iter().zip(&plan.footsteps()[k + 1..]) {
        assert!((a.r_sole_w - b.r_sole_w - Vector3::new(0.0, 0.0, dz)).norm() < 1e-12);
        assert_eq!(a.side, b.side);
    }
    // The next swing starts from the landed foot's measured height... for the foot that landed
    // (its next swing is footstep k + 2) and the other from where it stands.
    let landed = plan.swings()[k].to;
    let next_of_landed = new
        .swings()
        .iter()
        .find(|w| w.to.side == landed.side)
        .unwrap();
    assert!((next_of_landed.from.r_sole_w.z - (landed.r_sole_w.z + dz)).abs() < 1e-12);
    assert!((new.swings()[0].from.r_sole_w.z - plan.swings()[0].from.r_sole_w.z).abs() < 1e-12);
    // The desired DCM state and the VRP continuous at the planned touch-down; the timing kept.
    let t = plan.swings()[k].t_touch;
    let (a, b) = (plan.sample(t), new.sample(t));
    for (x, y) in [
        (a.xi_w, b.xi_w),
        (a.xi_dot_w, b.xi_dot_w),
        (a.r_vrp_w, b.r_vrp_w),
    ] {
        assert!((x - y).norm() < 1e-9, "{x:?} vs {y:?}");
    }
    assert!(
        (new.swings()[0].t_touch - plan.swings()[k + 1].t_touch).abs() < 1e-9,
        "{} vs {} (lift {} vs {})",
        new.swings()[0].t_touch,
        plan.swings()[k + 1].t_touch,
        new.swings()[0].t_lift,
        plan.swings()[k + 1].t_lift
    );
    // The desired VRP's height follows the ground: dz lower by the next single support.
    let t_ss = new.swings()[0].t_lift + 0.05;
    let dvz = new.sample(t_ss).r_vrp_w.z - plan.sample(t_ss).r_vrp_w.z;
    assert!((dvz - dz).abs() < 1e-9, "{dvz}");
    assert!(plan.replan_foothold(k, f64::NAN, &params, &timing).is_err());
    assert!(plan.replan_foothold(99, dz, &params, &timing).is_err());
}
