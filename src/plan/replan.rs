//! Commands while walking (docs/walking.md "Steering"): a step command is validated when it
//! arrives and its new [`Plan`] is built at once, starting at the plan's next safe point
//! ([`Plan::next_safe_point`]); the tick swaps it in at the first tick at or after that time.
//!
//! Everything here runs in the tick: fixed-capacity arrays, no heap, no panic. A re-planned
//! [`Plan`] is [`Plan::with_timing`] of the footsteps still to come, from the feet at the safe
//! point, whose first blend starts from the old plan's DCM state there (ξ, ξ̇, ξ̈): the desired
//! DCM is C² across the swap, so the desired VRP `ξ − ξ̇/ω` is continuous.
use super::reach::{leg_extension, LegReach};
use super::walk_config::{check_step, swing_for, StepCheck, StepViolation, WalkLimits};
use super::{
    DcmPhase, DcmSegment, Footstep, InitialFeet, PhaseKind, Plan, PlanError, PlanParams, Quintic3,
    Side, StepTiming, SwingProfile, MAX_STEPS,
};
use nalgebra::Vector3;

/// Footsteps per command.
pub const MAX_COMMAND_STEPS: usize = 16;
/// Footsteps the velocity mode plans ahead at each safe point.
pub const VELOCITY_PREVIEW: usize = 4;

/// What a command asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepMode {
    /// The footsteps after the planned ones.
    Append,
    /// The footsteps instead of those not yet committed, from the next safe point.
    Override,
    /// No more footsteps: come to rest at the next double support.
    Stop,
    /// A step generator: `(v_x, v_y)` in the heading of the feet (m/s), `yaw_rate` (rad/s).
    Velocity { v_x: f64, v_y: f64, yaw_rate: f64 },
}

/// A step command (the daemon's `StepCommandBlock` in library types).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepCommand {
    pub seq: u64,
    pub mode: StepMode,
    /// Footsteps given (`footsteps[..n]`).
    pub n: usize,
    pub footsteps: [Footstep; MAX_COMMAND_STEPS],
    /// Per footstep; NaN = the walk's default.
    pub t_step: [f64; MAX_COMMAND_STEPS],
    pub t_ds: [f64; MAX_COMMAND_STEPS],
    pub swing_height: [f64; MAX_COMMAND_STEPS],
}

impl StepCommand {
    /// A command of `mode` with no footstep (timing at the defaults).
    pub fn new(seq: u64, mode: StepMode) -> Self {
        let f = Footstep {
            side: Side::Left,
            r_sole_w: Vector3::zeros(),
            yaw: 0.0,
        };
        StepCommand {
            seq,
            mode,
            n: 0,
            footsteps: [f; MAX_COMMAND_STEPS],
            t_step: [f64::NAN; MAX_COMMAND_STEPS],
            t_ds: [f64::NAN; MAX_COMMAND_STEPS],
            swing_height: [f64::NAN; MAX_COMMAND_STEPS],
        }
    }

    /// Adds a footstep with the default timing (false when full).
    pub fn push(&mut self, f: Footstep) -> bool {
        if self.n >= MAX_COMMAND_STEPS {
            return false;
        }
        self.footsteps[self.n] = f;
        self.n += 1;
        true
    }
}

/// Why a command was refused (the daemon's `STEP_REFUSED_*` codes, same order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    Version = 1,
    Seq,
    Mode,
    Count,
    NonFinite,
    Side,
    Length,
    Width,
    Height,
    Yaw,
    Overlap,
    Reach,
    Timing,
    SwingHeight,
    Capacity,
    Plan,
    Velocity,
}

impl Refusal {
    /// The reason of a walk-limit violation.
    pub fn of(v: &StepViolation) -> Self {
        match v {
            StepViolation::SameSide => Self::Side,
            StepViolation::TimingOrder { .. } | StepViolation::SingleSupport { .. } => Self::Timing,
            StepViolation::SwingHeight { .. } => Self::SwingHeight,
            StepViolation::Length { .. } => Self::Length,
            StepViolation::Width { .. } => Self::Width,
            StepViolation::Height { .. } => Self::Height,
            StepViolation::Yaw { .. } => Self::Yaw,
            StepViolation::Overlap { .. } => Self::Overlap,
            StepViolation::Reach { .. } => Self::Reach,
        }
    }

