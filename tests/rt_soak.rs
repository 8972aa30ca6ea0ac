//! Soak of the daemon's whole loop: `dcmwalkd` (the test-profile binary) in lockstep against a
//! fake plant in this process (Rust, same blocks and ports as the real plant) that sends the
//! paper's crouch, standing still, every tick, for a million ticks with telemetry on (the
//! iceoryx2 telemetry service and the CSV writer, to /dev/null). The daemon's global allocator
//! counts the loop thread's heap allocations from the first wait to the last tick: 0; the
//! iceoryx2 per-publish allocations are served by the fixed slab: two per tick (command,
//! telemetry) plus one per handshake answer. Every answer carries its seq, `MODE_TORQUE`,
//! status 0. Overruns and the worst tick are printed (figures, not assertions).
//!
//! `cargo test --test rt_soak` runs 1e5 ticks; `-- --ignored` the 1e6 soak (figures in
//! `docs/daemon.md`).
#[allow(unused_imports)]
mod common;
use common::{crouch_state, hoap2, NJ};
use core::time::Duration;
use dcmwalk::rbd::RobotState;
use dcmwalk_ipc::lockstep::{open_node, Inbox, Outbox};
use dcmwalk_ipc::*;
use std::io::Read;
use std::process::{Command, Stdio};

#[path = "common/handshake.rs"]
mod handshake;
use handshake::handshake;
use std::time::Instant;

fn sensor_of(st: &RobotState<NJ>) -> SensorBlock {
    let q = st.quat_base_w;
    let mut s = SensorBlock {
        n_joints: NJ as u32,
        ..SensorBlock::default()
    };
    s.q.v[..NJ].copy_from_slice(st.theta.as_slice());
    s.gt_r_base_w.v = st.r_base_w.to_array();
    s.gt_quat_base_w.xyzw = [q.x, q.y, q.z, q.w];
    s.imu_quat_w.xyzw = [q.x, q.y, q.z, q.w];
    s.imu_acc_imu.v = [0.0, 0.0, 9.81];
    s.contact_r = 1;
    s.contact_l = 1;
    s
}

struct Run {
    summary: serde_json::Value,
    answered: u64,
    wall_s: f64,
}

fn soak(ticks: u64) -> Run {
    let inst = format!("rt-soak-{}-{ticks}", std::process::id());
    let model = hoap2();
    let good = sensor_of(&crouch_state(&model, (-30.0, 60.0, -30.0)));
    let err_path = std::env::temp_dir().join(format!("{inst}.err"));
    let mut daemon = Command::new(env!("CARGO_BIN_EXE_dcmwalkd"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        // The fake plant here has exact base fields and no F/T model: the ground-truth source.
        .args(["--scenario", "stand", "--instance", &inst, "--no-rt"])
        .args(["--estimator", "ground_truth"])
        .args(["--wait", "hybrid", "--max-ticks", &ticks.to_string()])
        .args(["--telemetry", "/dev/null", "--sample-timeout-ms", "5000"])
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&err_path).expect("stderr file"))
        .spawn()
        .expect("start dcmwalkd");
    let names = ServiceNames::new(&inst);
    let node = open_node("rt-soak-plant").expect("node");
    let sensor: Outbox<SensorBlock> =
        Outbox::open(&node, &names.sensor, &names.sensor_event).expect("sensor outbox");
    let command: Inbox<CommandBlock> =
        Inbox::open(&node, &names.command, &names.command_event).expect("command inbox");
    let spin = Duration::from_micros(50);
    let mut c = CommandBlock::default();
    // Handshake: repeat the hello until it is answered.
    handshake(
        &node,
        &sensor,
        &command,
        &good,
        &mut c,
        || true,
        || std::fs::read_to_string(&err_path).unwrap_or_default(),
    );
    let t_loop = Instant::now();
    let mut s = good;
    let mut answered = 0u64;
    let mut seq = 0u64;
    'ticks: loop {
        seq += 1;
        s.seq = seq;
        s.t_sim = (seq - 1) as f64 * 1e-3;
        sensor.send(&s, true).expect("send sample");
        loop {
            command
                .wait_one(
                    &node,
                    &mut c,
                    WaitMode::Hybrid,
                    spin,
                    Duration::from_secs(10),
                )
                .unwrap_or_else(|e| panic!("no answer to seq {seq}: {e}"));
            if c.flags & CMD_FLAG_SHUTDOWN != 0 {
                break 'ticks;
            }
            if c.seq == 0 {
                continue; // a queued hello answered again
            }
            if c.seq == seq && c.mode == MODE_DAMPING && seq == ticks + 1 {
                continue; // the final safe command answers the pending sample
            }
            assert_eq!(c.seq, seq, "answers in order");
            assert_eq!(
                (c.mode, c.status),
                (MODE_TORQUE, 0),
                "seq {seq}: nominal torque"
            );
            answered += 1;
            break;
        }
    }
    let wall_s = t_loop.elapsed().as_secs_f64();
    let status = daemon.wait().expect("daemon exit");
    let mut out = String::new();
    daemon
        .stdout
        .take()
        .expect("stdout")
        .read_to_string(&mut out)
        .expect("read stdout");
    let err = std::fs::read_to_string(&err_path).unwrap_or_default();
    let _ = std::fs::remove_file(&err_path);
    assert!(status.success(), "daemon exit {status:?}: {err}");
    let line = out
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("SUMMARY "))
        .unwrap_or_else(|| panic!("no SUMMARY: {out}\n{err}"));
    Run {
        summary: serde_json::from_str(line).expect("SUMMARY json"),
        answered,
        wall_s,
    }
}

fn check(ticks: u64) {
    let r = soak(ticks);
    let s = &r.summary;
    let n = |k: &str| s[k].as_u64().unwrap_or_else(|| panic!("SUMMARY.{k}: {s}"));
    println!(
        "soak {ticks} ticks: {:.1} s wall ({:.1} us/tick), overruns {}, misses {}, longest gap {} us, compute {}, heap {} slab {}",
        r.wall_s,
        r.wall_s * 1e6 / ticks as f64,
        n("overruns"),
        n("misses"),
        s["gap_max_us"],
        s["compute"],
        n("heap_in_loop"),
        n("slab_in_loop")
    );
    assert_eq!(s["exit"], "max_ticks", "{s}");
    assert_eq!(n("ticks"), ticks);
    assert_eq!(r.answered, ticks, "every tick answered with torques");
    assert_eq!(n("first_fault_code"), 0, "{s}");
    assert_eq!(n("heap_in_loop"), 0, "heap allocations in the loop: {s}");
    // two publishes per tick through the slab, plus one per hello answered inside the loop
    let slab = n("slab_in_loop");
    assert!(
        (2 * ticks..2 * ticks + 64).contains(&slab),
        "slab allocations {slab} for {ticks} ticks"
    );
}

/// The CI version: 100 000 ticks (`DCMWALK_SOAK_TICKS` overrides).
#[test]
fn lockstep_ticks_with_telemetry_allocate_nothing() {
    let n = std::env::var("DCMWALK_SOAK_TICKS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    check(n);
}

/// The long version: 1 000 000 ticks.
#[test]
#[ignore = "long soak (1e6 ticks, minutes): cargo test --test rt_soak -- --ignored"]
fn a_million_lockstep_ticks_with_telemetry_allocate_nothing() {
    check(1_000_000);
}
