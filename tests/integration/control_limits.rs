//! The joint limits of the tick (docs/limits.md) against brute-force references on random
//! states: the acceleration bounds keep an adversarial joint inside its position and velocity
//! limits (simulated tick by tick), the swing task's scale is the largest feasible one (a dense
//! grid over the textbook-order task parts), the bounded outputs are within their bounds and
//! task 1 is met whatever the scale, and far from every limit the output is the unbounded one.

use crate::control_common::{max_abs, Lcg};
use dcmwalk::control::ik::{IkDoubleSupport, IkSingleSupport, Task1, Task2};
use dcmwalk::control::limits::{
    accel_bounds, add_avoidance_accel, allowed_speed, clamp_torques, joint_accel_bounds,
    joint_avoidance_accel, task_scale, AccelBounds, JointLimits, LimitParams, LimitReport,
};
use dcmwalk::linalg::DEFAULT_DAMPING;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};

const NJ: usize = 20;
const NV: usize = 26;

/// A joint's state after `n` ticks (semi-implicit Euler, the plant following the command) under
/// `policy(k, lo, hi)` ∈ [lo, hi]; the largest excursion beyond each limit and above `v_max`.
fn simulate(
    mut th: f64,
    mut thd: f64,
    (lower, upper, v_max): (f64, f64, f64),
    p: &LimitParams,
    n: usize,
    policy: &mut dyn FnMut(usize, f64, f64) -> f64,
) -> (f64, f64, f64) {
    let dt = p.tick_period_s;
    let (mut beyond, mut overspeed, mut closest) = (0.0f64, 0.0f64, f64::INFINITY);
    for k in 0..n {
        let (lo, hi) = joint_accel_bounds(th, thd, lower, upper, v_max, p);
        assert!(lo <= hi, "empty bound at θ {th}, θ̇ {thd}");
        let a = policy(k, lo, hi);
        thd += a * dt;
        th += thd * dt;
        beyond = beyond.max(th - upper).max(lower - th);
        overspeed = overspeed.max(thd.abs() - v_max);
        closest = closest.min(upper - th).min(th - lower);
    }
    (beyond, overspeed, closest)
}

/// Random joints, random states inside the viable set, four adversarial policies (always the
/// upper bound, always the lower, bang-bang every 37 ticks, uniform in the bounds): no joint
/// passes a position limit or its speed limit, and the always-up policy comes within 1 mrad of
/// the limit (the bound is not overly cautious).
#[test]
fn accel_bounds_keep_an_adversarial_joint_inside_its_limits() {
    let mut rng = Lcg(1);
    let p = LimitParams::default();
    for case in 0..200 {
        let lower = -0.2 - 1.5 * (rng.next_f64() + 1.0);
        let upper = 0.2 + 1.5 * (rng.next_f64() + 1.0);
        let v_max = 1.0 + 10.0 * (rng.next_f64() + 1.0);
        let th = lower + (upper - lower) * 0.5 * (rng.next_f64() + 1.0);
        let v_up = allowed_speed(upper - th, v_max, p.braking_distance_rad, p.tick_period_s);
        let v_dn = allowed_speed(th - lower, v_max, p.braking_distance_rad, p.tick_period_s);
        let u = 0.5 * (rng.next_f64() + 1.0);
        let thd = (-v_dn.min(v_max) + u * (v_up.min(v_max) + v_dn.min(v_max))).clamp(-v_max, v_max);
        let lim = (lower, upper, v_max);
        let mut seed = Lcg(1000 + case);
        let policies: [&mut dyn FnMut(usize, f64, f64) -> f64; 4] = [
            &mut |_, _, hi| hi,
            &mut |_, lo, _| lo,
            &mut |k, lo, hi| if (k / 37) % 2 == 0 { hi } else { lo },
            &mut |_, lo, hi| lo + (hi - lo) * 0.5 * (seed.next_f64() + 1.0),
        ];
        for (i, policy) in policies.into_iter().enumerate() {
            let (beyond, overspeed, closest) = simulate(th, thd, lim, &p, 4000, policy);
            assert!(
                beyond <= 1e-12,
                "case {case} policy {i}: {beyond} rad beyond"
            );
            assert!(
                overspeed <= 1e-9,
                "case {case} policy {i}: {overspeed} rad/s over"
            );
            if i == 0 {
                assert!(
                    closest < 1e-3,
                    "case {case}: stays {closest} rad short of the limit"
                );
            }
        }
    }
}

