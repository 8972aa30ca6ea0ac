//! The robot spec: a robot description resolved once against its model into the facts every
//! consumer reads — the model (with its gravity), the feet in their order (right, left) with
//! their frames, sole and μ, the joints damped by task 3 (`[tasks] damped`), the crouch
//! postures as joint vectors, the joint limits, the safety limits and the default gains. The
//! controller, the planner, the estimator and the MCAP writer take their robot facts from here;
//! `dcmwalk robot --json` prints it for the Python plants. Setup only.
use super::{invalid, JointLimits, RobotDescription, RobotError};
use crate::contact::FootContact;
use crate::control::Gains;
use crate::model::{FrameId, Model};
use crate::rbd::{posture, Data, RobotState};
use crate::safety::SafetyConfig;
use nalgebra::SVector;
use std::path::{Path, PathBuf};

/// The feet of a spec, right first (the order of the contact wrenches `[F_R; F_L]`, of
/// `end_effectors.feet`, of the plants' feet).
#[derive(Clone, Debug, PartialEq)]
pub struct Feet {
    /// The contact frames' names (right, left).
    pub names: [String; 2],
    /// The contact frames in the model (right, left).
    pub frames: [FrameId; 2],
    /// Their sole rectangle and μ (one for both feet).
    pub contact: FootContact,
}

/// A robot description resolved against its model (see the module doc).
#[derive(Clone, Debug)]
pub struct RobotSpec<const NJ: usize> {
    description: RobotDescription,
    model: Model<NJ>,
    feet: Feet,
    damped: [bool; NJ],
    /// Crouch postures by name (sorted), joint order.
    crouch: Vec<(String, SVector<f64, NJ>)>,
    /// Index of `default_gait`'s posture in `crouch`.
    default_crouch: usize,
    limits: JointLimits<NJ>,
}

/// `models/hoap2.urdf`, embedded (for [`RobotSpec::hoap2`]).
pub const HOAP2_URDF: &str = include_str!("../../models/hoap2.urdf");

impl RobotSpec<{ crate::model::HOAP2_NJ }> {
    /// HOAP-2: `models/hoap2.toml` with `models/hoap2.urdf`, both embedded (no I/O; checked by
    /// the tests, so it cannot fail in a build that passed them).
    pub fn hoap2() -> Result<Self, RobotError> {
        Self::new(RobotDescription::hoap2()?, HOAP2_URDF)
    }
}

impl<const NJ: usize> RobotSpec<NJ> {
    /// The spec of `description` with its URDF given as text (no I/O).
    pub fn new(description: RobotDescription, urdf_text: &str) -> Result<Self, RobotError> {
        let model = Model::<NJ>::from_urdf_str(urdf_text)?;
        Self::from_model(description, model)
    }

