//! The bridge logic on made-up time: the start-up gate, CRC and stale ticks dropped and
//! counted, the joint map in both directions, stale commands → damping (never the last
//! torque), the torque limit, the latched safe states.
use crate::config::SafetyConfig;
use crate::core::*;
use crate::joints::JointMap;
use crate::msg::{LowCmd, LowState};
use crate::params::Params;
use dcmwalk_ipc::{
    CommandBlock, JointVector, SensorBlock, CMD_FLAG_HELLO, CMD_FLAG_SHUTDOWN, MODE_HOLD,
    MODE_TORQUE,
};

const MS: u64 = 1_000_000;

fn params() -> Params<3> {
    Params {
        map: JointMap { motor: [2, 0, 5] },
        effort: [10.0, 20.0, 30.0],
        velocity: [5.0, 5.0, 5.0],
        crouch_q: [0.1, 0.2, 0.3],
        safety: SafetyConfig {
            command_stale_ms: 10,
            state_stale_ms: 20,
            damping_kd: 2.0,
            startup_fresh_states: 3,
            startup_max_joint_error_deg: 10.0,
            shutdown_damping_ms: 300,
            robot_timeout_ms: 2000,
            connect_timeout_ms: 30000,
        },
        period_ns: 2 * MS,
        tick_s: 1e-3,
        mode_pr: 0,
    }
}

/// The robot's side: a state at the crouch (or `q`), tick `tick`.
fn state(tick: u32, q: [f32; 3], mode_machine: u8) -> Vec<u8> {
    let mut s = LowState {
        tick,
        mode_machine,
        ..LowState::default()
    };
    let p = params();
    for (j, (&m, &qj)) in p.map.motor.iter().zip(q.iter()).enumerate() {
        s.motor_state[m].q = qj;
        s.motor_state[m].dq = 0.5 * j as f32;
        s.motor_state[m].tau_est = -(j as f32);
    }
    s.sealed_cdr()
}

const CROUCH: [f32; 3] = [0.1, 0.2, 0.3];

/// A core past the handshake at t = 10 ms (ticks 1..=4 at 2 ms, hello answered).
fn running() -> Core<3> {
    let mut c = Core::new(params());
    for k in 1..=3u32 {
        let out = c.on_state(&state(2 * k, CROUCH, 5), u64::from(k) * 2 * MS);
        assert_eq!(
            out,
            Ok(if k < 3 {
                StateOut::Hold
            } else {
                StateOut::Hello
            })
        );
    }
    let hello = CommandBlock {
        flags: CMD_FLAG_HELLO,
        ..CommandBlock::default()
    };
    assert_eq!(c.on_command(&hello, 7 * MS), None);
    assert_eq!(c.phase, Phase::Running);
    assert_eq!(
        c.on_state(&state(8, CROUCH, 5), 8 * MS),
        Ok(StateOut::Tick(1))
    );
    c
}

fn torque(seq: u64, tau: [f64; 3]) -> CommandBlock {
    CommandBlock {
        seq,
        mode: MODE_TORQUE,
        n_joints: 3,
        tau: JointVector::from_head(&tau),
        ..CommandBlock::default()
    }
}

fn is_damping(c: &LowCmd, kd: f32) -> bool {
    [2, 0, 5].iter().all(|&m| {
        let x = c.motor_cmd[m];
        x.mode == 1 && x.kp == 0.0 && x.tau == 0.0 && x.kd == kd
    }) && c.crc == c.compute_crc()
}

#[test]
fn start_up_needs_fresh_states_and_the_crouch() {
    let mut c = Core::new(params());
    // Far from the crouch: gated on joint 1, nothing offered.
    for k in 1..=5u32 {
        let out = c.on_state(&state(k, [0.1, 0.6, 0.3], 5), u64::from(k) * MS);
        assert_eq!(out, Ok(StateOut::Hold));
    }
    assert!(
        matches!(c.phase, Phase::Gated { joint: 1, .. }),
        "{:?}",
        c.phase
    );
    assert_eq!(c.on_timer(100 * MS), None, "gated: nothing is sent");
    // In the crouch, but a gap of 30 ms > state_stale_ms restarts the fresh count.
    assert_eq!(
        c.on_state(&state(40, CROUCH, 5), 35 * MS),
        Ok(StateOut::Hold)
    );
    assert_eq!(c.phase, Phase::Connecting);
    assert_eq!(
        c.on_state(&state(41, CROUCH, 5), 36 * MS),
        Ok(StateOut::Hold)
    );
    assert_eq!(
        c.on_state(&state(42, CROUCH, 5), 37 * MS),
        Ok(StateOut::Hello)
    );
    assert_eq!(c.phase, Phase::Offering);
    assert_eq!(
        c.on_timer(100 * MS),
        None,
        "offering: nothing sent before dcmwalkd answers"
    );
}

