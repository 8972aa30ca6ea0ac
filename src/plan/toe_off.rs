//! Toe-off of the trailing foot (`control.gains.toe_off`, docs/limits.md "Toe-off"; not in the
//! paper, whose sole stays flat: method.md §10).
//!
//! In the first part of its swing the trailing foot's sole turns about its toe line: the heel
//! rises first (the pitch `φ` grows from 0 to [`ToeOff::pitch`] over the first
//! [`ToeOff::rise`] of the swing), then the sole levels out into the planned flat swing (`φ`
//! back to 0 by [`ToeOff::level`] of the swing); `φ` is two quintic windows, each with zero rate
//! and acceleration at its ends, so `φ`, `φ̇` and `φ̈` are continuous everywhere, zero at the
//! lift-off (the foot leaves the ground flat, as the contact switch of the plan needs) and after
//! the levelling. The toe line follows the planned swing's toe (the flat sole's front edge, which
//! leaves the ground slowly: the swing profiles rise as u³), so every point of the sole is at or
//! above where the flat sole's would be, and the ankle is higher and further forward, nearer the
//! hip: what should let the trailing knee stay bent and the ankle pitch off its limit (what it
//! does and does not: docs/limits.md "Toe-off").
//!
//! Only a trailing foot pitches: one at least [`ToeOff::min_behind`] behind the stance foot
//! along the stance foot's heading at the lift-off (a forward step; not a side step, a turn in
//! place or a backward step).

use super::footsteps::Footstep;
use super::swing::{rot_z, ToePitch};
use crate::contact::SoleRect;

/// The toe-off of a plan: the sole's toe line and the pitch profile, as fractions of each swing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToeOff {
    /// The toe line: x of the sole frame [m] (the sole's front edge), across the sole.
    pub x_toe: f64,
    /// Largest pitch, heel up [rad].
    pub pitch: f64,
    /// The pitch peaks at this fraction of the swing time (0 < rise < level).
    pub rise: f64,
    /// The sole is level again at this fraction of the swing time (≤ 1).
    pub level: f64,
    /// A swing pitches only when its foot lifts off at least this far behind the stance foot
    /// [m].
    pub min_behind: f64,
}

/// [`ToeOff::pitch`] of [`ToeOff::for_sole`]: 10° (HOAP-2's 98 mm sole: the heel 17 mm up, the
/// ankle about 10 mm; 15° asked more joint speed of the timing fit, docs/limits.md "Toe-off").
pub const TOE_OFF_PITCH_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// [`ToeOff::rise`] of [`ToeOff::for_sole`].
pub const TOE_OFF_RISE: f64 = 0.3;
/// [`ToeOff::level`] of [`ToeOff::for_sole`].
pub const TOE_OFF_LEVEL: f64 = 0.7;
/// [`ToeOff::min_behind`] of [`ToeOff::for_sole`] as a fraction of the sole's length.
pub const TOE_OFF_MIN_BEHIND_SOLES: f64 = 0.25;

impl ToeOff {
    /// The toe-off of a robot whose soles are `sole`: the toe line at its front edge, the
    /// pitch profile of the constants above.
    pub fn for_sole(sole: &SoleRect) -> Self {
        ToeOff {
            x_toe: sole.x_max,
            pitch: TOE_OFF_PITCH_RAD,
            rise: TOE_OFF_RISE,
            level: TOE_OFF_LEVEL,
            min_behind: TOE_OFF_MIN_BEHIND_SOLES * sole.length(),
        }
    }

    /// Checked at setup (`PlanParams::check`): the field and why, or `None`.
    pub fn invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        let finite = [
            ("toe_off.x_toe", self.x_toe),
            ("toe_off.pitch", self.pitch),
            ("toe_off.min_behind", self.min_behind),
        ];
        if let Some(&(f, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Some((f, v, "must be finite"));
        }
        if !(self.rise > 0.0 && self.rise < self.level && self.level <= 1.0) {
            return Some((
                "toe_off.rise",
                self.rise,
                "must be in (0, level), level <= 1",
            ));
        }
        None
    }

    /// The pitch of the swing of the foot on `from` over `[t_lift, t_touch]` with the other
    /// foot standing on `stance`, or `None` when that foot is not trailing.
    pub fn for_swing(
        &self,
        from: &Footstep,
        stance: &Footstep,
        t_lift: f64,
        t_touch: f64,
    ) -> Option<ToePitch> {
        let behind = -(rot_z(-stance.yaw) * (from.r_sole_w - stance.r_sole_w)).x;
        let dur = t_touch - t_lift;
        (behind >= self.min_behind && dur > 0.0).then_some(ToePitch {
            x_toe: self.x_toe,
            pitch: self.pitch,
            t_lift,
            t_peak: t_lift + self.rise * dur,
            t_level: t_lift + self.level * dur,
        })
    }
}
