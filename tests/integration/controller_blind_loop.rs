//! Blind terrain in closed loop with the model plant on a ground (`dcmwalk::sim::ModelPlant::
//! qdd_on_ground`: the controller's support feet rigid, the swing foot a contact once it comes
//! down onto the ground, the plant's wrenches fed back as the measured ones): with
//! `control.gains.descent` on, every touch-down of the flat walk waits for its force and lands
//! (none is `Missed`: a plant that never loads a late foot fails here), and an unplanned 10 mm
//! step down is found by the late foot and followed by the later footsteps, the walk ending
//! 10 mm lower; the tick allocates nothing on the way. Not an independent oracle (the plant
//! shares the rigid-body code); what it checks is the late foot's logic against a ground.
#[allow(unused_imports)] // `common` re-exports helpers this test does not use
use crate::common;

use crate::common::*;
use dcmwalk::alloc_count::{count_in, installed};
use dcmwalk::control::{ControlConfig, Gains};
use dcmwalk::controller::Scenario;
use dcmwalk::plan::touchdown::Touchdown;
use dcmwalk::plan::{Plan, Support};
use dcmwalk::sim::Ground;
use nalgebra::Vector6;

const DT: f64 = 1e-3;
/// The unplanned step's height (m).
const DROP: f64 = 0.010;

/// What a closed-loop walk on a ground measured.
#[derive(Debug, Default)]
struct Run {
    steps: usize,
    finished: bool,
    /// The touch-down state of each footstep as it made its contact (in order).
    touchdowns: Vec<Touchdown>,
    /// Ticks in `Late` (a foot past its planned touch-down without the force).
    late_ticks: usize,
    /// The plan time the waits took (s).
    plan_lag_s: f64,
    /// The foothold re-plans' heights (m), in order (one entry per change of the report's).
    footholds_dz_m: Vec<f64>,
    dcm_error_max_m: f64,
    /// The measured DCM against the (re-planned) plan's final one at the end (m).
    final_dcm_error_m: f64,
    /// The lowest sole height at the end (m).
    final_sole_z_m: f64,
    allocations: u64,
}

/// The flat walk with `gains` in closed loop with the model plant on the ground `ground` makes
/// of the walk's plan (+1 s after the plan's end, for its waits), the plant's contact wrenches
/// fed back every tick; on a thread of its own with room for the controller on its stack.
fn walk_on(ground: fn(&Plan) -> Ground, gains: Gains) -> Run {
    std::thread::Builder::new()
        .stack_size(32 << 20)
        .spawn(move || walk_on_here(ground, gains))
        .expect("thread")
        .join()
        .expect("the walk's thread")
}

fn walk_on_here(ground: fn(&Plan) -> Ground, gains: Gains) -> Run {
    let model = hoap2();
    let control = ControlConfig {
        gains,
        ..Default::default()
    };
    let mut c = hoap2_controller(Scenario::Flat, control).expect("setup");
    let mut s = flat_crouch();
    let soles = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let mut plant = ModelPlant::new(&model);
    plant.ground = ground(c.plan().unwrap());
    let mut run = Run::default();
    let mut measured = [Vector6::zeros(); 2];
    let mut last = Touchdown::Swinging;
    let n = ((c.plan().unwrap().duration() + 1.0) / DT) as usize;
    for k in 0..n {
        let t = k as f64 * DT;
        c.set_foot_wrenches(&measured[0], &measured[1]);
        let (res, a) = count_in(|| c.tick(t, &s));
        run.allocations += a;
        res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        let r = *c.report();
        run.dcm_error_max_m = run.dcm_error_max_m.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        if r.touchdown.is_contact() && r.touchdown != last {
            run.touchdowns.push(r.touchdown);
        }
        last = r.touchdown;
        run.late_ticks += matches!(r.touchdown, Touchdown::Late { .. }) as usize;
        // (The report keeps the last re-plan's height.)
        if r.foothold_dz_m != 0.0 && run.footholds_dz_m.last() != Some(&r.foothold_dz_m) {
            run.footholds_dz_m.push(r.foothold_dz_m);
        }
        let held: &[_] = match r.support {
            Support::Both => &soles,
            Support::Right => &soles[..1],
            Support::Left => &soles[1..],
        };
        let qdd = plant
            .qdd_on_ground(&model, &s, &r.tau, held, &soles)
            .expect("KKT solvable");
        measured = [Vector6::zeros(); 2];
        for (f, w) in &plant.last_wrenches {
            measured[usize::from(*f == soles[1])] = *w;
        }
        integrate(&mut s, &qdd, DT);
    }
    let r = c.report();
    (run.steps, run.finished, run.plan_lag_s) = (r.step, r.finished, r.plan_lag_s);
    run.final_dcm_error_m = (r.r_dcm_w - c.current_plan().final_dcm()).norm();
    run.final_sole_z_m = r.r_sole_right_w.z.min(r.r_sole_left_w.z);
    eprintln!("{run:?}");
    run
}

