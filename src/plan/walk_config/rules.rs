//! The step rules: one footstep against the walk limits from the stance foot it steps from, and
//! the reach of the stance it makes ([`check_step`]; Copy errors, no allocation: the load-time
//! check of a walk and the in-tick check of a step command).

use super::soles::sole_gap;
use super::{LegReach, WalkLimits};
use crate::geom::wrap_angle;
use crate::plan::footsteps::{Footstep, InitialFeet, Side};
use crate::plan::swing::{rot_z, SwingProfile};
use crate::plan::StepTiming;
use nalgebra::Vector3;

/// A swing between footsteps whose heights differ by more than this takes the stairs profile
/// (m); the two initial soles may differ by up to 1 mm at the hand-over (controller setup).
pub(super) const STEP_Z_MIN: f64 = 0.002;

/// The swing profile of a footstep from `from` to `to` with apex / clearance `h`: across the
/// lower tread when their heights differ, else the flat bump.
pub fn swing_for(from: &Footstep, to: &Footstep, h: f64) -> SwingProfile {
    if (to.r_sole_w.z - from.r_sole_w.z).abs() > STEP_Z_MIN {
        SwingProfile::LiftAcrossLower { clearance: h }
    } else {
        SwingProfile::Bump { height: h }
    }
}

/// Both hips (above the feet midpoint at the posture's height + `com_dz`, turned with the mean
/// yaw) within `max_ext` of the straight leg from their ankles.
pub(super) fn check_reach(
    placed: &InitialFeet,
    reach: &LegReach,
    max_ext: f64,
    com_dz: f64,
) -> Result<(), StepViolation> {
    let mid = placed.midpoint_w();
    let dyaw = wrap_angle(placed.left.yaw - placed.right.yaw);
    let yaw = placed.right.yaw + 0.5 * dyaw;
    let rot = rot_z(yaw);
    for f in [&placed.left, &placed.right] {
        let hip = mid
            + rot * Vector3::new(reach.hip_ahead, f.side.sign() * reach.hip_half_width, 0.0)
            + Vector3::new(0.0, 0.0, reach.hip_height + com_dz);
        let ankle = f.r_sole_w + Vector3::new(0.0, 0.0, reach.ankle_height);
        let d = (hip - ankle).norm();
        if d > max_ext * reach.leg_length {
            return Err(StepViolation::Reach {
                d,
                side: f.side,
                max_ext,
                leg_length: reach.leg_length,
            });
        }
    }
    Ok(())
}

/// What [`check_step`] needs besides the footstep and the feet it steps from.
#[derive(Clone, Copy, Debug)]
pub struct StepCheck<'a> {
    /// Side of the footstep before it (`None`: the first; any side may start).
    pub prev_side: Option<Side>,
    pub timing: &'a StepTiming,
    /// `t_ds` of the footstep after it (its own when it is the last).
    pub next_t_ds: f64,
    /// [`PlanParams::alpha_ds`].
    pub alpha_ds: f64,
    /// `com_dz` of the footstep before it (m; 0 for the first): the reach is checked at the
    /// mean of the two CoM height offsets.
    pub prev_com_dz: f64,
}

/// Why a footstep breaks the walk limits ([`check_step`]; no allocation: the daemon's step
/// commands are checked with it in the tick). `Display` is the message of the load error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepViolation {
    SameSide,
    TimingOrder {
        t_step: f64,
        t_ds: f64,
    },
    SingleSupport {
        t_ss: f64,
        min: f64,
    },
    SwingHeight {
        h: f64,
        max: f64,
    },
    Length {
        d: f64,
        max: f64,
    },
    Width {
        d: f64,
        max: f64,
    },
    Height {
        d: f64,
        max: f64,
    },
    Yaw {
        deg: f64,
        max: f64,
    },
    Overlap {
        gap: f64,
        min: f64,
    },
    Reach {
        d: f64,
        side: Side,
        max_ext: f64,
        leg_length: f64,
    },
}

