//! Step commands while walking (`plan::replan`): validation at receipt (each refusal reason),
//! the swap at the next safe point, the VRP continuity bound of `tests/integration/plan_walk.rs` across the
//! swap, the DCM ending at the new final VRP, append / override / stop / velocity, no heap.

#[allow(unused_imports)]
use crate::common;

use crate::common::{hoap2_spec, NJ, NV};
use dcmwalk::plan::replan::*;
use dcmwalk::plan::walk_config::resolve_nominal;
use dcmwalk::plan::*;
use nalgebra::Vector3;

const DT: f64 = 1e-3;

/// The paper's flat walk and a steering for it (the daemon's set-up, `Controller::new`).
fn flat() -> (Plan, Steering, ResolvedWalk) {
    let walk = WalkConfig::default();
    let (r, plan) = resolve_nominal::<NJ, NV>(hoap2_spec(), &walk).unwrap();
    let lim = SteerLimits {
        limits: walk.limits,
        reach: r.reach,
        params: r.params,
        width: (r.initial.left.r_sole_w - r.initial.right.r_sole_w).norm(),
    };
    (plan.unwrap(), Steering::new(lim, &r.timing), r)
}

fn step(side: Side, x: f64, y: f64) -> Footstep {
    Footstep {
        side,
        r_sole_w: Vector3::new(x, y, 0.0),
        yaw: 0.0,
    }
}

/// Runs the tick's order (apply, sample) from `t0` to `t1` at 1 ms; asserts the VRP bound of
/// `vrp_and_dcm_are_smooth` (≤ 2 mm per 1 ms tick) and the DCM step bound (≤ 1 mm per tick)
/// on every tick, swaps included. Returns the last sample.
fn run(plan: &mut Plan, st: &mut Steering, t0: f64, t1: f64, prev: &mut Option<PlanSample>) {
    let n = ((t1 - t0) / DT).round() as usize;
    for k in 0..n {
        let t = t0 + k as f64 * DT;
        st.apply(plan, t);
        let s = plan.sample(t);
        if let Some(p) = prev {
            let dv = (s.r_vrp_w - p.r_vrp_w).norm();
            let dxi = (s.xi_w - p.xi_w).norm();
            assert!(dv <= 2e-3, "t = {t:.3}: VRP step {dv}");
            assert!(dxi <= 1e-3, "t = {t:.3}: DCM step {dxi}");
        }
        *prev = Some(s);
        let (l, r) = (s.left.r_w, s.right.r_w);
        st.progress(plan, t, &l, &r);
    }
}

fn refused(st: &Steering) -> Option<(Refusal, usize)> {
    match st.status().state {
        SteerState::Refused { reason, index } => Some((reason, index)),
        _ => None,
    }
}

/// Override during the first swing: the swing lands where it was planned, then the new
/// footsteps are walked; the VRP stays continuous and the DCM ends on the new final VRP.
#[test]
fn override_replans_at_the_next_touchdown() {
    let (mut plan, mut st, _) = flat();
    let old = plan.footsteps().to_vec();
    let mut prev = None;
    run(&mut plan, &mut st, 0.0, 1.3, &mut prev);
    assert_eq!(plan.sample(1.3).step, 1, "in the first swing");
    let first = plan.swings()[0];
    let mut cmd = StepCommand::new(1, StepMode::Override);
    // After footstep 1 (left) lands: right short, left short, right beside.
    let y = |s: Side| old[0].r_sole_w.y * if s == Side::Left { 1.0 } else { -1.0 };
    cmd.push(step(Side::Right, old[0].r_sole_w.x + 0.03, y(Side::Right)));
    cmd.push(step(Side::Left, old[0].r_sole_w.x + 0.06, y(Side::Left)));
    cmd.push(step(Side::Right, old[0].r_sole_w.x + 0.06, y(Side::Right)));
    st.command(&plan, 1.3, &cmd);
    assert_eq!(st.status().state, SteerState::Pending);
    run(&mut plan, &mut st, 1.3, first.t_touch + 0.002, &mut prev);
    assert_eq!(st.status().state, SteerState::Applied);
    assert_eq!(st.step_base(), 1);
    assert_eq!(plan.footsteps(), &cmd.footsteps[..3]);
    let end = plan.duration() + 0.5;
    run(&mut plan, &mut st, first.t_touch + 0.002, end, &mut prev);
    let s = plan.sample(end);
    assert!(s.finished);
    assert!((s.xi_w - plan.final_dcm()).norm() < 1e-9);
    assert_eq!((st.status().completed, st.status().planned), (4, 4));
    // The feet end where commanded.
    assert!((s.left.r_w - cmd.footsteps[1].r_sole_w).norm() < 1e-12);
    assert!((s.right.r_w - cmd.footsteps[2].r_sole_w).norm() < 1e-12);
}

