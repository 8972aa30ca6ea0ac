//! The joint limits checked along the plan at load (setup: allocates, iterates; docs/limits.md
//! "At plan time"). Unlike the tick's stages this file reads the model, the rigid-body code and
//! the plan: it is the plan-time half of the joint limits, kept beside the tick's half
//! ([`super::limits`]).
//!
//! The motion a plan needs: at every 2 ms the posture with the CoM on the plan's CoM (the CoM
//! following the desired DCM, `ẋ = ω (ξ − x)`, as the reach check of `plan::walk_config` takes
//! it), the base at its orientation reference and both soles on their references, the other
//! joints (arms) held at the hand-over posture: 15 equations in the base position and the 12 leg
//! joints, solved by Newton's method from the posture of the sample before; the joint speeds
//! from the same Jacobian at the plan's CoM velocity, sole twists and base angular velocity.
//! That is the joint motion the tick's tasks ask for when it tracks the plan: the tick can bound
//! it only by giving up tracking (the swing task's scale), so a plan that needs more than a
//! joint's limit is found here, naming the footstep and the joint.
use super::angular::rotation_error;
use super::limits::JointLimits;
use crate::contact::sole_frame_ids;
use crate::geom::{mat_to_na, to_na};
use crate::model::Model;
use crate::plan::{rot_z, FootRef, Plan};
use crate::rbd::{
    com, com_jacobian, frame_jacobian, frame_placement, kinematics, Data, RobotState,
};
use glam::{DQuat, DVec3};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

/// Sampling period of the check [s] (that of the reach check).
pub const PLAN_CHECK_DT_S: f64 = 2e-3;

/// Where one joint comes nearest to a limit along the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointPeak {
    /// The largest ratio (speed: `|θ̇| / v_max`; position: `|θ − mid| / half range`).
    pub ratio: f64,
    /// The value there (rad/s or rad).
    pub value: f64,
    /// Plan time [s] and footstep (`PlanSample::step`: 0 before the first lift-off).
    pub t: f64,
    pub step: usize,
}

impl Default for JointPeak {
    fn default() -> Self {
        Self {
            ratio: 0.0,
            value: 0.0,
            t: 0.0,
            step: 0,
        }
    }
}

impl JointPeak {
    fn update(&mut self, ratio: f64, value: f64, t: f64, step: usize) {
        if ratio > self.ratio {
            *self = Self {
                ratio,
                value,
                t,
                step,
            };
        }
    }
}

/// What a plan needs of each joint, and of each footstep.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanJointUse<const NJ: usize> {
    pub speed: [JointPeak; NJ],
    pub position: [JointPeak; NJ],
    /// Per footstep `k` (index `k`, 0 = before the first lift-off): the largest speed ratio over
    /// the joints while `PlanSample::step == k` (its swing and the double support after it).
    pub step_speed_ratio: Vec<f64>,
}

impl<const NJ: usize> PlanJointUse<NJ> {
    /// The joint with the largest speed ratio and its peak.
    pub fn worst_speed(&self) -> (usize, JointPeak) {
        worst(&self.speed)
    }

    /// The joint with the largest position ratio and its peak.
    pub fn worst_position(&self) -> (usize, JointPeak) {
        worst(&self.position)
    }
}

fn worst<const NJ: usize>(p: &[JointPeak; NJ]) -> (usize, JointPeak) {
    let mut best = (0, JointPeak::default());
    for (j, x) in p.iter().enumerate() {
        if x.ratio > best.1.ratio {
            best = (j, *x);
        }
    }
    best
}

