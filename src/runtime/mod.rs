//! The controller's runtime: everything between a sensor sample and its command, for any host
//! (the daemon over iceoryx2, a bridge to another transport, a binding). Per sample, one
//! [`Runtime::step`]: the supervisor's checks of the sample ([`supervisor`], faults and their
//! codes), at most one step command ([`steps`]), the state ([`state_source`]: ground truth or
//! the estimator), the controller's tick and the check of its outcome, the command (torques, or
//! the safe state's damping, [`safe`]) and the tick's record ([`record`], what the telemetry
//! takes). `step` makes no allocation, no I/O, takes no lock and has no panic path; setup
//! ([`Runtime::new`]) allocates and fails with a typed error.
//!
//! The host paces the loop, converts its transport's blocks to [`Sensors`] and from
//! [`Command`] / [`TickRecord`], offers the step commands it receives
//! ([`Runtime::offer_step`]) and writes the records (docs/architecture.md "The runtime").

pub mod record;
pub mod safe;
pub mod sensors;
pub mod state_source;
pub mod steps;
pub mod supervisor;

pub use record::{BaseRecord, TickRecord};
pub use safe::Safe;
pub use sensors::{BaseTruth, Command, CommandMode, Sensors};
pub use state_source::{planned_sole_heights, EstimatorKind, StateSource, StateSourceError};
pub use steps::{StepInput, StepQueue, STEP_QUEUE};
pub use supervisor::{check_outcome, check_sensors, BaseSource, Fault, SafetyConfig};

use crate::controller::{Controller, ControllerConfig};
use crate::estimate::EstimatorConfig;
use crate::plan::Support;
use crate::rbd::RobotState;
use crate::robot::RobotSpec;

/// What the runtime needs besides the controller's configuration (setup).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuntimeConfig {
    /// The supervisor's bounds and the safe state.
    pub safety: SafetyConfig,
    /// The host's tick period (s): the safe state's clock for a sample without a finite `t_sim`.
    pub period_s: f64,
    /// A skipped `seq` is no fault (a free-running host: the newest sample each period); a
    /// repeated or older one always is.
    pub allow_seq_gaps: bool,
    /// The state source and the estimator's parameters.
    pub estimator: EstimatorKind,
    pub estimator_config: EstimatorConfig,
}

