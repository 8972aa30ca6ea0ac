//! Blind terrain (issue 25 item 2): when the swing foot meets the ground it did not expect.
//!
//! - **Early**: a measured normal force above `force_n` in the last `early_window_s` of the swing
//!   makes the foot a contact from that tick on; the plan continues from the measured foothold
//!   (mc_rtc's lipm_walking accepts a touch-down in the last third of the single support;
//!   IHMC switches to the transfer on a detected touch-down).
//! - **Late**: no contact at the planned touch-down: the foot keeps descending ([`Descent`]: from
//!   rest, at most `v_max`, C² in time, stopping `depth_max` below the planned tread) while the
//!   DCM plan waits; the first tick with the force is the touch-down. Past the descent and
//!   `wait_max_s` more, the step is [`Touchdown::Missed`] (the ground is deeper than the bound).
//!
//! Pure functions of time and the measured force, tick-safe (no heap, no panic). A NaN force (not
//! measured) never makes a contact and never makes a foot late: without the F/T the plan's
//! timing holds, as in the paper.

use super::swing::smooth5;

/// The continued descent of a late foot below its planned tread (z offset ≤ 0 from the end of
/// its swing, in time since the planned touch-down): the speed rises from 0 to `v` over
/// `t_ramp` (a quintic smoothstep of the speed: the acceleration is continuous and the swing
/// ends at rest, so the foot reference stays C²), holds, and falls back to 0 over `t_ramp`
/// to stop exactly `depth_max` down. When the depth is too small for the full speed, `v` is
/// lowered to `depth_max / t_ramp` (no cruise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Descent {
    pub v_max: f64,
    pub t_ramp: f64,
    pub depth_max: f64,
}

/// `∫₀ᵘ s(w) dw` of the quintic smoothstep `s`: `2.5u⁴ − 3u⁵ + u⁶` (u clamped to [0, 1]; 1/2 at 1).
fn smooth5_integral(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    let u4 = u * u * u * u;
    u4 * (2.5 + u * (-3.0 + u))
}

impl Descent {
    /// The speed actually used (≤ `v_max`).
    fn speed(&self) -> f64 {
        self.v_max.min(self.depth_max / self.t_ramp)
    }

    /// When the foot stops at `depth_max` (s after the planned touch-down).
    pub fn duration(&self) -> f64 {
        let v = self.speed();
        if v <= 0.0 {
            return 0.0;
        }
        // Two ramps cover v·t_ramp; the cruise the rest.
        2.0 * self.t_ramp + (self.depth_max - v * self.t_ramp) / v
    }

    /// `[z, ż, z̈]` of the foot below its planned tread at `t` s after the planned touch-down
    /// (`t ≤ 0`: 0; after [`Descent::duration`]: `−depth_max` at rest).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let (v, tr) = (self.speed(), self.t_ramp);
        if !(t > 0.0 && v > 0.0) {
            return [0.0, 0.0, 0.0];
        }
        let t_end = self.duration();
        let t_cruise_end = t_end - tr;
        if t < tr {
            let s = smooth5(t / tr);
            [
                -v * tr * smooth5_integral(t / tr),
                -v * s[0],
                -v * s[1] / tr,
            ]
        } else if t < t_cruise_end {
            [-v * (0.5 * tr + (t - tr)), -v, 0.0]
        } else if t < t_end {
            // The mirror of the first ramp: speed v (1 − s(w)), w from 0 to 1.
            let w = (t - t_cruise_end) / tr;
            let s = smooth5(w);
            let z0 = -v * (0.5 * tr + (t_cruise_end - tr));
            [
                z0 - v * tr * (w - smooth5_integral(w)),
                -v * (1.0 - s[0]),
                v * s[1] / tr,
            ]
        } else {
            [-self.depth_max, 0.0, 0.0]
        }
    }
}

/// The touch-down settings (`[control.blind]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TouchdownLimits {
    /// Normal force that makes a contact (N).
    pub force_n: f64,
    /// An early contact counts in this last part of the swing (s).
    pub early_window_s: f64,
    /// The late foot's descent.
    pub descent: Descent,
    /// How long a late foot may rest at `depth_max` before the step is missed (s).
    pub wait_max_s: f64,
}

/// Where one swing stands with respect to the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Touchdown {
    /// In the air, before the early window (forces ignored: a brushing foot is not a contact).
    Swinging,
    /// In the early window or at the planned time, no contact yet.
    Descending,
    /// A contact before the planned touch-down, at `t` (latched for the step).
    Early { t: f64 },
    /// Past the planned touch-down, no contact: the foot keeps descending, the plan waits;
    /// `t_over` s late.
    Late { t_over: f64 },
    /// A contact at or after the planned touch-down, `t_over` s late (0: on time).
    Landed { t_over: f64 },
    /// No contact by the end of the descent and the wait.
    Missed,
}

impl Touchdown {
    /// The telemetry's code: 0 swinging, 1 descending, 2 early, 3 late, 4 landed, 5 missed.
    pub fn code(&self) -> u8 {
        match self {
            Touchdown::Swinging => 0,
            Touchdown::Descending => 1,
            Touchdown::Early { .. } => 2,
            Touchdown::Late { .. } => 3,
            Touchdown::Landed { .. } => 4,
            Touchdown::Missed => 5,
        }
    }