/// Why the motion of a plan could not be found or does not fit the limits.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanLimitError {
    #[error("model: {0}")]
    Model(String),
    /// The posture could not be solved (out of reach, a singular leg).
    #[error("walk footstep {step}: no posture meets the plan at t = {t:.3} s ({why})")]
    NoPosture { step: usize, t: f64, why: String },
    #[error(
        "walk footstep {step}: {joint} needs {value:.2} rad/s at t = {t:.3} s, {ratio:.2} of its {limit:.2} rad/s limit (> {max:.2}): a longer single support or a shorter step"
    )]
    Speed {
        step: usize,
        joint: String,
        value: f64,
        ratio: f64,
        limit: f64,
        max: f64,
        t: f64,
    },
    #[error(
        "walk footstep {step}: {joint} reaches {deg:.1} deg at t = {t:.3} s, beyond its limits [{lo_deg:.1}, {hi_deg:.1}] deg"
    )]
    Position {
        step: usize,
        joint: String,
        deg: f64,
        lo_deg: f64,
        hi_deg: f64,
        t: f64,
    },
}

/// The leg joints (on the chains base → each sole), in joint order.
fn leg_joints<const NJ: usize>(
    model: &Model<NJ>,
    soles: &[crate::model::FrameId; 2],
) -> Vec<usize> {
    let mut on = [false; NJ];
    for &f in soles {
        let mut body = model.frame(f).and_then(|fr| fr.body);
        while let Some(k) = body {
            if let Some(x) = on.get_mut(k) {
                *x = true;
            }
            body = model.bodies.get(k).and_then(|b| b.parent);
        }
    }
    (0..NJ).filter(|&j| on[j]).collect()
}

/// The task of one sample: CoM position and velocity, base orientation and angular velocity,
/// both soles (right first).
struct Target {
    r_com_w: Vector3<f64>,
    v_com_w: Vector3<f64>,
    rot_base_w: Matrix3<f64>,
    omega_base_w: Vector3<f64>,
    feet: [FootRef; 2],
}

/// Newton's method on the 15 (or `3 + 6·2`) task equations in the base position and the leg
/// joints, from `state`; then the velocities. `state` holds the solution.
struct PostureSolver<const NJ: usize, const NV: usize> {
    data: Data<NJ, NV>,
    soles: [crate::model::FrameId; 2],
    legs: Vec<usize>,
}

impl<const NJ: usize, const NV: usize> PostureSolver<NJ, NV> {
    /// Columns of the unknowns in the usual coordinates: base linear velocity, the leg joints.
    fn columns(&self) -> Vec<usize> {
        (0..3).chain(self.legs.iter().map(|j| 6 + j)).collect()
    }

    /// The stacked task Jacobian (usual coordinates) at the current kinematics.
    fn jacobian(&mut self, model: &Model<NJ>) -> DMatrix<f64> {
        let n = 3 + 12;
        let mut jac = DMatrix::<f64>::zeros(n, NV);
        let mut jc = SMatrix::<f64, 3, NV>::zeros();
        com_jacobian(model, &self.data, &mut jc);
        jac.view_mut((0, 0), (3, NV)).copy_from(&jc);
        let mut jf = SMatrix::<f64, 6, NV>::zeros();
        for (k, &f) in self.soles.iter().enumerate() {
            frame_jacobian(model, &self.data, f, &mut jf);
            jac.view_mut((3 + 6 * k, 0), (6, NV)).copy_from(&jf);
        }
        jac
    }

    /// The task error at the current kinematics (CoM, then each sole's position and rotation).
    fn error(&self, model: &Model<NJ>, x: &Target) -> DVector<f64> {
        let mut e = DVector::<f64>::zeros(15);
        let c = to_na(self.data.r_com_w);
        e.rows_mut(0, 3).copy_from(&(x.r_com_w - c));
        for (k, &f) in self.soles.iter().enumerate() {
            let (p, r) = frame_placement(model, &self.data, f);
            let (p, r) = (to_na(p), mat_to_na(r));
            e.rows_mut(3 + 6 * k, 3).copy_from(&(x.feet[k].r_w - p));
            e.rows_mut(6 + 6 * k, 3)
                .copy_from(&rotation_error(&x.feet[k].rot_w, &r));
        }
        e
    }

