//! Kinematic-inertial state estimator: the base pose and twist from what a robot measures
//! (joint encoders, IMU gyro + accelerometer, optionally an on-board attitude quaternion, the
//! foot force/torque sensors and the plan's contact state). Fixed cost, no allocation, state
//! preallocated by [`EstimatorState::new`]; [`update`] returns a status. Design, frames and the
//! measured figures: docs/estimator.md.
//!
//! Per update, in order:
//! 1. inputs checked (finite, time step in `(0, max_dt_s]`, attitude-input norm);
//! 2. optional first-order low-pass of the joint velocities (`joint_velocity_cutoff_hz`);
//! 3. leg-only FK of both soles in the base frame ([`legs`]);
//! 4. contact per foot: plan ∧ normal-force hysteresis ([`contact`]);
//! 5. attitude ([`attitude`]): Mahony filter, gravity reference = accelerometer minus the base
//!    acceleration seen by the stance-leg kinematics (`acc_compensation`; in world axes, both
//!    through the same second-order low-pass), gated when
//!    `| |g_m| − g | > acc_gate · g`; the stance soles' normals (flat-foot assumption,
//!    `attitude_sole_kp`); optional attitude-input "up" as a further reference and
//!    the attitude input's heading change as the yaw reference (`attitude_input_yaw_kp`; without
//!    an input yaw is the gyro integral);
//! 6. base position and velocity: IMU prediction `v̂ += (R̂ f + g) dt`,
//!    `r̂ += v̂ dt + ½ a dt²`, then the complementary corrections towards the stance-leg
//!    kinematics, `x̂ += α (x_kin − x̂)`, `α = 1 − exp(−2π f dt)` (`velocity_break_hz`,
//!    `position_break_hz`; IHMC's "fusing frequencies"). A stance foot's world position is
//!    frozen at its touch-down as the current estimate `r̂ + R̂ p_sole_b` (so a new anchor never
//!    moves the estimate), its height optionally the plan's foothold height
//!    (`anchor_height_from_plan`: bounds the height drift); each stance foot gives `r_kin = anchor − R̂ p_sole_b`,
//!    `v_kin = −ω × R̂ p_sole_b − R̂ J θ̇`, averaged with normal-force weights;
//! 7. quality: non-finite estimate, speed bound, low-passed attitude innovation bound, two
//!    stance feet disagreeing on the base position → [`EstimateError`] (a supervisor fault).

pub mod attitude;
pub mod contact;
pub mod legs;

use crate::geom::wrap_angle;
use crate::model::Model;
use crate::model::STANDARD_GRAVITY_W;
use crate::rbd::RobotState;
use attitude::{heading, tilt_from_up, with_yaw_of, Attitude};
pub use contact::{ContactHysteresis, ContactMode};
use glam::{DQuat, DVec3};
pub use legs::{LegChain, LegError, SoleKin};
use nalgebra::{SVector, Vector6};

