//! The trailing foot's toe-off (`dcmwalk::plan::toe_off`, `control.gains.toe_off`,
//! docs/limits.md "Toe-off"): the pitched swing against central differences (position, velocity,
//! rotation, angular velocity) and continuous across its windows, the toe line on the flat
//! sole's toe; only trailing feet pitch; the plan's reach and joint checks see the pitched sole;
//! sampling a toe-off plan allocates nothing; `paper` plans no toe-off.
#[allow(unused_imports)]
use crate::common;

use crate::common::{hoap2_sole, hoap2_spec, NJ, NV};
use dcmwalk::plan::joint_use::plan_motion;
use dcmwalk::plan::reach::leg_extension;
use dcmwalk::plan::walk_config::resolve_nominal;
use dcmwalk::plan::*;
use dcmwalk::rbd::{frame_placement, kinematics, Data};
use nalgebra::{Matrix3, Vector3};

/// A yawing, climbing swing of a trailing foot with the toe-off of HOAP-2's sole.
fn pitched_swing() -> (SwingTrajectory, SwingTrajectory) {
    let from = Footstep {
        yaw: 0.1,
        ..Footstep::new(Side::Left, Vector3::new(-0.1, 0.04, 0.0))
    };
    let stance = Footstep::new(Side::Right, Vector3::new(0.0, -0.04, 0.0));
    let to = Footstep {
        yaw: 0.35,
        ..Footstep::new(Side::Left, Vector3::new(0.1, 0.05, 0.02))
    };
    let flat = SwingTrajectory::planned(from, to, 1.0, 1.6, SwingProfile::Bump { height: 0.02 });
    let toe = ToeOff::for_sole(&hoap2_sole()).for_swing(&from, &stance, 1.0, 1.6);
    assert!(toe.is_some(), "a foot 0.1 m behind the stance foot trails");
    (SwingTrajectory { toe, ..flat }, flat)
}

/// The rotation from `b` to `a` (world axes): `sin θ` times the axis of `a bᵀ`, from its
/// skew part (θ below 90°).
fn rot_diff(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Vector3<f64> {
    let m = a * b.transpose();
    0.5 * Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    )
}

/// Velocity and acceleration, angular velocity and acceleration against central differences
/// at 200 times over the swing (the windows' ends included), and the pitch's effect.
#[test]
fn the_pitched_swing_is_its_own_derivative() {
    let (s, flat) = pitched_swing();
    let toe = s.toe.unwrap();
    // h small against the pitch's jerk at the window ends (≈ 1800 rad/s³: the error of a
    // central difference of the rate is about jerk · h / 4 across an end).
    let h = 1e-7;
    let mut largest_pitch = 0.0_f64;
    for k in 0..=200 {
        let t = 1.0 + 0.6 * k as f64 / 200.0;
        let (m, c, p) = (s.eval(t - h), s.eval(t), s.eval(t + h));
        let d = |a: Vector3<f64>, b: Vector3<f64>| (a - b) / (2.0 * h);
        assert!((d(p.r_w, m.r_w) - c.v_w).norm() < 1e-7, "v at {t}");
        let fd_a = d(p.v_w, m.v_w);
        assert!(
            (fd_a - c.a_w).norm() < 1e-4,
            "a at {t}: {fd_a} vs {}",
            c.a_w
        );
        let w = rot_diff(&p.rot_w, &m.rot_w) / (2.0 * h);
        assert!(
            (w - c.omega_w).norm() < 1e-7,
            "ω at {t}: {w} vs {}",
            c.omega_w
        );
        let fd_al = d(p.omega_w, m.omega_w);
        assert!(
            (fd_al - c.alpha_w).norm() < 1e-4,
            "α at {t}: {fd_al} vs {}",
            c.alpha_w
        );
        // The toe line stays on the flat sole's toe line.
        let f = flat.eval(t);
        let toe_w = |x: &FootRef| x.r_w + x.rot_w * Vector3::new(toe.x_toe, 0.0, 0.0);
        assert!((toe_w(&c) - toe_w(&f)).norm() < 1e-15, "toe at {t}");
        let pitch = rot_diff(&c.rot_w, &f.rot_w).norm().asin();
        largest_pitch = largest_pitch.max(pitch);
        if t <= toe.t_lift || t >= toe.t_level {
            assert_eq!(
                (c.r_w, c.rot_w, c.omega_w),
                (f.r_w, f.rot_w, f.omega_w),
                "flat at {t}"
            );
        }
    }
    assert!((largest_pitch - toe.pitch).abs() < 1e-3, "{largest_pitch}");
}

