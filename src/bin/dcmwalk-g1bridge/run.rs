//! The bridge loop (feature `dds`), two threads around one [`Core`]: the lowstate thread (woken
//! by rustdds) checks each state and publishes the sensor block; the main thread (woken by
//! dcmwalkd's command event, or the period) sends the lowcmd, the period's damping, and ends
//! the run. Not the daemon's allocation-free tick: rustdds allocates per sample
//! (docs/g1-bridge.md).
use crate::core::{Core, Counters, Phase, Reject, StateOut};
use crate::dds::{Dds, Raw, RawAdapter, StateWait};
use crate::footforce::FootForce;
use crate::msg::{LowCmd, LOWCMD_CDR_BYTES};
use crate::setup::{Setup, EXIT_NO_ROBOT, EXIT_PEER};
use dcmwalk_ipc::lockstep::{open_node, termination_requested, Inbox, IpcNode, Outbox};
use dcmwalk_ipc::{
    CommandBlock, LinkError, Quat, SensorBlock, ServiceNames, Vec3, WaitMode, Wrench,
};
use rustdds::no_key::{DataReader, DataWriter};
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How the run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum End {
    /// dcmwalkd's shutdown, a signal, or `--max-seconds`, after the damping time.
    Shutdown,
    /// No valid state within `connect_timeout_ms`, or never past the start-up gate.
    NoRobot,
    /// The state stopped for `robot_timeout_ms` after start-up.
    RobotLost,
    /// An iceoryx2 port failed.
    Link(LinkError),
}

impl End {
    pub fn code(self) -> u8 {
        match self {
            End::Shutdown => 0,
            End::NoRobot => EXIT_NO_ROBOT,
            End::RobotLost | End::Link(_) => EXIT_PEER,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            End::Shutdown => "shutdown",
            End::NoRobot => "no_robot",
            End::RobotLost => "robot_lost",
            End::Link(_) => "link_error",
        }
    }
}

/// The robot side of the loop (its own thread): each lowstate → checks → the sensor block
/// (iceoryx2 publisher of its own node), woken by rustdds's readiness (mio).
struct StateSide {
    reader: DataReader<Raw, RawAdapter>,
    sensor: Outbox<SensorBlock>,
    _node: IpcNode,
}

/// The command side (the main thread): dcmwalkd's command blocks (iceoryx2 listener) → lowcmd,
/// the period's damping, the end of the run.
struct CommandSide {
    command: Inbox<CommandBlock>,
    writer: DataWriter<Raw, RawAdapter>,
    node: IpcNode,
    buf: [u8; 4 + LOWCMD_CDR_BYTES],
}

/// What both threads share.
struct Shared {
    core: Core<29>,
    feet: FootForce<29, 35>,
    sensor: SensorBlock,
    phase_logged: Option<Phase>,
    rejects_logged: u64,
    /// Sum and count of the estimated total normal force of the ticks (SUMMARY's mean).
    fz_sum_n: f64,
    fz_count: u64,
}

/// State → lowcmd latency of the applied commands (µs), kept for `SUMMARY`.
pub struct Latency {
    pub us: Vec<f64>,
}

impl Latency {
    pub fn quantile(&self, q: f64) -> f64 {
        if self.us.is_empty() {
            return f64::NAN;
        }
        let mut v = self.us.clone();
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    }
}

/// The end of a run with its counters.
pub struct Report {
    pub end: End,
    pub phase: Phase,
    /// Run time at which damping was latched (s), if it was.
    pub safe_since_s: Option<f64>,
    /// Mean estimated Σ f_z of both feet over the ticks (N): the weight when standing.
    pub feet_fz_mean_n: f64,
    pub n: Counters,
    pub lat: Latency,
}

fn now_ns(t0: Instant) -> u64 {
    t0.elapsed().as_nanos() as u64
}