    /// The reason of a planner error.
    pub fn of_plan(e: &PlanError) -> Self {
        match e {
            PlanError::TooManySteps { .. } => Self::Capacity,
            PlanError::BadStepTiming { .. }
            | PlanError::TimingDoesNotFit { .. }
            | PlanError::BlendsOverlap { .. } => Self::Timing,
            PlanError::NonFiniteFootstep { .. } => Self::NonFinite,
            PlanError::SameSideTwice { .. } => Self::Side,
            _ => Self::Plan,
        }
    }

    /// The wire code (`STEP_REFUSED_*`).
    pub fn code(self) -> u32 {
        self as u32
    }
}

/// State of the newest command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SteerState {
    None,
    /// Accepted, waiting for its safe point.
    Pending,
    /// Swapped in.
    Applied,
    /// Refused; `index` is the command's footstep (1-based) it names, 0 = the whole command.
    Refused {
        reason: Refusal,
        index: usize,
    },
}

/// Steering status for the telemetry (footstep numbers 1-based, counted across re-plans).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteerStatus {
    /// `seq` of the newest command (0: none).
    pub seq: u64,
    pub state: SteerState,
    /// The last footstep that lifted off (0: none yet).
    pub started: usize,
    /// The last footstep that touched down.
    pub completed: usize,
    /// Footsteps planned so far.
    pub planned: usize,
    /// Measured sole position of footstep `completed` at its touch-down (NaN: none yet).
    pub landing_w: Vector3<f64>,
}

impl Default for SteerStatus {
    /// No command, no footstep yet.
    fn default() -> Self {
        SteerStatus {
            seq: 0,
            state: SteerState::None,
            started: 0,
            completed: 0,
            planned: 0,
            landing_w: Vector3::repeat(f64::NAN),
        }
    }
}

/// Where a re-plan starts: the first time at or after a command's arrival at which the feet
/// are both down and no footstep is in the air.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafePoint {
    /// The swap time: the next touch-down, or now when the plan is at rest (s, plan time).
    pub t: f64,
    /// When the new walk's first blend starts: `t`, or the end of the initial rest.
    pub t_walk: f64,
    /// Footsteps of the old plan landed by then (they stay; the rest may be replaced).
    pub committed: usize,
    /// The feet at `t`.
    pub placed: InitialFeet,
    /// Desired DCM, its rate and second derivative at `t` (world).
    pub state: [Vector3<f64>; 3],
    /// The plan is at rest at `t` (before the walk or after it).
    pub at_rest: bool,
    /// Side of the last footstep landed by `t` when walking (`None` at rest: any side starts).
    pub last_side: Option<Side>,
    /// The planner's CoM at `t` ([`Plan::com_at`]): where the new plan's reach check starts.
    pub com_w: Vector3<f64>,
}

impl Plan {
    /// The next safe point at or after plan time `t`: now when the plan rests, else the next
    /// touch-down (the start of a double support; the last one ends in the final rest).
    pub fn next_safe_point(&self, t: f64) -> SafePoint {
        let s = self.sample(t);
        let swings = self.swings();
        let rest_at = |t: f64, t_walk: f64| {
            let landed = swings.iter().filter(|w| w.t_touch <= t).count();
            let s = self.sample(t);
            SafePoint {
                t,
                t_walk,
                committed: landed,
                placed: self.placed.get(landed).copied().unwrap_or(self.placed[0]),
                state: [s.xi_w, s.xi_dot_w, s.xi_ddot_w],
                at_rest: true,
                last_side: None,
                com_w: self.com_at(t),
            }
        };
        if s.phase_kind == PhaseKind::Rest {
            let end = self.phases().get(s.phase_index).map_or(t, |p| p.t_end);
            return rest_at(s.t, if end.is_finite() { end.max(s.t) } else { s.t });
        }
        self.next_touchdown(s.t)
            .unwrap_or_else(|| rest_at(self.t_end, self.t_end))
    }