/// Append keeps the footsteps still to come and adds the new ones after them.
#[test]
fn append_keeps_the_remaining_footsteps() {
    let (mut plan, mut st, _) = flat();
    let old = plan.footsteps().to_vec();
    let mut prev = None;
    run(&mut plan, &mut st, 0.0, 1.6, &mut prev);
    let last = *old.last().unwrap();
    let other = old[old.len() - 2];
    let mut cmd = StepCommand::new(7, StepMode::Append);
    let (a, b) = (last.side.other(), last.side);
    let ya = other.r_sole_w.y;
    cmd.push(step(a, last.r_sole_w.x + 0.05, ya));
    cmd.push(step(b, last.r_sole_w.x + 0.05, last.r_sole_w.y));
    st.command(&plan, 1.6, &cmd);
    assert_eq!(st.status().state, SteerState::Pending, "{:?}", st.status());
    let end = 12.0;
    run(&mut plan, &mut st, 1.6, end, &mut prev);
    let committed = st.step_base();
    let mut all = old[..committed].to_vec();
    all.extend_from_slice(plan.footsteps());
    let mut want = old.clone();
    want.extend_from_slice(&cmd.footsteps[..2]);
    assert_eq!(all, want);
    assert_eq!(st.status().completed, old.len() + 2);
    assert!(plan.sample(end).finished);
}

/// Stop: the walk comes to rest at the next touch-down's feet, VRP continuous.
#[test]
fn stop_rests_at_the_next_double_support() {
    let (mut plan, mut st, _) = flat();
    let mut prev = None;
    run(&mut plan, &mut st, 0.0, 2.0, &mut prev);
    let k = plan.swings().iter().position(|w| w.t_touch > 2.0).unwrap();
    let landing = plan.swings()[k].t_touch;
    st.command(&plan, 2.0, &StepCommand::new(1, StepMode::Stop));
    run(&mut plan, &mut st, 2.0, landing + 1.5, &mut prev);
    assert_eq!(st.status().state, SteerState::Applied);
    // One more footstep brings the feet together beside the one that landed.
    assert_eq!(st.status().completed, k + 2);
    let s = plan.sample(landing + 1.5);
    assert!((s.left.r_w.x - s.right.r_w.x).abs() < 1e-9, "feet together");
    assert!(s.finished && s.support == Support::Both);
    assert!((s.xi_w - plan.final_dcm()).norm() < 1e-12);
    assert!(s.xi_dot_w.norm() < 1e-12);
}

/// Velocity mode keeps stepping (a new preview at each touch-down) with the commanded step
/// length, until a stop.
#[test]
fn velocity_mode_generates_steps_until_stopped() {
    let (mut plan, mut st, r) = flat();
    let mut prev = None;
    run(&mut plan, &mut st, 0.0, 0.2, &mut prev);
    let v_x = 0.06;
    let cmd = StepCommand::new(
        1,
        StepMode::Velocity {
            v_x,
            v_y: 0.0,
            yaw_rate: 0.0,
        },
    );
    st.command(&plan, 0.2, &cmd);
    assert_eq!(st.status().state, SteerState::Pending);
    let mut landings_x = Vec::new();
    for k in 0..5800 {
        let t = 0.2 + k as f64 * DT;
        let before = st.status().completed;
        run(&mut plan, &mut st, t, t + DT, &mut prev);
        if st.status().completed > before {
            landings_x.push(st.status().landing_w.x);
        }
    }
    let done = st.status().completed;
    assert!(done >= 8, "only {done} footsteps in 6 s");
    assert!(st.status().planned > done, "still walking");
    // Every footstep lands v_x t_step ahead of the one before (across the re-plans).
    assert!(landings_x.len() >= 8);
    for w in landings_x.windows(2).skip(1) {
        let adv = w[1] - w[0];
        assert!((adv - v_x * r.params.t_step).abs() < 1e-9, "advance {adv}");
    }
    st.command(&plan, 6.0, &StepCommand::new(2, StepMode::Stop));
    run(&mut plan, &mut st, 6.0, 8.0, &mut prev);
    assert!(plan.sample(8.0).finished);
    // A velocity beyond the step length limit is refused with that reason.
    let fast = StepCommand::new(
        3,
        StepMode::Velocity {
            v_x: 1.0,
            v_y: 0.0,
            yaw_rate: 0.0,
        },
    );
    st.command(&plan, 8.0, &fast);
    assert_eq!(refused(&st), Some((Refusal::Length, 0)));
}