/// Estimator parameters (daemon config `[kinematic_inertial]`). Frequencies in Hz, gains in
/// SI; the defaults are the values walked in pybullet (docs/estimator.md).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Mahony gain on the accelerometer's gravity direction [rad/s] (0 = gyro only).
    pub attitude_kp: f64,
    /// Gyro-bias integral gain [1/s] (`b̂̇ = −k_b ω_mes`; `kp/4` is critically damped).
    pub gyro_bias_gain: f64,
    /// Mahony gain on the attitude-quaternion input's "up" (roll/pitch only) [rad/s]; 0 = the
    /// input's tilt is ignored.
    pub attitude_input_kp: f64,
    /// Gain on the attitude-quaternion input's heading (yaw) [rad/s], relative to the input's
    /// heading at its first sample (an AHRS without magnetometer has an arbitrary yaw origin);
    /// the yaw gyro bias is then estimated too (`gyro_bias_gain`). 0, or no input (NaN
    /// quaternion): yaw is the gyro integral.
    pub attitude_input_yaw_kp: f64,
    /// Mahony gain on the stance soles' normal [rad/s] (flat-foot assumption: a sole flat on a
    /// level tread has world "up" as its z axis, so the leg kinematics give the base's tilt at
    /// encoder precision; force-weighted over the stance feet); 0 = off.
    pub attitude_sole_kp: f64,
    /// A stance sole's normal is used only within this angle of the estimated "up" [deg] (a
    /// foot tipping over an edge is not flat).
    pub attitude_sole_gate_deg: f64,
    /// The accelerometer corrects the attitude only while `| |g_m| − g | ≤ acc_gate · g`.
    pub acc_gate: f64,
    /// Subtract the base acceleration seen by the stance-leg kinematics from the
    /// accelerometer before it serves as the gravity reference.
    pub acc_compensation: bool,
    /// Corner of the second-order low-pass of the kinematic base velocity (differentiated) and
    /// of the accelerometer for `acc_compensation` [Hz].
    pub acc_compensation_hz: f64,
    /// Position fusion: kinematics above the IMU double integral below this [Hz].
    pub position_break_hz: f64,
    /// Velocity fusion: kinematics below, the accelerometer integral above this [Hz].
    pub velocity_break_hz: f64,
    /// Contact evidence and the normal-force hysteresis (on above, off below) [N].
    pub contact_mode: ContactMode,
    pub contact_on_n: f64,
    pub contact_off_n: f64,
    /// First-order low-pass of the joint velocities [Hz]; 0 = off (measured θ̇ used as is).
    pub joint_velocity_cutoff_hz: f64,
    /// At a touch-down, anchor the sole's height at the plan's foothold height
    /// (`Measurements::plan_sole_z_*_w`: the robot knows the tread it steps on from its plan)
    /// instead of the estimate's, when they differ by at most
    /// `anchor_height_max_correction_m`; the base height then follows at `position_break_hz`.
    /// Bounds the height drift (tilt error × step length per step) to one step's.
    pub anchor_height_from_plan: bool,
    /// Largest accepted touch-down height correction [m]; a larger one (the foot is not on
    /// its planned tread) leaves the anchor at the estimate and is reported.
    pub anchor_height_max_correction_m: f64,
    /// At the first update take roll and pitch from the accelerometer (yaw from the given pose).
    pub init_tilt_from_accelerometer: bool,
    /// Largest accepted measurement time step [s] (the first update has none).
    pub max_dt_s: f64,
    /// Quality bounds: estimated base speed [m/s], low-passed attitude innovation [deg] (its
    /// low-pass [Hz]), base-position disagreement of two stance feet [m].
    pub max_speed_mps: f64,
    pub max_attitude_innovation_deg: f64,
    pub innovation_cutoff_hz: f64,
    pub max_feet_disagreement_m: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            attitude_kp: 1.0,
            gyro_bias_gain: 0.25,
            attitude_input_kp: 0.0,
            attitude_input_yaw_kp: 1.0,
            attitude_sole_kp: 2.0,
            attitude_sole_gate_deg: 3.0,
            acc_gate: 0.3,
            acc_compensation: true,
            acc_compensation_hz: 5.0,
            position_break_hz: 10.0,
            velocity_break_hz: 5.0,
            contact_mode: ContactMode::PlanAndForce,
            contact_on_n: 10.0,
            contact_off_n: 4.0,
            joint_velocity_cutoff_hz: 0.0,
            anchor_height_from_plan: true,
            anchor_height_max_correction_m: 0.005,
            init_tilt_from_accelerometer: true,
            max_dt_s: 0.05,
            max_speed_mps: 1.5,
            max_attitude_innovation_deg: 15.0,
            innovation_cutoff_hz: 1.0,
            max_feet_disagreement_m: 0.03,
        }
    }
}

impl EstimatorConfig {
    /// Range checks (setup): the field named.
    pub fn validate(&self) -> Result<(), (&'static str, f64, &'static str)> {
        let nonneg = [
            ("attitude_kp", self.attitude_kp),
            ("gyro_bias_gain", self.gyro_bias_gain),
            ("attitude_input_kp", self.attitude_input_kp),
            ("attitude_input_yaw_kp", self.attitude_input_yaw_kp),
            ("attitude_sole_kp", self.attitude_sole_kp),
            ("acc_gate", self.acc_gate),
            ("joint_velocity_cutoff_hz", self.joint_velocity_cutoff_hz),
        ];
        for (f, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err((f, v, "must be finite and >= 0"));
            }
        }
        let pos = [
            ("acc_compensation_hz", self.acc_compensation_hz),
            ("attitude_sole_gate_deg", self.attitude_sole_gate_deg),
            ("position_break_hz", self.position_break_hz),
            ("velocity_break_hz", self.velocity_break_hz),
            ("max_dt_s", self.max_dt_s),
            ("max_speed_mps", self.max_speed_mps),
            (
                "max_attitude_innovation_deg",
                self.max_attitude_innovation_deg,
            ),
            ("innovation_cutoff_hz", self.innovation_cutoff_hz),
            ("max_feet_disagreement_m", self.max_feet_disagreement_m),
            (
                "anchor_height_max_correction_m",
                self.anchor_height_max_correction_m,
            ),
        ];
        for (f, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err((f, v, "must be finite and > 0"));
            }
        }
        if !(self.contact_off_n.is_finite()
            && self.contact_on_n.is_finite()
            && self.contact_off_n <= self.contact_on_n)
        {
            return Err((
                "contact_off_n",
                self.contact_off_n,
                "must be finite and <= contact_on_n",
            ));
        }
        Ok(())
    }
}