    /// The safe point at the first touch-down after `t` (`None` when no footstep lands later).
    pub fn next_touchdown(&self, t: f64) -> Option<SafePoint> {
        let swings = self.swings();
        let k = swings.iter().position(|w| w.t_touch > t)?;
        let tp = swings[k].t_touch;
        let s = self.sample(tp);
        Some(SafePoint {
            t: tp,
            t_walk: tp,
            committed: k + 1,
            placed: self.placed.get(k + 1).copied().unwrap_or(self.placed[0]),
            state: [s.xi_w, s.xi_dot_w, s.xi_ddot_w],
            at_rest: false,
            last_side: Some(swings[k].to.side),
            com_w: self.com_at(tp),
        })
    }

    /// The constant CoM offset of the VRP waypoints for the stance `feet`: this plan's
    /// (`r_com0 − (feet midpoint + z̄ ẑ)` of its first stance, §10) turned from that stance's
    /// heading to `feet`'s (the offset is the body's; bit for bit the same when they agree).
    pub(super) fn vrp_offset_for(&self, z_bar: f64, feet: &InitialFeet) -> Vector3<f64> {
        let v = self.r_vrp0_w - (self.placed[0].midpoint_w() + Vector3::new(0.0, 0.0, z_bar));
        super::turned(
            super::stance_heading(feet) - super::stance_heading(&self.placed[0]),
            v,
        )
    }

    /// The plan that walks `footsteps` (with `timing`) from the safe point `sp` of `self`
    /// (tick path: no heap). Its first blend starts at `sp.t_walk` from `sp.state` and lasts
    /// the first footstep's `t_ds` (from rest: `params.t_blend_first`); the VRP offset is
    /// `self`'s. No footstep: a stop, one blend of `params.t_step` from `sp.state` to rest on
    /// the feet midpoint.
    pub fn replan(
        &self,
        sp: &SafePoint,
        params: &PlanParams,
        footsteps: &[Footstep],
        timing: &[StepTiming],
    ) -> Result<Plan, PlanError> {
        let z_up = Vector3::new(0.0, 0.0, params.z_bar);
        let r_rest = sp.placed.midpoint_w() + z_up + self.vrp_offset_for(params.z_bar, &sp.placed);
        if footsteps.is_empty() {
            let mut plan = Plan::standing(&sp.placed, &r_rest, self.omega)?;
            if !sp.at_rest {
                // One step period: the VRP bound held by the planner tests at the defaults.
                let rest = [r_rest, Vector3::zeros(), Vector3::zeros()];
                let dur = first_blend_within_speed(
                    &sp.state,
                    &rest,
                    self.omega,
                    params.t_step,
                    params.t_step,
                )?;
                plan.phases[0] = DcmPhase {
                    t_start: sp.t,
                    t_end: sp.t + dur,
                    segment: DcmSegment::Blend {
                        q: Quintic3::new(&sp.state, &rest, dur),
                    },
                };
                plan.phases[1] = DcmPhase {
                    t_start: sp.t + dur,
                    t_end: f64::INFINITY,
                    segment: DcmSegment::Rest { r_vrp_w: r_rest },
                };
                plan.n_phases = 2;
                plan.t_end = sp.t + dur;
            }
            plan.com_start = (sp.t, sp.com_w);
            return Ok(plan);
        }
        let b0 = match (sp.at_rest, timing.first()) {
            (false, Some(t0)) => t0.t_ds,
            _ => params.t_blend_first,
        };
        let walk = |blend: f64| -> Result<Plan, PlanError> {
            let p = PlanParams {
                t_rest0: sp.t_walk,
                t_blend_first: blend,
                ..*params
            };
            let mut plan = Plan::with_timing(&p, &sp.placed, footsteps, timing, &r_rest)?;
            // Phase 0 is the rest before `t_walk`, phase 1 the first blend: from sp.state.
            if let Some(ph) = plan.phases.get_mut(1) {
                if let DcmSegment::Blend { q } = ph.segment {
                    let end = q.eval(q.duration());
                    ph.segment = DcmSegment::Blend {
                        q: Quintic3::new(&sp.state, &end, ph.t_end - ph.t_start),
                    };
                }
            }
            plan.com_start = (sp.t, sp.com_w);
            Ok(plan)
        };
        let plan = walk(b0)?;
        // The first blend's end (the new walk's first exponential) does not depend on the
        // blend's length: choose the length from the quintic's coefficients, build once more
        // only when it is not `b0`.
        let end = match plan.phases().get(1).map(|p| p.segment) {
            Some(DcmSegment::Blend { q }) => q.eval(q.duration()),
            _ => return Ok(plan),
        };
        let blend =
            first_blend_within_speed(&sp.state, &end, self.omega, b0, params.t_blend_first)?;
        if blend == b0 {
            Ok(plan)
        } else {
            walk(blend)
        }
    }
}

