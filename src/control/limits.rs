//! Joint limits in the tick (issue 24; the means and why: docs/limits.md): each joint's
//! position, velocity and torque limit, the acceleration bounds derived from the position and
//! velocity limits, task 3's limit-avoidance term, the priority-ordered scaling of the swing task
//! that keeps the bounded joints inside those bounds, and the per-joint report of what still
//! reached a limit. Pure functions over fixed-size arrays: no allocation, no iteration beyond a
//! pass over the joints.
//!
//! The sequence of one tick (with `control.gains.joint_limits` on; `control.gains.limit_avoidance`
//! alone, on in `robust`, runs step 2 only):
//! 1. [`accel_bounds`]: per joint `[a_lo, a_hi]` from `θ`, `θ̇` and the limits: the new speed at
//!    most the one from which the joint can still stop before a position limit at the braking
//!    deceleration `a_b = v_max² / 2δ` ([`allowed_speed`], exact in discrete time), and at most
//!    `v_max`, approached within the horizon `h_v`.
//! 2. [`avoidance_accel`](joint_avoidance_accel): added to task 3's `q̈_DH` within a band of each
//!    position limit (the lowest priority: it acts only in the null space of balance and swing).
//! 3. The IK ([`crate::control::ik::PrioritizedIk::solve_bounded`]) splits its solution along
//!    the swing task's reference acceleration, `q̈_a + s q̈_b` (`s` scales `V̇_m^ref`), and
//!    [`task_scale`] takes the largest `s ∈ [0, 1]` that keeps every joint inside its bounds that
//!    is inside at `s = 0`. Task 1 (balance, contacts) is never scaled; a joint it (or the swing
//!    foot without acceleration) already puts outside is reported ([`LimitReport::accel_unmet`]).
//! 4. [`clamp_torques`]: a torque beyond its effort limit is clamped to the limit — what the
//!    motor does — and reported, never silently.
use nalgebra::SVector;
use serde::Deserialize;

/// Each joint's limits, joint order: the robot spec's ([`crate::robot::RobotSpec::limits`]: the
/// URDF's, tightened by the description's `[limits]`). An infinite entry is no limit.
pub use crate::robot::JointLimits;

/// Parameters of the tick's limit handling (`[control.limits]`; the switches are
/// `control.gains.joint_limits`, off in every preset, and `control.gains.limit_avoidance`,
/// task 3's avoidance alone, on in `robust`; both off in `paper`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitParams {
    /// The control period `Δt` [s] (the position bound's step).
    pub tick_period_s: f64,
    /// `h_v` [s]: the velocity bound brings the joint speed to its limit within this time (a
    /// first-order approach that never passes it; `Δt` would be a hard one-tick stop).
    pub velocity_horizon_s: f64,
    /// `δ` [rad]: the stopping distance of a joint at full speed `v_max`: the braking
    /// deceleration of the position bound is `a_b = v_max² / 2δ` (each joint its own).
    pub braking_distance_rad: f64,
    /// Band [rad] inside each position limit where task 3 pushes the joint back.
    pub avoid_band_rad: f64,
    /// Stiffness [1/s²] of the push: `K (band − d)` at a distance `d < band` from the limit.
    pub avoid_stiffness: f64,
    /// Damping [1/s] of the speed toward the limit inside the band, faded in with the depth.
    pub avoid_damping: f64,
}

impl Default for LimitParams {
    /// HOAP-2's walks (docs/limits.md "Parameters").
    fn default() -> Self {
        Self {
            tick_period_s: 1e-3,
            velocity_horizon_s: 0.01,
            braking_distance_rad: 0.1,
            avoid_band_rad: 0.1,
            avoid_stiffness: 100.0,
            avoid_damping: 20.0,
        }
    }
}

impl LimitParams {
    /// Setup check: every parameter finite, the period, horizon and braking distance > 0, the
    /// rest ≥ 0; the error names the field.
    pub fn check(&self) -> Result<(), String> {
        let pos = [
            ("tick_period_s", self.tick_period_s),
            ("velocity_horizon_s", self.velocity_horizon_s),
            ("braking_distance_rad", self.braking_distance_rad),
        ];
        let nonneg = [
            ("avoid_band_rad", self.avoid_band_rad),
            ("avoid_stiffness", self.avoid_stiffness),
            ("avoid_damping", self.avoid_damping),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("limits.{name} = {v}: must be finite and > 0"));
            }
        }
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("limits.{name} = {v}: must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// Per-joint acceleration bounds [rad/s²] of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelBounds<const NJ: usize> {
    pub lo: [f64; NJ],
    pub hi: [f64; NJ],
}

