//! `dcmwalkd`: the whole-body walking controller as a daemon beside a plant.
//!
//! Setup (may allocate, fail and log): config, the robot (a description or a URDF: its joint
//! count picks the compiled `run::<NJ, NV>` once, `dispatch_joint_count!`), model, walk check,
//! iceoryx2 ports, handshake with the plant
//! (its hello sample carries the hand-over state, from which the walk is planned), telemetry
//! threads, real-time set-up. Then the one loop of `runtime.rs` over a pacer, lockstep (answer
//! every sensor sample) or free-running (fixed period, absolute-time sleeps, newest sample):
//! supervisor check → `SensorBlock → RobotState` → `Controller::tick` → command (torques, or
//! the safe command: damping, then zero) → telemetry. It ends with a typed exit reason; exit
//! codes: 0 the plant stopped, `--max-ticks`, or SIGINT/SIGTERM (after a final safe command and
//! the telemetry flush), 2 bad config or CLI, 3 plant missing (no sample within
//! `loop.sample_timeout_ms`) or link failure, 4 no plant at start, 5 setup failed. A stall of
//! either side (SIGSTOP/SIGCONT) shorter than the timeouts is retried, counted and reported.
//! SIGUSR1 prints a `SNAPSHOT {json}` of the live figures from a non-RT thread. See
//! `docs/daemon.md`.
mod config;
mod histogram;
mod mcap_log;
mod pacer;
mod rt;
mod rtalloc;
mod runtime;
mod state;
mod state_source;
mod stats;
mod supervisor;
mod telemetry;

use clap::Parser;
use config::{Config, LoopMode};
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::dispatch_joint_count;
use dcmwalk::model::{urdf_file_joint_count, Model};
use dcmwalk::plan::WalkConfig;
use dcmwalk::robot::{RobotDescription, RobotSpec};
use dcmwalk_ipc::lockstep::{Inbox, Outbox};
use dcmwalk_ipc::{
    ControllerPort, LinkError, LockstepConfig, SensorBlock, ServiceNames, StepCommandBlock,
    TelemetryBlock, WaitMode, SENSOR_FLAG_HELLO,
};
use runtime::{Exit, Pacer, Runtime, EXIT_CONFIG, EXIT_NO_PLANT, EXIT_PEER, EXIT_SETUP};
use state_source::{EstimatorKind, StateSource};
use stats::Live;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;
use supervisor::Fault;
use telemetry::Sinks;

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
    estimator: Option<EstimatorKind>,
    /// Skip the real-time set-up (mlockall, SCHED_FIFO) — e.g. in tests beside a busy plant.
    #[arg(long)]
    no_rt: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum ScenarioArg {
    Flat,
    Stairs,
    Stand,
}

