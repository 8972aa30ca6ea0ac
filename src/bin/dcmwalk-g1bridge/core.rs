//! The bridge's logic without DDS or iceoryx2 (unit-tested with made-up time): a lowstate in
//! → checks (CDR, CRC, advancing tick), start-up gate, the sensor block; a command block in →
//! freshness, limits, `rt/lowcmd`; every period → damping when the command is stale or the
//! state was lost. `run.rs` moves the bytes.
use crate::convert;
use crate::msg::{LowCmd, LowState};
use crate::params::Params;
use crate::wire::WireError;
use dcmwalk_ipc::{CommandBlock, SensorBlock, CMD_FLAG_HELLO, CMD_FLAG_SHUTDOWN};

/// Received states remembered for the freshness of the commands that answer them.
const RX_RING: usize = 64;

/// Where the bridge is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// No valid state yet, or not enough consecutive ones.
    Connecting,
    /// Valid states, the posture too far from the crouch: nothing is sent, nothing offered.
    Gated { joint: usize, error_rad: f64 },
    /// Posture and state fine: hellos offered to dcmwalkd, no lowcmd yet.
    Offering,
    /// dcmwalkd answered: the bridge sends a lowcmd every period from here on.
    Running,
    /// Damping, latched until the bridge restarts.
    Safe(SafeCause),
}

/// Why the bridge latched damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafeCause {
    /// No valid, advancing lowstate within `state_stale_ms`.
    StateLost,
    /// A joint above its velocity limit (the robot spec's).
    VelocityLimit { joint: usize, qd: f64 },
    /// The robot's `mode_machine` changed while running.
    ModeMachine { from: u8, to: u8 },
    /// A non-finite or unknown command from dcmwalkd.
    BadCommand { joint: usize },
    /// dcmwalkd's shutdown flag or a signal.
    Shutdown,
}

/// A lowstate that was dropped (and counted).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reject {
    Decode(WireError),
    Crc {
        carried: u32,
        computed: u32,
    },
    /// The tick did not advance (a repeated or old state).
    StaleTick {
        tick: u32,
        last: u32,
    },
}

/// What to do with an accepted state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateOut {
    /// Not yet offered (connecting or gated).
    Hold,
    /// Send the state as a hello (seq 0).
    Hello,
    /// Send the state as tick `seq`.
    Tick(u64),
    /// Latched safe: nothing to offer.
    Safe,
}

/// Counters for `SUMMARY`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    pub states_ok: u64,
    pub bad_crc: u64,
    pub bad_decode: u64,
    pub stale_ticks: u64,
    pub commands_applied: u64,
    /// Commands answering a state older than `command_stale_ms` (or not known), not applied.
    pub commands_stale: u64,
    /// Commands whose seq was not newer than the last applied.
    pub commands_old: u64,
    /// Damping lowcmds the bridge sent on its own (stale command, latched safe state).
    pub damping_sent: u64,
    /// Joint-commands whose feed-forward torque was clipped to the effort limit.
    pub tau_clipped: u64,
    pub lowcmd_sent: u64,
    /// Longest gap between two valid states after the first (ns).
    pub state_gap_max_ns: u64,
}

/// The bridge state machine.
pub struct Core<const NJ: usize> {
    pub p: Params<NJ>,
    pub phase: Phase,
    pub n: Counters,
    pub state: LowState,
    fresh_run: u32,
    last_tick: Option<u32>,
    tick0: u32,
    last_state_ns: u64,
    seq: u64,
    rx: [(u64, u64); RX_RING],
    last_cmd_seq: u64,
    last_fresh_cmd_ns: u64,
    last_lowcmd_ns: u64,
    safe_since_ns: u64,
    shutdown_ns: Option<u64>,
    /// Joints clipped in the last applied command (bit j), reported in the next sensor block.
    pub sat_mask: u32,
}

impl<const NJ: usize> Core<NJ> {
    pub fn new(p: Params<NJ>) -> Self {
        Self {
            p,
            phase: Phase::Connecting,
            n: Counters::default(),
            state: LowState::default(),
            fresh_run: 0,
            last_tick: None,
            tick0: 0,
            last_state_ns: 0,
            seq: 0,
            rx: [(0, 0); RX_RING],
            last_cmd_seq: 0,
            last_fresh_cmd_ns: 0,
            last_lowcmd_ns: 0,
            safe_since_ns: 0,
            shutdown_ns: None,
            sat_mask: 0,
        }
    }

