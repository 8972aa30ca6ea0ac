//! The joint motion a plan needs (setup: allocates, iterates; docs/limits.md "At plan time").
//!
//! At every [`PLAN_CHECK_DT_S`] the posture with the CoM on the plan's CoM (the CoM following
//! the desired DCM, `ẋ = ω (ξ − x)`, as the reach check takes it), the base at its orientation
//! reference and both soles on their references, the other joints (arms, waist) held at the
//! hand-over posture: 15 equations in the base position and the leg joints (12 on a robot of 6 per
//! leg; more are solved at least norm), solved by
//! Newton's method from the posture of the sample before; the joint speeds from the same
//! Jacobian at the plan's CoM velocity, sole twists and base angular velocity. That is the joint
//! motion the tick's tasks 1 and 2 ask for when it tracks the plan exactly: the tick can bound it
//! only by tracking less, so a plan that needs more than a joint's limit is found here, per
//! joint and per footstep ([`crate::plan::fit`] stretches the timing from it).
use crate::control::angular::rotation_error;
use crate::control::limits::position_ratio;
use crate::geom::{mat_to_na, to_na};
use crate::model::{FrameId, Model};
use crate::plan::{rot_z, FootRef, Plan, PlanSample};
use crate::rbd::RobotState;
use crate::rbd::{com, com_jacobian, frame_jacobian, frame_placement, kinematics, Data};
use crate::robot::JointLimits;
use glam::{DQuat, DVec3};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

/// Sampling period of the joint-use check [s] (that of the reach check).
pub const PLAN_CHECK_DT_S: f64 = 2e-3;

/// Where one joint comes nearest to a limit along the plan.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointPeak {
    /// The largest ratio (speed: `|θ̇| / v_max`; position: `|θ − mid| / half range`).
    pub ratio: f64,
    /// The value there (rad/s or rad).
    pub value: f64,
    /// Plan time [s].
    pub t: f64,
    /// Footstep there ([`crate::plan::PlanSample::step`]: 0 before the first lift-off).
    pub step: usize,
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
    /// the joints while `PlanSample::step == k` (its swing and the double support after it),
    /// with the joint that has it.
    pub step_speed: Vec<(f64, usize)>,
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

/// Why the motion of a plan could not be found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum JointUseError {
    /// A sole's chain from the base has fewer than 6 joints (the sole's pose is 6 equations;
    /// `sole`: 0 right, 1 left).
    #[error("the {} sole's chain has {joints} joints: the plan's joint check needs at least 6 per leg (the sole's pose)", if *sole == 0 { "right" } else { "left" })]
    LegJoints { sole: usize, joints: usize },
    /// No posture meets the plan at `t` (out of reach, a singular leg).
    #[error("no posture meets the plan at t = {t:.3} s ({why})")]
    NoPosture {
        step: usize,
        t: f64,
        why: &'static str,
    },
}

/// The leg joints (on the chains base → each sole), in joint order.
/// Also each sole's chain length (joints between the base and the sole).
fn leg_joints<const NJ: usize>(
    model: &Model<NJ>,
    soles: &[FrameId; 2],
) -> (Vec<usize>, [usize; 2]) {
    let mut on = [false; NJ];
    let mut chain = [0; 2];
    for (n, &f) in chain.iter_mut().zip(soles) {
        let mut body = model.frame(f).and_then(|fr| fr.body);
        while let Some(k) = body {
            if let Some(x) = on.get_mut(k) {
                *x = true;
                *n += 1;
            }
            body = model.bodies.get(k).and_then(|b| b.parent);
        }
    }
    ((0..NJ).filter(|&j| on[j]).collect(), chain)
}