fn effective_config(cli: &Cli) -> Result<Config, String> {
    // The robot (`--robot` over `model.robot`) first: its description's defaults lie under the
    // file's keys; the other flags override both.
    let mut cfg =
        Config::load(cli.config.as_deref(), cli.robot.as_deref()).map_err(|e| e.to_string())?;
    if let Some(s) = cli.scenario {
        cfg.scenario = Some(match s {
            ScenarioArg::Flat => Scenario::Flat,
            ScenarioArg::Stairs => Scenario::Stairs,
            ScenarioArg::Stand => Scenario::Stand,
        });
        cfg.walk = WalkConfig::default();
    }
    if let Some(w) = &cli.walk {
        cfg.walk = Config::walk_from_file(w).map_err(|e| e.to_string())?;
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
        cfg.estimator = e;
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
    cfg.validate()
        .map_err(|e| format!("{e} (after command-line overrides)"))?;
    Ok(cfg)
}

/// Figures of the run, printed as the last line `SUMMARY {json}`.
#[derive(serde::Serialize, Default)]
struct Summary {
    exit: &'static str,
    exit_code: u8,
    ticks: u64,
    first_fault: Option<String>,
    first_fault_code: u32,
    first_fault_seq: u64,
    faulted_ticks: u64,
    compute: Option<histogram::Summary>,
    wake: Option<histogram::Summary>,
    overruns: u64,
    misses: u64,
    gap_max_us: f64,
    interrupts: u64,
    period_us: u64,
    mode: &'static str,
    heap_in_loop: u64,
    slab_in_loop: u64,
    /// Kept for the harness readers (walk.py): = `heap_in_loop`.
    allocations_in_ticks: u64,
    telemetry_rows: u64,
    telemetry_dropped: u64,
    events_dropped: u64,
    z_bar_m: f64,
    omega_x: f64,
    plan_duration_s: f64,
    plan_steps: usize,
    final_step: usize,
    plan_finished: bool,
}

/// Waits (bounded) for the plant's hello sample: the hand-over state (the newest pending hello:
/// a plant holding on its own sends one per step). A stop/continue of either side in between
/// is retried by the wait.
fn handshake(port: &ControllerPort, timeout: Duration) -> Result<SensorBlock, (String, u8)> {
    let mut s = SensorBlock::default();
    let deadline = std::time::Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match port.wait_sensor(&mut s, left) {
            Ok(()) if s.flags & SENSOR_FLAG_HELLO != 0 => {
                let mut newer = SensorBlock::default();
                if let Ok(true) = port.poll_latest_sensor(&mut newer) {
                    if newer.flags & SENSOR_FLAG_HELLO != 0 {
                        s = newer;
                    }
                }
                return Ok(s);
            }
            Ok(()) => {} // a sample of an earlier session: wait for the hello
            Err(LinkError::Timeout) => {
                return Err((
                    format!(
                        "no plant within {} ms (is the plant running with the same instance?)",
                        timeout.as_millis()
                    ),
                    EXIT_NO_PLANT,
                ))
            }
            Err(LinkError::Terminated) => {
                return Err(("terminated by signal before the plant came".into(), 0))
            }
            Err(e) => return Err((format!("waiting for the plant: {e}"), EXIT_PEER)),
        }
    }
}

fn main() -> ExitCode {
    // First, before any thread exists: SIGUSR1 is taken by the reporter thread only.
    stats::block_sigusr1();
    let cli = Cli::parse();
    let cfg = match effective_config(&cli) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("dcmwalkd: {e}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    if cli.print_config {
        print!("{}", cfg.to_toml());
        return ExitCode::SUCCESS;
    }
    let robot = match Robot::from_config(&cfg, &cli.package_path) {
        Ok(r) => r,
        Err(e) => return fail(e, EXIT_SETUP),
    };
    // The joint count picks the compiled instantiation; the controller compiles for NV >= 18
    // (not Bolt's 6 joints).
    match dispatch_joint_count!(
        in [20 26] [25 31] [29 35] [32 38];
        robot.joint_count,
        run(&cli, cfg, &robot)
    ) {
        Ok(code) => code,
        Err(e) => fail(format!("{}: {e}", robot.source.display()), EXIT_SETUP),
    }
}

fn fail(msg: String, code: u8) -> ExitCode {
    eprintln!("dcmwalkd: error: {msg}");
    ExitCode::from(code)
}

/// The robot of the run: a description (`model.robot`) or a bare URDF (`model.urdf`), its
/// joint count, the URDF file and the package directories (setup).
struct Robot {
    /// The file the user named (description or URDF), for messages.
    source: PathBuf,
    /// The description and its directory (relative URDF paths start there).
    description: Option<(RobotDescription, PathBuf)>,
    urdf: PathBuf,
    package_dirs: Vec<PathBuf>,
    joint_count: usize,
}