/// What the estimator reads each tick (world x fwd / y left / z up; IMU at the base-link origin
/// with base axes, as `dcmwalk_ipc::SensorBlock`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurements<const NJ: usize> {
    /// Sample time (s); successive samples must increase.
    pub t: f64,
    /// Joint encoder positions (rad) and velocities (rad/s), model joint order.
    pub theta: SVector<f64, NJ>,
    pub theta_dot: SVector<f64, NJ>,
    /// Gyro, IMU axes (rad/s).
    pub gyro_imu: DVec3,
    /// Accelerometer specific force `Rᵀ (a − g)`, IMU axes (m/s²; +9.81 z at rest).
    pub acc_imu: DVec3,
    /// On-board attitude (IMU → world), when the IMU gives one: its roll/pitch
    /// (`attitude_input_kp`) and its heading change since its first sample
    /// (`attitude_input_yaw_kp`) are fused.
    pub quat_imu_w: Option<DQuat>,
    /// Measured foot wrenches `[f; m]` (N, N·m), world-aligned, about the sole origins; the
    /// normal force is `f_z`.
    pub wrench_r_w: Vector6<f64>,
    pub wrench_l_w: Vector6<f64>,
    /// The plan's stance feet at `t`.
    pub plan_stance_r: bool,
    pub plan_stance_l: bool,
    /// The plan's sole height (world z, m) of each foot where it stands or will land (its
    /// foothold), when known (`anchor_height_from_plan`).
    pub plan_sole_z_r_w: Option<f64>,
    pub plan_sole_z_l_w: Option<f64>,
}

impl<const NJ: usize> Default for Measurements<NJ> {
    fn default() -> Self {
        Self {
            t: 0.0,
            theta: SVector::zeros(),
            theta_dot: SVector::zeros(),
            gyro_imu: DVec3::ZERO,
            acc_imu: DVec3::new(0.0, 0.0, -STANDARD_GRAVITY_W.z),
            quat_imu_w: None,
            wrench_r_w: Vector6::zeros(),
            wrench_l_w: Vector6::zeros(),
            plan_stance_r: true,
            plan_stance_l: true,
            plan_sole_z_r_w: None,
            plan_sole_z_l_w: None,
        }
    }
}

/// A bad input or a diverging estimate (the supervisor makes it a fault).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error("measurement `{field}` is NaN or infinite")]
    NonFinite { field: &'static str },
    #[error("measurement time step {dt_s} s is not in (0, {max_s}] s")]
    TimeStep { dt_s: f64, max_s: f64 },
    #[error("attitude input quaternion has norm {norm} (expected 1 ± 1e-3)")]
    AttitudeInputNorm { norm: f64 },
    #[error("estimate `{field}` became NaN or infinite")]
    Diverged { field: &'static str },
    #[error("estimated base speed {speed_mps:.3} m/s above the bound {bound:.3} m/s")]
    Speed { speed_mps: f64, bound: f64 },
    #[error("attitude innovation {deg:.1} deg (low-passed) above the bound {bound:.1} deg")]
    AttitudeInnovation { deg: f64, bound: f64 },
    #[error("the stance feet disagree on the base position by {m:.4} m (bound {bound:.4} m)")]
    FeetDisagree { m: f64, bound: f64 },
}

/// Per-update figures beside the state (for telemetry and the supervisor).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Quality {
    /// Feet used as kinematic anchors this update (right, left).
    pub contact_r: bool,
    pub contact_l: bool,
    /// The accelerometer corrected the attitude this update (inside the gate).
    pub acc_used: bool,
    /// Low-passed angle between the measured and the estimated gravity direction [deg].
    pub attitude_innovation_deg: f64,
    /// Base-position disagreement of the two stance feet [m] (0 with fewer than two).
    pub feet_disagreement_m: f64,
    /// Estimated gyro bias, IMU axes [rad/s].
    pub gyro_bias_imu: DVec3,
    /// The attitude input's heading corrected the yaw this update.
    pub yaw_input_used: bool,
    /// Height correction (plan − estimate, m) of a touch-down anchor this update (0: none).
    pub anchor_height_correction_m: f64,
    /// A touch-down this update whose plan height differed from the estimate by more than
    /// `anchor_height_max_correction_m` (anchored at the estimate).
    pub anchor_height_rejected: bool,
}

