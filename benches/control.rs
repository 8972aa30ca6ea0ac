//! IK + wrench distribution per tick at HOAP-2 size (NV = 26) with random full-rank matrices:
//! double support (task 1 18×26, task 3) and single support (task 1 12×26, swing task 6 rows,
//! task 3). Also the task-1 pseudo-inverse factorization alone.
use criterion::{criterion_group, criterion_main, Criterion};
use dcmwalk::control::distribution::{
    distribute_double, distribute_single, lever_shares, wrench_demand, Vector12,
};
use dcmwalk::control::ik::{IkDoubleSupport, IkSingleSupport, Task1, Task2};
use dcmwalk::linalg::{DampedPinv, DEFAULT_DAMPING};
use dcmwalk::rbd::jacobian_to_quasi;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};
use std::hint::black_box;

const NJ: usize = 20;
const NV: usize = 26;

#[path = "../tests/integration/control_common/mod.rs"]
mod control_common;
use control_common::Lcg;

struct Data {
    a_m: SMatrix<f64, 6, NV>,
    c_m: Vector3<f64>,
    j: [SMatrix<f64, 6, NV>; 2],
    jdot: [Vector6<f64>; 2],
    v_ref: Vector6<f64>,
    qdd_dh: SVector<f64, NV>,
    p_dot: Vector3<f64>,
    l_dot: Vector3<f64>,
    r_c: Vector3<f64>,
}

fn data() -> Data {
    let mut rng = Lcg(2024);
    let mut a_m: SMatrix<f64, 6, NV> = rng.mat();
    a_m.fixed_view_mut::<3, NV>(0, 0).fill(0.0);
    a_m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(7.0 * Matrix3::identity()));
    let mut qdd_dh: SVector<f64, NV> = rng.mat();
    qdd_dh.fixed_rows_mut::<6>(0).fill(0.0);
    Data {
        a_m,
        c_m: rng.mat(),
        j: [rng.mat(), rng.mat()],
        jdot: [rng.mat(), rng.mat()],
        v_ref: rng.mat(),
        qdd_dh,
        p_dot: rng.mat(),
        l_dot: rng.mat(),
        r_c: Vector3::new(0.0, 0.0, 0.24),
    }
}

fn l_dot_ref(d: &Data) -> Vector6<f64> {
    Vector6::new(
        d.p_dot.x, d.p_dot.y, d.p_dot.z, d.l_dot.x, d.l_dot.y, d.l_dot.z,
    )
}

fn bench(c: &mut Criterion) {
    let d = data();
    let g_w = Vector3::new(0.0, 0.0, -9.81);
    let (r_r, r_l) = (Vector3::new(0.0, -0.04, 0.0), Vector3::new(0.0, 0.04, 0.0));
    let mut ik_ds = Box::new(IkDoubleSupport::<NV>::new());
    let mut ik_ss = Box::new(IkSingleSupport::<NV>::new());

    c.bench_function("ik+distribution double support (18x26)", |b| {
        b.iter(|| {
            let d = black_box(&d);
            let w = wrench_demand(&d.p_dot, &d.l_dot, 7.0, &g_w);
            let sh = lever_shares(&r_r, &r_l, &d.r_c);
            let f = distribute_double(&w, &r_r, &r_l, &d.r_c, sh, &Vector12::zeros());
            let ldr = l_dot_ref(d);
            let t1 = Task1 {
                a_m: &d.a_m,
                c_m: &d.c_m,
                l_dot_ref: &ldr,
                j_contact_hat: d.j.each_ref(),
                jdot_qd_contact_hat: &d.jdot,
                contact_angular_end: &[NV; 2],
            };
            let q = ik_ds.solve(&t1, None, &d.qdd_dh, DEFAULT_DAMPING);
            black_box((f, q))
        })
    });

    c.bench_function("ik+distribution single support (12x26 + 6)", |b| {
        b.iter(|| {
            let d = black_box(&d);
            let w = wrench_demand(&d.p_dot, &d.l_dot, 7.0, &g_w);
            let f = distribute_single(&w, &r_r, &d.r_c);
            let ldr = l_dot_ref(d);
            let jc = [d.j[0]];
            let bc = [d.jdot[0]];
            let t1 = Task1 {
                a_m: &d.a_m,
                c_m: &d.c_m,
                l_dot_ref: &ldr,
                j_contact_hat: jc.each_ref(),
                jdot_qd_contact_hat: &bc,
                contact_angular_end: &[NV; 1],
            };
            let t2 = Task2 {
                j_hat: &d.j[1],
                jdot_qd_hat: &d.jdot[1],
                v_dot_ref: &d.v_ref,
                angular_end: NV,
            };
            let q = ik_ss.solve(&t1, Some(&t2), &d.qdd_dh, DEFAULT_DAMPING);
            black_box((f, q))
        })
    });

    let mut a1 = SMatrix::<f64, 18, NV>::zeros();
    a1.fixed_view_mut::<6, NV>(0, 0).copy_from(&d.a_m);
    a1.fixed_view_mut::<6, NV>(6, 0).copy_from(&d.j[0]);
    a1.fixed_view_mut::<6, NV>(12, 0).copy_from(&d.j[1]);
    let mut p = Box::new(DampedPinv::<18, NV>::new());
    c.bench_function("pinv factor 18x26", |b| {
        b.iter(|| black_box(p.factor(black_box(&a1), DEFAULT_DAMPING)))
    });

    let mut rng = Lcg(7);
    let j_ct: SMatrix<f64, 3, NJ> = rng.mat();
    let r_cb: Vector3<f64> = rng.mat();
    c.bench_function("jacobian_to_quasi 6x26", |b| {
        b.iter(|| black_box(jacobian_to_quasi(black_box(&d.j[0]), &r_cb, &j_ct)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
