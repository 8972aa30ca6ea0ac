//! The fixed inputs of the rbd benchmarks and the rbd allocation test (`#[path]`-included by
//! `benches/rbd.rs` and `tests/integration/alloc_rbd.rs`).
use dcmwalk::model::{FrameId, Hoap2Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::RobotState;
use glam::{DQuat, DVec3};
use nalgebra::SVector;

/// HOAP-2; its frames `r_sole`, `l_sole`, `r_hand_ee`, `l_hand_ee`; a moving state; a
/// joint-space acceleration; wrenches on the two soles.
pub type RbdInputs = (
    Hoap2Model,
    [FrameId; 4],
    RobotState<HOAP2_NJ>,
    SVector<f64, HOAP2_NV>,
    [(FrameId, SVector<f64, 6>); 2],
);

/// The inputs with the base at 0.21 m, rotated by `base_tilt`, every joint angle and velocity
/// non-zero.
pub fn rbd_inputs(base_tilt: DQuat) -> RbdInputs {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf");
    let model = Hoap2Model::from_urdf_file(path).expect("models/hoap2.urdf");
    let frames =
        ["r_sole", "l_sole", "r_hand_ee", "l_hand_ee"].map(|n| model.frame_id(n).expect("frame"));
    let state = RobotState::<HOAP2_NJ> {
        r_base_w: DVec3::new(0.0, 0.0, 0.21),
        quat_base_w: base_tilt,
        theta: SVector::from_fn(|k, _| 0.05 * k as f64),
        v_base_w: DVec3::new(0.1, 0.0, 0.0),
        omega_base_w: DVec3::new(0.0, 0.2, 0.1),
        theta_dot: SVector::from_fn(|k, _| 0.1 * k as f64 - 1.0),
    };
    let qdd = SVector::from_fn(|k, _| (k as f64).sin());
    let wrenches = [
        (frames[0], SVector::<f64, 6>::repeat(1.0)),
        (frames[1], SVector::<f64, 6>::repeat(-0.5)),
    ];
    (model, frames, state, qdd, wrenches)
}