/// The largest speed of the desired VRP a re-plan's blend may have [m/s]: 2 mm per 1 ms
/// tick, the bound the planner tests hold every plan to (`vrp_and_dcm_are_smooth`); per tick
/// of period `dt` the VRP then moves at most `VRP_SPEED_MAX · dt` (no tick period is assumed).
pub const VRP_SPEED_MAX: f64 = 2.0;

/// Longer first blends a re-plan tries when the shortest is too fast for [`VRP_SPEED_MAX`]:
/// `b0 · 2^k`, k = 1…, then the longest allowed (at most this many + 2 checks in all).
pub const MAX_BLEND_DOUBLINGS: usize = 3;

/// The first blend length, from `b0` doubling up to `b_max` (≤ [`MAX_BLEND_DOUBLINGS`] + 2
/// candidates, the last `b_max`), whose quintic from `start` to `end` keeps the desired VRP
/// within [`VRP_SPEED_MAX`] ([`Quintic3::vrp_speed_bound`]: from the coefficients, no sampling).
/// A state far from the new walk's (e.g. an append at the last touch-down, where the old DCM was
/// coming to rest) needs a longer blend: the double support before the first new swing gets
/// longer, the single supports do not change.
fn first_blend_within_speed(
    start: &[Vector3<f64>; 3],
    end: &[Vector3<f64>; 3],
    omega: f64,
    b0: f64,
    b_max: f64,
) -> Result<f64, PlanError> {
    let mut b = b0;
    let mut speed = f64::INFINITY;
    for k in 0..MAX_BLEND_DOUBLINGS + 2 {
        speed = Quintic3::new(start, end, b).vrp_speed_bound(omega);
        if speed <= VRP_SPEED_MAX {
            return Ok(b);
        }
        if b >= b_max {
            break;
        }
        b = if k < MAX_BLEND_DOUBLINGS {
            (2.0 * b).min(b_max)
        } else {
            b_max
        };
    }
    Err(PlanError::ReplanVrpSpeed {
        blend: b,
        speed,
        max: VRP_SPEED_MAX,
    })
}

/// A validated command's plan, waiting for its safe point.
#[derive(Clone, Debug)]
struct Pending {
    t_swap: f64,
    committed: usize,
    /// Side of the old plan's footstep landing at the swap (its landing is reported then).
    last_side: Option<Side>,
    plan: Plan,
    timing: [StepTiming; MAX_STEPS],
    /// The command it was planned for (planned again when the step adjustment changes the plan).
    cmd: StepCommand,
}

/// The walk's limits and defaults the commands are checked and completed with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteerLimits {
    pub limits: WalkLimits,
    pub reach: LegReach,
    pub params: PlanParams,
    /// Lateral distance of the two feet for the velocity mode (m).
    pub width: f64,
}

/// The steering state of one controller (fixed capacity; every call is tick-safe).
#[derive(Clone, Debug)]
pub struct Steering {
    lim: SteerLimits,
    /// Timing of each footstep of the current plan.
    timing: [StepTiming; MAX_STEPS],
    pending: Option<Pending>,
    velocity: Option<(f64, f64, f64)>,
    /// Footsteps of earlier plans (the current plan's footstep 0 is number `step_base + 1`).
    step_base: usize,
    last_seq: Option<u64>,
    status: SteerStatus,
    /// Side of the footstep that landed at the last swap.
    swap_side: Option<Side>,
}

fn default_of(v: f64, default: f64) -> Result<f64, Refusal> {
    if v.is_nan() {
        Ok(default)
    } else if v.is_finite() {
        Ok(v)
    } else {
        Err(Refusal::NonFinite)
    }
}

fn swing_height_of(p: &SwingProfile) -> f64 {
    p.height()
}

/// The footsteps of a command's plan being built (fixed capacity).
struct Queue {
    steps: [Footstep; MAX_STEPS],
    timing: [StepTiming; MAX_STEPS],
    n: usize,
}

