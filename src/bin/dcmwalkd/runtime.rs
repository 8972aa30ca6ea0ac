//! The one real-time loop of the daemon: a [`Pacer`] (lockstep: wait for each sample and
//! answer it; free-running: absolute-deadline periods, the newest sample) hands samples to
//! [`Runtime::tick`] (supervisor → [`StateSource::state`] → `Controller::tick` → command → telemetry);
//! the loop ends with a typed [`Exit`] and [`Runtime::stop`] sends the final safe command.
//!
//! The loop (waits, ticks, sends, telemetry) runs with the slab allocator enabled
//! (`rtalloc`): iceoryx2's one small allocation per publish comes from a fixed slab, so the
//! whole loop makes no heap allocation; the counts are reported (`SUMMARY`, `SNAPSHOT`).
use crate::config::{Config, LoopMode};
use crate::rt;
use crate::rtalloc;
use crate::state_source::{planned_sole_heights, StateSource};
use crate::stats::Live;
use crate::supervisor::{check_outcome, check_sensor_with, Fault, SafetyConfig};
use crate::telemetry::{Event, Record, Sinks};
use dcmwalk::controller::{Controller, TickReport};
use dcmwalk::plan::replan::{Refusal, SteerState, StepCommand, StepMode, MAX_COMMAND_STEPS};
use dcmwalk::plan::Support;
use dcmwalk::plan::{Footstep, Side};
use dcmwalk_ipc::lockstep::{Inbox, Outbox};
use dcmwalk_ipc::{
    CommandBlock, ControllerPort, JointVector, LinkError, SensorBlock, StepCommandBlock,
    TelemetryBlock, Vec3, Wrench, MODE_DAMPING, MODE_TORQUE, SENSOR_FLAG_HELLO,
    SENSOR_FLAG_SHUTDOWN, STAB_DCM_INTEGRAL_SATURATED, STAB_EARLY_TOUCHDOWN, STAB_VRP_HELD,
    STEER_APPLIED, STEER_NONE, STEER_PENDING, STEER_REFUSED, STEPS_MAX, STEP_COMMAND_VERSION,
    STEP_MODE_APPEND, STEP_MODE_OVERRIDE, STEP_MODE_STOP, STEP_MODE_VELOCITY, STEP_SIDE_LEFT,
    STEP_SIDE_RIGHT, SUPPORT_BOTH, SUPPORT_LEFT, SUPPORT_RIGHT,
};
use std::sync::Arc;

pub use crate::pacer::*;

/// The safe state: once a fault latches, joint damping for `safe_damping_ms` of plant time
/// (`t_sim`; a sample without a finite `t_sim` counts one `period_us`), then zero torque.
#[derive(Clone, Copy, Debug, Default)]
pub struct Safe {
    pub fault: Option<Fault>,
    /// Plant time of the faulty tick (s).
    t_fault: f64,
    /// Plant time since the fault (s).
    elapsed_s: f64,
    started: bool,
}

impl Safe {
    /// Latches `f` (the first fault wins) at plant time `t_sim` (`t_prev` + `period_s` when
    /// `t_sim` is not finite).
    pub fn latch(&mut self, f: Fault, t_sim: f64, t_prev: f64, period_s: f64) {
        if self.fault.is_none() {
            self.fault = Some(f);
            self.t_fault = if t_sim.is_finite() {
                t_sim
            } else {
                t_prev + period_s
            };
            self.elapsed_s = 0.0;
            self.started = false;
        }
    }

    /// The safe command of an `NJ`-joint robot answering `seq` at plant time `t_sim`.
    pub fn command<const NJ: usize>(
        &mut self,
        seq: u64,
        t_sim: f64,
        period_s: f64,
        cfg: &SafetyConfig,
        status: u32,
    ) -> CommandBlock {
        if !self.started {
            self.started = true;
        } else if t_sim.is_finite() && t_sim >= self.t_fault {
            self.elapsed_s = t_sim - self.t_fault;
        } else {
            self.elapsed_s += period_s;
        }
        // 1 ns of slack: plant times are sums of binary fractions of the step.
        let damping = self.elapsed_s + 1e-9 < cfg.safe_damping_ms as f64 * 1e-3;
        CommandBlock {
            seq,
            mode: MODE_DAMPING,
            status,
            n_joints: NJ as u32,
            kd: JointVector::from_head(&[if damping { cfg.safe_damping } else { 0.0 }; NJ]),
            ..CommandBlock::default()
        }
    }
}

