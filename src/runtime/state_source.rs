//! Where the tick's `RobotState` comes from (config `estimator`): the simulator's ground truth,
//! or the kinematic-inertial estimator on the measured fields (`crate::estimate`). Also the
//! estimate-vs-ground-truth figures of the tick's record.

use super::record::BaseRecord;
use super::sensors::Sensors;
use super::supervisor::{check_tilt, BaseSource, Fault, SafetyConfig};
use crate::estimate::{update, EstimateError, EstimatorConfig, EstimatorState, LegError};
use crate::model::Model;
use crate::plan::{Plan, Side, Support};
use crate::rbd::RobotState;
use serde::{Deserialize, Serialize};

/// Config `estimator`: the source of the base state.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// The simulator's ground-truth base fields (evaluation only; a robot has none).
    GroundTruth,
    /// `crate::estimate` on encoders, IMU, foot wrenches and the plan (`[kinematic_inertial]`).
    /// The default: what a robot can run.
    #[default]
    KinematicInertial,
}

/// A state source that cannot start (setup).
#[derive(Debug, thiserror::Error)]
pub enum StateSourceError {
    #[error("estimator setup: {0}")]
    Setup(#[from] LegError),
    #[error("estimator on the hello sample: {0}")]
    Hello(EstimateError),
}

/// The state source of the loop for an `NJ`-joint model (setup allocates; `state` does not).
pub enum StateSource<const NJ: usize> {
    GroundTruth,
    Estimator(Box<EstimatorState<NJ>>),
}

fn stance(s: Support) -> (bool, bool) {
    match s {
        Support::Both => (true, true),
        Support::Left => (false, true),
        Support::Right => (true, false),
    }
}

/// The plan's sole height (world z, m) of each foot (right, left) at plan step `step`
/// (`TickReport::step`): the target of its last swing up to and including footstep `step`,
/// else the start of its next swing; `None` without a plan or for a foot that never swings.
/// Fixed cost (at most the plan's footsteps), no allocation.
pub fn planned_sole_heights(plan: Option<&Plan>, step: usize) -> [Option<f64>; 2] {
    let mut z = [None; 2];
    let Some(plan) = plan else { return z };
    let idx = |s: Side| match s {
        Side::Right => 0,
        Side::Left => 1,
    };
    let swings = plan.swings();
    let n = step.min(swings.len());
    let (done, next) = swings.split_at(n);
    for s in done.iter().rev() {
        let k = idx(s.to.side);
        z[k] = z[k].or(Some(s.to.r_sole_w.z));
        if z[0].is_some() && z[1].is_some() {
            return z;
        }
    }
    for s in next {
        let k = idx(s.from.side);
        z[k] = z[k].or(Some(s.from.r_sole_w.z));
        if z[0].is_some() && z[1].is_some() {
            break;
        }
    }
    z
}

fn pack<const NJ: usize>(x: &RobotState<NJ>) -> [f64; 13] {
    let (r, q, v, w) = (x.r_base_w, x.quat_base_w, x.v_base_w, x.omega_base_w);
    [
        r.x, r.y, r.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z,
    ]
}

impl<const NJ: usize> StateSource<NJ> {
    /// Setup for `kind`; the estimator's leg chains come from `model` and the robot spec's
    /// feet `feet` (right, left).
    pub fn new(
        kind: EstimatorKind,
        cfg: &EstimatorConfig,
        model: &Model<NJ>,
        feet: [&str; 2],
    ) -> Result<Self, StateSourceError> {
        Ok(match kind {
            EstimatorKind::GroundTruth => StateSource::GroundTruth,
            EstimatorKind::KinematicInertial => {
                StateSource::Estimator(Box::new(EstimatorState::new(model, feet, *cfg)?))
            }
        })
    }

    /// Which sensor fields the supervisor checks.
    pub fn base_source(&self) -> BaseSource {
        match self {
            StateSource::GroundTruth => BaseSource::GroundTruth,
            StateSource::Estimator(_) => BaseSource::Measured,
        }
    }

