//! Step adjustment (issue 25, docs/walking.md "Step adjustment"): where the swinging foot must
//! land, and how soon, for the measured DCM to be captured. Closed-form geometry each tick, no
//! iteration and no heap (IHMC's one-step capture region, with Khadiv et al.'s `τ = e^{ωT}` that
//! makes the step time enter linearly).
//!
//! In the stance sole frame (x forward, y left, origin at the stance sole frame): with the CoP
//! anywhere in the rectangle `C` for the time `T` to the end of the stance's VRP segment, the DCM
//! there is `ξ_T = ξ τ − (τ − 1) c̄` with `τ = e^{ωT}` and `c̄ ∈ C` (the exponentially weighted
//! mean of the CoP path, so any path in `C` gives a `c̄` in `C`). The rest of the plan expects the
//! DCM there at `p + b` (`b`: the plan's end-of-segment DCM minus the footstep, unchanged when
//! this footstep and every later one move together), so a footstep `p` captures the DCM iff
//!
//! `p ∈ R(τ) = ξ τ − b − (τ − 1) C`,
//!
//! a rectangle whose sides are affine in `τ`. With the reach rectangle `K` (leg reach, step
//! length and width limits, a minimum width so the legs do not cross):
//! 1. the `τ` for which `R(τ) ∩ K` is not empty form an interval (two linear inequalities in `τ`
//!    per axis, intersected with the step-time bounds): closed form;
//! 2. `τ* = clamp(τ_nominal, interval)`: the step time changes only when the planned one
//!    cannot capture;
//! 3. `p* =` the point of `R(τ*) ∩ K` nearest the planned footstep (a clamp per axis).
//!
//! When no `τ` works, one step cannot capture: `τ*` minimises the gap between `R(τ)` and `K`
//! (convex and piecewise linear in `τ`, so its minimum is at one of at most four breakpoints or
//! a bound: six evaluations), and `p*` is the point of `K` nearest `R(τ*)`: the largest step the
//! reach allows (reason [`AdjustReason::Reach`]); the next step's adjustment goes on from there.

use nalgebra::Vector3;

use super::footsteps::{Footstep, InitialFeet, Side};
use super::swing::rot_z;
use super::walk_config::{check_step, LegReach, StepCheck, WalkLimits};
use super::StepTiming;
use crate::contact::SoleRect;

/// A closed interval `[lo, hi]` (m or s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    /// `v` clamped into the interval (`lo` when `lo > hi`).
    #[inline]
    pub fn clamp(&self, v: f64) -> f64 {
        v.min(self.hi).max(self.lo)
    }

    /// The distance from `v` to the interval (0 inside).
    #[inline]
    fn gap_to(&self, v: f64) -> f64 {
        (self.lo - v).max(v - self.hi).max(0.0)
    }
}

/// An axis-aligned rectangle in a sole frame (x forward, y left) [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x: Interval,
    pub y: Interval,
}

impl Rect {
    /// `[x_min, x_max] × [y_min, y_max]`.
    pub const fn new(x_min: f64, x_max: f64, y_min: f64, y_max: f64) -> Self {
        Rect {
            x: Interval {
                lo: x_min,
                hi: x_max,
            },
            y: Interval {
                lo: y_min,
                hi: y_max,
            },
        }
    }

    /// The rectangle mirrored in y (left ↔ right).
    pub fn mirrored(&self) -> Self {
        Rect::new(self.x.lo, self.x.hi, -self.y.hi, -self.y.lo)
    }

    fn axis(&self, k: usize) -> &Interval {
        if k == 0 {
            &self.x
        } else {
            &self.y
        }
    }
}

/// Why the adjustment did what it did (the tick report's and the telemetry's code).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdjustReason {
    /// Not running: off, double support, or no swing.
    #[default]
    Off = 0,
    /// The planned footstep captures the DCM (or the move would be within the deadband).
    Nominal = 1,
    /// The footstep moved, the step time as planned.
    Moved = 2,
    /// The footstep moved and the step time changed (the planned time could not capture).
    Retimed = 3,
    /// One step cannot capture the DCM: the footstep is at the reach limit nearest the capture
    /// region (the next steps go on adjusting).
    Reach = 4,
    /// The last `t_freeze` of the swing: the footstep and timing stay as they are.
    Frozen = 5,
    /// Standing: the DCM left the support and a step was planned.
    Standing = 6,
    /// The planner refused the adjusted plan: the plan goes on as it was.
    Refused = 7,
}

