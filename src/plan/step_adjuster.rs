//! The step adjustment in the tick (issue 25; docs/walking.md "Step adjustment"): each tick, from
//! the measured DCM, whether the plan changes, and the new plan when it does.
//!
//! - A swing in the air: [`capture`] of its footstep as planned at its lift-off (the nominal
//!   target, kept per footstep: the projection starts from it every tick, so the adjustment
//!   does not drift and returns to the plan when the DCM does); when the adjusted footstep or
//!   touch-down differs from the plan's by more than [`REPLAN_EPS_M`] / [`REPLAN_EPS_S`], the
//!   mid-swing re-plan ([`Plan::replan_swing`]) moves it and every later footstep.
//! - At rest on both feet (a standing plan, or before / after a walk) with the DCM outside the
//!   support (the caller's test): a recovery walk of two footsteps, the capture step
//!   ([`standing_step`]) and the other foot beside it, planned through the re-plan path
//!   ([`Plan::replan`]) from the desired DCM state now, its weight shift `t_shift` long.
//!
//! Tick-safe: fixed-capacity values, no heap, no panic; a planner refusal leaves the plan as it
//! is (reason [`AdjustReason::Refused`] in the status).

use nalgebra::Vector3;

use super::adjust::{
    capture, capture_before_lift, capture_input, capture_input_of, lift_off_of, standing_step,
    AdjustLimits, AdjustReason, Capture, StandingInput,
};
use super::dcm::Quintic3;
use super::footsteps::{Footstep, InitialFeet, Side};
use super::replan::{SafePoint, VRP_SPEED_MAX};
use super::replan_swing::SwingAt;
use super::swing::rot_z;
use super::{DcmSegment, PhaseKind, Plan, PlanParams, StepTiming, MAX_STEPS};

/// A footstep move below this is not re-planned (m).
pub const REPLAN_EPS_M: f64 = 1e-4;
/// Nor a touch-down change below this (s).
pub const REPLAN_EPS_S: f64 = 1e-4;

/// What the adjustment did this tick (the tick report's and the telemetry's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdjustStatus {
    pub reason: AdjustReason,
    /// The adjusted footstep (world; NaN when no swing is adjusted).
    pub footstep_w: Vector3<f64>,
    /// Its touch-down (plan time, s; NaN when none).
    pub t_touch: f64,
    /// The capture's shortfall: distance from the footstep to the capture region (m).
    pub gap_m: f64,
    /// Re-plans made so far.
    pub replans: u64,
}

impl Default for AdjustStatus {
    fn default() -> Self {
        AdjustStatus {
            reason: AdjustReason::Off,
            footstep_w: Vector3::repeat(f64::NAN),
            t_touch: f64::NAN,
            gap_m: 0.0,
            replans: 0,
        }
    }
}

/// A new plan to swap in now.
#[derive(Clone, Debug)]
pub struct Adjusted {
    pub plan: Plan,
    /// Its timing per footstep.
    pub timing: [StepTiming; MAX_STEPS],
    /// Footsteps of the old plan that are not in the new one (landed, or 0 from rest).
    pub committed: usize,
}

/// The recovery walk's timing from rest (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecoveryTiming {
    /// The weight shift onto the stance foot before the lift-off.
    pub t_shift: f64,
    /// The planned swing (the capture may shorten it down to the limits' shortest).
    pub t_swing: f64,
}

/// A double support as planned before any adjustment of it: the footstep number of the swing
/// after it, the desired DCM's blend over it (from `t0`) and its lift-off.
#[derive(Clone, Copy, Debug)]
struct DsNominal {
    number: usize,
    blend: Quintic3,
    t0: f64,
    t_lift: f64,
}

impl DsNominal {
    /// The DCM the capture is given at `t`: the measured one's error from the nominal blend,
    /// added to the nominal single support's DCM carried back from the lift-off to `t` with
    /// its VRP there held (as if the stance had begun): at the lift-off, the measured DCM.
    fn xi_for_capture(&self, omega: f64, t: f64, xi_w: &Vector3<f64>) -> Vector3<f64> {
        let [xi_l, xi_dot_l, _] = self.blend.eval(self.t_lift - self.t0);
        let vrp_l = xi_l - xi_dot_l / omega;
        let xi_nom = self.blend.eval(t - self.t0)[0];
        vrp_l + (xi_l - vrp_l) * (-omega * (self.t_lift - t)).exp() + (xi_w - xi_nom)
    }
}

