//! Self-consistency: the controller against dcmwalk's own model as the plant (`dcmwalk::sim`:
//! KKT forward dynamics over our CRBA/NLE/Jacobians, bilateral contacts chosen by the plan's
//! support) — equilibrium, and the whole flat and stairs plans in closed loop with the DCM
//! tracked within a stated bound and no allocation. A bug shared by the controller and the model
//! cannot show here; the independent plants are Pinocchio's (`harness/tests/test_pin_plant.py`:
//! the same standing and flat walk on the `pin` wheel's dynamics with unilateral contacts) and
//! pybullet's (`harness/tests/test_walk.py`).
use crate::common;
use crate::common::*;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::Support;
use dcmwalk::rbd::{gravity, kinematics, rnea, Data};
use nalgebra::SVector;

fn controller(
    scenario: Scenario,
    legs: (f64, f64, f64),
) -> (Controller<NJ, NV>, dcmwalk::rbd::RobotState<NJ>) {
    let model = hoap2();
    let s0 = crouch_state(&model, legs);
    let cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    (
        Controller::new(common::hoap2_spec(), cfg, &s0).expect("setup"),
        s0,
    )
}

#[test]
fn self_consistency_standing_needs_no_momentum_rate_and_gravity_only_torques() {
    let (mut c, s0) = controller(Scenario::Stand, (-30.0, 60.0, -30.0));
    c.tick(0.0, &s0).expect("tick");
    let r = *c.report();
    assert!(r.p_dot_ref_w.norm() < 1e-9, "p_dot_ref = {}", r.p_dot_ref_w);
    assert!(
        r.l_dot_ref_w.norm() < 1e-12,
        "l_dot_ref = {}",
        r.l_dot_ref_w
    );
    assert!(
        r.base_residual.norm() < 1e-8,
        "base residual {}",
        r.base_residual
    );
    // Self-consistency: our RNEA at zero acceleration with the same contact wrenches (gravity
    // only); Pinocchio's dynamics check the same equilibrium in harness/tests/test_pin_plant.py.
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
    assert!(
        tau_full.fixed_rows::<6>(0).norm() < 1e-8,
        "{}",
        tau_full.fixed_rows::<6>(0)
    );
    assert!(g.norm() > 1.0);
}

/// What a closed-loop run measured.
struct Run {
    dcm_error_max_m: f64,
    base_residual_max: f64,
    steps: usize,
    /// Largest distance between a touched-down sole and its planned footstep (m).
    touchdown_error_max_m: f64,
    final_dcm_error_m: f64,
    /// Heap allocations counted inside `tick` over the whole run.
    tick_allocations: u64,
    /// Support phases seen, in order, deduplicated.
    phases: Vec<Support>,
}

/// Runs a whole plan (+0.5 s standing after its end) in closed loop with the model plant.
fn closed_loop(scenario: Scenario, legs: (f64, f64, f64)) -> Run {
    let (mut c, mut s) = controller(scenario, legs);
    let model = hoap2();
    let (r_sole, l_sole) = (
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    );
    let mut plant = ModelPlant::new(&model);
    let dt = 1e-3;
    let n = ((c.plan().unwrap().duration() + 0.5) / dt) as usize;
    let (mut e_max, mut res_max, mut td_max) = (0.0f64, 0.0f64, 0.0f64);
    let mut steps = 0;
    let mut allocs = 0;
    let mut phases: Vec<Support> = Vec::new();
    let plan = c.plan().unwrap().clone();
    let mut prev = Support::Both;
    for k in 0..n {
        let t = k as f64 * dt;
        let (res, a) = dcmwalk::alloc_count::count_in(|| c.tick(t, &s));
        allocs += a;
        res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        let r = *c.report();
        e_max = e_max.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        res_max = res_max.max(r.base_residual.norm());
        steps = steps.max(r.step);
        if phases.last() != Some(&r.support) {
            phases.push(r.support);
        }
        // Touch-down: single support ends; the swing foot is now on its footstep.
        if r.support == Support::Both && prev != Support::Both {
            let i = r.step.saturating_sub(1);
            let f = plan.footsteps()[i];
            let sole = if prev == Support::Right {
                r.r_sole_left_w
            } else {
                r.r_sole_right_w
            };
            td_max = td_max.max((sole - f.r_sole_w).norm());
        }
        prev = r.support;
        let contacts: &[_] = match r.support {
            Support::Both => &[r_sole, l_sole],
            Support::Right => &[r_sole],
            Support::Left => &[l_sole],
        };
        let qdd = plant
            .qdd(&model, &s, &r.tau, contacts)
            .expect("KKT solvable");
        integrate(&mut s, &qdd, dt);
    }
    let fin = c.report();
    Run {
        dcm_error_max_m: e_max,
        base_residual_max: res_max,
        steps,
        touchdown_error_max_m: td_max,
        final_dcm_error_m: (fin.r_dcm_w - plan.final_dcm()).norm(),
        tick_allocations: allocs,
        phases,
    }
}

