//! Benchmark binary of `harness/bench` (docs/bench.md): tick latency over recorded walks and the
//! rigid-body kernels on the peers' random states. Prints what it measured, writes JSON; fails
//! (exit 2) only when it could not measure.
//!
//! - `tick`: records the flat and stairs walks in closed loop with the model plant
//!   (`dcmwalk::sim::ModelPlant`, whole plan), then replays each recorded `(t, state)` through a
//!   fresh controller's `tick` until `--ticks` ticks are timed (one monotonic clock read before
//!   and after each tick), and as many again through `tick_timed` with a monotonic
//!   [`StageClock`] (per-stage breakdown), and as many again with the kinematic-inertial
//!   estimator's `update` before each tick (`tick_estimated`: the daemon's default state
//!   source, on the recording's ideal sensor values). Pinned to one CPU when permitted.
//! - `kernels`: our rigid-body kernels on `out/bench/states.json` (format of
//!   benches/peers/README.md), timed like the Pinocchio binary (each call between two clock
//!   reads, `--reps` calls cycling through the states after `--warmup` untimed ones).
use clap::{Parser, Subcommand};
use dcmwalk::controller::{Controller, ControllerConfig, Scenario, StageClock, TickStage};
use dcmwalk::estimate::{update as estimate_update, EstimatorConfig, EstimatorState, Measurements};
use dcmwalk::model::{FrameId, Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::plan::Support;
use dcmwalk::rbd::{self, Data, RobotState};
use dcmwalk::sim::{integrate, ModelPlant};
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};
use serde_json::{json, Value};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const NJ: usize = HOAP2_NJ;
const NV: usize = HOAP2_NV;
const STAGES: [(TickStage, &str); 6] = [
    (TickStage::Dynamics, "dynamics"),
    (TickStage::Plan, "plan"),
    (TickStage::Momentum, "momentum"),
    (TickStage::Distribution, "distribution"),
    (TickStage::Ik, "ik"),
    (TickStage::Torque, "torque"),
];

#[derive(Parser, Debug)]
#[command(about = "dcmwalk tick latency and rigid-body kernel benchmarks (docs/bench.md)")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// URDF (relative to the working directory; harness/bench runs from the repository root).
    #[arg(long, global = true, default_value = "models/hoap2.urdf")]
    model: PathBuf,
    /// CPU to pin to (default: the last CPU of the current affinity mask).
    #[arg(long, global = true)]
    cpu: Option<usize>,
    /// Fewer samples (a smoke run in seconds).
    #[arg(long, global = true)]
    quick: bool,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Tick latency over the recorded flat and stairs walks.
    Tick {
        /// Ticks timed in total (per clock variant), cycling through the recordings.
        #[arg(long)]
        ticks: Option<usize>,
        #[arg(long, default_value = "out/bench/tick_latency.json")]
        out: PathBuf,
    },
    /// Rigid-body kernels on the peers' random states.
    Kernels {
        #[arg(long, default_value = "out/bench/states.json")]
        states: PathBuf,
        /// Timed calls per kernel.
        #[arg(long)]
        reps: Option<usize>,
        #[arg(long, default_value_t = 2000)]
        warmup: usize,
        #[arg(long, default_value = "out/bench/rust_kernels.json")]
        out: PathBuf,
    },
    /// Every replay tick's outputs (ground truth and estimated) to a file; with `--compare`,
    /// the largest difference to an earlier file (exit 1 above `--tol`): the equality check
    /// of a speed change (docs/bench.md "Speed work").
    Outputs {
        #[arg(long, default_value = "out/bench/tick_outputs.bin")]
        out: PathBuf,
        #[arg(long)]
        compare: Option<PathBuf>,
        #[arg(long, default_value_t = 1e-12)]
        tol: f64,
        /// Replay this recording (written here first when missing), so that a build whose
        /// closed loop differs by round-off replays the same states.
        #[arg(long)]
        recording: Option<PathBuf>,
    },
}

#[path = "bench_common/stats.rs"]
mod bench_stats;
use bench_stats::interleave;

/// Nanosecond samples → the statistics of the peers (`ceil(p n) − 1` order statistics) plus
/// p99.99 (the shared module's).
fn stats(name: &str, ns: &mut [u64]) -> Value {
    bench_stats::stats(Some(name), ns)
}

fn us(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN) / 1e3
}

/// Pins the process to `cpu` (default: the last CPU it may run on); returns (cpu, warning).
fn pin_cpu(cpu: Option<usize>) -> (Option<usize>, Option<String>) {
    // SAFETY: cpu_set_t is plain data; the CPU_* macros stay inside it (index checked below).
    unsafe {
        let mut cur: libc::cpu_set_t = std::mem::zeroed();
        let size = std::mem::size_of::<libc::cpu_set_t>();
        let max = 8 * size;
        let target = match cpu {
            Some(c) => c,
            None => {
                if libc::sched_getaffinity(0, size, &mut cur) != 0 {
                    return (
                        None,
                        Some(format!(
                            "sched_getaffinity failed ({}): not pinned",
                            std::io::Error::last_os_error()
                        )),
                    );
                }
                match (0..max).rev().find(|&c| libc::CPU_ISSET(c, &cur)) {
                    Some(c) => c,
                    None => return (None, Some("empty affinity mask: not pinned".into())),
                }
            }
        };
        if target >= max {
            return (None, Some(format!("cpu {target} out of range: not pinned")));
        }
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(target, &mut set);
        if libc::sched_setaffinity(0, size, &set) != 0 {
            return (
                None,
                Some(format!(
                    "sched_setaffinity(cpu {target}) not permitted ({}): not pinned",
                    std::io::Error::last_os_error()
                )),
            );
        }
        (Some(target), None)
    }
}

/// Cost of one `Instant::now()` (CLOCK_MONOTONIC): (median of back-to-back pairs, mean) in ns.
fn clock_overhead(n: usize) -> (f64, f64) {
    let mut d = Vec::with_capacity(n);
    let t_all = Instant::now();
    for _ in 0..n {
        let a = Instant::now();
        let b = Instant::now();
        d.push((b - a).as_nanos() as u64);
    }
    let mean = t_all.elapsed().as_nanos() as f64 / (2 * n) as f64;
    d.sort_unstable();
    (d[n / 2] as f64, mean)
}

/// HOAP-2's robot spec (`models/hoap2.toml`, embedded) for `model`.
fn hoap2_spec(model: &Model<NJ>) -> Result<dcmwalk::robot::RobotSpec<NJ>, String> {
    let robot = dcmwalk::robot::RobotDescription::hoap2().map_err(|e| e.to_string())?;
    dcmwalk::robot::RobotSpec::from_model(robot, model.clone()).map_err(|e| e.to_string())
}