/// The step adjustment's state across ticks.
#[derive(Clone, Copy, Debug)]
pub struct StepAdjuster {
    lim: AdjustLimits,
    params: PlanParams,
    /// The stance width of the feet-together step (m).
    width: f64,
    recovery: RecoveryTiming,
    /// The footstep in the air (numbered across re-plans) and its target at its lift-off.
    nominal: Option<(usize, Footstep)>,
    status: AdjustStatus,
    /// The adjusted footstep moves at most this fast (m/s; ∞: no bound), from the plan time
    /// of the last tick.
    target_speed_max: f64,
    t_last: f64,
    /// The adjustment in double support: the lift-off no sooner than this fraction of the
    /// planned double support after its start (`None`: no adjustment before the lift-off).
    ds_ratio_min: Option<f64>,
    ds_nominal: Option<DsNominal>,
}

impl StepAdjuster {
    /// For a walk with `params` and feet `width` apart.
    pub fn new(
        lim: AdjustLimits,
        params: PlanParams,
        width: f64,
        recovery: RecoveryTiming,
    ) -> Self {
        StepAdjuster {
            lim,
            params,
            width,
            recovery,
            nominal: None,
            status: AdjustStatus::default(),
            target_speed_max: f64::INFINITY,
            t_last: f64::NAN,
            ds_ratio_min: None,
            ds_nominal: None,
        }
    }

    /// Adjusts the coming swing's footstep in double support too, before its lift-off, and
    /// lets the lift-off come sooner, down to `ratio_min` (0…1, checked at setup by
    /// `Gains::validate`; 1: never sooner) of the planned double support after its start.
    pub fn set_double_support(&mut self, ratio_min: f64) {
        self.ds_ratio_min = Some(ratio_min);
    }

    /// Bounds the speed of the adjusted footstep (m/s, > 0): each tick it moves at most this
    /// times the time since the last tick towards the capture's footstep.
    pub fn set_target_speed_max(&mut self, v: f64) {
        self.target_speed_max = v;
    }

    /// The last tick's status.
    pub fn status(&self) -> &AdjustStatus {
        &self.status
    }

    /// The bounds in use.
    pub fn limits(&self) -> &AdjustLimits {
        &self.lim
    }

    /// One tick at plan time `t`: `plan` runs with `timing` (per footstep), its footstep 0 is
    /// number `step_base + 1` of the walk; `xi_w` is the measured DCM; `outside_support` says
    /// the DCM is outside what the feet can hold (used at rest). `Some` when the plan changes.
    pub fn tick(
        &mut self,
        plan: &Plan,
        timing: &[StepTiming],
        t: f64,
        xi_w: &Vector3<f64>,
        step_base: usize,
        outside_support: bool,
    ) -> Option<Adjusted> {
        let replans = self.status.replans;
        self.status = AdjustStatus {
            replans,
            ..AdjustStatus::default()
        };
        let dt = t - self.t_last;
        self.t_last = t;
        if !(t.is_finite() && xi_w.iter().all(|v| v.is_finite())) {
            return None;
        }
        if plan.swing_at(t).is_some() {
            return self.in_swing(plan, timing, t, xi_w, step_base, dt);
        }
        if let (Some(ratio), Some(now)) = (self.ds_ratio_min, plan.coming_swing(t)) {
            return self.before_lift(plan, timing, t, xi_w, step_base, dt, (ratio, now));
        }
        if outside_support {
            return self.at_rest(plan, t, xi_w);
        }
        None
    }

    fn in_swing(
        &mut self,
        plan: &Plan,
        timing: &[StepTiming],
        t: f64,
        xi_w: &Vector3<f64>,
        step_base: usize,
        dt: f64,
    ) -> Option<Adjusted> {
        let now = plan.swing_at(t)?;
        let nominal = self.nominal_for(step_base + now.index, &now);
        let mut c = capture(&capture_input(plan, t, xi_w, &nominal)?, &self.lim);
        if c.reason == AdjustReason::Frozen {
            // The swing keeps the footstep and touch-down it has (adjusted or not): reported so.
            c.footstep = now.swing.to;
            c.t_to_touch = now.swing.t_touch - t;
        }
        self.bound_speed(&mut c, &now, dt);
        self.report(&c, t);
        if matches!(c.reason, AdjustReason::Off | AdjustReason::Frozen) {
            return None;
        }
        let t_touch = t + c.t_to_touch;
        let moved = (c.footstep.r_sole_w - now.swing.to.r_sole_w).xy().norm() > REPLAN_EPS_M
            || (t_touch - now.swing.t_touch).abs() > REPLAN_EPS_S;
        if !moved {
            return None;
        }
        match plan.replan_swing(t, &self.params, timing, c.footstep, t_touch) {
            Ok((plan, timing)) => {
                self.status.replans += 1;
                Some(Adjusted {
                    plan,
                    timing,
                    committed: now.index,
                })
            }
            Err(_) => {
                self.status.reason = AdjustReason::Refused;
                None
            }
        }
    }

