//! Wrench distribution by the VRP pseudo-inverse (method.md §6; paper (15), (16)), the
//! share rules behind [`DistributionRule`], and the per-foot CoP / friction report.
//! [`distribute`] is the stage: it owns the dispatch over the rules (the QP included).
//!
//! Contact wrenches `F_k = [f_k; m_k]` act on the robot, world-aligned, moment about the
//! contact reference point `r_k` (the sole frame origin); docs/conventions.md.
use super::{skew, DistributionRule, Stage, StageError, VrpIndex};
use nalgebra::{Cholesky, Matrix3, Matrix6, SMatrix, SVector, Vector2, Vector3, Vector6};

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

/// Index of the right and left foot in the right-first arrays of this stage (the joint order,
/// and the order of [`Vector12`]).
pub const RIGHT: usize = 0;
pub const LEFT: usize = 1;

/// Which feet carry the robot this tick (the caller resolves its support once per tick).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contacts {
    Both,
    Right,
    Left,
}

impl Contacts {
    /// Single support: `(stance, swing)` indices ([`RIGHT`], [`LEFT`]); `None` in double support.
    pub fn single(self) -> Option<(usize, usize)> {
        match self {
            Contacts::Both => None,
            Contacts::Right => Some((RIGHT, LEFT)),
            Contacts::Left => Some((LEFT, RIGHT)),
        }
    }
}

/// One foot's contact geometry (world): the contact reference point (its sole frame origin)
/// and the sole → world rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactFoot {
    pub r_w: Vector3<f64>,
    pub rot_w: Matrix3<f64>,
}

/// Inputs of [`distribute`] (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistributionInput {
    /// (15) demand `w` (see [`wrench_demand`]) and the CoM it is taken about.
    pub w: Vector6<f64>,
    pub r_com_w: Vector3<f64>,
    /// The feet, right first ([`RIGHT`], [`LEFT`]), and which of them carry the robot.
    pub feet: [ContactFoot; 2],
    pub contacts: Contacts,
    /// The VRP indexing the lever rule (see [`vrp_index_point`]).
    pub r_vrp_index_w: Vector3<f64>,
    /// CoM velocity and `ω_X` (for the DCM generalized inverse).
    pub v_com_w: Vector3<f64>,
    pub omega_x: f64,
}

/// Output of the distribution stage: the contact wrenches (16), world-aligned at the sole
/// frames (zero for a swing foot), the shares, and each foot's CoP / friction report; all
/// right first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrenches {
    pub f_w: [Vector6<f64>; 2],
    /// Double-support shares (1/0 in single support; `f_z,R / Σ f_z` for the QP rule).
    pub shares: Shares,
    pub check: [FootCheck; 2],
}

impl Default for Wrenches {
    /// No wrench, equal shares.
    fn default() -> Self {
        Self {
            f_w: [Vector6::zeros(); 2],
            shares: uniform_shares(),
            check: [FootCheck::default(); 2],
        }
    }
}

/// The distribution stage (method.md §6): the contact wrenches of `rule`, then each foot's
/// [`foot_check`] against `sole` and `mu`. Single support is exact whatever the rule
/// ([`distribute_single`]); in double support the rule picks the shares of
/// [`distribute_double`], or, for [`DistributionRule::Qp`], solves [`distribute_qp`] (comparison
/// only: iterative and allocating, unlike every other rule).
pub fn distribute(
    rule: DistributionRule,
    x: &DistributionInput,
    sole: &SoleRect,
    mu: f64,
) -> Result<Wrenches, StageError> {
    let mut f_w = [Vector6::zeros(); 2];
    let shares = match x.contacts.single() {
        Some((stance, _)) => {
            f_w[stance] = distribute_single(&x.w, &x.feet[stance].r_w, &x.r_com_w);
            let mut one = [0.0; 2];
            one[stance] = 1.0;
            Shares {
                right: one[RIGHT],
                left: one[LEFT],
            }
        }
        None => {
            let (f, shares) = distribute_double_support(rule, x, sole, mu)?;
            f_w = [
                f.fixed_rows::<6>(0).into_owned(),
                f.fixed_rows::<6>(6).into_owned(),
            ];
            shares
        }
    };
    let check = [
        foot_check(&f_w[RIGHT], &x.feet[RIGHT].rot_w, sole, mu),
        foot_check(&f_w[LEFT], &x.feet[LEFT].rot_w, sole, mu),
    ];
    Ok(Wrenches { f_w, shares, check })
}

