//! Analytic identities between the algorithms (independent of Pinocchio): `rnea − nle = M qdd`,
//! `nle = g` at zero velocity, `rnea(F) = rnea − Σ Jᵀ F`, `J_com qd = v_com`, kinetic energy from
//! `M` equals the sum over bodies, and the base rows of `g` are the weight.
use dcmwalk::model::{Hoap2Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{self, Hoap2Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};

const NV: usize = HOAP2_NV;

#[test]
fn identities_between_algorithms() {
    let m = Hoap2Model::from_urdf_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf"),
    )
    .unwrap();
    let mut d = Hoap2Data::new(&m);
    let s = RobotState::<HOAP2_NJ> {
        r_base_w: DVec3::new(0.3, -0.1, 0.25),
        quat_base_w: DQuat::from_axis_angle(DVec3::new(0.2, 1.0, 0.4).normalize(), 1.9),
        theta: SVector::from_fn(|k, _| 0.6 * (0.7 * k as f64).sin()),
        v_base_w: DVec3::new(0.3, -0.2, 0.1),
        omega_base_w: DVec3::new(-0.8, 0.5, 1.2),
        theta_dot: SVector::from_fn(|k, _| 2.0 * (1.3 * k as f64).cos()),
    };
    let qd = s.qd::<NV>();
    let qdd = SVector::<f64, NV>::from_fn(|k, _| 3.0 * (0.9 * k as f64 + 0.2).sin());
    rbd::kinematics(&m, &mut d, &s);
    rbd::crba(&m, &mut d);
    let tau = *rbd::rnea(&m, &mut d, &qdd, &[]);
    let nle = *rbd::nonlinear_effects(&m, &mut d);
    assert!((tau - nle - d.mass_matrix * qdd).amax() < 1e-12);
    // External wrenches through the Jacobians.
    let f = [
        m.frame_id("r_sole").unwrap(),
        m.frame_id("l_hand_ee").unwrap(),
    ];
    let w = [
        SVector::<f64, 6>::new(3.0, -2.0, 40.0, 0.5, -0.3, 0.1),
        SVector::<f64, 6>::new(-1.0, 2.0, 0.5, 0.0, 0.2, -0.1),
    ];
    let mut jt_f = SVector::<f64, NV>::zeros();
    let mut j = SMatrix::<f64, 6, NV>::zeros();
    for (fi, wi) in f.iter().zip(&w) {
        rbd::frame_jacobian(&m, &d, *fi, &mut j);
        jt_f += j.transpose() * wi;
    }
    let tau_f = *rbd::rnea(&m, &mut d, &qdd, &[(f[0], w[0]), (f[1], w[1])]);
    assert!((tau_f - (tau - jt_f)).amax() < 1e-12);
    // The tick's RNEA on centroidal's bias wrenches (superposition) = the general RNEA; before
    // `centroidal` (after a new kinematics) it falls back to it.
    rbd::centroidal(&m, &mut d);
    let tau_c = *rbd::rnea_after_centroidal(&m, &mut d, &qdd, &[(f[0], w[0]), (f[1], w[1])]);
    assert!(tau_f.amax() > 1.0 && (tau_c - tau_f).amax() < 1e-12 * tau_f.amax());
    rbd::kinematics(&m, &mut d, &s);
    let tau_k = *rbd::rnea_after_centroidal(&m, &mut d, &qdd, &[(f[0], w[0]), (f[1], w[1])]);
    assert_eq!(tau_k, tau_f);
    rbd::crba(&m, &mut d);
    // Frame velocity = J qd.
    rbd::frame_jacobian(&m, &d, f[1], &mut j);
    assert!((j * qd - rbd::frame_velocity(&m, &d, f[1])).amax() < 1e-13);
    // Kinetic energy ½ qdᵀ M qd = Σ ½ (m |v_c|² + ωᵀ I ω).
    let ke_m = 0.5 * qd.dot(&(d.mass_matrix * qd));
    let mut ke = 0.0;
    let mut add = |mass: f64, b: &rbd::BodyState| {
        let vc = b.v_w + b.omega_w.cross(b.c_w - b.r_w);
        ke += 0.5 * (mass * vc.length_squared() + b.omega_w.dot(b.inertia_w * b.omega_w));
    };
    add(m.base.mass, &d.base);
    for k in 0..HOAP2_NJ {
        add(m.bodies[k].inertia.mass, &d.bodies[k]);
    }
    assert!((ke - ke_m).abs() < 1e-12 * ke.max(1.0), "{ke} vs {ke_m}");
    // CoM velocity from its Jacobian.
    rbd::com(&m, &mut d);
    let mut jc = SMatrix::<f64, 3, NV>::zeros();
    rbd::com_jacobian(&m, &d, &mut jc);
    let v = jc * qd;
    assert!((DVec3::new(v[0], v[1], v[2]) - d.v_com_w).length() < 1e-13);
    // Gravity: base force rows = the weight; nle at zero velocity = g.
    let g = *rbd::gravity(&m, &mut d);
    assert!(
        (g[2] - 9.81 * m.total_mass()).abs() < 1e-12 && g[0].abs() < 1e-15 && g[1].abs() < 1e-15
    );
    let still = RobotState {
        v_base_w: DVec3::ZERO,
        omega_base_w: DVec3::ZERO,
        theta_dot: SVector::zeros(),
        ..s
    };
    rbd::kinematics(&m, &mut d, &still);
    let nle0 = *rbd::nonlinear_effects(&m, &mut d);
    assert!((nle0 - g).amax() < 1e-12);
}