impl Robot {
    fn from_config(cfg: &Config, cli_package_path: &[PathBuf]) -> Result<Self, String> {
        let env = std::env::var_os("DCMWALK_PACKAGE_PATH").unwrap_or_default();
        let package_dirs: Vec<PathBuf> = cli_package_path
            .iter()
            .chain(&cfg.model.package_path)
            .cloned()
            .chain(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()))
            .collect();
        // The description `model.robot` names, read with the config (`Config::load`).
        match &cfg.robot {
            Some(config::RobotSource { path, description }) => {
                let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
                let urdf = description
                    .resolve_urdf(&dir, &package_dirs)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Ok(Self {
                    source: path.clone(),
                    joint_count: description.joint_count,
                    description: Some((description.clone(), dir)),
                    urdf,
                    package_dirs,
                })
            }
            None => {
                let urdf = cfg.model.urdf.clone();
                let joint_count =
                    urdf_file_joint_count(&urdf).map_err(|e| format!("{}: {e}", urdf.display()))?;
                Ok(Self {
                    source: urdf.clone(),
                    description: None,
                    urdf,
                    package_dirs,
                    joint_count,
                })
            }
        }
    }

    /// The `NJ`-joint robot spec: the description's ([`RobotDescription::load_model`]: URDF,
    /// extra frames, checks), or for a bare URDF `X.urdf` the description `X.toml` beside it
    /// (its feet, soles, postures and limits: a URDF alone has none).
    fn spec<const NJ: usize>(&self) -> Result<RobotSpec<NJ>, String> {
        let at = |p: &Path, e: &dyn std::fmt::Display| format!("{}: {e}", p.display());
        let (desc, model, path) = match &self.description {
            Some((desc, dir)) => {
                let model = desc
                    .load_model::<NJ>(dir, &self.package_dirs)
                    .map_err(|e| at(&self.source, &e))?;
                (desc.clone(), model, self.source.clone())
            }
            None => {
                let beside = self.urdf.with_extension("toml");
                if !beside.is_file() {
                    return Err(format!(
                        "{}: no robot description beside it ({}): a URDF has no feet, soles or \
                         crouch postures; give --robot FILE",
                        self.urdf.display(),
                        beside.display()
                    ));
                }
                let desc = RobotDescription::load(&beside).map_err(|e| at(&beside, &e))?;
                let model =
                    Model::<NJ>::from_urdf_file(&self.urdf).map_err(|e| at(&self.urdf, &e))?;
                (desc, model, beside)
            }
        };
        RobotSpec::from_model(desc, model).map_err(|e| at(&path, &e))
    }
}

/// Setup and the loop for an `NJ`-joint robot (`NV = NJ + 6`), chosen once at start.
fn run<const NJ: usize, const NV: usize>(cli: &Cli, cfg: Config, robot: &Robot) -> ExitCode {
    let spec = match robot.spec::<NJ>() {
        Ok(m) => m,
        Err(e) => return fail(e, EXIT_SETUP),
    };
    // The walk checked at load, for the nominal stance in a crouch posture of the description
    // (the controller re-resolves it against the measured one at the hand-over).
    if let Err(e) = dcmwalk::plan::walk_config::resolve_nominal::<NJ, NV>(&spec, &cfg.walk()) {
        return fail(format!("config: {e}"), EXIT_CONFIG);
    }
    let limits = (spec.limits().lower, spec.limits().upper);
    let (port, telemetry, steps) = match open_services(&cfg) {
        Ok(x) => x,
        Err((msg, code)) => return fail(msg, code),
    };
    eprintln!(
        "dcmwalkd: waiting for the plant on instance {:?} ({:?} mode, {} wait)",
        cfg.ipc.instance, cfg.loop_.mode, cfg.ipc.wait
    );
    let hello = match handshake(&port, Duration::from_millis(cfg.loop_.connect_timeout_ms)) {
        Ok(s) => s,
        Err((msg, code)) => return fail(msg, code),
    };
    let (state_source, controller, sinks) = match after_hello::<NJ, NV>(&cfg, robot, &spec, &hello)
    {
        Ok(x) => x,
        Err(e) => {
            let _ = port.send_shutdown(0);
            return fail(e, EXIT_SETUP);
        }
    };
    let live = Arc::new(Live::default());
    let stop_reporter = Arc::new(AtomicBool::new(false));
    let reporter = match stats::spawn_reporter(live.clone(), stop_reporter.clone()) {
        Ok(h) => h,
        Err(e) => {
            let _ = port.send_shutdown(0);
            return fail(
                format!("cannot start the SIGUSR1 reporter: {e}"),
                EXIT_SETUP,
            );
        }
    };
    let facts = PlanFacts::of(&controller);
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
        return fail("cannot answer the plant's hello".into(), EXIT_PEER);
    }
    let mode = cfg.loop_.mode;
    let timeout = Duration::from_millis(cfg.loop_.sample_timeout_ms);
    let mut pacer = match mode {
        LoopMode::Lockstep => Pacer::lockstep(timeout),
        LoopMode::FreeRunning => Pacer::free(cfg.loop_.period_us, timeout),
    };
    let mut d = Runtime::<NJ, NV>::new(
        cfg,
        port,
        telemetry,
        controller,
        state_source,
        sinks,
        live,
        limits,
        hello.t_sim,
    );
    d.steps = Some(steps);
    let exit = d.run(&mut pacer);
    d.stop(exit);
    stop_reporter.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = reporter.join();
    finish(d, exit, mode, &facts)
}

