//! Centroidal coordinates: the `T` transform by blocks, `M_M = T⁻ᵀ M T⁻¹` block diagonal in the
//! translation, its blocks equal to `M E`, `I_C`, `H_C`, and `A_M q̇_M` = centroidal momentum.
use dcmwalk::model::{Hoap2Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{self, Hoap2Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::{Matrix3, SMatrix, SVector};

const NJ: usize = HOAP2_NJ;
const NV: usize = HOAP2_NV;

fn setup(seed: u64) -> (Hoap2Model, Hoap2Data, RobotState<NJ>) {
    let m = Hoap2Model::from_urdf_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf"),
    )
    .unwrap();
    let d = Hoap2Data::new(&m);
    let mut x = seed;
    let mut u = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let s = RobotState {
        r_base_w: DVec3::new(0.1, -0.2, 0.3),
        quat_base_w: DQuat::from_axis_angle(
            DVec3::new(1.0, 2.0, -0.5).normalize(),
            0.5 + 2.0 * u(),
        ),
        theta: SVector::from_fn(|k, _| m.lower[k] + (m.upper[k] - m.lower[k]) * u()),
        v_base_w: DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5),
        omega_base_w: DVec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0),
        theta_dot: SVector::from_fn(|_, _| 6.0 * u() - 3.0),
    };
    (m, d, s)
}

fn dense_t(d: &Hoap2Data) -> SMatrix<f64, NV, NV> {
    let mut jc = SMatrix::<f64, 3, NV>::zeros();
    let mut t = SMatrix::<f64, NV, NV>::identity();
    let m = Hoap2Model::from_urdf_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf"),
    )
    .unwrap();
    rbd::com_jacobian(&m, d, &mut jc);
    t.fixed_rows_mut::<3>(0).copy_from(&jc);
    t
}

#[test]
fn t_transform_and_centroidal_mass_matrix() {
    for seed in 1..6 {
        let (m, mut d, s) = setup(seed);
        rbd::kinematics(&m, &mut d, &s);
        rbd::crba(&m, &mut d);
        rbd::com(&m, &mut d);
        rbd::centroidal(&m, &mut d);
        let t = dense_t(&d);
        let qd = s.qd::<NV>();
        // T by blocks = dense T built from the CoM Jacobian; T⁻¹ T = E.
        let qd_m = rbd::t_mul(&d, &qd);
        assert!((qd_m - t * qd).amax() < 1e-13);
        assert!(
            (qd_m.fixed_rows::<3>(0) - nalgebra::Vector3::from(d.v_com_w.to_array())).amax()
                < 1e-13
        );
        assert!((rbd::t_inv_mul(&d, &qd_m) - qd).amax() < 1e-13);
        // M_M by blocks = dense T⁻ᵀ M T⁻¹.
        let mut mm = SMatrix::<f64, NV, NV>::zeros();
        rbd::mass_matrix_centroidal(&d, &mut mm);
        let t_inv = t.try_inverse().unwrap();
        let dense = t_inv.transpose() * d.mass_matrix * t_inv;
        assert!((mm - dense).amax() < 1e-12, "{}", (mm - dense).amax());
        // Block diagonal in the translation: [[M E, 0, 0], [0, I_C, H_C], [0, H_Cᵀ, M_θ]].
        let mass = m.total_mass();
        assert!((mm.fixed_view::<3, 3>(0, 0) - Matrix3::identity() * mass).amax() < 1e-12);
        assert!(
            mm.fixed_view::<3, 23>(0, 3).amax() < 1e-12,
            "translation not decoupled"
        );
        assert!(
            mm.fixed_view::<23, 3>(3, 0).amax() < 1e-12,
            "translation not decoupled"
        );
        let cen = &d.centroidal;
        assert!((mm.fixed_view::<3, 3>(3, 3) - cen.i_c).amax() < 1e-12);
        assert!((mm.fixed_view::<3, NJ>(3, 6) - cen.h_c).amax() < 1e-12);
        let m_theta = d.mass_matrix.fixed_view::<NJ, NJ>(6, 6)
            - cen.j_com_theta.transpose() * cen.j_com_theta * mass;
        assert!((mm.fixed_view::<NJ, NJ>(6, 6) - m_theta).amax() < 1e-12);
        // A_M q̇_M = [M v_C; l_C]; the A_M rows are the first six rows of M_M.
        let h = cen.a_m * qd_m;
        assert!(
            (h.fixed_rows::<3>(0) - nalgebra::Vector3::from((d.v_com_w * mass).to_array())).amax()
                < 1e-12
        );
        assert!((h.fixed_rows::<3>(3) - cen.l_c).amax() < 1e-12);
        assert!((cen.a_m - mm.fixed_rows::<6>(0)).amax() < 1e-12);
        // r_CB and J_Cθ consistent with the CoM.
        assert!(
            (cen.r_cb_w - nalgebra::Vector3::from((d.r_com_w - s.r_base_w).to_array())).amax()
                < 1e-15
        );
        assert!((cen.j_com_theta - t.fixed_view::<3, NJ>(0, 6)).amax() < 1e-15);
        // Ĵ = J T⁻¹ by blocks; Ĵ q̇_M = J qd; J̇̂ q̇_M = J̇ qd − J[:, 0..3] a_C0 (conventions.md).
        let f = m.frame_id("l_sole").unwrap();
        let mut j = SMatrix::<f64, 6, NV>::zeros();
        let mut jh = SMatrix::<f64, 6, NV>::zeros();
        rbd::frame_jacobian(&m, &d, f, &mut j);
        rbd::jacobian_centroidal(&d, &j, &mut jh);
        assert!((jh - j * t_inv).amax() < 1e-13);
        assert!((jh * qd_m - j * qd).amax() < 1e-13);
        // I_C symmetric positive definite.
        assert!((cen.i_c - cen.i_c.transpose()).amax() < 1e-15);
        assert!(cen.i_c.cholesky().is_some());
    }
}