impl AdjustReason {
    /// The wire code.
    pub fn code(self) -> u32 {
        self as u32
    }
}

/// The adjustment's bounds, fixed at setup ([`AdjustLimits::from_walk`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdjustLimits {
    /// The CoP region `C` of the stance sole the capture assumes (sole frame): the sole
    /// rectangle less a margin, so that the DCM feedback keeps some room.
    pub cop: Rect,
    /// Where a left swing foot may land in the frame of the right stance sole (`K`; mirrored in
    /// y for a right swing foot): `|x| ≤` the step length the leg reaches, `y` between the
    /// minimum width (no crossing: the soles keep `min_sole_gap`) and the widest step reached.
    pub reach_left: Rect,
    /// The swing may touch down no earlier than this after its lift-off (s),
    pub t_swing_min: f64,
    /// nor before this fraction of its planned duration (1: never sooner than planned).
    pub swing_ratio_min: f64,
    /// Nor later than this multiple of its planned duration (≥ 1).
    pub swing_stretch_max: f64,
    /// No adjustment in the last `t_freeze` s before the planned touch-down.
    pub t_freeze: f64,
    /// Footstep moves up to this are not made; longer ones are shortened by it (m), so the
    /// adjusted footstep is continuous in the DCM.
    pub deadband: f64,
}

/// What the capture computation needs at one tick of a single support (world quantities).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureInput {
    /// `ω_X` (1/s).
    pub omega: f64,
    /// The measured DCM (world; x and y are used).
    pub xi_w: Vector3<f64>,
    /// The stance foot.
    pub stance: Footstep,
    /// The swinging foot's footstep as planned (before any adjustment); its side swings.
    pub planned: Footstep,
    /// The plan's DCM at the end of this stance's VRP segment minus the planned footstep
    /// (world; x and y are used).
    pub b_eos_w: Vector3<f64>,
    /// Time since the lift-off (s).
    pub t_since_lift: f64,
    /// Planned time from now to the touch-down (s).
    pub t_to_touch: f64,
    /// Time from the touch-down to the end of the VRP segment (the plan's `α_DS t_ds`) (s).
    pub t_touch_to_eos: f64,
}

/// The adjusted step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capture {
    /// Where the swing foot lands: the planned footstep moved in x, y (z and yaw as planned).
    pub footstep: Footstep,
    /// Time from now to the touch-down (s).
    pub t_to_touch: f64,
    pub reason: AdjustReason,
    /// Distance from the footstep (before the deadband) to the capture region (m; 0: one step
    /// captures the DCM).
    pub gap: f64,
}

impl Capture {
    /// One step captures the DCM.
    pub fn captured(&self) -> bool {
        self.gap == 0.0
    }

    /// The footstep's move from the planned one (world).
    pub fn shift_w(&self, planned: &Footstep) -> Vector3<f64> {
        self.footstep.r_sole_w - planned.r_sole_w
    }
}

/// One axis of `R(τ)`: `lo(τ) = m_lo τ + q_lo`, `hi(τ) = m_hi τ + q_hi` (stance frame).
#[derive(Clone, Copy, Debug)]
struct AxisRegion {
    m_lo: f64,
    q_lo: f64,
    m_hi: f64,
    q_hi: f64,
}

impl AxisRegion {
    /// `ξ τ − b − (τ − 1) [c_lo, c_hi]` on one axis.
    fn new(xi: f64, b: f64, c: &Interval) -> Self {
        AxisRegion {
            m_lo: xi - c.hi,
            q_lo: c.hi - b,
            m_hi: xi - c.lo,
            q_hi: c.lo - b,
        }
    }

    fn at(&self, tau: f64) -> Interval {
        Interval {
            lo: self.m_lo * tau + self.q_lo,
            hi: self.m_hi * tau + self.q_hi,
        }
    }

    /// The gap between `R(τ)` and `k` on this axis (0 when they overlap).
    fn gap(&self, tau: f64, k: &Interval) -> f64 {
        let r = self.at(tau);
        (r.lo - k.hi).max(k.lo - r.hi).max(0.0)
    }

