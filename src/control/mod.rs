//! The control stages of method.md §4–8, one file each, as pure functions over nalgebra
//! fixed-size types. They use `linalg`, `geom` and the shared facts of `contact` and `lipm` only
//! (not `model`, `rbd` or `plan`):
//! [`crate::controller`] feeds them the rigid-body quantities (`rbd`, with the quasi-velocity
//! maps of `rbd::quasi`) and the plan sample, and resolves the plan's support once per tick.
//!
//! Order per tick: [`angular`] (13–14) and [`dcm`] (5, 10–12) (independent; angular first for the
//! CoP hold) → [`distribution`] (15–16)
//! → [`ik`] (17–21) → [`torque`] (22). Each stage returns its own output struct. No stage
//! allocates except the [`DistributionRule::Qp`] comparison rule of [`distribution::distribute`].
//! [`limits`]: the joint limits in the tick (acceleration bounds, task 3's avoidance, the
//! torque report), applied inside the IK and torque stages.
pub mod angular;
pub mod dcm;
pub mod distribution;
pub mod foot_damping;
pub mod foot_damping_tick;
pub mod ik;
pub mod limits;
pub mod torque;

use serde::Deserialize;

/// Feedback gains (paper Table 1 defaults; every one configurable).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    /// `K_X` [1/s], DCM feedback (12).
    pub k_x: f64,
    /// `K_OB` [1/s²], base orientation (14).
    pub k_ob: f64,
    /// `K_ωB` [1/s], base angular velocity (14).
    pub k_wb: f64,
    /// `D_js` [1/s], joint damping of task 3 (20).
    pub d_js: f64,
    /// `K_θ` [1/s²], optional posture return in task 3 (not in the paper; default 0).
    pub k_theta: f64,
    /// `K_r` [1/s²], end-link position (21).
    pub k_r: f64,
    /// `K_v` [1/s], end-link linear velocity (21).
    pub k_v: f64,
    /// `K_O` [1/s²], end-link orientation (21).
    pub k_o: f64,
    /// `K_w` [1/s], end-link angular velocity (21).
    pub k_w: f64,
    /// `K_I` [1/s²], DCM integral gain: `K_I y` adds to (12), `y` the leaky integral of the
    /// horizontal DCM error ([`dcm::DcmIntegral`]; not in the paper; 0 = off).
    pub k_xi: f64,
    /// `λ` [1/s], leak rate of the DCM integral (`ẏ = e − λ y`; 0 = pure integral).
    pub xi_leak: f64,
    /// `y_max` [m·s], the anti-windup bound of each axis of the DCM integral.
    pub xi_max: f64,
    /// CoP hold: the reference VRP (11) is held in the support region, the stance sole
    /// rectangle shrunk by `cop_hold_inset` (single support) or the convex hull of both
    /// (double support; the lever rule then follows the held reference VRP), and (10)–(12)
    /// follow it ([`dcm::dcm_stage_with`]; not in the paper; default off).
    pub cop_hold: bool,
    /// Inset of the CoP-hold rectangle from the sole edges [m].
    pub cop_hold_inset: f64,
    /// Landing: a swing foot whose measured normal force exceeds `landing_force_n` in the last
    /// `landing_window_s` of its swing is a contact from then on (double support early:
    /// [`crate::controller::Controller::set_foot_forces`]; not in the paper; default off).
    pub landing: bool,
    /// Normal force [N] that makes an early touch-down.
    pub landing_force_n: f64,
    /// The end of the swing [s] in which an early touch-down is accepted.
    pub landing_window_s: f64,
    /// Blind terrain's late foot (docs/step-adjustment.md "Blind terrain"; not in the paper;
    /// default off, in every preset: docs/step-adjustment.md "Blind terrain"): a swing foot without
    /// a measured normal force above `descent_force_n` at its
    /// planned touch-down keeps descending (at most `descent_speed`, its speed ramped over
    /// `descent_ramp_s`, to `descent_depth_max` below the planned tread, then `descent_wait_s`
    /// more) while the plan's time is held; the tick with the force is the touch-down, and a
    /// footstep that landed off its planned tread (early or late) moves the later footsteps to
    /// its height ([`crate::plan::replan_foothold`]). Past the bound: `Missed`, the plan goes on.
    pub descent: bool,
    /// Normal force [N] that ends a late foot's descent.
    pub descent_force_n: f64,
    /// The descent's largest speed [m/s].
    pub descent_speed: f64,
    /// The descent's speed ramp (from and to rest) [s].
    pub descent_ramp_s: f64,
    /// How far below the planned tread the foot descends [m].
    pub descent_depth_max: f64,
    /// How long the foot waits at that depth before the step is missed [s].
    pub descent_wait_s: f64,
    /// A footstep that landed at least this far [m] from its planned tread moves the later
    /// footsteps to its height (0: never; nearer, the estimator's touch-down anchor takes the
    /// plan's height, within its 5 mm).
    pub descent_foothold_dz: f64,
    /// Joint limits in the tick (docs/limits.md; not in the paper; default off): acceleration
    /// bounds from the position and velocity limits applied to the swing task, task 3's
    /// limit avoidance, the torques clamped to their limits and reported
    /// ([`limits`], parameters `[control.limits]`).
    pub joint_limits: bool,
    /// Task 3's limit avoidance alone (docs/limits.md "Which means", item 3; not in the paper;
    /// default off; on in `robust`): within `avoid_band_rad` of a position limit the damped
    /// joints (arms, waist, head) get an acceleration away from it in the null space of tasks 1
    /// and 2, without the acceleration bounds or the torque clamp of `joint_limits` (which
    /// includes it). Zero outside the bands.
    pub limit_avoidance: bool,
    /// The step timing fitted to the joint speed limits at plan time (docs/limits.md "At plan
    /// time", `crate::plan::fit`; not in the paper; default off): each footstep whose swing
    /// needs more than 0.85 of a joint's speed limit gets a longer single support; what still
    /// needs more than a limit (speed; position for gaits and footstep lists) is reported at
    /// load naming the footstep and the joint.
    pub fit_timing: bool,
    /// With `fit_timing`: a plan that still does not fit is refused at load (the walk's error,
    /// naming the footstep and the joint) instead of reported (default off: five of HOAP-2's
    /// gait files would be refused, docs/limits.md "At plan time").
    pub fit_refuse: bool,
    /// With `fit_timing`: the fit plans the heel-to-toe VRP shift first for a walk that does not
    /// choose its VRP (`crate::plan::fit::shape_vrp`, docs/limits.md "At plan time"; not in the
    /// paper; default off): the stretched single supports keep the stance hip roll and the
    /// trailing knee off their stops.
    pub fit_vrp: bool,
    /// The trailing foot's toe-off (docs/limits.md "Toe-off", `crate::plan::toe_off`; not in the
    /// paper, whose sole stays flat; default off): in the first part of its swing a foot that
    /// lifts off behind the stance foot pitches about its toe line (heel up, then level), and the
    /// plan's reach and joint checks see the pitched sole.
    pub toe_off: bool,
    /// Step adjustment (docs/step-adjustment.md; not in the paper; default off): each tick the
    /// footstep in the air moves, and its swing may end sooner, so that it captures the
    /// measured DCM; standing, a DCM outside the feet makes a recovery step.
    pub step_adjust: bool,
    /// The capture assumes the CoP within the stance sole less this margin [m] (the rest is
    /// the DCM feedback's; also the standing trigger: the DCM outside both soles less it).
    pub step_adjust_cop_margin: f64,
    /// Footstep moves up to this are not made, longer ones shortened by it [m].
    pub step_adjust_deadband: f64,
    /// No adjustment in this last part of a swing [s] (IHMC: 0.02 s).
    pub step_adjust_freeze_s: f64,
    /// The adjusted swing is no shorter than this fraction of the planned one (0…1; 1: the
    /// step time never changes, only the footstep moves).
    pub step_adjust_swing_ratio_min: f64,
    /// The adjusted footstep moves at most this fast [m/s] (0: no bound). 0.3 m/s: unbounded,
    /// a footstep moved late in the swing lands the foot moving sideways (docs/step-adjustment.md
    /// "On the plant").
    pub step_adjust_target_speed: f64,
    /// With `step_adjust`: the footstep of the coming swing moves in double support too, before
    /// its lift-off, and the lift-off may come sooner (docs/step-adjustment.md "In double
    /// support"; default off).
    pub step_adjust_ds: bool,
    /// With `step_adjust_ds`: the double support is no shorter than this fraction of the
    /// planned one (0…1; 1: the lift-off never sooner, only the footstep moves).
    pub step_adjust_ds_ratio_min: f64,
    /// With `step_adjust`: the recovery walk from standing shifts the weight in this fraction of
    /// the walk's double support and swings in this fraction of its single support (no shorter
    /// than the walk's `min_single_support`) (0…1; 1: the walk's timing; docs/step-adjustment.md
    /// "Standing").
    pub step_adjust_recovery_ratio: f64,
    /// Foot damping (CoP admittance; docs/robustness.md "Foot damping"; not in the paper;
    /// default off): each contact foot's roll/pitch offset follows the error of its measured
    /// (F/T) ankle moment against the commanded one, and the sole's contact task in the IK holds
    /// the orientation where its contact began turned by that offset ([`foot_damping_tick`]).
    pub foot_damping: bool,
    /// `A` [rad/(s·N·m)], the offset's rate per N·m of moment error.
    pub foot_damping_admittance: f64,
    /// `T` [s], the offset's return to zero (0: none).
    pub foot_damping_leak_s: f64,
    /// `θ_max` [rad], the bound of each axis of the offset (≤ 0.5).
    pub foot_damping_max_rad: f64,
    /// `K_O,c` [1/s²] and `K_ω,c` [1/s], the contact task's orientation gains (the swing's
    /// `k_o`, `k_w` (3000, 200/500) held the G1's contact soles so stiffly on pybullet that it
    /// fell at its first step; 300 and 35, critically damped, walk it).
    pub foot_damping_k_o: f64,
    pub foot_damping_k_w: f64,
    /// The joints' armature (the robot description's `[armature]`,
    /// [`crate::model::Model::armature`], the rotor inertia a URDF does not carry) times `q̈^ref`
    /// added to the torques (22) (not in the paper; default off; on in G1's description; a
    /// robot without `[armature]` is unchanged either way). Off against a plant without rotor
    /// inertia: `harness/walk` turns it off on pybullet (docs/mujoco.md "G1's flat gait").
    pub armature_ff: bool,
    /// Double support with each foot taken at its stance VRP: the lever rule and the
    /// pseudo-inverse (16) see each foot at its sole frame plus the plan's constant CoM offset
    /// (`r_com0 − (feet midpoint + z̄ ẑ)` at setup, in the sole frame), the wrenches moved back
    /// to the sole frames ([`distribution::distribute_offset`]; not in the paper; default off;
    /// on in G1's description: its 0.2 m steps fell with it off, docs/mujoco.md "G1's long
    /// steps").
    pub ds_com_offset: bool,
}