/// The estimate: the controller's state plus the quality figures.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Estimate<const NJ: usize> {
    pub state: RobotState<NJ>,
    pub quality: Quality,
}

/// Two cascaded first-order low-passes of the world-axes specific force and kinematic base
/// velocity (`acc_compensation`).
#[derive(Clone, Copy, Debug, Default)]
struct AccLowPass {
    f1: DVec3,
    f2: DVec3,
    v1: DVec3,
    v2: DVec3,
    valid: bool,
}

/// Everything the estimator keeps between updates (preallocated, fixed size).
#[derive(Clone, Debug)]
pub struct EstimatorState<const NJ: usize> {
    cfg: EstimatorConfig,
    legs: [LegChain; 2],
    att: Attitude,
    r_base_w: DVec3,
    v_base_w: DVec3,
    anchor_w: [DVec3; 2],
    contact: [bool; 2],
    hyst: [ContactHysteresis; 2],
    theta_dot_f: SVector<f64, NJ>,
    acc_lp: AccLowPass,
    alphas: Alphas,
    innovation_lp: DVec3,
    /// Estimated heading minus the attitude input's heading at the input's first sample (the
    /// input's yaw origin in the walk's frame); `None` until then.
    yaw_input_offset: Option<f64>,
    t_prev: Option<f64>,
    out: Estimate<NJ>,
    /// The model's gravity (world, m/s²).
    g_w: DVec3,
}

fn alpha(f_hz: f64, dt: f64) -> f64 {
    1.0 - (-2.0 * std::f64::consts::PI * f_hz * dt).exp()
}

/// The first-order filter factors `α = 1 − exp(−2π f dt)` of one `dt` (recomputed only when
/// `dt` changes: in lockstep never after the second update).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Alphas {
    dt: f64,
    joint_velocity: f64,
    acc_compensation: f64,
    innovation: f64,
    velocity: f64,
    position: f64,
}

impl Alphas {
    fn for_dt(&mut self, cfg: &EstimatorConfig, dt: f64) -> Alphas {
        if self.dt != dt {
            *self = Alphas {
                dt,
                joint_velocity: alpha(cfg.joint_velocity_cutoff_hz, dt),
                acc_compensation: alpha(cfg.acc_compensation_hz, dt),
                innovation: alpha(cfg.innovation_cutoff_hz, dt),
                velocity: alpha(cfg.velocity_break_hz, dt),
                position: alpha(cfg.position_break_hz, dt),
            };
        }
        *self
    }
}

fn finite_v(field: &'static str, v: DVec3) -> Result<(), EstimateError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(EstimateError::NonFinite { field })
    }
}

fn finite_s(field: &'static str, v: &[f64]) -> Result<(), EstimateError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EstimateError::NonFinite { field })
    }
}

impl<const NJ: usize> EstimatorState<NJ> {
    /// Setup: the leg chains of the feet `feet` (right, left: the robot spec's
    /// `Feet::names`) and all buffers, the model's gravity; the pose starts at the origin, level
    /// (call [`EstimatorState::reset`] with the start pose).
    pub fn new(model: &Model<NJ>, feet: [&str; 2], cfg: EstimatorConfig) -> Result<Self, LegError> {
        let legs = [
            LegChain::new(model, feet[0])?,
            LegChain::new(model, feet[1])?,
        ];
        Ok(Self {
            cfg,
            legs,
            att: Attitude::default(),
            r_base_w: DVec3::ZERO,
            v_base_w: DVec3::ZERO,
            anchor_w: [DVec3::ZERO; 2],
            contact: [false; 2],
            hyst: [ContactHysteresis::default(); 2],
            theta_dot_f: SVector::zeros(),
            acc_lp: AccLowPass::default(),
            alphas: Alphas::default(),
            innovation_lp: DVec3::ZERO,
            yaw_input_offset: None,
            t_prev: None,
            out: Estimate::default(),
            g_w: model.gravity,
        })
    }

    /// Restarts from a known pose (the start mark): base position, orientation (its roll and
    /// pitch are replaced by the accelerometer's at the next update when
    /// `init_tilt_from_accelerometer`), zero velocity and bias.
    pub fn reset(&mut self, r_base_w: DVec3, quat_base_w: DQuat) {
        self.att = Attitude {
            quat_base_w: quat_base_w.normalize(),
            gyro_bias_imu: DVec3::ZERO,
        };
        self.r_base_w = r_base_w;
        self.v_base_w = DVec3::ZERO;
        self.contact = [false; 2];
        self.hyst = [ContactHysteresis::default(); 2];
        self.acc_lp.valid = false;
        self.innovation_lp = DVec3::ZERO;
        self.yaw_input_offset = None;
        self.t_prev = None;
    }