#[test]
fn bad_crc_and_stale_ticks_are_counted_and_dropped() {
    let mut c = running();
    let mut bad = state(9, CROUCH, 5);
    bad[100] ^= 0x10;
    assert!(matches!(c.on_state(&bad, 9 * MS), Err(Reject::Crc { .. })));
    assert!(matches!(
        c.on_state(&state(8, CROUCH, 5), 9 * MS),
        Err(Reject::StaleTick { tick: 8, last: 8 })
    ));
    assert!(matches!(
        c.on_state(&bad[..50], 9 * MS),
        Err(Reject::Decode(_))
    ));
    assert_eq!((c.n.bad_crc, c.n.stale_ticks, c.n.bad_decode), (1, 1, 1));
    assert_eq!(
        c.on_state(&state(10, CROUCH, 5), 10 * MS),
        Ok(StateOut::Tick(2))
    );
}

#[test]
fn the_sensor_block_is_in_joint_order() {
    let c = running();
    let mut s = SensorBlock::default();
    c.sensor(1, &mut s);
    assert_eq!(s.q.head::<3>(), CROUCH.map(f64::from));
    assert_eq!(s.qd.head::<3>(), [0.0, 0.5, 1.0]);
    assert_eq!(s.tau_meas.head::<3>(), [0.0, -1.0, -2.0]);
    assert_eq!(s.n_joints, 3);
    assert!(
        (s.t_sim - 0.002).abs() < 1e-12,
        "tick 8 − tick0 6 at 1 ms: {}",
        s.t_sim
    );
    assert!(s.gt_r_base_w.v[0].is_nan(), "no ground truth on a robot");
}

#[test]
fn a_fresh_command_maps_to_the_motors_with_the_limit() {
    let mut c = running();
    let cmd = c
        .on_command(&torque(1, [1.0, -25.0, 3.0]), 9 * MS)
        .expect("applied");
    assert_eq!(
        (
            cmd.motor_cmd[2].tau,
            cmd.motor_cmd[0].tau,
            cmd.motor_cmd[5].tau
        ),
        (1.0, -20.0, 3.0)
    );
    assert_eq!(cmd.motor_cmd[1].mode, 0, "an unmapped motor stays off");
    assert_eq!(cmd.mode_machine, 5, "copied from lowstate");
    assert_eq!(cmd.crc, cmd.compute_crc());
    assert_eq!(c.sat_mask, 0b010, "joint 1 clipped and reported");
    assert_eq!(c.n.tau_clipped, 1);
    // MODE_HOLD: the PD goes to the motor.
    assert_eq!(
        c.on_state(&state(10, CROUCH, 5), 10 * MS),
        Ok(StateOut::Tick(2))
    );
    let hold = CommandBlock {
        mode: MODE_HOLD,
        q_ref: JointVector::from_head(&[0.5, 0.6, 0.7]),
        kp: JointVector::from_head(&[50.0, 60.0, 70.0]),
        kd: JointVector::from_head(&[1.0, 2.0, 3.0]),
        ..torque(2, [0.0; 3])
    };
    let cmd = c.on_command(&hold, 10 * MS).expect("applied");
    assert_eq!(
        (cmd.motor_cmd[5].q, cmd.motor_cmd[5].kp, cmd.motor_cmd[5].kd),
        (0.7, 70.0, 3.0)
    );
    // An old or repeated seq is not applied.
    assert_eq!(c.on_command(&torque(1, [0.0; 3]), 11 * MS), None);
    assert_eq!(c.n.commands_old, 1);
}