/// The feet's frames (right, left) of HOAP-2's spec.
fn sole_frame_ids(model: &Model<NJ>) -> Result<[FrameId; 2], String> {
    Ok(hoap2_spec(model)?.feet().frames)
}

/// The estimator of HOAP-2's spec (its feet), default config.
fn estimator(model: &Model<NJ>) -> Result<EstimatorState<NJ>, String> {
    let spec = hoap2_spec(model)?;
    let [r, l] = &spec.feet().names;
    EstimatorState::new(model, [r, l], EstimatorConfig::default())
        .map_err(|e| format!("estimator setup: {e}"))
}

/// The initial crouch of a scenario: its posture of `models/hoap2.toml` (stand: `flat`).
fn initial_state(model: &Model<NJ>, scenario: Scenario) -> Result<RobotState<NJ>, String> {
    let name = match scenario {
        Scenario::Stairs => "stairs",
        _ => "flat",
    };
    let spec = hoap2_spec(model)?;
    let theta = spec.crouch(name).map_err(|e| e.to_string())?;
    Ok(spec.standing::<NV>(theta))
}

/// One recorded walk: the initial state and every `(t, state, support)` the controller saw.
struct Recording {
    name: &'static str,
    scenario: Scenario,
    state0: RobotState<NJ>,
    ticks: Vec<(f64, RobotState<NJ>, Support)>,
    /// Footsteps walked, plan finished, largest DCM tracking error (m) of the recording run.
    steps: usize,
    finished: bool,
    dcm_error_max_m: f64,
}

fn new_controller(
    model: &Model<NJ>,
    rec_scenario: Scenario,
    s0: &RobotState<NJ>,
) -> Result<Controller<NJ, NV>, String> {
    let cfg = ControllerConfig {
        scenario: rec_scenario,
        ..Default::default()
    };
    Controller::new(&hoap2_spec(model)?, cfg, s0).map_err(|e| format!("controller setup: {e}"))
}

/// Closed loop over the whole plan (+0.2 s standing) with the model plant, 1 ms.
fn record(model: &Model<NJ>, name: &'static str, scenario: Scenario) -> Result<Recording, String> {
    let s0 = initial_state(model, scenario)?;
    let mut c = new_controller(model, scenario, &s0)?;
    let duration = c.plan().map(|p| p.duration()).ok_or("no plan")? + 0.2;
    let [r_sole, l_sole] = sole_frame_ids(model)?;
    let mut plant = ModelPlant::<NJ, NV>::new(model);
    let dt = 1e-3;
    let n = (duration / dt) as usize;
    let mut s = s0;
    let mut ticks = Vec::with_capacity(n);
    let mut dcm_error_max_m = 0.0f64;
    for k in 0..n {
        let t = k as f64 * dt;
        c.tick(t, &s)
            .map_err(|e| format!("{name}: tick at t = {t}: {e}"))?;
        let r = c.report();
        dcm_error_max_m = dcm_error_max_m.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        ticks.push((t, s, r.support));
        let contacts: &[FrameId] = match r.support {
            Support::Both => &[r_sole, l_sole],
            Support::Right => &[r_sole],
            Support::Left => &[l_sole],
        };
        let qdd = plant
            .qdd(model, &s, &r.tau, contacts)
            .ok_or_else(|| format!("{name}: singular contact dynamics at t = {t}"))?;
        integrate(&mut s, &qdd, dt);
    }
    let r = c.report();
    Ok(Recording {
        name,
        scenario,
        state0: s0,
        ticks,
        steps: r.step,
        finished: r.finished,
        dcm_error_max_m,
    })
}

/// Monotonic clock of the per-stage breakdown: the time since the previous mark, per stage.
struct MonoClock {
    last: Instant,
    stage_ns: [u64; 6],
}

impl StageClock for MonoClock {
    #[inline(always)]
    fn mark(&mut self, stage: TickStage) {
        let now = Instant::now();
        if let Some(x) = self.stage_ns.get_mut(stage as usize) {
            *x = (now - self.last).as_nanos() as u64;
        }
        self.last = now;
    }
}

/// Per-tick samples of one replay variant, split by support and scenario.
#[derive(Default)]
struct Samples {
    total: Vec<u64>,
    support: Vec<Support>,
    scenario: Vec<usize>,
    stage: [Vec<u64>; 6],
}

impl Samples {
    /// Empty sample vectors with room for `n_ticks` (the stage vectors stay empty).
    fn with_capacity(n_ticks: usize) -> Self {
        Samples {
            total: Vec::with_capacity(n_ticks),
            support: Vec::with_capacity(n_ticks),
            scenario: Vec::with_capacity(n_ticks),
            ..Default::default()
        }
    }
}

fn replay(
    model: &Model<NJ>,
    recs: &[Recording],
    n_ticks: usize,
    staged: bool,
) -> Result<Samples, String> {
    let mut out = Samples::with_capacity(n_ticks);
    if staged {
        for v in out.stage.iter_mut() {
            v.reserve(n_ticks);
        }
    }
    let mut clock = MonoClock {
        last: Instant::now(),
        stage_ns: [0; 6],
    };
    'passes: loop {
        for (ri, rec) in recs.iter().enumerate() {
            let mut c = new_controller(model, rec.scenario, &rec.state0)?;
            for (t, s, sup) in &rec.ticks {
                if out.total.len() >= n_ticks {
                    break 'passes;
                }
                let t0 = Instant::now();
                let res = if staged {
                    clock.last = t0;
                    c.tick_timed(*t, black_box(s), &mut clock)
                } else {
                    c.tick(*t, black_box(s))
                };
                let dt = t0.elapsed().as_nanos() as u64;
                res.map_err(|e| format!("replay {}: tick at t = {t}: {e}", rec.name))?;
                black_box(&c.report().tau);
                out.total.push(dt);
                out.support.push(*sup);
                out.scenario.push(ri);
                if staged {
                    for (v, &x) in out.stage.iter_mut().zip(clock.stage_ns.iter()) {
                        v.push(x);
                    }
                }
            }
        }
    }
    Ok(out)
}