    /// The config in use.
    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    /// The last estimate.
    pub fn estimate(&self) -> &Estimate<NJ> {
        &self.out
    }

    /// Stance-foot anchors in world (right, left; meaningful while that foot is a contact).
    pub fn anchors_w(&self) -> [DVec3; 2] {
        self.anchor_w
    }
}

fn check_inputs<const NJ: usize>(m: &Measurements<NJ>) -> Result<(), EstimateError> {
    finite_s("t", &[m.t])?;
    finite_s("theta", m.theta.as_slice())?;
    finite_s("theta_dot", m.theta_dot.as_slice())?;
    finite_v("gyro_imu", m.gyro_imu)?;
    finite_v("acc_imu", m.acc_imu)?;
    finite_s("wrench_r_w", m.wrench_r_w.as_slice())?;
    finite_s("wrench_l_w", m.wrench_l_w.as_slice())?;
    if let Some(z) = m.plan_sole_z_r_w {
        finite_s("plan_sole_z_r_w", &[z])?;
    }
    if let Some(z) = m.plan_sole_z_l_w {
        finite_s("plan_sole_z_l_w", &[z])?;
    }
    if let Some(q) = m.quat_imu_w {
        if !q.is_finite() {
            return Err(EstimateError::NonFinite {
                field: "quat_imu_w",
            });
        }
        let norm = q.length();
        if (norm - 1.0).abs() > 1e-3 {
            return Err(EstimateError::AttitudeInputNorm { norm });
        }
    }
    Ok(())
}

/// The feet used as kinematic anchors this update and their weights (normal forces; equal
/// when every contact reads ≤ 0 N).
#[derive(Clone, Copy, Debug)]
struct Stance {
    contact: [bool; 2],
    w: [f64; 2],
    w_sum: f64,
    n_contact: usize,
}

/// Whether this is the first update (no time step) and the time step `dt` [s] (0 at the first).
fn time_step<const NJ: usize>(
    est: &EstimatorState<NJ>,
    m: &Measurements<NJ>,
) -> Result<(bool, f64), EstimateError> {
    let Some(tp) = est.t_prev else {
        return Ok((true, 0.0));
    };
    let dt = m.t - tp;
    if !(dt > 0.0 && dt <= est.cfg.max_dt_s) {
        return Err(EstimateError::TimeStep {
            dt_s: dt,
            max_s: est.cfg.max_dt_s,
        });
    }
    Ok((false, dt))
}

/// Step 2: the optional first-order low-pass of the joint velocities into `theta_dot_f`.
fn filter_joint_velocities<const NJ: usize>(
    est: &mut EstimatorState<NJ>,
    m: &Measurements<NJ>,
    first: bool,
    al: &Alphas,
) {
    if first || est.cfg.joint_velocity_cutoff_hz <= 0.0 {
        est.theta_dot_f = m.theta_dot;
    } else {
        est.theta_dot_f += (m.theta_dot - est.theta_dot_f) * al.joint_velocity;
    }
}

/// Step 4: contact per foot (plan ∧ normal-force hysteresis) and the anchor weights.
fn stance<const NJ: usize>(est: &mut EstimatorState<NJ>, m: &Measurements<NJ>) -> Stance {
    let cfg = &est.cfg;
    let f_n = [m.wrench_r_w[2], m.wrench_l_w[2]];
    let plan = [m.plan_stance_r, m.plan_stance_l];
    let mut contact = [false; 2];
    let mut w = [0.0; 2];
    for k in 0..2 {
        contact[k] = est.hyst[k].update(
            f_n[k],
            plan[k],
            cfg.contact_on_n,
            cfg.contact_off_n,
            cfg.contact_mode,
        );
        if contact[k] {
            w[k] = f_n[k].max(0.0);
        }
    }
    let n_contact = contact.iter().filter(|c| **c).count();
    if n_contact > 0 && w[0] + w[1] <= 1e-9 {
        for k in 0..2 {
            w[k] = if contact[k] { 1.0 } else { 0.0 };
        }
    }
    Stance {
        contact,
        w,
        w_sum: w[0] + w[1],
        n_contact,
    }
}

