//! The comparison of every rigid-body quantity with Pinocchio's golden values
//! (harness/tools/gen_golden.py), shared by tests/integration/rbd_golden.rs (HOAP-2, committed fixtures) and
//! tests/integration/rbd_golden_robots.rs (G1, Talos, Bolt, fixtures generated at test time).
//! Tolerance per entry: `|ours − pin| ≤ 1e-9 (|pin| + 1e-3 max|PIN|)` — relative, with a floor
//! at a thousandth of the quantity's largest entry (structural zeros compare near-absolutely).
use dcmwalk::model::{FrameId, Model};
use dcmwalk::rbd::{self, Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};
use serde_json::Value;

fn vals(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn v3(v: &Value) -> DVec3 {
    let a = vals(v);
    DVec3::new(a[0], a[1], a[2])
}

struct Checker {
    worst: Vec<(String, f64)>,
}

impl Checker {
    /// Compare flat row-major `ours` with `pin`.
    fn cmp(&mut self, what: &str, ours: &[f64], pin: &[f64]) {
        assert_eq!(ours.len(), pin.len(), "{what}: length");
        let scale = pin.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let mut worst = 0.0f64;
        for (i, (a, b)) in ours.iter().zip(pin).enumerate() {
            let tol = 1e-9 * (b.abs() + 1e-3 * scale) + 1e-300;
            let e = (a - b).abs();
            assert!(
                e <= tol,
                "{what}[{i}]: ours {a:e} vs pinocchio {b:e} (err {e:e}, tol {tol:e})"
            );
            worst = worst.max(e / (b.abs() + 1e-3 * scale).max(1e-300));
        }
        if let Some(w) = self.worst.iter_mut().find(|w| w.0 == what) {
            w.1 = w.1.max(worst);
        } else {
            self.worst.push((what.to_string(), worst));
        }
    }
}

fn row_major<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<f64> {
    let mut out = Vec::with_capacity(R * C);
    for r in 0..R {
        for c in 0..C {
            out.push(m[(r, c)]);
        }
    }
    out
}

fn state_of<const NJ: usize>(c: &Value) -> RobotState<NJ> {
    let q = vals(&c["quat_base_w"]);
    RobotState {
        r_base_w: v3(&c["r_base_w"]),
        quat_base_w: DQuat::from_xyzw(q[0], q[1], q[2], q[3]),
        theta: SVector::from_column_slice(&vals(&c["theta"])),
        v_base_w: v3(&c["v_base_w"]),
        omega_base_w: v3(&c["omega_base_w"]),
        theta_dot: SVector::from_column_slice(&vals(&c["theta_dot"])),
    }
}

/// Joint order, total mass and every case of fixture `g` against `model`: the frames `frames`
/// (placement, velocity, Jacobian, bias acceleration), wrenches at `wrench_frames`, M, RNEA,
/// nonlinear effects, gravity, CoM and its Jacobian, centroidal quantities. Needs at least
/// `min_cases` cases; prints the worst relative error per quantity under `label`.
pub fn check_fixture<const NJ: usize, const NV: usize>(
    label: &str,
    model: &Model<NJ>,
    g: &Value,
    frames: &[&str],
    wrench_frames: &[&str],
    min_cases: usize,
) {
    let mut data = Data::<NJ, NV>::new(model);
    let names: Vec<String> = g["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names.as_slice(),
        model.joint_names.as_slice(),
        "joint order"
    );
    assert!(
        (model.total_mass() - g["mass"].as_f64().unwrap()).abs() < 1e-12,
        "total mass: ours {} vs pinocchio {}",
        model.total_mass(),
        g["mass"]
    );
    let cases = g["cases"].as_array().unwrap();
    assert!(cases.len() >= min_cases);
    let mut ck = Checker { worst: Vec::new() };
    for c in cases {
        let st = state_of::<NJ>(c);
        rbd::kinematics(model, &mut data, &st);
        check_frames(&mut ck, model, &data, c, frames);
        check_dynamics(&mut ck, model, &mut data, c, wrench_frames);
        check_centroidal(&mut ck, model, &mut data, c, &st);
    }
    for (w, e) in &ck.worst {
        println!("{label}: {w:28} worst relative error {e:.2e}");
    }
}

/// Placement, velocity, Jacobian and bias acceleration of each named frame (after kinematics).
fn check_frames<const NJ: usize, const NV: usize>(
    ck: &mut Checker,
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    c: &Value,
    frames: &[&str],
) {
    for &name in frames {
        let f = model.frame_id(name).unwrap();
        let gf = &c["frames"][name];
        let (p, r) = rbd::frame_placement(model, data, f);
        ck.cmp(
            "frame translation",
            &p.to_array(),
            &vals(&gf["translation"]),
        );
        ck.cmp(
            "frame rotation",
            &r.transpose().to_cols_array(),
            &vals(&gf["rotation"]),
        );
        ck.cmp(
            "frame velocity",
            rbd::frame_velocity(model, data, f).as_slice(),
            &vals(&gf["velocity"]),
        );
        let mut j = SMatrix::<f64, 6, NV>::zeros();
        rbd::frame_jacobian(model, data, f, &mut j);
        ck.cmp("frame jacobian", &row_major(&j), &vals(&gf["jacobian"]));
        ck.cmp(
            "frame bias acceleration",
            rbd::frame_bias_acceleration(model, data, f).as_slice(),
            &vals(&gf["bias_acc"]),
        );
    }
}

/// Mass matrix (exactly symmetric), RNEA without and with contact wrenches, nonlinear effects
/// and gravity (after kinematics).
fn check_dynamics<const NJ: usize, const NV: usize>(
    ck: &mut Checker,
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    c: &Value,
    wrench_frames: &[&str],
) {
    rbd::crba(model, data);
    let upper: Vec<f64> = (0..NV)
        .flat_map(|r| (r..NV).map(move |c| (r, c)))
        .map(|(r, c)| data.mass_matrix[(r, c)])
        .collect();
    ck.cmp("mass matrix", &upper, &vals(&c["mass_matrix_upper"]));
    let sym = (data.mass_matrix - data.mass_matrix.transpose())
        .abs()
        .max();
    assert!(sym == 0.0, "M symmetric");
    let qdd = SVector::<f64, NV>::from_column_slice(&vals(&c["qdd"]));
    ck.cmp(
        "rnea",
        rbd::rnea(model, data, &qdd, &[]).as_slice(),
        &vals(&c["rnea"]),
    );
    let wr: Vec<(FrameId, SVector<f64, 6>)> = wrench_frames
        .iter()
        .map(|n| {
            (
                model.frame_id(n).unwrap(),
                SVector::from_column_slice(&vals(&c["wrenches"][*n])),
            )
        })
        .collect();
    ck.cmp(
        "rnea with wrenches",
        rbd::rnea(model, data, &qdd, &wr).as_slice(),
        &vals(&c["rnea_ext"]),
    );
    ck.cmp(
        "nonlinear effects",
        rbd::nonlinear_effects(model, data).as_slice(),
        &vals(&c["nle"]),
    );
    ck.cmp(
        "gravity",
        rbd::gravity(model, data).as_slice(),
        &vals(&c["gravity"]),
    );
}

/// CoM, its Jacobian, and the centroidal quantities of state `st` (after kinematics).
fn check_centroidal<const NJ: usize, const NV: usize>(
    ck: &mut Checker,
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    c: &Value,
    st: &RobotState<NJ>,
) {
    rbd::com(model, data);
    ck.cmp("r_com_w", &data.r_com_w.to_array(), &vals(&c["r_com_w"]));
    ck.cmp("v_com_w", &data.v_com_w.to_array(), &vals(&c["v_com_w"]));
    ck.cmp(
        "a_com_bias_w",
        &data.a_com_bias_w.to_array(),
        &vals(&c["a_com_bias_w"]),
    );
    let mut jc = SMatrix::<f64, 3, NV>::zeros();
    rbd::com_jacobian(model, data, &mut jc);
    ck.cmp("com jacobian", &row_major(&jc), &vals(&c["com_jacobian"]));
    rbd::centroidal(model, data);
    let cen = &data.centroidal;
    ck.cmp("a_m", &row_major(&cen.a_m), &vals(&c["a_m"]));
    ck.cmp("l_c", cen.l_c.as_slice(), &vals(&c["l_c"]));
    ck.cmp("c_m", cen.c_m.as_slice(), &vals(&c["c_m"]));
    // Linear momentum M v_C equals Pinocchio's.
    ck.cmp(
        "p = M v_com",
        &(data.v_com_w * data.mass).to_array(),
        &vals(&c["p_lin"]),
    );
    // l_C = I_C ω_B + H_C θ̇ with Pinocchio's l_C (the h_c / i_c blocks of A_M also checked above).
    let l = cen.i_c * nalgebra::Vector3::from(st.omega_base_w.to_array()) + cen.h_c * st.theta_dot;
    ck.cmp("I_C w + H_C thetadot", l.as_slice(), &vals(&c["l_c"]));
}