/// What the robot's sensors would read at each recorded tick (ideal values): the encoders, the
/// gyro `Rᵀ ω`, the accelerometer `Rᵀ (a − g)` (a by finite difference), the weight on the
/// plan's stance feet and the attitude quaternion.
fn measurements(model: &Model<NJ>, rec: &Recording) -> Vec<Measurements<NJ>> {
    let n = rec.ticks.len();
    (0..n)
        .map(|k| {
            let (t, s, sup) = &rec.ticks[k];
            let (t1, s1, _) = &rec.ticks[(k + 1).min(n - 1)];
            let a_w = if t1 > t {
                (s1.v_base_w - s.v_base_w) / (t1 - t)
            } else {
                DVec3::ZERO
            };
            let q_inv = s.quat_base_w.inverse();
            let (r, l) = match sup {
                Support::Both => (true, true),
                Support::Right => (true, false),
                Support::Left => (false, true),
            };
            let w = model.total_mass() * model.g() / (r as u8 + l as u8) as f64;
            let mut m = Measurements::<NJ> {
                t: *t,
                theta: s.theta,
                theta_dot: s.theta_dot,
                gyro_imu: q_inv * s.omega_base_w,
                acc_imu: q_inv * (a_w - model.gravity),
                quat_imu_w: Some(s.quat_base_w),
                plan_stance_r: r,
                plan_stance_l: l,
                ..Default::default()
            };
            m.wrench_r_w[2] = if r { w } else { 0.0 };
            m.wrench_l_w[2] = if l { w } else { 0.0 };
            m
        })
        .collect()
}

/// Like `replay` (plain ticks), each tick preceded by one estimator `update` (default config)
/// whose state the tick takes; both inside the timed interval.
fn replay_estimated(
    model: &Model<NJ>,
    recs: &[Recording],
    meas: &[Vec<Measurements<NJ>>],
    n_ticks: usize,
) -> Result<Samples, String> {
    let mut out = Samples::with_capacity(n_ticks);
    let mut est = estimator(model)?;
    'passes: loop {
        for (ri, rec) in recs.iter().enumerate() {
            let mut c = new_controller(model, rec.scenario, &rec.state0)?;
            est.reset(rec.state0.r_base_w, rec.state0.quat_base_w);
            for ((t, _, sup), m) in rec.ticks.iter().zip(&meas[ri]) {
                if out.total.len() >= n_ticks {
                    break 'passes;
                }
                let t0 = Instant::now();
                let res = match estimate_update(model, &mut est, black_box(m)) {
                    Ok(e) => c.tick(*t, &e.state).map_err(|e| e.to_string()),
                    Err(e) => Err(format!("estimator: {e}")),
                };
                let dt = t0.elapsed().as_nanos() as u64;
                res.map_err(|e| format!("replay {} (estimated): tick at t = {t}: {e}", rec.name))?;
                black_box(&c.report().tau);
                out.total.push(dt);
                out.support.push(*sup);
                out.scenario.push(ri);
            }
        }
    }
    Ok(out)
}

/// A replay position of one variant of an interleaved comparison: its own controller (and
/// estimator) walking through the recordings in order, cycling; the controller is rebuilt
/// (untimed) at the start of each recording.
struct Cursor<'a> {
    model: &'a Model<NJ>,
    recs: &'a [Recording],
    meas: &'a [Vec<Measurements<NJ>>],
    ri: usize,
    k: usize,
    ctrl: Controller<NJ, NV>,
    /// `Some`: each tick is preceded by an estimator update and ticks on its estimate.
    est: Option<EstimatorState<NJ>>,
}

impl<'a> Cursor<'a> {
    fn new(
        model: &'a Model<NJ>,
        recs: &'a [Recording],
        meas: &'a [Vec<Measurements<NJ>>],
        estimated: bool,
    ) -> Result<Self, String> {
        let est = if estimated {
            let mut e = estimator(model)?;
            e.reset(recs[0].state0.r_base_w, recs[0].state0.quat_base_w);
            Some(e)
        } else {
            None
        };
        Ok(Self {
            model,
            recs,
            meas,
            ri: 0,
            k: 0,
            ctrl: new_controller(model, recs[0].scenario, &recs[0].state0)?,
            est,
        })
    }

    /// Times the next tick (ns), both clock reads around the (update +) tick only.
    fn step(&mut self) -> Result<u64, String> {
        if self.k >= self.recs[self.ri].ticks.len() {
            self.ri = (self.ri + 1) % self.recs.len();
            self.k = 0;
            let r = &self.recs[self.ri];
            self.ctrl = new_controller(self.model, r.scenario, &r.state0)?;
            if let Some(e) = &mut self.est {
                e.reset(r.state0.r_base_w, r.state0.quat_base_w);
            }
        }
        let rec = &self.recs[self.ri];
        let (t, s, _) = &rec.ticks[self.k];
        let t0 = Instant::now();
        let res = match &mut self.est {
            None => self.ctrl.tick(*t, black_box(s)).map_err(|e| e.to_string()),
            Some(est) => {
                match estimate_update(self.model, est, black_box(&self.meas[self.ri][self.k])) {
                    Ok(e) => self.ctrl.tick(*t, &e.state).map_err(|e| e.to_string()),
                    Err(e) => Err(format!("estimator: {e}")),
                }
            }
        };
        let dt = t0.elapsed().as_nanos() as u64;
        res.map_err(|e| format!("replay {}: tick at t = {t}: {e}", rec.name))?;
        black_box(&self.ctrl.report().tau);
        self.k += 1;
        Ok(dt)
    }
}

/// The interleaved comparisons of the tick run (docs/bench.md "Paired comparisons").
fn run_pairs(
    model: &Model<NJ>,
    recs: &[Recording],
    meas: &[Vec<Measurements<NJ>>],
    quick: bool,
) -> Result<Vec<Value>, String> {
    let (blocks, len) = if quick { (80, 250) } else { (400, 500) };
    let mut out = Vec::new();
    let mut gt = Cursor::new(model, recs, meas, false)?;
    let mut est = Cursor::new(model, recs, meas, true)?;
    out.push(interleave(
        "estimator: tick (ground truth) → estimator update + tick",
        blocks,
        len,
        &mut || gt.step(),
        &mut || est.step(),
    )?);
    // A kernel before/after: the general RNEA against the tick's, which reuses the bias
    // wrenches of `centroidal`; each call on the next recorded state after an untimed
    // kinematics + centroidal.
    let states: Vec<&RobotState<NJ>> = recs
        .iter()
        .flat_map(|r| r.ticks.iter().map(|x| &x.1))
        .collect();
    let qdd = SVector::<f64, NV>::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
    let [r_sole, l_sole] = sole_frame_ids(model)?;
    let f_ext = [
        (r_sole, SVector::<f64, 6>::from_fn(|i, _| 5.0 + i as f64)),
        (l_sole, SVector::<f64, 6>::from_fn(|i, _| 7.0 - i as f64)),
    ];
    let mut kernel = |i: &mut usize, d: &mut Data<NJ, NV>, reuse: bool| -> Result<u64, String> {
        *i = (*i + 1) % states.len();
        rbd::kinematics(model, d, states[*i]);
        rbd::centroidal(model, d);
        let t0 = Instant::now();
        let tau = if reuse {
            rbd::rnea_after_centroidal(model, d, black_box(&qdd), &f_ext)
        } else {
            rbd::rnea(model, d, black_box(&qdd), &f_ext)
        };
        black_box(tau);
        Ok(t0.elapsed().as_nanos() as u64)
    };
    let (mut da, mut db) = (Data::<NJ, NV>::new(model), Data::<NJ, NV>::new(model));
    let (mut ia, mut ib) = (0, 0);
    let kernel = std::cell::RefCell::new(&mut kernel);
    out.push(interleave(
        "kernel: rnea → rnea_after_centroidal (the tick's torque pass)",
        blocks,
        len,
        &mut || (kernel.borrow_mut())(&mut ia, &mut da, false),
        &mut || (kernel.borrow_mut())(&mut ib, &mut db, true),
    )?);
    out.push(ik_pair(model, &states, blocks, len)?);
    Ok(out)
}

