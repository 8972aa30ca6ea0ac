//! Walking pattern tests (method.md §3, §10) against independent oracles: forward integration
//! of the DCM dynamics, finite differences, the box layout, exact identities.

#[allow(unused_imports)] // the shared helpers' re-exports this test does not use
use crate::common;

use crate::common::hoap2_sole;
use dcmwalk::plan::*;
use nalgebra::Vector3;

const Z_BAR: f64 = 0.240;
/// A CoM offset from the feet midpoint like HOAP-2's (behind the ankles, a bit to the left).
fn r_com0(initial: &InitialFeet) -> Vector3<f64> {
    initial.midpoint_w() + Vector3::new(-0.0123, 0.0004, Z_BAR)
}

fn flat_plan() -> (Plan, Vector3<f64>) {
    let initial = common::hoap2_initial_feet();
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let c0 = r_com0(&initial);
    (
        Plan::new(&PlanParams::flat(Z_BAR, common::G), &initial, &steps, &c0).unwrap(),
        c0,
    )
}

fn stairs_plan() -> (Plan, Vector3<f64>, Vec<StairBox>) {
    let initial = common::hoap2_initial_feet();
    let sp = StairsParams::paper(initial, &common::hoap2_sole());
    let steps = stairs(&sp).unwrap();
    let c0 = r_com0(&initial);
    (
        Plan::new(&PlanParams::stairs(Z_BAR, common::G), &initial, &steps, &c0).unwrap(),
        c0,
        stairs_boxes(&sp).unwrap(),
    )
}

fn ht_plan() -> (Plan, Vector3<f64>) {
    let initial = common::hoap2_initial_feet();
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let c0 = r_com0(&initial);
    let params = PlanParams {
        heel_to_toe: Some(HeelToe::default()),
        ..PlanParams::flat(Z_BAR, common::G)
    };
    (Plan::new(&params, &initial, &steps, &c0).unwrap(), c0)
}

fn all_plans() -> Vec<(&'static str, Plan)> {
    vec![
        ("flat", flat_plan().0),
        ("stairs", stairs_plan().0),
        ("flat heel-to-toe", ht_plan().0),
    ]
}

/// Samples at `dt` from 0 to `duration + 0.5 s`.
fn times(plan: &Plan, dt: f64) -> impl Iterator<Item = f64> {
    let n = ((plan.duration() + 0.5) / dt).ceil() as usize;
    (0..=n).map(move |k| k as f64 * dt)
}

#[test]
fn scenarios_have_the_paper_layout() {
    let initial = common::hoap2_initial_feet();
    let f = flat(&FlatParams::paper(initial)).unwrap();
    assert_eq!(f.len(), 8);
    for (k, s) in f.iter().enumerate().take(7) {
        assert!((s.r_sole_w.x - 0.1 * (k + 1) as f64).abs() < 1e-12);
    }
    assert!((f[7].r_sole_w.x - 0.70).abs() < 1e-12 && f[7].side != f[6].side);

    let sp = StairsParams::paper(initial, &common::hoap2_sole());
    let s = stairs(&sp).unwrap();
    assert_eq!(s.len(), 16);
    let expect_mm = [
        0, 20, 40, 60, 80, 100, 120, 120, 100, 80, 60, 40, 20, 0, 0, 0,
    ];
    for (k, st) in s.iter().enumerate() {
        assert!(
            (st.r_sole_w.z - expect_mm[k] as f64 * 1e-3).abs() < 1e-12,
            "k={}",
            k + 1
        );
        let x = 0.07 * (k + 1).min(15) as f64;
        assert!((st.r_sole_w.x - x).abs() < 1e-12);
        assert!((st.r_sole_w.y.abs() - 0.039).abs() < 1e-12);
    }
    assert!((s[15].r_sole_w.x - 1.05).abs() < 1e-12);
    let boxes = stairs_boxes(&sp).unwrap();
    assert_eq!(boxes.len(), 12);
    let b0 = boxes[0].to_array();
    let want = [0.149, -0.05, 0.0, 0.1, 0.1, 0.02];
    assert!(
        b0.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
        "{b0:?}"
    );
}

