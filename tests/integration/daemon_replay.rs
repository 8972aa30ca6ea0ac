//! `dcmwalkd`'s whole tick path (wire conversions, supervisor, state source, controller,
//! steering, command) in lockstep over iceoryx2 against the model plant of this process
//! (`dcmwalk::sim::ModelPlant`: forward dynamics with the soles of the plan's support rigid,
//! the support read from the daemon's telemetry block of the same tick, and a swing sole a
//! contact once it comes down onto the ground z = 0: `ModelPlant::qdd_on_ground`, so a touch-down
//! the daemon waits for gets its force), walking the paper's flat walk:
//! - on ground truth, with a velocity command at 1.5 s and a stop command at 4 s on the steps
//!   service: the commands are applied, the walk ends at rest, every answer carries torques;
//! - on the kinematic-inertial estimator (the daemon's default) fed the plant's ideal sensors
//!   (encoders, gyro `Rᵀω`, accelerometer `Rᵀ(a − g)`, the contact wrenches).
//!
//! Both runs are deterministic (lockstep: the daemon's answers depend only on the samples), so
//! the command stream is a fingerprint of the daemon's computation: `DCMWALK_REPLAY_WRITE=DIR`
//! writes each run's `(seq, mode, status, τ)` per tick to `DIR/<run>.bin`,
//! `DCMWALK_REPLAY_COMPARE=DIR` compares them bit for bit with the files there (a refactor of
//! the runtime must not change a bit; docs/daemon.md "Tests").
use dcmwalk::model::{FrameId, Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::RobotState;
use dcmwalk::sim::{integrate, ModelPlant};
use dcmwalk_ipc::lockstep::{Inbox, Outbox};
use dcmwalk_ipc::*;
use glam::DVec3;
use std::path::PathBuf;

#[allow(unused_imports)]
use crate::common;
use crate::lockstep::{assert_clean, model_plant_sample, Daemon, Plant, DT, G};

const NJ: usize = HOAP2_NJ;
const NV: usize = HOAP2_NV;
/// The sample of plant state `st`: exact base fields, ideal IMU (`a_w`: the base origin's
/// acceleration of the last step), the plant's contact wrenches, a foot in contact when loaded.
fn sensor_of(st: &RobotState<NJ>, a_w: DVec3, wrenches: &[[f64; 6]; 2]) -> SensorBlock {
    let loaded = [wrenches[0][2] > 0.0, wrenches[1][2] > 0.0];
    model_plant_sample(st, a_w, wrenches, loaded)
}

/// A step command of `mode` (velocity: `v_x`, `yaw_rate`).
fn step_command(seq: u64, mode: u32, v_x: f64, yaw_rate: f64) -> StepCommandBlock {
    StepCommandBlock {
        seq,
        mode,
        v_x,
        yaw_rate,
        ..StepCommandBlock::default()
    }
}

/// What a run saw: the SUMMARY, the answers, the steering states seen, the command stream.
struct Outcome {
    summary: serde_json::Value,
    answered: u64,
    applied: Vec<u64>,
    stream: Vec<u8>,
    base_w: DVec3,
}

/// The telemetry block of `seq` (published right after the command; polled, bounded).
fn telemetry_of(tel: &Inbox<TelemetryBlock>, seq: u64, daemon: &Daemon) -> TelemetryBlock {
    let mut b = TelemetryBlock::default();
    let t0 = std::time::Instant::now();
    loop {
        if tel.take_one(&mut b).expect("telemetry receive") && b.seq == seq {
            return b;
        }
        assert!(
            t0.elapsed().as_secs() < 10,
            "no telemetry of seq {seq}: {}",
            daemon.stderr()
        );
        std::hint::spin_loop();
    }
}

/// The plant's contact frames for a telemetry support code.
fn contacts(support: u32, feet: &[FrameId; 2]) -> &[FrameId] {
    match support {
        SUPPORT_RIGHT => &feet[..1],
        SUPPORT_LEFT => &feet[1..],
        _ => &feet[..],
    }
}

/// Runs the daemon (`args`: the walk, the state source) for `ticks` ticks against the model
/// plant from the paper's flat-walk crouch; `commands` go out on the steps service at their
/// tick.
fn run(tag: &str, ticks: u64, args: &[&str], commands: &[(u64, StepCommandBlock)]) -> Outcome {
    let model: Model<NJ> = common::hoap2();
    let mut st = common::crouch_state(&model, (-30.0, 60.0, -30.0));
    let feet = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let inst = format!("daemon-replay-{tag}-{}", std::process::id());
    let mut daemon = Daemon::spawn(&inst, ticks, args);
    let mut link = Plant::open(&inst, "daemon-replay-plant");
    let names = ServiceNames::new(&inst);
    let tel = Inbox::<TelemetryBlock>::open(link.node(), &names.telemetry, &names.telemetry_event)
        .expect("telemetry inbox");
    let steps = Outbox::<StepCommandBlock>::open(link.node(), &names.steps, &names.steps_event)
        .expect("steps outbox");
    let mut plant = ModelPlant::<NJ, NV>::new(&model);
    // Standing on both soles, at rest: half the weight on each (only the first sample's).
    let w = model.total_mass() * G / 2.0;
    let mut wrenches = [[0.0, 0.0, w, 0.0, 0.0, 0.0]; 2];
    let mut a_w = DVec3::ZERO;
    link.handshake(&sensor_of(&st, a_w, &wrenches), &mut daemon);
    let mut out = Outcome {
        summary: serde_json::Value::Null,
        answered: 0,
        applied: Vec::new(),
        stream: Vec::new(),
        base_w: DVec3::ZERO,
    };
    for seq in 1.. {
        if let Some((_, c)) = commands.iter().find(|(k, _)| *k == seq) {
            steps.send(c, false).expect("send step command");
        }
        let Some(c) = link.tick(seq, ticks, &sensor_of(&st, a_w, &wrenches), &daemon) else {
            break;
        };
        let c = *c;
        for x in [c.seq, c.mode as u64, c.status as u64] {
            out.stream.extend(x.to_le_bytes());
        }
        for x in &c.tau.v[..NJ] {
            out.stream.extend(x.to_bits().to_le_bytes());
        }
        assert_eq!(
            (c.mode, c.status),
            (MODE_TORQUE, 0),
            "seq {seq}: {}",
            daemon.stderr()
        );
        out.answered += 1;
        let b = telemetry_of(&tel, seq, &daemon);
        if b.steer_state == STEER_APPLIED && !out.applied.contains(&b.steer_seq) {
            out.applied.push(b.steer_seq);
        }
        let tau = nalgebra::SVector::<f64, NJ>::from(c.tau.head::<NJ>());
        let qdd = plant
            .qdd_on_ground(&model, &st, &tau, contacts(b.support, &feet), &feet)
            .unwrap_or_else(|| panic!("seq {seq}: singular contact dynamics"));
        wrenches = [[0.0; 6]; 2];
        for (f, wr) in &plant.last_wrenches {
            wrenches[(*f == feet[1]) as usize] = (*wr).into();
        }
        a_w = DVec3::new(qdd[0], qdd[1], qdd[2]);
        integrate(&mut st, &qdd, DT);
    }
    out.base_w = st.r_base_w;
    out.summary = daemon.summary();
    out
}

/// Writes or compares the command stream of run `name` (`DCMWALK_REPLAY_WRITE` /
/// `DCMWALK_REPLAY_COMPARE`); nothing when neither is set.
fn fingerprint(name: &str, stream: &[u8]) {
    if let Some(dir) = std::env::var_os("DCMWALK_REPLAY_WRITE") {
        let dir = PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("{name}.bin")), stream).unwrap();
    }
    if let Some(dir) = std::env::var_os("DCMWALK_REPLAY_COMPARE") {
        let path = PathBuf::from(dir).join(format!("{name}.bin"));
        let want = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let per_tick = 8 * (3 + NJ);
        assert_eq!(want.len(), stream.len(), "{name}: ticks differ");
        let first = want
            .chunks(per_tick)
            .zip(stream.chunks(per_tick))
            .position(|(a, b)| a != b);
        assert_eq!(first, None, "{name}: the first tick that differs (0-based)");
        println!(
            "{name}: {} ticks bit-identical to {}",
            stream.len() / per_tick,
            path.display()
        );
    }
}