/// A joint already beyond a limit, or faster than its limit: the bound turns it back.
#[test]
fn accel_bounds_stop_a_joint_beyond_its_limits() {
    let p = LimitParams::default();
    let (lo, hi) = joint_accel_bounds(1.1, 2.0, -1.0, 1.0, 5.0, &p);
    assert!(hi < 0.0 && lo <= hi, "{lo} {hi}");
    assert!(
        (hi - (-2.0 / p.tick_period_s)).abs() < 1e-9,
        "stops in one tick: {hi}"
    );
    let (lo, hi) = joint_accel_bounds(0.0, 7.0, -1.0, 1.0, 5.0, &p);
    assert!(hi < 0.0 && lo <= hi, "{lo} {hi}");
    let (lo, hi) = joint_accel_bounds(0.0, -7.0, -1.0, 1.0, 5.0, &p);
    assert!(lo > 0.0 && lo <= hi, "{lo} {hi}");
}

/// HOAP-2-like limits: ±1.5 rad, 5 rad/s, 9 N·m.
fn limits() -> JointLimits<NJ> {
    JointLimits {
        lower: [-1.5; NJ],
        upper: [1.5; NJ],
        velocity: [5.0; NJ],
        effort: [9.0; NJ],
    }
}

/// A_M with the paper's structure `[[M E, 0, 0], [0, I_C, H_C]]` (random SPD I_C).
fn structured_a_m(rng: &mut Lcg) -> SMatrix<f64, 6, NV> {
    let mut a = SMatrix::<f64, 6, NV>::zeros();
    a.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(7.0 * Matrix3::identity()));
    let b: Matrix3<f64> = rng.mat();
    a.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(0.05 * (b * b.transpose() + Matrix3::identity())));
    a.fixed_view_mut::<3, NJ>(3, 6)
        .copy_from(&(0.01 * rng.mat::<3, NJ>()));
    a
}

/// A random IK problem: task 1 with `NC` dense contacts, a dense swing task, task 3's damping.
struct Case<const NC: usize> {
    a_m: SMatrix<f64, 6, NV>,
    c_m: Vector3<f64>,
    l_dot_ref: Vector6<f64>,
    jc: [SMatrix<f64, 6, NV>; NC],
    jc_b: [Vector6<f64>; NC],
    jm: SMatrix<f64, 6, NV>,
    jm_b: Vector6<f64>,
    v_ref: Vector6<f64>,
    qdd_dh: SVector<f64, NV>,
}

impl<const NC: usize> Case<NC> {
    fn random(rng: &mut Lcg) -> Self {
        let a_m = structured_a_m(rng);
        let c_m = rng.vec3();
        let l_dot_ref = 10.0 * rng.vec::<6>();
        let jc = core::array::from_fn(|_| rng.mat::<6, NV>());
        let jc_b = core::array::from_fn(|_| rng.vec::<6>());
        let (jm, jm_b, v_ref) = (rng.mat(), rng.vec(), 20.0 * rng.vec::<6>());
        let mut qdd_dh = SVector::<f64, NV>::zeros();
        for j in 12..NJ {
            qdd_dh[6 + j] = 30.0 * rng.next_f64();
        }
        Self {
            a_m,
            c_m,
            l_dot_ref,
            jc,
            jc_b,
            jm,
            jm_b,
            v_ref,
            qdd_dh,
        }
    }

    fn t1(&self) -> Task1<'_, NC, NV> {
        Task1 {
            a_m: &self.a_m,
            c_m: &self.c_m,
            l_dot_ref: &self.l_dot_ref,
            j_contact_hat: self.jc.each_ref(),
            jdot_qd_contact_hat: &self.jc_b,
            contact_angular_end: &[NV; NC],
        }
    }

    fn t2(&self) -> Task2<'_, NV> {
        Task2 {
            j_hat: &self.jm,
            jdot_qd_hat: &self.jm_b,
            v_dot_ref: &self.v_ref,
            angular_end: NV,
        }
    }

    /// Task 1's residual `max |A₁ q̈ − b₁|`, `A₁ = [A_M; Ĵ_c]`, `b₁ = [L̇_ref − [0; c_m]; −J̇̂_c
    /// qd_m]` (the dense rows, independent of the IK).
    fn task1_residual(&self, qdd: &SVector<f64, NV>) -> f64 {
        let mut b_m = self.l_dot_ref;
        for i in 0..3 {
            b_m[3 + i] -= self.c_m[i];
        }
        let mut r = max_abs(&(self.a_m * qdd - b_m));
        for (j, b) in self.jc.iter().zip(&self.jc_b) {
            r = r.max(max_abs(&(j * qdd + b)));
        }
        r
    }
}