impl Queue {
    /// Appends a footstep (the caller checked the capacity).
    fn push(&mut self, f: Footstep, st: StepTiming) {
        if let (Some(s), Some(t)) = (self.steps.get_mut(self.n), self.timing.get_mut(self.n)) {
            *s = f;
            *t = st;
            self.n += 1;
        }
    }
}

/// Where a command's new footsteps start in its [`Queue`] and what they step from: the side
/// and the feet before the first one, the count the command gave.
struct NewSteps {
    first: usize,
    given: usize,
    prev_side: Option<Side>,
    placed: InitialFeet,
}

/// The footstep count a command of its mode may carry: 1…[`MAX_COMMAND_STEPS`] to append or
/// override, none to stop or for the velocity mode.
fn given_count(cmd: &StepCommand) -> Result<usize, (Refusal, usize)> {
    match cmd.mode {
        StepMode::Append | StepMode::Override => {
            if cmd.n == 0 || cmd.n > MAX_COMMAND_STEPS {
                return Err((Refusal::Count, 0));
            }
            Ok(cmd.n)
        }
        StepMode::Stop | StepMode::Velocity { .. } => {
            if cmd.n != 0 {
                return Err((Refusal::Count, 0));
            }
            Ok(0)
        }
    }
}

impl Steering {
    /// For a plan whose footsteps have `timing` (setup).
    pub fn new(lim: SteerLimits, timing: &[StepTiming]) -> Self {
        let mut t = [StepTiming::uniform(&lim.params); MAX_STEPS];
        for (d, s) in t.iter_mut().zip(timing) {
            *d = *s;
        }
        Steering {
            lim,
            timing: t,
            pending: None,
            velocity: None,
            step_base: 0,
            last_seq: None,
            status: SteerStatus::default(),
            swap_side: None,
        }
    }

    /// The status of the newest command and the walk's footstep progress.
    pub fn status(&self) -> &SteerStatus {
        &self.status
    }

    /// Footsteps of the plans before the current one.
    pub fn step_base(&self) -> usize {
        self.step_base
    }

    /// The walk's parameters the re-plans use.
    pub fn params(&self) -> &PlanParams {
        &self.lim.params
    }

    /// The timing of each footstep of the current plan.
    pub fn timing(&self) -> &[StepTiming; MAX_STEPS] {
        &self.timing
    }

    /// Swaps in at plan time `t` a plan the step adjustment made (tick-safe): `new` walks on from
    /// the current plan's footstep `committed` (the footsteps before it landed or are kept in the
    /// count), with `timing`; `landed` is the side of a footstep that touched down with it (its
    /// landing is reported at the next progress). A pending command was planned from the old
    /// plan's safe point: it is planned again from the new plan's (refused when it no longer
    /// fits, the velocity mode then ending).
    pub fn adopt(
        &mut self,
        plan: &mut Plan,
        new: Plan,
        timing: [StepTiming; MAX_STEPS],
        committed: usize,
        t: f64,
        landed: Option<Side>,
    ) {
        *plan = new;
        self.timing = timing;
        self.step_base += committed;
        if landed.is_some() {
            self.swap_side = landed;
        }
        if let Some(p) = self.pending.take() {
            match self.plan_command(plan, plan.next_safe_point(t), &p.cmd) {
                Ok(q) => self.pending = Some(q),
                Err((reason, index)) => {
                    self.velocity = None;
                    self.status.state = SteerState::Refused { reason, index };
                }
            }
        }
    }

    /// Records a command refused before it reached the planner (bad version or mode, a
    /// bad side code …) and, when its seq is new, takes it as the newest seq.
    pub fn refuse(&mut self, seq: u64, reason: Refusal, index: usize) {
        if self.last_seq.is_some_and(|l| seq <= l) {
            self.status.seq = seq;
            self.status.state = SteerState::Refused {
                reason: Refusal::Seq,
                index: 0,
            };
            return;
        }
        self.last_seq = Some(seq);
        self.status.seq = seq;
        self.status.state = SteerState::Refused { reason, index };
    }

