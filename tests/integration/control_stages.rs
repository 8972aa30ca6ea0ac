//! DCM, angular, distribution and torque stages against analytic identities and independent
//! oracles (a dense KKT solve for the weighted pseudo-inverse).

use crate::control_common::{max_abs, Lcg};
use dcmwalk::control::angular::{
    angular_stage, rotation_error, rotation_vector, AngularInput, BaseOrientationRef,
};
use dcmwalk::control::dcm::{dcm, dcm_stage, omega_x, DcmInput};
use dcmwalk::control::distribution::{
    contact_map, contact_map_double, distribute, distribute_double, distribute_single, foot_check,
    lever_shares, uniform_shares, vrp_index_point, wrench_demand, ContactFoot, Contacts,
    DistributionInput, Shares, Vector12,
};
use dcmwalk::control::ik::{end_link_accel_ref, EndLinkDesired};
use dcmwalk::control::torque::{split_torques, subtract_contact_forces};
use dcmwalk::control::{DistributionRule, Gains, VrpIndex};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SVector, Vector3, Vector6};

const G_W: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// HOAP-2's sole rectangle (its description's `[[contacts]]`).
fn hoap2_sole() -> dcmwalk::contact::SoleRect {
    dcmwalk::robot::RobotDescription::hoap2()
        .and_then(|r| r.foot_contact())
        .unwrap()
        .sole
}
const MASS: f64 = 7.0;
const Z_BAR: f64 = 0.24;

/// DCM stage inputs for the robot of mass [`MASS`].
fn dcm_in(
    omega_x: f64,
    k_x: f64,
    r_com_w: &Vector3<f64>,
    v_com_w: &Vector3<f64>,
    r_dcm_des_w: &Vector3<f64>,
    v_dcm_des_w: &Vector3<f64>,
) -> DcmInput {
    DcmInput {
        mass: MASS,
        omega_x,
        k_x,
        r_com_w: *r_com_w,
        v_com_w: *v_com_w,
        r_dcm_des_w: *r_dcm_des_w,
        v_dcm_des_w: *v_dcm_des_w,
    }
}

fn ang_in(
    i_c: &Matrix3<f64>,
    i_c_dot: &Matrix3<f64>,
    rot_base_w: &Matrix3<f64>,
    omega_base_w: &Vector3<f64>,
) -> AngularInput {
    AngularInput {
        i_c: *i_c,
        i_c_dot: *i_c_dot,
        rot_base_w: *rot_base_w,
        omega_base_w: *omega_base_w,
    }
}

