//! Robot description (`models/<robot>.toml`): the robot's facts as data, in one place — URDF,
//! contact frames with their sole rectangles, end effectors (the feet, right first), joint
//! groups and the IK task of each, crouch postures, joint limits tightened from the URDF's,
//! safety limits, default gains, default gait — and the robot spec ([`RobotSpec`]): the
//! description resolved once against its model, the facts every consumer reads.
//!
//! Setup only (allocates, fails with an error naming the field). Pure data and parsing:
//! [`RobotDescription::from_toml_str`], [`RobotSpec::new`] (URDF text); the file reads are
//! [`RobotDescription::load`], [`RobotDescription::resolve_urdf`] (a file-system look-up),
//! [`RobotDescription::load_model`] and [`RobotSpec::load`]. [`RobotDescription::hoap2`] and
//! [`RobotSpec::hoap2`] parse the HOAP-2 files embedded at compile time (no I/O).
//! Python reads the spec through `dcmwalk robot --json`.
pub mod limits;
pub mod spec;

pub use crate::contact::Contact;
pub use limits::{JointLimit, JointLimits, LimitsSpec};
pub use spec::{Feet, RobotSpec};

use crate::contact::FootContact;
use crate::control::Gains;
use crate::model::{Model, ModelError};
use crate::safety::SafetyConfig;
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `models/hoap2.toml`, embedded.
pub const HOAP2_TOML: &str = include_str!("../../models/hoap2.toml");

/// Why a robot description was refused.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("cannot read robot description {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Syntax, a wrong type, a missing or an unknown key (the TOML parser names it).
    #[error("robot description: {0}")]
    Toml(String),
    /// A value out of its range or inconsistent with another one.
    #[error("robot description: `{field}`: {why}")]
    Invalid { field: String, why: String },
    /// The description names something the model does not have.
    #[error("robot description vs model: {0}")]
    Model(#[from] ModelError),
}

fn invalid(field: impl Into<String>, why: impl Into<String>) -> RobotError {
    RobotError::Invalid {
        field: field.into(),
        why: why.into(),
    }
}

/// A frame the description adds to the model (e.g. a sole frame the URDF lacks): fixed to the
/// model frame `parent` at `xyz_m` (parent axes) and rotated by `rpy_deg` (URDF convention,
/// `Rz(y) Ry(p) Rx(r)`, parent → new frame).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExtraFrame {
    pub name: String,
    pub parent: String,
    pub xyz_m: [f64; 3],
    pub rpy_deg: [f64; 3],
}

/// Prefix of a URDF path resolved in the package directories ([`RobotDescription::resolve_urdf`]).
pub const PACKAGE_PREFIX: &str = "package://";

/// End-effector frames.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EndEffectors {
    /// Feet: each a contact frame; the IK's end links (support and swing).
    pub feet: Vec<String>,
    pub hands: Vec<String>,
}

/// Joint groups by name; every joint of the model is in exactly one.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointGroups {
    pub legs: Vec<String>,
    pub arms: Vec<String>,
    pub waist: Vec<String>,
    pub head: Vec<String>,
}

/// A joint group's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    Legs,
    Arms,
    Waist,
    Head,
}

impl Group {
    pub const ALL: [Group; 4] = [Group::Legs, Group::Arms, Group::Waist, Group::Head];

    pub fn name(self) -> &'static str {
        match self {
            Group::Legs => "legs",
            Group::Arms => "arms",
            Group::Waist => "waist",
            Group::Head => "head",
        }
    }
}

/// Which IK task drives which groups (method.md (17)–(21)).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tasks {
    /// Groups moved by task 2 (end-link motion of the feet).
    pub end_links: Vec<Group>,
    /// Groups damped by task 3 (`D_js`, (20)).
    pub damped: Vec<Group>,
}

/// Crouch postures [deg]; joints not named are 0.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Crouch {
    /// Base-link origin above the soles at posture `flat` (base upright, soles on z = 0) [m].
    pub base_height_flat_m: f64,
    /// Joint angles shared by every posture.
    pub common_deg: BTreeMap<String, f64>,
    /// Posture name → joint angles on top of `common_deg` (no joint named in both).
    pub postures: BTreeMap<String, BTreeMap<String, f64>>,
}