    /// A command arriving at plan time `t` while `plan` runs: validated against the walk
    /// limits from the feet at the next safe point, planned, kept until that point (it
    /// replaces a pending older command). A refused command changes nothing (a pending
    /// command and the velocity mode go on); the status reports the newest command.
    pub fn command(&mut self, plan: &Plan, t: f64, cmd: &StepCommand) {
        if self.last_seq.is_some_and(|l| cmd.seq <= l) {
            self.status.seq = cmd.seq;
            self.status.state = SteerState::Refused {
                reason: Refusal::Seq,
                index: 0,
            };
            return;
        }
        self.last_seq = Some(cmd.seq);
        self.status.seq = cmd.seq;
        match self.plan_command(plan, plan.next_safe_point(t), cmd) {
            Ok(p) => {
                // Replaces a pending command and ends the velocity mode (unless it is one).
                self.pending = Some(p);
                self.status.state = SteerState::Pending;
                self.velocity = match cmd.mode {
                    StepMode::Velocity { v_x, v_y, yaw_rate } => Some((v_x, v_y, yaw_rate)),
                    _ => None,
                };
            }
            Err((reason, index)) => {
                self.status.state = SteerState::Refused { reason, index };
            }
        }
    }

    /// Timing of command footstep `i` from its optional fields, the swing from `from`.
    fn timing_of(
        &self,
        cmd: &StepCommand,
        i: usize,
        from: &Footstep,
    ) -> Result<StepTiming, Refusal> {
        let p = &self.lim.params;
        let h = default_of(cmd.swing_height[i], swing_height_of(&p.swing))?;
        Ok(StepTiming {
            t_step: default_of(cmd.t_step[i], p.t_step)?,
            t_ds: default_of(cmd.t_ds[i], p.t_ds)?,
            swing: swing_for(from, &cmd.footsteps[i], h),
            // A commanded footstep keeps the posture's CoM height (no per-tread offset).
            com_dz: 0.0,
        })
    }

    /// The plan of `cmd` from safe point `sp`: the footsteps it keeps and adds (given, a stop
    /// step or the velocity mode's), each checked against the walk limits, then the re-plan.
    fn plan_command(
        &self,
        plan: &Plan,
        sp: SafePoint,
        cmd: &StepCommand,
    ) -> Result<Pending, (Refusal, usize)> {
        let given = given_count(cmd)?;
        let mut q = Queue {
            steps: [sp.placed.left; MAX_STEPS],
            timing: [StepTiming::uniform(&self.lim.params); MAX_STEPS],
            n: 0,
        };
        // Append: the footsteps still to come stay in front of the new ones.
        if cmd.mode == StepMode::Append {
            let old = plan.footsteps();
            for (f, st) in old.iter().zip(&self.timing).skip(sp.committed) {
                q.push(*f, *st);
            }
        }
        if q.n + given > MAX_STEPS {
            return Err((Refusal::Capacity, 0));
        }
        let placed = plan
            .placed
            .get(sp.committed + q.n)
            .copied()
            .unwrap_or(sp.placed);
        let prev_side = match q.n {
            0 => sp.last_side,
            n => Some(q.steps[n - 1].side),
        };
        let first_new = q.n;
        self.push_given(cmd, given, placed, &mut q)?;
        match cmd.mode {
            StepMode::Stop => {
                if let Some(last) = sp.last_side {
                    self.push_stop(&sp, last, &mut q);
                }
            }
            StepMode::Velocity { v_x, v_y, yaw_rate } => {
                if !(v_x.is_finite() && v_y.is_finite() && yaw_rate.is_finite()) {
                    return Err((Refusal::NonFinite, 0));
                }
                q.n = self.velocity_steps(&sp, (v_x, v_y, yaw_rate), &mut q.steps, &mut q.timing);
            }
            StepMode::Append | StepMode::Override => {}
        }
        let new_steps = NewSteps {
            first: first_new,
            given,
            prev_side,
            placed,
        };
        self.check_new_steps(&q, &new_steps)?;
        let new = plan
            .replan(&sp, &self.lim.params, &q.steps[..q.n], &q.timing[..q.n])
            .map_err(|e| (Refusal::of_plan(&e), 0))?;
        self.check_reach_along(&new, &new_steps)?;
        Ok(Pending {
            t_swap: sp.t,
            committed: sp.committed,
            last_side: sp.last_side,
            plan: new,
            timing: q.timing,
            cmd: *cmd,
        })
    }