/// Kernel before/after: the single-support IK (tasks 1–3, right stance, left swing, the
/// tick's leg-chain extents) in the textbook order (`J̄_m` formed: `solve_explicit`) against
/// the tick's one stacked factorization (`solve`), on the recorded states' kinematics.
fn ik_pair(
    model: &Model<NJ>,
    states: &[&RobotState<NJ>],
    blocks: usize,
    len: usize,
) -> Result<Value, String> {
    use dcmwalk::control::ik::{IkSingleSupport, Task1, Task2};
    let [r, l] = sole_frame_ids(model)?;
    // The inputs of every recorded state, computed once (untimed).
    type Inputs = (
        SMatrix<f64, 6, NV>,
        nalgebra::Vector3<f64>,
        [SMatrix<f64, 6, NV>; 2],
        [SVector<f64, 6>; 2],
    );
    let mut d = Data::<NJ, NV>::new(model);
    let inputs: Vec<Inputs> = states
        .iter()
        .map(|s| {
            rbd::kinematics(model, &mut d, s);
            rbd::centroidal(model, &mut d);
            let mut j = [SMatrix::<f64, 6, NV>::zeros(); 2];
            let mut b = [SVector::<f64, 6>::zeros(); 2];
            for (k, f) in [r, l].into_iter().enumerate() {
                rbd::frame_jacobian_centroidal(model, &d, f, &mut j[k]);
                b[k] = rbd::frame_bias_centroidal(&d, &rbd::frame_bias_acceleration(model, &d, f));
            }
            (d.centroidal.a_m, d.centroidal.c_m, j, b)
        })
        .collect();
    let l_dot_ref = SVector::<f64, 6>::new(0.1, -0.2, 68.0, 0.01, 0.02, -0.01);
    let v_dot_ref = SVector::<f64, 6>::new(0.5, 0.1, -0.3, 0.2, -0.1, 0.05);
    let qdd_dh = SVector::<f64, NV>::from_fn(|i, _| if i >= 18 { 0.3 } else { 0.0 });
    let mut run =
        |ik: &mut IkSingleSupport<NV>, i: &mut usize, stacked: bool| -> Result<u64, String> {
            let ends = (12, 18);
            *i = (*i + 1) % inputs.len();
            let (a_m, c_m, j, b) = &inputs[*i];
            let t1 = Task1::<1, NV> {
                a_m,
                c_m,
                l_dot_ref: &l_dot_ref,
                j_contact_hat: [&j[0]],
                jdot_qd_contact_hat: core::array::from_ref(&b[0]),
                contact_angular_end: &[ends.0],
            };
            let t2 = Task2 {
                j_hat: &j[1],
                jdot_qd_hat: &b[1],
                v_dot_ref: &v_dot_ref,
                angular_end: ends.1,
            };
            let t0 = Instant::now();
            let q = if stacked {
                ik.solve(&t1, Some(&t2), black_box(&qdd_dh), 1e-8)
            } else {
                ik.solve_explicit(&t1, Some(&t2), black_box(&qdd_dh), 1e-8)
                    .map(|[a, b, c]| a + b + c)
            };
            let dt = t0.elapsed().as_nanos() as u64;
            black_box(q.map_err(|e| e.to_string())?);
            Ok(dt)
        };
    let (mut ia, mut ib) = (0, 0);
    let mut explicit = IkSingleSupport::<NV>::new();
    let mut stacked = IkSingleSupport::<NV>::new();
    explicit.set_damped_columns(18, NV);
    stacked.set_damped_columns(18, NV);
    let run = std::cell::RefCell::new(&mut run);
    interleave(
        "kernel: IK single support, J̄_m formed → one stacked factorization",
        blocks,
        len,
        &mut || (run.borrow_mut())(&mut explicit, &mut ia, false),
        &mut || (run.borrow_mut())(&mut stacked, &mut ib, true),
    )
}

fn select(v: &[u64], keep: impl Fn(usize) -> bool) -> Vec<u64> {
    v.iter()
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .map(|(_, &x)| x)
        .collect()
}

/// Stats of `v` for all ticks, double support, single support and per scenario.
fn split_stats(name: &str, v: &[u64], s: &Samples, recs: &[Recording]) -> Value {
    let mut o = serde_json::Map::new();
    o.insert("all".into(), stats(name, &mut v.to_vec()));
    o.insert(
        "double_support".into(),
        stats(name, &mut select(v, |i| s.support[i] == Support::Both)),
    );
    o.insert(
        "single_support".into(),
        stats(name, &mut select(v, |i| s.support[i] != Support::Both)),
    );
    for (ri, r) in recs.iter().enumerate() {
        o.insert(
            r.name.into(),
            stats(name, &mut select(v, |i| s.scenario[i] == ri)),
        );
    }
    Value::Object(o)
}