    /// Narrows `tau` to the `τ` with `lo(τ) ≤ k.hi` and `hi(τ) ≥ k.lo`.
    fn feasible(&self, k: &Interval, tau: &mut Interval) {
        narrow(self.m_lo, k.hi - self.q_lo, tau);
        narrow(-self.m_hi, self.q_hi - k.lo, tau);
    }

    /// The `τ` where this axis's gap has a kink: `lo(τ) = k.hi`, `hi(τ) = k.lo`.
    fn kinks(&self, k: &Interval) -> [f64; 2] {
        [
            (k.hi - self.q_lo) / self.m_lo,
            (k.lo - self.q_hi) / self.m_hi,
        ]
    }
}

/// Narrows `tau` to `m τ ≤ r` (empty: `lo > hi`).
fn narrow(m: f64, r: f64, tau: &mut Interval) {
    if m > 0.0 {
        tau.hi = tau.hi.min(r / m);
    } else if m < 0.0 {
        tau.lo = tau.lo.max(r / m);
    } else if r < 0.0 {
        tau.lo = f64::INFINITY;
    }
}

/// The `τ` bounds of the step from the timing bounds, and the nominal `τ` (clamped in). Before
/// the lift-off (`t_since_lift < 0`) the lift-off may come sooner, down to `t_shift_min` from
/// now (clamped to `[0, −t_since_lift]`; `∞`: never sooner than planned).
fn tau_bounds(x: &CaptureInput, lim: &AdjustLimits, t_shift_min: f64) -> (Interval, f64) {
    let planned = x.t_since_lift + x.t_to_touch;
    let lead = (-x.t_since_lift).max(0.0);
    let sooner = lead - t_shift_min.clamp(0.0, lead);
    let t_min = (lim.t_swing_min.max(lim.swing_ratio_min * planned) - x.t_since_lift - sooner)
        .max(lim.t_freeze);
    let t_max = (lim.swing_stretch_max * planned - x.t_since_lift).max(t_min);
    let t = Interval {
        lo: t_min,
        hi: t_max,
    };
    let tau = |t: f64| (x.omega * (t + x.t_touch_to_eos)).exp();
    (
        Interval {
            lo: tau(t.lo),
            hi: tau(t.hi),
        },
        tau(t.clamp(x.t_to_touch)),
    )
}

/// The step time of `τ` (s from now to the touch-down).
fn t_of_tau(x: &CaptureInput, tau: f64) -> f64 {
    tau.ln() / x.omega - x.t_touch_to_eos
}

/// The lift-off (s from now) of a step [`capture_before_lift`] timed `t_to_touch` from now: as
/// late as the planned swing allows (the double support shortened before the swing), not
/// later than planned (`−x.t_since_lift`), not before `t_shift_min`.
pub fn lift_off_of(x: &CaptureInput, t_to_touch: f64, t_shift_min: f64) -> f64 {
    let lead = (-x.t_since_lift).max(0.0);
    let swing = x.t_since_lift + x.t_to_touch;
    (t_to_touch - swing)
        .min(lead)
        .max(t_shift_min.clamp(0.0, lead))
}

/// `τ` in `bounds` that minimises the L1 gap between `R(τ)` and `k` (ties: nearest `tau_nom`).
fn least_gap_tau(axes: &[AxisRegion; 2], k: &Rect, bounds: &Interval, tau_nom: f64) -> f64 {
    let [x_kinks, y_kinks] = [axes[0].kinks(&k.x), axes[1].kinks(&k.y)];
    let candidates = [
        bounds.lo, bounds.hi, x_kinks[0], x_kinks[1], y_kinks[0], y_kinks[1],
    ];
    let gap = |tau: f64| axes[0].gap(tau, &k.x) + axes[1].gap(tau, &k.y);
    let mut best = (f64::INFINITY, f64::INFINITY, bounds.lo);
    for c in candidates {
        if !(c.is_finite() && bounds.lo <= c && c <= bounds.hi) {
            continue;
        }
        let key = (gap(c), (c - tau_nom).abs());
        if key.0 < best.0 - 1e-12 || (key.0 <= best.0 + 1e-12 && key.1 < best.1) {
            best = (key.0, key.1, c);
        }
    }
    best.2
}