impl core::fmt::Display for StepViolation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::SameSide => write!(f, "same side as the footstep before it (sides alternate)"),
            Self::TimingOrder { t_step, t_ds } => {
                write!(f, "t_step = {t_step} s, t_ds = {t_ds} s: need 0 < t_ds < t_step")
            }
            Self::SingleSupport { t_ss, min } => write!(
                f,
                "timing does not fit: single support {t_ss:.3} s < limits.min_single_support = {min} s"
            ),
            Self::SwingHeight { h, max } => write!(
                f,
                "swing_height = {h} m: must be in [0, limits.max_swing_height = {max}]"
            ),
            Self::Length { d, max } => write!(
                f,
                "step length {d:.3} m from the stance foot exceeds limits.max_step_length = {max} m"
            ),
            Self::Width { d, max } => write!(
                f,
                "step width {d:.3} m from the stance foot exceeds limits.max_step_width = {max} m"
            ),
            Self::Height { d, max } => write!(
                f,
                "height {d:.3} m above the stance foot exceeds limits.max_step_height = {max} m"
            ),
            Self::Yaw { deg, max } => write!(
                f,
                "yaw {deg:.1} deg from the stance foot exceeds limits.max_step_yaw_deg = {max} deg"
            ),
            Self::Overlap { gap, min } => write!(
                f,
                "feet overlap: sole gap to the stance foot {:.1} mm < limits.min_sole_gap = {:.1} mm",
                gap * 1e3,
                min * 1e3
            ),
            Self::Reach {
                d,
                side,
                max_ext,
                leg_length,
            } => write!(
                f,
                "out of reach: hip-to-ankle {:.1} mm of the {side:?} leg > {max_ext} x leg length {:.1} mm (limits.max_leg_extension)",
                d * 1e3,
                leg_length * 1e3
            ),
        }
    }
}

/// One footstep `f` against `lim`, in the frame of the stance foot it steps from (the other
/// foot of `placed`), then the reach of the stance it makes; on success `placed` holds the
/// new stance. The load-time check of every walk and of the daemon's step commands (no
/// allocation, no panic). The footstep and timing must be finite (checked before).
pub fn check_step(
    lim: &WalkLimits,
    reach: &LegReach,
    placed: &mut InitialFeet,
    f: &Footstep,
    step: &StepCheck,
) -> Result<(), StepViolation> {
    if step.prev_side == Some(f.side) {
        return Err(StepViolation::SameSide);
    }
    let st = step.timing;
    if !(st.t_step > 0.0 && st.t_ds > 0.0 && st.t_ds < st.t_step) {
        return Err(StepViolation::TimingOrder {
            t_step: st.t_step,
            t_ds: st.t_ds,
        });
    }
    let alpha = step.alpha_ds;
    let t_ss = st.t_step - (1.0 - alpha) * st.t_ds - alpha * step.next_t_ds;
    if t_ss < lim.min_single_support {
        return Err(StepViolation::SingleSupport {
            t_ss,
            min: lim.min_single_support,
        });
    }
    let h = st.swing.height();
    if !(0.0..=lim.max_swing_height).contains(&h) {
        return Err(StepViolation::SwingHeight {
            h,
            max: lim.max_swing_height,
        });
    }
    let stance = *placed.foot(f.side.other());
    let d = rot_z(-stance.yaw) * (f.r_sole_w - stance.r_sole_w);
    if d.x.abs() > lim.max_step_length {
        return Err(StepViolation::Length {
            d: d.x,
            max: lim.max_step_length,
        });
    }
    let outward = f.side.sign() * d.y;
    if outward > lim.max_step_width {
        return Err(StepViolation::Width {
            d: outward,
            max: lim.max_step_width,
        });
    }
    if d.z.abs() > lim.max_step_height {
        return Err(StepViolation::Height {
            d: d.z,
            max: lim.max_step_height,
        });
    }
    let dyaw = wrap_angle(f.yaw - stance.yaw).to_degrees();
    if dyaw.abs() > lim.max_step_yaw_deg {
        return Err(StepViolation::Yaw {
            deg: dyaw,
            max: lim.max_step_yaw_deg,
        });
    }
    let gap = sole_gap(f, &stance, &reach.sole);
    if gap < lim.min_sole_gap {
        return Err(StepViolation::Overlap {
            gap,
            min: lim.min_sole_gap,
        });
    }
    let mut next = *placed;
    match f.side {
        Side::Left => next.left = *f,
        Side::Right => next.right = *f,
    }
    let com_dz = 0.5 * (step.prev_com_dz + st.com_dz);
    check_reach(&next, reach, lim.max_leg_extension, com_dz)?;
    *placed = next;
    Ok(())
}