    /// The foot carries load from now on (the contact switches).
    pub fn is_contact(&self) -> bool {
        matches!(
            self,
            Touchdown::Early { .. } | Touchdown::Landed { .. } | Touchdown::Missed
        )
    }
}

/// The touch-down state of the current swing, latched per step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TouchdownTracker {
    /// The step (plan footstep index) and its latched contact, if any.
    latched: Option<(usize, Touchdown)>,
}

impl TouchdownTracker {
    /// The state of swing `step` (touch-down planned at `t_touch`) at time `t` with the swing
    /// foot's measured normal force `f_n` (N; NaN: not measured). A contact, once made, stays
    /// for the step; a new step starts afresh.
    pub fn update(
        &mut self,
        step: usize,
        t: f64,
        t_touch: f64,
        f_n: f64,
        lim: &TouchdownLimits,
    ) -> Touchdown {
        if let Some((s, d)) = self.latched {
            if s == step {
                return d;
            }
            self.latched = None;
        }
        let dt = t - t_touch;
        let force = f_n > lim.force_n;
        let state = if dt < -lim.early_window_s {
            Touchdown::Swinging
        } else if f_n.is_nan() {
            // Not measured: the plan's timing.
            if dt < 0.0 {
                Touchdown::Descending
            } else {
                Touchdown::Landed { t_over: 0.0 }
            }
        } else if dt < 0.0 {
            if force {
                Touchdown::Early { t }
            } else {
                Touchdown::Descending
            }
        } else if force {
            Touchdown::Landed { t_over: dt }
        } else if dt <= lim.descent.duration() + lim.wait_max_s {
            Touchdown::Late { t_over: dt }
        } else {
            Touchdown::Missed
        };
        if state.is_contact() {
            self.latched = Some((step, state));
        }
        state
    }
}

/// The plan time a late foot holds at: just before its planned touch-down, so the sample is the
/// single support's last (the stance's exponential: the desired VRP on the stance foot, the
/// desired DCM and its rate where the double support would start).
pub const HOLD_BEFORE_TOUCH_S: f64 = 1e-9;

/// A late foot in the tick (`control.gains.descent`): the plan time the waits have taken and the
/// touch-down state of the last swing whose planned touch-down has come.
///
/// The plan waits by holding its time: while the swing foot that should have landed has no
/// contact, the plan is sampled at [`HOLD_BEFORE_TOUCH_S`] before its touch-down (the desired DCM
/// held, its rate and the desired VRP the stance's as they were: the reference is continuous and
/// the feed-forward VRP does not move; the DCM feedback keeps the measured DCM near the held one
/// with the CoP on the stance sole) and the foot goes on down ([`Descent`]); the tick that
/// measures the force is the touch-down and the plan resumes there, `lag_s` later than planned.
/// Re-timing the plan's later segments instead (the re-plan path with a later touch-down)
/// re-solves the backward recursion with a longer stance segment: the desired DCM moves at the
/// swap each tick the wait grows (a jump of `(ξ − v)(1 − e^{−ωΔ})`), which a hold does not.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LateFoot {
    /// Plan time lost to waits so far (s): the plan is sampled at `t − lag_s`.
    pub lag_s: f64,
    tracker: TouchdownTracker,
    /// The current swing is being waited for.
    holding: bool,
}

/// What [`LateFoot::plan_time`] decided for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LateStatus {
    /// The plan time to sample (s).
    pub t_plan: f64,
    /// The touch-down state of the last swing whose planned touch-down has come
    /// ([`Touchdown::Swinging`] before the first one).
    pub touchdown: Touchdown,
    /// While late, the foot's continued descent below its planned tread (`[z, ż, z̈]`, m, m/s,
    /// m/s²: [`Descent::at`]).
    pub late: Option<[f64; 3]>,
}

impl LateFoot {
    /// The plan time of the tick at `t` (s since the hand-over) for `plan` (its footsteps numbered
    /// from `step_base` across re-plans) with the feet's measured normal forces `f_n` (N, right
    /// first; NaN: not measured, the plan's timing). Tick-safe: no heap, no panic.
    pub fn plan_time(
        &mut self,
        plan: &super::Plan,
        step_base: usize,
        t: f64,
        f_n: &[f64; 2],
        lim: &TouchdownLimits,
    ) -> LateStatus {
        let tau = t - self.lag_s;
        let swings = plan.swings();
        let due = swings.partition_point(|w| w.t_touch <= tau);
        let Some(w) = due.checked_sub(1).and_then(|k| swings.get(k)) else {
            self.holding = false;
            return LateStatus {
                t_plan: tau,
                touchdown: Touchdown::Swinging,
                late: None,
            };
        };
        let f = match w.to.side {
            super::Side::Right => f_n[0],
            super::Side::Left => f_n[1],
        };
        let state = self
            .tracker
            .update(step_base + due - 1, tau, w.t_touch, f, lim);
        if let Touchdown::Late { t_over } = state {
            self.holding = true;
            return LateStatus {
                t_plan: w.t_touch - HOLD_BEFORE_TOUCH_S,
                touchdown: state,
                late: Some(lim.descent.at(t_over)),
            };
        }
        let mut t_plan = tau;
        if self.holding && state.is_contact() {
            // The touch-down (or the bound passed): the plan resumes at the planned touch-down.
            self.holding = false;
            self.lag_s += tau - w.t_touch;
            t_plan = w.t_touch;
        }
        LateStatus {
            t_plan,
            touchdown: state,
            late: None,
        }
    }
}