fn run_tick(
    cli: &Cli,
    ticks: Option<usize>,
    out: &Path,
    model: &Model<NJ>,
    pin: &Value,
) -> Result<(), String> {
    let n_ticks = ticks.unwrap_or(if cli.quick { 20_000 } else { 200_000 });
    let t_rec = Instant::now();
    let recs = vec![
        record(model, "flat", Scenario::Flat)?,
        record(model, "stairs", Scenario::Stairs)?,
    ];
    let recorded: Vec<Value> = recs
        .iter()
        .map(|r| {
            let ds = r.ticks.iter().filter(|x| x.2 == Support::Both).count();
            json!({"name": r.name, "ticks": r.ticks.len(), "double_support": ds, "single_support": r.ticks.len() - ds,
                "steps": r.steps, "plan_finished": r.finished, "dcm_error_max_m": r.dcm_error_max_m})
        })
        .collect();
    println!(
        "recorded {} in {:.1} s",
        recs.iter()
            .map(|r| format!("{} {} ticks", r.name, r.ticks.len()))
            .collect::<Vec<_>>()
            .join(", "),
        t_rec.elapsed().as_secs_f64()
    );
    let (clk_med, clk_mean) = clock_overhead(if cli.quick { 100_000 } else { 1_000_000 });
    // Warm-up: one short untimed pass.
    replay(model, &recs, 2000, false)?;
    let plain = replay(model, &recs, n_ticks, false)?;
    let staged = replay(model, &recs, n_ticks, true)?;
    let meas: Vec<_> = recs.iter().map(|r| measurements(model, r)).collect();
    let estimated = replay_estimated(model, &recs, &meas, n_ticks)?;
    let pairs = run_pairs(model, &recs, &meas, cli.quick)?;
    let tick = split_stats("tick", &plain.total, &plain, &recs);
    let tick_estimated = split_stats(
        "tick_estimated (estimator update + tick)",
        &estimated.total,
        &estimated,
        &recs,
    );
    let timed_total = split_stats(
        "tick_timed (with 7 clock reads)",
        &staged.total,
        &staged,
        &recs,
    );
    let mut stages = serde_json::Map::new();
    for (k, (_, name)) in STAGES.iter().enumerate() {
        stages.insert(
            (*name).into(),
            split_stats(name, &staged.stage[k], &staged, &recs),
        );
    }
    let doc = json!({
        "format": "dcmwalk-bench-tick/1",
        "pinning": pin,
        "clock": {"source": "std::time::Instant (CLOCK_MONOTONIC)", "read_overhead_median_ns": clk_med, "read_overhead_mean_ns": clk_mean},
        "recorded": recorded,
        "ticks": n_ticks,
        "tick": tick,
        "tick_timed_total": timed_total,
        "tick_estimated": tick_estimated,
        "stages": Value::Object(stages),
        "pairs": pairs,
    });
    write_json(out, &doc)?;
    println!("clock read (Instant::now): median {clk_med:.0} ns, mean {clk_mean:.1} ns");
    println!(
        "{:<34} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "tick (µs)", "n", "p50", "p99", "p99.9", "p99.99", "max"
    );
    let row = |label: &str, v: &Value| {
        println!(
            "{label:<34} {:>8} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
            v["samples"],
            us(v, "median_ns"),
            us(v, "p99_ns"),
            us(v, "p999_ns"),
            us(v, "p9999_ns"),
            us(v, "max_ns")
        )
    };
    for key in ["all", "double_support", "single_support", "flat", "stairs"] {
        row(&format!("tick {key}"), &doc["tick"][key]);
    }
    row("tick_timed all", &doc["tick_timed_total"]["all"]);
    row("tick_estimated all", &doc["tick_estimated"]["all"]);
    for (_, name) in STAGES {
        row(&format!("  stage {name}"), &doc["stages"][name]["all"]);
    }
    print_pairs(&doc["pairs"]);
    println!("wrote {}", out.display());
    Ok(())
}

/// The paired rows: B − A, its 95 % interval, the medians of the block medians.
fn print_pairs(pairs: &Value) {
    println!(
        "{:<58} {:>8} {:>17} {:>8} {:>8}",
        "paired, interleaved (µs)", "B − A", "95 % interval", "A", "B"
    );
    for p in pairs.as_array().into_iter().flatten() {
        let ci = &p["diff_ci95_ns"];
        let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN) / 1e3;
        println!(
            "{:<58} {:>+8.3} [{:>+7.3}, {:>+7.3}] {:>8.3} {:>8.3}",
            p["name"].as_str().unwrap_or("?"),
            f(&p["diff_median_ns"]),
            f(&ci[0]),
            f(&ci[1]),
            f(&p["a_median_ns"]),
            f(&p["b_median_ns"]),
        );
    }
}

/// Names of the groups of [`tick_outputs`] (number of values each), per tick.
const OUTPUT_GROUPS: [(&str, usize); 12] = [
    ("tau", NJ),
    ("base_residual", 6),
    ("f_right_w", 6),
    ("f_left_w", 6),
    ("r_com_w", 3),
    ("v_com_w", 3),
    ("p_dot_ref_w", 3),
    ("l_dot_ref_w", 3),
    ("r_sole_right_w", 3),
    ("r_sole_left_w", 3),
    ("swing_error_m", 1),
    ("estimate (r, q, v, ω)", 13),
];

/// One tick's outputs in [`OUTPUT_GROUPS`] order (`x` = the estimate, zeros on ground truth).
fn push_outputs(c: &Controller<NJ, NV>, x: Option<&RobotState<NJ>>, v: &mut Vec<f64>) {
    let r = c.report();
    v.extend(r.tau.iter());
    v.extend(r.base_residual.iter());
    v.extend(r.f_right_w.iter().chain(r.f_left_w.iter()));
    for w in [
        r.r_com_w,
        r.v_com_w,
        r.p_dot_ref_w,
        r.l_dot_ref_w,
        r.r_sole_right_w,
        r.r_sole_left_w,
    ] {
        v.extend(w.iter());
    }
    v.push(r.swing_error_m);
    match x {
        Some(x) => {
            let q = x.quat_base_w;
            v.extend(x.r_base_w.to_array());
            v.extend([q.x, q.y, q.z, q.w]);
            v.extend(
                x.v_base_w
                    .to_array()
                    .iter()
                    .chain(&x.omega_base_w.to_array()),
            );
        }
        None => v.extend([0.0; 13]),
    }
}

/// Every recorded tick once on ground truth, then once on the estimator: the outputs.
fn tick_outputs(
    model: &Model<NJ>,
    recs: &[Recording],
    meas: &[Vec<Measurements<NJ>>],
) -> Result<Vec<f64>, String> {
    let mut v = Vec::new();
    for rec in recs {
        let mut c = new_controller(model, rec.scenario, &rec.state0)?;
        for (t, s, _) in &rec.ticks {
            c.tick(*t, s)
                .map_err(|e| format!("{}: t = {t}: {e}", rec.name))?;
            push_outputs(&c, None, &mut v);
        }
    }
    let mut est = estimator(model)?;
    for (rec, ms) in recs.iter().zip(meas) {
        let mut c = new_controller(model, rec.scenario, &rec.state0)?;
        est.reset(rec.state0.r_base_w, rec.state0.quat_base_w);
        for ((t, _, _), m) in rec.ticks.iter().zip(ms) {
            let x = estimate_update(model, &mut est, m)
                .map_err(|e| format!("{} (estimated): t = {t}: {e}", rec.name))?
                .state;
            c.tick(*t, &x)
                .map_err(|e| format!("{} (estimated): t = {t}: {e}", rec.name))?;
            push_outputs(&c, Some(&x), &mut v);
        }
    }
    Ok(v)
}

