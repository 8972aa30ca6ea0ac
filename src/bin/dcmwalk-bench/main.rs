//! Benchmark binary of `harness/bench` (docs/bench.md): tick latency over recorded walks, the
//! steer ticks through the library runtime, and the rigid-body kernels on the peers' random
//! states. Prints what it measured, writes JSON; fails (exit 2, a typed [`BenchError`]) only
//! when it could not measure; `outputs --compare` above its tolerance exits 1.
//!
//! - `tick` (`tick.rs`): records the flat and stairs walks in closed loop with the model plant
//!   (`recording.rs`), then replays each recorded `(t, state)` through a fresh controller's
//!   `tick` until `--ticks` ticks are timed (one monotonic clock read before and after each
//!   tick), and as many again through `tick_timed` with a monotonic `StageClock` (per-stage
//!   breakdown), and as many again with the kinematic-inertial estimator's `update` before each
//!   tick (`tick_estimated`: the daemon's default state source, on the recording's ideal sensor
//!   values); the paired comparisons (`pairs.rs`); the steer ticks (`steer.rs`: the library
//!   runtime's `step` in closed loop with step commands). Pinned to one CPU when permitted.
//! - `kernels` (`kernels.rs`): our rigid-body kernels on `out/bench/states.json`.
//! - `outputs` (`outputs.rs`): every replay tick's outputs, compared with an earlier file.
mod error;
mod kernels;
mod outputs;
mod pairs;
mod recording;
mod steer;
mod tick;

use clap::{Parser, Subcommand};
use dcmwalk::bin_support::bench_stats;
use dcmwalk::controller::TickStage;
use dcmwalk::model::{Model, HOAP2_NJ, HOAP2_NV};
use error::BenchError;
use serde_json::{json, Value};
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

/// Nanosecond samples → the statistics of the peers (`ceil(p n) − 1` order statistics) plus
/// p99.99 (the shared module's).
fn stats(name: &str, ns: &mut [u64]) -> Value {
    bench_stats::stats(Some(name), ns)
}

fn us(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN) / 1e3
}

/// One row of the printed table: n, p50, p99, p99.9, p99.99, max (µs).
pub fn print_row(label: &str, v: &Value) {
    println!(
        "{label:<34} {:>8} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
        v["samples"],
        us(v, "median_ns"),
        us(v, "p99_ns"),
        us(v, "p999_ns"),
        us(v, "p9999_ns"),
        us(v, "max_ns")
    )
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
/// Writes `doc` to `path` (its directory created).
fn write_json(path: &Path, doc: &Value) -> Result<(), BenchError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(BenchError::io(dir))?;
    }
    let text = serde_json::to_string_pretty(doc).map_err(|source| BenchError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, text).map_err(BenchError::io(path))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match measure(&cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("dcmwalk-bench: cannot measure: {e}");
            ExitCode::from(2)
        }
    }
}

/// The subcommand; false: `outputs --compare` found a difference above its tolerance.
fn measure(cli: &Cli) -> Result<bool, BenchError> {
    let model = Model::<NJ>::from_urdf_file(&cli.model).map_err(|source| BenchError::Model {
        path: cli.model.clone(),
        source,
    })?;
    let (cpu, warning) = pin_cpu(cli.cpu);
    if let Some(w) = &warning {
        eprintln!("dcmwalk-bench: warning: {w}");
    }
    let pin = json!({"cpu": cpu, "warning": warning});
    match &cli.cmd {
        Cmd::Tick { ticks, out } => tick::run_tick(cli, *ticks, out, &model, &pin).map(|()| true),
        Cmd::Kernels {
            states,
            reps,
            warmup,
            out,
        } => kernels::run_kernels(cli, states, *reps, *warmup, out, &model, &pin).map(|()| true),
        Cmd::Outputs {
            out,
            compare,
            tol,
            recording,
        } => outputs::run_outputs(&model, out, compare.as_deref(), *tol, recording.as_deref()),
    }
}