impl Default for Gains {
    /// Table 1 of the paper.
    fn default() -> Self {
        Self {
            k_x: 300.0,
            k_ob: 300.0,
            k_wb: 50.0,
            d_js: 100.0,
            k_theta: 0.0,
            k_r: 3000.0,
            k_v: 500.0,
            k_o: 3000.0,
            k_w: 500.0,
            k_xi: 0.0,
            xi_leak: 0.0,
            xi_max: 0.0,
            cop_hold: false,
            cop_hold_inset: 0.005,
            landing: false,
            landing_force_n: 10.0,
            landing_window_s: 0.05,
            descent: false,
            descent_force_n: 5.0,
            descent_speed: 0.3,
            descent_ramp_s: 0.02,
            descent_depth_max: 0.025,
            descent_wait_s: 0.05,
            descent_foothold_dz: 0.003,
            joint_limits: false,
            limit_avoidance: false,
            fit_timing: false,
            fit_refuse: false,
            fit_vrp: false,
            toe_off: false,
            step_adjust: false,
            step_adjust_cop_margin: 0.010,
            step_adjust_deadband: 0.005,
            step_adjust_freeze_s: 0.020,
            step_adjust_swing_ratio_min: 1.0,
            step_adjust_target_speed: 0.3,
            step_adjust_ds: false,
            step_adjust_ds_ratio_min: 1.0,
            step_adjust_recovery_ratio: 1.0,
            foot_damping: false,
            foot_damping_admittance: 5.0,
            foot_damping_leak_s: 0.5,
            foot_damping_max_rad: 0.1,
            foot_damping_k_o: 300.0,
            foot_damping_k_w: 35.0,
            armature_ff: false,
            ds_com_offset: false,
        }
    }
}