/// One robot's description (`models/<robot>.toml`).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescription {
    pub name: String,
    /// URDF path: relative to the description file, or `package://<package>/<path>` (looked up
    /// in the package directories, [`RobotDescription::resolve_urdf`]).
    pub urdf: String,
    pub joint_count: usize,
    /// A posture name of [`Crouch::postures`].
    pub default_gait: String,
    pub contacts: Vec<Contact>,
    pub end_effectors: EndEffectors,
    pub joint_groups: JointGroups,
    pub tasks: Tasks,
    pub crouch: Crouch,
    /// Joint limits: the URDF's, tightened (optional section: none = the URDF's as they are).
    #[serde(default, skip_serializing_if = "LimitsSpec::is_empty")]
    pub limits: LimitsSpec,
    /// Supervisor limits (every key required): the daemon's defaults for this robot.
    pub safety: SafetyConfig,
    /// The gains the daemon runs this robot with when its config names no `control.preset`
    /// (every key required; docs/daemon.md "Robot defaults").
    pub gains: Gains,
    /// Frames added to the model before the frame checks (none for HOAP-2: its URDF has them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_frames: Vec<ExtraFrame>,
    /// Joint armature [kg·m²] by joint name (optional; a joint not listed has none): the rotor
    /// inertia the URDF does not carry ([`crate::model::Model::armature`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub armature: BTreeMap<String, f64>,
}

/// Largest joint angle a posture may name [deg].
pub const MAX_POSTURE_DEG: f64 = 180.0;