/// The capture computation of the module doc, one tick of a single support. Bounded: a fixed
/// sequence of arithmetic, six candidate `τ` at most; no allocation, no panic (non-finite
/// inputs give the planned footstep with reason [`AdjustReason::Off`]).
pub fn capture(x: &CaptureInput, lim: &AdjustLimits) -> Capture {
    capture_before_lift(x, lim, f64::INFINITY)
}

/// [`capture`] of a swing still to come (`x.t_since_lift < 0`: the lift-off `−t_since_lift`
/// from now, the feet both down), whose lift-off may also come sooner, down to `t_shift_min`
/// from now (the double support shortened; `∞`, or in single support: never sooner). The step
/// time returned is to the touch-down; the swing keeps its planned length while the shorter
/// double support suffices (the caller splits it: [`lift_off_of`]).
pub fn capture_before_lift(x: &CaptureInput, lim: &AdjustLimits, t_shift_min: f64) -> Capture {
    let planned = Capture {
        footstep: x.planned,
        t_to_touch: x.t_to_touch,
        reason: AdjustReason::Off,
        gap: 0.0,
    };
    let finite = x.xi_w.iter().chain(x.b_eos_w.iter()).all(|v| v.is_finite())
        && [x.omega, x.t_since_lift, x.t_to_touch, x.t_touch_to_eos]
            .iter()
            .all(|v| v.is_finite());
    if !(finite && x.omega > 0.0) {
        return planned;
    }
    if x.t_to_touch <= lim.t_freeze {
        return Capture {
            reason: AdjustReason::Frozen,
            ..planned
        };
    }
    // Stance frame.
    let rot_t = rot_z(x.stance.yaw).transpose();
    let xi = rot_t * (x.xi_w - x.stance.r_sole_w);
    let b = rot_t * x.b_eos_w;
    let p_plan = rot_t * (x.planned.r_sole_w - x.stance.r_sole_w);
    let k = match x.planned.side {
        Side::Left => lim.reach_left,
        Side::Right => lim.reach_left.mirrored(),
    };
    let axes = [
        AxisRegion::new(xi.x, b.x, &lim.cop.x),
        AxisRegion::new(xi.y, b.y, &lim.cop.y),
    ];
    let (bounds, tau_nom) = tau_bounds(x, lim, t_shift_min);
    let mut feasible = bounds;
    axes[0].feasible(&k.x, &mut feasible);
    axes[1].feasible(&k.y, &mut feasible);
    let captured = feasible.lo <= feasible.hi;
    let tau = if captured {
        feasible.clamp(tau_nom)
    } else {
        least_gap_tau(&axes, &k, &bounds, tau_nom)
    };
    let (p, gap) = nearest_footstep(&axes, &k, tau, &p_plan);
    let t_to_touch = t_of_tau(x, tau);
    let retimed = (t_to_touch - x.t_to_touch).abs() > 1e-9;
    let reason = match (captured, retimed) {
        (false, _) => AdjustReason::Reach,
        (true, true) => AdjustReason::Retimed,
        (true, false) => AdjustReason::Moved,
    };
    let (p, reason) = deadband(p, &p_plan, &k, lim.deadband, reason);
    let r_sole_w = x.stance.r_sole_w + rot_z(x.stance.yaw) * p;
    Capture {
        footstep: Footstep {
            r_sole_w: Vector3::new(r_sole_w.x, r_sole_w.y, x.planned.r_sole_w.z),
            ..x.planned
        },
        t_to_touch,
        reason,
        gap,
    }
}

/// Per axis (stance frame): the point nearest the planned footstep `p_plan` in `R(τ) ∩ K`, or
/// the point of `K` nearest `R(τ)` when they do not meet; and its distance to `R(τ)` (m).
fn nearest_footstep(
    axes: &[AxisRegion; 2],
    k: &Rect,
    tau: f64,
    p_plan: &Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let mut p = *p_plan;
    let mut gap2 = 0.0;
    for (a, region) in axes.iter().enumerate() {
        let (r, ka) = (region.at(tau), k.axis(a));
        let overlap = Interval {
            lo: r.lo.max(ka.lo),
            hi: r.hi.min(ka.hi),
        };
        p[a] = if overlap.lo <= overlap.hi {
            overlap.clamp(p_plan[a])
        } else if r.lo > ka.hi {
            ka.hi
        } else {
            ka.lo
        };
        gap2 += r.gap_to(p[a]).powi(2);
    }
    (p, gap2.sqrt())
}

