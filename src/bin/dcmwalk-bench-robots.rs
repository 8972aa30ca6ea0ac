//! Per-robot rows of `harness/bench` (docs/robots.md, docs/bench.md): for each robot description
//! the joint count picks the compiled instantiation (`dispatch_joint_count!`), then
//! - `tick`: the controller is set up in the description's crouch (`default_gait` posture,
//!   standing on its soles) for the paper's flat walk (or standing, `--scenario stand`), the
//!   closed loop with the model plant (`dcmwalk::sim::ModelPlant`, 1 ms) is recorded, and each
//!   recorded `(t, state)` is replayed through a fresh controller's `tick`, timed (one monotonic
//!   clock read before and after each tick) — the same measurement as `dcmwalk-bench tick`;
//! - `rbd`: the rigid-body sequence of one tick's dynamics stage (kinematics, CRBA, nonlinear
//!   effects, CoM and its Jacobian, centroidal, the feet's Jacobians and bias accelerations) on
//!   seeded random states inside the joint limits, timed per call.
//!
//! Prints a table, writes JSON (`--out`); fails (exit 2) only when it could not measure. The
//! recording is not a walking test: a robot that falls in the model plant is reported as such
//! (its ticks up to the fall are still timed).
use clap::Parser;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::dispatch_joint_count;
use dcmwalk::model::{FrameId, Model, ModelError};
use dcmwalk::plan::Support;
use dcmwalk::rbd::{self, Data, RobotState};
use dcmwalk::robot::{RobotDescription, RobotError, RobotSpec};
use dcmwalk::sim::{integrate, ModelPlant};
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};
use serde_json::{json, Value};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "dcmwalk tick latency and rigid-body sequence per robot description")]
struct Cli {
    /// Robot descriptions (models/<robot>.toml), in the order of the rows.
    #[arg(long, num_args = 1.., default_values = ["models/hoap2.toml", "models/g1.toml", "models/talos.toml", "models/bolt.toml"])]
    robot: Vec<PathBuf>,
    /// A directory holding packages for `package://` URDFs (repeatable; then
    /// $DCMWALK_PACKAGE_PATH).
    #[arg(long)]
    package_path: Vec<PathBuf>,
    /// The recorded walk.
    #[arg(long, value_enum, default_value = "flat")]
    scenario: Walk,
    /// Ticks timed per robot (cycling through the recording); rbd calls timed per robot.
    #[arg(long)]
    ticks: Option<usize>,
    /// Fewer samples (a smoke run in seconds).
    #[arg(long)]
    quick: bool,
    #[arg(long, default_value = "out/bench/robots.json")]
    out: PathBuf,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Walk {
    Flat,
    Stand,
}

use dcmwalk::bin_support::bench_stats;

/// Nanosecond samples → median, p99, p99.9, p99.99, mean, min, max (the shared module's
/// `ceil(p n) − 1` order statistics).
fn stats(ns: &mut [u64]) -> Value {
    bench_stats::stats(None, ns)
}

/// The recorded closed loop: every `(t, state)` the controller saw, and how it ended.
struct Recording<const NJ: usize> {
    state0: RobotState<NJ>,
    ticks: Vec<(f64, RobotState<NJ>, Support)>,
    steps: usize,
    finished: bool,
    /// Largest `|ξ − ξ_des|` of the recording (m) and the base's travel, end minus start (m).
    dcm_error_max_m: f64,
    base_travel_w: DVec3,
    /// `Some(why)` when the loop stopped early (a tick error or the base fell 20 % of its height).
    stopped: Option<String>,
}

/// Why a robot's row could not be measured.
#[derive(Debug, thiserror::Error)]
enum RowError {
    #[error("{0}")]
    Robot(#[from] RobotError),
    #[error("{0}")]
    Model(#[from] ModelError),
    #[error("controller setup: {0}")]
    Controller(#[from] dcmwalk::controller::SetupError),
}

/// Why the binary could not measure (exit 2).
#[derive(Debug, thiserror::Error)]
enum RobotsError {
    #[error("{path}: {source}")]
    Row { path: PathBuf, source: RowError },
    #[error("{path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn controller<const NJ: usize, const NV: usize>(
    spec: &RobotSpec<NJ>,
    scenario: Scenario,
    s0: &RobotState<NJ>,
) -> Result<Controller<NJ, NV>, RowError> {
    let cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    Ok(Controller::new(spec, cfg, s0)?)
}

fn record<const NJ: usize, const NV: usize>(
    spec: &RobotSpec<NJ>,
    scenario: Scenario,
    s0: RobotState<NJ>,
) -> Result<Recording<NJ>, RowError> {
    let (model, feet) = (spec.model(), spec.feet().frames);
    let mut c = controller::<NJ, NV>(spec, scenario, &s0)?;
    let duration = c.plan().map_or(2.0, |p| p.duration() + 0.2);
    let mut plant = ModelPlant::<NJ, NV>::new(model);
    let dt = 1e-3;
    let mut s = s0;
    let mut ticks = Vec::new();
    let mut stopped = None;
    let mut dcm_error_max_m = 0.0f64;
    for k in 0..(duration / dt) as usize {
        let t = k as f64 * dt;
        if let Err(e) = c.tick(t, &s) {
            stopped = Some(format!("tick error at t = {t:.3} s: {e}"));
            break;
        }
        let r = c.report();
        dcm_error_max_m = dcm_error_max_m.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        ticks.push((t, s, r.support));
        let contacts: &[FrameId] = match r.support {
            Support::Both => &feet,
            Support::Right => &feet[..1],
            Support::Left => &feet[1..],
        };
        let Some(qdd) = plant.qdd(model, &s, &r.tau, contacts) else {
            stopped = Some(format!("singular contact dynamics at t = {t:.3} s"));
            break;
        };
        integrate(&mut s, &qdd, dt);
        if s.r_base_w.z < 0.8 * s0.r_base_w.z || !s.r_base_w.is_finite() {
            stopped = Some(format!(
                "base fell below 80 % of its height at t = {t:.3} s"
            ));
            break;
        }
    }
    let r = c.report();
    Ok(Recording {
        state0: s0,
        ticks,
        steps: r.step,
        finished: r.finished && stopped.is_none(),
        dcm_error_max_m,
        base_travel_w: s.r_base_w - s0.r_base_w,
        stopped,
    })
}

/// Replays the recording (fresh controller per pass) until `n` ticks are timed.
fn replay<const NJ: usize, const NV: usize>(
    scenario: Scenario,
    spec: &RobotSpec<NJ>,
    rec: &Recording<NJ>,
    n: usize,
) -> Result<Vec<u64>, RowError> {
    let mut ns = Vec::with_capacity(n);
    if rec.ticks.is_empty() {
        return Ok(ns);
    }
    'passes: loop {
        let mut c = controller::<NJ, NV>(spec, scenario, &rec.state0)?;
        for (t, s, _) in &rec.ticks {
            if ns.len() >= n {
                break 'passes;
            }
            let t0 = Instant::now();
            let res = c.tick(*t, black_box(s));
            let dt = t0.elapsed().as_nanos() as u64;
            if res.is_err() {
                // The recording ended on this tick's error: the pass ends here too.
                continue 'passes;
            }
            black_box(&c.report().tau);
            ns.push(dt);
        }
    }
    Ok(ns)
}

/// Seeded random states inside the joint limits (xorshift; the base anywhere, tilted).
fn random_states<const NJ: usize>(model: &Model<NJ>, n: usize) -> Vec<RobotState<NJ>> {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut u = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let mut sym = |a: f64| a * (2.0 * u() - 1.0);
            let r = DVec3::new(sym(0.5), sym(0.5), sym(0.5));
            let axis = DVec3::new(sym(1.0), sym(1.0), sym(1.0)).normalize_or(DVec3::Z);
            let quat = DQuat::from_axis_angle(axis, sym(2.5));
            let v = DVec3::new(sym(0.5), sym(0.5), sym(0.5));
            let w = DVec3::new(sym(2.0), sym(2.0), sym(2.0));
            let theta = SVector::<f64, NJ>::from_fn(|k, _| {
                let (lo, hi) = (model.lower[k].max(-3.0), model.upper[k].min(3.0));
                lo + (hi - lo) * u()
            });
            let theta_dot = SVector::<f64, NJ>::from_fn(|_, _| 6.0 * u() - 3.0);
            RobotState {
                r_base_w: r,
                quat_base_w: quat,
                theta,
                v_base_w: v,
                omega_base_w: w,
                theta_dot,
            }
        })
        .collect()
}

/// The rigid-body sequence of the dynamics stage, timed per call over `reps` calls.
fn time_rbd<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    feet: [FrameId; 2],
    reps: usize,
) -> Value {
    let states = random_states(model, 64);
    let mut d = Data::<NJ, NV>::new(model);
    let mut jac = [SMatrix::<f64, 6, NV>::zeros(); 2];
    let mut jc = SMatrix::<f64, 3, NV>::zeros();
    let mut call = |s: &RobotState<NJ>| {
        rbd::kinematics(model, &mut d, s);
        rbd::crba(model, &mut d);
        black_box(rbd::nonlinear_effects(model, &mut d));
        rbd::com(model, &mut d);
        rbd::com_jacobian(model, &d, &mut jc);
        rbd::centroidal(model, &mut d);
        for (j, &f) in jac.iter_mut().zip(&feet) {
            rbd::frame_jacobian(model, &d, f, j);
            black_box(rbd::frame_bias_acceleration(model, &d, f));
        }
        black_box(&d.mass_matrix);
    };
    for k in 0..reps.min(2000) {
        call(&states[k % states.len()]);
    }
    let mut ns = Vec::with_capacity(reps);
    for k in 0..reps {
        let t0 = Instant::now();
        call(black_box(&states[k % states.len()]));
        ns.push(t0.elapsed().as_nanos() as u64);
    }
    stats(&mut ns)
}

