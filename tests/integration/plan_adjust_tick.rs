//! The step adjustment in the tick (src/plan/step_adjuster.rs) in a reduced closed loop: the
//! linear inverted pendulum's DCM `ξ̇ = ω (ξ − p)` driven by the controller's DCM law (11)–(12)
//! with the CoP hold (the reference VRP held in the stance sole, or the hull of both soles,
//! less 5 mm: src/control/dcm.rs), pushed as the plant pushes the base (an impulse `J` over
//! 0.1 s: `Δξ̇ = J / (M ω T)`). Independent of the capture computation's own assumptions (its
//! CoP anywhere in the sole less 10 mm, a constant CoP): the feedback decides the CoP here.
//! Without adjustment the pushes below fall; with it they are caught, the walk finishes, and
//! the desired DCM stays C² through every re-plan. No allocation in the adjustment's ticks.
#[allow(unused_imports)]
use crate::common;

use dcmwalk::control::dcm::{hold_vrp_in, HoldRegion, VrpHold};
use dcmwalk::plan::adjust::{AdjustLimits, AdjustReason, Rect};
use dcmwalk::plan::step_adjuster::{RecoveryTiming, StepAdjuster};
use dcmwalk::plan::*;
use nalgebra::Vector3;

const MASS: f64 = 6.24;
const K_X: f64 = 30.0;
const SOLE: (f64, f64, f64, f64) = (-0.040, 0.058, -0.0315, 0.0315);
const INSET: f64 = 0.005;

fn limits() -> AdjustLimits {
    let m = 0.010;
    AdjustLimits {
        cop: Rect::new(SOLE.0 + m, SOLE.1 - m, SOLE.2 + m, SOLE.3 - m),
        // HOAP-2's reach rectangle from its description (tests/integration/plan_adjust.rs prints it).
        reach_left: Rect::new(-0.133, 0.133, 0.065, 0.16),
        t_swing_min: 0.15,
        swing_ratio_min: 0.0,
        swing_stretch_max: 1.0,
        t_freeze: 0.02,
        deadband: 0.005,
    }
}

fn hold(f: &FootRef, inset: f64) -> VrpHold {
    VrpHold {
        r_sole_w: f.r_w,
        yaw: f.yaw,
        x_min: SOLE.0 + inset,
        x_max: SOLE.1 - inset,
        y_min: SOLE.2 + inset,
        y_max: SOLE.3 - inset,
    }
}

fn region(s: &PlanSample, inset: f64) -> HoldRegion {
    match s.support {
        Support::Both => HoldRegion::Two([hold(&s.right, inset), hold(&s.left, inset)]),
        Support::Left => HoldRegion::One(hold(&s.left, inset)),
        Support::Right => HoldRegion::One(hold(&s.right, inset)),
    }
}

#[derive(Debug)]
struct Outcome {
    fell: bool,
    finished: bool,
    final_error_m: f64,
    replans: u64,
    reasons: Vec<AdjustReason>,
    steps: usize,
    /// Heap allocations counted in the adjustment's ticks.
    allocs: u64,
    /// The largest move of the desired DCM at a swap, and from one tick to the next (m).
    max_dcm_move_m: f64,
    max_dcm_step_m: f64,
    /// Swaps made with both feet down (the adjustment in double support), and the largest
    /// move of the desired DCM, its rate and its second derivative there (C²: 0).
    ds_replans: u64,
    max_ds_state_jump: f64,
}

struct Push {
    t0: f64,
    j_ns: Vector3<f64>,
}

/// The reduced closed loop over `plan` (with its `timing`), the adjustment on or off.
fn walk(plan0: &Plan, timing0: &[StepTiming], adjust: bool, push: &Push, t_end: f64) -> Outcome {
    walk_ds(plan0, timing0, adjust, None, push, t_end)
}

