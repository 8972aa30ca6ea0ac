//! Planner properties over seeded random gaits (`[walk]` gait fields drawn at random, the valid
//! ones kept): the desired VRP is continuous (its per-tick change shrinks with the tick, a jump
//! would not), the DCM comes to rest on the final VRP (the feet midpoint + the CoM offset), each
//! swing lands exactly on its footstep, and every stance holds the reach limit it was validated
//! against (recomputed here from the footsteps and the model's leg geometry).

#[allow(unused_imports)]
use crate::common;

use crate::common::{hoap2_spec, NJ, NV};
use dcmwalk::plan::walk_config::{leg_extension, resolve_nominal, LegReach};
use dcmwalk::plan::*;

/// splitmix64: a tiny seeded generator (no dependency).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn random_gait(rng: &mut Rng) -> WalkConfig {
    let t_step = rng.range(0.35, 1.0);
    let t_ds = rng.range(0.06, 0.3 * t_step);
    WalkConfig {
        n_steps: Some(1 + (rng.next() * 12.0) as usize),
        step_length: Some(rng.range(-0.12, 0.14)),
        lateral_step: Some(if rng.next() < 0.3 {
            rng.range(-0.03, 0.03)
        } else {
            0.0
        }),
        yaw_per_step_deg: Some(if rng.next() < 0.3 {
            rng.range(-20.0, 20.0)
        } else {
            0.0
        }),
        step_width: Some(rng.range(0.07, 0.11)),
        t_step: Some(t_step),
        t_ds: Some(t_ds),
        swing_height: Some(rng.range(0.005, 0.04)),
        heel_to_toe: Some(rng.next() < 0.25),
        ..Default::default()
    }
}

/// The largest change of the desired VRP between samples `dt` apart over the plan.
fn max_vrp_step(plan: &Plan, dt: f64) -> f64 {
    let mut prev = plan.sample(0.0).r_vrp_w;
    let mut m: f64 = 0.0;
    let mut t = dt;
    while t < plan.duration() + 0.1 {
        let v = plan.sample(t).r_vrp_w;
        m = m.max((v - prev).norm());
        prev = v;
        t += dt;
    }
    m
}

/// The largest hip–ankle distance over the leg length along the plan, the CoM recomputed with
/// another integrator (explicit Euler of ẋ = ω (ξ − x) at 0.5 ms).
fn worst_leg_extension(plan: &Plan, reach: &LegReach) -> f64 {
    let omega = plan.omega();
    let mut com = plan.initial_vrp();
    let mut t = 0.0;
    let mut worst: f64 = 0.0;
    while t <= plan.duration() {
        let s = plan.sample(t);
        let rot = rot_z(s.base.yaw);
        for (foot, side) in [(&s.left, 1.0), (&s.right, -1.0)] {
            let hip = com
                + rot * reach.hip_from_com
                + rot * nalgebra::Vector3::new(0.0, side * reach.hip_half_width, 0.0);
            let ankle = foot.r_w + nalgebra::Vector3::new(0.0, 0.0, reach.ankle_height);
            worst = worst.max((hip - ankle).norm() / reach.leg_length);
        }
        com += 5e-4 * omega * (s.xi_w - com);
        t += 5e-4;
    }
    worst
}

#[test]
fn random_valid_gaits_keep_the_plan_properties() {
    let mut rng = Rng(20261215);
    let (mut valid, mut refused) = (0, 0);
    for n in 0..120 {
        let g = random_gait(&mut rng);
        let (r, plan) = match resolve_nominal::<NJ, NV>(hoap2_spec(), &g) {
            Ok(x) => x,
            Err(_) => {
                refused += 1;
                continue;
            }
        };
        valid += 1;
        let plan = plan.expect("a gait has a plan");

        // VRP continuity: the largest change over 1 ms is bounded, and over 0.1 ms it is about a
        // tenth of it (a jump would be the same at both steps).
        let (m1, m01) = (max_vrp_step(&plan, 1e-3), max_vrp_step(&plan, 1e-4));
        assert!(m1 < 6e-3, "gait {n}: VRP moved {m1} m in one tick: {g:?}");
        assert!(
            m01 < 0.2 * m1 + 1e-9,
            "gait {n}: VRP jump: {m01} vs {m1}: {g:?}"
        );

        // The DCM ends at rest on the final VRP = last stance midpoint + CoM offset at z̄, the
        // offset turned to the last stance's heading (the mean of its feet's yaws; the initial
        // stance's is 0).
        let end = plan.sample(plan.duration());
        let f = r.footsteps.len();
        let (a, b) = (&r.footsteps[f - 1], &r.footsteps[f - 2]);
        let mid_end = 0.5 * (a.r_sole_w + b.r_sole_w);
        let heading = (a.yaw.sin() + b.yaw.sin()).atan2(a.yaw.cos() + b.yaw.cos());
        let offset = plan.initial_vrp()
            - (r.initial.midpoint_w() + nalgebra::Vector3::new(0.0, 0.0, r.params.z_bar));
        let want =
            mid_end + nalgebra::Vector3::new(0.0, 0.0, r.params.z_bar) + rot_z(heading) * offset;
        assert!((plan.final_dcm() - want).norm() < 1e-9, "gait {n}");
        assert!((end.xi_w - want).norm() < 1e-9, "gait {n}");
        assert!(end.xi_dot_w.norm() < 1e-9 && end.finished, "gait {n}");

        // Each swing lands on its footstep, at rest.
        for (i, s) in plan.swings().iter().enumerate() {
            let at = s.eval(s.t_touch);
            assert!(
                (at.r_w - r.footsteps[i].r_sole_w).norm() < 1e-12,
                "gait {n} step {i}"
            );
            assert!(at.v_w.norm() < 1e-12 && at.omega_w.norm() < 1e-12);
        }

        // Reach along the plan, recomputed with another integrator (explicit Euler of
        // ẋ = ω (ξ − x) at 0.5 ms): both hips within max_leg_extension of the straight leg
        // (+ 0.5 % for the integrators' difference).
        let worst = worst_leg_extension(&plan, &r.reach);
        // The planner's check (closed-form CoM, a fixed number of samples per phase) finds the
        // same largest extension as the dense Euler oracle.
        let e = leg_extension(&plan, &r.reach);
        assert!(
            (e.ratio - worst).abs() < 1e-3,
            "gait {n}: leg_extension {} vs the dense oracle {worst}",
            e.ratio
        );
        assert!(
            worst <= 0.95 * 1.005,
            "gait {n}: leg extension {worst}: {g:?}"
        );
        assert!(
            worst > 0.8,
            "gait {n}: the legs are bent in the crouch, not folded"
        );
    }
    // The draw covers both outcomes (the properties were checked on many plans).
    assert!(
        valid >= 40,
        "only {valid} valid gaits of {}",
        valid + refused
    );
    assert!(
        refused >= 5,
        "the limits refused only {refused} random gaits"
    );
}

