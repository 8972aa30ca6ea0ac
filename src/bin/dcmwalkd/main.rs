//! `dcmwalkd`: the whole-body walking controller as a daemon beside a plant.
//!
//! Setup (may allocate, fail and log): config, model, iceoryx2 ports, handshake with the plant
//! (its hello sample carries the hand-over state, from which the walk is planned), telemetry
//! threads, real-time set-up. Then the loop, lockstep (answer every sensor sample) or
//! free-running (fixed period, absolute-time sleeps, newest sample): supervisor check →
//! `SensorBlock → RobotState` → `Controller::tick` → command (torques, or the safe command:
//! damping, then zero) → telemetry record into a lock-free ring. Exit codes: 0 the plant
//! stopped or SIGINT/SIGTERM (after a final safe command and the telemetry flush), 2 bad
//! config or CLI, 3 plant dead or stalled / link failure, 4 no plant at start, 5 setup failed.
mod config;
mod histogram;
mod rt;
mod telemetry;

use clap::Parser;
use config::{Config, LoopMode};
use dcmwalk::alloc_count;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::model::{Model, HOAP2_NV};
use dcmwalk::state::robot_state_from_sensor;
use dcmwalk::supervisor::{check_outcome, check_sensor, Fault, SafetyConfig};
use dcmwalk_ipc::{
    CommandBlock, ControllerPort, JointVector, LinkError, LockstepConfig, SensorBlock, WaitMode,
    MODE_DAMPING, MODE_TORQUE, NJ, SENSOR_FLAG_HELLO, SENSOR_FLAG_SHUTDOWN,
};
use histogram::Histogram;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use telemetry::{Event, Record, Sinks};

#[global_allocator]
static GLOBAL: alloc_count::CountingAlloc = alloc_count::CountingAlloc;