/// Base velocity seen by the stance legs, base axes, for the body rate `omega_b` (independent
/// of the attitude): `Σ w_k (−ω × p_sole − v_sole,rel) / Σ w`.
fn kinematic_velocity_b(sole: &[SoleKin; 2], st: &Stance, omega_b: DVec3) -> DVec3 {
    let mut v_kin_b = DVec3::ZERO;
    if st.n_contact > 0 {
        for (s, &w) in sole.iter().zip(&st.w) {
            if w > 0.0 {
                let vk = -omega_b.cross(s.p_sole_b) - s.v_sole_rel_b;
                v_kin_b += vk * (w / st.w_sum);
            }
        }
    }
    v_kin_b
}

/// Step 5a, the attitude filter's gravity reference (IMU axes): the specific force minus the
/// kinematic base acceleration, in world axes (`R̂ f − d/dt v_kin_w`, so the body's rotation
/// is not filtered), both through the same second-order low-pass (no lag between them, the
/// derivative's noise rolled off); the raw accelerometer without `acc_compensation` or contact.
fn gravity_reference<const NJ: usize>(
    est: &mut EstimatorState<NJ>,
    acc_imu: DVec3,
    q_pred: DQuat,
    v_kin_b: DVec3,
    st: &Stance,
    (first, dt, a): (bool, f64, f64),
) -> DVec3 {
    if !(est.cfg.acc_compensation && st.n_contact > 0) {
        est.acc_lp.valid = false;
        return acc_imu;
    }
    let f_w = q_pred * acc_imu;
    let v_w = q_pred * v_kin_b;
    let lp = &mut est.acc_lp;
    if lp.valid && !first {
        lp.f1 += (f_w - lp.f1) * a;
        lp.f2 += (lp.f1 - lp.f2) * a;
        lp.v1 += (v_w - lp.v1) * a;
        let v2_prev = lp.v2;
        lp.v2 += (lp.v1 - lp.v2) * a;
        let a_kin_w = (lp.v2 - v2_prev) / dt;
        q_pred.inverse() * (lp.f2 - a_kin_w)
    } else {
        // Start as if the base had been moving at `v_w` with no acceleration: both filters at
        // rest, the specific force at −g (consistent whatever the true acceleration; this tick
        // gives no correction).
        let up_w = DVec3::new(0.0, 0.0, -est.g_w.z);
        *lp = AccLowPass {
            f1: up_w,
            f2: up_w,
            v1: v_w,
            v2: v_w,
            valid: true,
        };
        q_pred.inverse() * up_w
    }
}

/// Step 5b, the Mahony correction rate `ω_mes = Σ k_i (v_i × u)` on the prediction `q_pred`
/// (`u` its "up" in IMU axes): accelerometer (when `acc_ok`), stance soles' normals, attitude
/// input's up and heading. Returns `ω_mes` and whether the input's heading was used.
fn correction_rate<const NJ: usize>(
    est: &mut EstimatorState<NJ>,
    m: &Measurements<NJ>,
    sole: &[SoleKin; 2],
    st: &Stance,
    q_pred: DQuat,
    g_dir_b: Option<DVec3>,
    yaw_input: Option<f64>,
) -> (DVec3, bool) {
    let (cfg, al) = (&est.cfg, &est.alphas);
    let u = q_pred.inverse() * DVec3::Z;
    let mut omega_mes = DVec3::ZERO;
    if let Some(g_dir) = g_dir_b {
        let e = g_dir.cross(u);
        omega_mes += e * cfg.attitude_kp;
        est.innovation_lp += (e - est.innovation_lp) * al.innovation;
    }
    if cfg.attitude_sole_kp > 0.0 && st.n_contact > 0 {
        let cos_gate = cfg.attitude_sole_gate_deg.to_radians().cos();
        for (s, &w) in sole.iter().zip(&st.w) {
            let up_sole = s.rot_sole_b * DVec3::Z;
            if w > 0.0 && up_sole.dot(u) >= cos_gate {
                omega_mes += up_sole.cross(u) * (cfg.attitude_sole_kp * w / st.w_sum);
            }
        }
    }
    if let (Some(q), true) = (m.quat_imu_w, cfg.attitude_input_kp > 0.0) {
        let up_q = q.inverse() * DVec3::Z;
        omega_mes += up_q.cross(u) * cfg.attitude_input_kp;
    }
    // Heading: a rate about world "up" (`u` in IMU axes) towards the input's heading in the
    // walk's frame; the first sample with an input fixes its yaw origin.
    let Some(psi_q) = yaw_input else {
        return (omega_mes, false);
    };
    let offset = *est
        .yaw_input_offset
        .get_or_insert_with(|| wrap_angle(heading(q_pred) - psi_q));
    let e_yaw = wrap_angle(psi_q + offset - heading(q_pred));
    omega_mes += u * (est.cfg.attitude_input_yaw_kp * e_yaw);
    (omega_mes, true)
}