    /// The command's own footsteps (finite, timing completed from the walk's defaults), each
    /// swinging from where its side's foot is after the footsteps before it (`placed` first).
    fn push_given(
        &self,
        cmd: &StepCommand,
        given: usize,
        placed: InitialFeet,
        q: &mut Queue,
    ) -> Result<(), (Refusal, usize)> {
        let mut cur = placed;
        for (i, f) in cmd.footsteps.iter().enumerate().take(given) {
            if !(f.r_sole_w.iter().all(|v| v.is_finite()) && f.yaw.is_finite()) {
                return Err((Refusal::NonFinite, i + 1));
            }
            let from = *cur.foot(f.side);
            let st = self.timing_of(cmd, i, &from).map_err(|r| (r, i + 1))?;
            q.push(*f, st);
            match f.side {
                Side::Left => cur.left = *f,
                Side::Right => cur.right = *f,
            }
        }
        Ok(())
    }

    /// Stop while walking: one footstep beside the foot that landed last (`last`: feet
    /// together), then the walk's own last blend to rest (a blend straight to rest from a
    /// walking DCM overshoots sideways out of the feet).
    fn push_stop(&self, sp: &SafePoint, last: Side, q: &mut Queue) {
        let stance = *sp.placed.foot(last);
        let side = last.other();
        let f = Footstep {
            side,
            r_sole_w: stance.r_sole_w
                + super::swing::rot_z(stance.yaw)
                    * Vector3::new(0.0, side.sign() * self.lim.width, 0.0),
            yaw: stance.yaw,
        };
        let from = *sp.placed.foot(side);
        q.timing[0] = StepTiming {
            swing: swing_for(&from, &f, swing_height_of(&self.lim.params.swing)),
            ..StepTiming::uniform(&self.lim.params)
        };
        q.steps[0] = f;
        q.n = 1;
    }

    /// The walk limits on the new footsteps `q.steps[s.first..]`, footstep by footstep from the
    /// feet they step from; a refusal names the given footstep (1-based; 0 for a stop or the
    /// velocity mode).
    fn check_new_steps(&self, q: &Queue, s: &NewSteps) -> Result<(), (Refusal, usize)> {
        let (steps, timing, n) = (&q.steps, &q.timing, q.n);
        let (mut placed, mut prev_side) = (s.placed, s.prev_side);
        for j in s.first..n {
            let step = StepCheck {
                prev_side,
                timing: &timing[j],
                next_t_ds: timing[..n].get(j + 1).map_or(timing[j].t_ds, |s| s.t_ds),
                alpha_ds: self.lim.params.alpha_ds,
                prev_com_dz: if j > 0 { timing[j - 1].com_dz } else { 0.0 },
            };
            let index = if s.given > 0 { j - s.first + 1 } else { 0 };
            check_step(
                &self.lim.limits,
                &self.lim.reach,
                &mut placed,
                &steps[j],
                &step,
            )
            .map_err(|v| (Refusal::of(&v), index))?;
            prev_side = Some(steps[j].side);
        }
        Ok(())
    }

    /// The load-time reach check along the re-planned walk (`leg_extension` ≤
    /// `limits.max_leg_extension`, as `ResolvedWalk::plan` checks a walk file): a refusal names
    /// the given footstep whose step is out of reach (the first given one when the violation
    /// comes before it; 0 for a stop or the velocity mode).
    fn check_reach_along(&self, new: &Plan, s: &NewSteps) -> Result<(), (Refusal, usize)> {
        let max = self.lim.limits.max_leg_extension;
        let e = leg_extension(new, &self.lim.reach);
        if e.ratio <= max {
            return Ok(());
        }
        let index = if s.given > 0 {
            e.step.saturating_sub(s.first).clamp(1, s.given)
        } else {
            0
        };
        Err((Refusal::Reach, index))
    }