#[test]
fn stale_commands_give_damping_never_the_last_torque() {
    let mut c = running();
    assert!(c.on_command(&torque(1, [5.0; 3]), 9 * MS).is_some());
    // Within command_stale_ms of the last fresh command: nothing extra.
    assert_eq!(
        c.on_state(&state(10, CROUCH, 5), 10 * MS),
        Ok(StateOut::Tick(2))
    );
    assert_eq!(c.on_timer(12 * MS), None);
    // A command answering a state received 25 ms ago is stale: not applied.
    assert_eq!(
        c.on_state(&state(12, CROUCH, 5), 18 * MS),
        Ok(StateOut::Tick(3))
    );
    assert_eq!(c.on_command(&torque(2, [5.0; 3]), 35 * MS), None);
    assert_eq!(c.n.commands_stale, 1);
    // No fresh command for > 10 ms: damping on the period.
    let d = c.on_timer(20 * MS).expect("damping");
    assert!(is_damping(&d, 2.0), "{d:?}");
    assert_eq!(
        c.phase,
        Phase::Running,
        "a stale command alone is not latched"
    );
    assert!(
        c.on_command(&torque(3, [5.0; 3]), 36 * MS).is_none(),
        "seq 3 never received"
    );
}

#[test]
fn a_lost_state_latches_damping() {
    let mut c = running();
    assert!(c.on_command(&torque(1, [5.0; 3]), 9 * MS).is_some());
    let d = c.on_timer(8 * MS + 21 * MS).expect("damping");
    assert!(is_damping(&d, 2.0));
    assert_eq!(c.phase, Phase::Safe(SafeCause::StateLost));
    // The state comes back: still damping, no sensor block offered.
    assert_eq!(
        c.on_state(&state(40, CROUCH, 5), 40 * MS),
        Ok(StateOut::Safe)
    );
    assert!(is_damping(&c.on_timer(45 * MS).unwrap(), 2.0));
    assert_eq!(c.on_command(&torque(2, [5.0; 3]), 45 * MS), None);
}

#[test]
fn mode_machine_change_and_overspeed_latch_damping() {
    let mut c = running();
    assert_eq!(
        c.on_state(&state(10, CROUCH, 6), 10 * MS),
        Ok(StateOut::Safe)
    );
    assert_eq!(
        c.phase,
        Phase::Safe(SafeCause::ModeMachine { from: 5, to: 6 })
    );
    let d = c.on_timer(12 * MS).unwrap();
    assert_eq!(
        d.mode_machine, 6,
        "the damping carries the robot's current mode_machine"
    );
    let mut c = running();
    let mut s = LowState {
        tick: 10,
        mode_machine: 5,
        ..LowState::default()
    };
    s.motor_state[5].dq = 9.0;
    assert_eq!(c.on_state(&s.sealed_cdr(), 10 * MS), Ok(StateOut::Safe));
    assert_eq!(
        c.phase,
        Phase::Safe(SafeCause::VelocityLimit { joint: 2, qd: 9.0 })
    );
}

#[test]
fn bad_commands_and_shutdown_give_damping() {
    let mut c = running();
    let d = c
        .on_command(&torque(1, [0.0, f64::NAN, 0.0]), 9 * MS)
        .expect("damping");
    assert!(is_damping(&d, 2.0));
    assert_eq!(c.phase, Phase::Safe(SafeCause::BadCommand { joint: 1 }));
    let mut c = running();
    let bye = CommandBlock {
        flags: CMD_FLAG_SHUTDOWN,
        ..CommandBlock::default()
    };
    assert!(is_damping(&c.on_command(&bye, 9 * MS).unwrap(), 2.0));
    assert_eq!(
        (c.safe_since(), c.shutdown_since()),
        (Some(9 * MS), Some(9 * MS))
    );
    // A shutdown after another latched cause keeps that cause and still ends the run.
    let mut c = running();
    assert!(c.on_timer(40 * MS).is_some());
    assert_eq!(c.phase, Phase::Safe(SafeCause::StateLost));
    c.request_shutdown(50 * MS);
    assert_eq!(c.phase, Phase::Safe(SafeCause::StateLost));
    assert_eq!(c.shutdown_since(), Some(50 * MS));
}