/// `J x = b` for the task Jacobian over the unknowns: exact when square (6 joints per leg),
/// the least-norm solution when the legs have more joints (a waist shared by both chains, a
/// 7-joint leg).
fn solve_task(jac: DMatrix<f64>, rhs: &DVector<f64>) -> Option<DVector<f64>> {
    if jac.is_square() {
        jac.lu().solve(rhs)
    } else {
        jac.svd(true, true).solve(rhs, 1e-12).ok()
    }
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

/// Newton's method on the 15 task equations in the base position and the leg joints (at least
/// 15 unknowns: 6 joints or more per leg).
struct PostureSolver<const NJ: usize, const NV: usize> {
    data: Data<NJ, NV>,
    soles: [FrameId; 2],
    legs: Vec<usize>,
    /// Columns of the unknowns in the usual coordinates: base linear velocity, the leg joints.
    cols: Vec<usize>,
}

impl<const NJ: usize, const NV: usize> PostureSolver<NJ, NV> {
    /// The stacked task Jacobian (usual coordinates) at the current kinematics.
    fn jacobian(&mut self, model: &Model<NJ>) -> DMatrix<f64> {
        let mut jac = DMatrix::<f64>::zeros(15, NV);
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
        e.rows_mut(0, 3)
            .copy_from(&(x.r_com_w - to_na(self.data.r_com_w)));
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
    /// the velocities.
    fn solve(
        &mut self,
        model: &Model<NJ>,
        state: &mut RobotState<NJ>,
        x: &Target,
    ) -> Result<(), &'static str> {
        let q = nalgebra::UnitQuaternion::from_matrix(&x.rot_base_w);
        state.quat_base_w = DQuat::from_xyzw(q.i, q.j, q.k, q.w);
        for _ in 0..30 {
            kinematics(model, &mut self.data, state);
            com(model, &mut self.data);
            let e = self.error(model, x);
            if e.amax() < 1e-11 {
                return self.velocities(model, state, x);
            }
            let jac = self.jacobian(model).select_columns(&self.cols);
            let dx = solve_task(jac, &e).ok_or("singular leg Jacobian")?;
            state.r_base_w += DVec3::new(dx[0], dx[1], dx[2]);
            for (i, &j) in self.legs.iter().enumerate() {
                state.theta[j] += dx[3 + i];
            }
        }
        Err("the posture did not converge: out of the legs' reach")
    }

    /// The base linear and leg joint velocities that meet the sample's task velocities with the
    /// base turning at its reference rate and the other joints still.
    fn velocities(
        &mut self,
        model: &Model<NJ>,
        state: &mut RobotState<NJ>,
        x: &Target,
    ) -> Result<(), &'static str> {
        let jac = self.jacobian(model);
        let mut rhs = DVector::<f64>::zeros(15);
        rhs.rows_mut(0, 3).copy_from(&x.v_com_w);
        for (k, f) in x.feet.iter().enumerate() {
            rhs.rows_mut(3 + 6 * k, 3).copy_from(&f.v_w);
            rhs.rows_mut(6 + 6 * k, 3).copy_from(&f.omega_w);
        }
        rhs -= jac.columns(3, 3) * x.omega_base_w;
        let v = solve_task(jac.select_columns(&self.cols), &rhs).ok_or("singular leg Jacobian")?;
        state.v_base_w = DVec3::new(v[0], v[1], v[2]);
        let w = x.omega_base_w;
        state.omega_base_w = DVec3::new(w.x, w.y, w.z);
        state.theta_dot = SVector::zeros();
        for (i, &j) in self.legs.iter().enumerate() {
            state.theta_dot[j] = v[3 + i];
        }
        Ok(())
    }
}

/// The joint motion `plan` needs from the hand-over `state0` (standing on both soles `soles`,
/// right first, at plan time 0), every `dt` from 0 past its end: `f` gets each plan sample and
/// the posture and velocities that meet it (the module doc). The base orientation reference is
/// the controller's: the hand-over orientation turned about world z by the plan's base yaw.
pub fn plan_motion<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    soles: [FrameId; 2],
    plan: &Plan,
    state0: &RobotState<NJ>,
    dt: f64,
    mut f: impl FnMut(&PlanSample, &RobotState<NJ>),
) -> Result<(), JointUseError> {
    let (legs, chain) = leg_joints(model, &soles);
    if let Some(sole) = (0..2).find(|&k| chain[k] < 6) {
        return Err(JointUseError::LegJoints {
            sole,
            joints: chain[sole],
        });
    }
    let cols = (0..3).chain(legs.iter().map(|j| 6 + j)).collect();
    let mut solver = PostureSolver::<NJ, NV> {
        data: Data::new(model),
        soles,
        legs,
        cols,
    };
    let mut state = *state0;
    kinematics(model, &mut solver.data, &state);
    com(model, &mut solver.data);
    let mut r_com = to_na(solver.data.r_com_w);
    let rot0 = mat_to_na(glam::DMat3::from_quat(state0.quat_base_w));
    let yaw0 = plan.sample(0.0).base.yaw;
    let omega = plan.omega();
    let decay = (-omega * dt).exp();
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
            .map_err(|why| JointUseError::NoPosture {
                step: s.step.max(1),
                t,
                why,
            })?;
        f(&s, &state);
        // The CoM of `ẋ = ω (ξ − x)` over the sample period, ξ held.
        r_com = s.xi_w + (r_com - s.xi_w) * decay;
    }
    Ok(())
}

/// [`plan_motion`] every [`PLAN_CHECK_DT_S`] against `lim`: each joint's largest speed and
/// position ratio, each footstep's largest speed ratio.
pub fn plan_joint_use<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    soles: [FrameId; 2],
    plan: &Plan,
    state0: &RobotState<NJ>,
    lim: &JointLimits<NJ>,
) -> Result<PlanJointUse<NJ>, JointUseError> {
    let mut out = PlanJointUse {
        speed: [JointPeak::default(); NJ],
        position: [JointPeak::default(); NJ],
        step_speed: vec![(0.0, 0); plan.n_steps() + 2],
    };
    plan_motion::<NJ, NV>(model, soles, plan, state0, PLAN_CHECK_DT_S, |s, state| {
        for j in 0..NJ {
            let (th, thd) = (state.theta[j], state.theta_dot[j]);
            let sr = thd.abs() / lim.velocity[j];
            out.speed[j].update(sr, thd, s.t, s.step);
            let pr = position_ratio(th, lim.lower[j], lim.upper[j]);
            out.position[j].update(pr, th, s.t, s.step);
            if let Some(r) = out.step_speed.get_mut(s.step) {
                if sr > r.0 {
                    *r = (sr, j);
                }
            }
        }
    })?;
    Ok(out)
}
