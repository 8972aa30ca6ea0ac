//! Every control stage, both phase sizes, runs without a single heap allocation
//! (counting global allocator, armed on this thread only).
mod control_common;

use control_common::Lcg;
use dcmwalk::control::angular::angular_stage;
use dcmwalk::control::dcm::{dcm_stage, omega_x};
use dcmwalk::control::distribution::{
    distribute_double, distribute_single, foot_check, shares, wrench_demand, ShareInputs, SoleRect,
    Vector12,
};
use dcmwalk::control::ik::{
    bias_to_quasi, end_link_accel_ref, jacobian_to_quasi, joint_damping_accel, joint_mask,
    momentum_rate_ref, EndLinkDesired, IkDoubleSupport, IkSingleSupport, Task1, Task2,
    HOAP2_ARM_JOINTS,
};
use dcmwalk::control::torque::{
    qdd_quasi_from_usual, qdd_usual_from_quasi, split_torques, subtract_contact_forces,
};
use dcmwalk::control::{DistributionRule, Gains};
use dcmwalk::linalg::{DampedPinv, DEFAULT_DAMPING};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    if ARMED.try_with(|a| a.get()).unwrap_or(false) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const NJ: usize = 20;
const NV: usize = 26;

struct Inputs {
    r_c: Vector3<f64>,
    v_c: Vector3<f64>,
    i_c: Matrix3<f64>,
    i_c_dot: Matrix3<f64>,
    rot: Matrix3<f64>,
    omega: Vector3<f64>,
    a_m: SMatrix<f64, 6, NV>,
    c_m: Vector3<f64>,
    j: [SMatrix<f64, 6, NV>; 3],
    jdot: [Vector6<f64>; 3],
    r_cb: Vector3<f64>,
    j_ct: SMatrix<f64, 3, NJ>,
    a_c0: Vector3<f64>,
    theta: SVector<f64, NJ>,
    theta_dot: SVector<f64, NJ>,
    tau_full: SVector<f64, NV>,
}