/// Every footstep on a tread above the ground lies wholly on the top of its box, at the top's
/// height; every footstep on the ground (and the initial feet) touches no box. This checks the
/// lateral box positions (±0.05 m) against the stance width (soles at ±0.039 m).
#[test]
fn stairs_footsteps_sit_on_their_boxes() {
    let (plan, _, boxes) = stairs_plan();
    let initial = common::hoap2_initial_feet();
    let mut feet: Vec<Footstep> = plan.footsteps().to_vec();
    feet.push(initial.left);
    feet.push(initial.right);
    let mut min_margin = f64::INFINITY;
    let sole = hoap2_sole();
    for f in &feet {
        let (x0, x1) = (f.r_sole_w.x + sole.x_min, f.r_sole_w.x + sole.x_max);
        let (y0, y1) = (f.r_sole_w.y + sole.y_min, f.r_sole_w.y + sole.y_max);
        let mut on = 0;
        for b in &boxes {
            let (bx0, bx1) = (
                b.centre_w.x - 0.5 * b.size[0],
                b.centre_w.x + 0.5 * b.size[0],
            );
            let (by0, by1) = (
                b.centre_w.y - 0.5 * b.size[1],
                b.centre_w.y + 0.5 * b.size[1],
            );
            let overlaps = x0 < bx1 && x1 > bx0 && y0 < by1 && y1 > by0;
            if overlaps {
                on += 1;
                let m = (x0 - bx0).min(bx1 - x1).min(y0 - by0).min(by1 - y1);
                min_margin = min_margin.min(m);
                assert!(m > 0.0, "foot {:?} hangs over a box edge", f);
                assert!((b.top_z() - f.r_sole_w.z).abs() < 1e-12);
            }
        }
        if f.r_sole_w.z > 1e-9 {
            assert_eq!(on, 1, "raised foot {:?} not on exactly one box", f);
        } else {
            assert_eq!(on, 0, "ground foot {:?} overlaps a box", f);
        }
    }
    eprintln!(
        "stairs: min sole-to-box-edge margin {:.1} mm",
        min_margin * 1e3
    );
    assert!(min_margin >= 0.001 - 1e-12);
}