/// The steering fields of the telemetry (the rest at their defaults).
pub(crate) fn steer_fields(st: &dcmwalk::plan::replan::SteerStatus) -> TelemetryBlock {
    let (state, reason, index) = match st.state {
        SteerState::None => (STEER_NONE, 0, 0),
        SteerState::Pending => (STEER_PENDING, 0, 0),
        SteerState::Applied => (STEER_APPLIED, 0, 0),
        SteerState::Refused { reason, index } => (STEER_REFUSED, reason.code(), index as u32),
    };
    TelemetryBlock {
        steer_seq: st.seq,
        steer_state: state,
        steer_reason: reason,
        steer_index: index,
        step_started: st.started as u32,
        step_completed: st.completed as u32,
        steps_planned: st.planned as u32,
        landing_w: v3(&st.landing_w),
        ..TelemetryBlock::default()
    }
}

/// The `STAB_*` bits of a tick's report.
pub(crate) fn stabilizer_bits<const NJ: usize>(r: &TickReport<NJ>) -> u32 {
    let bit = |on: bool, b: u32| if on { b } else { 0 };
    bit(r.vrp_held, STAB_VRP_HELD)
        | bit(r.dcm_integral_saturated, STAB_DCM_INTEGRAL_SATURATED)
        | bit(r.early_touchdown, STAB_EARLY_TOUCHDOWN)
}

fn support_code(s: Support) -> u32 {
    match s {
        Support::Both => SUPPORT_BOTH,
        Support::Left => SUPPORT_LEFT,
        Support::Right => SUPPORT_RIGHT,
    }
}

fn v3(v: &nalgebra::Vector3<f64>) -> Vec3 {
    Vec3 { v: [v.x, v.y, v.z] }
}

fn w6(v: &nalgebra::Vector6<f64>) -> Wrench {
    Wrench {
        fm: [v[0], v[1], v[2], v[3], v[4], v[5]],
    }
}

/// The library command of a `StepCommandBlock`, or the wire-level refusal (version, mode,
/// count, side code) with the footstep (1-based) it names. No allocation.
pub fn step_command(b: &StepCommandBlock) -> Result<StepCommand, (Refusal, usize)> {
    if b.version != STEP_COMMAND_VERSION {
        return Err((Refusal::Version, 0));
    }
    let mode = match b.mode {
        STEP_MODE_APPEND => StepMode::Append,
        STEP_MODE_OVERRIDE => StepMode::Override,
        STEP_MODE_STOP => StepMode::Stop,
        STEP_MODE_VELOCITY => StepMode::Velocity {
            v_x: b.v_x,
            v_y: b.v_y,
            yaw_rate: b.yaw_rate,
        },
        _ => return Err((Refusal::Mode, 0)),
    };
    let n = b.n_steps as usize;
    if n > STEPS_MAX || n > MAX_COMMAND_STEPS {
        return Err((Refusal::Count, 0));
    }
    let mut cmd = StepCommand::new(b.seq, mode);
    for i in 0..n {
        let side = match b.side.v[i] {
            STEP_SIDE_LEFT => Side::Left,
            STEP_SIDE_RIGHT => Side::Right,
            _ => return Err((Refusal::Side, i + 1)),
        };
        cmd.push(Footstep {
            side,
            r_sole_w: nalgebra::Vector3::new(b.x.v[i], b.y.v[i], b.z.v[i]),
            yaw: b.yaw.v[i],
        });
        cmd.t_step[i] = b.t_step.v[i];
        cmd.t_ds[i] = b.t_ds.v[i];
        cmd.swing_height[i] = b.swing_height.v[i];
    }
    Ok(cmd)
}

