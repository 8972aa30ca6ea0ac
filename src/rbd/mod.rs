//! Rigid-body algorithms: free functions over `(&Model, &mut Data)`, no heap allocation.
//!
//! Coordinates (docs/conventions.md): `qd = [v_base_w; omega_base_w; theta_dot]`, world-aligned;
//! spatial vectors `[linear; angular]`; wrenches `[f; m]` on the robot, moment about the frame
//! origin. Per-body geometry is glam (`DVec3`, `DMat3`); task-level results are nalgebra.
//!
//! Call order per tick (each function documents what it reads):
//! 1. [`kinematics`] — poses, velocities, bias accelerations (`qdd = 0`) of every body. Everything
//!    else reads its results, so call it first with the current state.
//!    [`placements`] is the same at zero velocity from the positions only (enough for
//!    [`crba`], [`frame_jacobian`], [`frame_placement`], [`gravity`]).
//! 2. Then in any order: [`frame_placement`], [`frame_velocity`], [`frame_jacobian`],
//!    [`frame_bias_acceleration`], [`crba`], [`rnea`], [`nonlinear_effects`], [`gravity`],
//!    [`com`], [`com_jacobian`] (after `com`), [`centroidal`] (computes the CoM itself);
//!    [`rnea_after_centroidal`] (after `centroidal`: reuses its bias wrenches).
//! 3. The `T` maps of [`quasi`] (usual ↔ quasi-velocity coordinates): [`t_mul`],
//!    [`t_inv_mul`], [`jacobian_centroidal`] read `data.centroidal` (after [`centroidal`]);
//!    [`mass_matrix_centroidal`] reads `data.mass_matrix` and `data.centroidal` (after [`crba`]
//!    and [`centroidal`]).
//!
//! Deviations from the API brief: none in names or meaning. Choices the brief left open:
//! - `data.r_com_w`, `data.v_com_w`, `data.a_com_bias_w` are glam `DVec3` (3-D geometry, like
//!   `RobotState`); every field of `data.centroidal` is nalgebra (task-level), including
//!   `r_cb_w: Vector3`, `c_m: Vector3` (the angular part of `Ȧ_M q̇_M = [0; c_m]`).
//! - `com_jacobian(model, data, &mut SMatrix<f64, 3, NV>)` (same shape as `frame_jacobian`).
//! - [`nonlinear_effects`] and [`gravity`] return `&SVector` stored in `data.nle` / `data.g`.
//! - [`centroidal`] runs [`com`] itself and also stores `l_c` (angular momentum about the CoM)
//!   and `mass`; it does not need [`crba`].
//! - `continuous` joints load as revolute with infinite position limits.
//! - Extra: [`quasi`] (every `T` map, e.g. `Ĵ = J T⁻¹` by blocks) and [`posture`] (setup only):
//!   a description's crouch postures, the CoM height above the feet (`z̄`), standing on them.
//! - Gravity is the model's (`Model::gravity`), as Pinocchio's `model.gravity`.
mod centroidal;
mod com;
mod crba;
mod jacobian;
mod kinematics;
pub mod posture;
pub mod quasi;
mod rnea;

pub use centroidal::{centroidal, Centroidal};
pub use com::{com, com_jacobian};
pub use crba::crba;
pub use jacobian::{frame_bias_acceleration, frame_jacobian};
pub use kinematics::{frame_placement, frame_velocity, kinematics, placements};
pub use quasi::{
    bias_to_quasi, frame_bias_centroidal, frame_centroidal, frame_jacobian_centroidal,
    jacobian_centroidal, jacobian_to_quasi, mass_matrix_centroidal, qdd_quasi_from_usual,
    qdd_usual_from_quasi, quasi_from_usual, t_inv_mul, t_mul, usual_from_quasi, FrameCentroidal,
};
pub use rnea::{gravity, nonlinear_effects, rnea, rnea_after_centroidal};

use crate::model::{Model, HOAP2_NJ, HOAP2_NV};
use glam::{DMat3, DQuat, DVec3};
use nalgebra::{SMatrix, SVector};

