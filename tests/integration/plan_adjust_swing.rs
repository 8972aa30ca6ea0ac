//! A swing retargeted mid-swing (src/plan/swing.rs `SwingTrajectory::retargeted`): no jump in
//! the foot reference at the retarget (value, velocity and acceleration equal there; finite
//! differences on both sides agree), its derivatives consistent after it (finite differences),
//! the new target reached at rest, repeated retargets (one per tick, as the step adjustment
//! does) C² at every one of them, and nothing allocated.

use dcmwalk::plan::*;
use nalgebra::Vector3;

fn swing(profile: SwingProfile) -> SwingTrajectory {
    let from = Footstep::new(Side::Left, Vector3::new(0.0, 0.039, 0.0));
    let to = Footstep {
        yaw: 0.2,
        ..Footstep::new(Side::Left, Vector3::new(0.1, 0.039, 0.0))
    };
    SwingTrajectory::planned(from, to, 1.0, 1.4, profile)
}

/// `[r, v, a]` and `[yaw, ω_z, α_z]` of a foot reference.
fn state(f: &FootRef) -> [Vector3<f64>; 4] {
    [
        f.r_w,
        f.v_w,
        f.a_w,
        Vector3::new(f.yaw, f.omega_w.z, f.alpha_w.z),
    ]
}

fn assert_same(a: &FootRef, b: &FootRef, tol: f64, what: &str) {
    let (sa, sb) = (state(a), state(b));
    for k in 0..4 {
        assert!(
            (sa[k] - sb[k]).norm() <= tol,
            "{what}: {k}: {:?} vs {:?}",
            sa[k],
            sb[k]
        );
    }
}

/// Central differences of position / yaw and velocity / rate against the reported rate and
/// acceleration at `t`.
fn assert_derivatives(s: &SwingTrajectory, t: f64) {
    let h = 1e-6;
    let (m, c, p) = (s.eval(t - h), s.eval(t), s.eval(t + h));
    let d = |a: Vector3<f64>, b: Vector3<f64>| (b - a) / (2.0 * h);
    assert!((d(m.r_w, p.r_w) - c.v_w).norm() < 1e-6, "v at {t}");
    let da = (d(m.v_w, p.v_w) - c.a_w).norm();
    assert!(
        da < 1e-4 * (1.0 + c.a_w.norm()),
        "a at {t}: {da} of {}",
        c.a_w.norm()
    );
    assert!(
        ((p.yaw - m.yaw) / (2.0 * h) - c.omega_w.z).abs() < 1e-6,
        "ω at {t}"
    );
    let dal = ((p.omega_w.z - m.omega_w.z) / (2.0 * h) - c.alpha_w.z).abs();
    assert!(dal < 1e-4 * (1.0 + c.alpha_w.z.abs()), "α at {t}: {dal}");
}

/// One-sided differences of the old swing before `t0` and of the new one after it agree:
/// no jump in position (equal at `t0`), velocity (one-sided differences of the position) or
/// acceleration (one-sided differences of the velocity), nor in the yaw and its rate.
fn assert_c2_across(old: &SwingTrajectory, new: &SwingTrajectory, t0: f64) {
    assert_same(&old.eval(t0), &new.eval(t0), 1e-12, "at the retarget");
    let h = 1e-6;
    let (o, c, n) = (old.eval(t0 - h), new.eval(t0), new.eval(t0 + h));
    let jump = |back: Vector3<f64>, fwd: Vector3<f64>| (back - fwd).norm();
    assert!(
        jump((c.r_w - o.r_w) / h, (n.r_w - c.r_w) / h) < 1e-4,
        "velocity jumps"
    );
    assert!(
        jump((c.v_w - o.v_w) / h, (n.v_w - c.v_w) / h) < 1e-2,
        "acceleration jumps"
    );
    assert!(
        ((c.yaw - o.yaw) / h - (n.yaw - c.yaw) / h).abs() < 1e-4,
        "yaw rate jumps"
    );
    let (wb, wf) = (
        (c.omega_w.z - o.omega_w.z) / h,
        (n.omega_w.z - c.omega_w.z) / h,
    );
    assert!((wb - wf).abs() < 1e-2, "yaw acceleration jumps");
}

