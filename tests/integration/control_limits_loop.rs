//! The joint limits in closed loop with the model plant (`dcmwalk::sim`, as
//! `tests/integration/controller_loop.rs`): the paper's flat walk as given with the `robust` gains and the
//! tick's limits on walks to the end with no allocation in any tick (the counting allocator,
//! limits active), the swing task scaled where a bound binds; the flat and stairs walks fitted
//! to the joint speeds (`robust`'s `fit_timing`, docs/limits.md) walk every footstep inside
//! every speed limit with the tick's limits on and off; with `paper` the flat walk's swing knee
//! needs 1.6 × its speed limit (issue 24). The ratios are printed (docs/limits.md's table).
use crate::common::*;
use dcmwalk::control::limits::position_ratio;
use dcmwalk::control::Gains;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::Support;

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
    let mut c = Controller::<NJ, NV>::new(hoap2_spec(), cfg, &s).expect("setup");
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
}

/// The `robust` gains (the plan fitted to the joint speeds) with the joint limits in the tick
/// on or off.
fn robust(joint_limits: bool) -> Gains {
    Gains {
        joint_limits,
        ..Gains::robust()
    }
}

/// The tick's bounds on the paper's plan as given (`fit_timing` off): they bind (the plan
/// needs more speed than the limits), with no allocation.
#[test]
fn flat_walk_with_limits_on_the_unfitted_plan() {
    let g = Gains {
        fit_timing: false,
        ..robust(true)
    };
    let w = walk(Scenario::Flat, (-30.0, 60.0, -30.0), g);
    check("flat, plan as given", &w, 8);
    assert!(w.min_swing_scale < 1.0, "no bound ever bound");
}

/// The fitted flat walk, the tick's limits on and off: every speed inside its limit.
#[test]
fn flat_walk_fitted() {
    for on in [false, true] {
        let w = walk(Scenario::Flat, (-30.0, 60.0, -30.0), robust(on));
        check(&format!("flat fitted, limits {on}"), &w, 8);
        assert!(
            worst(&w.speed).0 <= 1.0,
            "limits {on}: {:?}",
            worst(&w.speed)
        );
    }
}

/// The fitted stairs walk, the tick's limits on and off: every speed inside its limit (the
/// positions: docs/limits.md, the paper's stairs take a hip roll beyond its range as given).
#[test]
fn stairs_walk_fitted() {
    for on in [false, true] {
        let w = walk(Scenario::Stairs, (-35.0, 70.0, -35.0), robust(on));
        check(&format!("stairs fitted, limits {on}"), &w, 16);
        assert!(
            worst(&w.speed).0 <= 1.0,
            "limits {on}: {:?}",
            worst(&w.speed)
        );
    }
}

/// With the limits off (`paper`) the walk is the paper's: the model plant (which tracks it
/// exactly) walks the swing knee at 1.6 × its speed limit.
#[test]
fn the_paper_flat_walk_needs_more_than_the_speed_limit() {
    let w = walk(Scenario::Flat, (-30.0, 60.0, -30.0), Gains::paper());
    let (v, j) = worst(&w.speed);
    eprintln!("paper flat: speed ≤ {v:.3} ({j})");
    assert!(v > 1.5, "{j} {v}");
}

/// Task 3's limit avoidance alone (`limit_avoidance`, on in `robust`; `joint_limits` off): the
/// arms, which HOAP-2's crouch holds 1° from their shoulder-roll stops, come no nearer to any
/// stop than the crouch does (without it they do), the swing is never scaled (no bounds
/// without `joint_limits`), and no tick allocates.
#[test]
fn flat_walk_with_the_limit_avoidance_alone() {
    let model = hoap2();
    let arms: Vec<usize> = (0..NJ)
        .filter(|&j| {
            let n = &model.joint_names[j];
            n.contains("shoulder") || n.contains("elbow")
        })
        .collect();
    assert_eq!(arms.len(), 8, "HOAP-2's arm joints");
    let crouch = crouch_state(&model, (-30.0, 60.0, -30.0));
    let lim = *hoap2_spec().limits();
    let crouch_ratio = arms
        .iter()
        .map(|&j| position_ratio(crouch.theta[j], lim.lower[j], lim.upper[j]))
        .fold(0.0, f64::max);
    for avoid in [false, true] {
        let g = Gains {
            limit_avoidance: avoid,
            ..robust(false)
        };
        let w = walk(Scenario::Flat, (-30.0, 60.0, -30.0), g);
        check(&format!("flat fitted, avoidance {avoid}"), &w, 8);
        let arm_ratio = arms.iter().map(|&j| w.position[j]).fold(0.0, f64::max);
        eprintln!("avoidance {avoid}: arms ≤ {arm_ratio:.5} (crouch {crouch_ratio:.5})");
        assert_eq!(
            w.min_swing_scale, 1.0,
            "avoidance {avoid}: the swing scaled"
        );
        if avoid {
            assert!(
                arm_ratio <= crouch_ratio + 1e-6,
                "an arm {arm_ratio} nearer its stop than the crouch's {crouch_ratio}"
            );
        } else {
            // Without it the swinging arms come nearer (0.986): the term is what holds them.
            assert!(
                arm_ratio > crouch_ratio + 1e-3,
                "arms {arm_ratio} without it"
            );
        }
    }
}