impl Gains {
    /// The `paper` preset: Table 1 of the paper (K_X 300 1/s, a 3-tick DCM time constant).
    /// Reproduces the paper's walks on a plant that matches the model and gives exact state;
    /// fragile under model error, sensor noise and joint-velocity filtering
    /// (docs/robustness.md).
    pub fn paper() -> Self {
        Self::default()
    }

    /// The `robust` preset, the daemon's default, chosen from the robustness matrix on the
    /// estimator and the realistic sensors (docs/robustness.md): Table 1 with K_X 30 1/s (DCM
    /// time constant 33 ms, K_X / ω_X ≈ 4.7 in mc_rtc's units; IHMC's ICP gains are ≈ 6–8 1/s),
    /// swing-foot velocity gains K_v = K_w = 200 1/s (500 is unstable with the driver's
    /// filtered, delayed joint velocity), the damped joints' posture return K_θ = 50 1/s² (with
    /// K_θ 0 the arms, only damped, drift onto their stops under unmodelled joint damping:
    /// docs/limits.md "What is on by default"), the CoP hold and the step adjustment on (the nominal
    /// matrix 18/18 with it, a 2 N·s backward push late in single support caught:
    /// docs/step-adjustment.md "On the plant"). The late foot (`descent`: a touch-down waits for
    /// the measured force) stays off: on pybullet the blind 15 mm step-down walks with it and
    /// falls without, but with the arms held it costs the nominal range its margins (mass × 0.9:
    /// commanded CoP margin −21.3 mm against +13.9 mm, the knee at 1.04 of its speed limit; the
    /// joints' Coulomb friction: an ankle roll at 1.15), though all 18 cases walk on both engines
    /// either way (docs/step-adjustment.md "Blind terrain"). The DCM integral and the landing rule
    /// stay off:
    /// the matrix showed no case they turn from fail to pass. The step timing fitted to the
    /// joint speed limits at plan time is on (`fit_timing`; the flat walk's largest speed ratio
    /// 1.62 → 0.85 in pybullet), with its VRP shift (`fit_vrp`: the nominal matrix 14/18 → 18/18,
    /// docs/robustness.md); of the joint limits in the tick, task 3's limit avoidance is on
    /// (`limit_avoidance`: the arms, which HOAP-2's crouch holds 1° from their stops, stay off
    /// them), the acceleration bounds and the torque clamp (`joint_limits`) stay off: with the
    /// fitted plan they move the legs' ratios by at most 0.001 and cost 0.8 µs a tick
    /// (docs/limits.md "What is on by default").
    pub fn robust() -> Self {
        Self {
            k_x: 30.0,
            k_v: 200.0,
            k_w: 200.0,
            cop_hold: true,
            step_adjust: true,
            fit_timing: true,
            fit_vrp: true,
            limit_avoidance: true,
            k_theta: 50.0,
            ..Self::paper()
        }
    }
}