/// Step 5: the attitude (gyro prediction, then the correction formed on it; at the first
/// update the accelerometer's tilt and the input's yaw origin). Returns (the accelerometer
/// was inside its gate, the attitude input's heading was used).
fn attitude_step<const NJ: usize>(
    est: &mut EstimatorState<NJ>,
    m: &Measurements<NJ>,
    sole: &[SoleKin; 2],
    st: &Stance,
    (first, dt): (bool, f64),
) -> (bool, bool) {
    let omega_raw_b = m.gyro_imu - est.att.gyro_bias_imu;
    let q_pred = if first {
        est.att.quat_base_w
    } else {
        est.att.predict(m.gyro_imu, dt)
    };
    let v_kin_b = kinematic_velocity_b(sole, st, omega_raw_b);
    let a = est.alphas.acc_compensation;
    let g_meas_b = gravity_reference(est, m.acc_imu, q_pred, v_kin_b, st, (first, dt, a));
    let cfg = est.cfg;
    let g = -est.g_w.z;
    let g_norm = g_meas_b.length();
    let acc_ok = g_norm > 1e-6 && (g_norm - g).abs() <= cfg.acc_gate * g;
    let yaw_input = match m.quat_imu_w {
        Some(q) if cfg.attitude_input_yaw_kp > 0.0 => Some(heading(q)),
        _ => None,
    };
    if first {
        if cfg.init_tilt_from_accelerometer && acc_ok {
            let tilt = tilt_from_up(g_meas_b / g_norm);
            est.att.quat_base_w = with_yaw_of(tilt, est.att.quat_base_w);
        }
        if let Some(psi_q) = yaw_input {
            est.yaw_input_offset = Some(wrap_angle(heading(est.att.quat_base_w) - psi_q));
        }
        return (acc_ok, false);
    }
    let g_dir_b = acc_ok.then(|| g_meas_b / g_norm);
    let (omega_mes, yaw_used) = correction_rate(est, m, sole, st, q_pred, g_dir_b, yaw_input);
    est.att.correct(q_pred, omega_mes, cfg.gyro_bias_gain, dt);
    (acc_ok, yaw_used)
}

/// What the position step reports: each stance foot's kinematic base position and the
/// touch-down anchor height correction (plan − estimate, m) or its rejection.
struct Anchoring {
    r_kin: [DVec3; 2],
    height_correction_m: f64,
    height_rejected: bool,
}

/// Step 6: base position and velocity: the IMU prediction, the stance feet's anchors (frozen
/// at touch-down, height optionally from the plan), then the complementary corrections towards
/// the kinematics.
fn position_step<const NJ: usize>(
    est: &mut EstimatorState<NJ>,
    m: &Measurements<NJ>,
    sole: &[SoleKin; 2],
    st: &Stance,
    (first, dt): (bool, f64),
) -> Anchoring {
    let (cfg, al) = (est.cfg, est.alphas);
    let rot = est.att.quat_base_w;
    let omega_w = rot * (m.gyro_imu - est.att.gyro_bias_imu);
    let a_w = rot * m.acc_imu + est.g_w;
    if !first {
        est.r_base_w += est.v_base_w * dt + a_w * (0.5 * dt * dt);
        est.v_base_w += a_w * dt;
    }
    let mut out = Anchoring {
        r_kin: [DVec3::ZERO; 2],
        height_correction_m: 0.0,
        height_rejected: false,
    };
    let (mut r_kin_avg, mut v_kin_w) = (DVec3::ZERO, DVec3::ZERO);
    let plan_z = [m.plan_sole_z_r_w, m.plan_sole_z_l_w];
    for k in 0..2 {
        let p_w = rot * sole[k].p_sole_b;
        if st.contact[k] && !est.contact[k] {
            let mut a = est.r_base_w + p_w;
            if let (true, Some(z)) = (cfg.anchor_height_from_plan, plan_z[k]) {
                let c = z - a.z;
                if c.abs() <= cfg.anchor_height_max_correction_m {
                    a.z = z;
                    out.height_correction_m = c;
                } else {
                    out.height_rejected = true;
                }
            }
            est.anchor_w[k] = a;
        }
        if st.contact[k] {
            out.r_kin[k] = est.anchor_w[k] - p_w;
            let vk = -omega_w.cross(p_w) - rot * sole[k].v_sole_rel_b;
            r_kin_avg += out.r_kin[k] * (st.w[k] / st.w_sum);
            v_kin_w += vk * (st.w[k] / st.w_sum);
        }
    }
    est.contact = st.contact;
    if st.n_contact > 0 {
        if first {
            est.v_base_w = v_kin_w;
        } else {
            est.v_base_w += (v_kin_w - est.v_base_w) * al.velocity;
            est.r_base_w += (r_kin_avg - est.r_base_w) * al.position;
        }
    }
    out
}