fn lock(m: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    fn log_phase(&mut self) {
        let ph = self.core.phase;
        let changed = match (self.phase_logged, ph) {
            (Some(Phase::Gated { .. }), Phase::Gated { .. }) => false,
            (Some(a), b) => a != b,
            (None, _) => true,
        };
        if changed {
            self.phase_logged = Some(ph);
            eprintln!("dcmwalk-g1bridge: {}", describe(ph));
        }
    }

    fn log_reject(&mut self, r: Reject) {
        // The first few of a run on stderr; all of them counted in SUMMARY.
        self.rejects_logged += 1;
        if self.rejects_logged <= 5 {
            eprintln!("dcmwalk-g1bridge: lowstate dropped: {r:?}");
        }
    }

    /// One lowstate: the sensor block to publish, if any.
    fn on_state(&mut self, payload: &[u8], now: u64) -> Option<SensorBlock> {
        let out = self.core.on_state(payload, now);
        let seq = match out {
            Ok(StateOut::Hello) => Some(0),
            Ok(StateOut::Tick(seq)) => Some(seq),
            Ok(StateOut::Hold) | Ok(StateOut::Safe) => None,
            Err(r) => {
                self.log_reject(r);
                None
            }
        };
        self.log_phase();
        let seq = seq?;
        self.core.sensor(seq, &mut self.sensor);
        self.feet();
        if seq == 0 {
            self.mark();
        }
        Some(self.sensor)
    }

    /// The hello's hand-over mark in its `gt_*` fields (no ground truth on a robot; the ticks
    /// keep NaN there): the base above the soles, the IMU's orientation, at rest.
    fn mark(&mut self) {
        let s = &mut self.sensor;
        let [x, y, z, w] = s.imu_quat_w.xyzw;
        let quat = glam::DQuat::from_xyzw(x, y, z, w).normalize();
        let r = self.feet.hand_over_mark(&s.q.head::<29>(), quat);
        s.gt_r_base_w = Vec3 { v: r.to_array() };
        s.gt_quat_base_w = Quat {
            xyzw: quat.to_array(),
        };
        s.gt_v_base_w = Vec3 { v: [0.0; 3] };
        s.gt_omega_base_w = Vec3 { v: [0.0; 3] };
    }

    /// The foot wrenches from `tau_est` (no foot F/T on the G1): `footforce.rs`.
    fn feet(&mut self) {
        let s = &mut self.sensor;
        let (q, tau) = (s.q.head::<29>(), s.tau_meas.head::<29>());
        let [x, y, z, w] = s.imu_quat_w.xyzw;
        let quat = glam::DQuat::from_xyzw(x, y, z, w).normalize();
        let est = self.feet.estimate(&q, &tau, quat);
        let (wr, wl) = (est[0].unwrap_or([0.0; 6]), est[1].unwrap_or([0.0; 6]));
        s.wrench_r_sole_w = Wrench { fm: wr };
        s.wrench_l_sole_w = Wrench { fm: wl };
        s.contact_r = u32::from(wr[2] > 0.0);
        s.contact_l = u32::from(wl[2] > 0.0);
        if s.seq > 0 {
            self.fz_sum_n += wr[2] + wl[2];
            self.fz_count += 1;
        }
    }
}

