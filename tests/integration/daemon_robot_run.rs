//! `dcmwalkd` for joint counts other than HOAP-2's 20, in lockstep over iceoryx2 against the
//! model plant (`dcmwalk::sim::ModelPlant`, in this process: forward dynamics with both soles
//! rigid, the daemon's torques integrated every 1 ms tick): the 25-joint HOAP-2 variant
//! (`--urdf models/hoap2_25.urdf`, no download) and Unitree G1 29 dof (`--robot
//! models/g1.toml`, its URDF from example-robot-data in the project venv: `#[ignore = "venv: …"]`,
//! run by harness/check, failing without the venv: tests/integration/venv/mod.rs). Each run stands a few
//! hundred ticks: every answer its seq with
//! `MODE_TORQUE`, status 0 and `n_joints` = the robot's count (zeros past it), no fault, the
//! robot still in its crouch (joint and base drift bounded), and the daemon's counting
//! allocator reports `heap_in_loop` 0 (the RT loop of that instantiation allocates nothing) and
//! the slab's two publishes per tick. Not an independent oracle of the controller (the plant
//! shares the rigid-body code); what it checks is the daemon's path for another size.
use dcmwalk::model::{FrameId, Model};
use dcmwalk::rbd::{posture, Data, RobotState};
use dcmwalk::robot::RobotDescription;
use dcmwalk::sim::{integrate, ModelPlant};
use dcmwalk_ipc::*;
use nalgebra::SVector;
use std::path::PathBuf;
use std::process::Command;

use crate::lockstep::{assert_clean, model_plant_sample, Daemon, Plant, DT};

const TICKS: u64 = 400;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The sample of the standing plant's state: at rest (the IMU's acceleration 0), both feet on.
fn sensor_of<const NJ: usize>(st: &RobotState<NJ>, wrenches: &[[f64; 6]; 2]) -> SensorBlock {
    model_plant_sample(st, glam::DVec3::ZERO, wrenches, [true, true])
}

struct Outcome {
    summary: serde_json::Value,
    answered: u64,
    /// Largest excursion from the crouch (rad) of a leg joint (a hip, knee or ankle), of any
    /// other joint, and the base height change (m).
    joint_drift: f64,
    other_drift: f64,
    base_dz: f64,
}

/// Runs the daemon (`args` choose the robot) against the model plant for `TICKS`, from the
/// joint angles `theta` standing on both soles.
fn run<const NJ: usize, const NV: usize>(
    tag: &str,
    model: &Model<NJ>,
    theta: &SVector<f64, NJ>,
    args: &[&str],
) -> Outcome {
    let inst = format!("daemon-robot-run-{tag}-{}", std::process::id());
    let feet: [FrameId; 2] = [
        model.frame_id("r_sole").expect("r_sole"),
        model.frame_id("l_sole").expect("l_sole"),
    ];
    let s0 = posture::standing_on_feet(model, &mut Data::<NJ, NV>::new(model), theta, &feet);
    // The plant has exact base fields and no IMU model: the ground-truth state source.
    let mut daemon = Daemon::start(&inst, TICKS, args);
    let mut link = Plant::open(&inst, "daemon-robot-run-plant");
    let mut plant = ModelPlant::<NJ, NV>::new(model);
    let mut st = s0;
    // The standing wrenches of the first solve (zero torque) stand in for the hello's.
    let mut wrenches = [[0.0; 6]; 2];
    link.handshake(&sensor_of(&st, &wrenches), &mut daemon);
    let is_leg: Vec<bool> = (model.joint_names.iter())
        .map(|n| ["hip", "knee", "ankle"].iter().any(|k| n.contains(k)))
        .collect();
    let (mut answered, mut joint_drift, mut other_drift) = (0u64, 0.0f64, 0.0f64);
    for seq in 1.. {
        let Some(c) = link.tick(seq, TICKS, &sensor_of(&st, &wrenches), &daemon) else {
            break;
        };
        assert_eq!(
            (c.mode, c.status, c.n_joints),
            (MODE_TORQUE, 0, NJ as u32),
            "seq {seq}: nominal torque for {NJ} joints: {}",
            daemon.stderr()
        );
        assert!(
            c.tau.v[NJ..].iter().all(|&x| x == 0.0),
            "seq {seq}: torques past joint {NJ} are not zero"
        );
        answered += 1;
        let tau = nalgebra::SVector::<f64, NJ>::from(c.tau.head::<NJ>());
        assert!(tau.iter().all(|x| x.is_finite()), "seq {seq}: torque {tau}");
        let qdd = plant
            .qdd(model, &st, &tau, &feet)
            .unwrap_or_else(|| panic!("seq {seq}: singular contact dynamics"));
        for (k, (_, w)) in plant.last_wrenches.iter().enumerate() {
            wrenches[k] = (*w).into();
        }
        integrate(&mut st, &qdd, DT);
        for (j, d) in (st.theta - s0.theta).iter().enumerate() {
            let drift = if is_leg[j] {
                &mut joint_drift
            } else {
                &mut other_drift
            };
            *drift = drift.max(d.abs());
        }
    }
    Outcome {
        summary: daemon.summary(),
        answered,
        joint_drift,
        other_drift,
        base_dz: st.r_base_w.z - s0.r_base_w.z,
    }
}

