//! Why a walk cannot be used ([`WalkError`]): each variant names the field or the footstep;
//! control flow reads the variants, never the text.

use super::rules::StepViolation;
use crate::model::ModelError;
use crate::plan::{PlanError, Side};

/// Why a walk cannot be used; names the field or the footstep (1-based, as in the docs).
#[derive(Debug, thiserror::Error)]
pub enum WalkError {
    #[error("walk.{field}: {why}")]
    Field { field: &'static str, why: String },
    #[error("walk footstep {index}: {why}")]
    Footstep { index: usize, why: String },
    /// A footstep breaks a walk limit ([`check_step`]).
    #[error("walk footstep {index}: {violation}")]
    Step {
        index: usize,
        violation: StepViolation,
    },
    /// Along the plan, a leg is stretched beyond `limits.max_leg_extension` ([`leg_extension`]).
    #[error("walk footstep {index}: out of reach at t = {t:.3} s: the {side:?} hip-to-ankle distance is {ratio:.3} of the straight leg ({leg_mm:.1} mm) > limits.max_leg_extension = {max}")]
    OutOfReach {
        index: usize,
        t: f64,
        side: Side,
        ratio: f64,
        leg_mm: f64,
        max: f64,
    },
    /// Along the plan fitted to the joint speeds ([`crate::plan::fit`]), a joint still needs
    /// more than its speed limit after the timing fit's passes.
    #[error("walk footstep {index}: {joint} needs {value:.2} rad/s at t = {t:.3} s, {ratio:.2} of its {limit:.2} rad/s limit after the timing fit (> 1): a longer single support (t_step) or a shorter step")]
    JointSpeed {
        index: usize,
        joint: String,
        value: f64,
        ratio: f64,
        limit: f64,
        t: f64,
    },
    /// Along the plan ([`crate::plan::fit`]), a joint goes beyond a position limit.
    #[error("walk footstep {index}: {joint} reaches {deg:.1} deg at t = {t:.3} s, beyond its limits [{lo_deg:.1}, {hi_deg:.1}] deg")]
    JointPosition {
        index: usize,
        joint: String,
        deg: f64,
        lo_deg: f64,
        hi_deg: f64,
        t: f64,
    },
    /// The joint motion along the plan could not be found ([`crate::plan::joint_use`]).
    #[error("walk footstep {index}: joint check along the plan: {source}")]
    JointUse {
        index: usize,
        source: crate::plan::joint_use::JointUseError,
    },
    #[error("walk: {0}")]
    Plan(#[from] PlanError),
    #[error("walk: leg reach from the model: {0}")]
    Model(#[from] ModelError),
    #[error("walk: the robot description: {0}")]
    Robot(#[from] crate::robot::RobotError),
}

pub(super) fn field(field: &'static str, why: impl Into<String>) -> WalkError {
    WalkError::Field {
        field,
        why: why.into(),
    }
}

impl WalkError {
    /// A leg out of reach: in a stance ([`StepViolation::Reach`]) or along the plan.
    pub fn is_out_of_reach(&self) -> bool {
        matches!(
            self,
            WalkError::OutOfReach { .. }
                | WalkError::Step {
                    violation: StepViolation::Reach { .. },
                    ..
                }
        )
    }
}

pub(super) fn step_err(index: usize, why: impl Into<String>) -> WalkError {
    WalkError::Footstep {
        index,
        why: why.into(),
    }
}
