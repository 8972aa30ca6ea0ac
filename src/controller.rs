//! The whole-body walking controller: setup (model, config, plan) and the 1 ms tick that runs
//! method.md §3–8 as a fixed sequence of typed stages, each returning its own output struct:
//!
//! rbd (kinematics, centroidal, sole Jacobians in quasi-velocities) → plan sample (§3), whose
//! support is resolved once → CRB angular momentum (13–14) and DCM tracking (10–12) (independent;
//! the angular stage first, so the optional CoP hold can use its moment) → wrench
//! distribution (15–16) → prioritized IK (17–21) → joint torques by RNEA (22) + the base-row
//! self-check. The report is filled from the stage outputs in one place.
//!
//! Setup may allocate and fail ([`SetupError`]); [`Controller::tick`] returns a status and never
//! panics. With the real-time distribution rules (every rule but [`crate::control::DistributionRule::Qp`]) the
//! tick allocates nothing and runs a fixed flop count; the QP comparison rule iterates and
//! allocates in double support. Choices the spec leaves open are documented where they are made:
//! - the robot's facts (feet and their order, sole, μ, damped joints, gravity) are its spec's
//!   ([`RobotSpec`]); the contact reference point of each foot is its contact frame;
//! - the base-orientation reference is the orientation at setup turned about world z by the
//!   plan's base yaw (the mean of the feet yaws, docs/walking.md "Turning"), with its rate and
//!   acceleration (set in one place of the tick: `base_des`); on the paper's walks (yaw 0) this
//!   is the paper's fixed setup orientation;
//! - the contact state follows the plan, not the sensors (method.md §10); the optional landing
//!   rule (`control.gains.landing`) makes an early touch-down measured by the F/T a contact, and
//!   with `control.gains.descent` a swing foot without the force at its planned touch-down
//!   holds the plan's time while it descends (`plan::touchdown::LateFoot`);
//! - task 3 damps the joints of the description's `[tasks] damped` groups (method.md §7, (20));
//! - `z̄` is the CoM height above the mean sole height in the state given at setup, so the
//!   first VRP waypoint is exactly the initial CoM;
//! - standing ([`Scenario::Stand`]) runs [`Plan::standing`]: DCM = VRP = the initial CoM.

use crate::contact::{FootContact, SoleRect};
use crate::control::angular::{angular_stage, AngularInput, AngularRef, BaseOrientationRef};
use crate::control::dcm::{
    cop_shift, dcm_stage_with, hold_vrp_in, omega_x, DcmExtras, DcmInput, DcmIntegral, DcmRef,
    HoldRegion, VrpHold,
};
use crate::control::distribution::{
    distribute, distribute_offset, vrp_index_point, wrench_demand, ContactFoot, Contacts,
    DistributionInput, FootCheck, Shares, Wrenches, LEFT, RIGHT,
};
use crate::control::foot_damping::FootDamping;
use crate::control::foot_damping_tick::{FootDampingFoot, FootDampingInput};
use crate::control::ik::{
    end_link_accel_ref, joint_damping_accel, momentum_rate_ref, EndLinkDesired, IkDoubleSupport,
    IkSingleSupport, Task1, Task2,
};
use crate::control::limits::{self, AccelBounds, JointLimits, LimitReport};
use crate::control::torque::{add_armature_torques, split_torques, TorqueSplit};
use crate::control::{ControlConfig, GainError, Gains, Stage, StageError};
use crate::geom::{mat_to_na, to_na, yaw_of_rot};
use crate::model::{FrameId, Model, ModelError};
use crate::plan::adjust::{AdjustConfig, AdjustLimits, AdjustReason};
use crate::plan::replan::{Refusal, SteerLimits, SteerStatus, Steering, StepCommand};
use crate::plan::step_adjuster::{AdjustStatus, RecoveryTiming, StepAdjuster};
use crate::plan::touchdown::{Descent, LateFoot, Touchdown, TouchdownLimits};
use crate::plan::{
    rot_z, BaseRef, FootRef, InitialFeet, LegReach, Plan, PlanError, PlanSample, Preset, Side,
    Support, WalkConfig, WalkError,
};
use crate::rbd::{
    centroidal, frame_centroidal, frame_placement, kinematics, qdd_usual_from_quasi,
    rnea_after_centroidal, t_mul, Centroidal, Data, RobotState,
};
use crate::robot::RobotSpec;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};

/// Which walk to plan at setup.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// The paper's flat dynamic walk: 0.10 m steps to 0.70 m, 0.5 s period, 0.1 s DS.
    #[default]
    Flat,
    /// The paper's stairs up and down: 0.07 m steps to 1.05 m, 0.8 s, 0.2 s DS.
    Stairs,
    /// Stand still on both feet (desired DCM = VRP = the initial CoM), forever.
    Stand,
}

impl Scenario {
    /// The walk preset of this scenario.
    pub fn preset(self) -> Preset {
        match self {
            Scenario::Flat => Preset::PaperFlat,
            Scenario::Stairs => Preset::PaperStairs,
            Scenario::Stand => Preset::Stand,
        }
    }
}

/// Controller configuration: the stages' settings plus the walk.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControllerConfig {
    /// Gains, distribution rule, VRP index, pseudo-inverse damping (the robot's facts are its
    /// spec's).
    pub control: ControlConfig,
    /// The paper's walk by name; used when `walk` is `None`.
    pub scenario: Scenario,
    /// The walk as data (docs/walking.md "Gaits as data"), resolved against the measured feet.
    pub walk: Option<WalkConfig>,
    /// The walk's timing as already fitted to the joint speeds (`plan::fit::fit_nominal`: the
    /// daemon's load check, the plan `dcmwalk plan` prints): with `gains.fit_timing` on, the
    /// plan runs it as given instead of fitting again against the measured stance, so that the
    /// plant's run, the printed plan and the controller share one timing. `None`: fit here.
    pub fitted_timing: Option<Vec<crate::plan::StepTiming>>,
}

