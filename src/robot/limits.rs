//! Joint limits as data (issue 24 item 1): each joint's position, velocity and torque limit from
//! the URDF, which the robot description's optional `[limits]` section may tighten — by a margin
//! and scales for every joint, and per joint — never widen. Resolved once into the robot spec
//! ([`crate::robot::RobotSpec::limits`]); the tick reads the resolved arrays. Setup only.
use super::{invalid, RobotError};
use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The description's `[limits]` (every key optional; none = the URDF's limits as they are).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsSpec {
    /// Each finite position limit moved inward by this [deg] (≥ 0).
    pub position_margin_deg: f64,
    /// Every velocity limit times this, in (0, 1].
    pub velocity_scale: f64,
    /// Every torque (effort) limit times this, in (0, 1].
    pub effort_scale: f64,
    /// Per joint (by name): tighter bounds; with the margin and scales the tighter one holds.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub joints: BTreeMap<String, JointLimitSpec>,
}

impl Default for LimitsSpec {
    /// The URDF's limits unchanged.
    fn default() -> Self {
        Self {
            position_margin_deg: 0.0,
            velocity_scale: 1.0,
            effort_scale: 1.0,
            joints: BTreeMap::new(),
        }
    }
}

/// One joint's tighter bounds (`[limits.joints.<name>]`; each optional).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitSpec {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upper_deg: Option<f64>,
    /// [rad/s]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
    /// [N·m]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effort: Option<f64>,
}

/// One joint's limits: position [rad] (±∞ for a continuous joint), velocity [rad/s], torque
/// [N·m].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JointLimit {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// Every joint's limits in the model's joint order: the spec's, read by the supervisor, the IK's
/// limit handling and the reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits<const NJ: usize> {
    /// Position bounds [rad].
    pub lower: [f64; NJ],
    pub upper: [f64; NJ],
    /// Speed bound [rad/s] (symmetric).
    pub velocity: [f64; NJ],
    /// Torque bound [N·m] (symmetric).
    pub effort: [f64; NJ],
}

impl<const NJ: usize> JointLimits<NJ> {
    /// Joint `k`'s limits (`None` past `NJ`).
    pub fn joint(&self, k: usize) -> Option<JointLimit> {
        Some(JointLimit {
            lower: *self.lower.get(k)?,
            upper: *self.upper.get(k)?,
            velocity: *self.velocity.get(k)?,
            effort: *self.effort.get(k)?,
        })
    }

    /// The URDF's limits of `model`, unchanged.
    pub fn of_urdf(model: &Model<NJ>) -> Self {
        Self {
            lower: model.lower,
            upper: model.upper,
            velocity: model.velocity,
            effort: model.effort,
        }
    }
}

