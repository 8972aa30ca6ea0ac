//! The feet's contact facts that the planner and the controller share: the sole rectangle and
//! the friction coefficient μ. Their values come from the robot description's `[[contacts]]` of
//! its feet (`end_effectors.feet`, right first: [`FootContact::from_contacts`]), resolved once
//! into the robot spec (`crate::robot::RobotSpec::feet`); nothing here holds a robot's number.
//! Setup types (plain data); no I/O.
use serde::{Deserialize, Serialize};

/// A contact frame and its sole rectangle in that frame (x forward, y left) [m]: one
/// `[[contacts]]` entry of a robot description (checked there).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    pub frame: String,
    pub x_min_m: f64,
    pub x_max_m: f64,
    pub y_min_m: f64,
    pub y_max_m: f64,
    /// Coulomb friction coefficient μ at this contact.
    pub friction_mu: f64,
}

impl Contact {
    /// The sole rectangle of this contact.
    pub fn sole(&self) -> SoleRect {
        SoleRect {
            x_min: self.x_min_m,
            x_max: self.x_max_m,
            y_min: self.y_min_m,
            y_max: self.y_max_m,
        }
    }
}

/// Sole rectangle in its sole frame (x forward, y left) [m]; contains the frame's origin.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SoleRect {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
}

impl SoleRect {
    /// Extent along x (m).
    pub fn length(&self) -> f64 {
        self.x_max - self.x_min
    }

    /// Extent along y (m).
    pub fn width(&self) -> f64 {
        self.y_max - self.y_min
    }

    /// Corners (x, y) in the sole frame, counter-clockwise from the back right one.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        [
            [self.x_min, self.y_min],
            [self.x_max, self.y_min],
            [self.x_max, self.y_max],
            [self.x_min, self.y_max],
        ]
    }

    /// Why the rectangle cannot be a sole: a bound not finite, or the origin not strictly
    /// inside (`x_min < 0 < x_max`, `y_min < 0 < y_max`).
    pub fn check(&self) -> Result<(), SoleError> {
        let v = [self.x_min, self.x_max, self.y_min, self.y_max];
        if !v.iter().all(|x| x.is_finite()) {
            return Err(SoleError::NonFinite(*self));
        }
        if !(self.x_min < 0.0 && 0.0 < self.x_max && self.y_min < 0.0 && 0.0 < self.y_max) {
            return Err(SoleError::OriginOutside(*self));
        }
        Ok(())
    }
}

/// Why a rectangle cannot be a sole ([`SoleRect::check`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SoleError {
    #[error("sole rectangle {0:?}: bounds must be finite")]
    NonFinite(SoleRect),
    #[error("sole rectangle x [{}, {}], y [{}, {}] m must contain the sole frame origin", .0.x_min, .0.x_max, .0.y_min, .0.y_max)]
    OriginOutside(SoleRect),
}

/// What the controller and the planner know of the feet's contact: one sole rectangle and one μ
/// for both feet (the description's `[[contacts]]` of its two feet, which must agree).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootContact {
    pub sole: SoleRect,
    /// Coulomb friction coefficient μ.
    pub friction_mu: f64,
}

/// Why the `[[contacts]]` of a description do not give a [`FootContact`]: the field and the cause.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{field}`: {why}")]
pub struct ContactError {
    pub field: String,
    pub why: String,
}

impl FootContact {
    /// The feet's contact from a description's `[[contacts]]`: the entries of its two feet
    /// `feet` (right, left: `end_effectors.feet`), which must have the same rectangle and μ (the
    /// controller and the planner take one for both feet), a rectangle symmetric about the sole
    /// frame's x axis (`y_min = −y_max`: the walk's JSON and the harness give its half width)
    /// that contains the origin, and a finite μ > 0.
    pub fn from_contacts(contacts: &[Contact], feet: [&str; 2]) -> Result<Self, ContactError> {
        let err = |field: String, why: String| ContactError { field, why };
        let entry = |frame: &str| {
            contacts
                .iter()
                .position(|c| c.frame == frame)
                .map(|i| (i, &contacts[i]))
                .ok_or_else(|| {
                    err(
                        "contacts".into(),
                        format!("no entry for the foot `{frame}` (the feet are {feet:?})"),
                    )
                })
        };
        let (ir, right) = entry(feet[0])?;
        let (il, left) = entry(feet[1])?;
        let sole = right.sole();
        sole.check()
            .map_err(|why| err(format!("contacts[{ir}]"), why.to_string()))?;
        if left.sole() != sole || left.friction_mu != right.friction_mu {
            return Err(err(
                format!("contacts[{il}]"),
                format!(
                    "`{}` differs from `{}` (rectangle or friction_mu): both feet take one",
                    left.frame, right.frame
                ),
            ));
        }
        if sole.y_min != -sole.y_max {
            return Err(err(
                format!("contacts[{ir}].y_min_m"),
                format!(
                    "{} is not -y_max_m = {}: the sole must be symmetric about its x axis",
                    sole.y_min, -sole.y_max
                ),
            ));
        }
        let mu = right.friction_mu;
        if !(mu.is_finite() && mu > 0.0) {
            return Err(err(
                format!("contacts[{ir}].friction_mu"),
                format!("{mu}: must be finite and > 0"),
            ));
        }
        Ok(FootContact {
            sole,
            friction_mu: mu,
        })
    }
}