/// The description's spec (model, feet) and the state standing in its `default_gait` crouch.
fn setup<const NJ: usize, const NV: usize>(
    desc: &RobotDescription,
    dir: &Path,
    package_dirs: &[PathBuf],
) -> Result<(RobotSpec<NJ>, RobotState<NJ>), RowError> {
    let model = desc.load_model::<NJ>(dir, package_dirs)?;
    let spec = RobotSpec::from_model(desc.clone(), model)?;
    let s0 = spec.standing::<NV>(spec.default_crouch());
    Ok((spec, s0))
}

/// The rigid-body sequence row of one robot.
fn bench_rbd<const NJ: usize, const NV: usize>(
    desc: &RobotDescription,
    dir: &Path,
    package_dirs: &[PathBuf],
    reps: usize,
) -> Result<Value, RowError> {
    let (spec, _) = setup::<NJ, NV>(desc, dir, package_dirs)?;
    let (model, feet) = (spec.model().clone(), spec.feet().frames);
    Ok(json!({
        "robot": desc.name,
        "joints": NJ,
        "nv": NV,
        "rbd_sequence": time_rbd::<NJ, NV>(&model, feet, reps),
    }))
}

/// The controller's tick over the recorded closed loop: `(recorded, tick stats)`.
fn bench_tick<const NJ: usize, const NV: usize>(
    desc: &RobotDescription,
    dir: &Path,
    package_dirs: &[PathBuf],
    walk: Walk,
    n_ticks: usize,
) -> Result<(Value, Value), RowError> {
    let (spec, s0) = setup::<NJ, NV>(desc, dir, package_dirs)?;
    let scenario = match walk {
        Walk::Flat => Scenario::Flat,
        Walk::Stand => Scenario::Stand,
    };
    let rec = record::<NJ, NV>(&spec, scenario, s0)?;
    let mut tick_ns = replay::<NJ, NV>(scenario, &spec, &rec, n_ticks)?;
    Ok((
        json!({
            "ticks": rec.ticks.len(),
            "steps": rec.steps,
            "plan_finished": rec.finished,
            "dcm_error_max_m": rec.dcm_error_max_m,
            "base_travel_m": rec.base_travel_w.to_array(),
            "stopped": rec.stopped,
        }),
        stats(&mut tick_ns),
    ))
}