    /// Solves the posture of `x` into `state` (its base orientation set to the reference) and
    /// the velocities; errors when Newton's method does not converge or the Jacobian is singular.
    fn solve(
        &mut self,
        model: &Model<NJ>,
        state: &mut RobotState<NJ>,
        x: &Target,
    ) -> Result<(), String> {
        let q = nalgebra::UnitQuaternion::from_matrix(&x.rot_base_w);
        state.quat_base_w = DQuat::from_xyzw(q.i, q.j, q.k, q.w);
        let cols = self.columns();
        for _ in 0..30 {
            kinematics(model, &mut self.data, state);
            com(model, &mut self.data);
            let e = self.error(model, x);
            if e.amax() < 1e-11 {
                return self.velocities(model, state, x, &cols);
            }
            let jac = self.jacobian(model).select_columns(&cols);
            let dx = jac.lu().solve(&e).ok_or("singular leg Jacobian")?;
            state.r_base_w += DVec3::new(dx[0], dx[1], dx[2]);
            for (i, &j) in self.legs.iter().enumerate() {
                state.theta[j] += dx[3 + i];
            }
        }
        Err("the posture did not converge (out of the legs' reach)".into())
    }

    /// The base linear and leg joint velocities that meet the sample's task velocities with the
    /// base turning at its reference rate and the other joints still.
    fn velocities(
        &mut self,
        model: &Model<NJ>,
        state: &mut RobotState<NJ>,
        x: &Target,
        cols: &[usize],
    ) -> Result<(), String> {
        let jac = self.jacobian(model);
        let mut rhs = DVector::<f64>::zeros(15);
        rhs.rows_mut(0, 3).copy_from(&x.v_com_w);
        for (k, f) in x.feet.iter().enumerate() {
            rhs.rows_mut(3 + 6 * k, 3).copy_from(&f.v_w);
            rhs.rows_mut(6 + 6 * k, 3).copy_from(&f.omega_w);
        }
        rhs -= jac.columns(3, 3) * x.omega_base_w;
        let v = jac
            .select_columns(cols)
            .lu()
            .solve(&rhs)
            .ok_or("singular leg Jacobian")?;
        state.v_base_w = DVec3::new(v[0], v[1], v[2]);
        state.omega_base_w = DVec3::new(x.omega_base_w.x, x.omega_base_w.y, x.omega_base_w.z);
        state.theta_dot = SVector::zeros();
        for (i, &j) in self.legs.iter().enumerate() {
            state.theta_dot[j] = v[3 + i];
        }
        Ok(())
    }
}

/// The joint motion `plan` needs from the hand-over `state0` (standing on both soles at plan
/// time 0), every [`PLAN_CHECK_DT_S`], against `lim`: each joint's largest speed and position
/// ratio, each footstep's largest speed ratio. The base orientation reference is the controller's
/// (the hand-over orientation turned about world z by the plan's base yaw).
pub fn plan_joint_use<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    plan: &Plan,
    state0: &RobotState<NJ>,
    lim: &JointLimits<NJ>,
) -> Result<PlanJointUse<NJ>, PlanLimitError> {
    let soles = sole_frame_ids(model).map_err(|e| PlanLimitError::Model(e.to_string()))?;
    let legs = leg_joints(model, &soles);
    if legs.len() != 12 {
        return Err(PlanLimitError::Model(format!(
            "{} leg joints: the check needs 6 per leg",
            legs.len()
        )));
    }
    let mut solver = PostureSolver::<NJ, NV> {
        data: Data::new(model),
        soles,
        legs,
    };
    let mut state = *state0;
    kinematics(model, &mut solver.data, &state);
    com(model, &mut solver.data);
    let mut r_com = to_na(solver.data.r_com_w);
    let rot0 = mat_to_na(glam::DMat3::from_quat(state0.quat_base_w));
    let yaw0 = plan.sample(0.0).base.yaw;
    let (omega, dt) = (plan.omega(), PLAN_CHECK_DT_S);
    let decay = (-omega * dt).exp();
    let mut out = PlanJointUse {
        speed: [JointPeak::default(); NJ],
        position: [JointPeak::default(); NJ],
        step_speed_ratio: vec![0.0; plan.n_steps() + 2],
    };
    let n = (plan.duration() / dt).ceil() as usize + 1;
    for i in 0..=n {
        let t = i as f64 * dt;
        let s = plan.sample(t);
        let x = Target {
            r_com_w: r_com,
            v_com_w: omega * (s.xi_w - r_com),
            rot_base_w: rot_z(s.base.yaw - yaw0) * rot0,
            omega_base_w: s.base.omega_w,
            feet: [s.right, s.left],
        };
        solver
            .solve(model, &mut state, &x)
            .map_err(|why| PlanLimitError::NoPosture {
                step: s.step.max(1),
                t,
                why,
            })?;
        for j in 0..NJ {
            let (th, thd) = (state.theta[j], state.theta_dot[j]);
            let sr = thd.abs() / lim.velocity[j];
            out.speed[j].update(sr, thd, t, s.step);
            let pr = super::limits::position_ratio(th, lim.lower[j], lim.upper[j]);
            out.position[j].update(pr, th, t, s.step);
            if let Some(r) = out.step_speed_ratio.get_mut(s.step) {
                *r = r.max(sr);
            }
        }
        r_com = s.xi_w + (r_com - s.xi_w) * decay;
    }
    Ok(out)
}