/// Step 7: the quality checks (non-finite estimate, speed, attitude innovation, two stance
/// feet disagreeing). Returns (feet disagreement [m], low-passed innovation [deg]).
fn quality<const NJ: usize>(
    est: &EstimatorState<NJ>,
    st: &Stance,
    r_kin: &[DVec3; 2],
) -> Result<(f64, f64), EstimateError> {
    let cfg = &est.cfg;
    let feet_disagreement_m = if st.n_contact == 2 {
        (r_kin[0] - r_kin[1]).length()
    } else {
        0.0
    };
    let innovation_deg = est.innovation_lp.length().min(1.0).asin().to_degrees();
    for (field, v) in [
        ("r_base_w", est.r_base_w),
        ("v_base_w", est.v_base_w),
        ("gyro_bias_imu", est.att.gyro_bias_imu),
    ] {
        if !v.is_finite() {
            return Err(EstimateError::Diverged { field });
        }
    }
    if !est.att.quat_base_w.is_finite() {
        return Err(EstimateError::Diverged {
            field: "quat_base_w",
        });
    }
    let speed = est.v_base_w.length();
    if speed > cfg.max_speed_mps {
        return Err(EstimateError::Speed {
            speed_mps: speed,
            bound: cfg.max_speed_mps,
        });
    }
    if innovation_deg > cfg.max_attitude_innovation_deg {
        return Err(EstimateError::AttitudeInnovation {
            deg: innovation_deg,
            bound: cfg.max_attitude_innovation_deg,
        });
    }
    if feet_disagreement_m > cfg.max_feet_disagreement_m {
        return Err(EstimateError::FeetDisagree {
            m: feet_disagreement_m,
            bound: cfg.max_feet_disagreement_m,
        });
    }
    Ok((feet_disagreement_m, innovation_deg))
}

/// One estimator update with measurements `m` (no allocation, fixed cost): the steps of the
/// module doc in order. On an error [`EstimatorState::estimate`] still holds the last good
/// estimate and the error names the input or the check that failed (a bad input leaves the
/// state untouched).
pub fn update<'a, const NJ: usize>(
    model: &Model<NJ>,
    est: &'a mut EstimatorState<NJ>,
    m: &Measurements<NJ>,
) -> Result<&'a Estimate<NJ>, EstimateError> {
    check_inputs(m)?;
    let (first, dt) = time_step(est, m)?;
    let cfg = est.cfg;
    let al = est.alphas.for_dt(&cfg, dt);
    filter_joint_velocities(est, m, first, &al);
    // 3. Leg kinematics in the base frame.
    let sole = [
        est.legs[0].forward(model, &m.theta, &est.theta_dot_f),
        est.legs[1].forward(model, &m.theta, &est.theta_dot_f),
    ];
    let st = stance(est, m);
    let (acc_ok, yaw_input_used) = attitude_step(est, m, &sole, &st, (first, dt));
    let anchoring = position_step(est, m, &sole, &st, (first, dt));
    est.t_prev = Some(m.t);
    let (feet_disagreement_m, innovation_deg) = quality(est, &st, &anchoring.r_kin)?;
    let rot = est.att.quat_base_w;
    est.out = Estimate {
        state: RobotState {
            r_base_w: est.r_base_w,
            quat_base_w: rot,
            theta: m.theta,
            v_base_w: est.v_base_w,
            omega_base_w: rot * (m.gyro_imu - est.att.gyro_bias_imu),
            theta_dot: est.theta_dot_f,
        },
        quality: Quality {
            contact_r: st.contact[0],
            contact_l: st.contact[1],
            acc_used: acc_ok && !first,
            attitude_innovation_deg: innovation_deg,
            feet_disagreement_m,
            gyro_bias_imu: est.att.gyro_bias_imu,
            yaw_input_used,
            anchor_height_correction_m: anchoring.height_correction_m,
            anchor_height_rejected: anchoring.height_rejected,
        },
    };
    Ok(&est.out)
}