/// `φ`, `φ̇`, `φ̈` continuous at every window end (C² of every joint's reference), zero at the
/// lift-off and after the levelling, and `φ̇`, `φ̈` the differences of `φ`, `φ̇`.
#[test]
fn the_pitch_is_c2() {
    let toe = pitched_swing().0.toe.unwrap();
    for t in [toe.t_lift, toe.t_peak, toe.t_level] {
        let (a, b) = (toe.angle(t - 1e-9), toe.angle(t + 1e-9));
        for i in 0..3 {
            assert!(
                (a[i] - b[i]).abs() < 1e-5,
                "φ^({i}) jumps at {t}: {a:?} {b:?}"
            );
        }
    }
    assert_eq!(toe.angle(toe.t_lift), [0.0; 3]);
    assert_eq!(toe.angle(toe.t_level + 1e-3), [0.0; 3]);
    assert_eq!(toe.angle(toe.t_peak)[0], toe.pitch);
    let h = 1e-6;
    for k in 1..100 {
        let t = toe.t_lift + (toe.t_level - toe.t_lift) * k as f64 / 100.0;
        let (m, c, p) = (toe.angle(t - h), toe.angle(t), toe.angle(t + h));
        assert!(((p[0] - m[0]) / (2.0 * h) - c[1]).abs() < 1e-6);
        assert!(((p[1] - m[1]) / (2.0 * h) - c[2]).abs() < 1e-4);
    }
}

/// A plan with the toe-off pitches the trailing feet only (not the first step from the feet
/// together, not a step from beside the stance foot), and a retarget keeps the pitch.
#[test]
fn only_trailing_feet_pitch() {
    let initial = common::hoap2_initial_feet();
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let c0 = initial.midpoint_w() + Vector3::new(0.0, 0.0, 0.240);
    let params = PlanParams {
        toe_off: Some(ToeOff::for_sole(&hoap2_sole())),
        ..PlanParams::flat(0.240, common::G)
    };
    let plan = Plan::new(&params, &initial, &steps, &c0).unwrap();
    let n = plan.n_steps();
    let pitched: Vec<bool> = plan.swings()[..n].iter().map(|s| s.toe.is_some()).collect();
    assert!(!pitched[0], "the first step starts beside the stance foot");
    assert!(pitched[1..].iter().all(|&p| p), "{pitched:?}");
    let flat_plan = Plan::new(&PlanParams::flat(0.240, common::G), &initial, &steps, &c0).unwrap();
    assert!(flat_plan.swings()[..n].iter().all(|s| s.toe.is_none()));
    let sw = plan.swings()[2];
    let t = sw.t_lift + 0.1 * (sw.t_touch - sw.t_lift);
    let moved = Footstep {
        r_sole_w: sw.to.r_sole_w + Vector3::new(0.01, 0.0, 0.0),
        ..sw.to
    };
    let r = sw.retargeted(t, moved, sw.t_touch + 0.05).unwrap();
    let (a, b) = (sw.eval(t), r.eval(t));
    assert!(rot_diff(&a.rot_w, &b.rot_w).norm() < 1e-12 && (a.r_w - b.r_w).norm() < 1e-12);
    assert_eq!(r.toe, sw.toe);
}