/// A gain out of its range ([`Gains::validate`]): its key (`k_x` …), value and rule.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("gains.{key} = {value}: {why}")]
pub struct GainError {
    pub key: &'static str,
    pub value: f64,
    pub why: &'static str,
}

impl Gains {
    /// The one check of a gain set (setup), with one rule: every gain finite and ≥ 0 (0 turns
    /// its term off). A robot description's `[gains]`, the daemon's `[control.gains]` and the
    /// controller's setup all call it; the controller also checks `cop_hold_inset` against its
    /// robot's sole.
    pub fn validate(&self) -> Result<(), GainError> {
        let g = self;
        for (key, value) in [
            ("k_x", g.k_x),
            ("k_ob", g.k_ob),
            ("k_wb", g.k_wb),
            ("d_js", g.d_js),
            ("k_theta", g.k_theta),
            ("k_r", g.k_r),
            ("k_v", g.k_v),
            ("k_o", g.k_o),
            ("k_w", g.k_w),
            ("k_xi", g.k_xi),
            ("xi_leak", g.xi_leak),
            ("xi_max", g.xi_max),
            ("cop_hold_inset", g.cop_hold_inset),
            ("landing_force_n", g.landing_force_n),
            ("landing_window_s", g.landing_window_s),
            ("descent_force_n", g.descent_force_n),
            ("descent_speed", g.descent_speed),
            ("descent_ramp_s", g.descent_ramp_s),
            ("descent_depth_max", g.descent_depth_max),
            ("descent_wait_s", g.descent_wait_s),
            ("descent_foothold_dz", g.descent_foothold_dz),
            ("step_adjust_cop_margin", g.step_adjust_cop_margin),
            ("step_adjust_deadband", g.step_adjust_deadband),
            ("step_adjust_freeze_s", g.step_adjust_freeze_s),
            ("step_adjust_swing_ratio_min", g.step_adjust_swing_ratio_min),
            ("step_adjust_target_speed", g.step_adjust_target_speed),
            ("step_adjust_ds_ratio_min", g.step_adjust_ds_ratio_min),
            ("step_adjust_recovery_ratio", g.step_adjust_recovery_ratio),
            ("foot_damping_admittance", g.foot_damping_admittance),
            ("foot_damping_leak_s", g.foot_damping_leak_s),
            ("foot_damping_max_rad", g.foot_damping_max_rad),
            ("foot_damping_k_o", g.foot_damping_k_o),
            ("foot_damping_k_w", g.foot_damping_k_w),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(GainError {
                    key,
                    value,
                    why: "must be finite and >= 0",
                });
            }
        }
        if g.step_adjust_ds_ratio_min > 1.0 {
            return Err(GainError {
                key: "step_adjust_ds_ratio_min",
                value: g.step_adjust_ds_ratio_min,
                why: "must be <= 1 (a fraction of the planned double support)",
            });
        }
        if !(g.step_adjust_recovery_ratio > 0.0 && g.step_adjust_recovery_ratio <= 1.0) {
            return Err(GainError {
                key: "step_adjust_recovery_ratio",
                value: g.step_adjust_recovery_ratio,
                why: "must be in (0, 1] (a fraction of the walk's timing)",
            });
        }
        if g.foot_damping_max_rad > 0.5 {
            return Err(GainError {
                key: "foot_damping_max_rad",
                value: g.foot_damping_max_rad,
                why: "must be <= 0.5 rad (a sole tilted further is not a contact)",
            });
        }
        Ok(())
    }
}