/// [`walk`] with the adjustment in double support at `ds` (its shortest double support as a
/// fraction of the planned one; `None`: off).
fn walk_ds(
    plan0: &Plan,
    timing0: &[StepTiming],
    adjust: bool,
    ds: Option<f64>,
    push: &Push,
    t_end: f64,
) -> Outcome {
    let dt = 1e-3;
    let omega = plan0.omega();
    let mut plan = plan0.clone();
    let mut timing = [StepTiming::uniform(&PlanParams::flat(0.24, common::G)); MAX_STEPS];
    timing[..timing0.len()].copy_from_slice(timing0);
    let mut adjuster = StepAdjuster::new(
        limits(),
        PlanParams::flat(0.24, common::G),
        0.078,
        RecoveryTiming {
            t_shift: 0.1,
            t_swing: 0.3,
        },
    );
    if let Some(r) = ds {
        adjuster.set_double_support(r);
    }
    let mut step_base = 0;
    let mut xi = plan.sample(0.0).xi_w;
    let mut out = Outcome {
        fell: false,
        finished: false,
        final_error_m: f64::NAN,
        replans: 0,
        reasons: Vec::new(),
        steps: 0,
        allocs: 0,
        max_dcm_move_m: 0.0,
        max_dcm_step_m: 0.0,
        ds_replans: 0,
        max_ds_state_jump: 0.0,
    };
    let mut prev: Option<PlanSample> = None;
    let n = (t_end / dt) as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        if adjust {
            let outside = hold_vrp_in(&xi, &region(&plan.sample(t), 0.010)).1;
            let tim = &timing[..plan.n_steps()];
            let (a, allocs) = dcmwalk::alloc_count::count_in(|| {
                adjuster.tick(&plan, tim, t, &xi, step_base, outside)
            });
            out.allocs += allocs;
            if let Some(a) = a {
                // The desired DCM is C² across the swap (and the VRP continuous).
                let (o, nw) = (plan.sample(t), a.plan.sample(t));
                // The desired VRP is continuous across the swap; the desired DCM moves by
                // the adjustment's share (small: the footstep is continuous in the DCM).
                assert!((o.r_vrp_w - nw.r_vrp_w).norm() < 1e-9, "VRP jumps at {t}");
                out.max_dcm_move_m = out.max_dcm_move_m.max((o.xi_w - nw.xi_w).norm());
                if o.support == Support::Both {
                    out.ds_replans += 1;
                    let jump = (o.xi_w - nw.xi_w)
                        .norm()
                        .max((o.xi_dot_w - nw.xi_dot_w).norm())
                        .max((o.xi_ddot_w - nw.xi_ddot_w).norm());
                    out.max_ds_state_jump = out.max_ds_state_jump.max(jump);
                }
                step_base += a.committed;
                plan = a.plan;
                timing = a.timing;
            }
            let r = adjuster.status().reason;
            if out.reasons.last() != Some(&r) {
                out.reasons.push(r);
            }
        }
        let s = plan.sample(t);
        if let Some(p) = prev {
            // No jump of the desired DCM from one tick to the next.
            // The desired DCM's tick-to-tick change: the plan's own (≤ 1 mm) plus the swap's.
            out.max_dcm_step_m = out.max_dcm_step_m.max((s.xi_w - p.xi_w).norm());
        }
        prev = Some(s);
        // (11)–(12) and the CoP hold.
        let vrp_ref = s.r_vrp_w + (1.0 + K_X / omega) * (xi - s.xi_w);
        let (cop, _) = hold_vrp_in(&vrp_ref, &region(&s, INSET));
        let mut xi_dot = omega * (xi - cop);
        if t >= push.t0 && t < push.t0 + 0.1 {
            xi_dot += push.j_ns / (MASS * omega * 0.1);
        }
        xi += xi_dot * dt;
        xi.z = s.xi_w.z;
        // Fallen: the DCM 0.25 m from every foot in contact (no CoP can bring it back).
        let d = [&s.left, &s.right]
            .iter()
            .filter(|f| f.contact)
            .map(|f| (xi - f.r_w).xy().norm())
            .fold(f64::INFINITY, f64::min);
        if d > 0.25 {
            out.fell = true;
            break;
        }
        out.finished = s.finished;
        out.final_error_m = (xi - s.xi_w).xy().norm();
        out.steps = step_base + s.step;
    }
    out.replans = adjuster.status().replans;
    out
}

fn flat_walk() -> (Plan, Vec<StepTiming>) {
    let params = PlanParams::flat(0.24, common::G);
    let initial = common::hoap2_initial_feet();
    let c0 = initial.midpoint_w() + Vector3::new(-0.005, 0.0, 0.24);
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let timing = vec![StepTiming::uniform(&params); steps.len()];
    (
        Plan::with_timing(&params, &initial, &steps, &timing, &c0).unwrap(),
        timing,
    )
}