    /// The footstep of swing `number` as planned before any adjustment (kept from its first
    /// adjustment tick, in double support or at its lift-off).
    fn nominal_for(&mut self, number: usize, now: &SwingAt) -> Footstep {
        match self.nominal {
            Some((k, f)) if k == number => f,
            _ => {
                self.nominal = Some((number, now.swing.to));
                now.swing.to
            }
        }
    }

    /// The footstep's speed bound (a first tick of the swing, or one after a pause, moves it by
    /// the bound over one 1 ms tick at most), from the footstep `now` has.
    fn bound_speed(&self, c: &mut Capture, now: &SwingAt, dt: f64) {
        let step = c.footstep.r_sole_w - now.swing.to.r_sole_w;
        let dt = if dt > 0.0 && dt < 0.1 { dt } else { 1e-3 };
        let max = self.target_speed_max * dt;
        if step.norm() > max {
            c.footstep.r_sole_w = now.swing.to.r_sole_w + step * (max / step.norm());
        }
    }

    /// The adjustment in double support (`now`: the swing to come; `ratio`: the shortest double
    /// support, as a fraction of the planned one): the capture of its footstep from the DCM of
    /// [`DsNominal::xi_for_capture`], the lift-off maybe sooner, re-planned through
    /// [`Plan::replan_before_lift`]. Frozen in the last `t_freeze` before the lift-off.
    #[allow(clippy::too_many_arguments)]
    fn before_lift(
        &mut self,
        plan: &Plan,
        timing: &[StepTiming],
        t: f64,
        xi_w: &Vector3<f64>,
        step_base: usize,
        dt: f64,
        (ratio, now): (f64, SwingAt),
    ) -> Option<Adjusted> {
        let number = step_base + now.index;
        let nominal = self.nominal_for(number, &now);
        let ds = self.ds_nominal_for(plan, number, t, &now)?;
        let lead = now.swing.t_lift - t;
        let t_freeze = self.lim.t_freeze;
        let xi = ds.xi_for_capture(plan.omega(), t, xi_w);
        let x = capture_input_of(plan, &now, t, &xi, &nominal);
        // The lift-off no sooner than the ratio allows, nor than the VRP speed bound lets the
        // weight shift go (twice the straight-line time to the stance's VRP: a quintic's peak
        // speed is 1.875 times its mean), nor than `t_freeze`.
        let vrp_to_go = (plan.sample(now.swing.t_lift).r_vrp_w - plan.sample(t).r_vrp_w).norm();
        let t_shift_min = (ds.t0 + ratio * (ds.t_lift - ds.t0) - t)
            .max(2.0 * vrp_to_go / VRP_SPEED_MAX)
            .max(t_freeze);
        // The shortened double support, then (refused) the planned one.
        let mut refused = false;
        for shift_min in [t_shift_min, lead] {
            let mut c = capture_before_lift(&x, &self.lim, shift_min);
            if lead <= t_freeze {
                c.reason = AdjustReason::Frozen;
                c.footstep = now.swing.to;
                c.t_to_touch = now.swing.t_touch - t;
            }
            self.bound_speed(&mut c, &now, dt);
            self.report(&c, t);
            if matches!(c.reason, AdjustReason::Off | AdjustReason::Frozen) {
                return None;
            }
            let t_lift = t + lift_off_of(&x, c.t_to_touch, shift_min);
            let t_touch = t + c.t_to_touch;
            let moved = (c.footstep.r_sole_w - now.swing.to.r_sole_w).xy().norm() > REPLAN_EPS_M
                || (t_touch - now.swing.t_touch).abs() > REPLAN_EPS_S;
            if !moved {
                return None;
            }
            if let Ok((plan, timing)) =
                plan.replan_before_lift(t, &self.params, timing, c.footstep, t_lift, t_touch)
            {
                self.status.replans += 1;
                return Some(Adjusted {
                    plan,
                    timing,
                    committed: now.index,
                });
            }
            refused = true;
        }
        if refused {
            self.status.reason = AdjustReason::Refused;
        }
        None
    }

    /// The double support before swing `number` as planned (kept from its first tick); `None`
    /// when the plan is not in one blend up to the lift-off.
    fn ds_nominal_for(
        &mut self,
        plan: &Plan,
        number: usize,
        t: f64,
        now: &SwingAt,
    ) -> Option<DsNominal> {
        if let Some(d) = self.ds_nominal.filter(|d| d.number == number) {
            return Some(d);
        }
        let phase = plan
            .phases()
            .iter()
            .find(|p| p.t_start <= t && t < p.t_end)?;
        let DcmSegment::Blend { q } = phase.segment else {
            return None;
        };
        if (phase.t_end - now.swing.t_lift).abs() > 1e-9 {
            return None;
        }
        let d = DsNominal {
            number,
            blend: q,
            t0: phase.t_start,
            t_lift: now.swing.t_lift,
        };
        self.ds_nominal = Some(d);
        Some(d)
    }