/// The lockstep port, the telemetry outbox and the step-command inbox.
type Services = (
    ControllerPort,
    Outbox<TelemetryBlock>,
    Inbox<StepCommandBlock>,
);

/// The lockstep port and the telemetry and step-command services (setup).
fn open_services(cfg: &Config) -> Result<Services, (String, u8)> {
    let Some(wait) = WaitMode::parse(&cfg.ipc.wait) else {
        return Err((format!("ipc.wait = {:?}", cfg.ipc.wait), EXIT_CONFIG));
    };
    let setup = |what: &str, e: String| (format!("{what}: {e}"), EXIT_SETUP);
    let port = ControllerPort::open(&LockstepConfig {
        instance: cfg.ipc.instance.clone(),
        node_name: "dcmwalkd".into(),
        wait,
        spin_budget: Duration::from_micros(cfg.ipc.spin_budget_us),
    })
    .map_err(|e| setup("iceoryx2 setup", e.to_string()))?;
    let names = ServiceNames::new(&cfg.ipc.instance);
    let telemetry =
        Outbox::<TelemetryBlock>::open(port.node(), &names.telemetry, &names.telemetry_event)
            .map_err(|e| setup("iceoryx2 telemetry service", e.to_string()))?;
    let steps = Inbox::<StepCommandBlock>::open(port.node(), &names.steps, &names.steps_event)
        .map_err(|e| setup("iceoryx2 steps service", e.to_string()))?;
    Ok((port, telemetry, steps))
}

/// After the plant's hello (setup): its joint count checked, the state source, the controller
/// set up on the hello's state, the telemetry sinks. An error: the caller shuts the plant down.
fn after_hello<const NJ: usize, const NV: usize>(
    cfg: &Config,
    robot: &Robot,
    spec: &RobotSpec<NJ>,
    hello: &SensorBlock,
) -> Result<(StateSource<NJ>, Controller<NJ, NV>, Sinks<NJ>), String> {
    let model = spec.model();
    if hello.n_joints as usize != NJ {
        return Err(format!(
            "the plant's hello has sensor field `n_joints` = {}, the model ({}) has {NJ} \
             joints: plant and controller run different robots",
            hello.n_joints,
            robot.source.display()
        ));
    }
    let feet = spec.feet();
    let names = [feet.names[0].as_str(), feet.names[1].as_str()];
    let mut state_source = StateSource::new(cfg.estimator, &cfg.kinematic_inertial, model, names)?;
    let state0 = state_source.initial(model, hello)?;
    let config = ControllerConfig {
        control: cfg.control,
        walk: Some(cfg.walk()),
        ..Default::default()
    };
    let controller =
        Controller::new(spec, config, &state0).map_err(|e| format!("controller setup: {e}"))?;
    let mcap = match (cfg.telemetry.format, &cfg.telemetry.file) {
        (config::TelemetryFormat::Mcap, Some(_)) => {
            let steps = controller.plan().map_or(&[][..], |p| p.footsteps());
            Some(mcap_log::Setup::from_daemon::<NV>(
                cfg,
                &robot.urdf,
                controller.model(),
                feet,
                steps,
                &state0,
            )?)
        }
        _ => None,
    };
    let sinks = Sinks::<NJ>::start::<NV>(cfg.telemetry.file.clone(), mcap)?;
    Ok((state_source, controller, sinks))
}