/// One tick of every stage; returns a checksum so nothing is optimised away.
fn tick(x: &Inputs, ik_ss: &mut IkSingleSupport<NV>, ik_ds: &mut IkDoubleSupport<NV>) -> f64 {
    let g = Gains::default();
    let g_w = Vector3::new(0.0, 0.0, -9.81);
    let mass = 7.0;
    let w = omega_x(9.81, 0.24);
    let d = dcm_stage(mass, w, g.k_x, &x.r_c, &x.v_c, &x.r_c, &Vector3::zeros()).unwrap();
    let a = angular_stage(g.k_wb, g.k_ob, &x.i_c, &x.i_c_dot, &x.rot, &x.rot, &x.omega);
    let wd = wrench_demand(&d.p_dot_ref_w, &a.l_dot_ref_w, mass, &g_w);
    let l_dot_ref = momentum_rate_ref(&d.p_dot_ref_w, &a.l_dot_ref_w);
    let (r_r, r_l) = (Vector3::new(0.0, -0.04, 0.0), Vector3::new(0.0, 0.04, 0.0));
    let mut sum = 0.0;
    for rule in [
        DistributionRule::VrpLever,
        DistributionRule::Uniform,
        DistributionRule::DcmGeneralizedInverse,
    ] {
        let inp = ShareInputs {
            r_right_w: r_r,
            r_left_w: r_l,
            r_vrp_index_w: d.r_vrp_ref_w,
            v_com_w: x.v_c,
            omega_x: w,
        };
        let sh = shares(rule, &inp);
        let f = distribute_double(&wd, &r_r, &r_l, &x.r_c, sh, &Vector12::zeros()).unwrap();
        let c = foot_check(
            &f.fixed_rows::<6>(0).into_owned(),
            &x.rot,
            &SoleRect::default(),
            1.0,
        );
        sum += f.sum() + c.f_normal_n;
    }
    let f_ss = distribute_single(&wd, &r_r, &x.r_c);
    sum += f_ss.sum();

    let j_hat = [
        jacobian_to_quasi(&x.j[0], &x.r_cb, &x.j_ct),
        jacobian_to_quasi(&x.j[1], &x.r_cb, &x.j_ct),
        jacobian_to_quasi(&x.j[2], &x.r_cb, &x.j_ct),
    ];
    let b_hat = [
        bias_to_quasi(&x.jdot[0], &x.j[0], &x.a_c0),
        bias_to_quasi(&x.jdot[1], &x.j[1], &x.a_c0),
        bias_to_quasi(&x.jdot[2], &x.j[2], &x.a_c0),
    ];
    let mask = joint_mask::<NJ>(HOAP2_ARM_JOINTS);
    let qdd_dh =
        joint_damping_accel::<NJ, NV>(&x.theta_dot, &x.theta, &x.theta, &mask, g.d_js, 0.0);
    let des = EndLinkDesired {
        r_w: x.r_c,
        rot_w: x.rot,
        v_w: x.v_c,
        omega_w: x.omega,
        a_w: x.v_c,
        alpha_w: x.omega,
    };
    let v_ref = end_link_accel_ref(&des, &r_l, &x.rot, &x.v_c, &x.omega, &g);

    // Single support: right stance, left swing.
    let jc_ss = [j_hat[0]];
    let bc_ss = [b_hat[0]];
    let t1 = Task1 {
        a_m: &x.a_m,
        c_m: &x.c_m,
        l_dot_ref: &l_dot_ref,
        j_contact_hat: &jc_ss,
        jdot_qd_contact_hat: &bc_ss,
    };
    let t2 = Task2 {
        j_hat: &j_hat[1],
        jdot_qd_hat: &b_hat[1],
        v_dot_ref: &v_ref,
    };
    let qdd_ss = ik_ss
        .solve(&t1, Some(&t2), &qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    // Double support.
    let jc_ds = [j_hat[0], j_hat[1]];
    let bc_ds = [b_hat[0], b_hat[1]];
    let t1 = Task1 {
        a_m: &x.a_m,
        c_m: &x.c_m,
        l_dot_ref: &l_dot_ref,
        j_contact_hat: &jc_ds,
        jdot_qd_contact_hat: &bc_ds,
    };
    let qdd_ds = ik_ds.solve(&t1, None, &qdd_dh, DEFAULT_DAMPING).unwrap();

    let qdd = qdd_usual_from_quasi(&(qdd_ss + qdd_ds), &x.r_cb, &x.j_ct, &x.a_c0);
    let back = qdd_quasi_from_usual(&qdd, &x.r_cb, &x.j_ct, &x.a_c0);
    let mut tau_full = x.tau_full;
    subtract_contact_forces(&mut tau_full, &[x.j[0], x.j[1]], &[f_ss, f_ss]);
    let split = split_torques::<NJ, NV>(&tau_full);

    let mut p = DampedPinv::<6, NV>::new();
    p.factor(&x.j[2], DEFAULT_DAMPING).unwrap();
    let x_p = p.solve(&x.jdot[2]) + p.project(&back);

    sum + back.sum() + split.tau.sum() + split.base_residual.sum() + x_p.sum()
}

#[test]
fn control_tick_allocates_nothing() {
    let mut rng = Lcg(99);
    let b: Matrix3<f64> = rng.mat();
    let mut a_m: SMatrix<f64, 6, NV> = rng.mat();
    a_m.fixed_view_mut::<3, NV>(0, 0).fill(0.0);
    a_m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(7.0 * Matrix3::identity()));
    let x = Inputs {
        r_c: Vector3::new(0.0, 0.0, 0.24) + 0.01 * rng.vec3(),
        v_c: 0.1 * rng.vec3(),
        i_c: 0.05 * (b * b.transpose() + Matrix3::identity()),
        i_c_dot: 0.01 * rng.mat::<3, 3>(),
        rot: rng.rotation(0.2),
        omega: 0.1 * rng.vec3(),
        a_m,
        c_m: rng.vec3(),
        j: [rng.mat(), rng.mat(), rng.mat()],
        jdot: [rng.vec(), rng.vec(), rng.vec()],
        r_cb: 0.05 * rng.vec3(),
        j_ct: 0.1 * rng.mat::<3, NJ>(),
        a_c0: rng.vec3(),
        theta: rng.vec(),
        theta_dot: rng.vec(),
        tau_full: rng.vec(),
    };
    let mut ik_ss = Box::new(IkSingleSupport::<NV>::new());
    let mut ik_ds = Box::new(IkDoubleSupport::<NV>::new());
    // Warm-up outside the counted region (lazy statics, if any).
    let warm = tick(&x, &mut ik_ss, &mut ik_ds);
    ALLOCS.store(0, Ordering::SeqCst);
    ARMED.with(|a| a.set(true));
    let mut sum = 0.0;
    for _ in 0..10 {
        sum += tick(black_box(&x), &mut ik_ss, &mut ik_ds);
    }
    ARMED.with(|a| a.set(false));
    let n = ALLOCS.load(Ordering::SeqCst);
    assert!(sum.is_finite() && (sum - 10.0 * warm).abs() <= 1e-9 * sum.abs().max(1.0));
    assert_eq!(n, 0, "{n} heap allocations in the control tick");
    // The counter works: a Vec allocates.
    ARMED.with(|a| a.set(true));
    let v: Vec<u8> = black_box(Vec::with_capacity(16));
    ARMED.with(|a| a.set(false));
    drop(v);
    assert!(
        ALLOCS.load(Ordering::SeqCst) > 0,
        "the counting allocator must see a Vec"
    );
}
