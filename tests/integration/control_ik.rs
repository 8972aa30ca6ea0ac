//! Damped pseudo-inverse vs an SVD oracle, the T⁻¹ block maps vs a dense T, and the
//! prioritized IK's priority preservation (method.md §1, §7).

use crate::control_common::{max_abs, Lcg};
use dcmwalk::control::ik::{
    joint_damping_accel, joint_mask, IkDoubleSupport, IkSingleSupport, Task1, Task2,
};
use dcmwalk::control::{Stage, StageError};
use dcmwalk::geom::skew;
use dcmwalk::linalg::{DampedPinv, DEFAULT_DAMPING};
use dcmwalk::rbd::quasi::{
    bias_to_quasi, jacobian_to_quasi, qdd_quasi_from_usual, qdd_usual_from_quasi, quasi_from_usual,
    usual_from_quasi,
};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3, Vector6};

const NJ: usize = 20;
const NV: usize = 26;
/// The damped joints of these tests: the last 8 (HOAP-2's arms in its URDF order).
const ARM_JOINTS: core::ops::Range<usize> = 12..20;

fn to_d<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn to_dv<const R: usize>(v: &SVector<f64, R>) -> DVector<f64> {
    DVector::from_column_slice(v.as_slice())
}

fn check_pinv_vs_svd<const R: usize>(seed: u64) {
    let mut rng = Lcg(seed);
    let a: SMatrix<f64, R, NV> = rng.mat();
    let b: SVector<f64, R> = rng.vec();
    let v: SVector<f64, NV> = rng.vec();
    let mut p = DampedPinv::<R, NV>::new();
    p.factor(&a, DEFAULT_DAMPING).unwrap();
    let pinv = to_d(&a).svd(true, true).pseudo_inverse(1e-14).unwrap();
    let x_ref = &pinv * to_dv(&b);
    let x = p.solve(&b);
    let err = (to_dv(&x) - &x_ref).amax();
    assert!(err < 1e-11 * x_ref.amax(), "R={R}: solve err {err}");
    let n_ref = to_dv(&v) - &pinv * (to_d(&a) * to_dv(&v));
    let n = p.project(&v);
    let err = (to_dv(&n) - &n_ref).amax();
    assert!(err < 1e-11, "R={R}: projector err {err}");
    // A N v = 0 and N idempotent.
    assert!(max_abs(&(a * n)) < 1e-12, "A N v = {}", max_abs(&(a * n)));
    assert!(max_abs(&(p.project(&n) - n)) < 1e-12);
    // project_columns_mut = project on each column.
    let mut m: SMatrix<f64, NV, 6> = rng.mat();
    let c2 = p.project(&m.column(2).into_owned());
    p.project_columns_mut(&mut m);
    assert!(max_abs(&(m.column(2) - c2)) < 1e-15);
}

#[test]
fn pinv_matches_svd_full_row_rank() {
    check_pinv_vs_svd::<6>(1);
    check_pinv_vs_svd::<12>(2);
    check_pinv_vs_svd::<18>(3);
    check_pinv_vs_svd::<26>(4);
}

#[test]
fn pinv_rank_deficient_is_damped_and_bounded() {
    let mut rng = Lcg(7);
    let mut a: SMatrix<f64, 12, NV> = rng.mat();
    // rows 10, 11 = combinations of rows 0, 1: rank 10.
    let r10 = a.row(0) + 2.0 * a.row(1);
    let r11 = a.row(0) - a.row(1);
    a.set_row(10, &r10);
    a.set_row(11, &r11);
    let b: SVector<f64, 12> = rng.vec();
    let lambda = 1e-3;
    let mut p = DampedPinv::<12, NV>::new();
    p.factor(&a, lambda).unwrap();
    let x = p.solve(&b);
    // Oracle: x = V diag(σ / (σ² + λ²)) Uᵀ b from the SVD.
    let svd = to_d(&a).svd(true, true);
    let (u, vt, s) = (svd.u.unwrap(), svd.v_t.unwrap(), svd.singular_values);
    let utb = u.transpose() * to_dv(&b);
    let scaled = DVector::from_fn(s.len(), |i, _| {
        s[i] / (s[i] * s[i] + lambda * lambda) * utb[i]
    });
    let x_ref = vt.transpose() * scaled;
    let err = (to_dv(&x) - &x_ref).amax();
    assert!(err < 1e-8 * x_ref.amax(), "damped err {err}");
    assert!(x.norm() <= b.norm() / (2.0 * lambda));
    assert!(
        p.pivot_ratio() < 1e-6,
        "rank deficiency visible in the pivots"
    );
}