#[test]
fn a_retarget_is_c2_and_lands_on_the_new_footstep() {
    for profile in [
        SwingProfile::Bump { height: 0.02 },
        SwingProfile::LiftAcrossLower { clearance: 0.01 },
        SwingProfile::ForwardLift { clearance: 0.01 },
    ] {
        let old = swing(profile);
        for (t0, dxy, t_touch) in [
            (1.1, Vector3::new(0.03, 0.04, 0.0), 1.4),
            (1.25, Vector3::new(-0.02, 0.05, 0.0), 1.33),
            (1.05, Vector3::new(0.04, -0.01, 0.0), 1.5),
        ] {
            let to = Footstep {
                r_sole_w: old.to.r_sole_w + dxy,
                yaw: 0.1,
                ..old.to
            };
            let new = old.retargeted(t0, to, t_touch).unwrap();
            assert_c2_across(&old, &new, t0);
            for k in 1..40 {
                assert_derivatives(&new, t0 + (t_touch - t0) * k as f64 / 40.0);
            }
            let end = new.eval(t_touch);
            assert!((end.r_w - to.r_sole_w).norm() < 1e-12, "{profile:?}");
            assert!(end.v_w.norm() < 1e-12 && end.a_w.norm() < 1e-9);
            assert!((end.yaw - to.yaw).abs() < 1e-12 && end.omega_w.z.abs() < 1e-12);
            assert!(end.contact && !new.eval(t_touch - 1e-9).contact);
            assert_eq!((new.t_lift, new.t_touch, new.to), (old.t_lift, t_touch, to));
            // After the touch-down it stays on the new footstep.
            assert_same(
                &new.eval(t_touch + 0.3),
                &FootRef::standing(&to),
                1e-12,
                "after",
            );
        }
    }
}

#[test]
fn no_change_is_no_retarget_and_bad_input_is_refused() {
    let old = swing(SwingProfile::Bump { height: 0.02 });
    let same = old.retargeted(1.2, old.to, old.t_touch).unwrap();
    for k in 0..=50 {
        let t = 1.2 + 0.2 * k as f64 / 50.0;
        assert_same(&old.eval(t), &same.eval(t), 1e-15, "same target");
    }
    // Before the lift-off: the planned swing to the new footstep.
    let to = Footstep {
        r_sole_w: old.to.r_sole_w + Vector3::new(0.02, 0.0, 0.0),
        ..old.to
    };
    let early = old.retargeted(0.5, to, 1.4).unwrap();
    assert_eq!(early.retarget, None);
    assert_eq!(
        early,
        SwingTrajectory::planned(old.from, to, 1.0, 1.4, old.profile)
    );
    // Touch-down not after now, or not finite: refused.
    assert!(old.retargeted(1.2, to, 1.2).is_none());
    assert!(old.retargeted(1.2, to, f64::NAN).is_none());
    let bad = Footstep {
        r_sole_w: Vector3::new(f64::INFINITY, 0.0, 0.0),
        ..to
    };
    assert!(old.retargeted(1.2, bad, 1.4).is_none());
}

#[test]
fn a_retarget_every_tick_stays_c2() {
    // The step adjustment's use: the target drifts every 1 ms from 1.05 s (a push), the
    // touch-down moves 40 ms earlier over the swing. At every retarget the reference before and
    // after agree; accelerations stay bounded.
    let mut s = swing(SwingProfile::Bump { height: 0.02 });
    let planned_to = s.to;
    let mut a_max: f64 = 0.0;
    let mut n = 0;
    let (_, allocs) = dcmwalk::alloc_count::count_in(|| {
        for k in 0..300 {
            let t = 1.05 + 1e-3 * k as f64;
            let drift = 0.05 * (k as f64 / 300.0);
            let to = Footstep {
                r_sole_w: planned_to.r_sole_w + Vector3::new(0.4 * drift, drift, 0.0),
                ..planned_to
            };
            let t_touch = 1.4 - 0.04 * (k as f64 / 300.0);
            if t_touch - t < 0.02 {
                break;
            }
            let new = s.retargeted(t, to, t_touch).unwrap();
            assert_same(&s.eval(t), &new.eval(t), 1e-12, "tick retarget");
            a_max = a_max.max(new.eval(t).a_w.norm());
            s = new;
            n += 1;
        }
    });
    assert_eq!(allocs, 0);
    assert!(n > 250);
    // The planned swing's largest acceleration is ~ 10 m/s² (0.1 m in 0.4 s, 20 mm apex);
    // the drifting retargets add a few m/s².
    assert!(a_max < 20.0, "{a_max}");
    let end = s.eval(s.t_touch);
    assert!((end.r_w - s.to.r_sole_w).norm() < 1e-12 && end.v_w.norm() < 1e-12);
}