/// Command line; flags override the config file.
#[derive(Parser, Debug)]
#[command(
    name = "dcmwalkd",
    about = "Whole-body DCM/VRP walking controller daemon (HOAP-2)"
)]
struct Cli {
    /// TOML config file (defaults: the paper's gains, models/hoap2.urdf, flat walk).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the effective config (file + flags) as TOML and exit.
    #[arg(long)]
    print_config: bool,
    /// Scenario (overrides `scenario`).
    #[arg(long, value_enum)]
    scenario: Option<ScenarioArg>,
    /// Loop mode (overrides `loop.mode`).
    #[arg(long, value_enum)]
    mode: Option<LoopMode>,
    /// Service instance (overrides `ipc.instance`).
    #[arg(long)]
    instance: Option<String>,
    /// listener | spin | hybrid (overrides `ipc.wait`; use the plant's choice).
    #[arg(long)]
    wait: Option<String>,
    /// Telemetry CSV file (overrides `telemetry.file`).
    #[arg(long)]
    telemetry: Option<PathBuf>,
    /// URDF (overrides `model.urdf`).
    #[arg(long)]
    urdf: Option<PathBuf>,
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

const EXIT_CONFIG: u8 = 2;
const EXIT_PEER: u8 = 3;
const EXIT_NO_PLANT: u8 = 4;
const EXIT_SETUP: u8 = 5;

fn effective_config(cli: &Cli) -> Result<Config, String> {
    let mut cfg = match &cli.config {
        Some(p) => Config::from_file(p).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
    if let Some(s) = cli.scenario {
        cfg.scenario = match s {
            ScenarioArg::Flat => Scenario::Flat,
            ScenarioArg::Stairs => Scenario::Stairs,
            ScenarioArg::Stand => Scenario::Stand,
        };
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
    if let Some(u) = &cli.urdf {
        cfg.model.urdf = u.clone();
    }
    if let Some(k) = cli.k_x {
        cfg.control.gains.k_x = k;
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

/// The safe state: once a fault latches, joint damping for `safe_damping_ms`, then zero torque.
struct Safe {
    fault: Option<Fault>,
    ticks: u64,
}

impl Safe {
    fn command(&mut self, seq: u64, cfg: &SafetyConfig, status: u32) -> CommandBlock {
        self.ticks += 1;
        let kd = if self.ticks <= cfg.safe_damping_ms {
            cfg.safe_damping
        } else {
            0.0
        };
        CommandBlock {
            seq,
            mode: MODE_DAMPING,
            status,
            n_joints: NJ as u32,
            kd: JointVector { v: [kd; NJ] },
            ..CommandBlock::default()
        }
    }
}

/// Figures of the run, printed as the last line `SUMMARY {json}`.
#[derive(serde::Serialize, Default)]
struct Summary {
    exit: &'static str,
    ticks: u64,
    first_fault: Option<String>,
    faulted_ticks: u64,
    compute: Option<histogram::Summary>,
    wake: Option<histogram::Summary>,
    overruns: u64,
    period_us: u64,
    allocations_in_ticks: u64,
    allocations_in_ipc: u64,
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

/// Everything the loop owns.
struct Daemon {
    cfg: Config,
    port: ControllerPort,
    controller: Controller<NJ, HOAP2_NV>,
    sinks: Sinks,
    safe: Safe,
    compute: Histogram,
    wake: Histogram,
    summary: Summary,
    last_seq: Option<u64>,
    lower: [f64; NJ],
    upper: [f64; NJ],
}

impl Daemon {
    /// One tick for sample `s` (already received). No allocation in the controller path, no I/O.
    fn tick(&mut self, s: &SensorBlock, t_rx_ns: u64, wake_ns: u64) -> Result<(), LinkError> {
        let cfg = &self.cfg;
        let allow_gaps = cfg.loop_.mode == LoopMode::FreeRunning;
        let before = alloc_count::count();
        alloc_count::arm();
        let mut fault = check_sensor(
            s,
            self.last_seq,
            allow_gaps,
            &self.lower,
            &self.upper,
            &cfg.safety,
        )
        .err();
        if fault.is_none() && self.safe.fault.is_none() {
            let state = robot_state_from_sensor(s);
            match self.controller.tick(s.t_sim, &state) {
                Ok(()) => {
                    let r = self.controller.report();
                    fault = check_outcome(r.r_com_w.z, r.r_dcm_des_w.z, &cfg.safety).err();
                }
                Err(e) => fault = Some(Fault::Controller(e)),
            }
        }
        alloc_count::disarm();
        self.summary.allocations_in_ticks += alloc_count::count() - before;
        if let Some(f) = fault {
            if self.safe.fault.is_none() {
                self.safe.fault = Some(f);
                self.summary.first_fault = None; // filled at exit (no formatting in the tick)
            }
            self.sinks.event(Event::Fault {
                seq: s.seq,
                fault: f,
            });
        }
        let cmd = match self.safe.fault {
            None => CommandBlock {
                seq: s.seq,
                mode: MODE_TORQUE,
                n_joints: NJ as u32,
                tau: JointVector {
                    v: self.controller.report().tau.into(),
                },
                ..CommandBlock::default()
            },
            Some(f) => {
                self.summary.faulted_ticks += 1;
                self.safe.command(s.seq, &cfg.safety, f.code())
            }
        };
        let compute_ns = rt::now_ns().saturating_sub(t_rx_ns);
        let cmd = CommandBlock { compute_ns, ..cmd };
        let before = alloc_count::count();
        alloc_count::arm();
        let sent = self.port.send_command(&cmd);
        alloc_count::disarm();
        self.summary.allocations_in_ipc += alloc_count::count() - before;
        sent?;
        if s.seq > self.last_seq.unwrap_or(0) || self.last_seq.is_none() {
            self.last_seq = Some(s.seq);
        }
        self.summary.ticks += 1;
        self.compute.record(compute_ns);
        self.wake.record(wake_ns);
        if compute_ns > cfg.loop_.period_us * 1000 {
            self.summary.overruns += 1;
            self.sinks.event(Event::Overrun {
                seq: s.seq,
                compute_ns,
            });
        }
        self.sinks.record(Record {
            seq: s.seq,
            t_sim: s.t_sim,
            status: cmd.status,
            mode: cmd.mode,
            compute_ns,
            wake_ns,
            report: *self.controller.report(),
        });
        Ok(())
    }

    fn done(&self) -> bool {
        self.cfg.loop_.max_ticks > 0 && self.summary.ticks >= self.cfg.loop_.max_ticks
    }

    /// Lockstep: wait for each sample, answer it. Returns the exit reason and code.
    fn run_lockstep(&mut self) -> (&'static str, u8) {
        let timeout = Duration::from_millis(self.cfg.loop_.sample_timeout_ms);
        let mut s = SensorBlock::default();
        loop {
            if self.done() {
                return ("max_ticks", 0);
            }
            let t_wait = rt::now_ns();
            match self.port.wait_sensor(&mut s, timeout) {
                Ok(()) => {}
                Err(LinkError::Timeout) => return ("plant_missing", EXIT_PEER),
                Err(LinkError::Terminated) => return ("signal", 0),
                Err(_) => return ("link_error", EXIT_PEER),
            }
            let t_rx = rt::now_ns();
            if s.flags & SENSOR_FLAG_SHUTDOWN != 0 {
                return ("plant_shutdown", 0);
            }
            if s.flags & SENSOR_FLAG_HELLO != 0 {
                // The plant repeats its hello until it sees our answer: answer each.
                if self.port.answer_hello().is_err() {
                    return ("link_error", EXIT_PEER);
                }
                continue;
            }
            if self.tick(&s, t_rx, t_rx - t_wait).is_err() {
                return ("link_error", EXIT_PEER);
            }
        }
    }

    /// Free-running: tick every period on absolute deadlines with the newest sample.
    fn run_free(&mut self) -> (&'static str, u8) {
        let period = self.cfg.loop_.period_us * 1000;
        let timeout = self.cfg.loop_.sample_timeout_ms * 1_000_000;
        let mut s = SensorBlock::default();
        let mut next = rt::now_ns() + period;
        let mut last_rx = rt::now_ns();
        loop {
            if self.done() {
                return ("max_ticks", 0);
            }
            rt::sleep_until_ns(next);
            let woke = rt::now_ns();
            if self.port.terminated() {
                return ("signal", 0);
            }
            match self.port.poll_latest_sensor(&mut s) {
                Ok(true) if s.flags & SENSOR_FLAG_SHUTDOWN != 0 => return ("plant_shutdown", 0),
                Ok(true) if s.flags & SENSOR_FLAG_HELLO != 0 => {
                    if self.port.answer_hello().is_err() {
                        return ("link_error", EXIT_PEER);
                    }
                    last_rx = woke;
                }
                Ok(true) => {
                    last_rx = woke;
                    if self.tick(&s, woke, woke.saturating_sub(next)).is_err() {
                        return ("link_error", EXIT_PEER);
                    }
                }
                Ok(false) if woke - last_rx > timeout => return ("plant_missing", EXIT_PEER),
                Ok(false) => {}
                Err(_) => return ("link_error", EXIT_PEER),
            }
            next += period;
            let now = rt::now_ns();
            if now > next {
                // Overrun: skip the missed deadlines instead of bursting.
                self.summary.overruns += 1;
                next = now + period - (now - next) % period;
            }
        }
    }
}

/// Waits (bounded) for the plant's hello sample: the hand-over state.
fn handshake(port: &ControllerPort, timeout: Duration) -> Result<SensorBlock, (String, u8)> {
    let mut s = SensorBlock::default();
    let deadline = std::time::Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match port.wait_sensor(&mut s, left) {
            Ok(()) if s.flags & SENSOR_FLAG_HELLO != 0 => return Ok(s),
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
    let fail = |msg: String, code: u8| {
        eprintln!("dcmwalkd: error: {msg}");
        ExitCode::from(code)
    };
    let model = match Model::<NJ>::from_urdf_file(&cfg.model.urdf) {
        Ok(m) => m,
        Err(e) => return fail(format!("{}: {e}", cfg.model.urdf.display()), EXIT_SETUP),
    };
    let lower = model.lower;
    let upper = model.upper;
    let Some(wait) = WaitMode::parse(&cfg.ipc.wait) else {
        return fail(format!("ipc.wait = {:?}", cfg.ipc.wait), EXIT_CONFIG);
    };
    let port = match ControllerPort::open(&LockstepConfig {
        instance: cfg.ipc.instance.clone(),
        node_name: "dcmwalkd".into(),
        wait,
        spin_budget: Duration::from_micros(cfg.ipc.spin_budget_us),
    }) {
        Ok(p) => p,
        Err(e) => return fail(format!("iceoryx2 setup: {e}"), EXIT_SETUP),
    };
    eprintln!(
        "dcmwalkd: waiting for the plant on instance {:?} ({:?} mode, {} wait)",
        cfg.ipc.instance, cfg.loop_.mode, cfg.ipc.wait
    );
    let hello = match handshake(&port, Duration::from_millis(cfg.loop_.connect_timeout_ms)) {
        Ok(s) => s,
        Err((msg, code)) => return fail(msg, code),
    };
    let state0 = robot_state_from_sensor(&hello);
    let controller = match Controller::new(
        model,
        ControllerConfig {
            control: cfg.control,
            scenario: cfg.scenario,
        },
        &state0,
    ) {
        Ok(c) => c,
        Err(e) => {
            let _ = port.send_shutdown(0);
            return fail(format!("controller setup: {e}"), EXIT_SETUP);
        }
    };
    let sinks = match Sinks::start(cfg.telemetry.file.clone()) {
        Ok(s) => s,
        Err(e) => {
            let _ = port.send_shutdown(0);
            return fail(e, EXIT_SETUP);
        }
    };
    let (z_bar, omega_x) = controller.z_bar();
    let (plan_duration_s, plan_steps) = controller
        .plan()
        .map(|p| (p.duration(), p.n_steps()))
        .unwrap_or((0.0, 0));
    eprintln!(
        "dcmwalkd: plant connected; scenario {:?}, z_bar {z_bar:.4} m, omega_x {omega_x:.3} 1/s, {plan_steps} steps over {plan_duration_s:.2} s",
        cfg.scenario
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
    let mut d = Daemon {
        summary: Summary {
            period_us: cfg.loop_.period_us,
            z_bar_m: z_bar,
            omega_x,
            plan_duration_s,
            plan_steps,
            ..Summary::default()
        },
        cfg,
        port,
        controller,
        sinks,
        safe: Safe {
            fault: None,
            ticks: 0,
        },
        compute: Histogram::new(),
        wake: Histogram::new(),
        last_seq: None,
        lower,
        upper,
    };
    let (reason, code) = match mode {
        LoopMode::Lockstep => d.run_lockstep(),
        LoopMode::FreeRunning => d.run_free(),
    };
    // Final safe command and shutdown notice (harmless when the plant already stopped).
    let seq = d.last_seq.unwrap_or(0);
    let mut safe = Safe {
        fault: None,
        ticks: 0,
    };
    let _ = d.port.send_command(&safe.command(seq, &d.cfg.safety, 0));
    if reason != "plant_shutdown" {
        let _ = d.port.send_shutdown(seq);
    }
    match reason {
        "plant_missing" => eprintln!(
            "dcmwalkd: error: no sensor sample within {} ms after seq {seq}: plant dead or stalled",
            d.cfg.loop_.sample_timeout_ms
        ),
        "link_error" => eprintln!("dcmwalkd: error: iceoryx2 link failed after seq {seq}"),
        "signal" => eprintln!("dcmwalkd: terminated by signal after seq {seq}: safe command sent"),
        _ => {}
    }
    let r = d.controller.report();
    let mut summary = std::mem::take(&mut d.summary);
    summary.exit = reason;
    summary.first_fault = d.safe.fault.map(|f| f.to_string());
    summary.final_step = r.step;
    summary.plan_finished = r.finished;
    summary.compute = Some(d.compute.summary());
    summary.wake = Some(d.wake.summary());
    summary.telemetry_dropped = d.sinks.dropped_records;
    summary.events_dropped = d.sinks.dropped_events;
    match d.sinks.finish() {
        Ok(n) => summary.telemetry_rows = n,
        Err(e) => eprintln!("dcmwalkd: error: {e}"),
    }
    eprintln!(
        "dcmwalkd: {reason}: {} ticks, compute {}",
        summary.ticks,
        summary.compute.map(|c| c.to_string()).unwrap_or_default()
    );
    println!(
        "SUMMARY {}",
        serde_json::to_string(&summary).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    );
    ExitCode::from(code)
}