    /// Checks a lowstate payload (CDR, CRC, tick) and advances the phase.
    pub fn on_state(&mut self, payload: &[u8], now_ns: u64) -> Result<StateOut, Reject> {
        let s = LowState::from_cdr(payload).map_err(|e| {
            self.n.bad_decode += 1;
            Reject::Decode(e)
        })?;
        let computed = s.compute_crc();
        if computed != s.crc {
            self.n.bad_crc += 1;
            return Err(Reject::Crc {
                carried: s.crc,
                computed,
            });
        }
        if let Some(last) = self.last_tick {
            if s.tick.wrapping_sub(last) == 0 || s.tick.wrapping_sub(last) > u32::MAX / 2 {
                self.n.stale_ticks += 1;
                return Err(Reject::StaleTick { tick: s.tick, last });
            }
        }
        self.n.states_ok += 1;
        let gap = now_ns.saturating_sub(self.last_state_ns);
        if self.last_tick.is_some() {
            self.n.state_gap_max_ns = self.n.state_gap_max_ns.max(gap);
        }
        let fresh = self.last_tick.is_some() && gap <= self.p.safety.state_stale_ms * 1_000_000;
        self.fresh_run = if fresh { self.fresh_run + 1 } else { 1 };
        let previous_mode = self.state.mode_machine;
        self.state = s;
        self.last_tick = Some(s.tick);
        self.last_state_ns = now_ns;
        Ok(self.advance(previous_mode, now_ns))
    }

    fn advance(&mut self, previous_mode: u8, now_ns: u64) -> StateOut {
        match self.phase {
            Phase::Connecting | Phase::Gated { .. } | Phase::Offering => {
                self.phase = self.gate();
                if self.phase == Phase::Offering {
                    self.tick0 = self.state.tick;
                    StateOut::Hello
                } else {
                    StateOut::Hold
                }
            }
            Phase::Running => {
                if let Some(cause) = self.state_fault(previous_mode) {
                    self.latch(cause, now_ns);
                    return StateOut::Safe;
                }
                self.seq += 1;
                self.rx[(self.seq as usize) % RX_RING] = (self.seq, now_ns);
                StateOut::Tick(self.seq)
            }
            Phase::Safe(_) => StateOut::Safe,
        }
    }

    /// The start-up gate: enough fresh states and every joint near the crouch. Once offering,
    /// only the posture is checked again (a late state then is the running rules' business:
    /// `state_stale_ms` latches damping once dcmwalkd answered).
    fn gate(&self) -> Phase {
        let offering = self.phase == Phase::Offering;
        if !offering && self.fresh_run < self.p.safety.startup_fresh_states {
            return Phase::Connecting;
        }
        let tol = self.p.safety.startup_max_joint_error_deg.to_radians();
        let (mut joint, mut worst) = (0, 0.0f64);
        for j in 0..NJ {
            let q = f64::from(self.state.motor_state[self.p.map.motor[j]].q);
            let e = (q - self.p.crouch_q[j]).abs();
            if e.is_nan() || e > worst {
                (joint, worst) = (j, e);
            }
        }
        if worst <= tol {
            Phase::Offering
        } else {
            Phase::Gated {
                joint,
                error_rad: worst,
            }
        }
    }

    fn state_fault(&self, previous_mode: u8) -> Option<SafeCause> {
        if self.state.mode_machine != previous_mode {
            return Some(SafeCause::ModeMachine {
                from: previous_mode,
                to: self.state.mode_machine,
            });
        }
        (0..NJ).find_map(|j| {
            let qd = f64::from(self.state.motor_state[self.p.map.motor[j]].dq);
            (qd.is_nan() || qd.abs() > self.p.velocity[j])
                .then_some(SafeCause::VelocityLimit { joint: j, qd })
        })
    }

    /// Latches damping (the first cause is kept).
    pub fn latch(&mut self, cause: SafeCause, now_ns: u64) {
        if !matches!(self.phase, Phase::Safe(_)) {
            self.phase = Phase::Safe(cause);
            self.safe_since_ns = now_ns;
        }
    }

    /// dcmwalkd's shutdown flag, a signal or the run's end: damping (latched), and the time of
    /// the first request is kept even when another cause latched damping before.
    pub fn request_shutdown(&mut self, now_ns: u64) {
        self.latch(SafeCause::Shutdown, now_ns);
        self.shutdown_ns.get_or_insert(now_ns);
    }