/// Each refusal reason for a bad command, the walk unchanged by it.
#[test]
fn bad_commands_are_refused_with_their_reason() {
    let (plan, mut st, r) = flat();
    let f0 = plan.footsteps()[0];
    let (x, y) = (f0.r_sole_w.x, f0.r_sole_w.y);
    let w = r.initial.left.r_sole_w.y;
    let mut seq = 10;
    let mut check = |f: &dyn Fn(&mut StepCommand), want: (Refusal, usize)| {
        seq += 1;
        let mut cmd = StepCommand::new(seq, StepMode::Override);
        f(&mut cmd);
        st.command(&plan, 0.0, &cmd);
        assert_eq!(refused(&st), Some(want), "{cmd:?}");
        assert_eq!(st.status().seq, seq);
    };
    // At rest before the walk any side may start; the first footstep (left) as in the plan.
    check(&|_| {}, (Refusal::Count, 0));
    check(
        &|c| {
            c.push(step(Side::Left, f64::NAN, y));
        },
        (Refusal::NonFinite, 1),
    );
    check(
        &|c| {
            c.push(step(Side::Left, x, y));
            c.push(step(Side::Left, x + 0.02, y));
        },
        (Refusal::Side, 2),
    );
    check(
        &|c| {
            c.push(step(Side::Left, 0.5, y));
        },
        (Refusal::Length, 1),
    );
    check(
        &|c| {
            c.push(step(Side::Left, x, w + 0.3));
        },
        (Refusal::Width, 1),
    );
    check(
        &|c| {
            c.push(step(Side::Left, x, -w));
        },
        (Refusal::Overlap, 1),
    );
    check(
        &|c| {
            c.push(Footstep {
                yaw: 1.0,
                ..step(Side::Left, x, y)
            });
        },
        (Refusal::Yaw, 1),
    );
    check(
        &|c| {
            c.push(step(Side::Left, x, y));
            c.t_ds[0] = 0.6;
        },
        (Refusal::Timing, 1),
    );
    check(
        &|c| {
            c.push(step(Side::Left, x, y));
            c.t_step[0] = f64::INFINITY;
        },
        (Refusal::NonFinite, 1),
    );
    check(
        &|c| {
            c.push(step(Side::Left, x, y));
            c.swing_height[0] = 0.5;
        },
        (Refusal::SwingHeight, 1),
    );
    check(
        &|c| {
            c.push(Footstep {
                r_sole_w: Vector3::new(x, y, 0.07),
                ..step(Side::Left, x, y)
            });
        },
        (Refusal::Reach, 1),
    );
}

/// An older seq than the last command's is refused as such (a refused command's seq counts);
/// an append beyond the plan's capacity too.
#[test]
fn stale_seq_and_overflow_are_refused() {
    let (plan, mut st, r) = flat();
    let f0 = plan.footsteps()[0];
    let (x, y) = (f0.r_sole_w.x, f0.r_sole_w.y);
    let w = r.initial.left.r_sole_w.y;
    st.command(&plan, 0.0, &StepCommand::new(10, StepMode::Override));
    assert_eq!(refused(&st), Some((Refusal::Count, 0)));
    let mut ok = StepCommand::new(5, StepMode::Override);
    ok.push(step(Side::Left, x, y));
    st.command(&plan, 0.0, &ok);
    assert_eq!(refused(&st), Some((Refusal::Seq, 0)));
    // Append beyond the plan's capacity.
    let mut big = StepCommand::new(100, StepMode::Append);
    let last = *plan.footsteps().last().unwrap();
    let mut side = last.side.other();
    for i in 0..MAX_COMMAND_STEPS {
        let yy = if side == Side::Left { w } else { -w };
        big.push(step(side, last.r_sole_w.x + 0.01 * i as f64, yy));
        side = side.other();
    }
    let mut more = big;
    more.seq = 101;
    st.command(&plan, 0.0, &big);
    assert_eq!(st.status().state, SteerState::Pending, "16 more fit");
    let mut plan2 = plan.clone();
    st.apply(&mut plan2, 0.0);
    st.command(&plan2, 0.0, &more);
    assert_eq!(refused(&st), Some((Refusal::Capacity, 0)));
}