fn state_values(s: &RobotState<NJ>, v: &mut Vec<f64>) {
    let q = s.quat_base_w;
    v.extend(s.r_base_w.to_array());
    v.extend([q.x, q.y, q.z, q.w]);
    v.extend(s.theta.iter());
    v.extend(
        s.v_base_w
            .to_array()
            .iter()
            .chain(&s.omega_base_w.to_array()),
    );
    v.extend(s.theta_dot.iter());
}

fn state_from(v: &[f64]) -> RobotState<NJ> {
    let d3 = |i: usize| DVec3::new(v[i], v[i + 1], v[i + 2]);
    RobotState {
        r_base_w: d3(0),
        quat_base_w: DQuat::from_xyzw(v[3], v[4], v[5], v[6]),
        theta: SVector::from_column_slice(&v[7..7 + NJ]),
        v_base_w: d3(7 + NJ),
        omega_base_w: d3(10 + NJ),
        theta_dot: SVector::from_column_slice(&v[13 + NJ..13 + 2 * NJ]),
    }
}

/// The flat and stairs recordings, read from `path` when it exists, else recorded (and written
/// there when a path is given). File: per recording its tick count, the initial state, then
/// per tick `t`, the state, the support (0 both, 1 right, 2 left), f64 little-endian.
fn recordings(model: &Model<NJ>, path: Option<&Path>) -> Result<Vec<Recording>, String> {
    const SV: usize = 13 + 2 * NJ;
    let mut recs = vec![
        record(model, "flat", Scenario::Flat)?,
        record(model, "stairs", Scenario::Stairs)?,
    ];
    let Some(path) = path else { return Ok(recs) };
    if let Ok(b) = std::fs::read(path) {
        let v: Vec<f64> = b
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect();
        let mut i = 0;
        for r in recs.iter_mut() {
            let n = *v.get(i).ok_or("recording file too short")? as usize;
            if v.len() < i + 1 + SV + n * (SV + 2) {
                return Err(format!("{}: too short", path.display()));
            }
            r.state0 = state_from(&v[i + 1..]);
            i += 1 + SV;
            r.ticks = (0..n)
                .map(|k| {
                    let x = &v[i + k * (SV + 2)..];
                    let sup = match x[1 + SV] as u8 {
                        1 => Support::Right,
                        2 => Support::Left,
                        _ => Support::Both,
                    };
                    (x[0], state_from(&x[1..]), sup)
                })
                .collect();
            i += n * (SV + 2);
        }
        println!("replaying the recording {}", path.display());
        return Ok(recs);
    }
    let mut v = Vec::new();
    for r in &recs {
        v.push(r.ticks.len() as f64);
        state_values(&r.state0, &mut v);
        for (t, s, sup) in &r.ticks {
            v.push(*t);
            state_values(s, &mut v);
            v.push(match sup {
                Support::Both => 0.0,
                Support::Right => 1.0,
                Support::Left => 2.0,
            });
        }
    }
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("wrote the recording {}", path.display());
    Ok(recs)
}

/// `dcmwalk-bench outputs`: writes the outputs; compares them with `compare` when given.
fn run_outputs(
    model: &Model<NJ>,
    out: &Path,
    compare: Option<&Path>,
    tol: f64,
    recording: Option<&Path>,
) -> Result<bool, String> {
    let recs = recordings(model, recording)?;
    let meas: Vec<_> = recs.iter().map(|r| measurements(model, r)).collect();
    let v = tick_outputs(model, &recs, &meas)?;
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(out, &bytes).map_err(|e| format!("{}: {e}", out.display()))?;
    let per_tick: usize = OUTPUT_GROUPS.iter().map(|g| g.1).sum();
    println!(
        "wrote {} ({} ticks × {per_tick} values)",
        out.display(),
        v.len() / per_tick
    );
    let Some(other) = compare else {
        return Ok(true);
    };
    let b = std::fs::read(other).map_err(|e| format!("{}: {e}", other.display()))?;
    let w: Vec<f64> = b
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    if w.len() != v.len() {
        return Err(format!(
            "{}: {} values, this run {}",
            other.display(),
            w.len(),
            v.len()
        ));
    }
    let mut worst = 0.0f64;
    let mut off = 0;
    for (name, n) in OUTPUT_GROUPS {
        let mut m = 0.0f64;
        for (tick_v, tick_w) in v.chunks_exact(per_tick).zip(w.chunks_exact(per_tick)) {
            for i in off..off + n {
                m = m.max((tick_v[i] - tick_w[i]).abs());
            }
        }
        println!("max |Δ| {name:<24} {m:.3e}");
        worst = worst.max(m);
        off += n;
    }
    println!("max |Δ| over every tick and output: {worst:.3e} (tolerance {tol:e})");
    Ok(worst <= tol)
}

fn write_json(path: &Path, doc: &Value) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let text = serde_json::to_string_pretty(doc).map_err(|e| e.to_string())?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// One state of the states file in the project's coordinates (docs/conventions.md).
struct BenchState {
    state: RobotState<NJ>,
    qdd: SVector<f64, NV>,
}

fn read_states(path: &Path, model: &Model<NJ>) -> Result<Vec<BenchState>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        format!(
            "{}: {e} (generate it: harness/bench_peers.py gen-states)",
            path.display()
        )
    })?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if doc["format"] != "dcmwalk-bench-states/1" {
        return Err(format!(
            "{}: format {} is not dcmwalk-bench-states/1",
            path.display(),
            doc["format"]
        ));
    }
    let names = doc["joint_names"]
        .as_array()
        .ok_or("states: no joint_names")?;
    if names.len() != NJ {
        return Err(format!(
            "states: {} joint names, the model has {NJ}",
            names.len()
        ));
    }
    for (k, n) in names.iter().enumerate() {
        let n = n.as_str().ok_or("states: joint name not a string")?;
        let j = model.joint_index(n).map_err(|e| format!("states: {e}"))?;
        if j != k {
            return Err(format!("states: joint {n} at {k}, model index {j}"));
        }
    }
    let vec = |s: &Value, key: &str, len: usize| -> Result<Vec<f64>, String> {
        let a = s[key]
            .as_array()
            .ok_or_else(|| format!("states: missing {key}"))?;
        if a.len() != len {
            return Err(format!(
                "states: {key} has {} values, expected {len}",
                a.len()
            ));
        }
        a.iter()
            .map(|x| {
                x.as_f64()
                    .ok_or_else(|| format!("states: {key} not numeric"))
            })
            .collect()
    };
    let v3 = |x: &[f64]| DVec3::new(x[0], x[1], x[2]);
    let states = doc["states"].as_array().ok_or("states: no states array")?;
    let mut out = Vec::with_capacity(states.len());
    for s in states {
        let q = vec(s, "quat_base_w", 4)?;
        let state = RobotState::<NJ> {
            r_base_w: v3(&vec(s, "r_base_w", 3)?),
            quat_base_w: DQuat::from_xyzw(q[0], q[1], q[2], q[3]),
            theta: SVector::from_column_slice(&vec(s, "theta", NJ)?),
            v_base_w: v3(&vec(s, "v_base_w", 3)?),
            omega_base_w: v3(&vec(s, "omega_base_w", 3)?),
            theta_dot: SVector::from_column_slice(&vec(s, "theta_dot", NJ)?),
        };
        let mut qdd = SVector::<f64, NV>::zeros();
        for (k, x) in vec(s, "a_base_w", 3)?
            .into_iter()
            .chain(vec(s, "alpha_base_w", 3)?)
            .chain(vec(s, "theta_ddot", NJ)?)
            .enumerate()
        {
            qdd[k] = x;
        }
        out.push(BenchState { state, qdd });
    }
    if out.is_empty() {
        return Err("states: empty".into());
    }
    Ok(out)
}

