//! Shared test helpers: the HOAP-2 crouch state and a forward-dynamics plant built from the
//! model's own rigid-body algorithms (rigid bilateral contacts at the planned stance soles).
#![allow(dead_code)]

use dcmwalk::geom::to_na;
use dcmwalk::model::{FrameId, Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{
    crba, frame_bias_acceleration, frame_jacobian, frame_placement, frame_velocity, kinematics,
    nonlinear_effects, posture, Data, RobotState,
};
use glam::{DQuat, DVec3};
use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3};

pub const NJ: usize = HOAP2_NJ;
pub const NV: usize = HOAP2_NV;

/// Repository root (tests run with the package root as working directory).
pub fn urdf_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf")
}

pub fn hoap2() -> Model<NJ> {
    Model::from_urdf_file(urdf_path()).expect("models/hoap2.urdf loads")
}

/// The paper's crouch (method.md §3) with joint angles `legs_deg` = (hip, knee, ankle) pitch,
/// base upright, soles on z = 0, zero velocity.
pub fn crouch_state(model: &Model<NJ>, legs_deg: (f64, f64, f64)) -> RobotState<NJ> {
    let (h, k, a) = legs_deg;
    let joints = [
        ("r_hip_pitch", h),
        ("r_knee", k),
        ("r_ankle_pitch", a),
        ("l_hip_pitch", h),
        ("l_knee", k),
        ("l_ankle_pitch", a),
        ("r_shoulder_pitch", 100.0),
        ("r_elbow_pitch", -30.0),
        ("l_shoulder_pitch", 100.0),
        ("l_elbow_pitch", -30.0),
    ];
    let theta = posture::posture_from_deg(model, &joints).expect("joint names");
    let mut s = RobotState::<NJ> {
        theta,
        ..Default::default()
    };
    let mut d = Data::<NJ, NV>::new(model);
    kinematics(model, &mut d, &s);
    let z = frame_placement(model, &d, model.frame_id("r_sole").unwrap())
        .0
        .z;
    s.r_base_w = DVec3::new(0.0, 0.0, -z);
    s
}

/// The model as a plant: `M q̈ + h = [0; τ] + Σ J_kᵀ F_k` with rigid contacts
/// `J_k q̈ = −J̇_k q̇ − k_d J_k q̇` at the frames in contact (KKT solve, dense, allocates: tests
/// only), semi-implicit Euler.
pub struct ModelPlant {
    pub data: Data<NJ, NV>,
    pub k_d: f64,
    /// Contact wrenches of the last step, by contact frame (world-aligned at the frame).
    pub last_wrenches: Vec<(FrameId, SVector<f64, 6>)>,
}

impl ModelPlant {
    pub fn new(model: &Model<NJ>) -> Self {
        Self {
            data: Data::new(model),
            k_d: 50.0,
            last_wrenches: Vec::new(),
        }
    }

    /// Generalized acceleration under joint torques `tau` with `contacts` rigid.
    pub fn qdd(
        &mut self,
        model: &Model<NJ>,
        state: &RobotState<NJ>,
        tau: &SVector<f64, NJ>,
        contacts: &[FrameId],
    ) -> SVector<f64, NV> {
        let d = &mut self.data;
        kinematics(model, d, state);
        crba(model, d);
        let h = *nonlinear_effects(model, d);
        let nc = 6 * contacts.len();
        let n = NV + nc;
        let mut kkt = DMatrix::<f64>::zeros(n, n);
        let mut rhs = DVector::<f64>::zeros(n);
        kkt.view_mut((0, 0), (NV, NV)).copy_from(&d.mass_matrix);
        for i in 0..NV {
            rhs[i] = -h[i] + if i >= 6 { tau[i - 6] } else { 0.0 };
        }
        let qd = state.qd::<NV>();
        for (k, &f) in contacts.iter().enumerate() {
            let mut j = SMatrix::<f64, 6, NV>::zeros();
            frame_jacobian(model, d, f, &mut j);
            let b = frame_bias_acceleration(model, d, f);
            let v = frame_velocity(model, d, f);
            for r in 0..6 {
                for c in 0..NV {
                    kkt[(NV + 6 * k + r, c)] = j[(r, c)];
                    kkt[(c, NV + 6 * k + r)] = -j[(r, c)];
                }
                rhs[NV + 6 * k + r] = -b[r] - self.k_d * v[r];
            }
            let _ = qd;
        }
        let sol = kkt.lu().solve(&rhs).expect("KKT system solvable");
        self.last_wrenches.clear();
        for (k, &f) in contacts.iter().enumerate() {
            let w = SVector::<f64, 6>::from_iterator((0..6).map(|r| sol[NV + 6 * k + r]));
            self.last_wrenches.push((f, w));
        }
        SVector::<f64, NV>::from_iterator((0..NV).map(|i| sol[i]))
    }
}

/// One semi-implicit Euler step of `state` with `qdd` over `dt`.
pub fn integrate(state: &mut RobotState<NJ>, qdd: &SVector<f64, NV>, dt: f64) {
    let a = DVec3::new(qdd[0], qdd[1], qdd[2]);
    let alpha = DVec3::new(qdd[3], qdd[4], qdd[5]);
    state.v_base_w += dt * a;
    state.omega_base_w += dt * alpha;
    for j in 0..NJ {
        state.theta_dot[j] += dt * qdd[6 + j];
    }
    state.r_base_w += dt * state.v_base_w;
    let dq = DQuat::from_scaled_axis(state.omega_base_w * dt);
    state.quat_base_w = (dq * state.quat_base_w).normalize();
    state.theta += dt * state.theta_dot;
}

/// nalgebra vector of a glam one (re-export for tests).
pub fn na(v: DVec3) -> Vector3<f64> {
    to_na(v)
}