    fn report(&mut self, c: &Capture, t: f64) {
        self.status.reason = c.reason;
        self.status.footstep_w = c.footstep.r_sole_w;
        self.status.t_touch = t + c.t_to_touch;
        self.status.gap_m = c.gap;
    }

    /// The recovery walk from rest (both feet down at `t`).
    fn at_rest(&mut self, plan: &Plan, t: f64, xi_w: &Vector3<f64>) -> Option<Adjusted> {
        let s = plan.sample(t);
        if s.phase_kind != PhaseKind::Rest || !(s.left.contact && s.right.contact) {
            return None;
        }
        let feet = InitialFeet {
            left: Footstep {
                side: Side::Left,
                r_sole_w: s.left.r_w,
                yaw: s.left.yaw,
            },
            right: Footstep {
                side: Side::Right,
                r_sole_w: s.right.r_w,
                yaw: s.right.yaw,
            },
        };
        let landed = plan.swings().iter().filter(|w| w.t_touch <= t).count();
        let sp = SafePoint {
            t,
            t_walk: t,
            committed: landed,
            placed: feet,
            state: [s.xi_w, s.xi_dot_w, s.xi_ddot_w],
            at_rest: false,
            last_side: None,
            com_w: plan.com_at(t),
        };
        // The recovery plan's b for each swing side: from a trial walk stepping in place (b does
        // not change when both footsteps move together).
        let r = self.recovery;
        let trial = |side: Side| {
            let (steps, tim) = self.recovery_steps(&feet, *feet.foot(side), r.t_swing);
            let p = plan.replan(&sp, &self.params, &steps, &tim).ok()?;
            Some(p.xi_eos().first()? - steps[0].r_sole_w)
        };
        let (b_l, b_r) = (trial(Side::Left)?, trial(Side::Right)?);
        let x = StandingInput {
            omega: plan.omega(),
            xi_w: *xi_w,
            feet,
            b_eos_w: [b_l, b_r],
            t_shift: r.t_shift,
            t_swing: r.t_swing,
            t_touch_to_eos: self.params.alpha_ds * self.params.t_ds,
        };
        let c = standing_step(&x, &self.lim);
        self.report(&c, t);
        if c.reason == AdjustReason::Off {
            return None;
        }
        let (steps, tim) = self.recovery_steps(&feet, c.footstep, c.t_to_touch - r.t_shift);
        let sp = SafePoint {
            last_side: Some(c.footstep.side.other()),
            ..sp
        };
        match plan.replan(&sp, &self.params, &steps, &tim) {
            Ok(new) => {
                self.status.replans += 1;
                let mut timing = [StepTiming::uniform(&self.params); MAX_STEPS];
                timing[..2].copy_from_slice(&tim);
                Some(Adjusted {
                    plan: new,
                    timing,
                    committed: landed,
                })
            }
            Err(_) => {
                self.status.reason = AdjustReason::Refused;
                None
            }
        }
    }

    /// The two footsteps of a recovery from `feet`: `first`, then the other foot beside it (the
    /// stance width apart, across `first`'s heading); the weight shift is the first footstep's
    /// double support, the swing `t_swing`.
    fn recovery_steps(
        &self,
        feet: &InitialFeet,
        first: Footstep,
        t_swing: f64,
    ) -> ([Footstep; 2], [StepTiming; 2]) {
        let p = &self.params;
        let other = first.side.other();
        let across = rot_z(first.yaw) * Vector3::new(0.0, other.sign() * self.width, 0.0);
        let second = Footstep {
            side: other,
            r_sole_w: first.r_sole_w + across,
            yaw: first.yaw,
        };
        let a = p.alpha_ds;
        let t_shift = self.recovery.t_shift;
        let first_timing = StepTiming {
            t_step: (1.0 - a) * t_shift + t_swing + a * p.t_ds,
            t_ds: t_shift,
            swing: super::walk_config::swing_for(feet.foot(first.side), &first, p.swing.height()),
            com_dz: 0.0,
        };
        let second_timing = StepTiming {
            swing: super::walk_config::swing_for(feet.foot(other), &second, p.swing.height()),
            ..StepTiming::uniform(p)
        };
        ([first, second], [first_timing, second_timing])
    }
}
