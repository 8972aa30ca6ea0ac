//! One benchmark per rigid-body algorithm (HOAP-2, NV = 26), on one fixed state. The side-by-side
//! comparison with Pinocchio C++ on the same random states is `dcmwalk-bench kernels`, run by
//! `harness/bench` (docs/bench.md).
use criterion::{criterion_group, criterion_main, Criterion};
use dcmwalk::model::HOAP2_NV;
use dcmwalk::rbd::{self, Hoap2Data};
use glam::DQuat;
use nalgebra::SMatrix;
use std::hint::black_box;

#[path = "../tests/integration/common/rbd_inputs.rs"]
mod rbd_inputs;

const NV: usize = HOAP2_NV;

fn bench(c: &mut Criterion) {
    let (model, frames, state, qdd, wrenches) = rbd_inputs::rbd_inputs(DQuat::from_rotation_y(0.1));
    let mut data = Hoap2Data::new(&model);
    rbd::kinematics(&model, &mut data, &state);
    rbd::crba(&model, &mut data);
    rbd::centroidal(&model, &mut data);

    c.bench_function("kinematics (FK + velocities + bias accelerations)", |b| {
        b.iter(|| rbd::kinematics(&model, &mut data, black_box(&state)))
    });
    c.bench_function("placements (poses only, from q)", |b| {
        b.iter(|| rbd::placements(&model, &mut data, black_box(&state)))
    });
    rbd::kinematics(&model, &mut data, &state); // the velocities back for the benches below
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    c.bench_function("frame_jacobian x4", |b| {
        b.iter(|| {
            for (f, j) in frames.iter().zip(js.iter_mut()) {
                rbd::frame_jacobian(&model, &data, *f, j);
            }
            black_box(&js);
        })
    });
    c.bench_function("frame_bias_acceleration x4", |b| {
        b.iter(|| frames.map(|f| rbd::frame_bias_acceleration(&model, &data, black_box(f))))
    });
    c.bench_function("crba", |b| b.iter(|| rbd::crba(&model, &mut data)));
    c.bench_function("rnea (2 wrenches)", |b| {
        b.iter(|| *rbd::rnea(&model, &mut data, black_box(&qdd), &wrenches))
    });
    c.bench_function("nonlinear_effects", |b| {
        b.iter(|| *rbd::nonlinear_effects(&model, &mut data))
    });
    let mut jc = SMatrix::<f64, 3, NV>::zeros();
    c.bench_function("com + com_jacobian", |b| {
        b.iter(|| {
            rbd::com(&model, &mut data);
            rbd::com_jacobian(&model, &data, &mut jc);
            black_box(&jc);
        })
    });
    c.bench_function("centroidal", |b| {
        b.iter(|| rbd::centroidal(&model, &mut data))
    });
    let mut j_hat = SMatrix::<f64, 6, NV>::zeros();
    c.bench_function("frame_jacobian_centroidal x2 (the soles' Ĵ)", |b| {
        b.iter(|| {
            for f in &frames[..2] {
                rbd::frame_jacobian_centroidal(&model, &data, *f, &mut j_hat);
                black_box(&j_hat);
            }
        })
    });
    let mut mm = SMatrix::<f64, NV, NV>::zeros();
    c.bench_function("mass_matrix_centroidal", |b| {
        b.iter(|| {
            rbd::mass_matrix_centroidal(&data, &mut mm);
            black_box(&mm);
        })
    });
    c.bench_function(
        "per-tick set (kin, 4 J + bias, crba, centroidal, M_M, rnea)",
        |b| {
            b.iter(|| {
                rbd::kinematics(&model, &mut data, black_box(&state));
                for (f, j) in frames.iter().zip(js.iter_mut()) {
                    rbd::frame_jacobian(&model, &data, *f, j);
                    black_box(rbd::frame_bias_acceleration(&model, &data, *f));
                }
                rbd::crba(&model, &mut data);
                rbd::centroidal(&model, &mut data);
                rbd::mass_matrix_centroidal(&data, &mut mm);
                black_box(*rbd::rnea(&model, &mut data, &qdd, &wrenches))
            })
        },
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
