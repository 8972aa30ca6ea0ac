//! `distribute_offset` (`control.gains.ds_com_offset`): in double support each foot taken at a
//! point of its sole frame (the plan's CoM offset) instead of the sole frame origin. Oracles:
//! the demand (15) re-assembled from the returned wrenches about the CoM, the analytic CoP of a
//! VRP on the line between the two offset points, and `distribute` itself (zero offset, single
//! support, the QP rule).

use dcmwalk::contact::SoleRect;
use dcmwalk::control::distribution::{
    distribute, distribute_offset, ContactFoot, Contacts, DistributionInput, Wrenches,
};
use dcmwalk::control::DistributionRule;
use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};

const MASS: f64 = 33.34;
const G: f64 = 9.81;
/// G1's sole rectangle (models/g1.toml) and its 0.2 m step at its 0.237 m stance.
const SOLE: SoleRect = SoleRect {
    x_min: -0.05,
    x_max: 0.12,
    y_min: -0.025,
    y_max: 0.025,
};
const R_RIGHT: Vector3<f64> = Vector3::new(0.0, -0.1185, 0.0);
const R_LEFT: Vector3<f64> = Vector3::new(0.2, 0.1185, 0.0);
/// The stance VRP's place on the sole: 30 mm ahead of G1's sole frames.
const OFFSET: Vector3<f64> = Vector3::new(0.03, 0.0, 0.0);

/// The point a fraction `lambda` of the way from the right foot's offset point to the left's.
fn between(lambda: f64) -> Vector3<f64> {
    (R_RIGHT + OFFSET) + lambda * (R_LEFT - R_RIGHT)
}

/// Double support with the CoM 0.63 m above `p` + `com_dxy` and a demand whose force's line of
/// action passes through the CoM and the ground point `p` (a VRP at `p`), plus `l_dot`.
fn input(p: Vector3<f64>, com_dxy: Vector3<f64>, l_dot: Vector3<f64>) -> DistributionInput {
    let r_com_w = p + com_dxy + Vector3::new(0.0, 0.0, 0.63);
    let f = (r_com_w - p) * (MASS * G / r_com_w.z);
    let foot = |r_w| ContactFoot {
        r_w,
        rot_w: Matrix3::identity(),
    };
    DistributionInput {
        w: Vector6::new(f.x, f.y, f.z, l_dot.x, l_dot.y, l_dot.z),
        r_com_w,
        feet: [foot(R_RIGHT), foot(R_LEFT)],
        contacts: Contacts::Both,
        r_vrp_index_w: p,
        v_com_w: Vector3::zeros(),
        omega_x: (G / 0.63).sqrt(),
    }
}

/// The total wrench about the CoM of `out` (wrenches at the sole frames of `x`).
fn about_com(x: &DistributionInput, out: &Wrenches) -> Vector6<f64> {
    let mut w = Vector6::zeros();
    for (foot, f_k) in x.feet.iter().zip(out.f_w.iter()) {
        let f = f_k.fixed_rows::<3>(0).into_owned();
        let m = f_k.fixed_rows::<3>(3) + (foot.r_w - x.r_com_w).cross(&f);
        w += Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z);
    }
    w
}

fn cop(out: &Wrenches, k: usize) -> nalgebra::Vector2<f64> {
    out.check[k].cop_sole_m.unwrap()
}

#[test]
fn each_foot_gets_its_cop_at_the_offset_point() {
    let sole = SOLE;
    for lambda in [0.1, 0.3, 0.5, 0.8] {
        let x = input(between(lambda), Vector3::zeros(), Vector3::zeros());
        let out = distribute_offset(DistributionRule::VrpLever, &x, &OFFSET, &sole, 1.0).unwrap();
        assert!(
            (out.shares.right - (1.0 - lambda)).abs() < 1e-12,
            "{lambda}"
        );
        for k in 0..2 {
            assert!((cop(&out, k) - OFFSET.xy()).norm() < 1e-9, "{lambda} {k}");
        }
        assert!((about_com(&x, &out) - x.w).norm() < 1e-9 * MASS * G);
        // At the sole frames (16) gives both feet the offset's part across the foot line:
        // 15 mm sideways here, of the sole's 25 mm half-width.
        let at_soles = distribute(DistributionRule::VrpLever, &x, &sole, 1.0).unwrap();
        assert!((about_com(&x, &at_soles) - x.w).norm() < 1e-9 * MASS * G);
        for k in 0..2 {
            assert!(
                cop(&at_soles, k).y.abs() > 0.012,
                "{lambda} {k} {:?}",
                cop(&at_soles, k)
            );
        }
    }
}

#[test]
fn the_demand_is_met_with_any_moment_and_tilted_soles() {
    let sole = SOLE;
    let tilt = Rotation3::from_euler_angles(0.02, -0.03, 0.1).into_inner();
    for (lambda, l_dot) in [
        (0.4, Vector3::new(3.0, -5.0, 1.0)),
        (0.9, Vector3::new(-8.0, 2.0, -0.5)),
    ] {
        let mut x = input(between(lambda), Vector3::new(0.01, -0.02, 0.0), l_dot);
        x.feet[1].rot_w = tilt;
        let out = distribute_offset(DistributionRule::VrpLever, &x, &OFFSET, &sole, 1.0).unwrap();
        assert!(
            (about_com(&x, &out) - x.w).norm() < 1e-9 * MASS * G,
            "{lambda}"
        );
    }
}

#[test]
fn zero_offset_single_support_and_the_qp_are_distribute() {
    let sole = SOLE;
    let x = input(
        between(0.3),
        Vector3::new(0.004, 0.003, 0.0),
        Vector3::new(1.0, 2.0, 0.3),
    );
    let zero = Vector3::zeros();
    let a = distribute_offset(DistributionRule::VrpLever, &x, &zero, &sole, 1.0).unwrap();
    assert_eq!(
        a,
        distribute(DistributionRule::VrpLever, &x, &sole, 1.0).unwrap()
    );
    for contacts in [Contacts::Right, Contacts::Left] {
        let xs = DistributionInput { contacts, ..x };
        let a = distribute_offset(DistributionRule::VrpLever, &xs, &OFFSET, &sole, 1.0).unwrap();
        assert_eq!(
            a,
            distribute(DistributionRule::VrpLever, &xs, &sole, 1.0).unwrap()
        );
    }
    let a = distribute_offset(DistributionRule::Qp, &x, &OFFSET, &sole, 1.0).unwrap();
    assert_eq!(a, distribute(DistributionRule::Qp, &x, &sole, 1.0).unwrap());
    // A non-zero offset in double support changes the split.
    let b = distribute_offset(DistributionRule::VrpLever, &x, &OFFSET, &sole, 1.0).unwrap();
    assert_ne!(
        b,
        distribute(DistributionRule::VrpLever, &x, &sole, 1.0).unwrap()
    );
}