/// A telemetry file of this process in the temporary directory, and its path as an argument.
fn temp_file(ext: &str) -> (PathBuf, String) {
    let path = std::env::temp_dir().join(format!("daemon-robot-run-{}.{ext}", std::process::id()));
    let arg = path.to_string_lossy().into_owned();
    (path, arg)
}

fn check(name: &str, o: &Outcome) {
    let s = &o.summary;
    let n = |k: &str| s[k].as_u64().unwrap_or_else(|| panic!("SUMMARY.{k}: {s}"));
    println!(
        "{name}: {} ticks answered, joint drift {:.2e} rad (legs) {:.2e} (others), base dz {:.2e} m, heap {} slab {}, compute {}",
        o.answered,
        o.joint_drift,
        o.other_drift,
        o.base_dz,
        n("heap_in_loop"),
        n("slab_in_loop"),
        s["compute"]
    );
    assert_clean(s, TICKS, o.answered);
    assert_eq!(n("faulted_ticks"), 0, "{s}");
    // Standing: the crouch held (a wrong joint mapping or torque sign moves it by far more,
    // within ticks). `robust`'s `limit_avoidance` moves a damped joint that starts inside a
    // limit's 0.1 rad band out of it (HOAP-2's shoulder rolls start 1° from their stops: 0.025
    // rad in these 0.4 s), and the legs follow the CoM (0.022 rad, the base 1.1 mm down; both
    // 0 without it): the damped joints within the band, the legs within 0.08 rad.
    assert!(
        o.joint_drift < 0.08,
        "{name}: leg joints moved {} rad",
        o.joint_drift
    );
    assert!(
        o.other_drift < 0.12,
        "{name}: other joints moved {} rad",
        o.other_drift
    );
    assert!(o.base_dz.abs() < 2e-3, "{name}: base moved {} m", o.base_dz);
}

#[test]
fn the_25_joint_hoap2_stands_with_dcmwalkd_and_its_loop_allocates_nothing() {
    let model = Model::<25>::from_urdf_file(root().join("models/hoap2_25.urdf")).unwrap();
    let desc = dcmwalk::robot::RobotDescription::load(root().join("models/hoap2_25.toml")).unwrap();
    let theta = posture::crouch(&model, &desc, "flat").unwrap();
    let (csv, csv_arg) = temp_file("csv");
    let o = run::<25, 31>(
        "h25",
        &model,
        &theta,
        &["--urdf", "models/hoap2_25.urdf", "--telemetry", &csv_arg],
    );
    check("hoap2_25", &o);
    // The CSV of the 25-joint instantiation: one torque column per joint, a row per tick.
    let text = std::fs::read_to_string(&csv).expect("telemetry CSV");
    let _ = std::fs::remove_file(&csv);
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let taus = header.iter().filter(|c| c.starts_with("tau_")).count();
    assert_eq!(taus, 25, "torque columns");
    assert!(header.contains(&"tau_24") && header.contains(&"dcm_int_z"));
    assert_eq!(
        text.lines().count() as u64,
        TICKS + 1,
        "header + a row per tick"
    );
    assert_eq!(o.summary["telemetry_rows"].as_u64(), Some(TICKS));
}

/// example-robot-data's `share` directory from the project venv, or `None` (with why).
fn example_robot_data_share() -> Option<PathBuf> {
    let py = match std::env::var_os("DCMWALK_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => std::env::var_os("DCMWALK_VENV")
            .map(PathBuf::from)
            .unwrap_or_else(|| root().join(".venv"))
            .join("bin/python"),
    };
    let out = Command::new(&py)
        .args([
            "-c",
            "from dcmwalk_harness import robot; print(robot.example_robot_data_share())",
        ])
        .env("PYTHONPATH", root().join("harness"))
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let dir = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
            dir.join("example-robot-data").is_dir().then_some(dir)
        }
        _ => None,
    }
}

#[test]
#[ignore = "venv: G1's URDF from example-robot-data in the project venv (tests/integration/venv/mod.rs)"]
fn unitree_g1_stands_with_dcmwalkd_and_its_loop_allocates_nothing() {
    // Not found is a failure with its reason, not a pass: this test could not fail otherwise.
    let share = example_robot_data_share().unwrap_or_else(|| {
        panic!(
            "example-robot-data (G1's URDF) not found in the project venv: create it \
             (harness/check does: `source harness/_env.sh; ensure_venv`), or set DCMWALK_VENV \
             or DCMWALK_PYTHON to a venv that has it"
        )
    });
    let desc = RobotDescription::load(root().join("models/g1.toml")).unwrap();
    let model = desc
        .load_model::<29>(&root().join("models"), std::slice::from_ref(&share))
        .unwrap();
    let theta = posture::crouch(&model, &desc, &desc.default_gait).unwrap();
    let share = share.to_string_lossy().into_owned();
    // MCAP telemetry: its writer sets up from the description's URDF and the G1 model.
    let (mcap, mcap_arg) = temp_file("mcap");
    let o = run::<29, 35>(
        "g1",
        &model,
        &theta,
        &[
            "--robot",
            "models/g1.toml",
            "--package-path",
            &share,
            "--telemetry",
            &mcap_arg,
            "--telemetry-format",
            "mcap",
        ],
    );
    let size = std::fs::metadata(&mcap).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_file(&mcap);
    check("g1", &o);
    assert_eq!(
        o.summary["telemetry_rows"].as_u64(),
        Some(TICKS),
        "MCAP records"
    );
    assert!(size > 10_000, "MCAP file of {size} B");
}