/// Dense `T` (NV×NV) from its blocks, built independently of the library maps.
fn dense_t(r_cb: &Vector3<f64>, j_ct: &SMatrix<f64, 3, NJ>) -> DMatrix<f64> {
    let mut t = DMatrix::<f64>::identity(NV, NV);
    t.view_mut((0, 3), (3, 3)).copy_from(&(-skew(r_cb)));
    t.view_mut((0, 6), (3, NJ)).copy_from(j_ct);
    t
}

#[test]
fn quasi_jacobian_matches_dense_t_inverse() {
    let mut rng = Lcg(11);
    let r_cb = 0.1 * rng.vec3();
    let j_ct: SMatrix<f64, 3, NJ> = 0.2 * rng.mat::<3, NJ>();
    let t = dense_t(&r_cb, &j_ct);
    let t_inv = t.clone().try_inverse().unwrap();
    let j: SMatrix<f64, 6, NV> = rng.mat();
    let j_hat = jacobian_to_quasi(&j, &r_cb, &j_ct);
    let err = (to_d(&j_hat) - to_d(&j) * &t_inv).amax();
    assert!(err < 1e-14, "Ĵ vs J T⁻¹: {err}");
    // Bias: frame acceleration J qdd + J̇qd = Ĵ qdd_m + J̇̂ qd_m for qdd = T⁻¹(qdd_m − [a;0;0]).
    let jdot_qd: Vector6<f64> = rng.vec();
    let a_c0 = rng.vec3();
    let qdd_m: SVector<f64, NV> = rng.vec();
    let qdd = qdd_usual_from_quasi(&qdd_m, &r_cb, &j_ct, &a_c0);
    let lhs = j * qdd + jdot_qd;
    let rhs = j_hat * qdd_m + bias_to_quasi(&jdot_qd, &j, &a_c0);
    assert!(max_abs(&(lhs - rhs)) < 1e-13);
}

#[test]
fn coordinate_maps_match_dense_t_and_invert() {
    let mut rng = Lcg(12);
    let r_cb = 0.1 * rng.vec3();
    let j_ct: SMatrix<f64, 3, NJ> = 0.2 * rng.mat::<3, NJ>();
    let t = dense_t(&r_cb, &j_ct);
    let x: SVector<f64, NV> = rng.vec();
    let err = (to_dv(&quasi_from_usual(&x, &r_cb, &j_ct)) - &t * to_dv(&x)).amax();
    assert!(err < 1e-15, "T x: {err}");
    let t_inv = t.clone().try_inverse().unwrap();
    let err = (to_dv(&usual_from_quasi(&x, &r_cb, &j_ct)) - &t_inv * to_dv(&x)).amax();
    assert!(err < 1e-14, "T⁻¹ x: {err}");
    let a_c0 = rng.vec3();
    let qdd_m = qdd_quasi_from_usual(&x, &r_cb, &j_ct, &a_c0);
    let mut expected = &t * to_dv(&x);
    for i in 0..3 {
        expected[i] += a_c0[i];
    }
    assert!((to_dv(&qdd_m) - expected).amax() < 1e-14);
    let back = qdd_usual_from_quasi(&qdd_m, &r_cb, &j_ct, &a_c0);
    assert!(max_abs(&(back - x)) < 1e-14);
}