    /// Velocity mode: [`VELOCITY_PREVIEW`] footsteps from the feet at `sp`, alternating from
    /// the side after the last landed one; each advances a midline point (under the foot that
    /// landed last, or between the feet at rest) by `(v_x, v_y) t_step` in the heading and
    /// turns it by `yaw_rate t_step`, the feet `width` apart across it.
    fn velocity_steps(
        &self,
        sp: &SafePoint,
        (v_x, v_y, yaw_rate): (f64, f64, f64),
        steps: &mut [Footstep; MAX_STEPS],
        timing: &mut [StepTiming; MAX_STEPS],
    ) -> usize {
        let p = &self.lim.params;
        let t = p.t_step;
        let (l, r) = (&sp.placed.left, &sp.placed.right);
        // The midline point under the foot that landed last (walking), or between the feet.
        let (mut yaw, mut mid) = match sp.last_side {
            Some(last) => {
                let f = sp.placed.foot(last);
                let across = Vector3::new(0.0, last.sign() * 0.5 * self.lim.width, 0.0);
                (f.yaw, f.r_sole_w - super::swing::rot_z(f.yaw) * across)
            }
            None => (
                r.yaw + 0.5 * crate::geom::wrap_angle(l.yaw - r.yaw),
                sp.placed.midpoint_w(),
            ),
        };
        let mut side = match sp.last_side {
            Some(s) => s.other(),
            None if v_y < 0.0 || (v_y == 0.0 && yaw_rate < 0.0) => Side::Right,
            None => Side::Left,
        };
        let mut placed = sp.placed;
        for i in 0..VELOCITY_PREVIEW {
            mid += super::swing::rot_z(yaw) * Vector3::new(v_x * t, v_y * t, 0.0);
            yaw += yaw_rate * t;
            let across = super::swing::rot_z(yaw)
                * Vector3::new(0.0, side.sign() * 0.5 * self.lim.width, 0.0);
            let f = Footstep {
                side,
                r_sole_w: mid + across,
                yaw,
            };
            let from = *placed.foot(side);
            timing[i] = StepTiming {
                t_step: p.t_step,
                t_ds: p.t_ds,
                swing: swing_for(&from, &f, swing_height_of(&p.swing)),
                com_dz: 0.0,
            };
            steps[i] = f;
            match side {
                Side::Left => placed.left = f,
                Side::Right => placed.right = f,
            }
            side = side.other();
        }
        VELOCITY_PREVIEW
    }

    /// The tick's hook, before the plan is sampled at `t`: swaps a pending plan in once its
    /// safe point is reached (the velocity mode then plans its next footsteps).
    pub fn apply(&mut self, plan: &mut Plan, t: f64) {
        let due = self.pending.as_ref().is_some_and(|p| t >= p.t_swap);
        if !due {
            return;
        }
        if let Some(p) = self.pending.take() {
            *plan = p.plan;
            self.timing = p.timing;
            self.step_base += p.committed;
            self.swap_side = p.last_side;
            self.status.state = SteerState::Applied;
        }
        if let Some((v_x, v_y, yaw_rate)) = self.velocity {
            let cmd = StepCommand::new(self.status.seq, StepMode::Velocity { v_x, v_y, yaw_rate });
            // The next touch-down of the plan just swapped in (not its rest before the walk).
            let sp = plan
                .next_touchdown(t)
                .unwrap_or_else(|| plan.next_safe_point(t));
            match self.plan_command(plan, sp, &cmd) {
                Ok(p) => self.pending = Some(p),
                Err((_, index)) => {
                    self.velocity = None;
                    self.status.state = SteerState::Refused {
                        reason: Refusal::Velocity,
                        index,
                    };
                }
            }
        }
    }

    /// Footstep progress after the tick at `t`: started / completed counts and the measured
    /// sole (`r_sole_*_w`) of a footstep at the tick it touches down.
    pub fn progress(
        &mut self,
        plan: &Plan,
        t: f64,
        r_sole_left_w: &Vector3<f64>,
        r_sole_right_w: &Vector3<f64>,
    ) {
        let swings = plan.swings();
        let started = swings.iter().filter(|w| w.t_lift <= t).count();
        let landed = swings.iter().filter(|w| w.t_touch <= t).count();
        let completed = self.step_base + landed;
        if completed > self.status.completed {
            // The footstep that landed: this plan's last, or the old plan's at the swap.
            let side = match landed.checked_sub(1).and_then(|k| swings.get(k)) {
                Some(w) => Some(w.to.side),
                None => self.swap_side,
            };
            match side {
                Some(Side::Left) => self.status.landing_w = *r_sole_left_w,
                Some(Side::Right) => self.status.landing_w = *r_sole_right_w,
                None => {}
            }
        }
        self.status.completed = completed;
        self.status.started = self.step_base + started;
        self.status.planned = self.step_base + swings.len();
    }
}
