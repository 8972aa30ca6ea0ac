//! The runtime on HOAP-2 standing still in the paper's crouch (ground truth): step commands
//! are taken one per tick and the waits counted; a bad sample latches the safe state in its
//! own tick; the final command; the record.

use super::*;
use crate::controller::Scenario;
use crate::model::{HOAP2_NJ as NJ, HOAP2_NV as NV};
use crate::plan::replan::{Refusal, SteerState, StepCommand, StepMode};

fn spec() -> RobotSpec<NJ> {
    RobotSpec::hoap2().expect("models/hoap2.toml and hoap2.urdf")
}

/// HOAP-2's bounds (its description's `[safety]`).
fn safety() -> SafetyConfig {
    spec().safety()
}

/// A sample of the robot standing in the paper's crouch at tick `seq` (1 ms ticks).
fn standing(spec: &RobotSpec<NJ>, seq: u64) -> Sensors<NJ> {
    let theta = spec.crouch("flat").expect("crouch");
    let s = spec.standing::<NV>(theta);
    Sensors {
        seq,
        t_sim: seq.saturating_sub(1) as f64 * 1e-3,
        q: s.theta.into(),
        gt: BaseTruth {
            r_base_w: s.r_base_w,
            quat_base_w: s.quat_base_w,
            ..BaseTruth::default()
        },
        contact_r: true,
        contact_l: true,
        ..Sensors::default()
    }
}

fn runtime(scenario: Scenario) -> Runtime<NJ, NV> {
    let spec = spec();
    let hello = standing(&spec, 0);
    let cfg = RuntimeConfig {
        safety: safety(),
        period_s: 1e-3,
        allow_seq_gaps: false,
        estimator: EstimatorKind::GroundTruth,
        estimator_config: EstimatorConfig::default(),
    };
    let ctrl = ControllerConfig {
        scenario,
        ..ControllerConfig::default()
    };
    Runtime::new(&spec, ctrl, cfg, &hello).expect("runtime setup")
}

fn refused(seq: u64) -> StepInput {
    StepInput::Refused {
        seq,
        reason: Refusal::Side,
        index: 1,
    }
}

#[test]
fn step_commands_are_taken_one_per_tick_and_the_waits_counted() {
    let mut rt = runtime(Scenario::Flat);
    let spec = spec();
    let velocity = StepMode::Velocity {
        v_x: 0.05,
        v_y: 0.0,
        yaw_rate: 0.0,
    };
    // Three commands arrive before the first tick.
    assert!(rt.offer_step(&StepInput::Command(StepCommand::new(1, velocity))));
    assert!(rt.offer_step(&refused(2)));
    assert!(rt.offer_step(&StepInput::Command(StepCommand::new(3, StepMode::Stop))));
    let c = *rt.step(&standing(&spec, 1));
    assert_eq!((c.mode, c.status, c.seq), (CommandMode::Torque, 0, 1));
    let r = rt.record();
    assert_eq!((r.steer.seq, r.steer_queued, r.steer_deferred), (1, 2, 0));
    rt.step(&standing(&spec, 2));
    let r = rt.record();
    assert_eq!((r.steer.seq, r.steer_queued, r.steer_deferred), (2, 1, 1));
    let want = SteerState::Refused {
        reason: Refusal::Side,
        index: 1,
    };
    assert_eq!(r.steer.state, want);
    rt.step(&standing(&spec, 3));
    let r = rt.record();
    assert_eq!((r.steer.seq, r.steer_queued, r.steer_deferred), (3, 0, 2));
    // The queue is bounded: a full queue takes nothing more.
    for k in 0..STEP_QUEUE as u64 {
        assert!(rt.offer_step(&refused(10 + k)));
    }
    assert!(!rt.step_room() && !rt.offer_step(&refused(99)));
    assert_eq!(rt.ticks(), 3);
}