/// A named gain set (config `control.preset`): the gains `[control.gains]` does not give come
/// from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GainPreset {
    /// [`Gains::paper`].
    Paper,
    /// [`Gains::robust`].
    Robust,
}

impl GainPreset {
    /// The preset's gains.
    pub fn gains(self) -> Gains {
        match self {
            GainPreset::Paper => Gains::paper(),
            GainPreset::Robust => Gains::robust(),
        }
    }
}

/// How double-support wrench shares are chosen (method.md §6). The paper's rule is the
/// default; the others exist for comparison.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionRule {
    /// VRP pseudo-inverse: clamped lever-rule shares along the foot-to-foot line.
    #[default]
    VrpLever,
    /// Equal shares (0.5, 0.5).
    Uniform,
    /// Simple form of the DCM generalized inverse (Hosokawa, Nenchev, Hamano 2018):
    /// shares follow the CoM kinetic energy along the foot-to-foot line
    /// (see [`distribution::dcm_gi_shares`]).
    DcmGeneralizedInverse,
    /// Comparison only, NOT real-time: a QP (clarabel, interior point) per double-support tick,
    /// min `Σ_k |f_k|² + |m_k|²/ℓ²` s.t. `C_c F = w` (15), friction cones and sole-CoP bounds
    /// (see [`distribution::distribute_qp`]). Iterative and allocating: excluded from the
    /// zero-allocation and fixed-flop claims.
    Qp,
}