/// Times `reps` calls of `f(i)` (i cycling over `n` states) after `warmup` untimed calls, each
/// call between two clock reads (as benches/peers/common.hpp `time_calls`).
fn time_calls(name: &str, n: usize, reps: usize, warmup: usize, mut f: impl FnMut(usize)) -> Value {
    for k in 0..warmup {
        f(k % n);
    }
    let mut ns = Vec::with_capacity(reps);
    for k in 0..reps {
        let t0 = Instant::now();
        f(k % n);
        ns.push(t0.elapsed().as_nanos() as u64);
    }
    stats(name, &mut ns)
}

/// What every kernel row times: the states, the model, the sample counts.
struct KernelRun<'a> {
    model: &'a Model<NJ>,
    st: &'a [BenchState],
    reps: usize,
    warmup: usize,
}

impl KernelRun<'_> {
    /// One row: `f(i, d)` *alone* (after an untimed `kinematics` of state `i`) and *from (q, v)*
    /// (`kinematics` + `f`, both timed).
    fn row(
        &self,
        d: &mut Data<NJ, NV>,
        (name, peer, note): (&str, &str, &str),
        mut f: impl FnMut(usize, &mut Data<NJ, NV>),
    ) -> Value {
        let (model, st, n) = (self.model, self.st, self.st.len());
        let mut ns = Vec::with_capacity(self.reps);
        for k in 0..(self.warmup + self.reps) {
            let i = k % n;
            rbd::kinematics(model, d, &st[i].state);
            let t0 = Instant::now();
            f(i, d);
            let dt = t0.elapsed().as_nanos() as u64;
            if k >= self.warmup {
                ns.push(dt);
            }
        }
        let alone = stats(&format!("{name} (after kinematics)"), &mut ns);
        let full = time_calls(
            &format!("kinematics + {name}"),
            n,
            self.reps,
            self.warmup,
            |i| {
                rbd::kinematics(model, d, black_box(&st[i].state));
                f(i, d);
            },
        );
        json!({"name": name, "peer": peer, "note": note, "alone": alone, "from_state": full})
    }

    /// A row timed from the state only (no *alone* figure).
    fn row_from_state(
        &self,
        (name, peer, note): (&str, &str, &str),
        f: impl FnMut(usize),
    ) -> Value {
        let t = time_calls(name, self.st.len(), self.reps, self.warmup, f);
        json!({"name": name, "peer": peer, "note": note, "alone": Value::Null, "from_state": t})
    }
}

/// The per-kernel rows with an *alone* figure (after kinematics) and their from-(q, v) figure.
fn kernel_rows(k: &KernelRun<'_>, fid: &[FrameId], d: &mut Data<NJ, NV>) -> Vec<Value> {
    let model = k.model;
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    let mut bias = [SVector::<f64, 6>::zeros(); 4];
    let none: [(FrameId, SVector<f64, 6>); 0] = [];
    let mut rows = vec![k.row(d, ("frame_jacobian x4", "frame_jacobians_4",
        "Pinocchio: computeJointJacobians(q) (a placement pass) + 4 getFrameJacobian; ours reads the poses of kinematics, which also does velocities and biases"),
        |_, dd| {
            for (f, j) in fid.iter().zip(js.iter_mut()) {
                rbd::frame_jacobian(model, dd, *f, j);
            }
            black_box(&js);
        })];
    rows.push(k.row(
        d,
        (
            "frame_bias_acceleration x4",
            "fk_qva_classical_acc_4",
            "same work: FK with velocities at a = 0 + 4 classical frame accelerations",
        ),
        |_, dd| {
            for (f, b) in fid.iter().zip(bias.iter_mut()) {
                *b = rbd::frame_bias_acceleration(model, dd, *f);
            }
            black_box(&bias);
        },
    ));
    rows.push(k.row(d, ("crba", "crba",
        "Pinocchio crba(q) does its own placement pass (no velocities) and fills the upper triangle; ours the full symmetric M after kinematics"),
        |_, dd| {
            rbd::crba(model, dd);
            black_box(&dd.mass_matrix);
        }));
    rows.push(k.row(
        d,
        (
            "rnea",
            "rnea",
            "same work: τ(q, v, a); ours in usual (world) coordinates, no external wrench",
        ),
        |i, dd| {
            black_box(*rbd::rnea(model, dd, &k.st[i].qdd, &none));
        },
    ));
    rows.push(k.row(
        d,
        (
            "nonlinear_effects",
            "nle",
            "same work: c + g (ours = RNEA at qdd = 0)",
        ),
        |_, dd| {
            black_box(*rbd::nonlinear_effects(model, dd));
        },
    ));
    rows.push(k.row(d, ("centroidal", "dccrba",
        "different quantities: ours A_M (quasi-velocities, method.md (8)), c_m, İ_C, J_Cθ and the CoM; Pinocchio dccrba A_G and Ȧ_G (usual coordinates)"),
        |_, dd| {
            rbd::centroidal(model, dd);
            black_box(&dd.centroidal);
        }));
    rows.push(k.row(
        d,
        (
            "com",
            "com_qv",
            "ours also gives the CoM bias acceleration and the subtree sums of the CoM Jacobian",
        ),
        |_, dd| {
            rbd::com(model, dd);
            black_box(dd.r_com_w);
        },
    ));
    rows
}

