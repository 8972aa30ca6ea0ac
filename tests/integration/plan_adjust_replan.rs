//! The step adjustment's mid-swing re-plan (src/plan/replan_swing.rs): the desired VRP is
//! continuous across the swap and the desired DCM moves by exactly the adjustment's share (the
//! exponential solution through the moved segment end: an analytic identity), the new plan is
//! C² in itself (finite differences), the swing foot reference C² at the swap (one-sided
//! differences) and landing on the new footstep at the new time, the later footsteps moved and
//! re-timed with it, nothing allocated.
#[allow(unused_imports)]
use crate::common;

use dcmwalk::plan::*;
use nalgebra::Vector3;

fn flat_plan(params: &PlanParams) -> (Plan, Vec<StepTiming>) {
    let initial = common::hoap2_initial_feet();
    let c0 = initial.midpoint_w() + Vector3::new(-0.0123, 0.0004, 0.240);
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let timing = vec![StepTiming::uniform(params); steps.len()];
    (
        Plan::with_timing(params, &initial, &steps, &timing, &c0).unwrap(),
        timing,
    )
}

/// `old` before `t` and `new` from `t` on: the desired VRP continuous; the desired DCM of the
/// new plan the exponential on the stance VRP through the moved segment end,
/// `v + (ξ_eos,old + Δ − v) e^{−ω (t_eos,new − t)}`; the feet C² (one-sided differences).
/// (The identity needs the later steps' timing unchanged: `shift` is `None` when it is not.)
fn assert_swap(old: &Plan, new: &Plan, t: f64, shift: Option<&Vector3<f64>>) {
    let (a, b) = (old.sample(t), new.sample(t));
    assert!((a.r_vrp_w - b.r_vrp_w).norm() < 1e-12, "VRP at the swap");
    let (so, sn) = (old.swing_at(t).unwrap(), new.swing_at(t).unwrap());
    let v = a.r_vrp_w;
    if let Some(shift) = shift {
        let want = v + (so.xi_eos_w + shift - v) * (-new.omega() * (sn.t_eos - t)).exp();
        assert!((b.xi_w - want).norm() < 1e-12, "{:?} vs {want:?}", b.xi_w);
    }
    assert!((b.xi_dot_w - new.omega() * (b.xi_w - v)).norm() < 1e-12);
    let h = 1e-7;
    let (o, c, n) = (old.sample(t - h), new.sample(t), new.sample(t + h));
    for (fo, fc, fnn) in [(&o.left, &c.left, &n.left), (&o.right, &c.right, &n.right)] {
        let (bv, fv) = ((fc.r_w - fo.r_w) / h, (fnn.r_w - fc.r_w) / h);
        assert!((bv - fv).norm() < 1e-4, "foot velocity jumps");
        let (ba, fa) = ((fc.v_w - fo.v_w) / h, (fnn.v_w - fc.v_w) / h);
        assert!((ba - fa).norm() < 1e-2, "foot acceleration jumps");
    }
    assert_eq!((a.support, c.support), (b.support, n.support));
}

/// ξ̇ and ξ̈ are the derivatives of ξ and ξ̇ (central differences) along `[t0, t1]`, and the
/// largest VRP speed there (m/s, by 1 ms differences).
fn consistent(plan: &Plan, t0: f64, t1: f64) -> f64 {
    let h = 1e-6;
    let mut v_max: f64 = 0.0;
    let mut prev = plan.sample(t0).r_vrp_w;
    let n = ((t1 - t0) / 1e-3) as usize;
    for k in 1..n {
        let t = t0 + k as f64 * 1e-3;
        let (m, c, p) = (plan.sample(t - h), plan.sample(t), plan.sample(t + h));
        if m.phase_index != p.phase_index {
            continue;
        }
        assert!(
            ((p.xi_w - m.xi_w) / (2.0 * h) - c.xi_dot_w).norm() < 1e-6,
            "ξ̇ at {t}"
        );
        let e = ((p.xi_dot_w - m.xi_dot_w) / (2.0 * h) - c.xi_ddot_w).norm();
        assert!(e < 1e-4 * (1.0 + c.xi_ddot_w.norm()), "ξ̈ at {t}");
        v_max = v_max.max((c.r_vrp_w - prev).norm() / 1e-3);
        prev = c.r_vrp_w;
    }
    v_max
}