/// The plan's facts the log and the SUMMARY report.
struct PlanFacts {
    z_bar: f64,
    omega_x: f64,
    duration_s: f64,
    steps: usize,
}

impl PlanFacts {
    fn of<const NJ: usize, const NV: usize>(c: &Controller<NJ, NV>) -> Self {
        let (z_bar, omega_x) = c.z_bar();
        let (duration_s, steps) = c.plan().map_or((0.0, 0), |p| (p.duration(), p.n_steps()));
        Self {
            z_bar,
            omega_x,
            duration_s,
            steps,
        }
    }
}

/// After the loop: the exit's message, the telemetry flushed, `SUMMARY {json}` on stdout.
fn finish<const NJ: usize, const NV: usize>(
    d: Runtime<NJ, NV>,
    exit: Exit,
    mode: LoopMode,
    facts: &PlanFacts,
) -> ExitCode {
    let code = exit.code();
    let seq = d.last_seq.unwrap_or(0);
    match exit {
        Exit::PlantMissing => eprintln!(
            "dcmwalkd: error: no sensor sample within {} ms after seq {seq}: plant missing (dead or stalled), fault code {}; safe command sent",
            d.cfg.loop_.sample_timeout_ms,
            Fault::PlantMissing.code()
        ),
        Exit::Link(e) => eprintln!("dcmwalkd: error: iceoryx2 link failed after seq {seq}: {e}"),
        Exit::Signal => {
            eprintln!("dcmwalkd: terminated by signal after seq {seq}: safe command sent")
        }
        Exit::MaxTicks | Exit::PlantShutdown => {}
    }
    let r = d.controller.report();
    let snap = d.live.snapshot();
    let mut summary = Summary {
        exit: exit.name(),
        exit_code: code,
        ticks: snap.ticks,
        first_fault: d.safe.fault.map(|f| f.to_string()),
        first_fault_code: d.safe.fault.map_or(0, |f| f.code()),
        first_fault_seq: d.first_fault_seq,
        faulted_ticks: snap.faulted_ticks,
        compute: Some(snap.compute),
        wake: Some(snap.wake),
        overruns: snap.overruns,
        misses: snap.misses,
        gap_max_us: snap.gap_max_us,
        interrupts: snap.interrupts,
        period_us: d.cfg.loop_.period_us,
        mode: match mode {
            LoopMode::Lockstep => "lockstep",
            LoopMode::FreeRunning => "free-running",
        },
        heap_in_loop: snap.heap_in_loop,
        slab_in_loop: snap.slab_in_loop,
        allocations_in_ticks: snap.heap_in_loop,
        z_bar_m: facts.z_bar,
        omega_x: facts.omega_x,
        plan_duration_s: facts.duration_s,
        plan_steps: facts.steps,
        final_step: r.step,
        plan_finished: r.finished,
        telemetry_dropped: d.sinks.dropped_records,
        events_dropped: d.sinks.dropped_events,
        ..Summary::default()
    };
    match d.sinks.finish() {
        Ok(n) => summary.telemetry_rows = n,
        Err(e) => eprintln!("dcmwalkd: error: {e}"),
    }
    eprintln!(
        "dcmwalkd: {}: {} ticks, {} missed periods (longest gap {:.1} ms), compute {}",
        exit.name(),
        summary.ticks,
        summary.misses,
        summary.gap_max_us * 1e-3,
        summary.compute.map(|c| c.to_string()).unwrap_or_default()
    );
    println!(
        "SUMMARY {}",
        serde_json::to_string(&summary).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    );
    ExitCode::from(code)
}
