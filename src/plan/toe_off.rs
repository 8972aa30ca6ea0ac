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
//! hip: what lets the trailing knee stay bent and the ankle pitch off its dorsal limit.
//!
//! Only a trailing foot pitches: one at least [`ToeOff::min_behind`] behind the stance foot
//! along the stance foot's heading at the lift-off (a forward step; not a side step, a turn in
//! place or a backward step).

use nalgebra::{Matrix3, Vector3};

use super::footsteps::Footstep;
use super::swing::{rot_z, smooth5, FootRef};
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

/// [`ToeOff::pitch`] of [`ToeOff::for_sole`]: 15° (HOAP-2's 98 mm sole: the heel 25 mm up, the
/// ankle 15 mm up).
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

    /// The pitch of the swing of the foot on `from` to `to` over `[t_lift, t_touch]` with the
    /// other foot standing on `stance`, or `None` when that foot is not trailing.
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

/// The toe-off of one swing, in absolute plan time (a retarget that moves the touch-down keeps
/// it: `SwingTrajectory::retargeted`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToePitch {
    pub x_toe: f64,
    pub pitch: f64,
    pub t_lift: f64,
    pub t_peak: f64,
    pub t_level: f64,
}

impl ToePitch {
    /// `φ`, `φ̇`, `φ̈` at `t` (0 outside `(t_lift, t_level)`).
    pub fn angle(&self, t: f64) -> [f64; 3] {
        let (up, down) = (self.t_peak - self.t_lift, self.t_level - self.t_peak);
        let [a, da, dda] = smooth5((t - self.t_lift) / up);
        let [b, db, ddb] = smooth5((t - self.t_peak) / down);
        [
            self.pitch * (a - b),
            self.pitch * (da / up - db / down),
            self.pitch * (dda / (up * up) - ddb / (down * down)),
        ]
    }

    /// `f` (the flat sole's reference at `t`) turned by the pitch about its toe line. With the
    /// flat sole's pose `(r, R)` and twist, the pitched sole is `(r + R c, R R_y(φ))`,
    /// `c = (I − R_y(φ)) (x_toe, 0, 0)`: its velocity and acceleration by the rigid-body
    /// composition of a motion `c(t)`, `R_y(φ(t))` relative to the flat sole's frame.
    pub fn apply(&self, f: &mut FootRef, t: f64) {
        let [phi, dphi, ddphi] = self.angle(t);
        if phi == 0.0 && dphi == 0.0 && ddphi == 0.0 {
            return;
        }
        let (s, c) = phi.sin_cos();
        let x = self.x_toe;
        // Relative motion in the flat sole's frame.
        let p_rel = Vector3::new(x * (1.0 - c), 0.0, x * s);
        let v_rel = Vector3::new(x * s, 0.0, x * c) * dphi;
        let a_rel = Vector3::new(x * s, 0.0, x * c) * ddphi
            + Vector3::new(x * c, 0.0, -x * s) * (dphi * dphi);
        let rot_rel = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
        let (w_rel, al_rel) = (Vector3::y() * dphi, Vector3::y() * ddphi);
        let (rot, w, al) = (f.rot_w, f.omega_w, f.alpha_w);
        let (r, v, a) = (rot * p_rel, rot * v_rel, rot * a_rel);
        let (w_r, al_r) = (rot * w_rel, rot * al_rel);
        f.a_w += al.cross(&r) + w.cross(&w.cross(&r)) + 2.0 * w.cross(&v) + a;
        f.v_w += w.cross(&r) + v;
        f.r_w += r;
        f.alpha_w += al_r + w.cross(&w_r);
        f.omega_w += w_r;
        f.rot_w = rot * rot_rel;
    }
}