impl<const NJ: usize> Default for AccelBounds<NJ> {
    /// No bound.
    fn default() -> Self {
        Self {
            lo: [f64::NEG_INFINITY; NJ],
            hi: [f64::INFINITY; NJ],
        }
    }
}

/// The speed a joint may have after this tick toward a position limit `d` away, so that it can
/// still stop before the limit at the braking deceleration `a_b = v_max² / 2δ`: the discrete-time
/// viability bound of Del Prete (RA-L 2018) for the step `Δt` (semi-implicit Euler: the new speed
/// `v` moves the joint `v Δt`, then `v² ≤ 2 a_b (d − v Δt)`): `v = √((a_b Δt)² + 2 a_b d) − a_b Δt`,
/// which never moves the joint past the limit (`v Δt ≤ d`); 0 at or beyond the limit.
#[inline]
pub fn allowed_speed(d: f64, v_max: f64, braking_distance: f64, dt: f64) -> f64 {
    if d.is_nan() || d <= 0.0 {
        return 0.0;
    }
    let a_b = v_max * v_max / (2.0 * braking_distance);
    if !a_b.is_finite() {
        return f64::INFINITY;
    }
    let c = a_b * dt;
    (c * c + 2.0 * a_b * d).sqrt() - c
}

/// One joint's acceleration bounds `[a_lo, a_hi]`: the tighter of the position bound, the new
/// speed at most [`allowed_speed`] toward either limit (`(v_allow − θ̇) / Δt`), and the velocity
/// bound, `(±v_max − θ̇) / h_v`; `a_lo ≤ a_hi`. The two meet for a state inside the position limits;
/// beyond one, where they may not, the position bound wins (the motion further out is stopped).
#[inline]
pub fn joint_accel_bounds(
    theta: f64,
    theta_dot: f64,
    lower: f64,
    upper: f64,
    v_max: f64,
    p: &LimitParams,
) -> (f64, f64) {
    let (delta, dt, h) = (
        p.braking_distance_rad,
        p.tick_period_s,
        p.velocity_horizon_s,
    );
    let v_up = allowed_speed(upper - theta, v_max, delta, dt);
    let v_down = allowed_speed(theta - lower, v_max, delta, dt);
    let (p_lo, p_hi) = ((-v_down - theta_dot) / dt, (v_up - theta_dot) / dt);
    let (v_lo, v_hi) = ((-v_max - theta_dot) / h, (v_max - theta_dot) / h);
    let (lo, hi) = (p_lo.max(v_lo), p_hi.min(v_hi));
    if lo <= hi {
        (lo, hi)
    } else if p_hi < v_lo {
        // Beyond the upper limit and moving out: the position bound wins (stop the motion
        // further out even if the speed must briefly pass its limit to do it).
        (p_hi, p_hi)
    } else {
        (p_lo, p_lo)
    }
}

/// [`joint_accel_bounds`] of every joint.
pub fn accel_bounds<const NJ: usize>(
    theta: &SVector<f64, NJ>,
    theta_dot: &SVector<f64, NJ>,
    lim: &JointLimits<NJ>,
    p: &LimitParams,
) -> AccelBounds<NJ> {
    let mut b = AccelBounds::default();
    for j in 0..NJ {
        (b.lo[j], b.hi[j]) = joint_accel_bounds(
            theta[j],
            theta_dot[j],
            lim.lower[j],
            lim.upper[j],
            lim.velocity[j],
            p,
        );
    }
    b
}

/// Task 3's limit-avoidance acceleration of one joint: 0 outside the band; at a distance
/// `d < band` from a limit, `K (band − d)` away from it minus `D w v_toward` (`w = (band − d) /
/// band`, `v_toward` the speed toward that limit, if positive). Continuous in `θ`.
#[inline]
pub fn joint_avoidance_accel(
    theta: f64,
    theta_dot: f64,
    lower: f64,
    upper: f64,
    p: &LimitParams,
) -> f64 {
    let band = p.avoid_band_rad;
    if band <= 0.0 {
        return 0.0;
    }
    let mut a = 0.0;
    let d_up = upper - theta;
    if d_up < band {
        let depth = band - d_up;
        a -= p.avoid_stiffness * depth + p.avoid_damping * (depth / band) * theta_dot.max(0.0);
    }
    let d_lo = theta - lower;
    if d_lo < band {
        let depth = band - d_lo;
        a += p.avoid_stiffness * depth + p.avoid_damping * (depth / band) * (-theta_dot).max(0.0);
    }
    a
}