/// Why the controller could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("model: {0}")]
    Model(#[from] ModelError),
    #[error("plan: {0}")]
    Plan(#[from] PlanError),
    #[error("{0}")]
    Walk(#[from] WalkError),
    #[error("initial state: {0}")]
    State(&'static str),
    /// The two soles at setup are further apart in height than the plan allows: a walk needs
    /// them level within [`WALK_MAX_SOLE_DZ_M`], standing within [`STAND_MAX_SOLE_DZ_M`]
    /// (more: one foot is off the ground, single support, which cannot be stood from).
    #[error(
        "initial state: the soles differ in height by {dz_mm:.2} mm (right {z_r_mm:.2}, left {z_l_mm:.2} mm), more than the {limit_mm:.1} mm {what} allows: {hint}"
    )]
    SolesApart {
        dz_mm: f64,
        z_r_mm: f64,
        z_l_mm: f64,
        limit_mm: f64,
        what: &'static str,
        hint: &'static str,
    },
    #[error("config: {0}")]
    Config(String),
    #[error("config: control.{0}")]
    Gains(#[from] GainError),
}

/// What one tick computed: the joint torques and every stage's output, for telemetry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickReport<const NJ: usize> {
    /// The tick's time (s since the hand-over): the plan's, less `plan_lag_s`.
    pub t: f64,
    pub support: Support,
    /// Index of the walking step (planner's count) and whether the plan has ended.
    pub step: usize,
    pub finished: bool,
    pub r_com_w: Vector3<f64>,
    pub v_com_w: Vector3<f64>,
    /// DCM (5), desired DCM and its rate, desired VRP (planner), reference VRP (11).
    pub r_dcm_w: Vector3<f64>,
    pub r_dcm_des_w: Vector3<f64>,
    pub v_dcm_des_w: Vector3<f64>,
    pub r_vrp_des_w: Vector3<f64>,
    pub r_vrp_ref_w: Vector3<f64>,
    /// Desired centroidal momentum rates (10), (13).
    pub p_dot_ref_w: Vector3<f64>,
    pub l_dot_ref_w: Vector3<f64>,
    /// DCM integral `y` [m·s] and whether its anti-windup bound held an axis this tick
    /// (`control.gains.k_xi`; zero when off).
    pub dcm_integral_w: Vector3<f64>,
    pub dcm_integral_saturated: bool,
    /// The CoP hold moved the reference VRP to the stance sole's (inset) edge this tick.
    pub vrp_held: bool,
    /// The swing foot touched down early (landing): this single support runs as double support.
    pub early_touchdown: bool,
    /// Blind terrain (`control.gains.descent`): the touch-down state of the last swing whose
    /// planned touch-down has come (`Late`: the plan waits, the foot descends; `Missed`: no
    /// ground within the bound), the plan time the waits have taken (s: the plan is sampled at
    /// `t` less it), and the height of the last foothold re-plan (m; 0: none).
    pub touchdown: Touchdown,
    pub plan_lag_s: f64,
    pub foothold_dz_m: f64,
    /// Step adjustment (`control.gains.step_adjust`): what it did this tick, the footstep it
    /// gives the swing in the air (world; NaN: none) and its touch-down (plan time, s; NaN),
    /// and the capture's shortfall (m; 0: one step captures the DCM).
    pub adjust_reason: AdjustReason,
    pub adjust_footstep_w: Vector3<f64>,
    pub adjust_t_touch: f64,
    pub adjust_gap_m: f64,
    /// Foot damping (`control.gains.foot_damping`): each foot's roll/pitch offset of its contact
    /// task's orientation target [rad] and rate, right first (zero off contact or when off).
    pub foot_damping: [FootDamping; 2],
    /// Base orientation error (rotation vector, rad).
    pub e_ob: Vector3<f64>,
    /// Contact wrench references (16), world-aligned at the sole frames; zero for a swing foot.
    pub f_right_w: Vector6<f64>,
    pub f_left_w: Vector6<f64>,
    /// Double-support shares (1/0 in single support).
    pub shares: Shares,
    /// CoP, CoP margin and friction usage of the commanded wrenches.
    pub foot_right: FootCheck,
    pub foot_left: FootCheck,
    /// Sole-frame positions (measured by kinematics).
    pub r_sole_right_w: Vector3<f64>,
    pub r_sole_left_w: Vector3<f64>,
    /// Swing-foot position error |r_des − r| (m); 0 in double support.
    pub swing_error_m: f64,
    /// Six base rows of `M q̈ + c + g − Σ Jᵀ F` at `(q̈_ref, F_ref)`: ≈ 0 (method.md §8).
    pub base_residual: Vector6<f64>,
    /// Joint torques (22) [N·m] (with `gains.joint_limits`, each within its effort limit).
    pub tau: SVector<f64, NJ>,
    /// Each joint's ratio to its position, velocity and torque limit this tick, the swing
    /// task's scale and what was not met (docs/limits.md; the ratios also with the limits off).
    pub limits: LimitReport<NJ>,
}

impl<const NJ: usize> Default for TickReport<NJ> {
    /// Zero quantities, both feet, equal shares: the report before the first tick.
    fn default() -> Self {
        let z = Vector3::zeros();
        let wrenches = Wrenches::default();
        Self {
            t: 0.0,
            support: Support::Both,
            step: 0,
            finished: false,
            r_com_w: z,
            v_com_w: z,
            r_dcm_w: z,
            r_dcm_des_w: z,
            v_dcm_des_w: z,
            r_vrp_des_w: z,
            r_vrp_ref_w: z,
            p_dot_ref_w: z,
            l_dot_ref_w: z,
            dcm_integral_w: z,
            dcm_integral_saturated: false,
            vrp_held: false,
            early_touchdown: false,
            touchdown: Touchdown::Swinging,
            plan_lag_s: 0.0,
            foothold_dz_m: 0.0,
            adjust_reason: AdjustReason::Off,
            adjust_footstep_w: Vector3::repeat(f64::NAN),
            adjust_t_touch: f64::NAN,
            adjust_gap_m: 0.0,
            foot_damping: [FootDamping::default(); 2],
            e_ob: z,
            f_right_w: wrenches.f_w[RIGHT],
            f_left_w: wrenches.f_w[LEFT],
            shares: wrenches.shares,
            foot_right: wrenches.check[RIGHT],
            foot_left: wrenches.check[LEFT],
            r_sole_right_w: z,
            r_sole_left_w: z,
            swing_error_m: 0.0,
            base_residual: Vector6::zeros(),
            tau: SVector::zeros(),
            limits: LimitReport::default(),
        }
    }
}

impl<const NJ: usize> TickReport<NJ> {
    /// The one place the report is filled: from the stage outputs of the last tick (a stage
    /// that failed or did not run leaves its output of the tick before).
    fn fill<const NV: usize>(&mut self, o: &StageOutputs<NJ, NV>) {
        let (s, dy, w) = (&o.sample, &o.dynamics, &o.wrenches);
        // Every field named (a new one fails to compile until it is filled here).
        let TickReport {
            t,
            support,
            step,
            finished,
            r_com_w,
            v_com_w,
            r_dcm_w,
            r_dcm_des_w,
            v_dcm_des_w,
            r_vrp_des_w,
            r_vrp_ref_w,
            p_dot_ref_w,
            l_dot_ref_w,
            dcm_integral_w,
            dcm_integral_saturated,
            vrp_held,
            early_touchdown,
            touchdown,
            plan_lag_s,
            foothold_dz_m,
            adjust_reason,
            adjust_footstep_w,
            adjust_t_touch,
            adjust_gap_m,
            foot_damping,
            e_ob,
            f_right_w,
            f_left_w,
            shares,
            foot_right,
            foot_left,
            r_sole_right_w,
            r_sole_left_w,
            swing_error_m,
            base_residual,
            tau,
            limits,
        } = self;
        *t = o.t;
        *support = s.support;
        *step = s.step;
        *finished = s.finished;
        *r_com_w = dy.r_com_w;
        *v_com_w = dy.v_com_w;
        *r_dcm_w = o.dcm.r_dcm_w;
        *r_dcm_des_w = s.xi_w;
        *v_dcm_des_w = s.xi_dot_w;
        *r_vrp_des_w = s.r_vrp_w;
        *r_vrp_ref_w = o.dcm.r_vrp_ref_w;
        *p_dot_ref_w = o.dcm.p_dot_ref_w;
        *l_dot_ref_w = o.angular.l_dot_ref_w;
        *dcm_integral_w = o.dcm_integral.y_w;
        *dcm_integral_saturated = o.dcm_integral.saturated;
        *vrp_held = o.vrp_held;
        *early_touchdown = o.early_touchdown;
        *touchdown = o.touchdown;
        *plan_lag_s = o.plan_lag_s;
        *foothold_dz_m = o.foothold_dz_m;
        *adjust_reason = o.adjust.reason;
        *adjust_footstep_w = o.adjust.footstep_w;
        *adjust_t_touch = o.adjust.t_touch;
        *adjust_gap_m = o.adjust.gap_m;
        *foot_damping = o.foot_damping.map(|f| f.damping);
        *e_ob = o.angular.e_ob;
        *f_right_w = w.f_w[RIGHT];
        *f_left_w = w.f_w[LEFT];
        *shares = w.shares;
        *foot_right = w.check[RIGHT];
        *foot_left = w.check[LEFT];
        *r_sole_right_w = dy.feet[RIGHT].r_w;
        *r_sole_left_w = dy.feet[LEFT].r_w;
        *swing_error_m = o.motion.swing_error_m;
        *base_residual = o.torque.base_residual;
        *tau = o.torque.tau;
        *limits = o.limits;
    }
}

/// The stages of a tick, in order, for [`StageClock`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TickStage {
    /// Kinematics, centroidal quantities, sole Jacobians and biases.
    Dynamics = 0,
    /// Planner sample.
    Plan = 1,
    /// DCM tracking and CRB angular momentum (10)–(14).
    Momentum = 2,
    /// Wrench distribution and the CoP/friction report (15)–(16).
    Distribution = 3,
    /// Prioritized IK (17)–(21).
    Ik = 4,
    /// RNEA torques and the base-row check (22).
    Torque = 5,
}

/// Called at the end of each stage of [`Controller::tick_timed`].
pub trait StageClock {
    fn mark(&mut self, stage: TickStage);
}

/// The no-op clock of the real tick.
impl StageClock for () {
    #[inline(always)]
    fn mark(&mut self, _stage: TickStage) {}
}

/// Kinematics of one sole frame at the current state (world, at the sole frame origin).
#[derive(Clone, Copy, Debug)]
struct FootKin<const NV: usize> {
    r_w: Vector3<f64>,
    rot_w: Matrix3<f64>,
    v_w: Vector3<f64>,
    omega_w: Vector3<f64>,
    /// Quasi-velocity Jacobian `Ĵ = J T⁻¹` and bias `J̇̂ qd_m`.
    j_hat: SMatrix<f64, 6, NV>,
    jdot_qd_hat: Vector6<f64>,
}

impl<const NV: usize> Default for FootKin<NV> {
    fn default() -> Self {
        Self {
            r_w: Vector3::zeros(),
            rot_w: Matrix3::identity(),
            v_w: Vector3::zeros(),
            omega_w: Vector3::zeros(),
            j_hat: SMatrix::zeros(),
            jdot_qd_hat: Vector6::zeros(),
        }
    }
}

impl<const NV: usize> FootKin<NV> {
    /// The sole frame `frame` after [`kinematics`] and [`centroidal`] at the current state
    /// (placed once: [`frame_centroidal`]).
    fn update<const NJ: usize>(&mut self, model: &Model<NJ>, data: &Data<NJ, NV>, frame: FrameId) {
        let f = frame_centroidal(model, data, frame, &mut self.j_hat);
        self.r_w = to_na(f.r_w);
        self.rot_w = mat_to_na(f.rot_w);
        self.v_w = to_na(f.v_w);
        self.omega_w = to_na(f.omega_w);
        self.jdot_qd_hat = f.jdot_qd_hat;
    }

    /// The contact geometry of the distribution stage.
    fn contact(&self) -> ContactFoot {
        ContactFoot {
            r_w: self.r_w,
            rot_w: self.rot_w,
        }
    }
}

/// Output of the dynamics stage (the rest is in `data`: centroidal quantities, `a_C0`).
#[derive(Clone, Copy, Debug, Default)]
struct Dynamics<const NV: usize> {
    r_com_w: Vector3<f64>,
    v_com_w: Vector3<f64>,
    rot_base_w: Matrix3<f64>,
    omega_base_w: Vector3<f64>,
    /// The sole frames, right first ([`RIGHT`], [`LEFT`]).
    feet: [FootKin<NV>; 2],
}