#[test]
fn a_mid_swing_replan_is_c2_and_moves_the_rest_of_the_walk() {
    for params in [
        PlanParams::flat(0.240, common::G),
        PlanParams {
            heel_to_toe: Some(HeelToe::default()),
            ..PlanParams::flat(0.240, common::G)
        },
    ] {
        let (old, timing) = flat_plan(&params);
        let k = 3;
        let sw = old.swings()[k];
        // In the stance's exponential (with heel-to-toe: its heel part, before the mid-stance
        // blend, whose VRP follows the segment ends).
        let t = sw.t_lift
            + if params.heel_to_toe.is_some() {
                0.05
            } else {
                0.15
            };
        let shift = Vector3::new(0.02, 0.025, 0.0);
        let to = Footstep {
            r_sole_w: sw.to.r_sole_w + shift,
            ..sw.to
        };
        // (With heel-to-toe a sooner touch-down moves the heel-to-toe switch, the middle of the
        // single support: the VRP moves along the sole then; the swap is tested without it.)
        let dt_touch = if params.heel_to_toe.is_some() {
            0.0
        } else {
            0.04
        };
        let t_touch = sw.t_touch - dt_touch;
        let mut new = None;
        let (_, allocs) = dcmwalk::alloc_count::count_in(|| {
            new = Some(old.replan_swing(t, &params, &timing, to, t_touch));
        });
        assert_eq!(allocs, 0);
        let (new, new_timing) = new.unwrap().unwrap();
        assert_eq!(new_timing[0].t_ds, timing[k].t_ds);
        // (The identity is for one VRP segment per stance; heel-to-toe's heel segment ends at
        // the toe segment's start.)
        let one_segment = params.heel_to_toe.is_none();
        assert_swap(&old, &new, t, one_segment.then_some(&shift));
        // C² across the touch-down (the double-support blend starts from the stance
        // exponential's state there).
        let h = 1e-7;
        let (a, c, b) = (
            new.sample(t_touch - h),
            new.sample(t_touch),
            new.sample(t_touch + h),
        );
        assert!(((c.xi_w - a.xi_w) / h - (b.xi_w - c.xi_w) / h).norm() < 1e-4);
        assert!(((c.xi_dot_w - a.xi_dot_w) / h - (b.xi_dot_w - c.xi_dot_w) / h).norm() < 1e-2);
        assert!((a.r_vrp_w - b.r_vrp_w).norm() < 1e-5);
        let v_max = consistent(&new, t, new.duration() + 0.2);
        assert!(v_max <= 2.0 + 1e-3, "{v_max}");
        eprintln!(
            "heel-to-toe {}: VRP speed <= {v_max:.3} m/s after the swap",
            params.heel_to_toe.is_some()
        );
        // The footstep in the air is footstep 0, landing on `to` at `t_touch`.
        let fs = new.footsteps();
        assert_eq!(fs.len(), old.n_steps() - k);
        assert_eq!(fs[0], to);
        let s0 = new.swings()[0];
        assert_eq!((s0.t_lift, s0.t_touch), (sw.t_lift, t_touch));
        let land = new.sample(t_touch);
        assert!((land.foot(to.side).r_w - to.r_sole_w).norm() < 1e-12);
        assert_eq!(land.support, Support::Both);
        assert!(!new.sample(t_touch - 1e-6).foot(to.side).contact);
        // Every later footstep moved by the shift; the later swings as long as before, as far
        // apart, after a double support that is at least the planned one (longer when the
        // DCM's extra travel would make the VRP faster than 2 m/s).
        let ds_new = new.swings()[1].t_lift - t_touch;
        let ds_old = old.swings()[k + 1].t_lift - sw.t_touch;
        assert!(ds_new >= ds_old - 1e-9, "{ds_new} {ds_old}");
        let delay = ds_new - ds_old - dt_touch;
        for (j, f) in fs.iter().enumerate().skip(1) {
            let o = old.footsteps()[k + j];
            assert!((f.r_sole_w - (o.r_sole_w + shift)).norm() < 1e-15);
            let (ns, os) = (new.swings()[j], old.swings()[k + j]);
            assert!((ns.t_lift - (os.t_lift + delay)).abs() < 1e-9, "{j}");
            assert!((ns.t_touch - (os.t_touch + delay)).abs() < 1e-9, "{j}");
        }
        // The walk ends where it did, moved by the shift, as much later.
        assert!((new.final_dcm() - (old.final_dcm() + shift)).norm() < 1e-12);
        assert!((new.duration() - (old.duration() + delay)).abs() < 1e-9);
        eprintln!("double support after the touch-down: {ds_new:.3} s (planned {ds_old:.3})");
        // The stance foot stays where it is.
        let st = new.sample(t + 0.05);
        let other = to.side.other();
        assert_eq!(st.foot(other).r_w, old.sample(t + 0.05).foot(other).r_w);
    }
}