/// The HOAP-2 workspace type (for [`crate::model::Hoap2Model`]).
pub type Hoap2Data = Data<HOAP2_NJ, HOAP2_NV>;

/// Floating-base robot state in the usual coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState<const NJ: usize> {
    /// Base-link origin in world (m).
    pub r_base_w: DVec3,
    /// Rotation base → world.
    pub quat_base_w: DQuat,
    /// Joint positions (rad), joint order of the model.
    pub theta: SVector<f64, NJ>,
    /// Velocity of the base-link origin in world (m/s).
    pub v_base_w: DVec3,
    /// Base angular velocity in world (rad/s).
    pub omega_base_w: DVec3,
    /// Joint velocities (rad/s).
    pub theta_dot: SVector<f64, NJ>,
}

impl<const NJ: usize> Default for RobotState<NJ> {
    fn default() -> Self {
        RobotState {
            r_base_w: DVec3::ZERO,
            quat_base_w: DQuat::IDENTITY,
            theta: SVector::zeros(),
            v_base_w: DVec3::ZERO,
            omega_base_w: DVec3::ZERO,
            theta_dot: SVector::zeros(),
        }
    }
}

impl<const NJ: usize> RobotState<NJ> {
    const fn check_nv<const NV: usize>() {
        assert!(NV == NJ + 6, "NV must equal NJ + 6");
    }

    /// `qd = [v_base_w; omega_base_w; theta_dot]`.
    pub fn qd<const NV: usize>(&self) -> SVector<f64, NV> {
        const { Self::check_nv::<NV>() };
        let mut qd = SVector::<f64, NV>::zeros();
        for i in 0..3 {
            qd[i] = self.v_base_w[i];
            qd[3 + i] = self.omega_base_w[i];
        }
        qd.fixed_rows_mut::<NJ>(6).copy_from(&self.theta_dot);
        qd
    }
}

/// Kinematic state of one body, world-aligned (filled by [`kinematics`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Body-frame origin (= joint point) in world (m).
    pub r_w: DVec3,
    /// Rotation body → world.
    pub rot_w: DMat3,
    /// Joint axis in world (zero for the base).
    pub axis_w: DVec3,
    /// Body CoM in world (m).
    pub c_w: DVec3,
    /// Rotational inertia about the CoM, world axes (kg·m²).
    pub inertia_w: DMat3,
    /// Velocity of the body origin (m/s).
    pub v_w: DVec3,
    /// Angular velocity (rad/s).
    pub omega_w: DVec3,
    /// Classical acceleration of the body origin at `qdd = 0` (m/s²).
    pub a_bias_w: DVec3,
    /// Angular acceleration at `qdd = 0` (rad/s²).
    pub alpha_bias_w: DVec3,
}

impl Default for BodyState {
    fn default() -> Self {
        BodyState {
            r_w: DVec3::ZERO,
            rot_w: DMat3::IDENTITY,
            axis_w: DVec3::ZERO,
            c_w: DVec3::ZERO,
            inertia_w: DMat3::ZERO,
            v_w: DVec3::ZERO,
            omega_w: DVec3::ZERO,
            a_bias_w: DVec3::ZERO,
            alpha_bias_w: DVec3::ZERO,
        }
    }
}

/// Spatial inertia of a body or subtree about the base origin, world axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Composite {
    /// Mass (kg).
    pub mass: f64,
    /// First moment `m (c − r_base_w)` (kg·m).
    pub m_d: DVec3,
    /// Rotational inertia about the base origin (kg·m²).
    pub j_o: DMat3,
}

impl Default for Composite {
    fn default() -> Self {
        Composite {
            mass: 0.0,
            m_d: DVec3::ZERO,
            j_o: DMat3::ZERO,
        }
    }
}