/// rbd: poses, velocities, bias accelerations, CoM, centroidal quantities, then the sole
/// kinematics in quasi-velocities, into `out` (updated in place: it holds the Jacobians).
fn dynamics_stage<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    state: &RobotState<NJ>,
    soles: &[FrameId; 2],
    out: &mut Dynamics<NV>,
) {
    kinematics(model, data, state);
    centroidal(model, data);
    out.r_com_w = to_na(data.r_com_w);
    out.v_com_w = to_na(data.v_com_w);
    out.rot_base_w = mat_to_na(data.base.rot_w); // kinematics' (normalized quaternion)
    out.omega_base_w = to_na(state.omega_base_w);
    for (foot, &frame) in out.feet.iter_mut().zip(soles) {
        foot.update(model, data, frame);
    }
}

/// The tick's support, resolved once from the plan sample (the contact state follows the
/// plan): the feet in contact and, in single support, the swing foot's desired motion (21).
#[derive(Clone, Copy, Debug)]
struct Phase<'a> {
    contacts: Contacts,
    swing_ref: Option<&'a FootRef>,
}

impl<'a> Phase<'a> {
    fn of(s: &'a PlanSample) -> Self {
        let (contacts, swing_ref) = match s.support {
            Support::Both => (Contacts::Both, None),
            Support::Right => (Contacts::Right, Some(&s.left)),
            Support::Left => (Contacts::Left, Some(&s.right)),
        };
        Self {
            contacts,
            swing_ref,
        }
    }
}

impl<'a> Phase<'a> {
    /// Both feet carry the robot, no swing task (an early touch-down).
    fn both() -> Self {
        Self {
            contacts: Contacts::Both,
            swing_ref: None,
        }
    }

    /// [`Phase::of`] `s`, or [`Phase::both`] after an early touch-down.
    fn sampled(s: &'a PlanSample, early_touchdown: bool) -> Self {
        if early_touchdown {
            Self::both()
        } else {
            Self::of(s)
        }
    }
}

/// Landing (`control.gains.landing`): whether this single support of `s` has had its swing
/// foot touch down early: a measured normal force above `landing_force_n` within the last
/// `landing_window_s` before the planned touch-down, latched for the rest of the step in
/// `landed`. NaN forces (not measured) never count.
fn early_touchdown(
    plan: &Plan,
    s: &PlanSample,
    f_n_meas: &[f64; 2],
    g: &Gains,
    landed: &mut Option<usize>,
) -> bool {
    let swing = match s.support {
        Support::Right => LEFT,
        Support::Left => RIGHT,
        Support::Both => return false,
    };
    if *landed == Some(s.step) {
        return true;
    }
    let Some(sw) = plan.swings().get(s.step.wrapping_sub(1)) else {
        return false;
    };
    if sw.t_touch - s.t <= g.landing_window_s && f_n_meas[swing] > g.landing_force_n {
        *landed = Some(s.step);
        return true;
    }
    false
}

/// The late foot's settings from the gains (`control.gains.descent_*`, the early window the
/// landing rule's).
fn touchdown_limits(g: &Gains) -> TouchdownLimits {
    TouchdownLimits {
        force_n: g.descent_force_n,
        early_window_s: g.landing_window_s,
        descent: Descent {
            v_max: g.descent_speed,
            t_ramp: g.descent_ramp_s,
            depth_max: g.descent_depth_max,
        },
        wait_max_s: g.descent_wait_s,
    }
}

/// A late foot's descent `d` (`[z, ż, z̈]` below its planned tread) added to the swing foot's
/// reference of the held sample `s` (single support at the end of the swing).
fn descend(s: &mut PlanSample, d: &[f64; 3]) {
    let foot = match s.support {
        Support::Right => &mut s.left,
        Support::Left => &mut s.right,
        Support::Both => return,
    };
    foot.r_w.z += d[0];
    foot.v_w.z += d[1];
    foot.a_w.z += d[2];
}

/// What blind terrain's foothold check reads besides the plan: the tick's touch-down state, the
/// feet's measured normal forces (N, right first; NaN: not measured) and the smallest height
/// that re-plans (`gains.descent_foothold_dz`, m).
#[derive(Clone, Copy)]
struct FootholdInput {
    touchdown: Touchdown,
    f_n_meas: [f64; 2],
    dz_min: f64,
}

/// Blind terrain's foothold (`gains.descent`): once per footstep, at the first tick after its
/// (planned, or held) touch-down, the landed sole's measured height against its planned tread;
/// `dz_min` (> 0) or more off, not `Missed` (the foot is then in the air) and its force measured
/// (a NaN force: the touch-down is the plan's time, not a sensed contact, and the foot may not
/// be on the ground), the walk is re-planned from it ([`Plan::replan_foothold`]) and swapped in;
/// returns the height applied. A re-plan the planner refuses leaves the plan as it was.
fn foothold_replan<const NV: usize>(
    plan: &mut Plan,
    steering: &mut Steering,
    checked: &mut usize,
    t: f64,
    dy: &Dynamics<NV>,
    input: FootholdInput,
) -> Option<f64> {
    let landed = plan.swings().partition_point(|w| w.t_touch <= t);
    let k = landed.checked_sub(1)?;
    let count = steering.step_base() + landed;
    if *checked >= count {
        return None;
    }
    *checked = count;
    let w = *plan.swings().get(k)?;
    let (foot, f_n) = match w.to.side {
        Side::Right => (&dy.feet[RIGHT], input.f_n_meas[RIGHT]),
        Side::Left => (&dy.feet[LEFT], input.f_n_meas[LEFT]),
    };
    let dz = foot.r_w.z - w.to.r_sole_w.z;
    let FootholdInput {
        touchdown, dz_min, ..
    } = input;
    let off = dz.abs() >= dz_min && dz_min > 0.0; // false for a NaN dz
    if touchdown == Touchdown::Missed || f_n.is_nan() || !off {
        return None;
    }
    let n = plan.n_steps();
    let timing = steering.timing().get(..n)?;
    let (new, tim) = plan
        .replan_foothold(k, dz, steering.params(), timing)
        .ok()?;
    steering.adopt(plan, new, tim, k + 1, t, Some(w.to.side));
    Some(dz)
}

/// What of the controller the plan stage may change.
struct WalkState<'a> {
    plan: &'a mut Plan,
    steering: &'a mut Steering,
    adjuster: Option<&'a mut StepAdjuster>,
    footholds_checked: &'a mut usize,
}

/// The plan stage at plan time `out.t_plan`: the step adjustment (`gains.step_adjust`: from the
/// measured DCM, the footstep in the air or a recovery step from rest), blind terrain's foothold
/// re-plan (`gains.descent`, from the feet's measured normal forces `f_n_meas`, N, right first),
/// then the sample into `out.sample`, a late foot's descent added to its swing.
fn plan_stage<const NJ: usize, const NV: usize>(
    w: WalkState<'_>,
    out: &mut StageOutputs<NJ, NV>,
    sole: &SoleRect,
    omega_x: f64,
    g: &Gains,
    f_n_meas: &[f64; 2],
) {
    let (dy, t_plan) = (&out.dynamics, out.t_plan);
    if let Some(adj) = w.adjuster {
        out.adjust = adjust_step(adj, w.plan, w.steering, t_plan, dy, sole, omega_x, g);
    }
    if g.descent {
        let input = FootholdInput {
            touchdown: out.touchdown,
            f_n_meas: *f_n_meas,
            dz_min: g.descent_foothold_dz,
        };
        let checked = w.footholds_checked;
        if let Some(dz) = foothold_replan(w.plan, w.steering, checked, t_plan, dy, input) {
            out.foothold_dz_m = dz;
        }
    }
    out.sample = w.plan.sample(t_plan);
    if let Some(d) = out.descent {
        descend(&mut out.sample, &d);
    }
}

/// The sole rectangle of `f` shrunk by `inset`, about its sole frame turned by its yaw.
fn sole_region<const NV: usize>(sole: &SoleRect, f: &FootKin<NV>, inset: f64) -> VrpHold {
    VrpHold {
        r_sole_w: f.r_w,
        yaw: f.rot_w[(1, 0)].atan2(f.rot_w[(0, 0)]),
        x_min: sole.x_min + inset,
        x_max: sole.x_max - inset,
        y_min: sole.y_min + inset,
        y_max: sole.y_max - inset,
    }
}

/// One tick of the step adjustment (`control.gains.step_adjust`): the measured DCM, whether it
/// is outside both soles less the capture's margin (the standing trigger), and the plan swapped
/// in through the steering when the adjustment changes it.
#[allow(clippy::too_many_arguments)]
fn adjust_step<const NV: usize>(
    adj: &mut StepAdjuster,
    plan: &mut Plan,
    steering: &mut Steering,
    t: f64,
    dy: &Dynamics<NV>,
    sole: &SoleRect,
    omega_x: f64,
    g: &Gains,
) -> AdjustStatus {
    let xi = crate::control::dcm::dcm(&dy.r_com_w, &dy.v_com_w, omega_x);
    let m = g.step_adjust_cop_margin;
    let feet = [
        sole_region(sole, &dy.feet[RIGHT], m),
        sole_region(sole, &dy.feet[LEFT], m),
    ];
    let outside = hold_vrp_in(&xi, &HoldRegion::Two(feet)).1;
    let n = plan.n_steps();
    let a = adj.tick(
        plan,
        &steering.timing()[..n],
        t,
        &xi,
        steering.step_base(),
        outside,
    );
    if let Some(a) = a {
        steering.adopt(plan, a.plan, a.timing, a.committed, t, None);
    }
    *adj.status()
}

