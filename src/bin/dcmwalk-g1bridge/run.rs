//! The bridge loop (feature `dds`): lowstate → checks → sensor block (iceoryx2), command block
//! → lowcmd, damping on the period when needed; the typed end of the run. Not the daemon's
//! allocation-free tick: rustdds allocates per sample (docs/g1-bridge.md).
use crate::core::{Core, Phase, Reject, SafeCause, StateOut};
use crate::dds::Dds;
use crate::footforce::FootForce;
use crate::msg::{LowCmd, LOWCMD_CDR_BYTES};
use crate::setup::{Setup, EXIT_NO_ROBOT, EXIT_PEER};
use dcmwalk_ipc::lockstep::{open_node, termination_requested, Inbox, IpcNode, Outbox};
use dcmwalk_ipc::{CommandBlock, LinkError, SensorBlock, ServiceNames, WaitMode, Wrench};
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

/// The iceoryx2 side: the plant's end of the pair.
pub struct Link {
    pub sensor: Outbox<SensorBlock>,
    pub command: Inbox<CommandBlock>,
    pub node: IpcNode,
}

impl Link {
    pub fn open(instance: &str) -> Result<Self, dcmwalk_ipc::SetupError> {
        let names = ServiceNames::new(instance);
        let node = open_node("dcmwalk-g1bridge")?;
        Ok(Self {
            sensor: Outbox::open(&node, &names.sensor, &names.sensor_event)?,
            command: Inbox::open(&node, &names.command, &names.command_event)?,
            node,
        })
    }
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

pub struct Bridge {
    pub core: Core<29>,
    feet: FootForce<29, 35>,
    pub dds: Dds,
    pub link: Link,
    pub lat: Latency,
    t0: Instant,
    rx_ns: [u64; 64],
    phase_logged: Option<Phase>,
    rejects_logged: u64,
    buf: [u8; 4 + LOWCMD_CDR_BYTES],
    sensor: SensorBlock,
}

fn now_ns(t0: Instant) -> u64 {
    t0.elapsed().as_nanos() as u64
}

impl Bridge {
    pub fn new(setup: Setup, dds: Dds, link: Link) -> Self {
        Self {
            core: Core::new(setup.params),
            feet: setup.feet,
            dds,
            link,
            lat: Latency {
                us: Vec::with_capacity(1 << 20),
            },
            t0: Instant::now(),
            rx_ns: [0; 64],
            phase_logged: None,
            rejects_logged: 0,
            buf: [0; 4 + LOWCMD_CDR_BYTES],
            sensor: SensorBlock::default(),
        }
    }

    fn write(&mut self, mut cmd: LowCmd, seq: Option<u64>) {
        if cmd.seal_cdr(&mut self.buf).is_ok() && self.dds.write_cmd(&self.buf) {
            if let Some(seq) = seq {
                let t = now_ns(self.t0).saturating_sub(self.rx_ns[seq as usize % 64]);
                if self.lat.us.len() < self.lat.us.capacity() {
                    self.lat.us.push(t as f64 * 1e-3);
                }
            }
        }
    }

    fn on_states(&mut self) -> Result<(), LinkError> {
        while let Some(p) = self.dds.take_state() {
            let now = now_ns(self.t0);
            let out = self.core.on_state(&p, now);
            match out {
                Ok(StateOut::Hello) => self.publish(0)?,
                Ok(StateOut::Tick(seq)) => {
                    self.rx_ns[seq as usize % 64] = now;
                    self.publish(seq)?
                }
                Ok(StateOut::Hold) | Ok(StateOut::Safe) => {}
                Err(r) => self.log_reject(r),
            }
            self.log_phase();
        }
        Ok(())
    }

    fn publish(&mut self, seq: u64) -> Result<(), LinkError> {
        self.core.sensor(seq, &mut self.sensor);
        self.feet();
        self.link.sensor.send(&self.sensor, true)
    }

    /// The foot wrenches from `tau_est` (no foot F/T on the G1): `footforce.rs`.
    fn feet(&mut self) {
        let s = &mut self.sensor;
        let (q, tau) = (s.q.head::<29>(), s.tau_meas.head::<29>());
        let w = &s.imu_quat_w;
        let [x, y, z, qw] = w.xyzw;
        let quat = glam::DQuat::from_xyzw(x, y, z, qw).normalize();
        let est = self.feet.estimate(&q, &tau, quat);
        let (wr, wl) = (est[0].unwrap_or([0.0; 6]), est[1].unwrap_or([0.0; 6]));
        s.wrench_r_sole_w = Wrench { fm: wr };
        s.wrench_l_sole_w = Wrench { fm: wl };
        s.contact_r = u32::from(wr[2] > 0.0);
        s.contact_l = u32::from(wl[2] > 0.0);
    }

    fn log_reject(&mut self, r: Reject) {
        // The first few of each run on stderr; all of them counted in SUMMARY.
        self.rejects_logged += 1;
        if self.rejects_logged <= 5 {
            eprintln!("dcmwalk-g1bridge: lowstate dropped: {r:?}");
        }
    }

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

    /// The loop until the run ends.
    pub fn run(&mut self, max_s: Option<f64>) -> End {
        let s = self.core.p.safety;
        let mut cmd = CommandBlock::default();
        loop {
            if let Err(e) = self.on_states() {
                return End::Link(e);
            }
            let wait = self.link.command.wait_one(
                &self.link.node,
                &mut cmd,
                WaitMode::Listener,
                Duration::ZERO,
                Duration::from_micros(200),
            );
            let now = now_ns(self.t0);
            match wait {
                Ok(()) => {
                    if let Some(lc) = self.core.on_command(&cmd, now) {
                        let applied = cmd.flags == 0;
                        self.write(lc, applied.then_some(cmd.seq));
                    }
                }
                Err(LinkError::Timeout) => {}
                Err(LinkError::Terminated) => self.core.latch(SafeCause::Shutdown, now),
                Err(e) => return End::Link(e),
            }
            if termination_requested(&self.link.node) {
                self.core.latch(SafeCause::Shutdown, now);
            }
            if max_s.is_some_and(|m| now as f64 * 1e-9 > m) {
                self.core.latch(SafeCause::Shutdown, now);
            }
            if let Some(lc) = self.core.on_timer(now) {
                self.write(lc, None);
            }
            self.log_phase();
            if let Some(end) = self.end(now, &s) {
                return end;
            }
        }
    }

    fn end(&self, now: u64, s: &crate::config::SafetyConfig) -> Option<End> {
        let ms = |v: u64| v * 1_000_000;
        match self.core.phase {
            Phase::Connecting | Phase::Gated { .. } | Phase::Offering
                if now > ms(s.connect_timeout_ms) =>
            {
                Some(End::NoRobot)
            }
            Phase::Safe(SafeCause::Shutdown)
                if self
                    .core
                    .safe_since()
                    .is_some_and(|t| now.saturating_sub(t) > ms(s.shutdown_damping_ms)) =>
            {
                Some(End::Shutdown)
            }
            Phase::Running | Phase::Safe(_)
                if now.saturating_sub(self.core.last_state_ns()) > ms(s.robot_timeout_ms) =>
            {
                Some(End::RobotLost)
            }
            _ => None,
        }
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