/// The textbook-order parts (`solve_explicit`): the solution with the swing foot's reference
/// acceleration zero (`q̈_a`), and the full solution.
fn textbook_parts(case: &Case<1>) -> (SVector<f64, NV>, SVector<f64, NV>) {
    let mut ik = IkSingleSupport::<NV>::new();
    let zero = Vector6::zeros();
    let t2_zero = Task2 {
        v_dot_ref: &zero,
        ..case.t2()
    };
    let [a, b, c] = ik
        .solve_explicit(&case.t1(), Some(&t2_zero), &case.qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    let [p, q, r] = ik
        .solve_explicit(&case.t1(), Some(&case.t2()), &case.qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    (a + b + c, p + q + r)
}

/// `solve_split`'s two parts against the textbook order: their sum is `solve`'s result, task 1
/// holds whatever the scale, and `q̈_a + s q̈_b` gives the swing foot `s` times its reference
/// acceleration.
#[test]
fn solve_split_scales_the_swing_reference() {
    for seed in 0..20 {
        let case = Case::<1>::random(&mut Lcg(100 + seed));
        let mut ik = IkSingleSupport::<NV>::new();
        let (qa, qb) = ik
            .solve_split(&case.t1(), Some(&case.t2()), &case.qdd_dh, DEFAULT_DAMPING)
            .unwrap();
        let full = ik
            .solve(&case.t1(), Some(&case.t2()), &case.qdd_dh, DEFAULT_DAMPING)
            .unwrap();
        let scale = full.norm();
        assert!(max_abs(&(qa + qb - full)) < 1e-12 * scale, "seed {seed}");
        let (qa_ref, full_ref) = textbook_parts(&case);
        assert!(max_abs(&(qa - qa_ref)) < 1e-10 * scale, "seed {seed}: q_a");
        assert!(
            max_abs(&(full - full_ref)) < 1e-10 * scale,
            "seed {seed}: full"
        );
        for s in [0.0, 0.37, 1.0] {
            let q = qa + s * qb;
            assert!(case.task1_residual(&q) < 1e-9, "seed {seed} s {s}: task 1");
            let a_swing = case.jm * q + case.jm_b;
            assert!(
                max_abs(&(a_swing - s * case.v_ref)) < 1e-9,
                "seed {seed} s {s}: swing foot acceleration"
            );
        }
    }
    // Double support: no swing task, so q̈_b = 0 and q̈_a is the solution.
    let case = Case::<2>::random(&mut Lcg(7));
    let mut ik = IkDoubleSupport::<NV>::new();
    let (qa, qb) = ik
        .solve_split(&case.t1(), None, &case.qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    let full = ik
        .solve(&case.t1(), None, &case.qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    assert_eq!(qb.norm(), 0.0);
    assert!(max_abs(&(qa - full)) < 1e-12 * full.norm());
}

/// The brute-force scale: the largest `s` of a dense grid in [0, 1] for which every joint of
/// `x0 + s d` that is inside its bound at `s = 0` stays inside.
fn brute_force_scale(x0: &[f64], d: &[f64], b: &AccelBounds<NJ>) -> f64 {
    let ok = |s: f64| {
        (0..NJ).all(|j| {
            let (x, lo, hi) = (x0[j] + s * d[j], b.lo[j], b.hi[j]);
            let tol = 1e-9 * (1.0 + lo.abs().max(hi.abs()));
            x0[j] > hi || x0[j] < lo || (x >= lo - tol && x <= hi + tol)
        })
    };
    let n = 200_000;
    (0..=n)
        .rev()
        .map(|i| i as f64 / n as f64)
        .find(|s| ok(*s))
        .unwrap_or(0.0)
}

/// Random single-support problems with random bounds around the solution (some binding, some
/// joints outside at `s = 0`): `solve_bounded`'s scale is the brute-force scale of the
/// textbook-order parts, the joints inside their bounds at `s = 0` stay inside, task 1 is met,
/// the swing foot gets `s` times its reference acceleration.
#[test]
fn swing_scale_is_the_largest_feasible_one() {
    let mut n_scaled = 0;
    for seed in 0..60 {
        let mut rng = Lcg(500 + seed);
        let case = Case::<1>::random(&mut rng);
        let (qa_ref, full_ref) = textbook_parts(&case);
        let d_ref = full_ref - qa_ref;
        let mut b = AccelBounds::<NJ>::default();
        for j in 0..NJ {
            // Bounds around q̈_a: a few joints outside already, the rest inside with a margin
            // that the swing part may or may not exceed.
            let (x, dj) = (qa_ref[6 + j], d_ref[6 + j]);
            let w = dj.abs() * (0.2 + 2.0 * (rng.next_f64() + 1.0));
            let shift = if rng.next_f64() > 0.9 { 1.5 * w } else { 0.0 };
            b.lo[j] = x - w * (0.5 * (rng.next_f64() + 1.0)) + shift;
            b.hi[j] = x + w * (0.5 * (rng.next_f64() + 1.0)) + shift;
        }
        let mut ik = IkSingleSupport::<NV>::new();
        let out = ik
            .solve_bounded(
                &case.t1(),
                Some(&case.t2()),
                &case.qdd_dh,
                DEFAULT_DAMPING,
                &b,
            )
            .unwrap();
        let s_bf = brute_force_scale(&qa_ref.as_slice()[6..], &d_ref.as_slice()[6..], &b);
        assert!(
            (out.swing_scale - s_bf).abs() < 2e-5,
            "seed {seed}: scale {} vs brute force {s_bf}",
            out.swing_scale
        );
        if out.swing_scale < 1.0 {
            n_scaled += 1;
            assert!(out.scale_joint.is_some());
        }
        for j in 0..NJ {
            let (x0, x) = (qa_ref[6 + j], out.qdd_m[6 + j]);
            let tol = 1e-7 * (1.0 + b.hi[j].abs().max(b.lo[j].abs()));
            if (b.lo[j]..=b.hi[j]).contains(&x0) {
                assert!(
                    x <= b.hi[j] + tol && x >= b.lo[j] - tol,
                    "seed {seed} joint {j}"
                );
                assert_eq!(out.unmet & (1 << j), 0, "seed {seed} joint {j}");
            } else {
                assert_ne!(out.unmet & (1 << j), 0, "seed {seed} joint {j} reported");
            }
        }
        assert!(
            case.task1_residual(&out.qdd_m) < 1e-9,
            "seed {seed}: task 1"
        );
    }
    assert!(n_scaled > 20, "the cases exercise the scaling: {n_scaled}");
}

/// Far from every limit (mid-range, below half the speed limit) the bounds are wide, task 3's
/// avoidance term is zero and the bounded IK is the unbounded one.
#[test]
fn far_from_the_limits_the_output_is_unchanged() {
    let (lim, p) = (limits(), LimitParams::default());
    for seed in 0..20 {
        let mut rng = Lcg(900 + seed);
        let theta: SVector<f64, NJ> = 0.5 * rng.vec::<NJ>();
        let theta_dot: SVector<f64, NJ> = 2.5 * rng.vec::<NJ>();
        let b = accel_bounds(&theta, &theta_dot, &lim, &p);
        for j in 0..NJ {
            assert!(
                b.hi[j] >= 250.0 && b.lo[j] <= -250.0,
                "{} {}",
                b.lo[j],
                b.hi[j]
            );
        }
        let case = Case::<1>::random(&mut rng);
        let mut dh = case.qdd_dh;
        assert!(!add_avoidance_accel(
            &mut dh.as_mut_slice()[6..],
            &theta,
            &theta_dot,
            &lim,
            &p
        ));
        assert_eq!(dh, case.qdd_dh);
        let mut ik = IkSingleSupport::<NV>::new();
        let full = ik
            .solve(&case.t1(), Some(&case.t2()), &dh, DEFAULT_DAMPING)
            .unwrap();
        // Bounds wide enough for this solution (the random task's accelerations are large).
        let wide = AccelBounds::<NJ> {
            lo: core::array::from_fn(|j| b.lo[j].min(full[6 + j] - 1.0)),
            hi: core::array::from_fn(|j| b.hi[j].max(full[6 + j] + 1.0)),
        };
        let out = ik
            .solve_bounded(&case.t1(), Some(&case.t2()), &dh, DEFAULT_DAMPING, &wide)
            .unwrap();
        assert_eq!(out.swing_scale, 1.0);
        assert_eq!((out.scale_joint, out.unmet), (None, 0));
        assert!(
            max_abs(&(out.qdd_m - full)) < 1e-12 * full.norm(),
            "seed {seed}"
        );
    }
}

/// Task 3's avoidance pushes a joint inside the band back toward mid-range, harder the deeper,
/// and acts only in task 1's (and the swing task's) null space.
#[test]
fn avoidance_pushes_back_in_the_null_space() {
    let (lim, p) = (limits(), LimitParams::default());
    let a1 = joint_avoidance_accel(1.45, 0.0, -1.5, 1.5, &p);
    let a2 = joint_avoidance_accel(1.49, 0.0, -1.5, 1.5, &p);
    assert!(a2 < a1 && a1 < 0.0, "{a1} {a2}");
    assert!(
        joint_avoidance_accel(1.45, 1.0, -1.5, 1.5, &p) < a1,
        "damped toward the limit"
    );
    assert!(joint_avoidance_accel(-1.45, 0.0, -1.5, 1.5, &p) > 0.0);
    let case = Case::<1>::random(&mut Lcg(3));
    let mut theta = SVector::<f64, NJ>::zeros();
    theta[3] = 1.47;
    theta[15] = -1.46;
    let mut dh = case.qdd_dh;
    assert!(add_avoidance_accel(
        &mut dh.as_mut_slice()[6..],
        &theta,
        &SVector::zeros(),
        &lim,
        &p
    ));
    assert!(dh[6 + 3] < 0.0 && dh[6 + 15] > case.qdd_dh[6 + 15]);
    let mut ik = IkSingleSupport::<NV>::new();
    let with = ik
        .solve(&case.t1(), Some(&case.t2()), &dh, DEFAULT_DAMPING)
        .unwrap();
    let without = ik
        .solve(&case.t1(), Some(&case.t2()), &case.qdd_dh, DEFAULT_DAMPING)
        .unwrap();
    // solve() takes q̈_DH on the damped columns it was told (all by default): the change is in
    // the null space of both tasks.
    let dq = with - without;
    assert!(dq.norm() > 1e-3);
    assert!(case.task1_residual(&with) < 1e-9);
    assert!(max_abs(&(case.jm * dq)) < 1e-9);
}

/// The torques beyond their effort limit are clamped to it and reported joint by joint; within
/// the limits, or with the clamp off, they are left as they are and only the ratios reported.
#[test]
fn torques_beyond_the_limit_are_clamped_and_reported() {
    let lim = limits();
    let mut tau = [0.0; NJ];
    tau[2] = 12.0;
    tau[7] = -9.5;
    tau[9] = 8.9;
    let mut r = LimitReport::<NJ>::default();
    let mut t = tau;
    clamp_torques(&mut t, &lim, false, &mut r);
    assert_eq!(t, tau);
    assert_eq!(r.torque_clamped, 0);
    assert!((r.torque_ratio[2] - 12.0 / 9.0).abs() < 1e-15);
    clamp_torques(&mut t, &lim, true, &mut r);
    assert_eq!((t[2], t[7], t[9]), (9.0, -9.0, 8.9));
    assert_eq!(r.torque_clamped, (1 << 2) | (1 << 7));
    assert!(r.saturated());
    assert_eq!(r.worst()[2], (12.0 / 9.0, 2));
}

/// `task_scale` on hand-made cases: the tightest joint sets the scale and is named.
#[test]
fn task_scale_names_the_tightest_joint() {
    let mut b = AccelBounds::<NJ>::default();
    b.hi[4] = 1.0;
    b.lo[9] = -3.0;
    let x0 = [0.0; NJ];
    let mut d = [0.0; NJ];
    d[4] = 4.0;
    d[9] = -4.0;
    assert_eq!(task_scale(&x0, &d, &b), (0.25, Some(4)));
    d[4] = 0.5;
    assert_eq!(task_scale(&x0, &d, &b), (0.75, Some(9)));
    d[9] = 0.0;
    assert_eq!(task_scale(&x0, &d, &b), (1.0, None));
}

/// Setup checks of the parameters name the field (the limits themselves are checked where the
/// robot spec resolves them, `tests/integration/robot_spec.rs`).
#[test]
fn bad_parameters_are_refused_naming_the_field() {
    let p = LimitParams {
        braking_distance_rad: -1.0,
        ..LimitParams::default()
    };
    assert!(p
        .check()
        .unwrap_err()
        .contains("limits.braking_distance_rad"));
    let p: LimitParams = toml::from_str("velocity_horizon_s = 0.02").unwrap();
    assert_eq!(p.velocity_horizon_s, 0.02);
    assert!(toml::from_str::<LimitParams>("horizon = 1.0").is_err());
}
