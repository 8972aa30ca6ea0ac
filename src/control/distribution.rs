//! Wrench distribution by the VRP pseudo-inverse (method.md §6; paper (15), (16)), the
//! share rules behind [`DistributionRule`], and the per-foot CoP / friction report.
//!
//! Contact wrenches `F_k = [f_k; m_k]` act on the robot, world-aligned, moment about the
//! contact reference point `r_k` (the sole frame origin); docs/conventions.md.
use super::{skew, DistributionRule, Stage, StageError, VrpIndex};
use nalgebra::{Cholesky, Matrix3, Matrix6, SMatrix, SVector, Vector2, Vector3, Vector6};
use serde::Deserialize;

/// Contact wrenches of double support, `[F_R; F_L]` (right foot first, as the joint order).
pub type Vector12 = SVector<f64, 12>;

/// (15) one contact's block `C_c,k = [[E, 0], [[r_k − r_C]×, E]]` (6×6): maps the contact
/// wrench at `r_k` to the wrench about the CoM.
pub fn contact_map(r_contact_w: &Vector3<f64>, r_com_w: &Vector3<f64>) -> Matrix6<f64> {
    let mut c = Matrix6::identity();
    c.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&skew(&(r_contact_w - r_com_w)));
    c
}

/// (15) double support `C_c = [C_c,R, C_c,L]` (6×12).
pub fn contact_map_double(
    r_right_w: &Vector3<f64>,
    r_left_w: &Vector3<f64>,
    r_com_w: &Vector3<f64>,
) -> SMatrix<f64, 6, 12> {
    let mut c = SMatrix::<f64, 6, 12>::zeros();
    c.fixed_view_mut::<6, 6>(0, 0)
        .copy_from(&contact_map(r_right_w, r_com_w));
    c.fixed_view_mut::<6, 6>(0, 6)
        .copy_from(&contact_map(r_left_w, r_com_w));
    c
}

/// (15) left-hand side `w = [ṗ^ref; l̇_C^ref] + [−M g; 0]` (the total contact wrench about the
/// CoM that the references demand). `g_w` = gravity vector, (0, 0, −9.81).
pub fn wrench_demand(
    p_dot_ref_w: &Vector3<f64>,
    l_dot_ref_w: &Vector3<f64>,
    mass: f64,
    g_w: &Vector3<f64>,
) -> Vector6<f64> {
    let f = p_dot_ref_w - mass * g_w;
    Vector6::new(f.x, f.y, f.z, l_dot_ref_w.x, l_dot_ref_w.y, l_dot_ref_w.z)
}

/// Normalised wrench shares `W⁻¹ = diag(α_R E6, α_L E6)`, `α_R + α_L = 1`, each in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shares {
    pub right: f64,
    pub left: f64,
}

/// Inputs of the share rules (all world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShareInputs {
    /// Right and left contact reference points (sole frames).
    pub r_right_w: Vector3<f64>,
    pub r_left_w: Vector3<f64>,
    /// The VRP indexing the lever rule (see [`vrp_index_point`]).
    pub r_vrp_index_w: Vector3<f64>,
    /// CoM velocity and `ω_X` (for the DCM generalized inverse).
    pub v_com_w: Vector3<f64>,
    pub omega_x: f64,
}

/// The VRP that indexes the lever rule: desired (paper) or reference (11).
pub fn vrp_index_point(
    index: VrpIndex,
    r_vrp_des_w: &Vector3<f64>,
    r_vrp_ref_w: &Vector3<f64>,
) -> Vector3<f64> {
    match index {
        VrpIndex::Desired => *r_vrp_des_w,
        VrpIndex::Reference => *r_vrp_ref_w,
    }
}

/// Shares of the chosen rule (double support only: in single support `C_c` is square and
/// [`distribute_single`] is exact whatever the rule).
pub fn shares(rule: DistributionRule, input: &ShareInputs) -> Shares {
    match rule {
        DistributionRule::VrpLever => {
            lever_shares(&input.r_right_w, &input.r_left_w, &input.r_vrp_index_w)
        }
        DistributionRule::Uniform => uniform_shares(),
        DistributionRule::DcmGeneralizedInverse => dcm_gi_shares(
            &input.r_right_w,
            &input.r_left_w,
            &input.v_com_w,
            input.omega_x,
        ),
    }
}

/// Horizontal foot-to-foot line `d = r_R − r_L` (ground projection) and `|d|²`.
fn foot_line(r_right_w: &Vector3<f64>, r_left_w: &Vector3<f64>) -> (Vector2<f64>, f64) {
    let d = Vector2::new(r_right_w.x - r_left_w.x, r_right_w.y - r_left_w.y);
    let dd = d.norm_squared();
    (d, dd)
}

/// Below this `|d|²` [m²] the feet are taken as coincident and the shares are 0.5 each.
const FOOT_LINE_MIN_SQ: f64 = 1e-12;