/// The deadband `band`, continuous: moves of `p` from `p_plan` up to it are not made (a move
/// reason becomes [`AdjustReason::Nominal`]), longer ones are shortened by it (towards the
/// planned footstep; when that is inside the reach `k` the result stays inside).
fn deadband(
    p: Vector3<f64>,
    p_plan: &Vector3<f64>,
    k: &Rect,
    band: f64,
    reason: AdjustReason,
) -> (Vector3<f64>, AdjustReason) {
    let d = p - p_plan;
    let dn = d.xy().norm();
    if !(k.x.gap_to(p_plan.x) == 0.0 && k.y.gap_to(p_plan.y) == 0.0) {
        return (p, reason);
    }
    if dn <= band {
        let reason = if reason == AdjustReason::Moved {
            AdjustReason::Nominal
        } else {
            reason
        };
        (*p_plan, reason)
    } else {
        (p_plan + d * (1.0 - band / dn), reason)
    }
}

/// The adjustment's settings (`[control.step_adjust]`; docs/walking.md "Step adjustment").
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdjustConfig {
    /// On in the `robust` preset, off in `paper`.
    pub enabled: bool,
    /// The capture assumes the CoP within the stance sole less this margin (m): the DCM
    /// feedback keeps the rest (IHMC shrinks Atlas's sole by 1–5 cm; HOAP-2's is 98 × 63 mm).
    pub cop_margin_m: f64,
    /// Footstep moves up to this are not made, longer ones shortened by it (m).
    pub deadband_m: f64,
    /// No adjustment in the last `freeze_s` of a swing (IHMC: 0.02 s).
    pub freeze_s: f64,
    /// The shortest swing the adjustment may make (s); NaN: the walk's `min_single_support`.
    pub swing_min_s: f64,
    /// Nor shorter than this fraction of the planned swing (0…1; 1: never sooner). The swing
    /// foot then moves faster than planned: HOAP-2's swing knee already reaches 8 rad/s in the
    /// paper's walk (its URDF limit is 5 rad/s), and shortened swings blew the joint velocities
    /// up in pybullet (docs/step-adjustment.md).
    pub swing_ratio_min: f64,
    /// The longest swing, as a multiple of the planned one (≥ 1; 1: never slower).
    pub swing_stretch_max: f64,
}

impl Default for AdjustConfig {
    /// Off; when enabled: 10 mm CoP margin (twice the CoP hold's inset), 5 mm deadband, frozen
    /// in the last 20 ms, swings down to the walk's shortest single support, never slower.
    fn default() -> Self {
        AdjustConfig {
            enabled: false,
            cop_margin_m: 0.010,
            deadband_m: 0.005,
            freeze_s: 0.020,
            swing_min_s: f64::NAN,
            swing_ratio_min: 1.0,
            swing_stretch_max: 1.0,
        }
    }
}

/// Why the adjustment's settings are unusable (setup), naming the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AdjustError {
    #[error("step_adjust.{field} = {value}: {why}")]
    Field {
        field: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("step_adjust: no footstep beside the stance foot is within the walk's limits and the leg's reach (checked at the stance width {width} m)")]
    NoReach { width: f64 },
}

fn field(field: &'static str, value: f64, why: &'static str) -> AdjustError {
    AdjustError::Field { field, value, why }
}

impl AdjustConfig {
    fn check(&self, sole: &SoleRect) -> Result<(), AdjustError> {
        let half = 0.5 * sole.length().min(sole.width());
        if !(self.cop_margin_m.is_finite() && (0.0..half).contains(&self.cop_margin_m)) {
            return Err(field(
                "cop_margin_m",
                self.cop_margin_m,
                "must be >= 0 and below half the sole's width",
            ));
        }
        for (name, v) in [("deadband_m", self.deadband_m), ("freeze_s", self.freeze_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(field(name, v, "must be finite and >= 0"));
            }
        }
        if !(self.swing_min_s.is_nan() || (self.swing_min_s.is_finite() && self.swing_min_s > 0.0))
        {
            return Err(field(
                "swing_min_s",
                self.swing_min_s,
                "must be > 0 (or NaN: the walk's min_single_support)",
            ));
        }
        if !(0.0..=1.0).contains(&self.swing_ratio_min) {
            return Err(field(
                "swing_ratio_min",
                self.swing_ratio_min,
                "must be in [0, 1]",
            ));
        }
        if !(self.swing_stretch_max.is_finite() && self.swing_stretch_max >= 1.0) {
            return Err(field(
                "swing_stretch_max",
                self.swing_stretch_max,
                "must be finite and >= 1",
            ));
        }
        Ok(())
    }
}

