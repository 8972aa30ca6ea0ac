//! The joint limits in closed loop with the model plant (`dcmwalk::sim`, as
//! `tests/controller_loop.rs`): the paper's flat and stairs walks with the `robust` gains (joint
//! limits on), their step timing fitted at setup, walk to the end with every joint's speed and
//! torque within its limit and no allocation in any tick (the counting allocator, limits active);
//! the plan-time joint speeds agree with the walked ones; with the limits off the plan is the
//! paper's and the swing knee needs 1.6 × its limit (the reason for the fit).
mod common;
use common::*;
use dcmwalk::control::limits::JointLimits;
use dcmwalk::control::plan_limits::{plan_joint_use, PLAN_SPEED_RATIO};
use dcmwalk::control::Gains;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::Support;

#[global_allocator]
static GLOBAL: dcmwalk::alloc_count::CountingAlloc = dcmwalk::alloc_count::CountingAlloc;

fn limits_of(model: &dcmwalk::model::Model<NJ>) -> JointLimits<NJ> {
    JointLimits {
        lower: model.lower,
        upper: model.upper,
        velocity: model.velocity,
        effort: model.effort,
    }
}

/// What a closed-loop walk measured: per joint the largest speed, torque (commanded) and
/// position ratio; the smallest swing scale; steps; allocations; the largest DCM error.
struct Walked {
    speed: [f64; NJ],
    torque: [f64; NJ],
    position: [f64; NJ],
    min_swing_scale: f64,
    steps: usize,
    allocations: u64,
    dcm_error_max_m: f64,
    duration_s: f64,
}

fn walk(scenario: Scenario, legs: (f64, f64, f64), gains: Gains) -> Walked {
    let model = hoap2();
    let mut s = crouch_state(&model, legs);
    let mut cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    cfg.control.gains = gains;
    let mut c = Controller::<NJ, NV>::new(model.clone(), cfg, &s).expect("setup");
    let soles = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let mut plant = ModelPlant::new(&model);
    let dt = 1e-3;
    let duration_s = c.plan().unwrap().duration();
    let mut w = Walked {
        speed: [0.0; NJ],
        torque: [0.0; NJ],
        position: [0.0; NJ],
        min_swing_scale: 1.0,
        steps: 0,
        allocations: 0,
        dcm_error_max_m: 0.0,
        duration_s,
    };
    for k in 0..((duration_s + 0.5) / dt) as usize {
        let t = k as f64 * dt;
        let (res, a) = dcmwalk::alloc_count::count_in(|| c.tick(t, &s));
        w.allocations += a;
        res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        let r = *c.report();
        for j in 0..NJ {
            w.speed[j] = w.speed[j].max(r.limits.velocity_ratio[j]);
            w.torque[j] = w.torque[j].max(r.tau[j].abs() / model.effort[j]);
            w.position[j] = w.position[j].max(r.limits.position_ratio[j]);
        }
        w.min_swing_scale = w.min_swing_scale.min(r.limits.swing_scale);
        w.steps = w.steps.max(r.step);
        w.dcm_error_max_m = w.dcm_error_max_m.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        let contacts: &[_] = match r.support {
            Support::Both => &soles,
            Support::Right => &soles[..1],
            Support::Left => &soles[1..],
        };
        let qdd = plant.qdd(&model, &s, &r.tau, contacts).expect("KKT");
        integrate(&mut s, &qdd, dt);
    }
    w
}

fn worst(x: &[f64; NJ]) -> (f64, String) {
    let model = hoap2();
    let (j, v) = x
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (j, v)| if *v > b.1 { (j, *v) } else { b });
    (v, model.joint_names[j].clone())
}

fn check(name: &str, w: &Walked, steps: usize) {
    let (vs, js) = worst(&w.speed);
    let (vt, jt) = worst(&w.torque);
    let (vp, jp) = worst(&w.position);
    eprintln!(
        "{name}: plan {:.2} s, {} steps, speed ≤ {vs:.3} ({js}), torque ≤ {vt:.3} ({jt}), \
         position ≤ {vp:.3} ({jp}), min swing scale {:.3}, DCM error ≤ {:.2e} m, {} allocations",
        w.duration_s, w.steps, w.min_swing_scale, w.dcm_error_max_m, w.allocations
    );
    assert!(dcmwalk::alloc_count::installed());
    assert_eq!(
        w.allocations, 0,
        "{name}: ticks allocated with the limits active"
    );
    assert_eq!(w.steps, steps, "{name}: every footstep walked");
    assert!(
        w.dcm_error_max_m < 5e-3,
        "{name}: DCM error {}",
        w.dcm_error_max_m
    );
    assert!(vs <= 1.0, "{name}: {js} at {vs:.3} of its speed limit");
    assert!(vt <= 1.0, "{name}: {jt} at {vt:.3} of its torque limit");
}

#[test]
fn flat_walk_with_limits_stays_within_speed_and_torque_limits() {
    let w = walk(Scenario::Flat, (-30.0, 60.0, -30.0), Gains::robust());
    check("flat", &w, 8);
    // The fitted plan is longer than the paper's 5.05 s.
    assert!(w.duration_s > 6.0, "{}", w.duration_s);
}

#[test]
fn stairs_walk_with_limits_stays_within_speed_and_torque_limits() {
    let w = walk(Scenario::Stairs, (-35.0, 70.0, -35.0), Gains::robust());
    check("stairs", &w, 16);
}

/// With the limits off (`paper`) the walk is the paper's: its plan needs 1.6 × the knee's speed
/// limit by kinematics, and the model plant (which tracks it exactly) walks it at that speed;
/// the plan-time check predicts the walked speed within 5 %.
#[test]
fn the_paper_flat_walk_needs_more_than_the_speed_limit_as_predicted() {
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let c = Controller::<NJ, NV>::new(model.clone(), ControllerConfig::default(), &s0).unwrap();
    assert!((c.plan().unwrap().duration() - 5.05).abs() < 1e-9);
    let u = plan_joint_use::<NJ, NV>(&model, c.plan().unwrap(), &s0, &limits_of(&model)).unwrap();
    let (j, p) = u.worst_speed();
    assert!(p.ratio > 1.5, "{} {}", model.joint_names[j], p.ratio);
    let w = walk(Scenario::Flat, (-30.0, 60.0, -30.0), Gains::paper());
    assert!(
        (w.speed[j] - p.ratio).abs() < 0.05 * p.ratio,
        "{} vs {}",
        w.speed[j],
        p.ratio
    );
    assert!(PLAN_SPEED_RATIO < 1.0);
}