/// VRP lever rule (method.md §6, after Kajita et al. 2010): with `d = r_R − r_L` (ground
/// projections), `w_R = |dᵀ(r_vrp − r_R)|`, `w_L = |dᵀ(r_vrp − r_L)|`, the right share is
/// `w_L / (w_R + w_L)`. Normalised and clamped: `α_R = clamp(dᵀ(r_vrp − r_L) / |d|², 0, 1)`,
/// identical on the segment, 1 (0) beyond the right (left) foot, no division by zero.
pub fn lever_shares(
    r_right_w: &Vector3<f64>,
    r_left_w: &Vector3<f64>,
    r_vrp_w: &Vector3<f64>,
) -> Shares {
    let (d, dd) = foot_line(r_right_w, r_left_w);
    if dd.partial_cmp(&FOOT_LINE_MIN_SQ) != Some(core::cmp::Ordering::Greater) {
        return uniform_shares();
    }
    let rel = Vector2::new(r_vrp_w.x - r_left_w.x, r_vrp_w.y - r_left_w.y);
    let right = (d.dot(&rel) / dd).clamp(0.0, 1.0);
    if right.is_finite() {
        Shares {
            right,
            left: 1.0 - right,
        }
    } else {
        uniform_shares()
    }
}

/// Equal shares.
pub fn uniform_shares() -> Shares {
    Shares {
        right: 0.5,
        left: 0.5,
    }
}

/// Simple form of the DCM generalized inverse's ratio (Hosokawa, Nenchev, Hamano 2018; the
/// paper describes it as "the distribution ratio follows the CoM energy change", unchanged
/// while no energy is generated, larger on the side the CoM is driven toward). Our form, not
/// the published formula: with `u = d / |d|` (ground projection of `d = r_R − r_L`),
/// `s = ṙ_C · u`, the signed CoM kinetic energy along the foot line `K = ½ M s|s|` is
/// compared with `E_ref = ½ M (ω_X |d| / 2)²` (the energy that carries the LIP from the
/// mid-point to a foot): `α_R = clamp(½ (1 + K / E_ref), 0, 1)`. At rest 0.5 / 0.5.
pub fn dcm_gi_shares(
    r_right_w: &Vector3<f64>,
    r_left_w: &Vector3<f64>,
    v_com_w: &Vector3<f64>,
    omega_x: f64,
) -> Shares {
    let (d, dd) = foot_line(r_right_w, r_left_w);
    if dd.partial_cmp(&FOOT_LINE_MIN_SQ) != Some(core::cmp::Ordering::Greater) {
        return uniform_shares();
    }
    let len = dd.sqrt();
    let s = (d.x * v_com_w.x + d.y * v_com_w.y) / len;
    let v_ref = omega_x * len * 0.5;
    let right = (0.5 * (1.0 + s * s.abs() / (v_ref * v_ref))).clamp(0.0, 1.0);
    if right.is_finite() {
        Shares {
            right,
            left: 1.0 - right,
        }
    } else {
        uniform_shares()
    }
}