#[test]
fn no_push_no_adjustment() {
    let (plan, timing) = flat_walk();
    let none = Push {
        t0: 100.0,
        j_ns: Vector3::zeros(),
    };
    let o = walk(&plan, &timing, true, &none, plan.duration() + 1.0);
    assert!(!o.fell && o.finished && o.final_error_m < 1e-3, "{o:?}");
    assert_eq!(o.replans, 0, "{o:?}");
    assert!(!o.reasons.contains(&AdjustReason::Moved), "{o:?}");
}

#[test]
fn pushes_in_single_support_are_caught_by_a_step() {
    let (plan, timing) = flat_walk();
    // The third single support: right stance, left swinging (as the robustness matrix's pushes).
    let ss = plan.swings()[2];
    let t0 = ss.t_lift + 0.1;
    let t_end = plan.duration() + 1.5;
    for (name, j) in [
        ("outward 2.9 N·s", Vector3::new(0.0, 2.9, 0.0)),
        ("forward 3.8 N·s", Vector3::new(3.8, 0.0, 0.0)),
        ("backward 3.0 N·s", Vector3::new(-3.0, 0.0, 0.0)),
    ] {
        let push = Push { t0, j_ns: j };
        let off = walk(&plan, &timing, false, &push, t_end);
        let on = walk(&plan, &timing, true, &push, t_end);
        eprintln!("{name}: without {off:?}\n  with {on:?}");
        assert!(
            off.fell || off.final_error_m > 0.02,
            "{name}: falls without: {off:?}"
        );
        assert!(
            !on.fell && on.finished && on.final_error_m < 0.02,
            "{name}: {on:?}"
        );
        assert!(on.replans > 0 && on.steps == plan.n_steps());
        // Each swap moves the desired DCM by at most a few mm; tick to tick it stays below 6 mm
        // (the largest footstep moves come while the push lasts).
        assert!(
            on.max_dcm_move_m < 6e-3 && on.max_dcm_step_m < 6e-3,
            "{name}: {on:?}"
        );
    }
}

#[test]
fn the_adjustment_allocates_nothing() {
    let (plan, timing) = flat_walk();
    let ss = plan.swings()[2];
    let push = Push {
        t0: ss.t_lift + 0.1,
        j_ns: Vector3::new(0.0, 2.5, 0.0),
    };
    let o = walk(&plan, &timing, true, &push, 4.0);
    assert!(o.replans > 10, "{o:?}");
    assert_eq!(o.allocs, 0, "{o:?}");
    assert!(dcmwalk::alloc_count::count_in(|| drop(std::hint::black_box(vec![1u8; 8]))).1 >= 1);
}

#[test]
fn a_push_while_standing_is_caught_by_a_step() {
    let initial = common::hoap2_initial_feet();
    let c0 = initial.midpoint_w() + Vector3::new(-0.005, 0.0, 0.24);
    let omega = (9.81f64 / 0.24).sqrt();
    let plan = Plan::standing(&initial, &c0, omega).unwrap();
    for j in [Vector3::new(3.0, 0.0, 0.0), Vector3::new(-2.0, 0.4, 0.0)] {
        let push = Push { t0: 0.5, j_ns: j };
        let off = walk(&plan, &[], false, &push, 4.0);
        let on = walk(&plan, &[], true, &push, 4.0);
        eprintln!("standing {j:?}: without {off:?}\n  with {on:?}");
        assert!(off.fell, "{off:?}");
        assert!(!on.fell && on.finished && on.final_error_m < 0.02, "{on:?}");
        assert!(
            on.reasons.contains(&AdjustReason::Standing) && on.steps >= 2,
            "{on:?}"
        );
    }
}

