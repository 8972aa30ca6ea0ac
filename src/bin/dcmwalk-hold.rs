//! dcmwalk-hold: minimal lockstep controller that holds the hand-over posture with joint torques.
//!
//! τ = kp (q_ref − q) − kd q̇ + τ_g, `q_ref` = the joints of the first tick. Soft gains: an
//! explicit joint PD with kd ≥ 1 N·m·s/rad is unstable at 1 ms on HOAP-2 (facts.md), so
//! kd ≤ 0.05 by default.
//!
//! Gravity feed-forward τ_g: the joint rows of RNEA at qd = 0, qdd = 0 with the weight split
//! half and half between the two soles as external wrenches: each sole gets f = (0, 0, M g / 2)
//! acting on the vertical through the CoM, i.e. F_k = [f; (c − r_k)_xy × f] about the sole
//! origin r_k (c: CoM). The two wrenches then sum to exactly the gravity wrench, so the six base
//! rows vanish; the split between the feet (statically indeterminate) is the simple symmetric
//! one, which is what a symmetric crouch needs. The base pose comes from the ground truth of the
//! sensor block (a hold client, not the estimator), read through the library runtime's
//! [`Sensors`] (`dcmwalk::bin_support::wire`, the daemon's conversion). Errors are typed
//! ([`HoldError`]), each with its exit code: 0 the plant shut down cleanly, 2 a bad argument or
//! model, 3 no sensor sample within the peer timeout (plant dead or stalled), a link failure or
//! the iceoryx2 set-up, 4 no plant at start, 130 signal. The waiting is the daemon's pacer
//! (`dcmwalk::bin_support::pacer`, lockstep): a stop/continue of either side is retried and
//! counted (`misses`, `gap_max_us`, `interrupts` in the SUMMARY).
use clap::Parser;
use core::time::Duration;
use dcmwalk::bin_support::pacer::{missed_periods, Exit, Next, Pacer};
use dcmwalk::bin_support::rt;
use dcmwalk::bin_support::wire;
use dcmwalk::model::{FrameId, Model, ModelError, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{self, Data, RobotState};
use dcmwalk::robot::{RobotDescription, RobotError, RobotSpec};
use dcmwalk::runtime::{Command, CommandMode, Sensors};
use dcmwalk_ipc::lockstep::SetupError;
use dcmwalk_ipc::*;
use glam::DVec3;
use nalgebra::SVector;
use std::process::ExitCode;
use std::sync::atomic::AtomicU64;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Hold the crouch of the pybullet HOAP-2 plant with joint torques over iceoryx2")]
struct Args {
    /// Service instance (dcmwalk/<instance>/...).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    instance: String,
    /// listener | spin | hybrid (use the plant's mode).
    #[arg(long, default_value = "listener")]
    wait: String,
    /// Hybrid mode: busy-poll time before sleeping (µs).
    #[arg(long, default_value_t = 50.0)]
    spin_budget_us: f64,
    /// Seconds to wait for the plant's first sample.
    #[arg(long, default_value_t = 30.0)]
    handshake_timeout: f64,
    /// Seconds without a sensor sample before the plant is declared dead (exit 3).
    #[arg(long, default_value_t = 2.0)]
    peer_timeout: f64,
    /// Joint stiffness, legs (N·m/rad).
    #[arg(long, default_value_t = 50.0)]
    kp_leg: f64,
    /// Joint stiffness, arms (N·m/rad).
    #[arg(long, default_value_t = 5.0)]
    kp_arm: f64,
    /// Joint damping (N·m·s/rad); keep ≲ 0.05 (facts.md).
    #[arg(long, default_value_t = 0.05)]
    kd: f64,
    /// Robot model (must have the plant's joint order).
    #[arg(long, default_value = "models/hoap2.urdf")]
    urdf: String,
    /// Leave out the gravity feed-forward (PD only).
    #[arg(long)]
    no_gravity: bool,
}

/// Rigid-body model and workspace of the gravity feed-forward (built at setup).
struct GravityFf {
    model: Model<HOAP2_NJ>,
    data: Data<HOAP2_NJ, HOAP2_NV>,
    soles: [FrameId; 2],
    weight: f64,
}

/// Why the hold does not start, each with its exit code ([`HoldError::code`]).
#[derive(Debug, thiserror::Error)]
enum HoldError {
    #[error("--wait {0:?}: expected listener | spin | hybrid")]
    Wait(String),
    #[error("setup failed: {0}")]
    Port(#[from] SetupError),
    #[error("setup failed: {urdf}: {source}")]
    Model { urdf: String, source: ModelError },
    /// The robot description beside the URDF (its feet).
    #[error("setup failed: {}: {source}", path.display())]
    Robot {
        path: std::path::PathBuf,
        source: RobotError,
    },
}

impl HoldError {
    fn code(&self) -> u8 {
        match self {
            HoldError::Wait(_) | HoldError::Model { .. } | HoldError::Robot { .. } => 2,
            HoldError::Port(_) => EXIT_PEER,
        }
    }
}

impl GravityFf {
    fn new(urdf: &str) -> Result<Self, HoldError> {
        let model = Model::<HOAP2_NJ>::from_urdf_file(urdf).map_err(|source| HoldError::Model {
            urdf: urdf.into(),
            source,
        })?;
        // The feet are the robot spec's: the description beside the URDF (X.toml).
        let path = std::path::Path::new(urdf).with_extension("toml");
        let at = |source| HoldError::Robot {
            path: path.clone(),
            source,
        };
        let desc = RobotDescription::load(&path).map_err(at)?;
        let spec = RobotSpec::from_model(desc, model).map_err(at)?;
        let soles = spec.feet().frames;
        let model = spec.into_model();
        let weight = model.total_mass() * model.g();
        let data = Data::new(&model);
        Ok(Self {
            model,
            data,
            soles,
            weight,
        })
    }

    /// Joint rows of RNEA(q, 0, 0) with half the weight on each sole, on the CoM vertical.
    fn torques(&mut self, s: &Sensors<HOAP2_NJ>, out: &mut [f64; HOAP2_NJ]) {
        let state = RobotState::<HOAP2_NJ> {
            v_base_w: DVec3::ZERO,
            omega_base_w: DVec3::ZERO,
            theta_dot: SVector::zeros(),
            ..s.ground_truth_state()
        };
        let (m, d) = (&self.model, &mut self.data);
        rbd::kinematics(m, d, &state);
        rbd::com(m, d);
        let c = d.r_com_w;
        let f = DVec3::new(0.0, 0.0, 0.5 * self.weight);
        let mut ext = [(self.soles[0], SVector::<f64, 6>::zeros()); 2];
        for (k, sole) in self.soles.iter().enumerate() {
            let r_k = rbd::frame_placement(m, d, *sole).0;
            let lever = DVec3::new(c.x - r_k.x, c.y - r_k.y, 0.0);
            let mom = lever.cross(f);
            ext[k] = (
                *sole,
                SVector::<f64, 6>::from([f.x, f.y, f.z, mom.x, mom.y, mom.z]),
            );
        }
        let tau = rbd::rnea(m, d, &SVector::<f64, HOAP2_NV>::zeros(), &ext);
        for (j, x) in out.iter_mut().enumerate() {
            *x = tau[6 + j];
        }
    }
}

use dcmwalk::bin_support::pacer::EXIT_PEER;
const EXIT_HANDSHAKE: u8 = 4;
const EXIT_SIGNAL: u8 = 130;
/// Legs are joints 0..12 in URDF order (docs/conventions.md).
const N_LEG: usize = 12;

/// Counters printed as the final `SUMMARY {json}` line.
#[derive(Default, Debug)]
struct Counters {
    ticks: u64,
    first_seq: u64,
    last_seq: u64,
    gaps: u64,
    repeats: u64,
    hellos: u64,
    max_compute_ns: u64,
    misses: u64,
    gap_max_ns: u64,
}

type Joints = [f64; HOAP2_NJ];

/// The hold law: joint PD about `q_ref` plus the gravity feed-forward `tau_g`.
fn hold_torques(
    s: &Sensors<HOAP2_NJ>,
    q_ref: &Joints,
    kp: &Joints,
    kd: f64,
    tau_g: &Joints,
) -> Joints {
    std::array::from_fn(|j| kp[j] * (q_ref[j] - s.q[j]) - kd * s.qd[j] + tau_g[j])
}

/// Everything the hold loop owns, built once at setup.
struct Hold {
    port: ControllerPort,
    /// Joint stiffness per joint (legs `kp_leg`, arms `kp_arm`).
    kp: Joints,
    kd: f64,
    gravity: Option<GravityFf>,
    tau_g: Joints,
    /// The posture held: the joints of the first tick.
    q_ref: Option<Joints>,
    c: Counters,
}

/// Setup (may allocate and fail): the lockstep port, the gains and the gravity model.
fn setup(args: &Args) -> Result<Hold, HoldError> {
    let wait = WaitMode::parse(&args.wait).ok_or_else(|| HoldError::Wait(args.wait.clone()))?;
    let cfg = LockstepConfig {
        instance: args.instance.clone(),
        node_name: "dcmwalk-hold".to_string(),
        wait,
        spin_budget: Duration::from_secs_f64(args.spin_budget_us * 1e-6),
    };
    let port = ControllerPort::open(&cfg)?;
    let kp = std::array::from_fn(|j| if j < N_LEG { args.kp_leg } else { args.kp_arm });
    let gravity = if args.no_gravity {
        None
    } else {
        Some(GravityFf::new(&args.urdf)?)
    };
    Ok(Hold {
        port,
        kp,
        kd: args.kd,
        gravity,
        tau_g: [0.0; HOAP2_NJ],
        q_ref: None,
        c: Counters::default(),
    })
}

/// What one sensor sample asks of the loop.
enum Step {
    /// Answered (or skipped a repeat); go on.
    Continue,
    /// The first real tick: the pacer switches to the peer timeout.
    First,
    /// End the loop with this exit code.
    Stop(u8),
}

impl Hold {
    /// Answer one sample: shutdown, handshake, repeat, or a hold command. `gap_ns` is the wall
    /// time since the previous sample.
    fn on_sample(&mut self, b: &SensorBlock, gap_ns: u64, t0: Instant) -> Step {
        let c = &mut self.c;
        if b.flags & SENSOR_FLAG_SHUTDOWN != 0 {
            return Step::Stop(0);
        }
        if b.flags & SENSOR_FLAG_HELLO != 0 {
            c.hellos += 1;
            if let Err(e) = self.port.answer_hello() {
                eprintln!("dcmwalk-hold: error answering the handshake: {e}");
                return Step::Stop(EXIT_PEER);
            }
            return Step::Continue;
        }
        let s = wire::sensors::<HOAP2_NJ>(b);
        if c.ticks > 0 && s.seq <= c.last_seq {
            c.repeats += 1; // already answered: answer each seq once
            return Step::Continue;
        }
        let first = c.ticks == 0;
        if first {
            c.first_seq = s.seq;
        } else {
            c.gaps += s.seq - c.last_seq - 1;
            c.misses += missed_periods(gap_ns, 1_000_000);
            c.gap_max_ns = c.gap_max_ns.max(gap_ns);
        }
        let q_ref = *self.q_ref.get_or_insert(s.q);
        if let Some(g) = self.gravity.as_mut() {
            g.torques(&s, &mut self.tau_g);
        }
        let hold = Command {
            seq: s.seq,
            mode: CommandMode::Torque,
            status: 0,
            tau: hold_torques(&s, &q_ref, &self.kp, self.kd, &self.tau_g),
            kd: [0.0; HOAP2_NJ],
        };
        let cmd = wire::command_block(&hold, t0.elapsed().as_nanos() as u64);
        if let Err(e) = self.port.send_command(&cmd) {
            eprintln!("dcmwalk-hold: error sending seq {}: {e}", s.seq);
            return Step::Stop(EXIT_PEER);
        }
        c.ticks += 1;
        c.last_seq = s.seq;
        c.max_compute_ns = c.max_compute_ns.max(cmd.compute_ns);
        if first {
            Step::First
        } else {
            Step::Continue
        }
    }

    /// Report why the pacer ended the loop; returns the exit code.
    fn on_exit(&self, exit: Exit, args: &Args) -> u8 {
        let c = &self.c;
        match exit {
            Exit::PlantMissing if c.ticks == 0 && c.hellos == 0 => {
                eprintln!(
                    "dcmwalk-hold: error: no plant on instance {:?} within {} s",
                    args.instance, args.handshake_timeout
                );
                EXIT_HANDSHAKE
            }
            Exit::PlantMissing => {
                let t = if c.ticks == 0 {
                    args.handshake_timeout
                } else {
                    args.peer_timeout
                };
                eprintln!(
                    "dcmwalk-hold: error: no sensor sample within {t} s after seq {}: plant dead or stalled",
                    c.last_seq
                );
                EXIT_PEER
            }
            Exit::Signal => {
                let _ = self.port.send_shutdown(c.last_seq);
                eprintln!("dcmwalk-hold: terminated by signal, told the plant");
                EXIT_SIGNAL
            }
            Exit::Link(e) => {
                eprintln!("dcmwalk-hold: error: {e}");
                EXIT_PEER
            }
            e => {
                eprintln!(
                    "dcmwalk-hold: error: unexpected end of the loop: {}",
                    e.name()
                );
                EXIT_PEER
            }
        }
    }

    /// The final `SUMMARY {json}` line.
    fn print_summary(&self, code: u8) {
        let c = &self.c;
        println!(
            "SUMMARY {{\"ticks\": {}, \"first_seq\": {}, \"last_seq\": {}, \"gaps\": {}, \"repeats\": {}, \
             \"hellos\": {}, \"max_compute_ns\": {}, \"misses\": {}, \"gap_max_us\": {:.1}, \"interrupts\": {}, \
             \"exit\": {}}}",
            c.ticks,
            c.first_seq,
            c.last_seq,
            c.gaps,
            c.repeats,
            c.hellos,
            c.max_compute_ns,
            c.misses,
            c.gap_max_ns as f64 * 1e-3,
            self.port.interrupts(),
            code
        );
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut hold = match setup(&args) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("dcmwalk-hold: {e}");
            return ExitCode::from(e.code());
        }
    };
    let mut s = SensorBlock::default();
    let mut pacer = Pacer::lockstep(Duration::from_secs_f64(args.handshake_timeout));
    let overruns = AtomicU64::new(0);
    let mut last_rx_ns = rt::now_ns();
    let code = loop {
        let t_rx_ns = match pacer.next(&hold.port, &mut s, &overruns) {
            Next::Sample { t_rx_ns, .. } => t_rx_ns,
            Next::Idle => continue,
            Next::Exit(e) => break hold.on_exit(e, &args),
        };
        let gap_ns = t_rx_ns.saturating_sub(last_rx_ns);
        last_rx_ns = t_rx_ns;
        match hold.on_sample(&s, gap_ns, Instant::now()) {
            Step::Continue => {}
            Step::First => pacer = Pacer::lockstep(Duration::from_secs_f64(args.peer_timeout)),
            Step::Stop(code) => break code,
        }
    };
    hold.print_summary(code);
    ExitCode::from(code)
}