/// Everything the loop owns, for an `NJ`-joint model (`NV = NJ + 6`).
pub struct Runtime<const NJ: usize, const NV: usize> {
    pub cfg: Config,
    pub port: ControllerPort,
    pub telemetry: Outbox<TelemetryBlock>,
    /// Step commands (`dcmwalk/<instance>/steps`), polled each tick; `None`: not opened.
    pub steps: Option<Inbox<StepCommandBlock>>,
    pub controller: Controller<NJ, NV>,
    /// Where the tick's state comes from (ground truth or the estimator).
    pub state_source: StateSource<NJ>,
    pub sinks: Sinks<NJ>,
    pub safe: Safe,
    pub live: Arc<Live>,
    pub first_fault_seq: u64,
    pub last_seq: Option<u64>,
    pub lower: [f64; NJ],
    pub upper: [f64; NJ],
    /// Plant time of the hand-over (the hello sample): plan time = `t_sim − t_handover`.
    pub t_handover: f64,
    /// Receipt time of the previous sample (or of the handshake answer).
    last_rx_ns: u64,
    last_t_sim: f64,
    heap0: u64,
    slab0: u64,
}

impl<const NJ: usize, const NV: usize> Runtime<NJ, NV> {
    /// Assembles the loop's state (setup; the handshake is done, `t_handover` from its sample).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cfg: Config,
        port: ControllerPort,
        telemetry: Outbox<TelemetryBlock>,
        controller: Controller<NJ, NV>,
        state_source: StateSource<NJ>,
        sinks: Sinks<NJ>,
        live: Arc<Live>,
        limits: ([f64; NJ], [f64; NJ]),
        t_handover: f64,
    ) -> Self {
        Self {
            cfg,
            port,
            telemetry,
            steps: None,
            controller,
            state_source,
            sinks,
            safe: Safe::default(),
            live,
            first_fault_seq: 0,
            last_seq: None,
            lower: limits.0,
            upper: limits.1,
            t_handover,
            last_rx_ns: rt::now_ns(),
            last_t_sim: t_handover,
            heap0: 0,
            slab0: 0,
        }
    }

    fn period_s(&self) -> f64 {
        self.cfg.loop_.period_us as f64 * 1e-6
    }

    /// One tick for sample `s` (already received): supervisor, controller, command, telemetry.
    /// No allocation, no I/O, no lock, no panic path.
    fn tick(&mut self, s: &SensorBlock, t_rx_ns: u64, wake_ns: u64) -> Result<(), LinkError> {
        if let Some(f) = self.compute(s) {
            self.latch(s, f);
        }
        let cmd = self.command(s);
        let compute_ns = rt::now_ns().saturating_sub(t_rx_ns);
        let cmd = CommandBlock { compute_ns, ..cmd };
        self.port.send_command(&cmd)?;
        self.count(s, compute_ns, wake_ns);
        self.publish(s, &cmd, compute_ns, wake_ns);
        Ok(())
    }

    /// The supervisor's check of `s`, then (nominal so far) steering, the state and the
    /// controller's tick with its outcome check: the fault of this tick, if any.
    fn compute(&mut self, s: &SensorBlock) -> Option<Fault> {
        let cfg = &self.cfg;
        let allow_gaps = cfg.loop_.mode == LoopMode::FreeRunning;
        let base = self.state_source.base_source();
        let (lower, upper) = (&self.lower, &self.upper);
        if let Err(f) = check_sensor_with(
            s,
            self.last_seq,
            allow_gaps,
            lower,
            upper,
            &cfg.safety,
            base,
        ) {
            return Some(f);
        }
        if self.safe.fault.is_some() {
            return None;
        }
        let t = s.t_sim - self.t_handover;
        self.poll_steering(t);
        let (support, sole_z) = self.plan_context();
        // The measured normal forces, for the landing rule (`control.gains.landing`).
        let (f_r, f_l) = (s.wrench_r_sole_w.fm[2], s.wrench_l_sole_w.fm[2]);
        self.controller.set_foot_forces(f_r, f_l);
        let model = self.controller.model();
        let state = match self
            .state_source
            .state(model, s, support, sole_z, &self.cfg.safety)
        {
            Ok(x) => x,
            Err(f) => return Some(f),
        };
        match self.controller.tick(t, &state) {
            Ok(()) => {
                let r = self.controller.report();
                check_outcome(r.r_com_w.z, r.r_dcm_des_w.z, &self.cfg.safety).err()
            }
            Err(e) => Some(Fault::Controller(e)),
        }
    }

    /// Step commands pending on the service (at most its buffer per tick), at plan time `t`.
    fn poll_steering(&mut self, t: f64) {
        let Some(inbox) = &self.steps else { return };
        let mut b = StepCommandBlock::default();
        for _ in 0..dcmwalk_ipc::SUBSCRIBER_BUFFER {
            match inbox.take_one(&mut b) {
                Ok(true) => match step_command(&b) {
                    Ok(cmd) => self.controller.steer(t, &cmd),
                    Err((reason, index)) => self.controller.steer_refuse(b.seq, reason, index),
                },
                _ => break,
            }
        }
    }

    /// The plan's support phase and tread heights (right, left) for the state source, from the
    /// last report: after a re-plan, the new plan and the footstep index within it.
    fn plan_context(&self) -> (Support, [Option<f64>; 2]) {
        let c = &self.controller;
        let sole_z = planned_sole_heights(c.plan(), c.plan_step());
        (c.report().support, sole_z)
    }

    /// Latches the first fault (the safe state) and hands every fault to the logger.
    fn latch(&mut self, s: &SensorBlock, f: Fault) {
        if self.safe.fault.is_none() {
            self.safe
                .latch(f, s.t_sim, self.last_t_sim, self.period_s());
            self.first_fault_seq = s.seq;
            Live::set(&self.live.status, f.code() as u64);
        }
        self.sinks.event(Event::Fault {
            seq: s.seq,
            fault: f,
        });
    }

    /// The command answering `s`: the controller's torques, or the safe command.
    fn command(&mut self, s: &SensorBlock) -> CommandBlock {
        match self.safe.fault {
            None => CommandBlock {
                seq: s.seq,
                mode: MODE_TORQUE,
                n_joints: NJ as u32,
                tau: JointVector::from_head(&self.controller.report().tau.into()),
                ..CommandBlock::default()
            },
            Some(f) => {
                Live::add(&self.live.faulted_ticks, 1);
                let period_s = self.period_s();
                self.safe
                    .command::<NJ>(s.seq, s.t_sim, period_s, &self.cfg.safety, f.code())
            }
        }
    }

    /// The live counters after the answer: last seq and plant time, ticks, timings, overruns.
    fn count(&mut self, s: &SensorBlock, compute_ns: u64, wake_ns: u64) {
        let live = &*self.live;
        if self.last_seq.is_none_or(|l| s.seq > l) {
            self.last_seq = Some(s.seq);
            Live::set(&live.last_seq, s.seq);
        }
        if s.t_sim.is_finite() {
            self.last_t_sim = s.t_sim;
        }
        Live::add(&live.ticks, 1);
        live.compute.record(compute_ns);
        live.wake.record(wake_ns);
        if compute_ns > self.cfg.loop_.period_us * 1000 {
            Live::add(&live.overruns, 1);
            self.sinks.event(Event::Overrun {
                seq: s.seq,
                compute_ns,
            });
        }
    }

    /// The tick's telemetry: the iceoryx2 block (best effort) and the record for the writer.
    fn publish(&mut self, s: &SensorBlock, cmd: &CommandBlock, compute_ns: u64, wake_ns: u64) {
        let misses = Live::get(&self.live.misses);
        let gap_max_ns = Live::get(&self.live.gap_max_ns);
        let r = self.controller.report();
        let nan = f64::NAN;
        let tel = TelemetryBlock {
            seq: s.seq,
            t: s.t_sim,
            status: cmd.status,
            support: support_code(r.support),
            step: r.step as u32,
            mode: cmd.mode,
            r_dcm_w: v3(&r.r_dcm_w),
            r_dcm_des_w: v3(&r.r_dcm_des_w),
            r_vrp_des_w: v3(&r.r_vrp_des_w),
            r_vrp_ref_w: v3(&r.r_vrp_ref_w),
            r_com_w: v3(&r.r_com_w),
            wrench_r_sole_w: w6(&r.f_right_w),
            wrench_l_sole_w: w6(&r.f_left_w),
            cop_margin_r: r.foot_right.cop_margin_m.unwrap_or(nan),
            cop_margin_l: r.foot_left.cop_margin_m.unwrap_or(nan),
            friction_r: r.foot_right.friction_usage.unwrap_or(nan),
            friction_l: r.foot_left.friction_usage.unwrap_or(nan),
            compute_ns,
            base_residual: w6(&r.base_residual),
            misses,
            gap_max_ns,
            stabilizer: stabilizer_bits(r),
            n_joints: NJ as u32,
            dcm_integral_w: v3(&r.dcm_integral_w),
            ..steer_fields(self.controller.steering())
        };
        self.sinks.record(Record {
            seq: s.seq,
            t_sim: s.t_sim,
            status: cmd.status,
            mode: cmd.mode,
            compute_ns,
            wake_ns,
            misses,
            gap_max_ns,
            report: *r,
            base: self.state_source.record(s),
            r_base_w: s.gt_r_base_w.v,
            quat_base_w: s.gt_quat_base_w.xyzw,
            q: s.q.head(),
            steer: *self.controller.steering(),
        });
        // Telemetry is best effort: a failed publish is not a link failure of the pair.
        let _ = self.telemetry.send(&tel, false);
    }

    fn done(&self) -> bool {
        self.cfg.loop_.max_ticks > 0 && Live::get(&self.live.ticks) >= self.cfg.loop_.max_ticks
    }

    /// Stall accounting of a sample received at `t_rx_ns`: the gap since the previous one
    /// (lockstep: since the handshake answer for the first), its missed periods, the longest.
    fn account_gap(&mut self, t_rx_ns: u64) {
        let gap = t_rx_ns.saturating_sub(self.last_rx_ns);
        self.last_rx_ns = t_rx_ns;
        let live = &*self.live;
        let missed = missed_periods(gap, self.cfg.loop_.period_us * 1000);
        if missed > 0 {
            Live::add(&live.misses, missed);
        }
        if gap > Live::get(&live.gap_max_ns) {
            Live::set(&live.gap_max_ns, gap);
        }
    }

    /// The loop, until an [`Exit`]. The slab allocator serves the thread's small allocations
    /// and the heap/slab counts go to `live` at the end.
    pub fn run(&mut self, pacer: &mut Pacer) -> Exit {
        let (heap0, slab0) = (rtalloc::heap_count(), rtalloc::slab_count());
        (self.heap0, self.slab0) = (heap0, slab0);
        rtalloc::enter_rt();
        rtalloc::arm();
        self.last_rx_ns = rt::now_ns();
        let exit = self.run_inner(pacer);
        rtalloc::disarm();
        rtalloc::leave_rt();
        Live::set(&self.live.heap_in_loop, rtalloc::heap_count() - heap0);
        Live::set(&self.live.slab_in_loop, rtalloc::slab_count() - slab0);
        Live::set(&self.live.interrupts, self.port.interrupts());
        exit
    }

    fn run_inner(&mut self, pacer: &mut Pacer) -> Exit {
        let mut s = SensorBlock::default();
        let mut k: u32 = 0;
        loop {
            if self.done() {
                return Exit::MaxTicks;
            }
            let (t_rx_ns, wake_ns) = match pacer.next(&self.port, &mut s, &self.live.overruns) {
                Next::Exit(e) => return e,
                Next::Idle => continue,
                Next::Sample { t_rx_ns, wake_ns } => (t_rx_ns, wake_ns),
            };
            if s.flags & SENSOR_FLAG_SHUTDOWN != 0 {
                return Exit::PlantShutdown;
            }
            if s.flags & SENSOR_FLAG_HELLO != 0 {
                // The plant repeats its hello until it sees our answer: answer each.
                if let Err(e) = self.port.answer_hello() {
                    return Exit::Link(e);
                }
                self.last_rx_ns = t_rx_ns;
                continue;
            }
            self.account_gap(t_rx_ns);
            if let Err(e) = self.tick(&s, t_rx_ns, wake_ns) {
                return Exit::Link(e);
            }
            k = k.wrapping_add(1);
            if k.is_multiple_of(64) {
                Live::set(&self.live.interrupts, self.port.interrupts());
                Live::set(
                    &self.live.heap_in_loop,
                    rtalloc::heap_count().saturating_sub(self.heap0),
                );
                Live::set(
                    &self.live.slab_in_loop,
                    rtalloc::slab_count().saturating_sub(self.slab0),
                );
            }
        }
    }

    /// After the loop: one last safe command (damping), answering the pending sample if there
    /// is one, else the next seq; then the shutdown notice unless the plant already stopped.
    pub fn stop(&mut self, exit: Exit) {
        if exit == Exit::PlantShutdown {
            return;
        }
        let mut seq = self.last_seq.map_or(1, |l| l + 1);
        let mut s = SensorBlock::default();
        if let Ok(true) = self.port.poll_latest_sensor(&mut s) {
            if s.flags & (SENSOR_FLAG_HELLO | SENSOR_FLAG_SHUTDOWN) == 0 {
                seq = s.seq;
            }
        }
        if exit == Exit::PlantMissing && self.safe.fault.is_none() {
            self.safe.fault = Some(Fault::PlantMissing);
            self.first_fault_seq = seq;
        }
        let status = self.safe.fault.map_or(0, |f| f.code());
        let mut safe = Safe::default();
        safe.latch(Fault::PlantMissing, 0.0, 0.0, 0.0);
        let period_s = self.period_s();
        let _ = self.port.send_command(&safe.command::<NJ>(
            seq,
            0.0,
            period_s,
            &self.cfg.safety,
            status,
        ));
        let _ = self.port.send_shutdown(seq);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(ms: u64) -> SafetyConfig {
        SafetyConfig {
            safe_damping: 0.05,
            safe_damping_ms: ms,
            ..crate::config::Config::default().safety
        }
    }

    /// Damping lasts `safe_damping_ms` of plant time whatever the tick period: 1 ms ticks
    /// damp 30 ticks, 0.5 ms ticks 60, 2 ms ticks 15 (the tick-count rule gave 30 each).
    #[test]
    fn safe_damping_lasts_its_time_not_a_tick_count() {
        for (dt, damped) in [(1e-3, 30), (0.5e-3, 60), (2e-3, 15)] {
            let mut safe = Safe::default();
            let t0 = 1.234;
            safe.latch(Fault::PlantMissing, t0, t0 - dt, dt);
            let n = (0..200)
                .map(|k| safe.command::<20>(k, t0 + k as f64 * dt, dt, &cfg(30), 10))
                .take_while(|c| c.kd.v[0] > 0.0)
                .count();
            assert_eq!(n, damped, "dt {dt}");
        }
    }

    /// A non-finite plant time counts one period per tick.
    #[test]
    fn safe_damping_without_plant_time_counts_periods() {
        let mut safe = Safe::default();
        safe.latch(Fault::PlantMissing, f64::NAN, 0.0, 1e-3);
        let n = (0..100)
            .map(|k| safe.command::<29>(k, f64::NAN, 1e-3, &cfg(20), 1))
            .take_while(|c| c.kd.v[0] > 0.0 && c.kd.v[28] > 0.0 && c.kd.v[29] == 0.0)
            .count();
        assert_eq!(n, 20);
    }

    /// The library's refusal codes are the wire's `STEP_REFUSED_*` constants.
    #[test]
    fn refusal_codes_are_the_wire_constants() {
        use dcmwalk_ipc::*;
        let pairs = [
            (Refusal::Version, STEP_REFUSED_VERSION),
            (Refusal::Seq, STEP_REFUSED_SEQ),
            (Refusal::Mode, STEP_REFUSED_MODE),
            (Refusal::Count, STEP_REFUSED_COUNT),
            (Refusal::NonFinite, STEP_REFUSED_NON_FINITE),
            (Refusal::Side, STEP_REFUSED_SIDE),
            (Refusal::Length, STEP_REFUSED_LENGTH),
            (Refusal::Width, STEP_REFUSED_WIDTH),
            (Refusal::Height, STEP_REFUSED_HEIGHT),
            (Refusal::Yaw, STEP_REFUSED_YAW),
            (Refusal::Overlap, STEP_REFUSED_OVERLAP),
            (Refusal::Reach, STEP_REFUSED_REACH),
            (Refusal::Timing, STEP_REFUSED_TIMING),
            (Refusal::SwingHeight, STEP_REFUSED_SWING_HEIGHT),
            (Refusal::Capacity, STEP_REFUSED_CAPACITY),
            (Refusal::Plan, STEP_REFUSED_PLAN),
            (Refusal::Velocity, STEP_REFUSED_VELOCITY),
        ];
        for (r, c) in pairs {
            assert_eq!(r.code(), c, "{r:?}");
        }
    }

    /// Wire-level refusals (version, mode, count, side code) and a faithful conversion.
    #[test]
    fn step_blocks_convert_or_are_refused() {
        let mut b = StepCommandBlock {
            seq: 3,
            mode: STEP_MODE_OVERRIDE,
            n_steps: 2,
            ..StepCommandBlock::default()
        };
        b.side.v[..2].copy_from_slice(&[STEP_SIDE_RIGHT, STEP_SIDE_LEFT]);
        b.x.v[1] = 0.25;
        b.yaw.v[1] = 0.1;
        b.t_step.v[1] = 0.6;
        let c = step_command(&b).unwrap();
        assert_eq!((c.seq, c.mode, c.n), (3, StepMode::Override, 2));
        assert_eq!(c.footsteps[0].side, Side::Right);
        assert_eq!((c.footsteps[1].r_sole_w.x, c.footsteps[1].yaw), (0.25, 0.1));
        assert_eq!(c.t_step[1], 0.6);
        assert!(c.t_ds[1].is_nan(), "NaN = default passes through");
        let bad = |f: &dyn Fn(&mut StepCommandBlock)| {
            let mut x = b;
            f(&mut x);
            step_command(&x).err()
        };
        assert_eq!(bad(&|x| x.version = 0), Some((Refusal::Version, 0)));
        assert_eq!(bad(&|x| x.mode = 9), Some((Refusal::Mode, 0)));
        assert_eq!(bad(&|x| x.n_steps = 17), Some((Refusal::Count, 0)));
        assert_eq!(bad(&|x| x.side.v[1] = 0), Some((Refusal::Side, 2)));
        let v = StepCommandBlock {
            mode: STEP_MODE_VELOCITY,
            v_x: 0.1,
            ..StepCommandBlock::default()
        };
        assert!(matches!(
            step_command(&v).unwrap().mode,
            StepMode::Velocity { v_x, .. } if v_x == 0.1
        ));
    }

    /// Each report flag sets its own `STAB_*` bit of the telemetry.
    #[test]
    fn stabilizer_flags_map_to_their_bits() {
        let mut r = TickReport::<20>::default();
        assert_eq!(stabilizer_bits(&r), 0);
        r.vrp_held = true;
        assert_eq!(stabilizer_bits(&r), STAB_VRP_HELD);
        r.early_touchdown = true;
        assert_eq!(stabilizer_bits(&r), STAB_VRP_HELD | STAB_EARLY_TOUCHDOWN);
        r = TickReport::default();
        r.dcm_integral_saturated = true;
        assert_eq!(stabilizer_bits(&r), STAB_DCM_INTEGRAL_SATURATED);
        assert_eq!(
            STAB_VRP_HELD | STAB_DCM_INTEGRAL_SATURATED | STAB_EARLY_TOUCHDOWN,
            7
        );
    }

    #[test]
    fn missed_periods_of_a_gap() {
        assert_eq!(missed_periods(0, 1_000_000), 0);
        assert_eq!(missed_periods(1_000_000, 1_000_000), 0);
        assert_eq!(missed_periods(1_000_001, 1_000_000), 1);
        assert_eq!(missed_periods(50_000_000, 1_000_000), 49);
        assert_eq!(missed_periods(50_000_000, 500_000), 99);
    }

    #[test]
    fn exit_codes_are_the_documented_ones() {
        assert_eq!(Exit::MaxTicks.code(), 0);
        assert_eq!(Exit::PlantShutdown.code(), 0);
        assert_eq!(Exit::Signal.code(), 0);
        assert_eq!(Exit::PlantMissing.code(), 3);
        assert_eq!(Exit::Link(LinkError::Send).code(), 3);
        assert_eq!(Exit::Link(LinkError::Wait).name(), "link_error");
    }
}