fn descent_on() -> Gains {
    Gains {
        descent: true,
        ..Gains::robust()
    }
}

/// Every footstep's contact was a landing (a force at or after its planned touch-down), none
/// missed nor early, and the walk ran to its end without allocating.
fn assert_all_landed(r: &Run) {
    assert!(installed(), "the counting allocator must be installed");
    assert_eq!(r.allocations, 0, "ticks allocated");
    assert_eq!(r.steps, 8);
    assert!(r.finished);
    assert_eq!(r.touchdowns.len(), 8, "{:?}", r.touchdowns);
    for (k, td) in r.touchdowns.iter().enumerate() {
        assert!(
            matches!(td, Touchdown::Landed { .. }),
            "footstep {}: {td:?} (a late foot that the plant never loads is missed)",
            k + 1
        );
    }
}

#[test]
fn on_flat_ground_every_touchdown_waits_for_its_force_and_lands() {
    let r = walk_on(|_| Ground::flat(0.0), descent_on());
    assert_all_landed(&r);
    // The feet arrive at their treads at rest: some touch-downs wait a few ticks for the
    // force, none long.
    assert!(r.late_ticks > 0, "no touch-down waited");
    assert!(r.plan_lag_s < 0.05, "waits {} s", r.plan_lag_s);
    assert!(r.footholds_dz_m.is_empty(), "{:?}", r.footholds_dz_m);
    assert!(r.dcm_error_max_m < 5e-3, "DCM error {}", r.dcm_error_max_m);
    assert!(r.final_dcm_error_m < 1e-3, "final {}", r.final_dcm_error_m);
    assert!(
        r.final_sole_z_m.abs() < 1e-3,
        "soles at {}",
        r.final_sole_z_m
    );
}

#[test]
fn an_unplanned_step_down_is_found_by_the_late_foot_and_followed() {
    // The edge halfway between footsteps 2 and 3 (the flat walk's step at x = 0.259 m of the
    // disturbance matrix, in sole origins), 10 mm down.
    let r = walk_on(
        |plan| {
            let f = plan.footsteps();
            Ground::step(0.5 * (f[1].r_sole_w.x + f[2].r_sole_w.x), 0.0, -DROP)
        },
        descent_on(),
    );
    assert_all_landed(&r);
    // Footstep 3 descends 10 mm past its planned touch-down (~50 ms at 0.3 m/s); the walk
    // waits for it and re-plans once, the later footsteps 10 mm lower.
    assert!(r.late_ticks > 30, "late ticks {}", r.late_ticks);
    assert!(r.plan_lag_s > 0.03, "waits {} s", r.plan_lag_s);
    assert_eq!(r.footholds_dz_m.len(), 1, "{:?}", r.footholds_dz_m);
    assert!(
        (r.footholds_dz_m[0] + DROP).abs() < 1e-3,
        "{:?}",
        r.footholds_dz_m
    );
    assert!(r.final_dcm_error_m < 2e-3, "final {}", r.final_dcm_error_m);
    assert!(
        (r.final_sole_z_m + DROP).abs() < 1e-3,
        "soles at {}",
        r.final_sole_z_m
    );
}