/// Adds [`joint_avoidance_accel`] of every joint to the joint rows `6 + j` of task 3's `q̈_DH`;
/// returns whether any joint was inside a band.
pub fn add_avoidance_accel<const NJ: usize>(
    qdd_dh_joints: &mut [f64],
    theta: &SVector<f64, NJ>,
    theta_dot: &SVector<f64, NJ>,
    lim: &JointLimits<NJ>,
    p: &LimitParams,
) -> bool {
    let mut any = false;
    for (j, q) in qdd_dh_joints.iter_mut().take(NJ).enumerate() {
        let a = joint_avoidance_accel(theta[j], theta_dot[j], lim.lower[j], lim.upper[j], p);
        if a != 0.0 {
            *q += a;
            any = true;
        }
    }
    any
}

/// The largest `s ∈ [0, 1]` that keeps `x0 + s d` inside `[lo, hi]`; 1 when `x0` is already
/// outside (the higher-priority part alone needs more than the bound: scaling the task cannot
/// help, that joint is reported instead — e.g. a stance-leg joint at its limit, which the swing
/// task touches only through the base's reaction). NaN gives 0.
#[inline]
pub fn joint_scale(x0: f64, d: f64, lo: f64, hi: f64) -> f64 {
    if d.is_nan() {
        return 0.0;
    }
    if x0 > hi || x0 < lo {
        return 1.0;
    }
    let s = if d > 0.0 {
        (hi - x0) / d
    } else if d < 0.0 {
        (lo - x0) / d
    } else {
        1.0
    };
    if s.is_nan() {
        0.0
    } else {
        s.clamp(0.0, 1.0)
    }
}

/// The task scale of [`joint_scale`] over all joints (the smallest) and the joint that set it
/// (`None` when `s = 1`). `x0`, `d`: the joint accelerations of the higher-priority part and of
/// the task (joint order).
pub fn task_scale<const NJ: usize>(
    x0: &[f64],
    d: &[f64],
    b: &AccelBounds<NJ>,
) -> (f64, Option<usize>) {
    let mut s = 1.0;
    let mut arg = None;
    for (j, (x, dj)) in x0.iter().zip(d).take(NJ).enumerate() {
        let sj = joint_scale(*x, *dj, b.lo[j], b.hi[j]);
        if sj < s {
            s = sj;
            arg = Some(j);
        }
    }
    (s, arg)
}

/// What reached a limit this tick: the per-joint ratios to each limit (position: how far into
/// the range toward the nearer limit, 1 = at it, `|θ − mid| / half range`; velocity `|θ̇| /
/// v_max`; torque `|τ| / effort` before the clamp), the swing task's scale and the joint that
/// set it, and bit masks of the joints whose bound or limit was not met.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitReport<const NJ: usize> {
    pub position_ratio: [f64; NJ],
    pub velocity_ratio: [f64; NJ],
    pub torque_ratio: [f64; NJ],
    /// The swing task's scale `s` (1 = unscaled, also in double support and with limits off).
    pub swing_scale: f64,
    /// The joint whose bound set `s < 1`.
    pub swing_scale_joint: Option<usize>,
    /// Joints whose commanded acceleration is outside its bound after the scaling (task 1 or 3
    /// needs more than the bound allows): bit j = joint j.
    pub accel_unmet: u64,
    /// Joints whose torque was clamped to its effort limit: bit j = joint j.
    pub torque_clamped: u64,
}

impl<const NJ: usize> Default for LimitReport<NJ> {
    fn default() -> Self {
        Self {
            position_ratio: [0.0; NJ],
            velocity_ratio: [0.0; NJ],
            torque_ratio: [0.0; NJ],
            swing_scale: 1.0,
            swing_scale_joint: None,
            accel_unmet: 0,
            torque_clamped: 0,
        }
    }
}

impl<const NJ: usize> LimitReport<NJ> {
    /// The largest position, velocity and torque ratio over the joints, each with its joint.
    pub fn worst(&self) -> [(f64, usize); 3] {
        [
            argmax(&self.position_ratio),
            argmax(&self.velocity_ratio),
            argmax(&self.torque_ratio),
        ]
    }

    /// Whether anything was not met this tick (an unmet bound or a clamped torque).
    pub fn saturated(&self) -> bool {
        self.accel_unmet != 0 || self.torque_clamped != 0
    }
}

fn argmax(x: &[f64]) -> (f64, usize) {
    let mut best = (f64::NEG_INFINITY, 0);
    for (j, v) in x.iter().enumerate() {
        if *v > best.0 {
            best = (*v, j);
        }
    }
    best
}

/// Position ratio of one joint: `|θ − mid| / (half range)` (0 mid-range, 1 at a limit; 0 for
/// an unbounded joint).
#[inline]
pub fn position_ratio(theta: f64, lower: f64, upper: f64) -> f64 {
    let half = 0.5 * (upper - lower);
    if half.is_finite() && half > 0.0 {
        (theta - 0.5 * (upper + lower)).abs() / half
    } else {
        0.0
    }
}