/// HOAP-2's 90° turn in place: 4 × 22.5° (harness/gaits/turn_in_place.toml's footsteps).
fn turn_in_place() -> Plan {
    let g = WalkConfig {
        n_steps: Some(4),
        yaw_per_step_deg: Some(22.5),
        step_width: Some(0.09),
        ..Default::default()
    };
    let (_, plan) = resolve_nominal::<NJ, NV>(hoap2_spec(), &g).unwrap();
    plan.unwrap()
}

#[test]
fn base_yaw_reference_turns_smoothly_with_the_feet() {
    let plan = turn_in_place();
    assert!(plan.sample(0.0).base.yaw.abs() < 1e-12);
    let end = plan.sample(plan.duration());
    assert!((end.base.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    // Rate and acceleration are the derivatives of the yaw (central differences), the rotation
    // is R_z(yaw), and the yaw is the mean of the feet yaws at every sample.
    let h = 1e-6;
    let mut t = 0.01;
    let mut max_rate: f64 = 0.0;
    while t < plan.duration() {
        let (m, c, p) = (plan.sample(t - h), plan.sample(t), plan.sample(t + h));
        let fd_rate = (p.base.yaw - m.base.yaw) / (2.0 * h);
        let fd_acc = (p.base.omega_w.z - m.base.omega_w.z) / (2.0 * h);
        assert!((fd_rate - c.base.omega_w.z).abs() < 1e-5, "t {t}");
        assert!(
            (fd_acc - c.base.alpha_w.z).abs() < 1e-3 * (1.0 + fd_acc.abs()),
            "t {t}"
        );
        assert!((c.base.rot_w - rot_z(c.base.yaw)).norm() < 1e-12);
        assert!((c.base.yaw - 0.5 * (c.left.yaw + c.right.yaw)).abs() < 1e-12);
        max_rate = max_rate.max(c.base.omega_w.z.abs());
        t += 0.003;
    }
    // It really turns during the swings (not only at the end).
    assert!(max_rate > 0.3, "{max_rate}");
}

/// The constant CoM offset of the VRP waypoints (§10) is the body's: it turns with the robot.
/// On a 90° turn in place every single support's desired VRP sits where the first one does in
/// its sole's frame, and the final rest's is the end stance's midpoint plus the first stance's
/// offset turned by 90° (before: the offset stayed in world x, 12 mm sideways across HOAP-2's
/// turned soles, 30 mm across G1's: docs/walking.md "Turning").
#[test]
fn vrp_offset_turns_with_the_stance() {
    let plan = turn_in_place();
    let in_sole = |s: &PlanSample, f: &FootRef| rot_z(f.yaw).transpose() * (s.r_vrp_w - f.r_w);
    let (mut first, mut checked) = (None, 0);
    let mut t = 0.0;
    while t < plan.duration() {
        let s = plan.sample(t);
        let stance = match s.support {
            Support::Left => Some(&s.left),
            Support::Right => Some(&s.right),
            Support::Both => None,
        };
        if let Some(f) = stance {
            let local = in_sole(&s, f);
            let first = *first.get_or_insert(local);
            assert!(
                (local - first).norm() < 1e-9,
                "t {t}: {local:?} vs {first:?}"
            );
            checked += 1;
        }
        t += 0.01;
    }
    assert!(checked > 100, "{checked} single-support samples");
    let first: nalgebra::Vector3<f64> = first.unwrap();
    assert!(
        first.x.abs() > 5e-3,
        "HOAP-2's offset is ahead/behind the sole: {first:?}"
    );
    let end = plan.sample(plan.duration());
    let mid = 0.5 * (end.left.r_w + end.right.r_w);
    let rest = rot_z(end.left.yaw).transpose() * (plan.final_dcm() - mid);
    let start = plan.sample(0.0);
    let mid0 = 0.5 * (start.left.r_w + start.right.r_w);
    assert!((end.left.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!(
        (rest - (plan.initial_vrp() - mid0)).norm() < 1e-9,
        "{rest:?}"
    );
}