/// The CoP-hold region (`control.gains.cop_hold`): in single support the stance sole's
/// rectangle shrunk by `cop_hold_inset`, about the sole frame turned by its yaw; in double
/// support the convex hull of both.
fn vrp_hold<const NV: usize>(
    g: &Gains,
    sole: &SoleRect,
    feet: &[FootKin<NV>; 2],
    contacts: Contacts,
) -> Option<HoldRegion> {
    if !g.cop_hold {
        return None;
    }
    let d = g.cop_hold_inset;
    let rect = |f: &FootKin<NV>| VrpHold {
        r_sole_w: f.r_w,
        yaw: yaw_of_rot(&f.rot_w),
        x_min: sole.x_min + d,
        x_max: sole.x_max - d,
        y_min: sole.y_min + d,
        y_max: sole.y_max - d,
    };
    Some(match contacts.single() {
        Some((stance, _)) => HoldRegion::One(rect(&feet[stance])),
        None => HoldRegion::Two([rect(&feet[RIGHT]), rect(&feet[LEFT])]),
    })
}

/// Foot damping (`control.gains.foot_damping`): each contact foot's offset from its measured
/// moment `m_meas_w` (F/T, world-aligned about the sole origin; NaN: not measured, the offset
/// held) and the commanded one of `f_w` (16), over `dt` s, and the contact tasks' angular
/// references ([`FootDampingFoot::tick`]); `None` when off.
fn foot_damping_stage<const NV: usize>(
    g: &Gains,
    state: &mut [FootDampingFoot; 2],
    feet: &[FootKin<NV>; 2],
    contacts: Contacts,
    m_meas_w: &[Vector3<f64>; 2],
    f_w: &[Vector6<f64>; 2],
    dt: f64,
) -> Option<[Vector3<f64>; 2]> {
    if !g.foot_damping {
        return None;
    }
    let mut alpha_w = [Vector3::zeros(); 2];
    for k in [RIGHT, LEFT] {
        let x = FootDampingInput {
            in_contact: contacts.single().is_none_or(|(stance, _)| stance == k),
            rot_w: feet[k].rot_w,
            omega_w: feet[k].omega_w,
            m_meas_w: m_meas_w[k],
            m_des_w: f_w[k].fixed_rows::<3>(3).into_owned(),
        };
        alpha_w[k] = state[k].tick(&x, dt, g);
    }
    Some(alpha_w)
}

/// A contact's bias `J̇̂_c qd_m` less the contact task's angular reference `[0; ω̇_c^ref]`
/// (task 1's contact rows then ask `Ĵ_c q̈ = [0; ω̇_c^ref] − J̇̂_c qd_m`).
fn contact_bias(bias: &Vector6<f64>, alpha_w: Option<&Vector3<f64>>) -> Vector6<f64> {
    match alpha_w {
        None => *bias,
        Some(a) => bias - Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
    }
}

/// The base-orientation reference: the setup orientation `rot_base0_w` turned about world z
/// by the plan's base yaw less the setup's `yaw0` (held when the feet do not turn).
fn base_orientation_ref(
    s: &PlanSample,
    yaw0: f64,
    rot_base0_w: &Matrix3<f64>,
) -> BaseOrientationRef {
    BaseOrientationRef {
        rot_w: rot_z(s.base.yaw - yaw0) * rot_base0_w,
        omega_w: s.base.omega_w,
        omegad_w: s.base.alpha_w,
    }
}

/// (21)'s desired motion from a planner foot reference.
fn end_link_desired(f: &FootRef) -> EndLinkDesired {
    EndLinkDesired {
        r_w: f.r_w,
        rot_w: f.rot_w,
        v_w: f.v_w,
        omega_w: f.omega_w,
        a_w: f.a_w,
        alpha_w: f.alpha_w,
    }
}

/// What the DCM stage and the distribution read of the tick (besides the gains).
struct DcmTrack<'a, const NV: usize> {
    t: f64,
    mass: f64,
    /// Gravity's world z [m/s²] (the model's).
    g_z: f64,
    omega_x: f64,
    sole: &'a SoleRect,
    dy: &'a Dynamics<NV>,
    s: &'a PlanSample,
    contacts: Contacts,
}

/// §4 DCM tracking (10)–(12) with the integral term and the CoP hold when configured (the
/// integral is frozen while the last tick held the VRP, `held_last`: anti-windup).
fn dcm_track<const NV: usize>(
    g: &Gains,
    x: &DcmTrack<'_, NV>,
    l_dot_ref_w: &Vector3<f64>,
    integral: &mut DcmIntegral,
    held_last: bool,
) -> Result<crate::control::dcm::DcmRefExt, StageError> {
    let (dy, s) = (x.dy, x.s);
    let x_in = dcm_input(x.mass, x.omega_x, g.k_x, dy, s);
    let mut extras = DcmExtras {
        hold: vrp_hold(g, x.sole, &dy.feet, x.contacts),
        ..DcmExtras::default()
    };
    if extras.hold.is_some() {
        extras.cop_shift_w = cop_shift(l_dot_ref_w, -x.mass * x.g_z);
    }
    if g.k_xi > 0.0 {
        let e_w = s.xi_w - crate::control::dcm::dcm(&dy.r_com_w, &dy.v_com_w, x.omega_x);
        integral.update(x.t, &e_w, g.xi_leak, g.xi_max, held_last);
        extras.v_integral_w = g.k_xi * integral.y_w;
    }
    dcm_stage_with(&x_in, &extras)
}

/// (15)'s inputs: the wrench demand about the CoM, the feet, and the point the lever rule
/// follows (with the CoP hold the held reference VRP, so each foot's share keeps its CoP on its
/// sole; else the configured VRP index).
fn distribution_input<const NV: usize>(
    cfg: &ControlConfig,
    x: &DcmTrack<'_, NV>,
    dcm: &DcmRef,
    l_dot_ref_w: &Vector3<f64>,
    g_w: &Vector3<f64>,
) -> DistributionInput {
    let (dy, s) = (x.dy, x.s);
    DistributionInput {
        w: wrench_demand(&dcm.p_dot_ref_w, l_dot_ref_w, x.mass, g_w),
        r_com_w: dy.r_com_w,
        feet: [dy.feet[RIGHT].contact(), dy.feet[LEFT].contact()],
        contacts: x.contacts,
        r_vrp_index_w: if cfg.gains.cop_hold {
            dcm.r_vrp_ref_w
        } else {
            vrp_index_point(cfg.vrp_index, &s.r_vrp_w, &dcm.r_vrp_ref_w)
        },
        v_com_w: dy.v_com_w,
        omega_x: x.omega_x,
    }
}

/// §6 wrench distribution (15)–(16) by the configured rule, the wrenches at the sole frames; with
/// `ds_com_offset` each foot taken at its sole frame plus `com_offset_sole` in double support
/// ([`distribute_offset`]).
fn distribution_stage(
    cfg: &ControlConfig,
    x: &DistributionInput,
    com_offset_sole: &Vector3<f64>,
    feet: &FootContact,
) -> Result<Wrenches, StageError> {
    let (rule, sole, mu) = (cfg.distribution, &feet.sole, feet.friction_mu);
    if cfg.gains.ds_com_offset {
        distribute_offset(rule, x, com_offset_sole, sole, mu)
    } else {
        distribute(rule, x, sole, mu)
    }
}

/// The plan's constant CoM offset `r_com0 − (feet midpoint + z̄ ẑ)` (the VRP placement of
/// `plan`, §10), horizontal, in the frame of the stance heading `yaw0` at setup: where each
/// stance VRP sits on its sole (the sole frames are level and turned by the stance's yaw in a
/// walk's plan).
fn com_offset_sole(h: &Handover, yaw0: f64) -> Vector3<f64> {
    let d = h.r_com0_w - h.initial.midpoint_w();
    rot_z(-yaw0) * Vector3::new(d.x, d.y, 0.0)
}

/// (12)'s inputs: the measured CoM and the planned DCM.
fn dcm_input<const NV: usize>(
    mass: f64,
    omega_x: f64,
    k_x: f64,
    dy: &Dynamics<NV>,
    s: &PlanSample,
) -> DcmInput {
    DcmInput {
        mass,
        omega_x,
        k_x,
        r_com_w: dy.r_com_w,
        v_com_w: dy.v_com_w,
        r_dcm_des_w: s.xi_w,
        v_dcm_des_w: s.xi_dot_w,
    }
}

/// (13)–(14)'s measured inputs.
fn angular_input<const NJ: usize, const NV: usize>(
    cen: &Centroidal<NJ, NV>,
    dy: &Dynamics<NV>,
) -> AngularInput {
    AngularInput {
        i_c: cen.i_c,
        i_c_dot: cen.i_c_dot,
        rot_base_w: dy.rot_base_w,
        omega_base_w: dy.omega_base_w,
    }
}

/// Task 3's `q̈_DH` with its limit avoidance added (`gains.limit_avoidance` or
/// `gains.joint_limits`), and the joints' acceleration bounds with `gains.joint_limits`
/// (docs/limits.md); with neither, `q̈_DH` alone.
fn task3_and_bounds<const NJ: usize, const NV: usize>(
    state: &RobotState<NJ>,
    theta0: &SVector<f64, NJ>,
    damped: &[bool; NJ],
    cfg: &ControlConfig,
    lim: &JointLimits<NJ>,
) -> (SVector<f64, NV>, Option<AccelBounds<NJ>>) {
    let g = &cfg.gains;
    let mut qdd_dh: SVector<f64, NV> = task3_accel(state, theta0, damped, g);
    let (th, thd) = (&state.theta, &state.theta_dot);
    if g.joint_limits || g.limit_avoidance {
        limits::add_avoidance_accel(&mut qdd_dh.as_mut_slice()[6..], th, thd, lim, &cfg.limits);
    }
    let bounds = g
        .joint_limits
        .then(|| limits::accel_bounds(th, thd, lim, &cfg.limits));
    (qdd_dh, bounds)
}