/// Receipt (validation + re-plan) and the swap allocate nothing.
#[test]
fn commands_allocate_nothing() {
    let (mut plan, mut st, _) = flat();
    let old = plan.footsteps()[1];
    let mut cmd = StepCommand::new(1, StepMode::Override);
    cmd.push(old);
    let n = dcmwalk::alloc_count::count_in(|| {
        st.command(&plan, 1.3, &cmd);
        for k in 0..2000 {
            let t = 1.3 + k as f64 * DT;
            st.apply(&mut plan, t);
            let s = plan.sample(t);
            st.progress(&plan, t, &s.left.r_w, &s.right.r_w);
        }
        let v = StepCommand::new(
            2,
            StepMode::Velocity {
                v_x: 0.03,
                v_y: 0.01,
                yaw_rate: 0.1,
            },
        );
        st.command(&plan, 3.3, &v);
        for k in 0..3000 {
            st.apply(&mut plan, 3.3 + k as f64 * DT);
        }
    })
    .1;
    assert_eq!(n, 0, "{n} allocations");
    assert_eq!(st.status().state, SteerState::Applied, "{:?}", st.status());
}

/// Override then append (the online sequence of `harness/tests/test_steer.py`): continuous
/// references (VRP, DCM, feet, base yaw) across both swaps.
#[test]
fn override_then_append_stays_continuous() {
    let (mut plan, mut st, _) = flat();
    let f = plan.footsteps().to_vec();
    let (x2, yl, yr) = (f[1].r_sole_w.x, f[0].r_sole_w.y, f[1].r_sole_w.y);
    let mut prev: Option<PlanSample> = None;
    let mut t = 0.0;
    let mut max_foot = 0.0f64;
    let mut max_yaw = 0.0f64;
    let mut sent = (false, false);
    let mut landings = Vec::new();
    while t < 8.0 {
        if !sent.0 && st.status().completed >= 1 {
            let mut c = StepCommand::new(1, StepMode::Override);
            c.push(step(Side::Left, x2 + 0.04, yl));
            c.push(step(Side::Right, x2 + 0.08, yr));
            st.command(&plan, t, &c);
            sent.0 = true;
        }
        if !sent.1 && st.status().completed >= 3 {
            let mut c = StepCommand::new(2, StepMode::Append);
            c.push(step(Side::Left, x2 + 0.12, yl));
            c.push(step(Side::Right, x2 + 0.12, yr));
            st.command(&plan, t, &c);
            assert_eq!(st.status().state, SteerState::Pending, "{:?}", st.status());
            sent.1 = true;
        }
        st.apply(&mut plan, t);
        let s = plan.sample(t);
        if let Some(p) = prev {
            assert!((s.r_vrp_w - p.r_vrp_w).norm() <= 2e-3, "t {t}: VRP");
            max_foot = max_foot
                .max((s.left.r_w - p.left.r_w).norm())
                .max((s.right.r_w - p.right.r_w).norm());
            max_yaw = max_yaw.max((s.base.yaw - p.base.yaw).abs());
        }
        prev = Some(s);
        let before = st.status().completed;
        st.progress(&plan, t, &s.left.r_w, &s.right.r_w);
        if st.status().completed > before {
            landings.push(st.status().landing_w);
        }
        t += DT;
    }
    // Every landing reported is its footstep's (the feet references at touch-down).
    let want = [f[0].r_sole_w, f[1].r_sole_w];
    for (k, w) in want.iter().enumerate() {
        assert!((landings[k] - w).norm() < 1e-9, "landing {}", k + 1);
    }
    let cmd_y = [yl, yr, yl, yr];
    for (k, y) in cmd_y.iter().enumerate() {
        assert!((landings[k + 2].y - y).abs() < 1e-9, "landing {}", k + 3);
    }
    eprintln!("max foot step {max_foot}, max yaw step {max_yaw}");
    assert!(max_foot < 2e-3, "foot reference jumps {max_foot}");
    assert!(max_yaw < 1e-3);
    assert_eq!(st.status().completed, 6);
    assert!(plan.sample(8.0).finished);
}