    /// The hand-over state for the controller's setup, from the plant's hello sample (both
    /// feet down). The estimator starts at the hello's base pose (the start mark: the walk's
    /// world frame), takes roll and pitch from the accelerometer, and is reset again so the
    /// first tick is its first update.
    pub fn initial(
        &mut self,
        model: &Model<NJ>,
        hello: &Sensors<NJ>,
    ) -> Result<RobotState<NJ>, StateSourceError> {
        let gt = hello.ground_truth_state();
        match self {
            StateSource::GroundTruth => Ok(gt),
            StateSource::Estimator(est) => {
                est.reset(gt.r_base_w, gt.quat_base_w);
                let m = hello.measurements(true, true);
                let x = update(model, est, &m)
                    .map_err(StateSourceError::Hello)?
                    .state;
                est.reset(gt.r_base_w, gt.quat_base_w);
                Ok(x)
            }
        }
    }

    /// The state of this tick. `support` is the plan's support phase and `sole_z` the plan's
    /// sole heights (right, left; [`planned_sole_heights`]), both of the last tick's report: one
    /// tick late. Estimator errors and an estimated tilt beyond the bound are faults.
    pub fn state(
        &mut self,
        model: &Model<NJ>,
        s: &Sensors<NJ>,
        support: Support,
        sole_z: [Option<f64>; 2],
        safety: &SafetyConfig,
    ) -> Result<RobotState<NJ>, Fault> {
        match self {
            StateSource::GroundTruth => Ok(s.ground_truth_state()),
            StateSource::Estimator(est) => {
                let (r, l) = stance(support);
                let mut m = s.measurements(r, l);
                (m.plan_sole_z_r_w, m.plan_sole_z_l_w) = (sole_z[0], sole_z[1]);
                let x = update(model, est, &m).map_err(Fault::Estimator)?.state;
                check_tilt(x.quat_base_w, safety)?;
                Ok(x)
            }
        }
    }

    /// Estimate and ground truth of sample `s` for the telemetry record.
    pub fn record(&self, s: &Sensors<NJ>) -> BaseRecord {
        let gt = pack(&s.ground_truth_state());
        match self {
            StateSource::GroundTruth => BaseRecord {
                est: gt,
                gt,
                contact_r: s.contact_r,
                contact_l: s.contact_l,
            },
            StateSource::Estimator(est) => {
                let e = est.estimate();
                BaseRecord {
                    est: pack(&e.state),
                    gt,
                    contact_r: e.quality.contact_r,
                    contact_l: e.quality.contact_l,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{stairs, InitialFeet, PlanParams, StairsParams};
    use crate::robot::RobotDescription;
    use nalgebra::Vector3;

    #[test]
    fn planned_sole_heights_follow_the_footholds() {
        // Feet lifted 5 mm at the start so "initial" differs from every tread height.
        let mut initial = InitialFeet::new(
            Vector3::new(0.0, 0.039, 0.0),
            Vector3::new(0.0, -0.039, 0.0),
        );
        initial.left.r_sole_w.z += 0.005;
        initial.right.r_sole_w.z += 0.005;
        let sole = RobotDescription::hoap2()
            .unwrap()
            .foot_contact()
            .unwrap()
            .sole;
        let steps = stairs(&StairsParams::paper(initial, &sole)).unwrap();
        let c0 = initial.midpoint_w() + Vector3::new(-0.0123, 0.0004, 0.240);
        let plan = Plan::new(&PlanParams::stairs(0.240, 9.81), &initial, &steps, &c0).unwrap();
        assert_eq!(planned_sole_heights(None, 3), [None, None]);
        // Oracle: the last footstep of that side up to `step`, else where the foot started.
        for step in 0..=steps.len() + 2 {
            let last = |side: Side, z0: f64| {
                steps[..step.min(steps.len())]
                    .iter()
                    .rev()
                    .find(|f| f.side == side)
                    .map_or(z0, |f| f.r_sole_w.z)
            };
            let want = [
                last(Side::Right, initial.right.r_sole_w.z),
                last(Side::Left, initial.left.r_sole_w.z),
            ];
            assert_eq!(
                planned_sole_heights(Some(&plan), step),
                [Some(want[0]), Some(want[1])],
                "step {step}"
            );
        }
        // The stairs really climb (the oracle is not all zeros).
        assert!(planned_sole_heights(Some(&plan), 7)[1].unwrap() > 0.1);
    }
}