/// A_M with the paper's structure `[[M E, 0, 0], [0, I_C, H_C]]` (random SPD I_C).
fn structured_a_m(rng: &mut Lcg) -> SMatrix<f64, 6, NV> {
    let mut a = SMatrix::<f64, 6, NV>::zeros();
    a.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(7.0 * Matrix3::identity()));
    let b: Matrix3<f64> = rng.mat();
    a.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(0.05 * (b * b.transpose() + Matrix3::identity())));
    a.fixed_view_mut::<3, NJ>(3, 6)
        .copy_from(&(0.01 * rng.mat::<3, NJ>()));
    a
}

/// Independent oracle of task 1 (18): `A₁ = [A_M; Ĵ_c]`, `b₁ = [L̇_ref − [0; c_m]; −J̇̂_c qd_m]`,
/// stacked densely (R1 = 6 + 6 NC rows).
fn stacked_task1<const R1: usize, const NC: usize>(
    a_m: &SMatrix<f64, 6, NV>,
    c_m: &Vector3<f64>,
    l_dot_ref: &Vector6<f64>,
    jc: &[SMatrix<f64, 6, NV>; NC],
    jc_b: &[Vector6<f64>; NC],
) -> (SMatrix<f64, R1, NV>, SVector<f64, R1>) {
    let mut a1 = SMatrix::<f64, R1, NV>::zeros();
    let mut b1 = SVector::<f64, R1>::zeros();
    a1.fixed_view_mut::<6, NV>(0, 0).copy_from(a_m);
    b1.fixed_rows_mut::<6>(0).copy_from(l_dot_ref);
    for i in 0..3 {
        b1[3 + i] -= c_m[i];
    }
    for k in 0..NC {
        a1.fixed_view_mut::<6, NV>(6 + 6 * k, 0).copy_from(&jc[k]);
        b1.fixed_rows_mut::<6>(6 + 6 * k).copy_from(&(-jc_b[k]));
    }
    (a1, b1)
}

/// A random single-support problem: task 1 (`A_M` with its structure, one dense contact) and
/// a dense swing task.
struct SingleSupportCase {
    a_m: SMatrix<f64, 6, NV>,
    c_m: Vector3<f64>,
    l_dot_ref: Vector6<f64>,
    jc: [SMatrix<f64, 6, NV>; 1],
    jc_b: [Vector6<f64>; 1],
    jm: SMatrix<f64, 6, NV>,
    jm_b: Vector6<f64>,
    v_ref: Vector6<f64>,
}

impl SingleSupportCase {
    fn random(rng: &mut Lcg) -> Self {
        let a_m = structured_a_m(rng);
        let c_m = rng.vec3();
        let l_dot_ref = 10.0 * rng.vec::<6>();
        let (jc, jc_b) = ([rng.mat::<6, NV>()], [rng.vec::<6>()]);
        let jm = rng.mat();
        let (jm_b, v_ref) = (rng.vec(), rng.vec());
        Self {
            a_m,
            c_m,
            l_dot_ref,
            jc,
            jc_b,
            jm,
            jm_b,
            v_ref,
        }
    }

    fn t1(&self) -> Task1<'_, 1, NV> {
        Task1 {
            a_m: &self.a_m,
            c_m: &self.c_m,
            l_dot_ref: &self.l_dot_ref,
            j_contact_hat: self.jc.each_ref(),
            jdot_qd_contact_hat: &self.jc_b,
            contact_angular_end: &[NV; 1],
        }
    }

    fn t2(&self) -> Task2<'_, NV> {
        Task2 {
            j_hat: &self.jm,
            jdot_qd_hat: &self.jm_b,
            v_dot_ref: &self.v_ref,
            angular_end: NV,
        }
    }

    /// The stacked `A₁`, `b₁` of task 1 (independent of the IK).
    fn stacked(&self) -> (SMatrix<f64, 12, NV>, SVector<f64, 12>) {
        stacked_task1::<12, 1>(&self.a_m, &self.c_m, &self.l_dot_ref, &self.jc, &self.jc_b)
    }
}