/// [`distribute`] with, in double support, each foot taken at `offset_sole` (a point in its
/// sole frame) instead of its sole frame origin (`control.gains.ds_com_offset`; not in the
/// paper): the lever rule and (16) see the feet at `r_k + R_k offset_sole`, and the wrenches
/// are moved back to the sole frames (`m_k += (p_k − r_k) × f_k`) before the foot checks, so
/// `C_c F = w` holds as with [`distribute`]. With `offset_sole` the plan's constant CoM offset
/// (the stance VRP's place on its sole), a desired VRP on the line between the two stance VRPs
/// gets each foot's CoP at its own stance VRP, where (16) at the sole frames gives both feet
/// the offset's component across the foot line (for G1's 0.2 m steps 15 mm of its 25 mm
/// half-width: docs/mujoco.md "G1's long steps"). Single support and the QP rule (whose
/// constraints are about the sole frames) are [`distribute`]'s.
pub fn distribute_offset(
    rule: DistributionRule,
    x: &DistributionInput,
    offset_sole: &Vector3<f64>,
    sole: &SoleRect,
    mu: f64,
) -> Result<Wrenches, StageError> {
    if x.contacts != Contacts::Both || rule == DistributionRule::Qp {
        return distribute(rule, x, sole, mu);
    }
    let p_w = x.feet.map(|f| f.r_w + f.rot_w * offset_sole);
    let mut shifted = *x;
    for (foot, p) in shifted.feet.iter_mut().zip(p_w.iter()) {
        foot.r_w = *p;
    }
    let mut out = distribute(rule, &shifted, sole, mu)?;
    for k in [RIGHT, LEFT] {
        let f = out.f_w[k].fixed_rows::<3>(0).into_owned();
        let m = out.f_w[k].fixed_rows::<3>(3) + (p_w[k] - x.feet[k].r_w).cross(&f);
        out.f_w[k].fixed_rows_mut::<3>(3).copy_from(&m);
        out.check[k] = foot_check(&out.f_w[k], &x.feet[k].rot_w, sole, mu);
    }
    Ok(out)
}

/// Double support by `rule`: the one dispatch over [`DistributionRule`].
fn distribute_double_support(
    rule: DistributionRule,
    x: &DistributionInput,
    sole: &SoleRect,
    mu: f64,
) -> Result<(Vector12, Shares), StageError> {
    let [right, left] = &x.feet;
    let shares = match rule {
        DistributionRule::VrpLever => lever_shares(&right.r_w, &left.r_w, &x.r_vrp_index_w),
        DistributionRule::Uniform => uniform_shares(),
        DistributionRule::DcmGeneralizedInverse => {
            dcm_gi_shares(&right.r_w, &left.r_w, &x.v_com_w, x.omega_x)
        }
        DistributionRule::Qp => {
            let f = distribute_qp(&x.w, right, left, &x.r_com_w, sole, mu)?;
            return Ok((f, qp_shares(f[2], f[8])));
        }
    };
    let f = distribute_double(
        &x.w,
        &right.r_w,
        &left.r_w,
        &x.r_com_w,
        shares,
        &Vector12::zeros(),
    )?;
    Ok((f, shares))
}