#[test]
fn dcm_at_rest_over_the_vrp_gives_zero_momentum_rate() {
    let w = omega_x(9.81, Z_BAR);
    let r_c = Vector3::new(0.013, -0.004, Z_BAR);
    let out = dcm_stage(&dcm_in(
        w,
        300.0,
        &r_c,
        &Vector3::zeros(),
        &r_c,
        &Vector3::zeros(),
    ))
    .unwrap();
    assert_eq!(out.r_dcm_w, r_c);
    assert_eq!(out.r_vrp_ref_w, r_c);
    assert!(out.p_dot_ref_w.norm() < 1e-15);
    // The total contact force then balances gravity exactly, with no moment about the CoM.
    let wd = wrench_demand(&out.p_dot_ref_w, &Vector3::zeros(), MASS, &G_W);
    assert!((wd - Vector6::new(0.0, 0.0, MASS * 9.81, 0.0, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn dcm_on_plan_reproduces_desired_vrp_and_feedback_sign() {
    let w = omega_x(9.81, Z_BAR);
    let mut rng = Lcg(31);
    let r_c = rng.vec3();
    let v_c = rng.vec3();
    let r_x = dcm(&r_c, &v_c, w);
    // Plan consistent with the LIP: ṙ_X^des = ω (r_X^des − r_vrp^des), robot on the plan.
    let r_vrp_des = rng.vec3();
    let v_x_des = w * (r_x - r_vrp_des);
    let out = dcm_stage(&dcm_in(w, 300.0, &r_c, &v_c, &r_x, &v_x_des)).unwrap();
    assert!((out.r_vrp_ref_w - r_vrp_des).norm() < 1e-12);
    // Then ṗ^ref is the LIP's (3) at the desired VRP.
    let p_dot = MASS * w * w * (r_c - r_vrp_des);
    assert!((out.p_dot_ref_w - p_dot).norm() < 1e-9);
    // DCM behind the plan in +x: the reference VRP moves back, the force pushes forward.
    let ahead = r_x + Vector3::new(0.001, 0.0, 0.0);
    let out2 = dcm_stage(&dcm_in(w, 300.0, &r_c, &v_c, &ahead, &v_x_des)).unwrap();
    let dv = out2.r_vrp_ref_w - out.r_vrp_ref_w;
    assert!((dv.x + 300.0 * 0.001 / w).abs() < 1e-12 && dv.y.abs() < 1e-15);
    assert!(out2.p_dot_ref_w.x > out.p_dot_ref_w.x);
    assert!(dcm_stage(&dcm_in(0.0, 1.0, &r_c, &v_c, &r_x, &v_x_des)).is_err());
}

#[test]
fn rotation_error_matches_axis_angle() {
    let mut rng = Lcg(32);
    for &angle in &[1e-9, 0.3, 2.5, 3.1] {
        let axis = rng.vec3().normalize();
        let r = rng.rotation(3.0);
        let delta = *Rotation3::from_scaled_axis(axis * angle).matrix();
        let r_des = delta * r;
        let e = rotation_error(&r_des, &r);
        assert!(
            (e - axis * angle).norm() < 1e-9 * angle.max(1.0),
            "{angle}: {e}"
        );
    }
    assert_eq!(rotation_vector(&Matrix3::identity()), Vector3::zeros());
}

#[test]
fn angular_stage_equilibrium_and_gains() {
    let mut rng = Lcg(33);
    let b: Matrix3<f64> = rng.mat();
    let i_c = 0.05 * (b * b.transpose() + Matrix3::identity());
    let i_c_dot: Matrix3<f64> = 0.01 * rng.mat::<3, 3>();
    let r = rng.rotation(1.0);
    let out = angular_stage(
        50.0,
        300.0,
        &BaseOrientationRef::hold(r),
        &ang_in(&i_c, &i_c_dot, &r, &Vector3::zeros()),
    );
    assert_eq!(out.l_dot_ref_w, Vector3::zeros());
    // Small tilt δ about x, angular velocity ω: ω̇_ref = −K_ωB ω + K_OB δ e_x (14);
    // l̇_ref = I_C ω̇_ref + İ_C ω (13).
    let d = 0.01;
    let r_b = *Rotation3::from_scaled_axis(Vector3::new(-d, 0.0, 0.0)).matrix() * r;
    let omega = rng.vec3();
    let out = angular_stage(
        50.0,
        300.0,
        &BaseOrientationRef::hold(r),
        &ang_in(&i_c, &i_c_dot, &r_b, &omega),
    );
    let wd = -50.0 * omega + 300.0 * Vector3::new(d, 0.0, 0.0);
    assert!((out.omegad_base_ref_w - wd).norm() < 1e-12);
    assert!((out.l_dot_ref_w - (i_c * wd + i_c_dot * omega)).norm() < 1e-12);
}

#[test]
fn end_link_pd_is_21() {
    let mut rng = Lcg(34);
    let g = Gains::default();
    let rot = rng.rotation(1.0);
    let des = EndLinkDesired {
        r_w: rng.vec3(),
        rot_w: *Rotation3::from_scaled_axis(Vector3::new(0.0, 0.0, 0.02)).matrix() * rot,
        v_w: rng.vec3(),
        omega_w: rng.vec3(),
        a_w: rng.vec3(),
        alpha_w: rng.vec3(),
    };
    let (r, v, w) = (rng.vec3(), rng.vec3(), rng.vec3());
    let out: Vector6<f64> = end_link_accel_ref(&des, &r, &rot, &v, &w, &g);
    let lin = des.a_w + 500.0 * (des.v_w - v) + 3000.0 * (des.r_w - r);
    let ang =
        des.alpha_w + 500.0 * (des.omega_w - w) + 3000.0 * Vector3::<f64>::new(0.0, 0.0, 0.02);
    assert!((out.fixed_rows::<3>(0) - lin).norm() < 1e-9);
    assert!((out.fixed_rows::<3>(3) - ang).norm() < 1e-9);
}

fn feet() -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(0.02, -0.04, 0.0),
        Vector3::new(-0.01, 0.05, 0.0),
    )
}

#[test]
fn contact_map_reproduces_wrench_single_and_double() {
    let mut rng = Lcg(41);
    for trial in 0..20 {
        let r_c = Vector3::new(0.0, 0.0, 0.25) + 0.05 * rng.vec3();
        let w: Vector6<f64> = 50.0 * rng.vec::<6>();
        // Single support: C_c F = w.
        let r_k = 0.1 * rng.vec3();
        let f = distribute_single(&w, &r_k, &r_c);
        let res = contact_map(&r_k, &r_c) * f - w;
        assert!(max_abs(&res) <= 1e-12, "single: {}", max_abs(&res));
        // Double support, shares incl. the end points, random internal wrench.
        let (r_r, r_l) = (0.1 * rng.vec3(), 0.1 * rng.vec3());
        let a = match trial {
            0 => 0.0,
            1 => 1.0,
            _ => 0.5 + 0.5 * rng.next_f64(),
        };
        let s = Shares {
            right: a,
            left: 1.0 - a,
        };
        let f_a: Vector12 = 10.0 * rng.vec::<12>();
        let f = distribute_double(&w, &r_r, &r_l, &r_c, s, &f_a).unwrap();
        let res = contact_map_double(&r_r, &r_l, &r_c) * f - w;
        assert!(max_abs(&res) <= 1e-12, "double: {}", max_abs(&res));
    }
}

#[test]
fn weighted_pinv_matches_kkt_oracle() {
    let mut rng = Lcg(42);
    let r_c = Vector3::new(0.01, 0.0, 0.25);
    let (r_r, r_l) = feet();
    let w: Vector6<f64> = 50.0 * rng.vec::<6>();
    let s = Shares {
        right: 0.3,
        left: 0.7,
    };
    let f = distribute_double(&w, &r_r, &r_l, &r_c, s, &Vector12::zeros()).unwrap();
    // min Fᵀ W F s.t. C F = w: [[2W, Cᵀ], [C, 0]] [F; μ] = [0; w], W = diag(E6/α_R, E6/α_L).
    let c = contact_map_double(&r_r, &r_l, &r_c);
    let mut kkt = DMatrix::<f64>::zeros(18, 18);
    for i in 0..12 {
        kkt[(i, i)] = 2.0 / if i < 6 { s.right } else { s.left };
    }
    kkt.view_mut((12, 0), (6, 12)).copy_from(&c);
    kkt.view_mut((0, 12), (12, 6)).copy_from(&c.transpose());
    let mut rhs = DVector::<f64>::zeros(18);
    rhs.rows_mut(12, 6).copy_from(&w);
    let sol = kkt.lu().solve(&rhs).unwrap();
    let err = (DVector::from_column_slice(f.as_slice()) - sol.rows(0, 12)).amax();
    assert!(err < 1e-10, "vs KKT: {err}");
    // The internal wrench only moves F inside the null space of C.
    let f_a: Vector12 = 10.0 * rng.vec::<12>();
    let f2 = distribute_double(&w, &r_r, &r_l, &r_c, s, &f_a).unwrap();
    assert!(max_abs(&(c * (f2 - f))) < 1e-12);
    assert!((f2 - f).norm() > 1.0);
}

/// ṗ^ref of (10) with the VRP at `s` along the foot segment (from the left foot), z̄ above it.
fn demand_at(s: f64, r_c: &Vector3<f64>) -> (Vector6<f64>, Vector3<f64>) {
    let (r_r, r_l) = feet();
    let r_vrp = r_l + s * (r_r - r_l) + Vector3::new(0.0, 0.0, Z_BAR);
    let w = omega_x(9.81, Z_BAR);
    let p_dot = MASS * w * w * (r_c - r_vrp);
    (wrench_demand(&p_dot, &Vector3::zeros(), MASS, &G_W), r_vrp)
}

#[test]
fn lever_rule_on_segment_has_zero_ankle_moments() {
    let (r_r, r_l) = feet();
    let r_c = Vector3::new(0.015, 0.01, 0.243);
    for &s in &[0.0, 0.2, 0.5, 0.77, 1.0] {
        let (w, r_vrp) = demand_at(s, &r_c);
        let sh = lever_shares(&r_r, &r_l, &r_vrp);
        // The paper's unnormalised weights: right share = w_L / (w_R + w_L).
        let d = (r_r - r_l).xy();
        let w_r = d.dot(&(r_vrp - r_r).xy()).abs();
        let w_l = d.dot(&(r_vrp - r_l).xy()).abs();
        assert!((sh.right - w_l / (w_r + w_l)).abs() < 1e-12);
        assert!((sh.right + sh.left - 1.0).abs() < 1e-15);
        let f = distribute_double(&w, &r_r, &r_l, &r_c, sh, &Vector12::zeros()).unwrap();
        let m_r = f.fixed_rows::<3>(3).norm();
        let m_l = f.fixed_rows::<3>(9).norm();
        assert!(m_r < 1e-10 && m_l < 1e-10, "s={s}: moments {m_r} {m_l}");
        let f_tot = w.fixed_rows::<3>(0);
        assert!((f.fixed_rows::<3>(0) - s * f_tot).norm() < 1e-9);
    }
}

#[test]
fn lifting_foot_wrench_vanishes_and_clamps() {
    let (r_r, r_l) = feet();
    let r_c = Vector3::new(0.0, 0.02, 0.243);
    let mut last = f64::INFINITY;
    for &s in &[0.2, 0.1, 0.05, 0.01, 0.001, 0.0] {
        let (w, r_vrp) = demand_at(s, &r_c);
        let sh = lever_shares(&r_r, &r_l, &r_vrp);
        let f = distribute_double(&w, &r_r, &r_l, &r_c, sh, &Vector12::zeros()).unwrap();
        let fr = f.fixed_rows::<6>(0).norm();
        assert!(
            fr < last,
            "right wrench must shrink as the VRP reaches the left foot"
        );
        last = fr;
    }
    assert_eq!(last, 0.0, "exactly zero with the VRP over the left foot");
    // Outside the segment: clamped to the nearer foot, single-support wrench exactly.
    for (s, right) in [(-0.3, 0.0), (1.4, 1.0)] {
        let (w, r_vrp) = demand_at(s, &r_c);
        let sh = lever_shares(&r_r, &r_l, &r_vrp);
        assert_eq!(sh.right, right);
        let f = distribute_double(&w, &r_r, &r_l, &r_c, sh, &Vector12::zeros()).unwrap();
        let (loaded, other, r_k) = if right == 1.0 {
            (f.fixed_rows::<6>(0), f.fixed_rows::<6>(6), r_r)
        } else {
            (f.fixed_rows::<6>(6), f.fixed_rows::<6>(0), r_l)
        };
        assert_eq!(other.norm(), 0.0);
        assert!((loaded - distribute_single(&w, &r_k, &r_c)).norm() < 1e-10);
    }
    // Coincident feet: no division by zero.
    let sh = lever_shares(&r_r, &r_r, &Vector3::zeros());
    assert_eq!(sh, uniform_shares());
}

/// Double-support input of [`distribute`] with a gravity-only demand at the CoM `r_c`.
fn dist_input(
    r_r: Vector3<f64>,
    r_l: Vector3<f64>,
    r_vrp_index_w: Vector3<f64>,
) -> DistributionInput {
    let r_c = Vector3::new(0.0, 0.0, Z_BAR);
    let foot = |r_w| ContactFoot {
        r_w,
        rot_w: Matrix3::identity(),
    };
    DistributionInput {
        w: wrench_demand(&Vector3::zeros(), &Vector3::zeros(), MASS, &G_W),
        r_com_w: r_c,
        feet: [foot(r_r), foot(r_l)],
        contacts: Contacts::Both,
        r_vrp_index_w,
        v_com_w: Vector3::zeros(),
        omega_x: omega_x(9.81, Z_BAR),
    }
}

#[test]
fn share_rules_behind_one_interface() {
    let (r_r, r_l) = feet();
    let w = omega_x(9.81, Z_BAR);
    let vrp_des = r_l + 0.25 * (r_r - r_l);
    let vrp_ref = r_l + 0.75 * (r_r - r_l);
    let sole = hoap2_sole();
    let shares = |rule, inp: &DistributionInput| distribute(rule, inp, &sole, 1.0).unwrap().shares;
    let mut inp = dist_input(
        r_r,
        r_l,
        vrp_index_point(VrpIndex::Desired, &vrp_des, &vrp_ref),
    );
    let lever = shares(DistributionRule::VrpLever, &inp);
    assert!((lever.right - 0.25).abs() < 1e-12);
    // The wrenches are those of `distribute_double` with the rule's shares.
    let out = distribute(DistributionRule::VrpLever, &inp, &sole, 1.0).unwrap();
    let f = distribute_double(&inp.w, &r_r, &r_l, &inp.r_com_w, lever, &Vector12::zeros()).unwrap();
    assert_eq!(out.f_w[0], f.fixed_rows::<6>(0).into_owned());
    assert_eq!(out.f_w[1], f.fixed_rows::<6>(6).into_owned());
    inp.r_vrp_index_w = vrp_index_point(VrpIndex::Reference, &vrp_des, &vrp_ref);
    assert!((shares(DistributionRule::VrpLever, &inp).right - 0.75).abs() < 1e-12);
    assert_eq!(shares(DistributionRule::Uniform, &inp), uniform_shares());
    // DCM-GI simple form: 0.5 at rest, more to the foot the CoM moves toward, clamped.
    assert_eq!(
        shares(DistributionRule::DcmGeneralizedInverse, &inp).right,
        0.5
    );
    let u = (r_r - r_l).normalize();
    inp.v_com_w = 0.05 * u;
    let s = shares(DistributionRule::DcmGeneralizedInverse, &inp);
    let v_ref = w * (r_r - r_l).xy().norm() / 2.0;
    assert!((s.right - 0.5 * (1.0 + 0.05 * 0.05 / (v_ref * v_ref))).abs() < 1e-12);
    inp.v_com_w = -10.0 * u;
    assert_eq!(
        shares(DistributionRule::DcmGeneralizedInverse, &inp).right,
        0.0
    );
    // The QP rule reports the split of its normal forces; it meets the demand (15).
    let qp = distribute(DistributionRule::Qp, &inp, &sole, 1.0).unwrap();
    let fz = (qp.f_w[0][2], qp.f_w[1][2]);
    assert!((qp.shares.right - fz.0 / (fz.0 + fz.1)).abs() < 1e-12);
    assert!((fz.0 + fz.1 - MASS * 9.81).abs() < 1e-6);
    // Single support: the stance foot carries the exact wrench whatever the rule.
    for (contacts, k, other) in [(Contacts::Right, 0, 1), (Contacts::Left, 1, 0)] {
        for rule in [DistributionRule::Uniform, DistributionRule::Qp] {
            let x = DistributionInput { contacts, ..inp };
            let out = distribute(rule, &x, &sole, 1.0).unwrap();
            let exact = distribute_single(&x.w, &x.feet[k].r_w, &x.r_com_w);
            assert_eq!(out.f_w[k], exact);
            assert_eq!(out.f_w[other], Vector6::zeros());
            assert_eq!(out.check[other].cop_margin_m, None);
            assert_eq!(
                if k == 0 {
                    out.shares.right
                } else {
                    out.shares.left
                },
                1.0
            );
        }
    }
}

#[test]
fn foot_check_cop_margin_friction() {
    let sole = hoap2_sole();
    // Sole yawed by 90°: sole x = world y. CoP at sole (0.01, −0.02).
    let rot =
        *Rotation3::from_scaled_axis(Vector3::new(0.0, 0.0, core::f64::consts::FRAC_PI_2)).matrix();
    let p_s = Vector3::new(0.01, -0.02, 0.0);
    let f_s = Vector3::new(3.0, 4.0, 100.0);
    let m_s = p_s.cross(&f_s);
    let (f_w, m_w) = (rot * f_s, rot * m_s);
    let f = Vector6::new(f_w.x, f_w.y, f_w.z, m_w.x, m_w.y, m_w.z);
    let c = foot_check(&f, &rot, &sole, 0.5);
    let cop = c.cop_sole_m.unwrap();
    assert!((cop.x - 0.01).abs() < 1e-15 && (cop.y + 0.02).abs() < 1e-15);
    // Nearest edge: y_min = −0.0315 → margin 0.0115.
    assert!((c.cop_margin_m.unwrap() - 0.0115).abs() < 1e-15);
    assert!((c.friction_usage.unwrap() - 5.0 / 50.0).abs() < 1e-15);
    assert!(!c.negative_normal);
    // CoP outside: negative margin.
    let m_out = Vector3::new(0.07, 0.0, 0.0).cross(&f_s);
    let f_out = Vector6::new(f_s.x, f_s.y, f_s.z, m_out.x, m_out.y, m_out.z);
    let c = foot_check(&f_out, &Matrix3::identity(), &sole, 1.0);
    assert!((c.cop_margin_m.unwrap() + 0.012).abs() < 1e-15);
    // Pulling foot: reported.
    let c = foot_check(
        &Vector6::new(0.0, 0.0, -1.0, 0.0, 0.0, 0.0),
        &Matrix3::identity(),
        &sole,
        1.0,
    );
    assert!(c.negative_normal && c.cop_sole_m.is_none());
}

#[test]
fn torque_split_and_contact_forces() {
    let mut rng = Lcg(51);
    let tau_full: SVector<f64, 26> = rng.vec();
    let s = split_torques::<20, 26>(&tau_full);
    assert_eq!(s.tau[0], tau_full[6]);
    assert_eq!(s.tau[19], tau_full[25]);
    assert_eq!(s.base_residual[5], tau_full[5]);
    let j = [rng.mat::<6, 26>(), rng.mat::<6, 26>()];
    let f = [rng.vec::<6>(), rng.vec::<6>()];
    let mut t = tau_full;
    subtract_contact_forces(&mut t, &j, &f);
    let expected: SVector<f64, 26> = tau_full - j[0].transpose() * f[0] - j[1].transpose() * f[1];
    assert!(max_abs(&(t - expected)) < 1e-14);
}
