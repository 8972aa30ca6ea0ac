//! `dcmwalkd`: the whole-body walking controller as a daemon beside a plant.
//!
//! Setup (may allocate, fail and log; `setup.rs`): config, the robot (a description or a URDF:
//! its joint count picks the compiled `run::<NJ, NV>` once, `dispatch_joint_count!`), its spec,
//! walk check, iceoryx2 ports, handshake with the plant (its hello sample carries the hand-over
//! state, from which the walk is planned), the library runtime, telemetry threads, real-time
//! set-up. Then the one loop of `run_loop.rs` over a pacer, lockstep (answer every sensor
//! sample) or free-running (fixed period, absolute-time sleeps, newest sample): an adapter
//! around the library runtime (`dcmwalk::runtime`: supervisor → state source → controller →
//! command: torques, or the safe command, damping then zero), its blocks converted in
//! `dcmwalk::bin_support::wire`, its records written by the telemetry threads (`sinks.rs`).
//! The loop ends with a typed exit reason; a setup failure is a typed [`error::DaemonError`],
//! each with its exit code: 0 the plant stopped, `--max-ticks`, or SIGINT/SIGTERM (after a
//! final safe command and the telemetry flush), 2 bad config or CLI, 3 plant missing (no sample
//! within `loop.sample_timeout_ms`) or link failure, 4 no plant at start, 5 setup failed. A
//! stall of either side (SIGSTOP/SIGCONT) shorter than the timeouts is retried, counted and
//! reported. SIGUSR1 prints a `SNAPSHOT {json}` of the live figures from a non-RT thread. See
//! `docs/daemon.md`.
mod config;
mod csv;
mod error;
mod histogram;
mod mcap_log;
mod record;
mod rtalloc;
mod run_loop;
mod setup;
mod sinks;
mod stats;
mod summary;

use clap::Parser;
use config::{Config, LoopConfig, LoopMode, Wake};
use dcmwalk::bin_support::rt;
use dcmwalk::controller::Scenario;
use dcmwalk::dispatch_joint_count;
use dcmwalk::plan::WalkConfig;
use dcmwalk::runtime::EstimatorKind;
use error::DaemonError;
use run_loop::{Daemon, Pacer};
use setup::Robot;
use stats::Live;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;
use summary::PlanFacts;

#[global_allocator]
static GLOBAL: rtalloc::RtAlloc = rtalloc::RtAlloc;

/// Command line; flags override the config file.
#[derive(Parser, Debug)]
#[command(
    name = "dcmwalkd",
    about = "Whole-body DCM/VRP walking controller daemon (HOAP-2 by default; a robot description of 20, 25, 29 or 32 joints)"
)]
struct Cli {
    /// TOML config file (defaults: the robot's: the robust preset, models/hoap2.urdf, flat walk;
    /// a description's [safety] and [gains] under the file's keys).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the effective config (defaults, robot description, file, flags) as TOML and exit.
    #[arg(long)]
    print_config: bool,
    /// Scenario (overrides `scenario` and `[walk]`).
    #[arg(long, value_enum, conflicts_with = "walk")]
    scenario: Option<ScenarioArg>,
    /// A file with a `[walk]` table (overrides `scenario` and `[walk]`; docs/walking.md).
    #[arg(long)]
    walk: Option<PathBuf>,
    /// Loop mode (overrides `loop.mode`).
    #[arg(long, value_enum)]
    mode: Option<LoopMode>,
    /// Service instance (overrides `ipc.instance`).
    #[arg(long)]
    instance: Option<String>,
    /// listener | spin | hybrid (overrides `ipc.wait`; use the plant's choice).
    #[arg(long)]
    wait: Option<String>,
    /// Telemetry file (overrides `telemetry.file`).
    #[arg(long)]
    telemetry: Option<PathBuf>,
    /// csv | mcap (overrides `telemetry.format`).
    #[arg(long, value_enum)]
    telemetry_format: Option<config::TelemetryFormat>,
    /// URDF (overrides `model.urdf`).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Robot description, e.g. models/g1.toml (overrides `model.robot`; docs/robots.md).
    #[arg(long)]
    robot: Option<PathBuf>,
    /// A directory holding packages for a `package://` URDF (repeatable; searched before
    /// `model.package_path`, then `$DCMWALK_PACKAGE_PATH`, `:`-separated).
    #[arg(long)]
    package_path: Vec<PathBuf>,
    /// DCM feedback gain K_X [1/s] (overrides `control.gains.k_x`).
    #[arg(long)]
    k_x: Option<f64>,
    /// Stop after this many ticks (overrides `loop.max_ticks`; 0 = no limit).
    #[arg(long)]
    max_ticks: Option<u64>,
    /// Wait this long for the plant at start [ms] (overrides `loop.connect_timeout_ms`).
    #[arg(long)]
    connect_timeout_ms: Option<u64>,
    /// No sample within this time = plant dead [ms] (overrides `loop.sample_timeout_ms`).
    #[arg(long)]
    sample_timeout_ms: Option<u64>,
    /// Base-state source (overrides `estimator`).
    #[arg(long, value_enum)]
    estimator: Option<EstimatorArg>,
    /// Skip the real-time set-up (mlockall, SCHED_FIFO) — e.g. in tests beside a busy plant.
    #[arg(long)]
    no_rt: bool,
}