impl LimitsSpec {
    /// No tightening at all (the section can be left out).
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Checks the values (no model needed).
    pub fn validate(&self) -> Result<(), RobotError> {
        let m = self.position_margin_deg;
        if !(m.is_finite() && (0.0..90.0).contains(&m)) {
            return Err(invalid(
                "limits.position_margin_deg",
                format!("{m}: must be finite and in [0, 90)"),
            ));
        }
        for (field, v) in [
            ("limits.velocity_scale", self.velocity_scale),
            ("limits.effort_scale", self.effort_scale),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(invalid(
                    field,
                    format!("{v}: must be in (0, 1] (a limit is tightened, never widened)"),
                ));
            }
        }
        for (name, j) in &self.joints {
            let f = |k: &str| format!("limits.joints.{name}.{k}");
            for (k, v) in [("lower_deg", j.lower_deg), ("upper_deg", j.upper_deg)] {
                if let Some(v) = v.filter(|v| !v.is_finite()) {
                    return Err(invalid(f(k), format!("{v}: must be finite")));
                }
            }
            for (k, v) in [("velocity", j.velocity), ("effort", j.effort)] {
                if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(invalid(f(k), format!("{v}: must be finite and > 0")));
                }
            }
            if let (Some(lo), Some(hi)) = (j.lower_deg, j.upper_deg) {
                if lo >= hi {
                    return Err(invalid(
                        f("lower_deg"),
                        format!("{lo} must be below upper_deg = {hi}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The limits of `model`'s joints: the URDF's, tightened by the margin, the scales and the
    /// per-joint bounds. Refused naming the field: a joint the model does not have, a per-joint
    /// bound wider than the URDF's, a position range the margin empties, a joint whose URDF
    /// gives no usable velocity or torque limit (≤ 0 or not finite) and the description none.
    pub fn resolve<const NJ: usize>(
        &self,
        model: &Model<NJ>,
    ) -> Result<JointLimits<NJ>, RobotError> {
        for name in self.joints.keys() {
            if model.joint_index(name).is_err() {
                return Err(invalid(
                    format!("limits.joints.{name}"),
                    "not a joint of the URDF",
                ));
            }
        }
        let mut out = JointLimits::of_urdf(model);
        let margin = self.position_margin_deg.to_radians();
        for k in 0..NJ {
            let name = &model.joint_names[k];
            let own = self.joints.get(name).copied().unwrap_or_default();
            let f = |key: &str| format!("limits.joints.{name}.{key}");
            let (lo_u, hi_u) = (model.lower[k], model.upper[k]);
            let mut lo = if lo_u.is_finite() {
                lo_u + margin
            } else {
                lo_u
            };
            let mut hi = if hi_u.is_finite() {
                hi_u - margin
            } else {
                hi_u
            };
            if let Some(d) = own.lower_deg {
                let v = d.to_radians();
                if v < lo_u {
                    return Err(invalid(
                        f("lower_deg"),
                        format!(
                            "{d} deg is below the URDF's {:.2} deg (limits tighten, never widen)",
                            lo_u.to_degrees()
                        ),
                    ));
                }
                lo = lo.max(v);
            }
            if let Some(d) = own.upper_deg {
                let v = d.to_radians();
                if v > hi_u {
                    return Err(invalid(
                        f("upper_deg"),
                        format!(
                            "{d} deg is above the URDF's {:.2} deg (limits tighten, never widen)",
                            hi_u.to_degrees()
                        ),
                    ));
                }
                hi = hi.min(v);
            }
            if lo >= hi || lo.is_nan() || hi.is_nan() {
                return Err(invalid(
                    format!("limits.joints.{name}"),
                    format!("no position range left: [{:.2}, {:.2}] deg (URDF [{:.2}, {:.2}], limits.position_margin_deg = {})", lo.to_degrees(), hi.to_degrees(), lo_u.to_degrees(), hi_u.to_degrees(), self.position_margin_deg),
                ));
            }
            out.lower[k] = lo;
            out.upper[k] = hi;
            out.velocity[k] =
                tightened(model.velocity[k], self.velocity_scale, own.velocity, || {
                    f("velocity")
                })?;
            out.effort[k] = tightened(model.effort[k], self.effort_scale, own.effort, || {
                f("effort")
            })?;
        }
        Ok(out)
    }
}

/// A symmetric bound: the URDF's `urdf` × `scale`, or the description's `own` when tighter; the
/// description's alone when the URDF gives none (≤ 0 or not finite).
fn tightened(
    urdf: f64,
    scale: f64,
    own: Option<f64>,
    field: impl Fn() -> String,
) -> Result<f64, RobotError> {
    let usable = urdf.is_finite() && urdf > 0.0;
    match (usable, own) {
        (true, Some(v)) if v > urdf => Err(invalid(
            field(),
            format!("{v} is above the URDF's {urdf} (limits tighten, never widen)"),
        )),
        (true, Some(v)) => Ok(v.min(urdf * scale)),
        (true, None) => Ok(urdf * scale),
        (false, Some(v)) => Ok(v),
        (false, None) => Err(invalid(
            field(),
            format!("the URDF gives {urdf}: give this joint's limit in the description"),
        )),
    }
}