#[test]
fn single_support_priorities_hold() {
    let mut rng = Lcg(21);
    let case = SingleSupportCase::random(&mut rng);
    let (jm, jm_b, v_ref) = (case.jm, case.jm_b, case.v_ref);
    let theta_dot: SVector<f64, NJ> = rng.vec();
    let theta: SVector<f64, NJ> = rng.vec();
    let mask = joint_mask::<NJ>(ARM_JOINTS);
    let qdd_dh = joint_damping_accel::<NJ, NV>(&theta_dot, &theta, &theta, &mask, 100.0, 0.0);
    assert_eq!(qdd_dh[6 + 12], -100.0 * theta_dot[12]);
    assert_eq!(qdd_dh[6 + 11], 0.0);
    assert_eq!(qdd_dh.fixed_rows::<6>(0).norm(), 0.0);

    let (t1, t2) = (case.t1(), case.t2());
    let mut ik = IkSingleSupport::<NV>::new();
    let qdd = ik.solve(&t1, Some(&t2), &qdd_dh, DEFAULT_DAMPING).unwrap();
    let (a1, b1) = case.stacked();
    let res_full = a1 * qdd - b1;
    let mut ik1 = IkSingleSupport::<NV>::new();
    ik1.solve_task1(&t1, DEFAULT_DAMPING).unwrap();
    let res_1 = a1 * ik1.qdd_1 - b1;
    assert!(max_abs(&res_1) < 1e-9, "task 1 met: {}", max_abs(&res_1));
    assert!(
        max_abs(&(res_full - res_1)) < 1e-9,
        "task-1 residual changed by tasks 2, 3: {}",
        max_abs(&(res_full - res_1))
    );
    // Task 2 met exactly (feasible: 12 + 6 ≤ 26, random full rank).
    let res_2 = jm * qdd - (v_ref - jm_b);
    assert!(max_abs(&res_2) < 1e-9, "task 2: {}", max_abs(&res_2));
    // The textbook order (J̄_m formed and factored, projectors applied one by one) gives the
    // same q̈ and its three parts.
    let [q1, q2, q3] = ik1
        .solve_explicit(&t1, Some(&t2), &qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    let diff = max_abs(&(q1 + q2 + q3 - qdd));
    assert!(diff < 1e-12 * qdd.norm(), "stacked vs explicit: {diff}");
    // Task 3 does not disturb task 2 and is non-trivial.
    assert!(max_abs(&(jm * q3)) < 1e-9);
    assert!(q3.norm() > 1e-3);
    // Task 3 is the projection of q̈_DH: it decreases the distance to q̈_DH only along the
    // null spaces, so q̈_DH − q̈_3 is orthogonal to q̈_3 (projector is orthogonal, symmetric).
    let cross = (qdd_dh - q3).dot(&q3);
    assert!(cross.abs() < 1e-9 * qdd_dh.norm_squared(), "{cross}");
    // The same for the stacked solve's task-3 part: q̈(q̈_DH) − q̈(0).
    let q3_stacked = qdd
        - ik.solve(&t1, Some(&t2), &SVector::zeros(), DEFAULT_DAMPING)
            .unwrap();
    assert!(max_abs(&(jm * q3_stacked)) < 1e-9);
    assert!(max_abs(&(a1 * q3_stacked)) < 1e-9);
    assert!(max_abs(&(q3_stacked - q3)) < 1e-12 * qdd.norm());
}

/// A singular swing Jacobian (two equal rows): the damping bounds the solution, the stacked
/// solve gives the textbook order's result, and a NaN is a status, not a panic.
#[test]
fn singular_swing_task_is_a_status_or_damped() {
    let mut case = SingleSupportCase::random(&mut Lcg(23));
    let row = case.jm.row(0).into_owned();
    case.jm.row_mut(1).copy_from(&row);
    let (jm, jm_b, v_ref) = (case.jm, case.jm_b, case.v_ref);
    let (t1, t2) = (case.t1(), case.t2());
    let qdd_dh = SVector::<f64, NV>::zeros();
    let mut ik = IkSingleSupport::<NV>::new();
    // λ = 1e-3: the singular direction is damped (‖J̄⁺ b‖ ≤ ‖b‖ / 2λ), as in the textbook order.
    let lambda = 1e-3;
    let qdd = ik.solve(&t1, Some(&t2), &qdd_dh, lambda).unwrap();
    let [q1, q2, q3] = IkSingleSupport::<NV>::new()
        .solve_explicit(&t1, Some(&t2), &qdd_dh, lambda)
        .unwrap();
    let b2 = v_ref - jm_b - jm * q1;
    assert!((qdd - q1).norm() <= 1.01 * b2.norm() / (2.0 * lambda));
    // Along the singular direction the two orders differ by their damping (N² vs N: both
    // O(λ²)); task 1's residual stays that of the textbook order.
    let (a1, b1) = case.stacked();
    let (res, res_x) = (
        max_abs(&(a1 * qdd - b1)),
        max_abs(&(a1 * (q1 + q2 + q3) - b1)),
    );
    assert!(
        res <= 1.01 * res_x + 1e-12,
        "task 1: stacked {res}, textbook {res_x}"
    );
    let rel = (qdd.norm() - (q1 + q2 + q3).norm()).abs() / qdd.norm();
    assert!(rel < 1e-3, "‖q̈‖ stacked vs textbook: relative {rel}");
    // A NaN in the swing Jacobian: the error of task 2's factorization, no panic.
    let mut jm_nan = jm;
    jm_nan[(2, 7)] = f64::NAN;
    let t2 = Task2 {
        j_hat: &jm_nan,
        ..t2
    };
    assert_eq!(
        ik.solve(&t1, Some(&t2), &qdd_dh, 1e-8),
        Err(StageError::Factorization(Stage::IkTask2))
    );
}

#[test]
fn double_support_priorities_hold() {
    let mut rng = Lcg(22);
    let a_m = structured_a_m(&mut rng);
    let c_m = rng.vec3();
    let l_dot_ref: Vector6<f64> = 10.0 * rng.vec::<6>();
    let jc = [rng.mat::<6, NV>(), rng.mat::<6, NV>()];
    let jc_b = [rng.vec::<6>(), rng.vec::<6>()];
    let qdd_dh: SVector<f64, NV> = {
        let mut v: SVector<f64, NV> = rng.vec();
        v.fixed_rows_mut::<6>(0).fill(0.0);
        v
    };
    let t1 = Task1 {
        a_m: &a_m,
        c_m: &c_m,
        l_dot_ref: &l_dot_ref,
        j_contact_hat: jc.each_ref(),
        jdot_qd_contact_hat: &jc_b,
        contact_angular_end: &[NV; 2],
    };
    let mut ik = IkDoubleSupport::<NV>::new();
    let qdd = ik.solve(&t1, None, &qdd_dh, DEFAULT_DAMPING).unwrap();
    let (a1, b1) = stacked_task1::<18, 2>(&a_m, &c_m, &l_dot_ref, &jc, &jc_b);
    ik.solve_task1(&t1, DEFAULT_DAMPING).unwrap();
    let res_1 = a1 * ik.qdd_1 - b1;
    let res_full = a1 * qdd - b1;
    assert!(max_abs(&res_1) < 1e-9);
    assert!(max_abs(&(res_full - res_1)) < 1e-9);
    let q3 = qdd - ik.qdd_1;
    assert!(q3.norm() > 1e-3);
    // q̈_1 is the minimum-norm solution: orthogonal to the null space of A₁.
    assert!(ik.qdd_1.dot(&q3).abs() < 1e-9 * ik.qdd_1.norm() * q3.norm());
    // The textbook order agrees (no swing task: q̈_2 = 0).
    let [q1, q2, q3x] = ik
        .solve_explicit(&t1, None, &qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    assert_eq!(q2.norm(), 0.0);
    assert!(max_abs(&(q1 + q3x - qdd)) < 1e-12 * qdd.norm());
}

/// Contact and swing Jacobians with a leg chain's structure: angular rows `[0, E, J_ω]` with
/// `J_ω` on the joint columns `6..end` only.
fn chain_jacobian(rng: &mut Lcg, end: usize) -> SMatrix<f64, 6, NV> {
    let mut j: SMatrix<f64, 6, NV> = rng.mat();
    j.fixed_view_mut::<3, 3>(3, 0).fill(0.0);
    j.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&Matrix3::identity());
    for c in end..NV {
        j.fixed_view_mut::<3, 1>(3, c).fill(0.0);
    }
    j
}

/// The leg-chain extents skip zeros only: the same q̈ (all three tasks) as the dense rows, in
/// single support (either stance) and double support; an extent outside the block is an error.
#[test]
fn leg_chain_extents_give_the_dense_solution() {
    let mut rng = Lcg(24);
    let a_m = structured_a_m(&mut rng);
    let c_m = rng.vec3();
    let l_dot_ref: Vector6<f64> = 10.0 * rng.vec::<6>();
    let (end_r, end_l) = (12, 18);
    let jc = [
        chain_jacobian(&mut rng, end_r),
        chain_jacobian(&mut rng, end_l),
    ];
    let jc_b = [rng.vec::<6>(), rng.vec::<6>()];
    let v_ref: Vector6<f64> = rng.vec();
    let qdd_dh = SVector::<f64, NV>::from_fn(|i, _| if i >= 18 { 1.0 + i as f64 } else { 0.0 });
    for (st, sw) in [(0, 1), (1, 0)] {
        let ends = [end_r, end_l];
        let solve = |dense: bool| {
            let t1 = Task1::<1, NV> {
                a_m: &a_m,
                c_m: &c_m,
                l_dot_ref: &l_dot_ref,
                j_contact_hat: [&jc[st]],
                jdot_qd_contact_hat: core::array::from_ref(&jc_b[st]),
                contact_angular_end: &[if dense { NV } else { ends[st] }],
            };
            let t2 = Task2 {
                j_hat: &jc[sw],
                jdot_qd_hat: &jc_b[sw],
                v_dot_ref: &v_ref,
                angular_end: if dense { NV } else { ends[sw] },
            };
            let mut ik = IkSingleSupport::<NV>::new();
            if !dense {
                ik.set_damped_columns(18, NV);
            }
            ik.solve(&t1, Some(&t2), &qdd_dh, DEFAULT_DAMPING).unwrap()
        };
        let (d, s) = (solve(true), solve(false));
        assert!(d.norm() > 1.0);
        assert!(
            max_abs(&(d - s)) < 1e-12 * d.norm(),
            "stance {st}: {}",
            max_abs(&(d - s))
        );
    }
    let solve2 = |ends: [usize; 2]| {
        let t1 = Task1 {
            a_m: &a_m,
            c_m: &c_m,
            l_dot_ref: &l_dot_ref,
            j_contact_hat: jc.each_ref(),
            jdot_qd_contact_hat: &jc_b,
            contact_angular_end: &ends,
        };
        IkDoubleSupport::<NV>::new().solve(&t1, None, &qdd_dh, DEFAULT_DAMPING)
    };
    let (d, s) = (solve2([NV, NV]).unwrap(), solve2([end_r, end_l]).unwrap());
    assert!(max_abs(&(d - s)) < 1e-12 * d.norm());
    // An extent inside the v_C columns or beyond NV is refused (a status, no panic), for a
    // contact and for the swing foot.
    assert!(solve2([3, NV]).is_err());
    assert!(solve2([NV + 1, NV]).is_err());
    for e in [0, 3, NV + 1] {
        let t1 = Task1::<1, NV> {
            a_m: &a_m,
            c_m: &c_m,
            l_dot_ref: &l_dot_ref,
            j_contact_hat: [&jc[0]],
            jdot_qd_contact_hat: core::array::from_ref(&jc_b[0]),
            contact_angular_end: &[end_r],
        };
        let t2 = Task2 {
            j_hat: &jc[1],
            jdot_qd_hat: &jc_b[1],
            v_dot_ref: &v_ref,
            angular_end: e,
        };
        let r = IkSingleSupport::<NV>::new().solve(&t1, Some(&t2), &qdd_dh, DEFAULT_DAMPING);
        assert_eq!(
            r,
            Err(StageError::Factorization(Stage::IkTask2)),
            "swing end {e}"
        );
    }
}

/// The stages agree on the centroidal dynamics: with `q̈` from the IK (task 1) and `F` from the
/// distribution (15)–(16), `M r̈_C = Σ f_k + M g` and `l̇_C = A_M,ω q̈ + c_m = Σ (r_k − r_C) × f_k + m_k`.
#[test]
fn ik_and_distribution_agree_on_centroidal_dynamics() {
    use dcmwalk::control::distribution::{
        distribute_double, lever_shares, wrench_demand, Vector12,
    };
    use dcmwalk::control::ik::momentum_rate_ref;
    let mut rng = Lcg(23);
    let mass = 7.0;
    let g_w = Vector3::new(0.0, 0.0, -9.81);
    let mut a_m = structured_a_m(&mut rng);
    a_m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(mass * Matrix3::identity()));
    let c_m = rng.vec3();
    let (p_dot, l_dot) = (10.0 * rng.vec3(), rng.vec3());
    let l_dot_ref = momentum_rate_ref(&p_dot, &l_dot);
    let jc = [rng.mat::<6, NV>(), rng.mat::<6, NV>()];
    let jc_b = [rng.vec::<6>(), rng.vec::<6>()];
    let t1 = Task1 {
        a_m: &a_m,
        c_m: &c_m,
        l_dot_ref: &l_dot_ref,
        j_contact_hat: jc.each_ref(),
        jdot_qd_contact_hat: &jc_b,
        contact_angular_end: &[NV; 2],
    };
    let mut ik = IkDoubleSupport::<NV>::new();
    let qdd = ik
        .solve(&t1, None, &SVector::zeros(), DEFAULT_DAMPING)
        .unwrap();
    let r_c = Vector3::new(0.01, 0.0, 0.24);
    let (r_r, r_l) = (Vector3::new(0.0, -0.04, 0.0), Vector3::new(0.0, 0.04, 0.0));
    let w = wrench_demand(&p_dot, &l_dot, mass, &g_w);
    let sh = lever_shares(&r_r, &r_l, &(r_c + 0.3 * (r_r - r_c)));
    let f = distribute_double(&w, &r_r, &r_l, &r_c, sh, &Vector12::zeros()).unwrap();
    let (f_r, f_l) = (f.fixed_rows::<3>(0), f.fixed_rows::<3>(6));
    let lin = mass * qdd.fixed_rows::<3>(0) - (f_r + f_l + mass * g_w);
    assert!(lin.norm() < 1e-9, "linear: {lin}");
    let l_motion = (a_m * qdd).fixed_rows::<3>(3) + c_m;
    let l_contact = (r_r - r_c).cross(&f_r.into_owned())
        + f.fixed_rows::<3>(3)
        + (r_l - r_c).cross(&f_l.into_owned())
        + f.fixed_rows::<3>(9);
    assert!((l_motion - l_contact).norm() < 1e-9);
}