/// Every buffer the algorithms use, sized at compile time (`NV == NJ + 6`).
#[derive(Debug, Clone)]
pub struct Data<const NJ: usize, const NV: usize> {
    /// Base body.
    pub base: BodyState,
    /// Moving bodies, joint order.
    pub bodies: [BodyState; NJ],
    /// Generalized velocity of the last [`kinematics`] call.
    pub qd: SVector<f64, NV>,
    /// Subtree spatial inertias (base = whole robot), from [`crba`] / [`centroidal`].
    pub composite_base: Composite,
    pub composite: [Composite; NJ],
    /// Mass matrix `M` (usual coordinates), from [`crba`].
    pub mass_matrix: SMatrix<f64, NV, NV>,
    /// Output of [`rnea`].
    pub tau: SVector<f64, NV>,
    /// Output of [`nonlinear_effects`] (`c + g`).
    pub nle: SVector<f64, NV>,
    /// Output of [`gravity`] (`g`).
    pub g: SVector<f64, NV>,
    /// CoM position, velocity and acceleration at `qdd = 0` (world), from [`com`].
    pub r_com_w: DVec3,
    pub v_com_w: DVec3,
    pub a_com_bias_w: DVec3,
    /// Total mass (kg).
    pub mass: f64,
    /// Subtree masses and first moments `Σ m (c − r_base_w)` per joint, from [`com`].
    pub sub_mass: [f64; NJ],
    pub sub_m_d: [DVec3; NJ],
    /// Centroidal quantities (method.md §1–2), from [`centroidal()`].
    pub centroidal: Centroidal<NJ, NV>,
    // RNEA scratch: (angular, linear origin) accelerations and (force, moment about r_base_w).
    pub(crate) acc: [(DVec3, DVec3); NJ],
    pub(crate) wrench: [(DVec3, DVec3); NJ],
    // Each body's Newton–Euler wrench at `qdd = 0` without gravity, `(m a_c, I α + ω × I ω +
    // (c − r_B) × m a_c)`, base first, from `centroidal` (for `rnea_after_centroidal`).
    pub(crate) wrench_bias_base: (DVec3, DVec3),
    pub(crate) wrench_bias: [(DVec3, DVec3); NJ],
    // `composite` holds the subtree inertias of the current kinematics (reset by `kinematics`).
    pub(crate) composite_valid: bool,
    // `wrench_bias` is that of the current kinematics (set by `centroidal`, reset by `kinematics`).
    pub(crate) bias_valid: bool,
}

impl<const NJ: usize, const NV: usize> Data<NJ, NV> {
    const NV_IS_NJ_PLUS_6: () = assert!(NV == NJ + 6, "Data<NJ, NV> needs NV == NJ + 6");

    /// All buffers for `model`; nothing allocates afterwards.
    pub fn new(model: &Model<NJ>) -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::NV_IS_NJ_PLUS_6;
        Data {
            base: BodyState::default(),
            bodies: [BodyState::default(); NJ],
            qd: SVector::zeros(),
            composite_base: Composite::default(),
            composite: [Composite::default(); NJ],
            mass_matrix: SMatrix::zeros(),
            tau: SVector::zeros(),
            nle: SVector::zeros(),
            g: SVector::zeros(),
            r_com_w: DVec3::ZERO,
            v_com_w: DVec3::ZERO,
            a_com_bias_w: DVec3::ZERO,
            mass: model.total_mass(),
            sub_mass: [0.0; NJ],
            sub_m_d: [DVec3::ZERO; NJ],
            centroidal: Centroidal::default(),
            acc: [(DVec3::ZERO, DVec3::ZERO); NJ],
            wrench: [(DVec3::ZERO, DVec3::ZERO); NJ],
            wrench_bias_base: (DVec3::ZERO, DVec3::ZERO),
            wrench_bias: [(DVec3::ZERO, DVec3::ZERO); NJ],
            composite_valid: false,
            bias_valid: false,
        }
    }

    /// State of a body: `None` = base, `Some(k)` = body of joint `k`.
    #[inline]
    pub fn body(&self, b: Option<usize>) -> &BodyState {
        match b {
            None => &self.base,
            Some(k) => self.bodies.get(k).unwrap_or(&self.base),
        }
    }
}