/// `placements` = `kinematics` at zero velocity: the same poses, zero velocities and biases, so
/// the position-only algorithms (CRBA, frame Jacobians, gravity) give the same results after
/// either; the quasi-velocity sole Jacobian written directly equals `J T⁻¹` formed from `J`.
#[test]
fn placements_are_kinematics_at_zero_velocity() {
    let m = Hoap2Model::from_urdf_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf"),
    )
    .unwrap();
    let (mut d, mut p) = (Hoap2Data::new(&m), Hoap2Data::new(&m));
    let s = RobotState::<HOAP2_NJ> {
        r_base_w: DVec3::new(-0.2, 0.4, 0.22),
        quat_base_w: DQuat::from_axis_angle(DVec3::new(0.5, -0.3, 1.0).normalize(), 0.8),
        theta: SVector::from_fn(|k, _| 0.5 * (1.1 * k as f64).cos()),
        v_base_w: DVec3::new(0.1, 0.2, -0.3),
        omega_base_w: DVec3::new(0.4, -0.9, 0.2),
        theta_dot: SVector::from_fn(|k, _| 1.5 * (0.8 * k as f64).sin()),
    };
    rbd::kinematics(&m, &mut d, &s);
    rbd::placements(&m, &mut p, &s);
    for (a, b) in d.bodies.iter().zip(p.bodies.iter()) {
        assert_eq!(
            (a.r_w, a.rot_w, a.axis_w, a.c_w),
            (b.r_w, b.rot_w, b.axis_w, b.c_w)
        );
        assert_eq!(a.inertia_w, b.inertia_w);
        assert_eq!((b.v_w, b.omega_w), (DVec3::ZERO, DVec3::ZERO));
        assert_eq!((b.a_bias_w, b.alpha_bias_w), (DVec3::ZERO, DVec3::ZERO));
    }
    assert_eq!(p.qd, SVector::<f64, NV>::zeros());
    assert!(d.qd.norm() > 1.0);
    rbd::crba(&m, &mut d);
    rbd::crba(&m, &mut p);
    assert_eq!(d.mass_matrix, p.mass_matrix);
    assert_eq!(*rbd::gravity(&m, &mut d), *rbd::gravity(&m, &mut p));
    let f = m.frame_id("l_sole").unwrap();
    let (mut jd, mut jp) = (
        SMatrix::<f64, 6, NV>::zeros(),
        SMatrix::<f64, 6, NV>::zeros(),
    );
    rbd::frame_jacobian(&m, &d, f, &mut jd);
    rbd::frame_jacobian(&m, &p, f, &mut jp);
    assert_eq!(jd, jp);
    // At zero velocity NLE is gravity.
    assert!((*rbd::nonlinear_effects(&m, &mut p) - p.g).amax() < 1e-12);
    // Ĵ written directly = J T⁻¹ by the block maps.
    rbd::centroidal(&m, &mut d);
    let mut j_hat = SMatrix::<f64, 6, NV>::zeros();
    rbd::frame_jacobian_centroidal(&m, &d, f, &mut j_hat);
    let mut j_ref = SMatrix::<f64, 6, NV>::zeros();
    rbd::jacobian_centroidal(&d, &jd, &mut j_ref);
    assert!((j_hat - j_ref).amax() < 1e-15, "{}", (j_hat - j_ref).amax());
    assert!(
        j_hat.fixed_view::<3, 8>(3, 6 + 12).amax() == 0.0,
        "no arm columns"
    );
    // The one-placement form gives the four separate results.
    let mut j_one = SMatrix::<f64, 6, NV>::zeros();
    let one = rbd::frame_centroidal(&m, &d, f, &mut j_one);
    let (pos, rot) = rbd::frame_placement(&m, &d, f);
    let vel = rbd::frame_velocity(&m, &d, f);
    let bias = rbd::frame_bias_centroidal(&d, &rbd::frame_bias_acceleration(&m, &d, f));
    assert_eq!((j_one, one.r_w, one.rot_w), (j_hat, pos, rot));
    let v6 = SVector::<f64, 6>::new(
        one.v_w.x,
        one.v_w.y,
        one.v_w.z,
        one.omega_w.x,
        one.omega_w.y,
        one.omega_w.z,
    );
    assert!((v6 - vel).amax() < 1e-15 && (one.jdot_qd_hat - bias).amax() < 1e-15);
}