/// The reach check along the plan sees the pitched sole (the ankle higher and further forward:
/// the trailing leg less stretched in its early swing), and the joint check's postures put the
/// sole on the pitched reference.
#[test]
fn the_plan_checks_see_the_pitched_sole() {
    let spec = hoap2_spec();
    let gait = "[walk]\nn_steps = 4\nstep_length = 0.1\nt_step = 0.8\n";
    let walk = |toe_off: bool| WalkConfig {
        toe_off,
        ..common::walk(gait)
    };
    let (r_flat, p_flat) = resolve_nominal::<NJ, NV>(spec, &walk(false)).unwrap();
    let (r_toe, p_toe) = resolve_nominal::<NJ, NV>(spec, &walk(true)).unwrap();
    assert!(r_flat.params.toe_off.is_none() && r_toe.params.toe_off.is_some());
    let (p_flat, p_toe) = (p_flat.unwrap(), p_toe.unwrap());
    let sw = p_toe.swings()[1];
    let toe = sw.toe.expect("the second swing trails");
    // The trailing leg's extension at the pitch's peak, alone: a plan cut there.
    let reach = r_toe.reach;
    let at = |p: &Plan| {
        let s = p.sample(toe.t_peak);
        let foot = if sw.to.side == Side::Left {
            s.left
        } else {
            s.right
        };
        let ankle = foot.r_w + foot.rot_w * Vector3::new(0.0, 0.0, reach.ankle_height);
        (foot, ankle)
    };
    let ((f_flat, a_flat), (f_toe, a_toe)) = (at(&p_flat), at(&p_toe));
    let lift = toe.x_toe * toe.pitch.sin() + reach.ankle_height * (toe.pitch.cos() - 1.0);
    assert!(
        (a_toe.z - a_flat.z - lift).abs() < 1e-12,
        "the ankle rises by the pitch"
    );
    assert!(a_toe.x > a_flat.x + 1e-3, "and moves forward");
    assert!(f_toe.rot_w != f_flat.rot_w);
    assert!(leg_extension(&p_toe, &reach).ratio <= leg_extension(&p_flat, &reach).ratio + 1e-9);
    // The joint check's posture at the peak has the sole on the pitched reference.
    let model = spec.model();
    let state0 = spec.standing::<NV>(spec.default_crouch());
    let soles = spec.feet().frames;
    let k = if sw.to.side == Side::Left { 1 } else { 0 };
    let mut data = Data::<NJ, NV>::new(model);
    let mut worst = f64::INFINITY;
    plan_motion::<NJ, NV>(model, soles, &p_toe, &state0, 2e-3, |s, state| {
        if (s.t - toe.t_peak).abs() < 1e-3 {
            kinematics(model, &mut data, state);
            let rot = dcmwalk::geom::mat_to_na(frame_placement(model, &data, soles[k]).1);
            worst = rot_diff(&rot, &f_toe.rot_w).norm().min(worst);
        }
    })
    .unwrap();
    assert!(
        worst < 0.1 * toe.pitch,
        "the posture's sole within {worst} rad of the reference"
    );
}

/// Sampling a toe-off plan every 1 ms allocates nothing.
#[test]
fn sampling_a_toe_off_plan_allocates_nothing() {
    let initial = common::hoap2_initial_feet();
    let steps = flat(&FlatParams::paper(initial)).unwrap();
    let c0 = initial.midpoint_w() + Vector3::new(0.0, 0.0, 0.240);
    let params = PlanParams {
        toe_off: Some(ToeOff::for_sole(&hoap2_sole())),
        ..PlanParams::flat(0.240, common::G)
    };
    let mut plan = None;
    let n_new = dcmwalk::alloc_count::count_in(|| {
        plan = Some(Plan::new(&params, &initial, &steps, &c0).unwrap())
    })
    .1;
    assert_eq!(n_new, 0);
    let plan = plan.unwrap();
    let mut acc = 0.0;
    let (_, n) = dcmwalk::alloc_count::count_in(|| {
        for k in 0..((plan.duration() + 0.5) / 1e-3) as usize {
            let s = plan.sample(k as f64 * 1e-3);
            acc += s.left.rot_w[(2, 0)] + s.right.alpha_w.y;
        }
    });
    std::hint::black_box(acc);
    assert_eq!(n, 0, "sample() allocated {n} times");
    assert!(acc != 0.0, "the soles pitched");
}