/// (20) `q̈_DH` of task 3 on the `damped` joints.
fn task3_accel<const NJ: usize, const NV: usize>(
    state: &RobotState<NJ>,
    theta0: &SVector<f64, NJ>,
    damped: &[bool; NJ],
    g: &Gains,
) -> SVector<f64, NV> {
    joint_damping_accel::<NJ, NV>(
        &state.theta_dot,
        &state.theta,
        theta0,
        damped,
        g.d_js,
        g.k_theta,
    )
}

/// The IK workspaces of the two phase sizes.
struct IkWorkspace<const NV: usize> {
    double: IkDoubleSupport<NV>,
    single: IkSingleSupport<NV>,
}

/// Inputs of the IK stage besides the feet and the phase.
struct MotionInput<'a, const NJ: usize, const NV: usize> {
    /// `A_M`, `c_m` (the centroidal rows of task 1).
    cen: &'a Centroidal<NJ, NV>,
    /// `L̇_C^ref = [ṗ^ref; l̇_C^ref]`.
    l_dot_ref: Vector6<f64>,
    /// `q̈_DH` of task 3 (20).
    qdd_dh: SVector<f64, NV>,
    gains: &'a Gains,
    /// λ of the damped pseudo-inverses.
    lambda: f64,
    /// Where the soles' angular Jacobian rows end (right, left; [`Task1::contact_angular_end`]).
    angular_end: &'a [usize; 2],
    /// The joint acceleration bounds (`gains.joint_limits`), else `None`.
    bounds: Option<&'a AccelBounds<NJ>>,
    /// The contact tasks' angular references (foot damping, right first), else `None`.
    contact_alpha_w: Option<&'a [Vector3<f64>; 2]>,
}

/// Output of the IK stage.
#[derive(Clone, Copy, Debug)]
struct Motion<const NV: usize> {
    /// `q̈_M^ref` (17), quasi-velocity coordinates.
    qdd_m: SVector<f64, NV>,
    /// Swing-foot position error |r_des − r| (m); 0 in double support.
    swing_error_m: f64,
    /// With the joint limits: the swing task's scale, the joint that set it, the joints whose
    /// bound was not met ([`crate::control::ik::BoundedMotion`]).
    swing_scale: f64,
    scale_joint: Option<usize>,
    accel_unmet: u64,
}

impl<const NV: usize> Default for Motion<NV> {
    fn default() -> Self {
        Self {
            qdd_m: SVector::zeros(),
            swing_error_m: 0.0,
            swing_scale: 1.0,
            scale_joint: None,
            accel_unmet: 0,
        }
    }
}

impl<const NV: usize> Motion<NV> {
    /// The IK's result without the bounds.
    fn unbounded(qdd_m: SVector<f64, NV>, swing_error_m: f64) -> Self {
        Self {
            qdd_m,
            swing_error_m,
            ..Self::default()
        }
    }

    /// The IK's result with the bounds.
    fn bounded(b: crate::control::ik::BoundedMotion<NV>, swing_error_m: f64) -> Self {
        Self {
            qdd_m: b.qdd_m,
            swing_error_m,
            swing_scale: b.swing_scale,
            scale_joint: b.scale_joint,
            accel_unmet: b.unmet,
        }
    }
}

/// §7 prioritized IK (17)–(21): task 1 on the contacts of `phase`, task 2 on its swing foot.
fn motion_stage<const NJ: usize, const NV: usize>(
    ik: &mut IkWorkspace<NV>,
    feet: &[FootKin<NV>; 2],
    phase: &Phase<'_>,
    x: &MotionInput<'_, NJ, NV>,
) -> Result<Motion<NV>, StageError> {
    let (a_m, c_m, l_dot_ref) = (&x.cen.a_m, &x.cen.c_m, &x.l_dot_ref);
    let bias = |k: usize| contact_bias(&feet[k].jdot_qd_hat, x.contact_alpha_w.map(|a| &a[k]));
    match (phase.contacts.single(), phase.swing_ref) {
        (Some((stance, swing)), Some(swing_ref)) => {
            let ends = (x.angular_end[stance], x.angular_end[swing]);
            let stance_bias = bias(stance);
            let (stance, swing, des) = (&feet[stance], &feet[swing], end_link_desired(swing_ref));
            let v_dot_ref = end_link_accel_ref(
                &des,
                &swing.r_w,
                &swing.rot_w,
                &swing.v_w,
                &swing.omega_w,
                x.gains,
            );
            let t1 = Task1::<1, NV> {
                a_m,
                c_m,
                l_dot_ref,
                j_contact_hat: [&stance.j_hat],
                jdot_qd_contact_hat: core::array::from_ref(&stance_bias),
                contact_angular_end: &[ends.0],
            };
            let t2 = Task2 {
                j_hat: &swing.j_hat,
                jdot_qd_hat: &swing.jdot_qd_hat,
                v_dot_ref: &v_dot_ref,
                angular_end: ends.1,
            };
            let e = (des.r_w - swing.r_w).norm();
            Ok(match x.bounds {
                None => Motion::unbounded(ik.single.solve(&t1, Some(&t2), &x.qdd_dh, x.lambda)?, e),
                Some(b) => Motion::bounded(
                    ik.single
                        .solve_bounded(&t1, Some(&t2), &x.qdd_dh, x.lambda, b)?,
                    e,
                ),
            })
        }
        _ => {
            let t1 = Task1::<2, NV> {
                a_m,
                c_m,
                l_dot_ref,
                j_contact_hat: [&feet[RIGHT].j_hat, &feet[LEFT].j_hat],
                jdot_qd_contact_hat: &[bias(RIGHT), bias(LEFT)],
                contact_angular_end: x.angular_end,
            };
            Ok(match x.bounds {
                None => Motion::unbounded(ik.double.solve(&t1, None, &x.qdd_dh, x.lambda)?, 0.0),
                Some(b) => Motion::bounded(
                    ik.double.solve_bounded(&t1, None, &x.qdd_dh, x.lambda, b)?,
                    0.0,
                ),
            })
        }
    }
}

/// §8 joint torques (22): RNEA (reusing the bias wrenches of `centroidal`) at `q̈^ref = T⁻¹ (q̈_M^ref − [a_C0; 0; 0])` with the contact
/// wrenches `f_w` (right first) as external forces at the sole frames, split into τ and the
/// base-row residual (both checked for finiteness by the caller, the tick's end); with
/// `armature_ff` the joints' armature times `q̈^ref` added to τ ([`Model::armature`]).
fn torque_stage<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    soles: &[FrameId; 2],
    qdd_m: &SVector<f64, NV>,
    f_w: &[Vector6<f64>; 2],
    armature_ff: bool,
) -> TorqueSplit<NJ> {
    let cen = &data.centroidal;
    let qdd = qdd_usual_from_quasi(
        qdd_m,
        &cen.r_cb_w,
        &cen.j_com_theta,
        &to_na(data.a_com_bias_w),
    );
    let f_ext = [(soles[RIGHT], f_w[RIGHT]), (soles[LEFT], f_w[LEFT])];
    let mut split = split_torques::<NJ, NV>(rnea_after_centroidal(model, data, &qdd, &f_ext));
    if armature_ff {
        let qdd_joints: [f64; NJ] = qdd.fixed_rows::<NJ>(6).into_owned().into();
        add_armature_torques(&mut split.tau, &model.armature, &qdd_joints);
    }
    split
}

/// The tick's [`LimitReport`] into `out.limits`: the state's position and velocity ratios, the
/// IK's scale and unmet bounds, the torque ratios and, with `clamp` (`gains.joint_limits`), the
/// torques clamped to their effort limits.
fn limits_report<const NJ: usize, const NV: usize>(
    out: &mut StageOutputs<NJ, NV>,
    state: &RobotState<NJ>,
    lim: &JointLimits<NJ>,
    clamp: bool,
) {
    let r = &mut out.limits;
    limits::state_report(&state.theta, &state.theta_dot, lim, r);
    r.swing_scale = out.motion.swing_scale;
    r.swing_scale_joint = out.motion.scale_joint;
    r.accel_unmet = out.motion.accel_unmet;
    limits::clamp_torques(out.torque.tau.as_mut_slice(), lim, clamp, r);
}

/// τ and the base residual finite (the tick's last check), else the torque stage's error.
fn finite_torque<const NJ: usize>(t: &TorqueSplit<NJ>) -> Result<(), StageError> {
    let mut all = t.tau.iter().chain(t.base_residual.iter());
    if all.all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(StageError::NonFinite(Stage::Torque))
    }
}