/// Opens the iceoryx2 ports of both sides and runs the bridge until it ends.
pub fn run(setup: Setup, dds: Dds, instance: &str, max_s: Option<f64>) -> Result<Report, String> {
    let names = ServiceNames::new(instance);
    let err = |e: dcmwalk_ipc::SetupError| format!("iceoryx2: {e}");
    let node = open_node("dcmwalk-g1bridge").map_err(err)?;
    let mut cmd = CommandSide {
        command: Inbox::open(&node, &names.command, &names.command_event).map_err(err)?,
        writer: dds.lowcmd,
        node,
        buf: [0; 4 + LOWCMD_CDR_BYTES],
    };
    let shared = Arc::new(Mutex::new(Shared {
        core: Core::new(setup.params),
        feet: setup.feet,
        sensor: SensorBlock::default(),
        phase_logged: None,
        rejects_logged: 0,
        fz_sum_n: 0.0,
        fz_count: 0,
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let t0 = Instant::now();
    let reader = dds.lowstate;
    let (sh, st, inst) = (shared.clone(), stop.clone(), instance.to_string());
    let (tx, rx) = std::sync::mpsc::channel::<Result<(), String>>();
    let robot = std::thread::Builder::new()
        .name("lowstate".into())
        .spawn(move || {
            let names = ServiceNames::new(&inst);
            let side = open_node("dcmwalk-g1bridge-state").and_then(|n| {
                Ok(StateSide {
                    reader,
                    sensor: Outbox::open(&n, &names.sensor, &names.sensor_event)?,
                    _node: n,
                })
            });
            match side {
                Ok(side) => {
                    let _ = tx.send(Ok(()));
                    state_loop(side, &sh, &st, t0)
                }
                Err(e) => {
                    let _ = tx.send(Err(format!("iceoryx2: {e}")));
                    Ok(())
                }
            }
        })
        .map_err(|e| format!("cannot start the lowstate thread: {e}"))?;
    rx.recv().map_err(|e| e.to_string())??;
    let (end, lat) = command_loop(&mut cmd, &shared, t0, max_s);
    stop.store(true, Relaxed);
    let state_end = robot.join().unwrap_or(Ok(()));
    let g = lock(&shared);
    Ok(Report {
        end: match (end, state_end) {
            (End::Shutdown, Err(e)) => End::Link(e),
            (e, _) => e,
        },
        phase: g.core.phase,
        safe_since_s: g.core.safe_since().map(|t| t as f64 * 1e-9),
        feet_fz_mean_n: g.fz_sum_n / g.fz_count.max(1) as f64,
        n: g.core.n,
        lat,
    })
}

/// The lowstate thread: sleeps until rustdds has a sample ([`StateWait`]), then handles all
/// pending.
fn state_loop(
    mut side: StateSide,
    shared: &Mutex<Shared>,
    stop: &AtomicBool,
    t0: Instant,
) -> Result<(), LinkError> {
    let mut wait = StateWait::new(&mut side.reader).map_err(|_| LinkError::Wait)?;
    while !stop.load(Relaxed) {
        // The timeout only bounds the reaction to `stop`.
        wait.wait(Duration::from_millis(5));
        // All pending samples; a sample rustdds cannot hand over (another representation) is
        // skipped, at most a bounded number per wake-up.
        let mut skipped = 0u32;
        loop {
            let p = match side.reader.take_next_sample() {
                Ok(Some(s)) => s.into_value().0,
                Ok(None) => break,
                Err(_) if skipped < 64 => {
                    skipped += 1;
                    continue;
                }
                Err(_) => break,
            };
            let out = lock(shared).on_state(&p, now_ns(t0));
            if let Some(sb) = out {
                side.sensor.send(&sb, true)?;
            }
        }
    }
    Ok(())
}

fn write(side: &mut CommandSide, mut cmd: LowCmd) -> bool {
    cmd.seal_cdr(&mut side.buf).is_ok() && side.writer.write(Raw(side.buf.to_vec()), None).is_ok()
}

/// The command side until the run ends: each command block, then the period's damping.
fn command_loop(
    side: &mut CommandSide,
    shared: &Mutex<Shared>,
    t0: Instant,
    max_s: Option<f64>,
) -> (End, Latency) {
    let mut lat = Latency {
        us: Vec::with_capacity(1 << 20),
    };
    let mut cmd = CommandBlock::default();
    let period = Duration::from_nanos(lock(shared).core.p.period_ns);
    loop {
        let wait = side.command.wait_one(
            &side.node,
            &mut cmd,
            WaitMode::Listener,
            Duration::ZERO,
            period,
        );
        let now = now_ns(t0);
        let mut g = lock(shared);
        match wait {
            Ok(()) => {
                if let Some(lc) = g.core.on_command(&cmd, now) {
                    let rx = g.core.rx_ns(cmd.seq);
                    drop(g);
                    if write(side, lc) && cmd.flags == 0 {
                        if let (Some(t), true) = (rx, lat.us.len() < lat.us.capacity()) {
                            lat.us.push(now_ns(t0).saturating_sub(t) as f64 * 1e-3);
                        }
                    }
                    g = lock(shared);
                }
            }
            Err(LinkError::Timeout) => {}
            Err(LinkError::Terminated) => g.core.request_shutdown(now),
            Err(e) => return (End::Link(e), lat),
        }
        if termination_requested(&side.node) || max_s.is_some_and(|m| now as f64 * 1e-9 > m) {
            g.core.request_shutdown(now);
        }
        let timer = g.core.on_timer(now);
        g.log_phase();
        let end = ending(&g.core, now);
        drop(g);
        if let Some(lc) = timer {
            write(side, lc);
        }
        if let Some(end) = end {
            return (end, lat);
        }
    }
}

fn ending(core: &Core<29>, now: u64) -> Option<End> {
    let s = core.p.safety;
    let ms = |v: u64| v * 1_000_000;
    if core
        .shutdown_since()
        .is_some_and(|t| now.saturating_sub(t) > ms(s.shutdown_damping_ms))
    {
        return Some(End::Shutdown);
    }
    match core.phase {
        Phase::Connecting | Phase::Gated { .. } | Phase::Offering
            if now > ms(s.connect_timeout_ms) =>
        {
            Some(End::NoRobot)
        }
        Phase::Running | Phase::Safe(_)
            if now.saturating_sub(core.last_state_ns()) > ms(s.robot_timeout_ms) =>
        {
            Some(End::RobotLost)
        }
        _ => None,
    }
}

/// One line per phase for stderr.
pub fn describe(ph: Phase) -> String {
    match ph {
        Phase::Connecting => "waiting for fresh, valid rt/lowstate".into(),
        Phase::Gated { joint, error_rad } => format!(
            "start-up refused: joint {joint} is {:.1} deg from the crouch (more than \
             safety.startup_max_joint_error_deg); nothing is sent; move the robot into the \
             crouch",
            error_rad.to_degrees()
        ),
        Phase::Offering => "state fresh, posture within the crouch: offering it to dcmwalkd".into(),
        Phase::Running => "dcmwalkd answered: commanding rt/lowcmd".into(),
        Phase::Safe(c) => format!("safe state (damping, latched): {c:?}"),
    }
}