/// `--estimator`: the library's [`EstimatorKind`] spelled as in the config.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum EstimatorArg {
    #[value(name = "ground_truth")]
    GroundTruth,
    #[value(name = "kinematic_inertial")]
    KinematicInertial,
}

impl From<EstimatorArg> for EstimatorKind {
    fn from(a: EstimatorArg) -> Self {
        match a {
            EstimatorArg::GroundTruth => EstimatorKind::GroundTruth,
            EstimatorArg::KinematicInertial => EstimatorKind::KinematicInertial,
        }
    }
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum ScenarioArg {
    Flat,
    Stairs,
    Stand,
}

fn effective_config(cli: &Cli) -> Result<Config, DaemonError> {
    // The robot (`--robot` over `model.robot`) first: its description's defaults lie under the
    // file's keys; the other flags override both.
    let mut cfg = Config::load(cli.config.as_deref(), cli.robot.as_deref())?;
    if let Some(s) = cli.scenario {
        cfg.scenario = Some(match s {
            ScenarioArg::Flat => Scenario::Flat,
            ScenarioArg::Stairs => Scenario::Stairs,
            ScenarioArg::Stand => Scenario::Stand,
        });
        cfg.walk = WalkConfig::default();
    }
    if let Some(w) = &cli.walk {
        cfg.walk = Config::walk_from_file(w)?;
        cfg.scenario = None;
    }
    if let Some(m) = cli.mode {
        cfg.loop_.mode = m;
    }
    if let Some(i) = &cli.instance {
        cfg.ipc.instance = i.clone();
    }
    if let Some(w) = &cli.wait {
        cfg.ipc.wait = w.clone();
    }
    if let Some(t) = &cli.telemetry {
        cfg.telemetry.file = Some(t.clone());
    }
    if let Some(f) = cli.telemetry_format {
        cfg.telemetry.format = f;
    }
    if let Some(u) = &cli.urdf {
        cfg.model.urdf = u.clone();
    }
    if let Some(k) = cli.k_x {
        cfg.control.gains.k_x = k;
    }
    if let Some(e) = cli.estimator {
        cfg.estimator = e.into();
    }
    if let Some(n) = cli.max_ticks {
        cfg.loop_.max_ticks = n;
    }
    if let Some(t) = cli.connect_timeout_ms {
        cfg.loop_.connect_timeout_ms = t;
    }
    if let Some(t) = cli.sample_timeout_ms {
        cfg.loop_.sample_timeout_ms = t;
    }
    cfg.validate().map_err(DaemonError::Overrides)?;
    Ok(cfg)
}

fn main() -> ExitCode {
    // First, before any thread exists: SIGUSR1 is taken by the reporter thread only.
    stats::block_sigusr1();
    let cli = Cli::parse();
    match start(&cli) {
        Ok(code) => code,
        Err(e) => {
            e.print();
            ExitCode::from(e.code())
        }
    }
}

/// The config, the robot, then the run of its joint count.
fn start(cli: &Cli) -> Result<ExitCode, DaemonError> {
    let cfg = effective_config(cli)?;
    if cli.print_config {
        print!("{}", cfg.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    let robot = Robot::from_config(&cfg, &cli.package_path)?;
    // The joint count picks the compiled instantiation; the controller compiles for NV >= 18
    // (not Bolt's 6 joints).
    dispatch_joint_count!(
        in [20 26] [25 31] [29 35] [32 38];
        robot.joint_count,
        run(cli, cfg, &robot)
    )
    .map_err(|source| DaemonError::Model {
        path: robot.source.clone(),
        source,
    })?
}

/// Setup and the loop for an `NJ`-joint robot (`NV = NJ + 6`), chosen once at start.
fn run<const NJ: usize, const NV: usize>(
    cli: &Cli,
    cfg: Config,
    robot: &Robot,
) -> Result<ExitCode, DaemonError> {
    let spec = robot.spec::<NJ>()?;
    // The walk checked at load, for the nominal stance in a crouch posture of the description,
    // with its timing fitted to the joint speeds when `fit_timing` is on (the controller
    // re-resolves and re-fits it against the measured stance at the hand-over).
    let (mut walk, _) = dcmwalk::plan::walk_config::resolve_nominal::<NJ, NV>(&spec, &cfg.walk())?;
    let g = &cfg.control.gains;
    let mut fitted_timing = None;
    if g.fit_timing {
        let fit =
            dcmwalk::plan::fit::fit_nominal::<NJ, NV>(&spec, &mut walk, g.fit_refuse, g.fit_vrp)?;
        if let Some(e) = fit.as_ref().and_then(|f| f.beyond.as_ref()) {
            eprintln!("dcmwalkd: warning: the fitted plan is beyond a joint limit: {e}");
        }
        fitted_timing = fit.map(|_| walk.timing.clone());
    }
    let services = setup::open_services(&cfg)?;
    eprintln!(
        "dcmwalkd: waiting for the plant on instance {:?} ({:?} mode{}, {} wait)",
        cfg.ipc.instance,
        cfg.loop_.mode,
        cfg.loop_.wake_text(),
        cfg.ipc.wait
    );
    let port = services.port;
    let hello = setup::handshake(&port, Duration::from_millis(cfg.loop_.connect_timeout_ms))?;
    let shut_down = |e: DaemonError| {
        let _ = port.send_shutdown(0);
        e
    };
    let (runtime, sinks) = setup::after_hello::<NJ, NV>(&cfg, robot, &spec, &hello, fitted_timing)
        .map_err(shut_down)?;
    let live = Arc::new(Live::default());
    let stop_reporter = Arc::new(AtomicBool::new(false));
    let reporter = stats::spawn_reporter(live.clone(), stop_reporter.clone())
        .map_err(|e| shut_down(DaemonError::Reporter(e)))?;
    let facts = PlanFacts::of(runtime.controller());
    eprintln!(
        "dcmwalkd: plant connected; walk {:?}, z_bar {:.4} m, omega_x {:.3} 1/s, {} steps over {:.2} s",
        cfg.walk().preset.map_or("gait/footsteps", |_| "preset"),
        facts.z_bar,
        facts.omega_x,
        facts.steps,
        facts.duration_s
    );
    if !cli.no_rt {
        for w in rt::setup(&cfg.rt) {
            eprintln!("dcmwalkd: warning: {w}");
        }
    }
    if port.answer_hello().is_err() {
        return Err(DaemonError::AnswerHello);
    }
    let mode = cfg.loop_.mode;
    let mut pacer = pacer(&cfg.loop_);
    let mut d = Daemon::<NJ, NV>::new(
        runtime,
        port,
        services.telemetry,
        sinks,
        live,
        cfg.loop_.clone(),
    );
    d.steps = Some(services.steps);
    let exit = d.run(&mut pacer);
    d.stop(exit);
    stop_reporter.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = reporter.join();
    let (timeout_ms, period_us) = (cfg.loop_.sample_timeout_ms, cfg.loop_.period_us);
    Ok(summary::finish(
        d, exit, mode, timeout_ms, period_us, &facts,
    ))
}

/// The loop's pacing from `[loop]`.
fn pacer(l: &LoopConfig) -> Pacer {
    let timeout = Duration::from_millis(l.sample_timeout_ms);
    match (l.mode, l.wake) {
        (LoopMode::Lockstep, _) => Pacer::lockstep(timeout),
        (LoopMode::FreeRunning, Wake::Sample) => Pacer::on_sample(timeout),
        (LoopMode::FreeRunning, Wake::Period) => Pacer::free(l.period_us, timeout),
    }
}
