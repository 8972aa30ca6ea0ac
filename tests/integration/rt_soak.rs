//! Soak of the daemon's whole loop: `dcmwalkd` (the test-profile binary) in lockstep against a
//! fake plant in this process (Rust, same blocks and ports as the real plant) that sends the
//! paper's crouch, standing still, every tick, for a million ticks with telemetry on (the
//! iceoryx2 telemetry service and the CSV writer, to /dev/null). The daemon's global allocator
//! counts the loop thread's heap allocations from the first wait to the last tick: 0; the
//! iceoryx2 per-publish allocations are served by the fixed slab: two per tick (command,
//! telemetry) plus one per handshake answer. Every answer carries its seq, `MODE_TORQUE`,
//! status 0. Overruns and the worst tick are printed (figures, not assertions).
//!
//! `cargo test --test integration rt_soak::` runs 1e5 ticks; `-- --ignored` the 1e6 soak (figures in
//! `docs/daemon.md`).
#[allow(unused_imports)]
use crate::common;
use crate::common::{crouch_state, hoap2, NJ};
use dcmwalk::rbd::RobotState;
use dcmwalk_ipc::*;
use std::time::Instant;

use crate::lockstep::{assert_clean, Daemon, Plant};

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
    // The fake plant here has exact base fields and no F/T model: the ground-truth source.
    let mut daemon = Daemon::start(&inst, ticks, &["--telemetry", "/dev/null"]);
    let mut plant = Plant::open(&inst, "rt-soak-plant");
    plant.handshake(&good, &mut daemon);
    let t_loop = Instant::now();
    let mut answered = 0u64;
    for seq in 1.. {
        let Some(c) = plant.tick(seq, ticks, &good, &daemon) else {
            break;
        };
        assert_eq!(
            (c.mode, c.status),
            (MODE_TORQUE, 0),
            "seq {seq}: nominal torque"
        );
        answered += 1;
    }
    let wall_s = t_loop.elapsed().as_secs_f64();
    Run {
        summary: daemon.summary(),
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
    assert_clean(s, ticks, r.answered);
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
#[ignore = "long soak (1e6 ticks, minutes): cargo test --test integration rt_soak:: -- --ignored"]
fn a_million_lockstep_ticks_with_telemetry_allocate_nothing() {
    check(1_000_000);
}