impl RobotDescription {
    /// Parses and checks a description.
    pub fn from_toml_str(text: &str) -> Result<Self, RobotError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| RobotError::Toml(e.to_string()))?;
        require_every_key(&table, "gains", &Gains::paper())?;
        let d: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| RobotError::Toml(e.to_string()))?;
        d.validate()?;
        Ok(d)
    }

    /// HOAP-2 (`models/hoap2.toml`, embedded).
    pub fn hoap2() -> Result<Self, RobotError> {
        Self::from_toml_str(HOAP2_TOML)
    }

    /// Reads and checks a description file (setup).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, RobotError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    /// The URDF path for a description that lives in directory `dir` (a `package://` path is
    /// returned as written: see [`Self::resolve_urdf`]).
    pub fn urdf_path(&self, dir: &Path) -> PathBuf {
        dir.join(&self.urdf)
    }

    /// The URDF file: `dir/urdf` for a relative path; for `package://<package>/<path>` the
    /// first `<d>/<package>/<path>` that exists, `d` in `package_dirs` in order (the directories
    /// that hold packages, as ROS_PACKAGE_PATH; example-robot-data's is its install's `share`).
    /// Setup (looks at the file system); fails naming the searched directories.
    pub fn resolve_urdf(
        &self,
        dir: &Path,
        package_dirs: &[PathBuf],
    ) -> Result<PathBuf, RobotError> {
        let Some(rest) = self.urdf.strip_prefix(PACKAGE_PREFIX) else {
            return Ok(self.urdf_path(dir));
        };
        let (package, _) = rest.split_once('/').unwrap_or((rest, ""));
        if package.is_empty() || rest.split('/').any(|c| c == "..") {
            return Err(invalid(
                "urdf",
                format!("`{}`: want package://<package>/<path>", self.urdf),
            ));
        }
        package_dirs
            .iter()
            .map(|d| d.join(rest))
            .find(|p| p.is_file())
            .ok_or_else(|| {
                invalid(
                    "urdf",
                    format!(
                        "`{}`: no package directory holds it (searched: {:?}; give the directory \
                         that contains `{package}/` with --package-path or DCMWALK_PACKAGE_PATH)",
                        self.urdf, package_dirs
                    ),
                )
            })
    }

    /// The model of this description: its URDF ([`Self::resolve_urdf`]) with
    /// [`RobotDescription::extra_frames`] added, checked against the description
    /// ([`Self::check_model`]). Setup.
    pub fn load_model<const NJ: usize>(
        &self,
        dir: &Path,
        package_dirs: &[PathBuf],
    ) -> Result<Model<NJ>, RobotError> {
        let urdf = self.resolve_urdf(dir, package_dirs)?;
        let mut model = Model::<NJ>::from_urdf_file(&urdf)?;
        self.add_extra_frames(&mut model)?;
        self.check_model(&model)?;
        self.apply_armature(&mut model)?;
        Ok(model)
    }

    /// Sets [`Model::armature`] from [`RobotDescription::armature`] (a joint not listed: 0):
    /// each name a joint of the model, each value finite and ≥ 0, else the error names
    /// `armature.<joint>`.
    pub fn apply_armature<const NJ: usize>(&self, model: &mut Model<NJ>) -> Result<(), RobotError> {
        let mut armature = [0.0; NJ];
        for (name, &a) in &self.armature {
            let field = format!("armature.{name}");
            let k = model.joint_index(name).map_err(|_| {
                invalid(field.clone(), format!("joint `{name}` is not in the URDF"))
            })?;
            if !(a.is_finite() && a >= 0.0) {
                return Err(invalid(
                    field,
                    format!("{a}: must be finite and >= 0 kg m^2"),
                ));
            }
            armature[k] = a;
        }
        model.armature = armature;
        Ok(())
    }

    /// Adds [`RobotDescription::extra_frames`] to `model` (in file order: a frame may hang from
    /// an earlier one).
    pub fn add_extra_frames<const NJ: usize>(
        &self,
        model: &mut Model<NJ>,
    ) -> Result<(), RobotError> {
        for (i, f) in self.extra_frames.iter().enumerate() {
            let parent = model.frame_id(&f.parent).map_err(|_| {
                invalid(
                    format!("extra_frames[{i}].parent"),
                    format!("frame `{}` is not in the URDF", f.parent),
                )
            })?;
            let [r, p, y] = f.rpy_deg.map(f64::to_radians);
            let rot =
                DMat3::from_rotation_z(y) * DMat3::from_rotation_y(p) * DMat3::from_rotation_x(r);
            model
                .add_frame(&f.name, parent, DVec3::from_array(f.xyz_m), rot)
                .map_err(|e| invalid(format!("extra_frames[{i}].name"), e.to_string()))?;
        }
        Ok(())
    }

    /// Joints of one group.
    pub fn group(&self, g: Group) -> &[String] {
        let j = &self.joint_groups;
        match g {
            Group::Legs => &j.legs,
            Group::Arms => &j.arms,
            Group::Waist => &j.waist,
            Group::Head => &j.head,
        }
    }

    /// The contact entry of `frame`.
    pub fn contact(&self, frame: &str) -> Option<&Contact> {
        self.contacts.iter().find(|c| c.frame == frame)
    }

    /// The feet's frames, right then left (`end_effectors.feet`, exactly two: checked).
    pub fn feet(&self) -> [&str; 2] {
        let f = &self.end_effectors.feet;
        [
            f.first().map_or("", String::as_str),
            f.get(1).map_or("", String::as_str),
        ]
    }

    /// The feet's sole rectangle and μ for the controller and the planner: the `[[contacts]]`
    /// of the two feet, which must agree ([`FootContact::from_contacts`]).
    pub fn foot_contact(&self) -> Result<FootContact, RobotError> {
        FootContact::from_contacts(&self.contacts, self.feet()).map_err(|e| invalid(e.field, e.why))
    }

    /// `(joint, deg)` of a crouch posture: `common_deg` then the posture's own joints.
    pub fn crouch_deg(&self, posture: &str) -> Result<Vec<(&str, f64)>, RobotError> {
        let own = self.crouch.postures.get(posture).ok_or_else(|| {
            invalid(
                "crouch.postures",
                format!(
                    "no posture `{posture}` (have: {})",
                    self.posture_names().join(", ")
                ),
            )
        })?;
        Ok(self
            .crouch
            .common_deg
            .iter()
            .chain(own.iter())
            .map(|(n, d)| (n.as_str(), *d))
            .collect())
    }

    /// Posture names, sorted.
    pub fn posture_names(&self) -> Vec<&str> {
        self.crouch.postures.keys().map(String::as_str).collect()
    }

    /// The default gains: what `dcmwalkd` runs this robot with when its config names no
    /// `control.preset` (docs/daemon.md "Robot defaults").
    pub fn default_gains(&self) -> Gains {
        self.gains
    }

    /// The safety limits of the supervisor.
    pub fn safety_config(&self) -> SafetyConfig {
        self.safety
    }

    /// Checks every value and the consistency between sections (no model needed).
    pub fn validate(&self) -> Result<(), RobotError> {
        if self.name.trim().is_empty() {
            return Err(invalid("name", "empty"));
        }
        if self.urdf.trim().is_empty() {
            return Err(invalid("urdf", "empty"));
        }
        if self.joint_count == 0 {
            return Err(invalid("joint_count", "must be > 0"));
        }
        self.validate_extra_frames()?;
        self.validate_contacts()?;
        self.validate_groups()?;
        self.validate_crouch()?;
        if !self.crouch.postures.contains_key(&self.default_gait) {
            return Err(invalid(
                "default_gait",
                format!(
                    "`{}` is not a crouch posture (have: {})",
                    self.default_gait,
                    self.posture_names().join(", ")
                ),
            ));
        }
        self.validate_safety()?;
        self.validate_gains()?;
        self.limits.validate()
    }

    fn validate_extra_frames(&self) -> Result<(), RobotError> {
        for (i, f) in self.extra_frames.iter().enumerate() {
            let field = |k: &str| format!("extra_frames[{i}].{k}");
            if f.name.trim().is_empty() {
                return Err(invalid(field("name"), "empty"));
            }
            if self.extra_frames[..i].iter().any(|o| o.name == f.name) {
                return Err(invalid(field("name"), format!("`{}` listed twice", f.name)));
            }
            if f.parent.trim().is_empty() {
                return Err(invalid(field("parent"), "empty"));
            }
            if f.xyz_m.iter().any(|v| !v.is_finite() || v.abs() > 10.0) {
                return Err(invalid(
                    field("xyz_m"),
                    format!("{:?}: must be finite, |v| <= 10 m", f.xyz_m),
                ));
            }
            if f.rpy_deg.iter().any(|v| !v.is_finite() || v.abs() > 360.0) {
                return Err(invalid(
                    field("rpy_deg"),
                    format!("{:?}: must be finite, |v| <= 360 deg", f.rpy_deg),
                ));
            }
        }
        Ok(())
    }

    fn validate_contacts(&self) -> Result<(), RobotError> {
        if self.contacts.is_empty() {
            return Err(invalid("contacts", "at least one contact frame is needed"));
        }
        for (i, c) in self.contacts.iter().enumerate() {
            let f = |k: &str| format!("contacts[{i}].{k}");
            if c.frame.trim().is_empty() {
                return Err(invalid(f("frame"), "empty"));
            }
            if self.contacts[..i].iter().any(|o| o.frame == c.frame) {
                return Err(invalid(f("frame"), format!("`{}` listed twice", c.frame)));
            }
            for (k, v) in [
                ("x_min_m", c.x_min_m),
                ("x_max_m", c.x_max_m),
                ("y_min_m", c.y_min_m),
                ("y_max_m", c.y_max_m),
            ] {
                if !v.is_finite() || v.abs() > 1.0 {
                    return Err(invalid(f(k), format!("{v}: must be finite, |v| <= 1 m")));
                }
            }
            if !(c.x_min_m < 0.0 && 0.0 < c.x_max_m) {
                return Err(invalid(
                    f("x_min_m"),
                    format!(
                        "[{}, {}] must contain the sole frame origin (x_min < 0 < x_max)",
                        c.x_min_m, c.x_max_m
                    ),
                ));
            }
            if !(c.y_min_m < 0.0 && 0.0 < c.y_max_m) {
                return Err(invalid(
                    f("y_min_m"),
                    format!(
                        "[{}, {}] must contain the sole frame origin (y_min < 0 < y_max)",
                        c.y_min_m, c.y_max_m
                    ),
                ));
            }
            if !(c.friction_mu.is_finite() && c.friction_mu > 0.0) {
                return Err(invalid(
                    f("friction_mu"),
                    format!("{}: must be finite and > 0", c.friction_mu),
                ));
            }
        }
        let feet = &self.end_effectors.feet;
        if feet.len() != 2 {
            return Err(invalid(
                "end_effectors.feet",
                format!(
                    "{} frames: a biped's two feet, right first (the order of the contact \
                     wrenches [F_R; F_L])",
                    feet.len()
                ),
            ));
        }
        if feet[0] == feet[1] {
            return Err(invalid(
                "end_effectors.feet[1]",
                "the same frame as the right foot",
            ));
        }
        for (i, foot) in feet.iter().enumerate() {
            if self.contact(foot).is_none() {
                return Err(invalid(
                    format!("end_effectors.feet[{i}]"),
                    format!("`{foot}` is not a frame of [[contacts]]"),
                ));
            }
        }
        for (i, h) in self.end_effectors.hands.iter().enumerate() {
            if h.trim().is_empty() {
                return Err(invalid(format!("end_effectors.hands[{i}]"), "empty"));
            }
        }
        Ok(())
    }

    fn validate_groups(&self) -> Result<(), RobotError> {
        let mut seen: BTreeMap<&str, Group> = BTreeMap::new();
        for g in Group::ALL {
            for (i, j) in self.group(g).iter().enumerate() {
                if let Some(other) = seen.insert(j.as_str(), g) {
                    return Err(invalid(
                        format!("joint_groups.{}[{i}]", g.name()),
                        format!("joint `{j}` is already in group {}", other.name()),
                    ));
                }
            }
        }
        if seen.len() != self.joint_count {
            return Err(invalid(
                "joint_groups",
                format!(
                    "{} joints in the groups, joint_count is {}",
                    seen.len(),
                    self.joint_count
                ),
            ));
        }
        let t = &self.tasks;
        for (i, g) in t.damped.iter().enumerate() {
            if t.end_links.contains(g) {
                return Err(invalid(
                    format!("tasks.damped[{i}]"),
                    format!("group {} is also in tasks.end_links", g.name()),
                ));
            }
        }
        for g in Group::ALL {
            let n = t
                .end_links
                .iter()
                .chain(&t.damped)
                .filter(|&&x| x == g)
                .count();
            if n > 1 {
                return Err(invalid(
                    "tasks",
                    format!("group {} listed more than once", g.name()),
                ));
            }
            if n == 0 && !self.group(g).is_empty() {
                return Err(invalid(
                    "tasks",
                    format!(
                        "group {} has joints but no task (end_links or damped)",
                        g.name()
                    ),
                ));
            }
        }
        if !t.end_links.contains(&Group::Legs) {
            return Err(invalid(
                "tasks.end_links",
                "must contain legs (the feet are the end links)",
            ));
        }
        Ok(())
    }

    fn validate_crouch(&self) -> Result<(), RobotError> {
        let c = &self.crouch;
        if !(c.base_height_flat_m.is_finite() && c.base_height_flat_m > 0.0) {
            return Err(invalid(
                "crouch.base_height_flat_m",
                format!("{}: must be finite and > 0", c.base_height_flat_m),
            ));
        }
        if !c.postures.contains_key("flat") {
            return Err(invalid(
                "crouch.postures",
                "posture `flat` is needed (base_height_flat_m refers to it)",
            ));
        }
        let in_groups = |j: &str| {
            Group::ALL
                .iter()
                .any(|&g| self.group(g).iter().any(|n| n == j))
        };
        let check = |field: String, joints: &BTreeMap<String, f64>| -> Result<(), RobotError> {
            for (j, deg) in joints {
                let f = format!("{field}.{j}");
                if !in_groups(j) {
                    return Err(invalid(f, "not a joint of joint_groups"));
                }
                if !(deg.is_finite() && deg.abs() <= MAX_POSTURE_DEG) {
                    return Err(invalid(
                        f,
                        format!("{deg} deg: must be finite, |deg| <= {MAX_POSTURE_DEG}"),
                    ));
                }
            }
            Ok(())
        };
        check("crouch.common_deg".into(), &c.common_deg)?;
        for (name, joints) in &c.postures {
            let field = format!("crouch.postures.{name}");
            check(field.clone(), joints)?;
            if let Some(j) = joints.keys().find(|j| c.common_deg.contains_key(*j)) {
                return Err(invalid(
                    format!("{field}.{j}"),
                    "already set in crouch.common_deg (one place per value)",
                ));
            }
        }
        Ok(())
    }

    /// The supervisor's ranges ([`SafetyConfig::validate`], the daemon config's check too).
    fn validate_safety(&self) -> Result<(), RobotError> {
        self.safety_config()
            .validate()
            .map_err(|e| invalid(e.field, format!("{}: {}", e.value, e.why)))
    }

    /// The gains' ranges ([`Gains::validate`], the daemon config's and the controller's check).
    fn validate_gains(&self) -> Result<(), RobotError> {
        self.gains.validate().map_err(|e| {
            invalid(
                format!("gains.{}", e.key),
                format!("{}: {}", e.value, e.why),
            )
        })
    }

    /// Checks the description against a loaded model: the joint count, every joint of the model
    /// in a group (and no other), the contact and end-effector frames, and each posture inside
    /// the joint limits.
    pub fn check_model<const NJ: usize>(&self, model: &Model<NJ>) -> Result<(), RobotError> {
        if self.joint_count != NJ {
            return Err(invalid(
                "joint_count",
                format!("{} but the model has {NJ} joints", self.joint_count),
            ));
        }
        for g in Group::ALL {
            for (i, j) in self.group(g).iter().enumerate() {
                if model.joint_index(j).is_err() {
                    return Err(invalid(
                        format!("joint_groups.{}[{i}]", g.name()),
                        format!("joint `{j}` is not in the URDF"),
                    ));
                }
            }
        }
        let frames = self.contacts.iter().map(|c| ("contacts", &c.frame)).chain(
            self.end_effectors
                .hands
                .iter()
                .map(|h| ("end_effectors.hands", h)),
        );
        for (field, f) in frames {
            if model.frame_id(f).is_err() {
                return Err(invalid(field, format!("frame `{f}` is not in the URDF")));
            }
        }
        for name in self.posture_names() {
            for (j, deg) in self.crouch_deg(name)? {
                let k = model.joint_index(j)?;
                let rad = deg.to_radians();
                if rad < model.lower[k] || rad > model.upper[k] {
                    return Err(invalid(
                        format!("crouch.postures.{name}.{j}"),
                        format!(
                            "{deg} deg outside the URDF limits [{:.2}, {:.2}] deg",
                            model.lower[k].to_degrees(),
                            model.upper[k].to_degrees()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Joints damped by task 3, in the model's joint order.
    pub fn damped_mask<const NJ: usize>(
        &self,
        model: &Model<NJ>,
    ) -> Result<[bool; NJ], RobotError> {
        let mut mask = [false; NJ];
        for g in &self.tasks.damped {
            for j in self.group(*g) {
                mask[model.joint_index(j)?] = true;
            }
        }
        Ok(mask)
    }
}

/// Refuses a `[section]` of `table` that lacks a key of `complete` (a value whose serialized
/// keys are every field): a description states every gain (the daemon fills a config's).
fn require_every_key<T: Serialize>(
    table: &toml::Table,
    section: &str,
    complete: &T,
) -> Result<(), RobotError> {
    let Some(given) = table.get(section).and_then(|s| s.as_table()) else {
        return Ok(()); // absent: serde names the missing section
    };
    let all = toml::Table::try_from(complete).map_err(|e| RobotError::Toml(e.to_string()))?;
    match all.keys().find(|k| !given.contains_key(*k)) {
        Some(k) => Err(invalid(
            format!("{section}.{k}"),
            "missing (a description gives every key of its section)",
        )),
        None => Ok(()),
    }
}