/// (16) single support: `C_c` is square, so `F = C_c⁻¹ w` exactly:
/// `f = w_f`, `m = w_m − (r_k − r_C) × f` (there is no null space; no internal wrench).
pub fn distribute_single(
    w: &Vector6<f64>,
    r_contact_w: &Vector3<f64>,
    r_com_w: &Vector3<f64>,
) -> Vector6<f64> {
    let f = w.fixed_rows::<3>(0).into_owned();
    let m = w.fixed_rows::<3>(3) - (r_contact_w - r_com_w).cross(&f);
    Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

/// `C_c,k F_k = [f; (r_k − r_C) × f + m]`.
fn apply_contact_map(d_k: &Vector3<f64>, f_k: &Vector6<f64>) -> Vector6<f64> {
    let f = f_k.fixed_rows::<3>(0).into_owned();
    let m = d_k.cross(&f) + f_k.fixed_rows::<3>(3);
    Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

/// `α_k C_c,kᵀ y = α_k [y_f + y_m × d_k; y_m]`.
fn apply_contact_map_t(alpha: f64, d_k: &Vector3<f64>, y: &Vector6<f64>) -> Vector6<f64> {
    let ym = y.fixed_rows::<3>(3).into_owned();
    let f = y.fixed_rows::<3>(0) + ym.cross(d_k);
    alpha * Vector6::new(f.x, f.y, f.z, ym.x, ym.y, ym.z)
}

/// (16) double support: `F^ref = C_c^(−W) w + N(C_c) F_a`, with `C^(−W) = W⁻¹ Cᵀ (C W⁻¹ Cᵀ)⁻¹`,
/// `W⁻¹ = diag(α_R E6, α_L E6)` and the matching projector `N = E − C^(−W) C`
/// (so `F = F_a + C^(−W) (w − C F_a)`). A foot with share 0 gets exactly 0 (when its part of
/// `F_a` is 0). One step of iterative refinement keeps `C F = w` to round-off.
/// `f_internal` = `F_a` (zero in the paper's runs).
pub fn distribute_double(
    w: &Vector6<f64>,
    r_right_w: &Vector3<f64>,
    r_left_w: &Vector3<f64>,
    r_com_w: &Vector3<f64>,
    shares: Shares,
    f_internal: &Vector12,
) -> Result<Vector12, StageError> {
    let d_r = r_right_w - r_com_w;
    let d_l = r_left_w - r_com_w;
    // C W⁻¹ Cᵀ = Σ α_k [[E, S_kᵀ], [S_k, S_k S_kᵀ + E]], S_k = [d_k]×.
    let mut g = Matrix6::<f64>::zeros();
    for (alpha, d) in [(shares.right, &d_r), (shares.left, &d_l)] {
        let s = skew(d);
        let mut ck_ckt = Matrix6::<f64>::identity();
        ck_ckt.fixed_view_mut::<3, 3>(3, 0).copy_from(&s);
        ck_ckt
            .fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&s.transpose());
        ck_ckt
            .fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(s * s.transpose() + Matrix3::identity()));
        g += alpha * ck_ckt;
    }
    let chol = Cholesky::new(g).ok_or(StageError::Factorization(Stage::Distribution))?;
    let fa_r = f_internal.fixed_rows::<6>(0).into_owned();
    let fa_l = f_internal.fixed_rows::<6>(6).into_owned();
    let mut f_r = fa_r;
    let mut f_l = fa_l;
    // Two passes: the solve, then one refinement on the residual w − C F.
    for _ in 0..2 {
        let resid = w - apply_contact_map(&d_r, &f_r) - apply_contact_map(&d_l, &f_l);
        let y = chol.solve(&resid);
        f_r += apply_contact_map_t(shares.right, &d_r, &y);
        f_l += apply_contact_map_t(shares.left, &d_l, &y);
    }
    let mut out = Vector12::zeros();
    out.fixed_rows_mut::<6>(0).copy_from(&f_r);
    out.fixed_rows_mut::<6>(6).copy_from(&f_l);
    if out.iter().all(|x| x.is_finite()) {
        Ok(out)
    } else {
        Err(StageError::NonFinite(Stage::Distribution))
    }
}

/// Sole rectangle relative to the sole frame [m] (HOAP-2 default: x ∈ [−0.040, 0.058],
/// y ∈ [−0.0315, 0.0315]).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoleRect {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
}

impl Default for SoleRect {
    fn default() -> Self {
        Self {
            x_min: -0.040,
            x_max: 0.058,
            y_min: -0.0315,
            y_max: 0.0315,
        }
    }
}

/// Per-foot wrench report (sole frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootCheck {
    /// Normal force `f_n` (sole z) [N]; negative = the foot would have to pull.
    pub f_normal_n: f64,
    /// `f_n < 0`.
    pub negative_normal: bool,
    /// CoP in the sole frame (x, y) [m]; `None` when `f_n ≤ 0` (undefined).
    pub cop_sole_m: Option<Vector2<f64>>,
    /// Signed distance of the CoP to the nearest edge of the sole rectangle [m]:
    /// `min(x − x_min, x_max − x, y − y_min, y_max − y)`, < 0 outside; `None` when `f_n ≤ 0`.
    pub cop_margin_m: Option<f64>,
    /// Friction usage `|f_t| / (μ f_n)` (> 1 = outside the cone); `None` when `f_n ≤ 0`.
    pub friction_usage: Option<f64>,
}

/// CoP, CoP margin and friction usage of one contact wrench `F = [f; m]` (world-aligned,
/// moment about the sole frame origin). `rot_sole_w` = sole → world rotation. With
/// `[f_s; m_s] = [Rᵀ f; Rᵀ m]`: CoP `p = (−m_s,y / f_s,z, m_s,x / f_s,z)`.
pub fn foot_check(
    f_contact_w: &Vector6<f64>,
    rot_sole_w: &Matrix3<f64>,
    sole: &SoleRect,
    mu: f64,
) -> FootCheck {
    let f_s = rot_sole_w.tr_mul(&f_contact_w.fixed_rows::<3>(0));
    let m_s = rot_sole_w.tr_mul(&f_contact_w.fixed_rows::<3>(3));
    let f_n = f_s.z;
    if f_n > 0.0 {
        let cop = Vector2::new(-m_s.y / f_n, m_s.x / f_n);
        let margin = (cop.x - sole.x_min)
            .min(sole.x_max - cop.x)
            .min(cop.y - sole.y_min)
            .min(sole.y_max - cop.y);
        let f_t = (f_s.x * f_s.x + f_s.y * f_s.y).sqrt();
        FootCheck {
            f_normal_n: f_n,
            negative_normal: false,
            cop_sole_m: Some(cop),
            cop_margin_m: Some(margin),
            friction_usage: Some(f_t / (mu * f_n)),
        }
    } else {
        FootCheck {
            f_normal_n: f_n,
            negative_normal: f_n < 0.0,
            cop_sole_m: None,
            cop_margin_m: None,
            friction_usage: None,
        }
    }
}