/// Largest `v` in `[lo, hi]` with `ok(v)` (bisection, 40 halvings; `None` when not even `lo`).
fn largest(lo: f64, hi: f64, ok: impl Fn(f64) -> bool) -> Option<f64> {
    if !ok(lo) {
        return None;
    }
    if ok(hi) {
        return Some(hi);
    }
    let (mut a, mut b) = (lo, hi);
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if ok(m) {
            a = m;
        } else {
            b = m;
        }
    }
    Some(a)
}

/// The reach rectangle `K` of a left swing foot in the right stance sole's frame: every corner
/// passes the walk's own footstep check ([`check_step`]: step length and width, sole gap, both
/// legs' reach) at equal yaw and height, so the whole rectangle does (the reach region is
/// convex); `y` from the minimum width (the soles `min_sole_gap` apart at any x) outwards, the
/// outer width chosen among 48 for the largest area.
pub fn reach_rect(
    limits: &WalkLimits,
    reach: &LegReach,
    timing: &StepTiming,
    width: f64,
) -> Result<Rect, AdjustError> {
    let stance = Footstep::new(Side::Right, Vector3::zeros());
    let ok = |x: f64, y: f64| {
        let mut placed = InitialFeet {
            left: Footstep::new(Side::Left, Vector3::new(0.0, width, 0.0)),
            right: stance,
        };
        let step = StepCheck {
            prev_side: Some(Side::Right),
            timing,
            next_t_ds: timing.t_ds,
            alpha_ds: 0.5,
            prev_com_dz: 0.0,
        };
        let f = Footstep::new(Side::Left, Vector3::new(x, y, 0.0));
        check_step(limits, reach, &mut placed, &f, &step).is_ok()
    };
    let y_min = reach.sole.width() + limits.min_sole_gap + 1e-9;
    let y_top = largest(y_min, limits.max_step_width, |y| ok(0.0, y))
        .ok_or(AdjustError::NoReach { width })?;
    let mut best: Option<(f64, Rect)> = None;
    for j in 1..=48 {
        let y_max = y_min + (y_top - y_min) * j as f64 / 48.0;
        let corners_ok = |x: f64| [-x, x].iter().all(|&x| ok(x, y_min) && ok(x, y_max));
        if let Some(x_max) = largest(0.0, limits.max_step_length, corners_ok) {
            let area = x_max * (y_max - y_min);
            if best.is_none_or(|(a, _)| area > a) {
                best = Some((area, Rect::new(-x_max, x_max, y_min, y_max)));
            }
        }
    }
    best.map(|(_, r)| r).ok_or(AdjustError::NoReach { width })
}

impl AdjustLimits {
    /// The bounds of the walk: the CoP region from the sole less `cfg.cop_margin_m`, the reach
    /// rectangle of [`reach_rect`] (checked with `timing`, the walk's step timing, from feet
    /// `width` apart), the swing bounds from `cfg` (`swing_min_s` NaN: `limits.min_single_support`).
    pub fn from_walk(
        cfg: &AdjustConfig,
        limits: &WalkLimits,
        reach: &LegReach,
        timing: &StepTiming,
        width: f64,
    ) -> Result<Self, AdjustError> {
        let sole = &reach.sole;
        cfg.check(sole)?;
        let m = cfg.cop_margin_m;
        Ok(AdjustLimits {
            cop: Rect::new(
                sole.x_min + m,
                sole.x_max - m,
                sole.y_min + m,
                sole.y_max - m,
            ),
            reach_left: reach_rect(limits, reach, timing, width)?,
            t_swing_min: if cfg.swing_min_s.is_nan() {
                limits.min_single_support
            } else {
                cfg.swing_min_s
            },
            swing_ratio_min: cfg.swing_ratio_min,
            swing_stretch_max: cfg.swing_stretch_max,
            t_freeze: cfg.freeze_s,
            deadband: cfg.deadband_m,
        })
    }
}