/// Like for like with Pinocchio's position-only calls: our placement pass (`placements`,
/// kinematics at zero velocity) + the kernel, from q.
fn from_q_rows(k: &KernelRun<'_>, fid: &[FrameId], d: &mut Data<NJ, NV>) -> Vec<Value> {
    let (model, st) = (k.model, k.st);
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    let placements = k.row_from_state(("placements", "fk_q",
        "from q: poses, axes, CoM positions and world inertias (velocities zero); Pinocchio forwardKinematics(q): joint placements"),
        |i| rbd::placements(model, d, black_box(&st[i].state)));
    let fj4 = k.row_from_state(
        (
            "frame_jacobian x4 from q",
            "frame_jacobians_4",
            "from q, the same inputs and work as Pinocchio's: placements + 4 frame Jacobians",
        ),
        |i| {
            rbd::placements(model, d, black_box(&st[i].state));
            for (f, j) in fid.iter().zip(js.iter_mut()) {
                rbd::frame_jacobian(model, d, *f, j);
            }
            black_box(&js);
        },
    );
    let crba_q = k.row_from_state(("crba from q", "crba",
        "from q, the same inputs as Pinocchio's crba(q): placements + crba (ours fills the full symmetric M)"), |i| {
        rbd::placements(model, d, black_box(&st[i].state));
        rbd::crba(model, d);
        black_box(&d.mass_matrix);
    });
    vec![placements, fj4, crba_q]
}

/// The full per-tick sequence (kinematics, 4 × (Jacobian + bias), CRBA, NLE, centroidal), as
/// the rows of both Pinocchio sequences.
fn tick_sequence_rows(k: &KernelRun<'_>, fid: &[FrameId], d: &mut Data<NJ, NV>) -> Vec<Value> {
    let (model, st) = (k.model, k.st);
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    let mut bias = [SVector::<f64, 6>::zeros(); 4];
    let seq = time_calls("per-tick sequence", st.len(), k.reps, k.warmup, |i| {
        rbd::kinematics(model, d, black_box(&st[i].state));
        for ((f, j), b) in fid.iter().zip(js.iter_mut()).zip(bias.iter_mut()) {
            rbd::frame_jacobian(model, d, *f, j);
            *b = rbd::frame_bias_acceleration(model, d, *f);
        }
        rbd::crba(model, d);
        black_box(*rbd::nonlinear_effects(model, d));
        rbd::centroidal(model, d); // includes com
        black_box((&js, &bias, &d.mass_matrix, &d.centroidal));
    });
    vec![
        json!({"name": "per-tick sequence", "peer": "tick",
            "note": "kinematics, 4 × (Jacobian + bias), CRBA, NLE, centroidal (reuses CRBA's subtree inertias, includes the CoM); Pinocchio: each call as a user writes it",
            "alone": Value::Null, "from_state": seq.clone()}),
        json!({"name": "per-tick sequence", "peer": "tick_reuse",
            "note": "the same against Pinocchio without redundant work (one dccrba for A_G, Ȧ_G and the CoM)",
            "alone": Value::Null, "from_state": seq}),
    ]
}

fn print_kernels(doc: &Value) {
    println!(
        "{:<32} {:>12} {:>12} {:>12} {:>12}",
        "kernel (µs)", "alone p50", "from q,v p50", "p99", "Pinocchio row"
    );
    for r in doc["kernels"].as_array().into_iter().flatten() {
        println!(
            "{:<32} {:>12.3} {:>12.3} {:>12.3} {:>12}",
            r["name"].as_str().unwrap_or("?"),
            us(&r["alone"], "median_ns"),
            us(&r["from_state"], "median_ns"),
            us(&r["from_state"], "p99_ns"),
            r["peer"].as_str().unwrap_or("?")
        );
    }
    println!(
        "timer overhead: median {:.0} ns (included in every figure)",
        doc["timer_overhead"]["median_ns"]
            .as_f64()
            .unwrap_or(f64::NAN)
    );
}

fn run_kernels(
    cli: &Cli,
    states: &Path,
    reps: Option<usize>,
    warmup: usize,
    out: &Path,
    model: &Model<NJ>,
    pin: &Value,
) -> Result<(), String> {
    let reps = reps.unwrap_or(if cli.quick { 5_000 } else { 50_000 });
    let st = read_states(states, model)?;
    // The peers' four frames: the soles and HOAP-2's hand frames (benches/peers).
    let spec = hoap2_spec(model)?;
    let [r_sole, l_sole] = &spec.feet().names;
    let fid = [r_sole.as_str(), l_sole.as_str(), "r_hand_ee", "l_hand_ee"]
        .iter()
        .map(|f| model.frame_id(f))
        .collect::<Result<Vec<FrameId>, _>>()
        .map_err(|e| e.to_string())?;
    let mut d = Data::<NJ, NV>::new(model);
    let k = KernelRun {
        model,
        st: &st,
        reps,
        warmup,
    };
    let timer = time_calls("timer_overhead", st.len(), reps, warmup, |_| {});
    // Row order of the report: kinematics, the per-kernel rows, from q, the tick sequence.
    let mut rows = vec![k.row_from_state(("kinematics", "fk_qva",
        "ours also gives every body's classical acceleration at qdd = 0 (bias), world inertias and CoM positions; Pinocchio's forwardKinematics(q, v, a) propagates the given a"),
        |i| rbd::kinematics(model, &mut d, black_box(&st[i].state)))];
    let per_kernel = kernel_rows(&k, &fid, &mut d);
    let (crba_at, rest) = per_kernel.split_at(3);
    rows.extend_from_slice(crba_at);
    rows.extend(from_q_rows(&k, &fid, &mut d));
    rows.extend_from_slice(rest);
    rows.extend(tick_sequence_rows(&k, &fid, &mut d));
    let doc = json!({
        "format": "dcmwalk-bench-kernels/1",
        "pinning": pin,
        "states": st.len(),
        "states_file": states.display().to_string(),
        "reps": reps,
        "warmup": warmup,
        "timer_overhead": timer,
        "kernels": rows,
    });
    write_json(out, &doc)?;
    print_kernels(&doc);
    println!("wrote {}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let model = match Model::<NJ>::from_urdf_file(&cli.model) {
        Ok(m) => m,
        Err(e) => {
            eprintln!(
                "dcmwalk-bench: cannot measure: model {}: {e}",
                cli.model.display()
            );
            return ExitCode::from(2);
        }
    };
    let (cpu, warning) = pin_cpu(cli.cpu);
    if let Some(w) = &warning {
        eprintln!("dcmwalk-bench: warning: {w}");
    }
    let pin = json!({"cpu": cpu, "warning": warning});
    let res = match &cli.cmd {
        Cmd::Tick { ticks, out } => run_tick(&cli, *ticks, out, &model, &pin),
        Cmd::Kernels {
            states,
            reps,
            warmup,
            out,
        } => run_kernels(&cli, states, *reps, *warmup, out, &model, &pin),
        Cmd::Outputs {
            out,
            compare,
            tol,
            recording,
        } => match run_outputs(&model, out, compare.as_deref(), *tol, recording.as_deref()) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            Err(e) => Err(e),
        },
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dcmwalk-bench: cannot measure: {e}");
            ExitCode::from(2)
        }
    }
}
