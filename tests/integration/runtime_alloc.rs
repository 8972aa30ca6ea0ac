//! `dcmwalk::runtime::Runtime::step` (and `offer_step`) allocate nothing on the heap (counting
//! global allocator, armed on this thread around each call only), over the whole flat walk in
//! closed loop with the model plant on ground truth — with step commands on the way (a velocity
//! command, two in one tick so one waits, a wire-refused one, a stop), every phase change and
//! the swaps the commands cause — then a fault and the safe state; and on the kinematic-inertial
//! estimator while standing. Every tick's command is checked (torques while nominal), and the
//! walk really steps (the oracle of a loop that did something).
#[allow(unused_imports)]
use crate::common;

use crate::common::{crouch_state, hoap2, hoap2_spec, integrate, ModelPlant, NJ, NV};
use dcmwalk::alloc_count::{count_in, installed};
use dcmwalk::controller::{ControllerConfig, Scenario};
use dcmwalk::estimate::EstimatorConfig;
use dcmwalk::plan::replan::{Refusal, StepCommand, StepMode};
use dcmwalk::plan::Support;
use dcmwalk::rbd::RobotState;
use dcmwalk::runtime::{
    BaseTruth, CommandMode, EstimatorKind, Runtime, RuntimeConfig, Sensors, StepInput,
};
use glam::DVec3;
use nalgebra::{SVector, Vector6};

const DT: f64 = 1e-3;

/// The sample of plant state `s`: exact base, ideal IMU at rest-like values, `w` the normal
/// force on each sole.
fn sensors(seq: u64, s: &RobotState<NJ>, w: [f64; 2]) -> Sensors<NJ> {
    let inv = s.quat_base_w.inverse();
    let wrench = |f: f64| Vector6::new(0.0, 0.0, f, 0.0, 0.0, 0.0);
    Sensors {
        seq,
        t_sim: seq.saturating_sub(1) as f64 * DT,
        q: s.theta.into(),
        qd: s.theta_dot.into(),
        imu_quat_w: Some(s.quat_base_w),
        imu_omega_imu: inv * s.omega_base_w,
        imu_acc_imu: inv * DVec3::new(0.0, 0.0, 9.81),
        wrench_r_sole_w: wrench(w[0]),
        wrench_l_sole_w: wrench(w[1]),
        contact_r: w[0] > 0.0,
        contact_l: w[1] > 0.0,
        gt: BaseTruth {
            r_base_w: s.r_base_w,
            quat_base_w: s.quat_base_w,
            v_base_w: s.v_base_w,
            omega_base_w: s.omega_base_w,
        },
        ..Sensors::default()
    }
}

fn runtime(scenario: Scenario, estimator: EstimatorKind, s0: &RobotState<NJ>) -> Runtime<NJ, NV> {
    let cfg = RuntimeConfig {
        safety: hoap2_spec().safety(),
        period_s: DT,
        allow_seq_gaps: false,
        estimator,
        estimator_config: EstimatorConfig::default(),
    };
    let ctrl = ControllerConfig {
        scenario,
        ..ControllerConfig::default()
    };
    let half = hoap2().total_mass() * 9.81 / 2.0;
    Runtime::new(hoap2_spec(), ctrl, cfg, &sensors(0, s0, [half; 2])).expect("runtime setup")
}

/// The commands offered before tick `seq`.
fn commands(seq: u64) -> Vec<StepInput> {
    let velocity = StepMode::Velocity {
        v_x: 0.05,
        v_y: 0.0,
        yaw_rate: 0.1,
    };
    match seq {
        800 => vec![StepInput::Command(StepCommand::new(1, velocity))],
        // Two in one tick: the second waits a tick.
        1500 => vec![
            StepInput::Refused {
                seq: 2,
                reason: Refusal::Side,
                index: 1,
            },
            StepInput::Command(StepCommand::new(3, velocity)),
        ],
        3500 => vec![StepInput::Command(StepCommand::new(4, StepMode::Stop))],
        _ => vec![],
    }
}

#[test]
fn the_runtime_step_allocates_nothing_over_a_steered_walk_and_a_fault() {
    assert!(
        installed(),
        "the counting allocator is not installed: this test could not fail"
    );
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let mut rt = runtime(Scenario::Flat, EstimatorKind::GroundTruth, &s0);
    let soles = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let mut plant = ModelPlant::new(&model);
    let (mut s, mut allocations, mut supports) = (s0, 0, [0usize; 3]);
    for seq in 1..=7000u64 {
        for c in commands(seq) {
            let (taken, n) = count_in(|| rt.offer_step(&c));
            assert!(taken, "seq {seq}: the queue has room");
            allocations += n;
        }
        let sample = sensors(seq, &s, [0.0; 2]);
        let (cmd, n) = count_in(|| *rt.step(&sample));
        allocations += n;
        assert_eq!(
            (cmd.seq, cmd.mode, cmd.status),
            (seq, CommandMode::Torque, 0),
            "seq {seq}"
        );
        let support = rt.controller().report().support;
        supports[support as usize] += 1;
        let contacts = match support {
            Support::Both => &soles[..],
            Support::Right => &soles[..1],
            Support::Left => &soles[1..],
        };
        let qdd = plant
            .qdd(&model, &s, &SVector::from(cmd.tau), contacts)
            .expect("contact dynamics");
        integrate(&mut s, &qdd, DT);
    }
    let r = rt.record();
    assert_eq!(r.steer.seq, 4, "every command reached the steering");
    assert_eq!(
        r.steer_deferred, 1,
        "the second command of tick 1500 waited a tick"
    );
    assert!(r.report.step >= 6, "the walk stepped: {}", r.report.step);
    assert!(
        supports.iter().all(|&n| n > 100),
        "every support phase: {supports:?}"
    );
    // A bad sample: the fault and the safe state's ticks allocate nothing either.
    let mut bad = sensors(7001, &s, [0.0; 2]);
    bad.qd[0] = f64::NAN;
    let (cmd, n) = count_in(|| *rt.step(&bad));
    allocations += n;
    assert_eq!((cmd.mode, cmd.status), (CommandMode::Damping, 1));
    for seq in 7002..7700 {
        let sample = sensors(seq, &s, [0.0; 2]);
        let (cmd, n) = count_in(|| *rt.step(&sample));
        allocations += n;
        assert_eq!(cmd.mode, CommandMode::Damping);
    }
    let (_, n) = count_in(|| rt.final_command(7700));
    assert_eq!(allocations + n, 0, "heap allocations in the runtime's step");
}

#[test]
fn the_runtime_step_on_the_estimator_allocates_nothing() {
    assert!(
        installed(),
        "the counting allocator is not installed: this test could not fail"
    );
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let mut rt = runtime(Scenario::Stand, EstimatorKind::KinematicInertial, &s0);
    let half = model.total_mass() * 9.81 / 2.0;
    let mut allocations = 0;
    for seq in 1..=2000u64 {
        let sample = sensors(seq, &s0, [half; 2]);
        let (cmd, n) = count_in(|| *rt.step(&sample));
        allocations += n;
        assert_eq!(
            (cmd.mode, cmd.status),
            (CommandMode::Torque, 0),
            "seq {seq}"
        );
    }
    let est = rt.record().base;
    assert!(
        est.contact_r && est.contact_l,
        "the estimator stands on both feet"
    );
    assert!(
        (est.est[2] - s0.r_base_w.z).abs() < 1e-3,
        "estimated base height {}",
        est.est[2]
    );
    assert_eq!(allocations, 0, "heap allocations in the runtime's step");
}