/// Which VRP indexes the lever rule (method.md §6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VrpIndex {
    /// The planner's desired VRP (the paper's choice, "目標 VRP を指標に").
    #[default]
    Desired,
    /// The reference VRP with DCM feedback, (11).
    Reference,
}

/// Stage configuration beyond the gains (tuning only: the robot's facts, its feet's sole and μ,
/// are its spec's, `crate::robot::RobotSpec`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// The preset `gains` started from (the library default: `paper`; the daemon's: `robust`).
    pub preset: GainPreset,
    pub gains: Gains,
    pub distribution: DistributionRule,
    pub vrp_index: VrpIndex,
    /// λ of the damped pseudo-inverses of the IK (method.md §10; ≤ 1e-4 walked).
    pub pinv_damping: f64,
    /// Parameters of the joint limits in the tick (used when `gains.joint_limits` is on; the
    /// limits themselves are the robot spec's, `crate::robot::RobotSpec::limits`).
    pub limits: limits::LimitParams,
}

impl Default for ControlConfig {
    /// The `paper` preset (Table 1), the paper's distribution rule and VRP index.
    fn default() -> Self {
        Self {
            preset: GainPreset::Paper,
            gains: Gains::paper(),
            distribution: DistributionRule::default(),
            vrp_index: VrpIndex::default(),
            pinv_damping: crate::linalg::DEFAULT_DAMPING,
            limits: limits::LimitParams::default(),
        }
    }
}

/// Why a stage could not produce its output. Returned, never panicked; the supervisor
/// decides the safe command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StageError {
    /// `ω_X` not finite and > 0 (dcm stage).
    #[error("omega_x must be finite and > 0")]
    BadOmega,
    /// A stage output was NaN or infinite.
    #[error("non-finite value in stage {0}")]
    NonFinite(Stage),
    /// A Cholesky factorization failed in a stage.
    #[error("factorization failed in stage {0}")]
    Factorization(Stage),
}

/// The stages that can fail, for status reporting (the CRB angular-momentum stage (13)–(14)
/// cannot: it has no division or factorization).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Dcm,
    Distribution,
    IkTask1,
    IkTask2,
    Torque,
}

impl core::fmt::Display for Stage {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = match self {
            Stage::Dcm => "dcm",
            Stage::Distribution => "distribution",
            Stage::IkTask1 => "ik task 1",
            Stage::IkTask2 => "ik task 2",
            Stage::Torque => "torque",
        };
        f.write_str(s)
    }
}

/// `[v]×`, the cross-product matrix (re-export of `geom::skew` for the stages).
pub(crate) use crate::geom::skew;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_default_is_table1_and_config_rejects_unknown_fields() {
        let g: Gains = toml::from_str("k_x = 30.0").unwrap();
        assert_eq!(g.k_x, 30.0);
        assert_eq!(g.k_ob, 300.0);
        assert_eq!(g.k_w, 500.0);
        assert!(toml::from_str::<Gains>("k_xx = 1.0").is_err());
        let c: ControlConfig =
            toml::from_str("distribution = \"uniform\"\nvrp_index = \"reference\"").unwrap();
        assert_eq!(c.distribution, DistributionRule::Uniform);
        assert_eq!(c.vrp_index, VrpIndex::Reference);
        assert_eq!(c.pinv_damping, 1e-8);
        let c: ControlConfig = toml::from_str("distribution = \"qp\"").unwrap();
        assert_eq!(c.distribution, DistributionRule::Qp);
        // The feet's sole and μ are the robot spec's, not config keys.
        for key in ["friction_mu = 0.5", "[sole]\nx_min = -0.1"] {
            let e = toml::from_str::<ControlConfig>(key)
                .unwrap_err()
                .to_string();
            assert!(e.contains("unknown field"), "{key}: {e}");
        }
    }
}