/// Each stage's output of the last tick, in tick order (the report is filled from these).
#[derive(Clone, Copy, Debug)]
struct StageOutputs<const NJ: usize, const NV: usize> {
    t: f64,
    dynamics: Dynamics<NV>,
    sample: PlanSample,
    dcm: DcmRef,
    dcm_integral: DcmIntegral,
    vrp_held: bool,
    early_touchdown: bool,
    /// Blind terrain: the last swing's touch-down state, the waits' plan time, the last
    /// foothold re-plan's height (m), and a late foot's descent below its tread (`[z, ż, z̈]`);
    /// the plan time of the tick (`Controller::plan_time`).
    touchdown: Touchdown,
    plan_lag_s: f64,
    foothold_dz_m: f64,
    descent: Option<[f64; 3]>,
    t_plan: f64,
    adjust: AdjustStatus,
    /// Foot damping's state (right, left) and the contact tasks' angular references
    /// `ω̇_c^ref` [rad/s²] (`None` when off: the contact task asks for zero acceleration).
    foot_damping: [FootDampingFoot; 2],
    contact_alpha_w: Option<[Vector3<f64>; 2]>,
    angular: AngularRef,
    wrenches: Wrenches,
    motion: Motion<NV>,
    torque: TorqueSplit<NJ>,
    limits: LimitReport<NJ>,
}

impl<const NJ: usize, const NV: usize> StageOutputs<NJ, NV> {
    /// Before the first tick: zero outputs, the plan's t = 0 sample.
    fn new(sample: PlanSample) -> Self {
        Self {
            t: 0.0,
            dynamics: Dynamics::default(),
            sample,
            dcm: DcmRef::default(),
            dcm_integral: DcmIntegral::default(),
            vrp_held: false,
            early_touchdown: false,
            touchdown: Touchdown::Swinging,
            plan_lag_s: 0.0,
            foothold_dz_m: 0.0,
            descent: None,
            t_plan: 0.0,
            adjust: AdjustStatus::default(),
            foot_damping: [FootDampingFoot::default(); 2],
            contact_alpha_w: None,
            angular: AngularRef::default(),
            wrenches: Wrenches::default(),
            motion: Motion::default(),
            torque: TorqueSplit {
                tau: SVector::zeros(),
                base_residual: Vector6::zeros(),
            },
            limits: LimitReport::default(),
        }
    }
}

/// The controller: immutable model and plan, preallocated workspace.
pub struct Controller<const NJ: usize, const NV: usize> {
    model: Model<NJ>,
    data: Data<NJ, NV>,
    cfg: ControllerConfig,
    /// The walk of `cfg.scenario` ([`Plan::standing`] for [`Scenario::Stand`]).
    plan: Plan,
    /// The walk is `stand`: [`Self::plan`] answers `None`.
    standing: bool,
    /// Step commands while walking (`plan::replan`): swaps re-planned plans in at safe points.
    steering: Steering,
    /// The step adjustment (`control.gains.step_adjust`; `None` when off).
    adjuster: Option<StepAdjuster>,
    /// The contact reference points: the feet's contact frames, right first (the spec's).
    soles: [FrameId; 2],
    /// The feet's sole rectangle and μ (the spec's).
    feet: FootContact,
    z_bar: f64,
    omega_x: f64,
    /// Base orientation at setup (the base-orientation reference, see the tick).
    rot_base0_w: Matrix3<f64>,
    /// The plan's constant CoM offset in the sole frame (`control.gains.ds_com_offset`,
    /// [`com_offset_sole`]).
    com_offset_sole: Vector3<f64>,
    /// Base yaw of the plan at setup (the mean initial feet yaw): the reference is `rot_base0_w`
    /// turned about world z by the plan's base yaw minus this.
    yaw0: f64,
    theta0: SVector<f64, NJ>,
    damped: [bool; NJ],
    /// Where each sole's angular Jacobian rows end (`7 +` the chain's largest joint index;
    /// right, left): the leg-chain extents the IK skips zeros by.
    angular_end: [usize; 2],
    ik: IkWorkspace<NV>,
    /// Each joint's position, velocity and torque limit (the robot spec's).
    joint_limits: JointLimits<NJ>,
    out: StageOutputs<NJ, NV>,
    report: TickReport<NJ>,
    /// Measured normal forces of the feet [N], right first (NaN = not measured), for the
    /// landing rule ([`Self::set_foot_forces`]).
    f_n_meas: [f64; 2],
    /// The step whose swing foot touched down early (landing), if any.
    landed_step: Option<usize>,
    /// Blind terrain's late foot (`control.gains.descent`) and the footsteps (counted across
    /// re-plans) whose foothold has been checked.
    late: LateFoot,
    footholds_checked: usize,
    /// Measured moments of the feet [N·m] (world-aligned about the sole origins, right first;
    /// NaN = not measured), for foot damping ([`Self::set_foot_wrenches`]).
    m_meas_w: [Vector3<f64>; 2],
}

/// Joints on the chain from the base to `frame`.
fn chain_joints<const NJ: usize>(model: &Model<NJ>, frame: FrameId, on: &mut [bool; NJ]) {
    let mut body = model.frame(frame).and_then(|f| f.body);
    while let Some(k) = body {
        if let Some(x) = on.get_mut(k) {
            *x = true;
        }
        body = model.bodies.get(k).and_then(|b| b.parent);
    }
}

/// Column end of the angular Jacobian rows of `frame` in quasi-velocities: `ω_B` (3..6) and
/// the joints of its chain (`6 + k`), so `7 +` the largest joint index (6 on the base).
fn angular_end<const NJ: usize>(model: &Model<NJ>, frame: FrameId) -> usize {
    let mut on = [false; NJ];
    chain_joints(model, frame, &mut on);
    on.iter().rposition(|x| *x).map_or(6, |k| 7 + k)
}

/// The IK workspaces with task 3's damped columns (the hull of `6 + j` over the damped `j`).
fn ik_workspace<const NJ: usize, const NV: usize>(damped: &[bool; NJ]) -> IkWorkspace<NV> {
    let lo = damped.iter().position(|x| *x).map_or(NV, |j| 6 + j);
    let hi = damped.iter().rposition(|x| *x).map_or(NV, |j| 7 + j);
    let mut ik = IkWorkspace {
        double: IkDoubleSupport::new(),
        single: IkSingleSupport::new(),
    };
    ik.double.set_damped_columns(lo, hi);
    ik.single.set_damped_columns(lo, hi);
    ik
}

/// The gains ([`Gains::validate`]; `cop_hold_inset` below half the robot's sole width), the
/// pseudo-inverse damping in [0, 1e-2].
fn check_config(cfg: &ControlConfig, sole: &SoleRect) -> Result<(), SetupError> {
    let g = &cfg.gains;
    g.validate()?;
    let half = 0.5 * (sole.x_max - sole.x_min).min(sole.y_max - sole.y_min);
    if g.cop_hold_inset >= half {
        return Err(SetupError::Config(format!(
            "gains.cop_hold_inset = {}: must be below half the sole's width ({half} m)",
            g.cop_hold_inset
        )));
    }
    if g.step_adjust_cop_margin >= half {
        return Err(SetupError::Config(format!(
            "gains.step_adjust_cop_margin = {}: must be below half the sole's width ({half} m)",
            g.step_adjust_cop_margin
        )));
    }
    let lam = cfg.pinv_damping;
    if !(lam.is_finite() && (0.0..=1e-2).contains(&lam)) {
        return Err(SetupError::Config(format!(
            "pinv_damping = {lam}: must be in [0, 1e-2] (method.md §10: <= 1e-4 walked)"
        )));
    }
    cfg.limits.check().map_err(SetupError::Config)
}

/// Largest height difference of the two soles at setup for a walk [m]: its footsteps start
/// from level soles.
pub const WALK_MAX_SOLE_DZ_M: f64 = 1e-3;
/// Largest height difference of the two soles at setup for standing [m]. Standing takes each
/// sole's measured pose (position and yaw) as its foot reference, so soles a few mm apart (a
/// hand-over from a robot not quite at rest on both feet: docs/daemon.md "Restart") are stood
/// from as they are; more means one foot is off the ground (single support) and is refused.
pub const STAND_MAX_SOLE_DZ_M: f64 = 6e-3;

/// What setup takes from the state at the hand-over.
struct Handover {
    r_com0_w: Vector3<f64>,
    /// Both soles as measured: position and yaw (a walk also requires them level, yaw 0).
    initial: InitialFeet,
    z_bar: f64,
}

/// The CoM and soles of `state0` (standing on both feet, soles level within
/// [`STAND_MAX_SOLE_DZ_M`]) and `z̄` (above the mean sole height).
fn handover<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    soles: &[FrameId; 2],
    state0: &RobotState<NJ>,
) -> Result<Handover, SetupError> {
    kinematics(model, data, state0);
    centroidal(model, data);
    let r_com0_w = to_na(data.r_com_w);
    let [(p_r, rot_r), (p_l, rot_l)] = soles.map(|f| {
        let (p, r) = frame_placement(model, data, f);
        (to_na(p), mat_to_na(r))
    });
    let finite = r_com0_w.iter().chain(p_r.iter()).chain(p_l.iter());
    if !finite
        .chain(rot_r.iter())
        .chain(rot_l.iter())
        .all(|x| x.is_finite())
    {
        return Err(SetupError::State("non-finite initial state"));
    }
    check_soles_apart(&p_r, &p_l, STAND_MAX_SOLE_DZ_M, "standing")?;
    let z_bar = crate::geom::z_bar(r_com0_w.z, [p_r.z, p_l.z]);
    if !(0.05..=2.0).contains(&z_bar) {
        return Err(SetupError::State(
            "CoM height above the soles outside 0.05..2 m at setup",
        ));
    }
    let mut initial = InitialFeet::new(p_l, p_r);
    initial.left.yaw = yaw_of_rot(&rot_l);
    initial.right.yaw = yaw_of_rot(&rot_r);
    Ok(Handover {
        r_com0_w,
        initial,
        z_bar,
    })
}