/// A command gets the load-time reach check along its re-planned walk (issue 22 item 4): an
/// override whose first footstep lies 0.15 m ahead of the stance foot is refused at receipt,
/// out of reach, as the same footsteps written as a `[walk]` file are at load; 0.10 m (the
/// paper's step) and 0.05 m are accepted by both.
#[test]
fn an_override_is_checked_for_reach_like_the_same_file() {
    let (plan, mut st, r) = flat();
    let old = plan.footsteps().to_vec();
    // During the first swing: footstep 1 (left) lands next; the override steps from it.
    let t = 1.3;
    assert_eq!(plan.sample(t).step, 1);
    let (yl, yr) = (old[0].r_sole_w.y, r.initial.right.r_sole_w.y);
    for (seq, ahead, ok) in [(1, 0.15, false), (2, 0.10, true), (3, 0.05, true)] {
        let x = old[0].r_sole_w.x + ahead;
        let mut cmd = StepCommand::new(seq, StepMode::Override);
        cmd.push(step(Side::Right, x, yr));
        cmd.push(step(Side::Left, x, yl));
        st.command(&plan, t, &cmd);
        let want = if ok { None } else { Some((Refusal::Reach, 1)) };
        assert_eq!(refused(&st), want, "{ahead} m ahead: {:?}", st.status());
        // The same footsteps (after footstep 1) in a walk file.
        let file = format!(
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = {}\ny = {yl}\n\
             [[walk.footsteps]]\nside = \"right\"\nx = {x}\ny = {yr}\n\
             [[walk.footsteps]]\nside = \"left\"\nx = {x}\ny = {yl}\n",
            old[0].r_sole_w.x
        );
        let loaded = resolve_nominal::<NJ, NV>(hoap2_spec(), &common::walk(&file));
        match loaded {
            Ok(_) => assert!(
                ok,
                "{ahead} m ahead: accepted as a file, refused as a command"
            ),
            Err(e) => {
                assert!(!ok, "{ahead} m ahead: refused as a file: {e}");
                assert!(e.to_string().contains("out of reach"), "{e}");
            }
        }
    }
}

/// The re-plan's first blend is chosen from the quintic's coefficients: every re-plan of the
/// tests keeps the VRP speed bound, which bounds the VRP step of any tick period (2 ms: 4 mm).
#[test]
fn replanned_blends_keep_the_vrp_speed_bound() {
    let (plan, _, r) = flat();
    // An append at the last touch-down (the DCM was coming to rest): the blend from t_ds
    // doubles until the bound holds.
    let last = *plan.swings().last().unwrap();
    let sp = plan.next_touchdown(last.t_touch - 0.05).unwrap();
    let f = *plan.footsteps().last().unwrap();
    let steps = [
        step(f.side.other(), f.r_sole_w.x + 0.05, -f.r_sole_w.y),
        step(f.side, f.r_sole_w.x + 0.05, f.r_sole_w.y),
    ];
    let timing = [StepTiming::uniform(&r.params); 2];
    let new = plan.replan(&sp, &r.params, &steps, &timing).unwrap();
    let blend = new.phases()[1];
    let dur = blend.t_end - blend.t_start;
    assert!(dur > r.params.t_ds, "blend {dur} s: lengthened");
    match blend.segment {
        DcmSegment::Blend { q } => assert!(q.vrp_speed_bound(new.omega()) <= VRP_SPEED_MAX),
        other => panic!("{other:?}"),
    }
    // Sampled at 2 ms (a G1 bridge's period) and 1 ms the VRP moves ≤ VRP_SPEED_MAX · dt.
    for dt in [1e-3, 2e-3] {
        let mut prev = new.sample(sp.t).r_vrp_w;
        let mut t = sp.t;
        while t < new.duration() {
            t += dt;
            let v = new.sample(t).r_vrp_w;
            assert!((v - prev).norm() <= VRP_SPEED_MAX * dt, "t {t}");
            prev = v;
        }
    }
}