/// The plan's joint use against the limits: every speed at most `max_speed_ratio` of its limit
/// and, with `positions`, every position inside its limits; the first position violation in
/// time, else the largest speed, names the footstep and the joint.
pub fn check_plan_joint_use<const NJ: usize>(
    u: &PlanJointUse<NJ>,
    model: &Model<NJ>,
    lim: &JointLimits<NJ>,
    max_speed_ratio: f64,
    positions: bool,
) -> Result<(), PlanLimitError> {
    let pos = (0..NJ)
        .filter(|&j| positions && u.position[j].ratio > 1.0)
        .min_by(|&a, &b| u.position[a].t.total_cmp(&u.position[b].t));
    if let Some(j) = pos {
        let p = u.position[j];
        return Err(PlanLimitError::Position {
            step: p.step.max(1),
            joint: model.joint_names[j].clone(),
            deg: p.value.to_degrees(),
            lo_deg: lim.lower[j].to_degrees(),
            hi_deg: lim.upper[j].to_degrees(),
            t: p.t,
        });
    }
    let (j, p) = u.worst_speed();
    if p.ratio > max_speed_ratio {
        return Err(PlanLimitError::Speed {
            step: p.step.max(1),
            joint: model.joint_names[j].clone(),
            value: p.value.abs(),
            ratio: p.ratio,
            limit: lim.velocity[j],
            max: max_speed_ratio,
            t: p.t,
        });
    }
    Ok(())
}

/// The planned joint speed [`fit_walk_timing`] aims at, as a fraction of each joint's limit
/// (the rest is the tick's margin for feedback and disturbances).
pub const PLAN_SPEED_RATIO: f64 = 0.9;

/// Most re-plans of [`fit_walk_timing`] (each stretches the footsteps still too fast).
const FIT_PASSES: usize = 4;