/// Shares of a QP split, from the normal forces (world z ≈ sole normal): `f_z,R / Σ f_z`.
fn qp_shares(fz_right: f64, fz_left: f64) -> Shares {
    let sum = fz_right + fz_left;
    let right = if sum > 0.0 {
        (fz_right / sum).clamp(0.0, 1.0)
    } else {
        0.5
    };
    Shares {
        right,
        left: 1.0 - right,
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

/// The sole rectangle (its values: the robot description's `[[contacts]]`).
pub use crate::contact::SoleRect;

/// Per-foot wrench report (sole frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// Moment-to-force scale ℓ of the QP cost `|f|² + |m|²/ℓ²` [m] (a sole half-length).
pub const QP_MOMENT_SCALE_M: f64 = 0.05;
/// The QP keeps each CoP this far inside the sole rectangle [m].
pub const QP_COP_INSET_M: f64 = 0.005;

/// Comparison rule, NOT for the real-time tick (allocates, iterates: clarabel's interior-point
/// method, ≤ 50 iterations). Double support, `F = [F_R; F_L]` world-aligned at the sole frames:
///
/// min `½ Σ_k (|f_k|² + |m_k|² / ℓ²)` s.t. `C_c F = w` (15, exact, so the base rows of the
/// dynamics stay consistent), per foot in sole coordinates `‖(f_x, f_y)‖ ≤ μ f_z` (second-order
/// cone) and the CoP `(−m_y/f_z, m_x/f_z)` inside the sole rectangle shrunk by
/// [`QP_COP_INSET_M`]. `f_z ≥ 0` follows from the cone. Unlike the VRP rule, the minimum-norm
/// split has no reason to unload the foot about to lift. Error when the solver does not
/// report a solution (infeasible demand or no convergence).
#[cfg(feature = "qp")]
pub fn distribute_qp(
    w: &Vector6<f64>,
    right: &ContactFoot,
    left: &ContactFoot,
    r_com_w: &Vector3<f64>,
    sole: &SoleRect,
    mu: f64,
) -> Result<Vector12, StageError> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
        SupportedConeT, ZeroConeT,
    };
    let err = StageError::Factorization(Stage::Distribution);
    let inv_l2 = 1.0 / (QP_MOMENT_SCALE_M * QP_MOMENT_SCALE_M);
    let mut p_rows = vec![[0.0f64; 12]; 12];
    for (i, row) in p_rows.iter_mut().enumerate() {
        row[i] = if i % 6 < 3 { 1.0 } else { inv_l2 };
    }
    let q = vec![0.0; 12];
    let (a_rows, b) = qp_constraints(w, right, left, r_com_w, sole, mu);
    let p_mat = CscMatrix::from(&p_rows);
    let a_mat = CscMatrix::from(&a_rows);
    let cones: [SupportedConeT<f64>; 4] = [
        ZeroConeT(6),
        NonnegativeConeT(8),
        SecondOrderConeT(3),
        SecondOrderConeT(3),
    ];
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 50,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings).map_err(|_| err)?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        _ => return Err(err),
    }
    let x = &solver.solution.x;
    if x.len() != 12 || !x.iter().all(|v| v.is_finite()) {
        return Err(StageError::NonFinite(Stage::Distribution));
    }
    Ok(Vector12::from_iterator(x.iter().copied()))
}

/// The constraint rows `A x + s = b` of [`distribute_qp`] in clarabel's cone order: the six
/// equalities (15), the eight CoP bounds (right, then left), the two friction cones.
#[cfg(feature = "qp")]
fn qp_constraints(
    w: &Vector6<f64>,
    right: &ContactFoot,
    left: &ContactFoot,
    r_com_w: &Vector3<f64>,
    sole: &SoleRect,
    mu: f64,
) -> (Vec<[f64; 12]>, Vec<f64>) {
    let mut a_rows: Vec<[f64; 12]> = Vec::with_capacity(6 + 10 + 6);
    let mut b: Vec<f64> = Vec::with_capacity(22);
    // (15) equality rows: C_c F = w.
    let c = contact_map_double(&right.r_w, &left.r_w, r_com_w);
    for i in 0..6 {
        let mut row = [0.0; 12];
        for (j, x) in row.iter_mut().enumerate() {
            *x = c[(i, j)];
        }
        a_rows.push(row);
        b.push(w[i]);
    }
    // A sole-frame functional (a_f · f_s + a_m · m_s) as a world row at column offset `o`.
    let world_row = |rot: &Matrix3<f64>, o: usize, a_f: Vector3<f64>, a_m: Vector3<f64>| {
        let (rf, rm) = (rot * a_f, rot * a_m);
        let mut row = [0.0; 12];
        for k in 0..3 {
            row[o + k] = rf[k];
            row[o + 3 + k] = rm[k];
        }
        row
    };
    let x_min = sole.x_min + QP_COP_INSET_M;
    let x_max = sole.x_max - QP_COP_INSET_M;
    let y_min = sole.y_min + QP_COP_INSET_M;
    let y_max = sole.y_max - QP_COP_INSET_M;
    let z = Vector3::zeros();
    for (o, foot) in [(0, right), (6, left)] {
        let rot = &foot.rot_w;
        // CoP bounds, A x ≤ 0.
        for (a_f, a_m) in [
            (Vector3::new(0.0, 0.0, x_min), Vector3::new(0.0, 1.0, 0.0)),
            (Vector3::new(0.0, 0.0, -x_max), Vector3::new(0.0, -1.0, 0.0)),
            (Vector3::new(0.0, 0.0, y_min), Vector3::new(-1.0, 0.0, 0.0)),
            (Vector3::new(0.0, 0.0, -y_max), Vector3::new(1.0, 0.0, 0.0)),
        ] {
            a_rows.push(world_row(rot, o, a_f, a_m));
            b.push(0.0);
        }
    }
    for (o, foot) in [(0, right), (6, left)] {
        // Friction cone: s = (μ f_z, f_x, f_y)_sole = −A x ∈ SOC(3).
        for a_f in [
            Vector3::new(0.0, 0.0, -mu),
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(0.0, -1.0, 0.0),
        ] {
            a_rows.push(world_row(&foot.rot_w, o, a_f, z));
            b.push(0.0);
        }
    }
    (a_rows, b)
}

