//! Zero heap allocation after setup: every rbd algorithm runs inside a counting window.
use dcmwalk::model::HOAP2_NV;
use dcmwalk::rbd::{self, Hoap2Data};
use glam::DQuat;
use nalgebra::SMatrix;

use crate::common::rbd_inputs;

fn window<R>(f: impl FnOnce() -> R) -> (R, u64) {
    dcmwalk::alloc_count::count_in(f)
}

#[test]
fn rbd_tick_allocates_nothing() {
    const NV: usize = HOAP2_NV;
    let (model, frames, state, qdd, wrenches) = rbd_inputs::rbd_inputs(DQuat::from_rotation_x(0.3));
    let mut data = Hoap2Data::new(&model);
    let mut j = SMatrix::<f64, 6, NV>::zeros();
    let mut jc = SMatrix::<f64, 3, NV>::zeros();
    let mut mm = SMatrix::<f64, NV, NV>::zeros();
    // Sanity: the counter sees an allocation.
    let (_, n) = window(|| std::hint::black_box(vec![1u8; 16]));
    assert!(n >= 1, "allocation counter is not counting");
    let (sum, n) = window(|| {
        let mut sum = 0.0;
        for _ in 0..3 {
            rbd::kinematics(&model, &mut data, &state);
            for &f in &frames {
                let (p, _) = rbd::frame_placement(&model, &data, f);
                rbd::frame_jacobian(&model, &data, f, &mut j);
                sum += p.x + j[(0, 6)] + rbd::frame_velocity(&model, &data, f)[0];
                sum += rbd::frame_bias_acceleration(&model, &data, f)[2];
            }
            rbd::crba(&model, &mut data);
            sum += rbd::rnea(&model, &mut data, &qdd, &wrenches)[6];
            sum += rbd::rnea(&model, &mut data, &qdd, &[])[7];
            sum += rbd::nonlinear_effects(&model, &mut data)[8];
            sum += rbd::gravity(&model, &mut data)[9];
            rbd::com(&model, &mut data);
            rbd::com_jacobian(&model, &data, &mut jc);
            rbd::centroidal(&model, &mut data);
            let qd_m = rbd::t_mul(&data, &data.qd);
            sum += rbd::t_inv_mul(&data, &qd_m)[0];
            rbd::mass_matrix_centroidal(&data, &mut mm);
            rbd::jacobian_centroidal(&data, &j.clone_owned(), &mut j);
            sum += mm[(3, 3)] + jc[(0, 0)] + data.centroidal.c_m[0];
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "the rbd tick allocated {n} times");
}