/// A walk's plan with its step timing fitted to the joint speed limits (docs/limits.md "At plan
/// time"): the plan of `walk` and its joint use ([`plan_joint_use`]); each footstep whose swing
/// (and the double support after it) needs more than `target` of a joint's speed limit gets its
/// single support stretched by that excess (speeds along a time-stretched path scale as its
/// inverse; the CoM's motion at a step transition does not, so this is repeated), rounded up to
/// 10 ms, and the walk is planned again, at most [`FIT_PASSES`] times or until a pass no longer
/// lowers the largest ratio. The footsteps, double supports and swing heights stay as given.
/// A plan that still needs more than a joint's limit (ratio 1) is an error naming the footstep
/// and the joint, as the reach check names a footstep; between `target` and 1 the tick's bounds
/// have the smaller margin. Positions are not fitted: the tick bounds them
/// ([`PlanJointUse::position`] says where the plan reaches a limit). Returns the plan, its joint
/// use and whether the timing changed (`None`: the walk is standing).
pub fn fit_walk_timing<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &mut crate::plan::ResolvedWalk,
    state0: &RobotState<NJ>,
    r_com0_w: &Vector3<f64>,
    lim: &JointLimits<NJ>,
    target: f64,
) -> Result<Option<(Plan, PlanJointUse<NJ>, bool)>, crate::plan::WalkError> {
    let mut best: Option<(Plan, PlanJointUse<NJ>, Vec<crate::plan::StepTiming>)> = None;
    let given = walk.timing.clone();
    for _ in 0..=FIT_PASSES {
        let Some(plan) = walk.plan(r_com0_w)? else {
            return Ok(None);
        };
        let u = plan_joint_use::<NJ, NV>(model, &plan, state0, lim).map_err(walk_error)?;
        let ratio = u.worst_speed().1.ratio;
        let improved = best
            .as_ref()
            .is_none_or(|(_, b, _)| ratio < b.worst_speed().1.ratio);
        if !improved {
            break;
        }
        let done = ratio <= target;
        let step_ratio = u.step_speed_ratio.clone();
        best = Some((plan, u, walk.timing.clone()));
        if done {
            break;
        }
        for (k, t) in walk.timing.iter_mut().enumerate() {
            let r = step_ratio.get(k + 1).copied().unwrap_or(0.0);
            if r > target {
                let t_ss = t.t_step - t.t_ds;
                let t_ss_new = (t_ss * r / target * 100.0).ceil() / 100.0;
                t.t_step = t.t_ds + t_ss_new.max(t_ss + 0.01);
            }
        }
    }
    let Some((plan, u, timing)) = best else {
        return Ok(None);
    };
    walk.timing = timing;
    check_plan_joint_use(&u, model, lim, 1.0, false).map_err(walk_error)?;
    let changed = walk.timing != given;
    Ok(Some((plan, u, changed)))
}

/// A plan-limit error as the walk error that names its footstep.
fn walk_error(e: PlanLimitError) -> crate::plan::WalkError {
    let index = match &e {
        PlanLimitError::Model(_) => 0,
        PlanLimitError::NoPosture { step, .. }
        | PlanLimitError::Speed { step, .. }
        | PlanLimitError::Position { step, .. } => *step,
    };
    let why = e.to_string();
    let why = why
        .strip_prefix(&format!("walk footstep {index}: "))
        .unwrap_or(&why)
        .to_string();
    crate::plan::WalkError::Footstep { index, why }
}

/// The model's joint limits (its URDF's).
pub fn model_limits<const NJ: usize>(model: &Model<NJ>) -> JointLimits<NJ> {
    JointLimits {
        lower: model.lower,
        upper: model.upper,
        velocity: model.velocity,
        effort: model.effort,
    }
}

/// [`fit_walk_timing`] for a walk resolved with the model standing at the joint angles
/// `crouch`, soles on z = 0 (as `plan::resolve_nominal` stands it): the plan the controller
/// makes at a hand-over in that posture with the joint limits on (`dcmwalk plan`, so that the
/// plant's terrain and run length follow it).
pub fn fit_in_posture<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &mut crate::plan::ResolvedWalk,
    crouch: &SVector<f64, NJ>,
) -> Result<Option<Plan>, crate::plan::WalkError> {
    let mut data = Data::<NJ, NV>::new(model);
    let state0 = crate::rbd::posture::standing_on_soles(model, &mut data, crouch)?;
    kinematics(model, &mut data, &state0);
    com(model, &mut data);
    let r_com0 = to_na(data.r_com_w);
    let lim = model_limits(model);
    Ok(
        fit_walk_timing::<NJ, NV>(model, walk, &state0, &r_com0, &lim, PLAN_SPEED_RATIO)?
            .map(|(p, _, _)| p),
    )
}