/// Without the `qp` feature (no clarabel): the QP rule is unavailable and every call is an
/// error status (the daemon refuses `control.distribution = "qp"` at config time).
#[cfg(not(feature = "qp"))]
pub fn distribute_qp(
    _w: &Vector6<f64>,
    _right: &ContactFoot,
    _left: &ContactFoot,
    _r_com_w: &Vector3<f64>,
    _sole: &SoleRect,
    _mu: f64,
) -> Result<Vector12, StageError> {
    Err(StageError::Factorization(Stage::Distribution))
}

#[cfg(all(test, feature = "qp"))]
mod qp_tests {
    use super::*;

    /// The QP split meets (15) exactly, keeps both CoPs inside the inset sole and both
    /// wrenches inside the friction cone; with a demand mirror-symmetric about the feet it
    /// splits the normal force equally (an independent check: the symmetric minimum-norm split).
    #[test]
    fn qp_meets_the_demand_inside_the_cones() {
        let r_r = Vector3::new(0.0, -0.039, 0.0);
        let r_l = Vector3::new(0.0, 0.039, 0.0);
        let r_c = Vector3::new(0.01, 0.0, 0.24);
        let rot = Matrix3::identity();
        let sole = crate::robot::RobotDescription::hoap2()
            .and_then(|r| r.foot_contact())
            .unwrap()
            .sole;
        let g = Vector3::new(0.0, 0.0, -9.81);
        let w = wrench_demand(&Vector3::new(1.0, 0.0, 0.0), &Vector3::zeros(), 6.24, &g);
        let f = distribute_qp(
            &w,
            &ContactFoot {
                r_w: r_r,
                rot_w: rot,
            },
            &ContactFoot {
                r_w: r_l,
                rot_w: rot,
            },
            &r_c,
            &sole,
            1.0,
        )
        .unwrap();
        let resid = contact_map_double(&r_r, &r_l, &r_c) * f - w;
        assert!(resid.norm() < 1e-6, "{resid}");
        assert!((f[2] - f[8]).abs() < 1e-4 * f[2], "{f}");
        for k in [0, 6] {
            let fk = f.fixed_rows::<6>(k).into_owned();
            let c = foot_check(&fk, &rot, &sole, 1.0);
            assert!(c.cop_margin_m.unwrap() >= QP_COP_INSET_M - 1e-6, "{c:?}");
            assert!(c.friction_usage.unwrap() <= 1.0 + 1e-6);
        }
        // A demand outside the support (CoP far beyond the toes) is refused, not clipped.
        let w_bad = wrench_demand(&Vector3::zeros(), &Vector3::new(0.0, 20.0, 0.0), 6.24, &g);
        assert!(distribute_qp(
            &w_bad,
            &ContactFoot {
                r_w: r_r,
                rot_w: rot
            },
            &ContactFoot {
                r_w: r_l,
                rot_w: rot
            },
            &r_c,
            &sole,
            1.0
        )
        .is_err());
    }
}