/// [`SetupError::SolesApart`] when the soles differ in height by more than `limit` [m].
fn check_soles_apart(
    p_r: &Vector3<f64>,
    p_l: &Vector3<f64>,
    limit: f64,
    what: &'static str,
) -> Result<(), SetupError> {
    let dz = (p_r.z - p_l.z).abs();
    if dz <= limit {
        return Ok(());
    }
    Err(SetupError::SolesApart {
        dz_mm: dz * 1e3,
        z_r_mm: p_r.z * 1e3,
        z_l_mm: p_l.z * 1e3,
        limit_mm: limit * 1e3,
        what,
        hint: if what == "standing" {
            "one foot is off the ground (single support); stand on both feet"
        } else {
            "a walk starts from level soles; stand on both feet (or use the stand scenario)"
        },
    })
}

/// The plan of `walk` (the paper's presets, a gait or a footstep list) resolved against the
/// hand-over soles (level within [`WALK_MAX_SOLE_DZ_M`], yaw taken as 0), its timing fitted to
/// the joint speed limits with `gains.fit_timing` (`plan::fit`); a standing plan on the soles as
/// measured when the walk is `stand` (then `true`).
fn plan_for<const NJ: usize, const NV: usize>(
    walk: &WalkConfig,
    spec: &RobotSpec<NJ>,
    state0: &RobotState<NJ>,
    h: &Handover,
    omega_x: f64,
    gains: &Gains,
    fitted_timing: Option<&[crate::plan::StepTiming]>,
) -> Result<(Plan, bool, Steering, Option<StepAdjuster>), SetupError> {
    let model = spec.model();
    let (p_l, p_r) = (h.initial.left.r_sole_w, h.initial.right.r_sole_w);
    if walk.preset != Some(Preset::Stand) {
        check_soles_apart(&p_r, &p_l, WALK_MAX_SOLE_DZ_M, "walk")?;
    }
    let reach = LegReach::from_model::<NJ, NV>(model, spec.feet(), state0)?;
    let initial = InitialFeet::new(p_l, p_r);
    // The walk planned with the toe-off of the gains (`plan::toe_off`).
    let walk = &WalkConfig {
        toe_off: gains.toe_off,
        ..walk.clone()
    };
    let mut resolved = walk.resolve(&initial, (h.z_bar, model.g()), &reach)?;
    let plan = if let (true, Some(timing)) = (gains.fit_timing, fitted_timing) {
        if timing.len() != resolved.timing.len() {
            return Err(SetupError::Config(format!(
                "the fitted timing has {} footsteps, the walk resolved at the hand-over {}",
                timing.len(),
                resolved.timing.len()
            )));
        }
        // The fit's VRP, decided on the timing as given (as `fit_walk_timing` does).
        if gains.fit_vrp {
            crate::plan::fit::shape_vrp(&mut resolved, &h.r_com0_w);
        }
        resolved.timing = timing.to_vec();
        resolved.plan(&h.r_com0_w)?
    } else if gains.fit_timing {
        let robot = crate::plan::fit::FitRobot {
            model,
            soles: spec.feet().frames,
            limits: spec.limits(),
            refuse: gains.fit_refuse,
            vrp: gains.fit_vrp,
        };
        // Unless refused, what still does not fit is the load check's to report (the daemon's
        // `plan::fit::fit_nominal`): setup does no I/O.
        crate::plan::fit::fit_walk_timing::<NJ, NV>(robot, &mut resolved, state0, &h.r_com0_w)?
            .map(|f| f.plan)
    } else {
        resolved.plan(&h.r_com0_w)?
    };
    // Step commands are checked with the walk's limits and completed with its defaults.
    let lim = SteerLimits {
        limits: walk.limits,
        reach,
        params: resolved.params,
        width: (h.initial.left.r_sole_w - h.initial.right.r_sole_w).norm(),
    };
    let steering = Steering::new(lim, &resolved.timing);
    // The step adjustment moves footsteps on flat ground: a walk over planned boxes keeps its
    // footsteps on their treads (docs/step-adjustment.md).
    let adjuster = if gains.step_adjust && resolved.terrain.is_empty() {
        Some(step_adjuster(gains, &lim)?)
    } else {
        None
    };
    Ok(match plan {
        Some(p) => (p, false, steering, adjuster),
        None => (
            Plan::standing(&h.initial, &h.r_com0_w, omega_x)?,
            true,
            steering,
            adjuster,
        ),
    })
}

/// The step adjustment of a walk (`control.gains.step_adjust_*`): its bounds from the walk's
/// limits and the leg reach ([`AdjustLimits::from_walk`]), the recovery from standing with the
/// walk's timing scaled by `step_adjust_recovery_ratio` (the weight shift its `t_ds`, the swing
/// its single support, no shorter than `min_single_support`).
fn step_adjuster(g: &Gains, lim: &SteerLimits) -> Result<StepAdjuster, SetupError> {
    let cfg = AdjustConfig {
        enabled: true,
        cop_margin_m: g.step_adjust_cop_margin,
        deadband_m: g.step_adjust_deadband,
        freeze_s: g.step_adjust_freeze_s,
        swing_ratio_min: g.step_adjust_swing_ratio_min,
        ..AdjustConfig::default()
    };
    let p = &lim.params;
    let timing = crate::plan::StepTiming::uniform(p);
    let limits = AdjustLimits::from_walk(&cfg, &lim.limits, &lim.reach, &timing, lim.width)
        .map_err(|e| SetupError::Config(format!("step adjustment: {e}")))?;
    let r = g.step_adjust_recovery_ratio;
    let recovery = RecoveryTiming {
        t_shift: r * p.t_ds,
        t_swing: (r * (p.t_step - p.t_ds)).max(lim.limits.min_single_support),
    };
    let mut adj = StepAdjuster::new(limits, *p, lim.width, recovery);
    if g.step_adjust_target_speed > 0.0 {
        adj.set_target_speed_max(g.step_adjust_target_speed);
    }
    if g.step_adjust_ds {
        adj.set_double_support(g.step_adjust_ds_ratio_min);
    }
    Ok(adj)
}

impl<const NJ: usize, const NV: usize> Controller<NJ, NV> {
    /// Setup for the robot of `spec` (its model, feet, sole, μ, damped joints, gravity): `z̄`
    /// and `ω_X` from `state0` (the robot standing on both feet), the plan of `cfg.walk` (else
    /// `cfg.scenario`), all buffers. Allocates; fails with the cause named.
    pub fn new(
        spec: &RobotSpec<NJ>,
        cfg: ControllerConfig,
        state0: &RobotState<NJ>,
    ) -> Result<Self, SetupError> {
        let model = spec.model().clone();
        let soles = spec.feet().frames;
        let feet = spec.feet().contact;
        check_config(&cfg.control, &feet.sole)?;
        let mut data = Data::new(&model);
        let h = handover(&model, &mut data, &soles, state0)?;
        let omega_x = omega_x(model.g(), h.z_bar);
        let walk = cfg
            .walk
            .clone()
            .unwrap_or_else(|| WalkConfig::preset(cfg.scenario.preset()));
        let joint_limits = *spec.limits();
        let (plan, standing, steering, adjuster) = plan_for::<NJ, NV>(
            &walk,
            spec,
            state0,
            &h,
            omega_x,
            &cfg.control.gains,
            cfg.fitted_timing.as_deref(),
        )?;
        let damped = *spec.damped();
        let yaw0 = BaseRef::between(
            &FootRef::standing(&h.initial.right),
            &FootRef::standing(&h.initial.left),
        )
        .yaw;
        Ok(Self {
            joint_limits,
            damped,
            angular_end: soles.map(|f| angular_end(&model, f)),
            ik: ik_workspace(&damped),
            out: StageOutputs::new(plan.sample(0.0)),
            model,
            data,
            cfg,
            plan,
            standing,
            steering,
            adjuster,
            soles,
            feet,
            z_bar: h.z_bar,
            omega_x,
            rot_base0_w: mat_to_na(glam::DMat3::from_quat(state0.quat_base_w)),
            com_offset_sole: com_offset_sole(&h, yaw0),
            yaw0,
            theta0: state0.theta,
            report: TickReport::default(),
            f_n_meas: [f64::NAN; 2],
            landed_step: None,
            late: LateFoot::default(),
            footholds_checked: 0,
            m_meas_w: [Vector3::repeat(f64::NAN); 2],
        })
    }

    /// The model the controller was built with.
    pub fn model(&self) -> &Model<NJ> {
        &self.model
    }

    /// The walking plan (`None` when standing: [`Scenario::Stand`] runs [`Plan::standing`]).
    pub fn plan(&self) -> Option<&Plan> {
        (!self.standing).then_some(&self.plan)
    }

    /// `z̄` (m) and `ω_X` (1/s) of (3).
    pub fn z_bar(&self) -> (f64, f64) {
        (self.z_bar, self.omega_x)
    }

    /// Mask of the joints damped by task 3 (the spec's `[tasks] damped`).
    pub fn damped_joints(&self) -> &[bool; NJ] {
        &self.damped
    }

    /// The feet's sole rectangle and μ (the spec's).
    pub fn feet(&self) -> &FootContact {
        &self.feet
    }