/// The bounds every self-consistent closed-loop plan must meet (the model is the plant, so
/// tracking is exact up to integration error): DCM within 0.5 mm of its reference, each touch-down within 1 mm of its
/// footstep, base rows of the dynamics ≤ 1e-6, no allocation in any tick, every step walked.
fn check(name: &str, r: &Run, n_steps: usize) {
    eprintln!(
        "{name}: max DCM error {:.3e} m, final DCM error {:.3e} m, max touch-down error {:.3e} m, \
         max base residual {:.2e}, steps {}, phases {}, tick allocations {}",
        r.dcm_error_max_m,
        r.final_dcm_error_m,
        r.touchdown_error_max_m,
        r.base_residual_max,
        r.steps,
        r.phases.len(),
        r.tick_allocations
    );
    assert!(dcmwalk::alloc_count::installed());
    assert_eq!(r.tick_allocations, 0, "ticks allocated");
    assert!(r.dcm_error_max_m < 5e-4, "DCM error {}", r.dcm_error_max_m);
    assert!(
        r.final_dcm_error_m < 5e-4,
        "final DCM error {}",
        r.final_dcm_error_m
    );
    assert!(
        r.touchdown_error_max_m < 1e-3,
        "touch-down error {}",
        r.touchdown_error_max_m
    );
    assert!(
        r.base_residual_max < 1e-6,
        "base residual {}",
        r.base_residual_max
    );
    assert_eq!(r.steps, n_steps);
    // Double → single → double … → double: every step is a phase change.
    assert_eq!(r.phases.len(), 2 * n_steps + 1, "{:?}", r.phases);
}

#[test]
fn self_consistency_flat_plan_on_the_model_plant_tracks_the_dcm_without_allocating() {
    let r = closed_loop(Scenario::Flat, (-30.0, 60.0, -30.0));
    check("flat", &r, 8);
}

/// Stairs with the −35° posture (facts.md: −40° drives the ankle into its limit).
#[test]
fn self_consistency_stairs_plan_on_the_model_plant_tracks_the_dcm_without_allocating() {
    let r = closed_loop(Scenario::Stairs, (-35.0, 70.0, -35.0));
    check("stairs", &r, 16);
}

/// Bad input reaching the tick (the supervisor normally stops it first) gives an error status,
/// not a panic and not NaN torques; the next good tick works again.
#[test]
fn non_finite_state_gives_an_error_status_not_a_panic() {
    let (mut c, s0) = controller(Scenario::Flat, (-30.0, 60.0, -30.0));
    let mut bad = s0;
    bad.theta[3] = f64::NAN;
    assert!(c.tick(0.0, &bad).is_err());
    let mut bad = s0;
    bad.v_base_w.x = f64::INFINITY;
    assert!(c.tick(0.001, &bad).is_err());
    assert!(
        c.tick(f64::NAN, &s0).is_ok(),
        "a NaN time samples the plan at t = 0"
    );
    assert!(c.tick(0.002, &s0).is_ok());
    assert!(c.report().tau.iter().all(|x| x.is_finite()));
}

/// After a re-plan `TickReport::step` counts across plans and `Controller::plan_step` indexes
/// the current plan (the daemon takes the estimator's tread heights with it): an override in
/// the first swing of the flat walk, in closed loop with the model plant; at every touch-down
/// after the swap, the footstep `plan_step` names is the commanded one the sole landed on.
#[test]
fn plan_step_indexes_the_current_plan_after_a_replan() {
    use dcmwalk::plan::replan::{StepCommand, StepMode};
    use dcmwalk::plan::{Footstep, Side};
    let (mut c, mut s) = controller(Scenario::Flat, (-30.0, 60.0, -30.0));
    let model = hoap2();
    let (r_sole, l_sole) = (
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    );
    let mut plant = ModelPlant::new(&model);
    let old = c.plan().unwrap().footsteps().to_vec();
    // After footstep 1 (left) lands: right short, left short, right beside.
    let step = |side: Side, x: f64| Footstep {
        side,
        r_sole_w: nalgebra::Vector3::new(x, old[0].r_sole_w.y * side.sign(), 0.0),
        yaw: 0.0,
    };
    let x0 = old[0].r_sole_w.x;
    let mut cmd = StepCommand::new(1, StepMode::Override);
    cmd.push(step(Side::Right, x0 + 0.03));
    cmd.push(step(Side::Left, x0 + 0.06));
    cmd.push(step(Side::Right, x0 + 0.06));
    let dt = 1e-3;
    let (mut prev, mut checked, mut sent) = (Support::Both, 0, false);
    for k in 0..6000 {
        let t = k as f64 * dt;
        if !sent && t >= 1.3 {
            c.steer(t, &cmd);
            sent = true;
        }
        c.tick(t, &s)
            .unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        let r = *c.report();
        if r.support == Support::Both
            && prev != Support::Both
            && c.plan_step() > 0
            && r.step > c.plan_step()
        {
            let f = c.current_plan().footsteps()[c.plan_step() - 1];
            let sole = if prev == Support::Right {
                r.r_sole_left_w
            } else {
                r.r_sole_right_w
            };
            assert!(
                (sole - f.r_sole_w).norm() < 1e-3,
                "touch-down {} at t = {t}: sole {sole} vs footstep {}",
                r.step,
                f.r_sole_w
            );
            assert_eq!(f, cmd.footsteps[checked], "touch-down {}", r.step);
            checked += 1;
        }
        prev = r.support;
        let contacts: &[_] = match r.support {
            Support::Both => &[r_sole, l_sole],
            Support::Right => &[r_sole],
            Support::Left => &[l_sole],
        };
        let qdd = plant.qdd(&model, &s, &r.tau, contacts).expect("KKT");
        integrate(&mut s, &qdd, dt);
    }
    assert_eq!(checked, 3, "every commanded footstep landed");
}
