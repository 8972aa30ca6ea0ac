//! The gait fields (`n_steps`, `step_length`, `step_width`, `lateral_step`, `yaw_per_step_deg`,
//! `first_foot`) as footsteps.

use super::error::field;
use super::resolve::finite;
use super::{WalkConfig, WalkError};
use crate::contact::SoleRect;
use crate::plan::footsteps::{Footstep, InitialFeet, Side};
use crate::plan::swing::rot_z;
use crate::plan::MAX_STEPS;
use nalgebra::Vector3;

/// A gait's numbers, checked: footsteps of motion, advance, sideways advance, turn per
/// footstep (deg), width, the first foot.
struct Gait {
    n: usize,
    l: f64,
    s: f64,
    dyaw_deg: f64,
    w: f64,
    first: Side,
}

impl WalkConfig {
    /// The gait fields with their defaults, each checked against the limits (the width also
    /// against the soles' overlap).
    fn gait(&self, initial: &InitialFeet, sole: &SoleRect) -> Result<Gait, WalkError> {
        let n = self.n_steps.unwrap_or(0);
        if n == 0 {
            return Err(field("n_steps", "must be >= 1 for a gait"));
        }
        if n + 1 > MAX_STEPS {
            return Err(field(
                "n_steps",
                format!("{n} + 1 closing footstep exceed the capacity {MAX_STEPS}"),
            ));
        }
        let l = finite("step_length", self.step_length.unwrap_or(0.0))?;
        let s = finite("lateral_step", self.lateral_step.unwrap_or(0.0))?;
        let dyaw_deg = finite("yaw_per_step_deg", self.yaw_per_step_deg.unwrap_or(0.0))?;
        let lim = &self.limits;
        if l.abs() > lim.max_step_length {
            return Err(field(
                "step_length",
                format!(
                    "|{l}| m exceeds limits.max_step_length = {} m",
                    lim.max_step_length
                ),
            ));
        }
        if dyaw_deg.abs() > lim.max_step_yaw_deg {
            return Err(field(
                "yaw_per_step_deg",
                format!(
                    "|{dyaw_deg}| deg exceeds limits.max_step_yaw_deg = {} deg",
                    lim.max_step_yaw_deg
                ),
            ));
        }
        let w = self.gait_width(initial, sole)?;
        let first = self.first_foot.unwrap_or(if dyaw_deg < 0.0 || s < 0.0 {
            Side::Right
        } else {
            Side::Left
        });
        Ok(Gait {
            n,
            l,
            s,
            dyaw_deg,
            w,
            first,
        })
    }

    /// `step_width` (default: the initial stance width), between the soles' overlap and
    /// `limits.max_step_width`.
    fn gait_width(&self, initial: &InitialFeet, sole: &SoleRect) -> Result<f64, WalkError> {
        let lim = &self.limits;
        let d0 = initial.left.r_sole_w - initial.right.r_sole_w;
        let w0 = (d0.x * d0.x + d0.y * d0.y).sqrt();
        let w = finite("step_width", self.step_width.unwrap_or(w0))?;
        if w < sole.width() + lim.min_sole_gap {
            return Err(field(
                "step_width",
                format!(
                    "{w} m: the soles ({} m wide) would overlap (limits.min_sole_gap = {} m)",
                    sole.width(),
                    lim.min_sole_gap
                ),
            ));
        }
        if w > lim.max_step_width {
            return Err(field(
                "step_width",
                format!(
                    "{w} m exceeds limits.max_step_width = {} m",
                    lim.max_step_width
                ),
            ));
        }
        Ok(w)
    }

    /// Gait footsteps: the walking frame (midpoint, yaw ψ) starts at the initial feet; footstep
    /// k = 1…n turns it to ψ_k = k Δψ and moves it by R(ψ_k) (L, s); the footstep sits at
    /// ±w/2 across that frame. Footstep n + 1 brings the other foot beside footstep n.
    pub(super) fn gait_footsteps(
        &self,
        initial: &InitialFeet,
        sole: &SoleRect,
    ) -> Result<Vec<Footstep>, WalkError> {
        let Gait {
            n,
            l,
            s,
            dyaw_deg,
            w,
            first,
        } = self.gait(initial, sole)?;
        let mid = initial.midpoint_w();
        let yaw0 = 0.5 * (initial.left.yaw + initial.right.yaw);
        let dyaw = dyaw_deg.to_radians();
        let mut frame = mid;
        let mut yaw = yaw0;
        let mut side = first;
        let mut out = Vec::with_capacity(n + 1);
        for k in 1..=n + 1 {
            if k <= n {
                yaw = yaw0 + k as f64 * dyaw;
                frame += rot_z(yaw) * Vector3::new(l, s, 0.0);
            }
            let r = frame + rot_z(yaw) * Vector3::new(0.0, side.sign() * 0.5 * w, 0.0);
            out.push(Footstep {
                side,
                r_sole_w: Vector3::new(r.x, r.y, mid.z),
                yaw,
            });
            side = side.other();
        }
        Ok(out)
    }
}