fn run(cli: &Cli) -> Result<Value, RobotsError> {
    let env = std::env::var_os("DCMWALK_PACKAGE_PATH").unwrap_or_default();
    let dirs: Vec<PathBuf> = cli
        .package_path
        .iter()
        .cloned()
        .chain(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()))
        .collect();
    let n = cli.ticks.unwrap_or(if cli.quick { 5_000 } else { 100_000 });
    let mut rows = Vec::new();
    for path in &cli.robot {
        let at = |source: RowError| RobotsError::Row {
            path: path.clone(),
            source,
        };
        let desc = RobotDescription::load(path).map_err(|e| at(e.into()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut row = dispatch_joint_count!(desc.joint_count, bench_rbd(&desc, dir, &dirs, n))
            .map_err(|e| at(e.into()))?
            .map_err(at)?;
        row["scenario"] = json!(format!("{:?}", cli.scenario).to_lowercase());
        // The controller compiles for NV >= 18 (task 1 has 18 rows in double support): not for
        // Bolt's 6 joints.
        match dispatch_joint_count!(
            in [20 26] [25 31] [29 35] [32 38];
            desc.joint_count,
            bench_tick(&desc, dir, &dirs, cli.scenario, n)
        ) {
            Ok(Ok((recorded, tick))) => {
                row["recorded"] = recorded;
                row["tick"] = tick;
            }
            // A controller setup that fails is named, not fatal.
            Ok(Err(e)) => row["tick_not_measured"] = json!(e.to_string()),
            Err(e) => row["tick_not_measured"] = json!(format!("no controller instantiation: {e}")),
        }
        rows.push(row);
    }
    Ok(json!({ "format": "dcmwalk-bench-robots/1", "rows": rows }))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let doc = match run(&cli) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("dcmwalk-bench-robots: {e}");
            return ExitCode::from(2);
        }
    };
    let us = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN) / 1e3;
    println!(
        "{:<8} {:>4} {:>9} {:>9} {:>9} {:>11} {:>11}  notes",
        "robot", "NJ", "tick n", "p50 µs", "p99 µs", "rbd p50 µs", "rbd p99 µs"
    );
    for r in doc["rows"].as_array().into_iter().flatten() {
        let rec = &r["recorded"];
        let note = match r["tick_not_measured"].as_str() {
            Some(why) => format!("tick not measured: {why}"),
            None => format!(
                "recorded {} ticks, {} steps, max DCM error {:.4} m, base travel x {:.3} m, {}",
                rec["ticks"],
                rec["steps"],
                rec["dcm_error_max_m"].as_f64().unwrap_or(f64::NAN),
                rec["base_travel_m"][0].as_f64().unwrap_or(f64::NAN),
                rec["stopped"].as_str().map_or_else(
                    || format!("finished: {}", rec["plan_finished"]),
                    str::to_string
                )
            ),
        };
        println!(
            "{:<8} {:>4} {:>9} {:>9.2} {:>9.2} {:>11.2} {:>11.2}  {note}",
            r["robot"].as_str().unwrap_or("?"),
            r["joints"],
            r["tick"]["samples"],
            us(&r["tick"], "median_ns"),
            us(&r["tick"], "p99_ns"),
            us(&r["rbd_sequence"], "median_ns"),
            us(&r["rbd_sequence"], "p99_ns"),
        );
    }
    if let Some(dir) = cli.out.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    let written = std::fs::write(&cli.out, doc.to_string()).map_err(|source| RobotsError::Write {
        path: cli.out.clone(),
        source,
    });
    if let Err(e) = written {
        eprintln!("dcmwalk-bench-robots: {e}");
        return ExitCode::from(2);
    }
    println!("wrote {}", cli.out.display());
    ExitCode::SUCCESS
}