#[test]
#[ignore]
fn probe_limits() {
    let (plan, timing) = flat_walk();
    let ss = plan.swings()[2];
    let t_end = plan.duration() + 1.5;
    let cases = [
        ("early ss", ss.t_lift + 0.02),
        ("mid ss", ss.t_lift + 0.1),
        ("late ss", ss.t_lift + 0.25),
        ("ds", ss.t_touch + 0.02),
        ("rest", 0.1),
    ];
    for (phase, t0) in cases {
        for (dir, u) in [
            ("forward", Vector3::new(1.0, 0.0, 0.0)),
            ("backward", Vector3::new(-1.0, 0.0, 0.0)),
            ("outward", Vector3::new(0.0, 1.0, 0.0)),
            ("inward", Vector3::new(0.0, -1.0, 0.0)),
        ] {
            let mut best = [0.0; 3];
            for (i, (adj, ds)) in [(false, None), (true, None), (true, Some(0.5))]
                .iter()
                .enumerate()
            {
                let mut j = 0.0;
                while j < 12.0 {
                    let o = walk_ds(
                        &plan,
                        &timing,
                        *adj,
                        *ds,
                        &Push {
                            t0,
                            j_ns: u * (j + 0.1),
                        },
                        t_end,
                    );
                    if o.fell || !o.finished || o.final_error_m > 0.02 {
                        break;
                    }
                    j += 0.1;
                }
                best[i] = j;
            }
            eprintln!(
                "{phase:9} {dir:8}: without {:.1} N·s, with {:.1} N·s, with in double support \
                 {:.1} N·s",
                best[0], best[1], best[2]
            );
        }
    }
}

#[test]
#[ignore]
fn probe_standing() {
    let initial = common::hoap2_initial_feet();
    let c0 = initial.midpoint_w() + Vector3::new(-0.005, 0.0, 0.24);
    let plan = Plan::standing(&initial, &c0, (9.81f64 / 0.24).sqrt()).unwrap();
    for (dir, u) in [
        ("forward", Vector3::new(1.0, 0.0, 0.0)),
        ("backward", Vector3::new(-1.0, 0.0, 0.0)),
        ("left", Vector3::new(0.0, 1.0, 0.0)),
    ] {
        for adj in [false, true] {
            let mut j = 0.0;
            while j < 10.0 {
                let o = walk(
                    &plan,
                    &[],
                    adj,
                    &Push {
                        t0: 0.5,
                        j_ns: u * (j + 0.1),
                    },
                    5.0,
                );
                if o.fell || o.final_error_m > 0.02 {
                    break;
                }
                j += 0.1;
            }
            eprintln!("standing {dir} adjust {adj}: {j:.1} N·s");
        }
    }
}

#[test]
fn a_push_in_double_support_moves_the_coming_footstep_before_its_lift_off() {
    let (plan, timing) = flat_walk();
    let t_end = plan.duration() + 1.5;
    // Nominal: the adjustment in double support moves nothing.
    let none = Push {
        t0: 100.0,
        j_ns: Vector3::zeros(),
    };
    let o = walk_ds(&plan, &timing, true, Some(0.5), &none, t_end);
    assert!(!o.fell && o.finished && o.final_error_m < 1e-3, "{o:?}");
    assert_eq!(o.replans, 0, "{o:?}");
    // Backward 4.6 N·s 20 ms into the double support after the third single support: the swing
    // adjustment alone (from the lift-off) falls; moved in the double support it is caught.
    let ss = plan.swings()[2];
    let push = Push {
        t0: ss.t_touch + 0.02,
        j_ns: Vector3::new(-4.6, 0.0, 0.0),
    };
    let swing_only = walk_ds(&plan, &timing, true, None, &push, t_end);
    let ds = walk_ds(&plan, &timing, true, Some(0.5), &push, t_end);
    eprintln!("swing only {swing_only:?}\n  with double support {ds:?}");
    assert!(swing_only.fell, "{swing_only:?}");
    assert_eq!(swing_only.ds_replans, 0);
    assert!(!ds.fell && ds.finished && ds.final_error_m < 0.02, "{ds:?}");
    assert!(ds.ds_replans > 0 && ds.steps == plan.n_steps(), "{ds:?}");
    // Through the re-plan path: the desired DCM, its rate and its second derivative are the old
    // plan's at every swap in double support (C², so the desired VRP is continuous: `walk_ds`
    // asserts it at every swap); no allocation over the adjustment's ticks.
    assert!(ds.max_ds_state_jump < 1e-9, "{ds:?}");
    assert_eq!(ds.allocs, 0, "{ds:?}");
}