#[test]
fn the_flat_walk_steered_on_ground_truth_is_deterministic_and_clean() {
    let ticks = 9000;
    let commands = [
        (1500, step_command(1, STEP_MODE_VELOCITY, 0.05, 0.1)),
        (4000, step_command(2, STEP_MODE_STOP, 0.0, 0.0)),
    ];
    let o = run(
        "gt",
        ticks,
        &["--scenario", "flat", "--estimator", "ground_truth"],
        &commands,
    );
    let s = &o.summary;
    println!(
        "steered walk: {} answered, applied {:?}, final step {}, base {:?}, compute {}",
        o.answered, o.applied, s["final_step"], o.base_w, s["compute"]
    );
    assert_clean(s, ticks, o.answered);
    assert_eq!(o.applied, [1, 2], "both commands applied");
    assert_eq!(s["plan_finished"], true, "{s}");
    fingerprint("steered_ground_truth", &o.stream);
}

#[test]
fn the_flat_walk_on_the_estimator_is_deterministic_and_clean() {
    // The daemon's defaults: `robust`, whose plan is fitted to the joint speeds (8.33 s,
    // docs/limits.md), and a second at rest.
    let ticks = 9500;
    let o = run("est", ticks, &["--scenario", "flat"], &[]);
    let s = &o.summary;
    println!(
        "estimated walk: {} answered, final step {}, base {:?}, compute {}",
        o.answered, s["final_step"], o.base_w, s["compute"]
    );
    assert_clean(s, ticks, o.answered);
    assert_eq!(s["plan_finished"], true, "{s}");
    assert_eq!(s["final_step"], 8, "{s}");
    fingerprint("flat_estimator", &o.stream);
}