    /// Since when a shutdown was requested (ns), if it was.
    pub fn shutdown_since(&self) -> Option<u64> {
        self.shutdown_ns
    }

    /// Since when the bridge is safe (ns), if it is.
    pub fn safe_since(&self) -> Option<u64> {
        matches!(self.phase, Phase::Safe(_)).then_some(self.safe_since_ns)
    }

    /// The latest state as a sensor block (`seq` 0 for a hello).
    pub fn sensor(&self, seq: u64, out: &mut SensorBlock) {
        let t = f64::from(self.state.tick.wrapping_sub(self.tick0)) * self.p.tick_s;
        convert::sensor_block(&self.state, &self.p, seq, t, self.sat_mask, out);
    }

    /// A command block from dcmwalkd: the lowcmd to send now, if any.
    pub fn on_command(&mut self, c: &CommandBlock, now_ns: u64) -> Option<LowCmd> {
        if c.flags & CMD_FLAG_SHUTDOWN != 0 {
            self.request_shutdown(now_ns);
            return self.send(self.damping(), now_ns);
        }
        if c.flags & CMD_FLAG_HELLO != 0 {
            if self.phase == Phase::Offering {
                self.phase = Phase::Running;
                self.last_fresh_cmd_ns = now_ns;
            }
            return None;
        }
        if self.phase != Phase::Running {
            return None;
        }
        if c.seq <= self.last_cmd_seq {
            self.n.commands_old += 1;
            return None;
        }
        let (seq, t_rx) = self.rx[(c.seq as usize) % RX_RING];
        let stale_ns = self.p.safety.command_stale_ms * 1_000_000;
        if seq != c.seq || now_ns.saturating_sub(t_rx) > stale_ns {
            self.n.commands_stale += 1;
            return None;
        }
        self.last_cmd_seq = c.seq;
        match convert::lowcmd(c, &self.p) {
            Ok((cmd, clipped)) => {
                self.sat_mask = clipped;
                self.n.tau_clipped += u64::from(clipped.count_ones());
                self.n.commands_applied += 1;
                self.last_fresh_cmd_ns = now_ns;
                self.send(cmd, now_ns)
            }
            Err(joint) => {
                self.latch(SafeCause::BadCommand { joint }, now_ns);
                self.send(self.damping(), now_ns)
            }
        }
    }

    /// Every loop turn: damping when a period passed without a lowcmd and the command is stale,
    /// the state lost, or the bridge latched safe. Nothing before `Running`.
    pub fn on_timer(&mut self, now_ns: u64) -> Option<LowCmd> {
        let running = match self.phase {
            Phase::Running => true,
            Phase::Safe(_) => false,
            _ => return None,
        };
        if now_ns.saturating_sub(self.last_lowcmd_ns) < self.p.period_ns {
            return None;
        }
        let s = self.p.safety;
        if running && now_ns.saturating_sub(self.last_state_ns) > s.state_stale_ms * 1_000_000 {
            self.latch(SafeCause::StateLost, now_ns);
        }
        let stale = now_ns.saturating_sub(self.last_fresh_cmd_ns) > s.command_stale_ms * 1_000_000;
        if matches!(self.phase, Phase::Safe(_)) || stale {
            self.n.damping_sent += 1;
            return self.send(self.damping(), now_ns);
        }
        None
    }

    /// The bridge's safe command: kp 0, τ 0, kd `damping_kd` on every mapped motor.
    pub fn damping(&self) -> LowCmd {
        convert::damping(&self.p, self.p.safety.damping_kd)
    }

    fn send(&mut self, mut cmd: LowCmd, now_ns: u64) -> Option<LowCmd> {
        cmd.mode_pr = self.p.mode_pr;
        cmd.mode_machine = self.state.mode_machine;
        cmd.crc = cmd.compute_crc();
        self.last_lowcmd_ns = now_ns;
        self.n.lowcmd_sent += 1;
        Some(cmd)
    }

    /// When the state that tick `seq` carried was received (ns), while it is remembered.
    pub fn rx_ns(&self, seq: u64) -> Option<u64> {
        let (s, t) = self.rx[(seq as usize) % RX_RING];
        (s == seq && seq > 0).then_some(t)
    }

    /// Time of the last valid state (ns).
    pub fn last_state_ns(&self) -> u64 {
        self.last_state_ns
    }
}