#[test]
fn repeated_replans_move_the_dcm_by_their_share_and_bad_ones_are_refused() {
    // One re-plan per tick over 80 ms, the target drifting 0.54 mm a tick (as a push does),
    // and the touch-down 0.2 ms a tick sooner: the desired DCM moves by well under the drift.
    let params = PlanParams::flat(0.240, common::G);
    let (mut plan, timing) = flat_plan(&params);
    let sw = plan.swings()[2];
    let mut tim = timing[2..].to_vec();
    let t0 = sw.t_lift + 0.05;
    let mut t_last = t0;
    let mut n_lengthened = 0;
    for k in 0..80 {
        let t = t0 + 1e-3 * k as f64;
        let cur = plan.swing_at(t).unwrap();
        let to = Footstep {
            r_sole_w: cur.swing.to.r_sole_w + Vector3::new(0.0002, 0.0005, 0.0),
            ..cur.swing.to
        };
        let (next, next_timing) = plan
            .replan_swing(t, &params, &tim, to, cur.swing.t_touch - 2e-4)
            .unwrap();
        let shift = to.r_sole_w - cur.swing.to.r_sole_w;
        let same_ds = next_timing[1].t_ds == tim[1].t_ds;
        assert_swap(&plan, &next, t, same_ds.then_some(&shift));
        // (A longer double support changes the recursion once: the DCM moves more then.)
        let moved = (next.sample(t).xi_w - plan.sample(t).xi_w).norm();
        if same_ds {
            assert!(moved < 0.5 * shift.norm() + 4e-4, "{moved} for {shift:?}");
        }
        n_lengthened += usize::from(!same_ds);
        tim = next_timing[..next.n_steps()].to_vec();
        plan = next;
        t_last = t;
    }
    assert!(n_lengthened <= 2, "{n_lengthened}");
    // (Before the last swap the plan's phases are its own walk's up to the lift-off, not what
    // ran: the tick never samples the past.)
    let v_max = consistent(&plan, t_last, plan.duration());
    assert!(v_max <= 2.0 + 1e-3, "{v_max}");
    // No swing in the air (double support, rest), or a blend past the touch-down: refused.
    let (old, timing) = flat_plan(&params);
    let sw = old.swings()[1];
    let t_ds = sw.t_touch + 0.01;
    assert!(old.swing_at(t_ds).is_none());
    assert!(old
        .replan_swing(t_ds, &params, &timing, sw.to, 5.0)
        .is_err());
    assert!(old.replan_swing(0.1, &params, &timing, sw.to, 5.0).is_err());
    let t = sw.t_lift + 0.3;
    assert!(old
        .replan_swing(t, &params, &timing, sw.to, t - 0.01)
        .is_err());
}