/// Independent oracle for the recursion: integrate (4) `ξ̇ = ω (ξ − r_vrp)` forward (RK4)
/// through the piecewise-constant VRP from `ξ_ini` of the first segment: the DCM must arrive at
/// the final VRP, and each segment must end at its `ξ_eos`.
#[test]
fn recursion_ends_at_the_final_vrp() {
    for (name, plan) in all_plans() {
        let w = plan.omega();
        let wps = plan.waypoints();
        let eos = plan.xi_eos();
        assert_eq!(eos.last().copied(), Some(plan.final_dcm()));
        let mut start = xi_ini(&wps[0].r_vrp_w, &eos[0], w, wps[0].duration);
        let mut xi = start;
        for (seg, e) in wps.iter().zip(eos) {
            // Each segment from the previous segment's end (the dynamics diverge: integrating
            // the whole walk in one go would amplify round-off by e^(ω·4 s)).
            xi = start;
            let n = 2000;
            let h = seg.duration / n as f64;
            let f = |x: Vector3<f64>| w * (x - seg.r_vrp_w);
            for _ in 0..n {
                let k1 = f(xi);
                let k2 = f(xi + 0.5 * h * k1);
                let k3 = f(xi + 0.5 * h * k2);
                let k4 = f(xi + h * k3);
                xi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            assert!(
                (xi - e).norm() < 1e-10,
                "{name}: segment end {}",
                (xi - e).norm()
            );
            start = *e;
        }
        assert!((xi - plan.final_dcm()).norm() < 1e-9, "{name}");
        let end = plan.sample(plan.duration());
        assert!((end.xi_w - plan.final_dcm()).norm() < 1e-12, "{name}");
        assert!(end.xi_dot_w.norm() < 1e-12 && end.finished, "{name}");
    }
}

#[test]
fn final_dcm_is_at_the_scenario_target() {
    let (plan, c0) = flat_plan();
    let off = c0 - common::hoap2_initial_feet().midpoint_w();
    let target = Vector3::new(0.70, 0.0, 0.0) + off;
    assert!((plan.final_dcm() - target).norm() < 1e-12);
    let (plan, c0, _) = stairs_plan();
    let off = c0 - common::hoap2_initial_feet().midpoint_w();
    let target = Vector3::new(1.05, 0.0, 0.0) + off;
    assert!((plan.final_dcm() - target).norm() < 1e-12);
    let s = plan.sample(1e9);
    assert!(s.finished && s.support == Support::Both);
    assert!((s.r_vrp_w - target).norm() < 1e-12 && (s.xi_w - target).norm() < 1e-12);
}

/// The VRP of the initial double support, before the first blend, is exactly the initial CoM
/// (no start transient), and the first single support starts at 1.05 s (§10).
#[test]
fn initial_vrp_is_the_initial_com() {
    for (name, plan) in all_plans() {
        let c0 = r_com0(&common::hoap2_initial_feet());
        for t in [-1.0, 0.0, 0.2, 0.4 - 1e-12, 0.4] {
            let s = plan.sample(t);
            assert_eq!(s.r_vrp_w, c0, "{name} t={t}");
            assert_eq!(s.xi_w, c0, "{name} t={t}");
            assert_eq!(s.support, Support::Both);
        }
        assert!((plan.swings()[0].t_lift - 1.05).abs() < 1e-12, "{name}");
    }
}

/// Finite differences of the sampled DCM: `ξ̇ = ω (ξ − r_vrp)` on the exponential phases
/// (equation (4)), and `d/dt ξ = ξ̇`, `d/dt ξ̇ = ξ̈` everywhere away from phase boundaries.
#[test]
fn dcm_dynamics_hold_on_samples() {
    for (name, plan) in all_plans() {
        let w = plan.omega();
        let h = 1e-5;
        let mut n_exp = 0;
        let mut worst = 0.0f64;
        for t in times(&plan, 0.0037) {
            let boundary = plan
                .phases()
                .iter()
                .any(|p| (p.t_start - t).abs() < 2.0 * h);
            if boundary {
                continue;
            }
            let s = plan.sample(t);
            let (a, b) = (plan.sample(t - h), plan.sample(t + h));
            let fd = (b.xi_w - a.xi_w) / (2.0 * h);
            let fdd = (b.xi_dot_w - a.xi_dot_w) / (2.0 * h);
            let e1 = (fd - s.xi_dot_w).norm();
            let e2 = (fdd - s.xi_ddot_w).norm();
            worst = worst.max(e1);
            assert!(e1 < 1e-6, "{name} t={t}: dξ/dt - ξ̇ = {e1}");
            assert!(e2 < 1e-4, "{name} t={t}: dξ̇/dt - ξ̈ = {e2}");
            if s.phase_kind == PhaseKind::Exp {
                n_exp += 1;
                let law = w * (s.xi_w - s.r_vrp_w);
                assert!((fd - law).norm() < 1e-6, "{name} t={t}: eq (4)");
            }
        }
        assert!(n_exp > 100, "{name}: {n_exp} exponential samples");
        eprintln!("{name}: max |fd ξ − ξ̇| {worst:.2e} m/s");
    }
}

/// ξ, ξ̇, ξ̈ continuous across every phase boundary (left limit vs right value).
#[test]
fn dcm_is_c2_across_phase_boundaries() {
    for (name, plan) in all_plans() {
        let w = plan.omega();
        let ph = plan.phases();
        for k in 1..ph.len() {
            let tb = ph[k].t_start;
            let left = ph[k - 1].segment.state(w, ph[k - 1].t_start, tb);
            let right = ph[k].segment.state(w, ph[k].t_start, tb);
            for d in 0..3 {
                let e = (left[d] - right[d]).norm();
                assert!(
                    e < 1e-9,
                    "{name}: boundary {k} at {tb}, derivative {d}: {e}"
                );
            }
            assert!((ph[k - 1].t_end - tb).abs() < 1e-12, "{name}: gap at {k}");
        }
    }
}

/// Over the whole plan sampled at 1 ms and at 0.5 ms: per-tick VRP change, its second
/// difference (a velocity jump of Δv shows as Δv·dt), DCM change per tick.
#[test]
fn vrp_and_dcm_are_smooth() {
    for (name, plan) in all_plans() {
        for dt in [1e-3, 0.5e-3] {
            let mut prev: Option<PlanSample> = None;
            let mut prev_dv = Vector3::zeros();
            let (mut max_dv, mut max_d2v, mut max_dxi, mut max_dxid) =
                (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for t in times(&plan, dt) {
                let s = plan.sample(t);
                if let Some(p) = prev {
                    let dv = s.r_vrp_w - p.r_vrp_w;
                    max_dv = max_dv.max(dv.norm());
                    max_d2v = max_d2v.max((dv - prev_dv).norm());
                    prev_dv = dv;
                    max_dxi = max_dxi.max((s.xi_w - p.xi_w).norm());
                    max_dxid = max_dxid.max((s.xi_dot_w - p.xi_dot_w).norm());
                }
                prev = Some(s);
            }
            eprintln!(
                "{name} dt={:.1} ms: max |Δr_vrp| {:.3} mm, max |Δ²r_vrp| {:.4} mm, max |Δξ| {:.3} mm, max |Δξ̇| {:.2} mm/s",
                dt * 1e3,
                max_dv * 1e3,
                max_d2v * 1e3,
                max_dxi * 1e3,
                max_dxid * 1e3
            );
            // ≤ 1 mm per 0.5 ms (the §10 figure); ≤ 2 mm per 1 ms tick.
            assert!(max_dv <= 2.0 * dt, "{name}: VRP step {max_dv}");
            // Bounded VRP acceleration (≤ 200 m/s²); C¹ at the boundaries is the C² DCM test.
            assert!(
                max_d2v <= 200.0 * dt * dt,
                "{name}: VRP acceleration {max_d2v}"
            );
            assert!(max_dxi <= 1e-3 * dt * 1e3, "{name}: DCM step {max_dxi}");
        }
    }
}

/// On the flat walk the transition VRP travel (foot to foot, 127 mm in 0.1 s) has a lower
/// bound of 1.27 mm per ms; the stairs (107 mm in 0.2 s) stay under 1 mm per 1 ms tick.
#[test]
fn stairs_vrp_moves_at_most_1mm_per_tick() {
    let (plan, _, _) = stairs_plan();
    let mut prev = plan.sample(0.0).r_vrp_w;
    let mut max_dv = 0.0f64;
    for t in times(&plan, 1e-3) {
        let v = plan.sample(t).r_vrp_w;
        max_dv = max_dv.max((v - prev).norm());
        prev = v;
    }
    assert!(max_dv <= 1e-3, "stairs VRP step per ms {max_dv}");
}

/// The contact switch follows the plan: single support exactly inside (t_lift, t_touch) of
/// each footstep, on the other foot; the stance VRP is z̄ + offset above the stance sole.
#[test]
fn contact_timeline_follows_the_plan() {
    for (name, plan) in [("flat", flat_plan().0), ("stairs", stairs_plan().0)] {
        let off = r_com0(&common::hoap2_initial_feet()) - common::hoap2_initial_feet().midpoint_w();
        let sw = plan.swings();
        for (i, s) in sw.iter().enumerate() {
            let side = plan.footsteps()[i].side;
            let mid = plan.sample(0.5 * (s.t_lift + s.t_touch));
            let want = match side {
                Side::Left => Support::Right,
                Side::Right => Support::Left,
            };
            assert_eq!(mid.support, want, "{name} step {}", i + 1);
            assert_eq!(mid.step, i + 1);
            assert!(!mid.foot(side).contact && mid.foot(side.other()).contact);
            let stance = mid.foot(side.other()).r_w;
            assert!(
                (mid.r_vrp_w - (stance + off)).norm() < 1e-12,
                "{name} stance VRP"
            );
            // Single support on [t_lift, t_touch).
            assert_eq!(plan.sample(s.t_lift - 1e-9).support, Support::Both);
            assert_eq!(plan.sample(s.t_lift).support, want);
            assert_eq!(plan.sample(s.t_touch).support, Support::Both);
            assert_eq!(plan.sample(s.t_touch - 1e-9).support, want);
            if i > 0 {
                assert!((s.t_lift - sw[i - 1].t_touch - plan_ds(name)).abs() < 1e-12);
            }
        }
        let last = plan.sample(plan.duration() + 1.0);
        let fs = plan.footsteps();
        assert_eq!(
            last.foot(fs[fs.len() - 1].side).r_w,
            fs[fs.len() - 1].r_sole_w
        );
        assert_eq!(
            last.foot(fs[fs.len() - 2].side).r_w,
            fs[fs.len() - 2].r_sole_w
        );
    }
}

fn plan_ds(name: &str) -> f64 {
    if name == "flat" {
        0.1
    } else {
        0.2
    }
}

/// Swing: starts and ends on the footsteps with zero velocity and acceleration; velocity and
/// acceleration are the finite differences of the sampled position; apex as specified.
#[test]
fn swing_foot_trajectories() {
    for (name, plan) in all_plans() {
        let mut apex_flat = 0.0f64;
        for (i, s) in plan.swings().iter().enumerate() {
            let side = s.to.side;
            let at_lift = plan.sample(s.t_lift + 1e-9);
            let at_touch = plan.sample(s.t_touch - 1e-9);
            let a = at_lift.foot(side);
            let b = at_touch.foot(side);
            assert!((a.r_w - s.from.r_sole_w).norm() < 1e-12, "{name} {i}");
            assert!((b.r_w - s.to.r_sole_w).norm() < 1e-12, "{name} {i}");
            for f in [a, b] {
                assert!(
                    f.v_w.norm() < 1e-6 && f.a_w.norm() < 1e-3,
                    "{name} {i}: {f:?}"
                );
                assert_eq!(f.omega_w, Vector3::zeros());
                assert_eq!(f.alpha_w, Vector3::zeros());
            }
            // The previous placement of this foot is where it lifts from.
            if i >= 2 {
                assert_eq!(s.from, plan.footsteps()[i - 2]);
            }
            let h = 1e-5;
            let n = 50;
            for k in 1..n {
                // Off the u-window edges of the stairs profile (jerk steps there).
                let t = s.t_lift + (s.t_touch - s.t_lift) * (k as f64 + 0.5) / n as f64;
                let f0 = *plan.sample(t).foot(side);
                let fm = *plan.sample(t - h).foot(side);
                let fp = *plan.sample(t + h).foot(side);
                assert!(((fp.r_w - fm.r_w) / (2.0 * h) - f0.v_w).norm() < 1e-6);
                assert!(((fp.v_w - fm.v_w) / (2.0 * h) - f0.a_w).norm() < 1e-4);
                assert_eq!(f0.rot_w, rot_z(0.0));
            }
            if (s.from.r_sole_w.z - s.to.r_sole_w.z).abs() < 1e-12 {
                let mid = plan.sample(0.5 * (s.t_lift + s.t_touch));
                apex_flat = apex_flat.max(mid.foot(side).r_w.z - s.from.r_sole_w.z);
            }
        }
        eprintln!(
            "{name}: swing apex above level treads {:.2} mm",
            apex_flat * 1e3
        );
        let want = if name == "stairs" { 0.010 } else { 0.020 };
        assert!((apex_flat - want).abs() < 2e-5, "{name}: apex {apex_flat}");
    }
}

/// The stairs swing paths clear every box: whenever the sole rectangle overlaps a box's
/// footprint, the sole is not below the box top. Reports the smallest clearance while the foot
/// crosses an edge (overlapping a box it neither lifts from nor lands on).
#[test]
fn stairs_swing_clears_every_box_edge() {
    let (plan, _, boxes) = stairs_plan();
    let mut min_cross = f64::INFINITY;
    let mut min_any = f64::INFINITY;
    let mut n_overlap = 0;
    let sole = hoap2_sole();
    for s in plan.swings() {
        let steps = ((s.t_touch - s.t_lift) / 1e-4).round() as usize;
        for k in 0..=steps {
            let t = s.t_lift + (s.t_touch - s.t_lift) * k as f64 / steps as f64;
            let f = s.eval(t);
            let (x0, x1) = (f.r_w.x + sole.x_min, f.r_w.x + sole.x_max);
            let (y0, y1) = (f.r_w.y + sole.y_min, f.r_w.y + sole.y_max);
            for b in &boxes {
                let (bx0, bx1) = (
                    b.centre_w.x - 0.5 * b.size[0],
                    b.centre_w.x + 0.5 * b.size[0],
                );
                let (by0, by1) = (
                    b.centre_w.y - 0.5 * b.size[1],
                    b.centre_w.y + 0.5 * b.size[1],
                );
                if x0 < bx1 && x1 > bx0 && y0 < by1 && y1 > by0 {
                    n_overlap += 1;
                    let c = f.r_w.z - b.top_z();
                    assert!(c >= -1e-12, "sole {c} m below a box top at t={t}");
                    min_any = min_any.min(c);
                    // Crossing: the foot is over this box only partly.
                    let inside = x0 >= bx0 && x1 <= bx1;
                    if !inside {
                        min_cross = min_cross.min(c);
                    }
                }
            }
        }
    }
    eprintln!(
        "stairs: {n_overlap} overlapping samples, min clearance {:.3} mm, min while crossing a box edge {:.2} mm",
        min_any * 1e3,
        min_cross * 1e3
    );
    assert!(n_overlap > 0);
    assert!(
        min_cross >= 0.005,
        "edge crossed {min_cross} m above the box top"
    );
}

#[test]
fn sample_is_defined_for_odd_times() {
    let (plan, c0) = flat_plan();
    let odd = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -1e300,
        -0.0,
        f64::MIN_POSITIVE,
        f64::MAX,
        1e15,
        plan.duration(),
        plan.duration() - 1e-15,
    ];
    for t in odd {
        let s = plan.sample(t);
        let vals = [
            s.xi_w,
            s.xi_dot_w,
            s.xi_ddot_w,
            s.r_vrp_w,
            s.left.r_w,
            s.right.a_w,
        ];
        assert!(
            vals.iter().all(|v| v.iter().all(|x| x.is_finite())),
            "t={t}"
        );
        assert!(s.t.is_finite() || t == f64::INFINITY, "t={t}");
    }
    let nan = plan.sample(f64::NAN);
    assert!(!nan.time_valid && nan.t == 0.0 && nan.r_vrp_w == c0 && !nan.finished);
    let inf = plan.sample(f64::INFINITY);
    assert!(inf.time_valid && inf.finished && inf.xi_w == plan.final_dcm());
    assert!(inf.phase_kind == PhaseKind::Rest && inf.step == plan.n_steps());
    assert_eq!(plan.sample(-5.0), plan.sample(0.0));
    // Every phase boundary, and just around it.
    for p in plan.phases() {
        for t in [p.t_start, p.t_start - 1e-12, p.t_start + 1e-12, p.t_end] {
            let s = plan.sample(t);
            assert!(s.xi_w.iter().all(|x| x.is_finite()));
        }
    }
}

#[test]
fn setup_errors_name_the_cause() {
    let initial = common::hoap2_initial_feet();
    let c0 = r_com0(&initial);
    let p = PlanParams::flat(Z_BAR, common::G);
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    assert_eq!(
        Plan::new(&p, &initial, &[], &c0).unwrap_err(),
        PlanError::NoSteps
    );
    let mut many = Vec::new();
    for k in 0..(MAX_STEPS + 1) {
        let side = if k % 2 == 0 { Side::Left } else { Side::Right };
        many.push(Footstep::new(side, Vector3::new(0.05 * k as f64, 0.0, 0.0)));
    }
    assert_eq!(
        Plan::new(&p, &initial, &many, &c0).unwrap_err(),
        PlanError::TooManySteps {
            count: MAX_STEPS + 1,
            max: MAX_STEPS
        }
    );
    assert!(Plan::new(&p, &initial, &many[..MAX_STEPS], &c0).is_ok());
    let mut same = steps.clone();
    same[3].side = same[2].side;
    assert_eq!(
        Plan::new(&p, &initial, &same, &c0).unwrap_err(),
        PlanError::SameSideTwice { index: 3 }
    );
    let mut nan = steps.clone();
    nan[1].yaw = f64::NAN;
    assert_eq!(
        Plan::new(&p, &initial, &nan, &c0).unwrap_err(),
        PlanError::NonFiniteFootstep {
            index: 1,
            field: "yaw"
        }
    );
    let bad = PlanParams { t_ds: 0.6, ..p };
    let e = Plan::new(&bad, &initial, &steps, &c0).unwrap_err();
    assert!(
        matches!(e, PlanError::BadParam { field: "t_ds", .. }),
        "{e}"
    );
    let high = c0 + Vector3::new(0.0, 0.0, 0.01);
    assert!(matches!(
        Plan::new(&p, &initial, &steps, &high).unwrap_err(),
        PlanError::ComHeightMismatch { .. }
    ));
    let fp = FlatParams {
        distance: 0.75,
        ..FlatParams::paper(initial)
    };
    assert!(matches!(
        flat(&fp).unwrap_err(),
        PlanError::BadParam {
            field: "distance",
            ..
        }
    ));
    assert!(e.to_string().contains("t_ds"));
}

/// Heel-to-toe: the stance VRP moves from the heel to the toe point during single support.
#[test]
fn heel_to_toe_moves_the_vrp_along_the_sole() {
    let (plan, c0) = ht_plan();
    let off = c0 - common::hoap2_initial_feet().midpoint_w();
    let ht = HeelToe::default();
    assert_eq!(plan.waypoints().len(), 2 * plan.n_steps());
    let s = plan.swings()[3];
    let stance_side = s.to.side.other();
    let early = plan.sample(s.t_lift + 0.02);
    let late = plan.sample(s.t_touch - 0.02);
    let stance = early.foot(stance_side).r_w;
    let inward = -stance_side.sign() * ht.inward;
    let heel = stance + off + Vector3::new(ht.heel_x, inward, 0.0);
    let toe = stance + off + Vector3::new(ht.toe_x, inward, 0.0);
    assert!(
        (early.r_vrp_w - heel).norm() < 1e-12,
        "{:?}",
        early.r_vrp_w - heel
    );
    assert!(
        (late.r_vrp_w - toe).norm() < 1e-12,
        "{:?}",
        late.r_vrp_w - toe
    );
}

/// Where the VRP goes during the blends, as a fraction s of the way from the old waypoint
/// to the new one and the distance off that line: every double-support blend (and the last
/// one) moves it monotonically along the foot-to-foot segment, s ∈ [0, 1], so it stays inside
/// the support polygon; the first blend from rest first steps back (toward the swing foot,
/// between the feet) by a bounded amount.
#[test]
fn vrp_blends_stay_between_the_feet() {
    for (name, plan) in all_plans() {
        let ph = plan.phases();
        let blends: Vec<usize> = (0..ph.len())
            .filter(|&k| ph[k].segment.kind() == PhaseKind::Blend)
            .collect();
        let vrp_before = |k: usize| match ph[k - 1].segment {
            DcmSegment::Rest { r_vrp_w } | DcmSegment::Exp { r_vrp_w, .. } => r_vrp_w,
            DcmSegment::Blend { .. } => panic!("two blends in a row"),
        };
        let vrp_after = |k: usize| match ph[k + 1].segment {
            DcmSegment::Rest { r_vrp_w } | DcmSegment::Exp { r_vrp_w, .. } => r_vrp_w,
            DcmSegment::Blend { .. } => panic!("two blends in a row"),
        };
        let mut off_max = 0.0f64;
        for (i, &k) in blends.iter().enumerate() {
            let (a, b) = (vrp_before(k), vrp_after(k));
            let d = b - a;
            let (mut lo, mut hi, mut off) = (0.0f64, 1.0f64, 0.0f64);
            for j in 0..=400 {
                let t = ph[k].t_start + (ph[k].t_end - ph[k].t_start) * j as f64 / 400.0;
                let v = plan.sample(t).r_vrp_w;
                let s = (v - a).dot(&d) / d.norm_squared();
                lo = lo.min(s);
                hi = hi.max(s);
                off = off.max(((v - a) - s * d).norm());
            }
            if i == 0 {
                eprintln!(
                    "{name}: first blend VRP s ∈ [{lo:.3}, {hi:.3}] of {:.1} mm, {:.2} mm off line",
                    d.norm() * 1e3,
                    off * 1e3
                );
                assert!(lo > -0.2 && hi <= 1.0 + 1e-9 && off < 5e-4, "{name}");
            } else {
                assert!(
                    lo > -1e-9 && hi < 1.0 + 1e-9,
                    "{name} blend {k}: [{lo}, {hi}]"
                );
                // Not exactly on the line (the blend's end states carry the future waypoints
                // through ξ_eos), but within micrometres.
                off_max = off_max.max(off);
                assert!(off < 1e-5, "{name} blend {k}: {off} off the line");
            }
        }
        eprintln!(
            "{name}: later blends max {:.4} µm off the foot-to-foot line",
            off_max * 1e6
        );
    }
}