#[test]
fn a_bad_sample_latches_the_safe_state_in_its_own_tick() {
    let mut rt = runtime(Scenario::Stand);
    let spec = spec();
    for seq in 1..=3 {
        let c = *rt.step(&standing(&spec, seq));
        assert_eq!((c.mode, c.status), (CommandMode::Torque, 0), "seq {seq}");
        assert!(c.tau.iter().any(|&t| t != 0.0), "standing needs torque");
    }
    assert_eq!(rt.plan_steps(), 0, "standing plans no footstep");
    let mut bad = standing(&spec, 4);
    bad.q[3] = f64::NAN;
    let c = *rt.step(&bad);
    let kd = safety().safe_damping;
    assert_eq!((c.seq, c.mode, c.status), (4, CommandMode::Damping, 1));
    assert_eq!((c.kd, c.tau), ([kd; NJ], [0.0; NJ]));
    assert_eq!(rt.tick_fault(), Some(Fault::NonFinite { field: "q" }));
    // A good sample after it: still the safe state, no new fault, the first one kept.
    let c = *rt.step(&standing(&spec, 5));
    assert_eq!((c.mode, c.status), (CommandMode::Damping, 1));
    assert_eq!(rt.tick_fault(), None);
    assert_eq!(
        (rt.fault().map(|f| f.code()), rt.first_fault_seq()),
        (Some(1), 4)
    );
    assert_eq!(
        (rt.record().seq, rt.record().mode),
        (5, CommandMode::Damping)
    );
    // A repeated seq is its own fault, reported in its tick (the latch keeps the first).
    rt.step(&standing(&spec, 5));
    assert_eq!(rt.tick_fault(), Some(Fault::StaleSeq { got: 5, last: 5 }));
    assert_eq!(rt.last_seq(), Some(5));
    let f = rt.final_command(6);
    assert_eq!(
        (f.seq, f.mode, f.status, f.kd[0]),
        (6, CommandMode::Damping, 1, kd)
    );
}

#[test]
fn a_lost_plant_is_the_fault_unless_one_latched_and_plans_count_their_steps() {
    let mut rt = runtime(Scenario::Flat);
    let spec = spec();
    let setup_steps = rt.plan_steps();
    assert!(setup_steps > 0, "the flat walk plans footsteps");
    rt.step(&standing(&spec, 1));
    assert_eq!(rt.plan_steps(), setup_steps);
    assert_eq!(rt.final_command(2).status, 0, "no fault: status 0");
    rt.plant_missing(2);
    assert_eq!(
        (rt.fault(), rt.first_fault_seq()),
        (Some(Fault::PlantMissing), 2)
    );
    assert_eq!(rt.final_command(2).status, 10);
}

/// A standing robot steered by an override of two footsteps: the command is taken, swapped in
/// at once (the plan is at rest), and `plan_steps` follows the re-plan (0 before, 2 after).
#[test]
fn plan_steps_follow_a_re_plan() {
    use crate::plan::{Footstep, Side};
    let mut rt = runtime(Scenario::Stand);
    let spec = spec();
    rt.step(&standing(&spec, 1));
    assert_eq!(rt.plan_steps(), 0);
    let r = rt.controller().report();
    let ahead = nalgebra::Vector3::new(0.03, 0.0, 0.0);
    let mut cmd = StepCommand::new(1, StepMode::Override);
    cmd.push(Footstep::new(Side::Right, r.r_sole_right_w + ahead));
    cmd.push(Footstep::new(Side::Left, r.r_sole_left_w + ahead));
    assert!(rt.offer_step(&StepInput::Command(cmd)));
    for seq in 2..=5 {
        rt.step(&standing(&spec, seq));
    }
    let steer = rt.record().steer;
    assert_eq!(
        (steer.seq, steer.state),
        (1, SteerState::Applied),
        "{steer:?}"
    );
    assert_eq!(rt.plan_steps(), 2);
}