    /// Reads the description file `path` and its URDF (relative to it, or `package://` in
    /// `package_dirs`: [`RobotDescription::resolve_urdf`]) and resolves them (setup; the file
    /// reads of a robot).
    pub fn load(path: &Path, package_dirs: &[PathBuf]) -> Result<Self, RobotError> {
        let description = RobotDescription::load(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let model = description.load_model::<NJ>(dir, package_dirs)?;
        Self::from_model(description, model)
    }

    /// The spec of `description` for `model` loaded from its URDF (the description's extra
    /// frames are added when the model lacks them). Checks the description against the model
    /// ([`RobotDescription::check_model`]), resolves the limits, and checks that the first foot
    /// is the right one (its sole to the right of the other's in the default crouch) and that
    /// every crouch posture is inside the limits.
    pub fn from_model(
        description: RobotDescription,
        mut model: Model<NJ>,
    ) -> Result<Self, RobotError> {
        let have_extra = description
            .extra_frames
            .iter()
            .all(|f| model.frame_id(&f.name).is_ok());
        if !have_extra {
            description.add_extra_frames(&mut model)?;
        }
        description.check_model(&model)?;
        description.apply_armature(&mut model)?;
        let g = model.gravity;
        if g.x != 0.0 || g.y != 0.0 || g.z >= 0.0 || !g.z.is_finite() {
            return Err(invalid(
                "gravity",
                format!(
                    "{:?}: the method takes gravity along world -z",
                    model.gravity
                ),
            ));
        }
        let [r, l] = description.feet();
        let frames = [model.frame_id(r)?, model.frame_id(l)?];
        let feet = Feet {
            names: [r.to_string(), l.to_string()],
            frames,
            contact: description.foot_contact()?,
        };
        let damped = description.damped_mask(&model)?;
        let limits = description.limits.resolve(&model)?;
        let mut crouch = Vec::new();
        for name in description.posture_names() {
            let theta = posture::crouch(&model, &description, name)?;
            for (k, q) in theta.iter().enumerate() {
                if *q < limits.lower[k] || *q > limits.upper[k] {
                    return Err(invalid(
                        format!("crouch.postures.{name}.{}", model.joint_names[k]),
                        format!(
                            "{:.2} deg outside the limits [{:.2}, {:.2}] deg (limits)",
                            q.to_degrees(),
                            limits.lower[k].to_degrees(),
                            limits.upper[k].to_degrees()
                        ),
                    ));
                }
            }
            crouch.push((name.to_string(), theta));
        }
        let default_crouch = crouch
            .iter()
            .position(|(n, _)| *n == description.default_gait)
            .ok_or_else(|| invalid("default_gait", "not a crouch posture"))?;
        let spec = Self {
            description,
            model,
            feet,
            damped,
            crouch,
            default_crouch,
            limits,
        };
        spec.check_feet_order()?;
        Ok(spec)
    }

    /// The first foot is the right one: in the default crouch (base upright, yaw 0) its sole is
    /// at a smaller base-frame y than the other's.
    fn check_feet_order(&self) -> Result<(), RobotError> {
        let theta = self.default_crouch();
        let y = self
            .feet
            .frames
            .map(|f| frame_in_base(&self.model, theta, f).y);
        if y[0] < y[1] {
            return Ok(());
        }
        Err(invalid(
            "end_effectors.feet",
            format!(
                "`{}` (y = {:.3} m) is not to the right of `{}` (y = {:.3} m) in the `{}` crouch: \
                 list the right foot first",
                self.feet.names[0], y[0], self.feet.names[1], y[1], self.description.default_gait
            ),
        ))
    }

    /// The description it was resolved from.
    pub fn description(&self) -> &RobotDescription {
        &self.description
    }

    /// The robot's name.
    pub fn name(&self) -> &str {
        &self.description.name
    }

    /// The model (with the description's extra frames; gravity in [`Model::gravity`]).
    pub fn model(&self) -> &Model<NJ> {
        &self.model
    }

    /// The model, for the owner that keeps no spec.
    pub fn into_model(self) -> Model<NJ> {
        self.model
    }

    /// The feet, right first.
    pub fn feet(&self) -> &Feet {
        &self.feet
    }

    /// Joints damped by task 3 (method.md (20)): the `[tasks] damped` groups, joint order.
    pub fn damped(&self) -> &[bool; NJ] {
        &self.damped
    }

    /// The joint limits: the URDF's, tightened by `[limits]`.
    pub fn limits(&self) -> &JointLimits<NJ> {
        &self.limits
    }

    /// The supervisor's bounds (`[safety]`).
    pub fn safety(&self) -> SafetyConfig {
        self.description.safety
    }

    /// The default gains (`[gains]`).
    pub fn gains(&self) -> Gains {
        self.description.gains
    }

    /// Crouch postures by name (sorted) with their joint vectors.
    pub fn crouch_postures(&self) -> impl Iterator<Item = (&str, &SVector<f64, NJ>)> {
        self.crouch.iter().map(|(n, t)| (n.as_str(), t))
    }

    /// The joint vector of crouch posture `name`.
    pub fn crouch(&self, name: &str) -> Result<&SVector<f64, NJ>, RobotError> {
        self.crouch
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t)
            .ok_or_else(|| {
                invalid(
                    "crouch.postures",
                    format!(
                        "no posture `{name}` (have: {})",
                        self.description.posture_names().join(", ")
                    ),
                )
            })
    }

    /// The posture of `default_gait`: its name and joint vector.
    pub fn default_crouch(&self) -> &SVector<f64, NJ> {
        &self.crouch[self.default_crouch].1
    }

    /// The robot standing on its feet in joint posture `theta`: base upright, zero velocity,
    /// the mean sole height 0 (setup).
    pub fn standing<const NV: usize>(&self, theta: &SVector<f64, NJ>) -> RobotState<NJ> {
        let mut data = Data::<NJ, NV>::new(&self.model);
        posture::standing_on_feet(&self.model, &mut data, theta, &self.feet.frames)
    }
}

/// The origin of `frame` in the base frame at joint angles `theta` (setup: the chain from the
/// base composed as `rbd::kinematics` does, `R = R_p E Rot(a, θ)`, `r = r_p + R_p t`).
fn frame_in_base<const NJ: usize>(
    model: &Model<NJ>,
    theta: &SVector<f64, NJ>,
    frame: FrameId,
) -> glam::DVec3 {
    let Some(f) = model.frame(frame) else {
        return glam::DVec3::ZERO;
    };
    let mut chain = Vec::new();
    let mut b = f.body;
    while let Some(k) = b {
        chain.push(k);
        b = model.bodies[k].parent;
    }
    let (mut r, mut rot) = (glam::DVec3::ZERO, glam::DMat3::IDENTITY);
    for &k in chain.iter().rev() {
        let body = &model.bodies[k];
        r += rot * body.origin_translation;
        rot = rot * body.origin_rotation * glam::DMat3::from_axis_angle(body.axis, theta[k]);
    }
    r + rot * f.translation
}