    /// The feet's measured normal forces [N] (world z of the F/T wrenches), right first, for
    /// the landing rule of the next ticks (`control.gains.landing`); NaN = not measured (the
    /// default: no early touch-down is ever detected).
    pub fn set_foot_forces(&mut self, f_n_right: f64, f_n_left: f64) {
        self.f_n_meas = [f_n_right, f_n_left];
    }

    /// The feet's measured contact wrenches `[f; m]` [N, N·m] (F/T: world-aligned, about the
    /// right and left sole origins) for the next ticks: the normal forces for the landing rule
    /// ([`Self::set_foot_forces`]), the moments for foot damping (`control.gains.foot_damping`;
    /// NaN = not measured: the offsets are held).
    pub fn set_foot_wrenches(&mut self, w_right: &Vector6<f64>, w_left: &Vector6<f64>) {
        self.set_foot_forces(w_right[2], w_left[2]);
        self.m_meas_w = [w_right, w_left].map(|w| w.fixed_rows::<3>(3).into_owned());
    }

    /// The last tick's outputs.
    pub fn report(&self) -> &TickReport<NJ> {
        &self.report
    }

    /// The workspace after the last tick (kinematics, centroidal quantities, RNEA).
    pub fn data(&self) -> &Data<NJ, NV> {
        &self.data
    }

    /// A step command arriving at plan time `t` (tick-safe): validated now, applied at the
    /// next safe point (docs/walking.md "Steering"); the outcome is in [`Self::steering`].
    pub fn steer(&mut self, t: f64, cmd: &StepCommand) {
        self.steering.command(&self.plan, t, cmd);
    }

    /// Records a command refused before it reached the planner (e.g. by its wire format).
    pub fn steer_refuse(&mut self, seq: u64, reason: Refusal, index: usize) {
        self.steering.refuse(seq, reason, index);
    }

    /// The newest step command's status and the footstep progress (numbered across re-plans).
    pub fn steering(&self) -> &SteerStatus {
        self.steering.status()
    }

    /// The report's footstep as an index into [`Self::current_plan`]'s footsteps
    /// ([`TickReport::step`] counts across re-plans).
    pub fn plan_step(&self) -> usize {
        self.report.step.saturating_sub(self.steering.step_base())
    }

    /// Footsteps planned so far, counted across re-plans (the plans before the current one
    /// and the current plan's): what a run summary's `plan_steps` reports when step commands
    /// changed the walk (the setup plan's count before any; 0 when standing).
    pub fn planned_steps(&self) -> usize {
        self.steering.step_base() + self.plan.n_steps()
    }

    /// The plan the tick samples (the setup plan, or the last re-planned one).
    pub fn current_plan(&self) -> &Plan {
        &self.plan
    }

    /// One control tick at plan time `t` (s since the hand-over) for the measured `state`.
    /// On success the torques are in [`TickReport::tau`] of [`Self::report`]; on error the
    /// report holds what was computed before the failing stage and the caller must send a safe
    /// command. No panic, no I/O; no allocation with the real-time distribution rules (the
    /// [`crate::control::DistributionRule::Qp`] comparison rule allocates in double support).
    pub fn tick(&mut self, t: f64, state: &RobotState<NJ>) -> Result<(), StageError> {
        self.tick_timed(t, state, &mut ())
    }

    /// [`Self::tick`] with `clock.mark(stage)` called as each stage ends (the tick-latency
    /// benchmark's per-stage breakdown; `()` is the no-op clock of the real tick).
    pub fn tick_timed(
        &mut self,
        t: f64,
        state: &RobotState<NJ>,
        clock: &mut impl StageClock,
    ) -> Result<(), StageError> {
        let t_plan = self.plan_time(t);
        self.steering.apply(&mut self.plan, t_plan);
        let status = self.stages(t, state, clock);
        self.report.fill(&self.out);
        let r = &self.report;
        self.steering
            .progress(&self.plan, t_plan, &r.r_sole_left_w, &r.r_sole_right_w);
        self.report.step += self.steering.step_base();
        status
    }

    /// The plan time of the tick at `t`: `t` itself, or with `gains.descent` held while a late
    /// foot descends ([`LateFoot::plan_time`]); its status into `self.out`.
    fn plan_time(&mut self, t: f64) -> f64 {
        let g = &self.cfg.control.gains;
        if !g.descent {
            self.out.t_plan = t;
            return t;
        }
        let lim = touchdown_limits(g);
        let base = self.steering.step_base();
        let st = self
            .late
            .plan_time(&self.plan, base, t, &self.f_n_meas, &lim);
        let out = &mut self.out;
        (out.touchdown, out.descent, out.plan_lag_s) = (st.touchdown, st.late, self.late.lag_s);
        out.t_plan = st.t_plan;
        st.t_plan
    }

    /// The tick's stages in method.md's order, each output kept in `self.out` (`t` the tick's
    /// time; the plan's is `out.t_plan`: `Self::plan_time`).
    fn stages(
        &mut self,
        t: f64,
        state: &RobotState<NJ>,
        clock: &mut impl StageClock,
    ) -> Result<(), StageError> {
        let (cfg, g, feet) = (&self.cfg.control, &self.cfg.control.gains, &self.feet);
        let (model, soles, out) = (&self.model, &self.soles, &mut self.out);
        let dt = t - core::mem::replace(&mut out.t, t); // foot damping's step
                                                        // rbd: kinematics, centroidal quantities, the soles in quasi-velocities.
        dynamics_stage(model, &mut self.data, state, soles, &mut out.dynamics);
        let cen = &self.data.centroidal;
        clock.mark(TickStage::Dynamics);
        // §3 plan sample, after the step adjustment and the foothold re-plan (`plan_stage`).
        let walk = WalkState {
            plan: &mut self.plan,
            steering: &mut self.steering,
            adjuster: self.adjuster.as_mut(),
            footholds_checked: &mut self.footholds_checked,
        };
        plan_stage(walk, out, &feet.sole, self.omega_x, g, &self.f_n_meas);
        // Its support, once (an early touch-down, with `landing`, makes it double support).
        let (s, dy) = (&out.sample, &out.dynamics);
        out.early_touchdown =
            g.landing && early_touchdown(&self.plan, s, &self.f_n_meas, g, &mut self.landed_step);
        let phase = Phase::sampled(s, out.early_touchdown);
        clock.mark(TickStage::Plan);
        // §5 CRB angular momentum (13)–(14) (independent of §4; first, so the CoP hold can
        // account for its moment).
        let base_des = base_orientation_ref(s, self.yaw0, &self.rot_base0_w);
        out.angular = angular_stage(g.k_wb, g.k_ob, &base_des, &angular_input(cen, dy));
        // §4 DCM tracking (10)–(12), with the integral term and the CoP hold when configured.
        let track = DcmTrack {
            t,
            mass: cen.mass,
            g_z: model.gravity.z,
            omega_x: self.omega_x,
            sole: &feet.sole,
            dy,
            s,
            contacts: phase.contacts,
        };
        let held_last = out.vrp_held;
        let ang_rate = out.angular.l_dot_ref_w;
        let dcm_ext = dcm_track(g, &track, &ang_rate, &mut out.dcm_integral, held_last)?;
        (out.dcm, out.vrp_held) = (dcm_ext.dcm, dcm_ext.vrp_held);
        let (dcm, ang) = (&out.dcm, &out.angular);
        clock.mark(TickStage::Momentum);
        // §6 wrench distribution (15)–(16) by the configured rule ([`distribution_stage`]); then
        // foot damping: each contact sole's orientation target from its moment error.
        let dist_in = distribution_input(cfg, &track, dcm, &ang.l_dot_ref_w, &to_na(model.gravity));
        out.wrenches = distribution_stage(cfg, &dist_in, &self.com_offset_sole, feet)?;
        let (fd, f_w) = (&mut out.foot_damping, &out.wrenches.f_w);
        out.contact_alpha_w =
            foot_damping_stage(g, fd, &dy.feet, phase.contacts, &self.m_meas_w, f_w, dt);
        clock.mark(TickStage::Distribution);
        // §7 prioritized IK (17)–(21) in quasi-velocities; task 3 damps the joints off the legs.
        // With the joint limits, task 3's avoidance and the bounds (docs/limits.md).
        let lim = &self.joint_limits;
        let (qdd_dh, bounds) = task3_and_bounds(state, &self.theta0, &self.damped, cfg, lim);
        let motion_in = MotionInput {
            cen,
            l_dot_ref: momentum_rate_ref(&dcm.p_dot_ref_w, &ang.l_dot_ref_w),
            qdd_dh,
            gains: g,
            lambda: cfg.pinv_damping,
            angular_end: &self.angular_end,
            bounds: bounds.as_ref(),
            contact_alpha_w: out.contact_alpha_w.as_ref(),
        };
        out.motion = motion_stage(&mut self.ik, &dy.feet, &phase, &motion_in)?;
        clock.mark(TickStage::Ik);
        // §8 joint torques (22) by RNEA with the contact wrenches as external forces; with the
        // joint limits each clamped to its effort limit, reported.
        let (qdd_m, f_w) = (&out.motion.qdd_m, &out.wrenches.f_w);
        out.torque = torque_stage(model, &mut self.data, soles, qdd_m, f_w, g.armature_ff);
        limits_report(out, state, &self.joint_limits, g.joint_limits);
        clock.mark(TickStage::Torque);
        finite_torque(&out.torque)
    }

    /// The quasi-velocity of the last tick's state (`qd_m = T qd`), for tests and telemetry.
    pub fn qd_m(&self) -> SVector<f64, NV> {
        t_mul(&self.data, &self.data.qd)
    }
}