/// A step from standing (both feet down) for a DCM the ankles cannot hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandingInput {
    /// `ω_X` (1/s).
    pub omega: f64,
    /// The measured DCM (world).
    pub xi_w: Vector3<f64>,
    /// The feet where they stand.
    pub feet: InitialFeet,
    /// Per swing side (left, right): the recovery plan's DCM at the end of the stance segment
    /// minus its footstep (see [`CaptureInput::b_eos_w`]).
    pub b_eos_w: [Vector3<f64>; 2],
    /// From now to the lift-off (the weight shift onto the stance foot) and the swing (s).
    pub t_shift: f64,
    pub t_swing: f64,
    /// Touch-down to the end of the stance's VRP segment (s).
    pub t_touch_to_eos: f64,
}

/// The capture step from standing: each foot in turn as the swing foot (the other the stance,
/// the step planned in place, the lift-off `t_shift` from now), [`capture`] for each, and the
/// better one: one that captures before one that does not, then the shorter move (or the
/// smaller gap). Its reason is [`AdjustReason::Standing`]. The CoP is assumed on the stance
/// sole during the weight shift too (conservative: in double support it may use both).
pub fn standing_step(x: &StandingInput, lim: &AdjustLimits) -> Capture {
    let one = |side: Side, b: Vector3<f64>| {
        let input = CaptureInput {
            omega: x.omega,
            xi_w: x.xi_w,
            stance: *x.feet.foot(side.other()),
            planned: *x.feet.foot(side),
            b_eos_w: b,
            // The lift-off is `t_shift` ahead: a negative time since it.
            t_since_lift: -x.t_shift,
            t_to_touch: x.t_shift + x.t_swing,
            t_touch_to_eos: x.t_touch_to_eos,
        };
        let c = capture(&input, lim);
        let d = c.shift_w(&input.planned).xy().norm();
        (c, d)
    };
    let (l, dl) = one(Side::Left, x.b_eos_w[0]);
    let (r, dr) = one(Side::Right, x.b_eos_w[1]);
    let left_better = match (l.captured(), r.captured()) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => dl <= dr,
        (false, false) => l.gap <= r.gap,
    };
    let best = if left_better { l } else { r };
    Capture {
        reason: if best.reason == AdjustReason::Off {
            AdjustReason::Off
        } else {
            AdjustReason::Standing
        },
        ..best
    }
}

/// The capture computation's input at `t` of `plan` from the measured DCM `xi_w`, for the swing
/// in the air whose footstep was `planned` before any adjustment (`None` when no swing is in
/// the air). `b` is the plan's recursion at the stance's segment end against its current
/// footstep (the same for the planned one: later footsteps move with it).
pub fn capture_input(
    plan: &super::Plan,
    t: f64,
    xi_w: &Vector3<f64>,
    planned: &Footstep,
) -> Option<CaptureInput> {
    Some(capture_input_of(plan, &plan.swing_at(t)?, t, xi_w, planned))
}

/// [`capture_input`] for the swing `now` of `plan` (in the air, or still to come: then
/// `t_since_lift < 0`).
pub fn capture_input_of(
    plan: &super::Plan,
    now: &super::replan_swing::SwingAt,
    t: f64,
    xi_w: &Vector3<f64>,
    planned: &Footstep,
) -> CaptureInput {
    CaptureInput {
        omega: plan.omega(),
        xi_w: *xi_w,
        stance: now.stance,
        planned: Footstep {
            r_sole_w: Vector3::new(
                planned.r_sole_w.x,
                planned.r_sole_w.y,
                now.swing.to.r_sole_w.z,
            ),
            ..now.swing.to
        },
        b_eos_w: now.xi_eos_w - now.swing.to.r_sole_w,
        t_since_lift: t - now.swing.t_lift,
        t_to_touch: now.swing.t_touch - t,
        t_touch_to_eos: now.t_eos - now.swing.t_touch,
    }
}