/// The position and velocity ratios of the measured state into `r`.
pub fn state_report<const NJ: usize>(
    theta: &SVector<f64, NJ>,
    theta_dot: &SVector<f64, NJ>,
    lim: &JointLimits<NJ>,
    r: &mut LimitReport<NJ>,
) {
    for j in 0..NJ {
        r.position_ratio[j] = position_ratio(theta[j], lim.lower[j], lim.upper[j]);
        r.velocity_ratio[j] = theta_dot[j].abs() / lim.velocity[j];
    }
}

/// Bit mask of the joints whose `qdd` (joint order) is outside `b` by more than `rel_tol`
/// relative (to 1 rad/s² or the bound, whichever is larger).
pub fn accel_outside<const NJ: usize>(qdd: &[f64], b: &AccelBounds<NJ>, rel_tol: f64) -> u64 {
    let mut m = 0u64;
    for (j, a) in qdd.iter().take(NJ.min(64)).enumerate() {
        let (lo, hi) = (b.lo[j], b.hi[j]);
        if *a > hi + rel_tol * hi.abs().max(1.0) || *a < lo - rel_tol * lo.abs().max(1.0) {
            m |= 1 << j;
        }
    }
    m
}

/// The torque ratios `|τ| / effort` into `r`; with `clamp`, each torque beyond its limit is set
/// to the limit (sign kept) and its bit set in `r.torque_clamped`. A NaN torque is left for the
/// tick's finiteness check.
pub fn clamp_torques<const NJ: usize>(
    tau: &mut [f64],
    lim: &JointLimits<NJ>,
    clamp: bool,
    r: &mut LimitReport<NJ>,
) {
    r.torque_clamped = 0;
    for (j, t) in tau.iter_mut().take(NJ).enumerate() {
        let e = lim.effort[j];
        r.torque_ratio[j] = t.abs() / e;
        if clamp && t.abs() > e {
            *t = t.clamp(-e, e);
            if j < 64 {
                r.torque_clamped |= 1 << j;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allowed_speed_is_zero_at_the_limit_and_never_passes_it() {
        assert_eq!(allowed_speed(-0.1, 5.0, 0.1, 1e-3), 0.0);
        assert_eq!(allowed_speed(0.0, 5.0, 0.1, 1e-3), 0.0);
        assert_eq!(allowed_speed(f64::NAN, 5.0, 0.1, 1e-3), 0.0);
        // Without the step: the constant-deceleration speed v_max √(d / δ).
        assert!((allowed_speed(0.025, 5.0, 0.1, 0.0) - 2.5).abs() < 1e-12);
        // With it: v² = 2 a_b (d − v Δt), and v Δt ≤ d.
        let (a_b, dt) = (125.0, 1e-3);
        for d in [1e-6, 1e-3, 0.025, 0.3] {
            let v = allowed_speed(d, 5.0, 0.1, dt);
            assert!((v * v - 2.0 * a_b * (d - v * dt)).abs() < 1e-9, "{d}: {v}");
            assert!(v * dt <= d);
        }
        assert_eq!(allowed_speed(1.0, f64::INFINITY, 0.1, dt), f64::INFINITY);
    }

    #[test]
    fn joint_scale_cases() {
        // Inside, moving up to the bound at s = 0.5.
        assert_eq!(joint_scale(0.0, 2.0, -1.0, 1.0), 0.5);
        assert_eq!(joint_scale(0.0, -4.0, -1.0, 1.0), 0.25);
        assert_eq!(joint_scale(0.0, 0.5, -1.0, 1.0), 1.0);
        // Outside already at s = 0: the task's scale cannot help; not limited by this joint.
        assert_eq!(joint_scale(2.0, 1.0, -1.0, 1.0), 1.0);
        assert_eq!(joint_scale(-2.0, -6.0, -1.0, 1.0), 1.0);
        assert_eq!(joint_scale(0.0, f64::NAN, -1.0, 1.0), 0.0);
    }

    #[test]
    fn avoidance_is_zero_outside_the_band_and_pushes_back_inside() {
        let p = LimitParams::default();
        assert_eq!(joint_avoidance_accel(0.0, 3.0, -1.0, 1.0, &p), 0.0);
        assert!(joint_avoidance_accel(0.95, 0.0, -1.0, 1.0, &p) < 0.0);
        assert!(joint_avoidance_accel(-0.95, 0.0, -1.0, 1.0, &p) > 0.0);
        // Continuous at the band's edge.
        let a = joint_avoidance_accel(1.0 - p.avoid_band_rad + 1e-12, 5.0, -1.0, 1.0, &p);
        assert!(a.abs() < 1e-8, "{a}");
    }
}
