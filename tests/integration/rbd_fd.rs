//! Finite-difference checks along the trajectory with `qdd = 0` (exact positions: the base moves
//! at constant world `v_B`, `ω_B`, the joints at constant `θ̇`): `J̇ qd`, `İ_C`, `c_m`,
//! `a_com_bias_w`, and `J qd` against the placement derivative. Central differences, step 1e-5.
use dcmwalk::model::{Hoap2Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{self, Hoap2Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};

const NJ: usize = HOAP2_NJ;
const NV: usize = HOAP2_NV;
const H: f64 = 1e-5;

struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn vec3(&mut self, s: f64) -> DVec3 {
        DVec3::new(
            self.uniform(-s, s),
            self.uniform(-s, s),
            self.uniform(-s, s),
        )
    }
}

fn model() -> Hoap2Model {
    Hoap2Model::from_urdf_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf"),
    )
    .unwrap()
}

fn random_state(m: &Hoap2Model, rng: &mut Rng) -> RobotState<NJ> {
    let axis = rng.vec3(1.0).normalize();
    RobotState {
        r_base_w: rng.vec3(0.3),
        quat_base_w: DQuat::from_axis_angle(axis, rng.uniform(1.0, 3.0)),
        theta: SVector::from_fn(|k, _| rng.uniform(m.lower[k], m.upper[k])),
        v_base_w: rng.vec3(0.5),
        omega_base_w: rng.vec3(1.5),
        theta_dot: SVector::from_fn(|_, _| rng.uniform(-3.0, 3.0)),
    }
}

/// State after time `t` along `qdd = 0`.
fn advance(s: &RobotState<NJ>, t: f64) -> RobotState<NJ> {
    let w = s.omega_base_w;
    let rot = if w.length() > 0.0 {
        DQuat::from_axis_angle(w.normalize(), w.length() * t)
    } else {
        DQuat::IDENTITY
    };
    RobotState {
        r_base_w: s.r_base_w + s.v_base_w * t,
        quat_base_w: rot * s.quat_base_w,
        theta: s.theta + s.theta_dot * t,
        ..*s
    }
}

fn close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}[{i}]: {x:e} vs fd {y:e}"
        );
    }
}

#[test]
fn finite_differences_along_zero_acceleration() {
    let m = model();
    let mut d = Hoap2Data::new(&m);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let frames: Vec<_> = ["r_sole", "l_sole", "r_hand_ee", "l_hand_ee"]
        .iter()
        .map(|n| m.frame_id(n).unwrap())
        .collect();
    for _ in 0..10 {
        let s = random_state(&m, &mut rng);
        let (sp, sm) = (advance(&s, H), advance(&s, -H));
        // Values at ±H.
        let eval = |d: &mut Hoap2Data, st: &RobotState<NJ>| {
            rbd::kinematics(&m, d, st);
            rbd::centroidal(&m, d);
            let fr: Vec<(DVec3, SVector<f64, 6>)> = frames
                .iter()
                .map(|&f| {
                    (
                        rbd::frame_placement(&m, d, f).0,
                        rbd::frame_velocity(&m, d, f),
                    )
                })
                .collect();
            (
                fr,
                d.v_com_w,
                d.centroidal.i_c,
                d.centroidal.l_c,
                d.centroidal.h_c,
            )
        };
        let (fp, vcp, icp, lcp, hcp) = eval(&mut d, &sp);
        let (fm, vcm, icm, lcm, hcm) = eval(&mut d, &sm);
        rbd::kinematics(&m, &mut d, &s);
        rbd::centroidal(&m, &mut d);
        let qd = s.qd::<NV>();
        for (i, &f) in frames.iter().enumerate() {
            let fd_acc = (fp[i].1 - fm[i].1) / (2.0 * H);
            close(
                "J̇ qd",
                rbd::frame_bias_acceleration(&m, &d, f).as_slice(),
                fd_acc.as_slice(),
                1e-6,
            );
            let mut j = SMatrix::<f64, 6, NV>::zeros();
            rbd::frame_jacobian(&m, &d, f, &mut j);
            let fd_v = (fp[i].0 - fm[i].0) / (2.0 * H);
            close(
                "J qd (linear)",
                &(j * qd).as_slice()[..3],
                &fd_v.to_array(),
                1e-7,
            );
        }
        let fd_a_com = (vcp - vcm) / (2.0 * H);
        close(
            "a_com_bias_w",
            &d.a_com_bias_w.to_array(),
            &fd_a_com.to_array(),
            1e-6,
        );
        let fd_ic_dot = (icp - icm) / (2.0 * H);
        close(
            "İ_C",
            d.centroidal.i_c_dot.as_slice(),
            fd_ic_dot.as_slice(),
            1e-6,
        );
        // Along qdd = 0: ω̇_B = 0, θ̈ = 0, so l̇_C = c_m.
        let fd_lc = (lcp - lcm) / (2.0 * H);
        close("c_m", d.centroidal.c_m.as_slice(), fd_lc.as_slice(), 1e-6);
        // c_m = İ_C ω_B + Ḣ_C θ̇ with both derivatives by differences.
        let fd_hc = (hcp - hcm) / (2.0 * H);
        let w = nalgebra::Vector3::from(s.omega_base_w.to_array());
        let cm_fd = fd_ic_dot * w + fd_hc * s.theta_dot;
        close(
            "c_m = İ_C ω + Ḣ_C θ̇",
            d.centroidal.c_m.as_slice(),
            cm_fd.as_slice(),
            1e-6,
        );
    }
}
