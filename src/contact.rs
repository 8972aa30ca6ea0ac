//! The feet's contact facts that the planner and the controller share: the sole frames' names,
//! the sole rectangle and the friction coefficient μ. Their values come from the robot
//! description's `[[contacts]]` ([`crate::robot::RobotDescription::foot_contact`]); nothing here
//! holds a robot's number ([`FootContact::hoap2`] reads HOAP-2's from its description, embedded).
//! Setup types (plain data); no I/O.
use serde::{Deserialize, Serialize};

/// The sole frames the controller and the planner find the feet by, right first (the order of
/// the contact wrenches `[F_R; F_L]`). Every robot description names its soles so
/// (docs/robots.md: `[[extra_frames]]` adds them when the URDF lacks them).
pub const SOLE_FRAMES: [&str; 2] = ["r_sole", "l_sole"];

/// The model's frames of [`SOLE_FRAMES`] (right, left); setup (a name lookup).
pub fn sole_frame_ids<const NJ: usize>(
    model: &crate::model::Model<NJ>,
) -> Result<[crate::model::FrameId; 2], crate::model::ModelError> {
    Ok([
        model.frame_id(SOLE_FRAMES[0])?,
        model.frame_id(SOLE_FRAMES[1])?,
    ])
}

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
    pub fn check(&self) -> Result<(), String> {
        let v = [self.x_min, self.x_max, self.y_min, self.y_max];
        if !v.iter().all(|x| x.is_finite()) {
            return Err(format!("sole rectangle {v:?}: bounds must be finite"));
        }
        if !(self.x_min < 0.0 && 0.0 < self.x_max && self.y_min < 0.0 && 0.0 < self.y_max) {
            return Err(format!(
                "sole rectangle x [{}, {}], y [{}, {}] m must contain the sole frame origin",
                self.x_min, self.x_max, self.y_min, self.y_max
            ));
        }
        Ok(())
    }
}

/// What the controller and the planner know of the feet's contact: one sole rectangle and one μ
/// for both feet (the description's `[[contacts]]` of [`SOLE_FRAMES`], which must agree).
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

/// The `[[contacts]]` of a description file, the rest of the file ignored (for
/// [`FootContact::hoap2`]; the whole file is read and checked by `crate::robot`).
#[derive(Deserialize)]
struct Contacts {
    contacts: Vec<Contact>,
}

/// `models/hoap2.toml`, embedded (the same file as `crate::robot::HOAP2_TOML`).
const HOAP2_DESCRIPTION: &str = include_str!("../models/hoap2.toml");

impl FootContact {
    /// The feet's contact from a description's `[[contacts]]`: the entries of the two
    /// [`SOLE_FRAMES`], which must have the same rectangle and μ (the controller and the planner
    /// take one for both feet), a rectangle symmetric about the sole frame's x axis
    /// (`y_min = −y_max`: the walk's JSON and the harness give its half width) that contains the
    /// origin, and a finite μ > 0.
    pub fn from_contacts(contacts: &[Contact]) -> Result<Self, ContactError> {
        let err = |field: String, why: String| ContactError { field, why };
        let entry = |frame: &str| {
            contacts
                .iter()
                .position(|c| c.frame == frame)
                .map(|i| (i, &contacts[i]))
                .ok_or_else(|| {
                    err(
                        "contacts".into(),
                        format!(
                            "no entry for the sole frame `{frame}` (the feet are {SOLE_FRAMES:?})"
                        ),
                    )
                })
        };
        let (ir, right) = entry(SOLE_FRAMES[0])?;
        let (il, left) = entry(SOLE_FRAMES[1])?;
        let sole = right.sole();
        sole.check()
            .map_err(|why| err(format!("contacts[{ir}]"), why))?;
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

    /// HOAP-2's feet: the `[[contacts]]` of `models/hoap2.toml` (embedded; checked by the tests,
    /// so the parse cannot fail in a build that passed them).
    pub fn hoap2() -> Result<Self, ContactError> {
        let c: Contacts = toml::from_str(HOAP2_DESCRIPTION).map_err(|e| ContactError {
            field: "contacts".into(),
            why: format!("models/hoap2.toml (embedded): {e}"),
        })?;
        Self::from_contacts(&c.contacts)
    }
}