/// A runtime that cannot start.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error(transparent)]
    StateSource(#[from] StateSourceError),
    #[error("controller setup: {0}")]
    Controller(#[from] crate::controller::SetupError),
}

/// The runtime of an `NJ`-joint robot (`NV = NJ + 6`): controller, state source, supervisor
/// state, waiting step commands, the last command and record.
pub struct Runtime<const NJ: usize, const NV: usize> {
    controller: Controller<NJ, NV>,
    state_source: StateSource<NJ>,
    cfg: RuntimeConfig,
    lower: [f64; NJ],
    upper: [f64; NJ],
    /// Plant time of the hand-over sample: plan time = `t_sim − t_handover`.
    t_handover: f64,
    /// The state the controller was set up on (the hand-over sample's).
    state0: RobotState<NJ>,
    safe: Safe,
    first_fault_seq: u64,
    last_seq: Option<u64>,
    last_t_sim: f64,
    steps: StepQueue,
    /// Steps done.
    ticks: u64,
    /// The fault of the last step, if any (also after one has latched).
    tick_fault: Option<Fault>,
    command: Command<NJ>,
    record: TickRecord<NJ>,
}

impl<const NJ: usize, const NV: usize> Runtime<NJ, NV> {
    /// Setup for the robot of `spec` from the hand-over sample `hello` (the robot standing on
    /// both soles): the state source (the estimator on the spec's feet), its state of `hello`,
    /// the controller set up on it (the walk planned from there; plan time 0 at `hello.t_sim`),
    /// the supervisor's joint limits the spec's. Allocates.
    pub fn new(
        spec: &RobotSpec<NJ>,
        controller: ControllerConfig,
        cfg: RuntimeConfig,
        hello: &Sensors<NJ>,
    ) -> Result<Self, SetupError> {
        let model = spec.model();
        let [r, l] = &spec.feet().names;
        let feet = [r.as_str(), l.as_str()];
        let mut state_source = StateSource::new(cfg.estimator, &cfg.estimator_config, model, feet)?;
        let state0 = state_source.initial(model, hello)?;
        let (lower, upper) = (spec.limits().lower, spec.limits().upper);
        let controller = Controller::new(spec, controller, &state0)?;
        Ok(Self {
            controller,
            state_source,
            cfg,
            lower,
            upper,
            t_handover: hello.t_sim,
            state0,
            safe: Safe::default(),
            first_fault_seq: 0,
            last_seq: None,
            last_t_sim: hello.t_sim,
            steps: StepQueue::default(),
            ticks: 0,
            tick_fault: None,
            command: Command::default(),
            record: TickRecord::default(),
        })
    }

    /// One tick for sample `s`: the supervisor, then (nominal so far) one step command, the
    /// state, the controller and the check of its outcome; a fault latches the safe state in
    /// this tick. Returns the command answering `s`; [`Self::record`] is the tick's record.
    /// No allocation, no I/O, no lock, no panic path.
    pub fn step(&mut self, s: &Sensors<NJ>) -> &Command<NJ> {
        self.tick_fault = self.compute(s);
        if let Some(f) = self.tick_fault {
            if self.safe.fault.is_none() {
                self.safe
                    .latch(f, s.t_sim, self.last_t_sim, self.cfg.period_s);
                self.first_fault_seq = s.seq;
            }
        }
        self.command = match self.safe.fault {
            None => Command {
                seq: s.seq,
                mode: CommandMode::Torque,
                status: 0,
                tau: self.controller.report().tau.into(),
                kd: [0.0; NJ],
            },
            Some(f) => {
                let period_s = self.cfg.period_s;
                self.safe
                    .command(s.seq, s.t_sim, period_s, &self.cfg.safety, f.code())
            }
        };
        if self.last_seq.is_none_or(|l| s.seq > l) {
            self.last_seq = Some(s.seq);
        }
        if s.t_sim.is_finite() {
            self.last_t_sim = s.t_sim;
        }
        self.fill_record(s);
        self.ticks += 1;
        &self.command
    }

    /// The supervisor's check of `s`, then (nominal so far) one step command, the state and
    /// the controller's tick with its outcome check: the fault of this tick, if any.
    fn compute(&mut self, s: &Sensors<NJ>) -> Option<Fault> {
        let base = self.state_source.base_source();
        let (lower, upper, cfg) = (&self.lower, &self.upper, &self.cfg);
        let gaps = cfg.allow_seq_gaps;
        if let Err(f) = check_sensors(s, self.last_seq, gaps, lower, upper, &cfg.safety, base) {
            return Some(f);
        }
        if self.safe.fault.is_some() {
            return None;
        }
        let t = s.t_sim - self.t_handover;
        self.steer_one(t);
        let (support, sole_z) = self.plan_context();
        // The measured wrenches: the normal forces for the landing rule
        // (`control.gains.landing`), the moments for foot damping (`control.gains.foot_damping`).
        let (w_r, w_l) = (&s.wrench_r_sole_w, &s.wrench_l_sole_w);
        self.controller.set_foot_wrenches(w_r, w_l);
        let model = self.controller.model();
        let safety = &self.cfg.safety;
        let state = match self.state_source.state(model, s, support, sole_z, safety) {
            Ok(x) => x,
            Err(f) => return Some(f),
        };
        match self.controller.tick(t, &state) {
            Ok(()) => {
                let r = self.controller.report();
                check_outcome(r.r_com_w.z, r.r_dcm_des_w.z, safety).err()
            }
            Err(e) => Some(Fault::Controller(e)),
        }
    }

    /// The oldest waiting step command, at plan time `t` (at most one per tick).
    fn steer_one(&mut self, t: f64) {
        match self.steps.pop(self.ticks) {
            Some(StepInput::Command(cmd)) => self.controller.steer(t, &cmd),
            Some(StepInput::Refused { seq, reason, index }) => {
                self.controller.steer_refuse(seq, reason, index)
            }
            None => {}
        }
    }

    /// The plan's support phase and tread heights (right, left) for the state source, from the
    /// last report: after a re-plan, the new plan and the footstep index within it.
    fn plan_context(&self) -> (Support, [Option<f64>; 2]) {
        let c = &self.controller;
        let sole_z = planned_sole_heights(c.plan(), c.plan_step());
        (c.report().support, sole_z)
    }

    fn fill_record(&mut self, s: &Sensors<NJ>) {
        self.record = TickRecord {
            seq: s.seq,
            t_sim: s.t_sim,
            status: self.command.status,
            mode: self.command.mode,
            report: *self.controller.report(),
            base: self.state_source.record(s),
            r_base_w: s.gt.r_base_w.to_array(),
            quat_base_w: s.gt.quat_base_w.to_array(),
            q: s.q,
            steer: *self.controller.steering(),
            steer_queued: self.steps.len(),
            steer_deferred: self.steps.deferred(),
        };
    }

    /// A step command received (before the [`Self::step`] that may take it); false (not
    /// taken) when [`STEP_QUEUE`] commands wait already: the host keeps it for a later tick.
    pub fn offer_step(&mut self, input: &StepInput) -> bool {
        self.steps.push(input, self.ticks)
    }

    /// Room for another step command.
    pub fn step_room(&self) -> bool {
        self.steps.has_room()
    }

    /// The record of the last [`Self::step`].
    pub fn record(&self) -> &TickRecord<NJ> {
        &self.record
    }

    /// The fault of the last [`Self::step`], if any (also once one has latched).
    pub fn tick_fault(&self) -> Option<Fault> {
        self.tick_fault
    }

    /// The latched fault (the first), if any.
    pub fn fault(&self) -> Option<Fault> {
        self.safe.fault
    }

    /// `seq` of the sample the latched fault came with (0: none).
    pub fn first_fault_seq(&self) -> u64 {
        self.first_fault_seq
    }

    /// The newest `seq` answered.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// Steps done.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The controller (its report, plan, steering status).
    pub fn controller(&self) -> &Controller<NJ, NV> {
        &self.controller
    }

    /// The state the controller was set up on.
    pub fn hand_over_state(&self) -> &RobotState<NJ> {
        &self.state0
    }

    /// Footsteps planned, counted across re-plans ([`Controller::planned_steps`]: the setup
    /// plan's before any step command; 0 standing).
    pub fn plan_steps(&self) -> usize {
        self.controller.planned_steps()
    }

    /// The host lost its peer (no sample within its timeout) after answering up to `seq`: the
    /// fault [`Fault::PlantMissing`] unless one has latched already.
    pub fn plant_missing(&mut self, seq: u64) {
        if self.safe.fault.is_none() {
            self.safe.fault = Some(Fault::PlantMissing);
            self.first_fault_seq = seq;
        }
    }

    /// The last command of a run (the host stops): joint damping at `safety.safe_damping`
    /// answering `seq`, with the latched fault's code (0: none).
    pub fn final_command(&self, seq: u64) -> Command<NJ> {
        let status = self.safe.fault.map_or(0, |f| f.code());
        let mut safe = Safe::default();
        safe.latch(Fault::PlantMissing, 0.0, 0.0, 0.0);
        safe.command(seq, 0.0, self.cfg.period_s, &self.cfg.safety, status)
    }
}

#[cfg(test)]
mod tests;
