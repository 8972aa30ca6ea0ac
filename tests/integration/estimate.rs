//! The kinematic-inertial estimator on synthetic motions with known truth: static tilt, constant
//! rotation, gyro bias, a long noisy static run, base velocity from a leg motion (oracle: the
//! rbd whole-body kinematics), anchor switches, contact hysteresis, every bad input, and zero
//! allocations in `update`.
#[allow(unused_imports)]
use crate::common;

use crate::common::{crouch_state, hoap2, HOAP2_FEET, NJ, NV};
use dcmwalk::estimate::{
    update, ContactHysteresis, ContactMode, EstimateError, EstimatorConfig, EstimatorState,
    LegChain, Measurements,
};
use dcmwalk::model::Model;
use dcmwalk::model::STANDARD_GRAVITY_W as G_W;
use dcmwalk::rbd::{frame_placement, frame_velocity, kinematics, Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::{SVector, Vector6};

const DT: f64 = 1e-3;

/// Gaussian samples (LCG + Box–Muller), seeded.
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    fn vec3(&mut self, sigma: f64) -> DVec3 {
        DVec3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}

/// True base motion and joints at one instant.
#[derive(Clone, Copy)]
struct Truth {
    r: DVec3,
    q: DQuat,
    v: DVec3,
    omega_w: DVec3,
    a: DVec3,
    theta: SVector<f64, NJ>,
    theta_dot: SVector<f64, NJ>,
}

impl Truth {
    fn standing(x: &RobotState<NJ>) -> Self {
        Self {
            r: x.r_base_w,
            q: x.quat_base_w,
            v: DVec3::ZERO,
            omega_w: DVec3::ZERO,
            a: DVec3::ZERO,
            theta: x.theta,
            theta_dot: SVector::zeros(),
        }
    }

    /// Ideal sensors: gyro `Rᵀ ω`, accelerometer `Rᵀ (a − g)`.
    fn measure(&self, t: f64, fz: (f64, f64), plan: (bool, bool)) -> Measurements<NJ> {
        let mut wr = Vector6::zeros();
        let mut wl = Vector6::zeros();
        wr[2] = fz.0;
        wl[2] = fz.1;
        Measurements {
            t,
            theta: self.theta,
            theta_dot: self.theta_dot,
            gyro_imu: self.q.inverse() * self.omega_w,
            acc_imu: self.q.inverse() * (self.a - G_W),
            quat_imu_w: None,
            wrench_r_w: wr,
            wrench_l_w: wl,
            plan_stance_r: plan.0,
            plan_stance_l: plan.1,
            plan_sole_z_r_w: None,
            plan_sole_z_l_w: None,
        }
    }
}

/// Roll/pitch error: the angle between the estimated and the true "up" in base axes
/// (`Rᵀ e_z`, independent of yaw).
fn tilt_error_deg(est: DQuat, truth: DQuat) -> f64 {
    let (a, b) = (est.inverse() * DVec3::Z, truth.inverse() * DVec3::Z);
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

fn angle_deg(a: DQuat, b: DQuat) -> f64 {
    a.angle_between(b).to_degrees()
}

fn setup(cfg: EstimatorConfig) -> (Model<NJ>, EstimatorState<NJ>, RobotState<NJ>) {
    let model = hoap2();
    let x0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let est = EstimatorState::new(&model, HOAP2_FEET, cfg).expect("estimator setup");
    (model, est, x0)
}

/// Sole positions in the base frame by the whole-body kinematics, base at the identity.
fn soles_b(model: &Model<NJ>, theta: &SVector<f64, NJ>) -> [DVec3; 2] {
    let s = RobotState::<NJ> {
        theta: *theta,
        ..Default::default()
    };
    let mut d = Data::<NJ, NV>::new(model);
    kinematics(model, &mut d, &s);
    ["r_sole", "l_sole"].map(|f| frame_placement(model, &d, model.frame_id(f).unwrap()).0)
}

#[test]
fn leg_fk_matches_the_whole_body_kinematics() {
    let model = hoap2();
    let mut n = Noise(3);
    for _ in 0..20 {
        let s = RobotState::<NJ> {
            theta: SVector::from_fn(|_, _| n.normal() * 0.4),
            theta_dot: SVector::from_fn(|_, _| n.normal()),
            ..Default::default()
        };
        let mut d = Data::<NJ, NV>::new(&model);
        kinematics(&model, &mut d, &s);
        for name in ["r_sole", "l_sole"] {
            let chain = LegChain::new(&model, name).unwrap();
            assert_eq!(chain.joints().len(), 6);
            let k = chain.forward(&model, &s.theta, &s.theta_dot);
            let id = model.frame_id(name).unwrap();
            let (p, rot) = frame_placement(&model, &d, id);
            let v = frame_velocity(&model, &d, id);
            assert!((k.p_sole_b - p).length() < 1e-12);
            assert!(k.rot_sole_b.abs_diff_eq(rot, 1e-12));
            assert!((k.v_sole_rel_b - DVec3::new(v[0], v[1], v[2])).length() < 1e-12);
            assert!((k.omega_sole_rel_b - DVec3::new(v[3], v[4], v[5])).length() < 1e-12);
        }
    }
}

#[test]
fn static_tilt_is_recovered_from_the_accelerometer() {
    let cfg = EstimatorConfig {
        init_tilt_from_accelerometer: false,
        ..Default::default()
    };
    let (model, mut est, x0) = setup(cfg);
    let q_true = DQuat::from_rotation_z(0.4)
        * DQuat::from_rotation_x(10f64.to_radians())
        * DQuat::from_rotation_y(-5f64.to_radians());
    let tr = Truth {
        q: q_true,
        ..Truth::standing(&x0)
    };
    est.reset(x0.r_base_w, DQuat::from_rotation_z(0.4));
    let m = |k: usize| tr.measure(k as f64 * DT, (0.0, 0.0), (false, false));
    let e0 = tilt_error_deg(
        update(&model, &mut est, &m(0)).unwrap().state.quat_base_w,
        q_true,
    );
    assert!(e0 > 10.0, "starts level: {e0}");
    let mut e = e0;
    for k in 1..30_000 {
        e = tilt_error_deg(
            update(&model, &mut est, &m(k)).unwrap().state.quat_base_w,
            q_true,
        );
    }
    assert!(e < 0.01, "tilt error after 30 s: {e} deg");
    // From the first sample when asked to.
    let (model, mut est, _) = setup(EstimatorConfig::default());
    est.reset(x0.r_base_w, DQuat::from_rotation_z(0.4));
    let x = update(&model, &mut est, &m(0)).unwrap().state;
    assert!(tilt_error_deg(x.quat_base_w, q_true) < 1e-6);
}

#[test]
fn constant_rotation_is_integrated() {
    // Rotation about a fixed axis in the base, base origin at rest: the accelerometer sees
    // gravity only, so with or without its correction the integral must follow.
    let omega_b = DVec3::new(0.3, -0.2, 0.5);
    for kp in [0.0, 1.0] {
        let cfg = EstimatorConfig {
            attitude_kp: kp,
            ..Default::default()
        };
        let (model, mut est, x0) = setup(cfg);
        let q0 = DQuat::from_rotation_x(0.1);
        est.reset(x0.r_base_w, q0);
        let mut worst: f64 = 0.0;
        for k in 0..3000 {
            let t = k as f64 * DT;
            let q = q0 * DQuat::from_scaled_axis(omega_b * t);
            let tr = Truth {
                q,
                omega_w: q * omega_b,
                ..Truth::standing(&x0)
            };
            let x = update(&model, &mut est, &tr.measure(t, (0.0, 0.0), (false, false)))
                .unwrap()
                .state;
            worst = worst.max(angle_deg(x.quat_base_w, q));
            assert!((x.omega_base_w - q * omega_b).length() < 1e-6);
        }
        assert!(worst < 1e-4, "kp {kp}: orientation error {worst} deg");
    }
}

#[test]
fn gyro_bias_is_estimated() {
    // Level base: the observable bias is the part perpendicular to "up" (here x, y); the part
    // along "up" (yaw) has no reference and stays at its start value, 0.
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    let q_true = DQuat::from_rotation_z(0.3);
    let bias = DVec3::new(0.01, -0.02, 0.0);
    est.reset(x0.r_base_w, q_true);
    let tr = Truth {
        q: q_true,
        ..Truth::standing(&x0)
    };
    let mut e = None;
    for k in 0..60_000 {
        let mut m = tr.measure(k as f64 * DT, (0.0, 0.0), (false, false));
        m.gyro_imu += bias;
        e = Some(*update(&model, &mut est, &m).unwrap());
    }
    let e = e.unwrap();
    let b = e.quality.gyro_bias_imu;
    assert!((b - bias).length() < 1e-5, "bias {b:?} vs {bias:?}");
    assert!(tilt_error_deg(e.state.quat_base_w, q_true) < 0.01);
    assert!(e.state.omega_base_w.length() < 1e-4);
}

#[test]
fn long_noisy_static_run_stays_bounded() {
    // 60 s standing on both feet with gyro/accelerometer/encoder noise and a roll/pitch gyro
    // bias (yaw has no reference, so its bias is zero here); figures after the bias has
    // converged (20 s; the start-up transient θ = b t e^(−k_p t/2) peaks at 2/k_p s).
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    let tr = Truth::standing(&x0);
    let mut n = Noise(11);
    est.reset(x0.r_base_w, x0.quat_base_w);
    let bias = DVec3::new(0.005, -0.004, 0.0);
    let (mut max_tilt, mut max_pos, mut sum_v2, mut count) = (0.0f64, 0.0f64, 0.0, 0.0);
    for k in 0..60_000 {
        let mut m = tr.measure(k as f64 * DT, (35.0, 35.0), (true, true));
        m.gyro_imu += bias + n.vec3(0.003);
        m.acc_imu += n.vec3(0.05);
        for j in 0..NJ {
            m.theta[j] += n.normal() * 2e-4;
            m.theta_dot[j] += n.normal() * 0.05;
        }
        let x = update(&model, &mut est, &m).unwrap().state;
        if k > 20_000 {
            max_tilt = max_tilt.max(tilt_error_deg(x.quat_base_w, tr.q));
            max_pos = max_pos.max((x.r_base_w - tr.r).length());
            sum_v2 += x.v_base_w.length_squared();
            count += 1.0;
        }
    }
    let v_rms = (sum_v2 / count).sqrt();
    assert!(max_tilt < 0.1, "tilt error {max_tilt} deg");
    assert!(max_pos < 1e-3, "position drift {max_pos} m");
    assert!(v_rms < 3e-3, "velocity RMS {v_rms} m/s");
}

/// A leg motion in right single support: sinusoidal right-leg joints, a turning and rolling
/// base, the right sole origin fixed in world. Truth from the whole-body kinematics.
fn leg_motion(model: &Model<NJ>, x0: &RobotState<NJ>, t: f64) -> Truth {
    let w = 2.0 * std::f64::consts::PI * 1.2;
    let joints = |t: f64| {
        let mut th = x0.theta;
        let mut thd = SVector::<f64, NJ>::zeros();
        for (j, amp) in [(0usize, 0.05), (1, 0.08), (2, 0.15), (3, -0.2), (4, 0.12)] {
            th[j] += amp * (w * t + j as f64).sin();
            thd[j] = amp * w * (w * t + j as f64).cos();
        }
        (th, thd)
    };
    let psi = |t: f64| 0.3 * (0.7 * t).sin();
    let phi = |t: f64| 0.05 * (1.9 * t).sin();
    let rot = |t: f64| DQuat::from_rotation_z(psi(t)) * DQuat::from_rotation_x(phi(t));
    let p_fix = DVec3::new(0.02, -0.04, 0.0);
    let r_base = |t: f64| p_fix - rot(t) * soles_b(model, &joints(t).0)[0];
    let h = 1e-4;
    let (theta, theta_dot) = joints(t);
    let psi_dot = (psi(t + h) - psi(t - h)) / (2.0 * h);
    let phi_dot = (phi(t + h) - phi(t - h)) / (2.0 * h);
    Truth {
        r: r_base(t),
        q: rot(t),
        v: (r_base(t + h) - r_base(t - h)) / (2.0 * h),
        omega_w: DVec3::Z * psi_dot + DQuat::from_rotation_z(psi(t)) * DVec3::X * phi_dot,
        a: (r_base(t + h) - 2.0 * r_base(t) + r_base(t - h)) / (h * h),
        theta,
        theta_dot,
    }
}

#[test]
fn base_velocity_is_recovered_from_leg_kinematics() {
    let model = hoap2();
    let x0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    // The oracle itself: with the truth's base twist the whole-body kinematics keeps the right
    // sole at rest.
    let tr = leg_motion(&model, &x0, 0.37);
    let s = RobotState {
        r_base_w: tr.r,
        quat_base_w: tr.q,
        theta: tr.theta,
        v_base_w: tr.v,
        omega_base_w: tr.omega_w,
        theta_dot: tr.theta_dot,
    };
    let mut d = Data::<NJ, NV>::new(&model);
    kinematics(&model, &mut d, &s);
    let v_sole = frame_velocity(&model, &d, model.frame_id("r_sole").unwrap());
    assert!(v_sole.fixed_rows::<3>(0).norm() < 1e-6, "{v_sole}");
    assert!(tr.v.length() > 0.05, "the motion moves the base: {}", tr.v);

    // With and without subtracting the kinematic base acceleration from the accelerometer;
    // the filter starts at the true pose (the first sample's accelerometer is not at rest).
    let mut figures = vec![];
    for acc_compensation in [true, false] {
        let mut est = EstimatorState::new(
            &model,
            HOAP2_FEET,
            EstimatorConfig {
                init_tilt_from_accelerometer: false,
                acc_compensation,
                // The fixed sole turns with the base here: not flat, no flat-foot reference.
                attitude_sole_kp: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let t0 = leg_motion(&model, &x0, 0.0);
        est.reset(t0.r, t0.q);
        let (mut max_v, mut max_r, mut max_q) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..3000 {
            let t = k as f64 * DT;
            let tr = leg_motion(&model, &x0, t);
            let x = update(&model, &mut est, &tr.measure(t, (70.0, 0.0), (true, false)))
                .unwrap()
                .state;
            max_v = max_v.max((x.v_base_w - tr.v).length());
            max_r = max_r.max((x.r_base_w - tr.r).length());
            max_q = max_q.max(angle_deg(x.quat_base_w, tr.q));
        }
        figures.push((max_v, max_r, max_q));
    }
    let (max_v, max_r, max_q) = figures[0];
    assert!(max_v < 1e-3, "velocity error {max_v} m/s");
    assert!(max_r < 1e-4, "position error {max_r} m");
    assert!(max_q < 0.03, "orientation error {max_q} deg");
    // Without the compensation the base's own acceleration tilts the gravity reference.
    assert!(figures[1].2 > 10.0 * max_q, "{figures:?}");
}

#[test]
fn an_anchor_switch_does_not_jump() {
    // Standing pose; the left knee reading drifts during double support (the two feet then
    // disagree by millimetres), then right swing, touch-down, left swing.
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    let tr = Truth::standing(&x0);
    est.reset(x0.r_base_w, x0.quat_base_w);
    // (end time, normal forces, plan stance) per phase.
    type Phase = (f64, (f64, f64), (bool, bool));
    let phases: [Phase; 5] = [
        (0.5, (35.0, 35.0), (true, true)),
        (1.0, (0.0, 70.0), (false, true)),
        (1.5, (35.0, 35.0), (true, true)),
        (2.0, (70.0, 0.0), (true, false)),
        (2.5, (35.0, 35.0), (true, true)),
    ];
    let mut prev: Option<DVec3> = None;
    let (mut max_step, mut max_disagree) = (0.0f64, 0.0f64);
    let mut touchdown_steps = Vec::new();
    let mut last_contacts = (true, true);
    for k in 0..2500 {
        let t = k as f64 * DT;
        let &(_, fz, plan) = phases.iter().find(|p| t < p.0).unwrap();
        let mut m = tr.measure(t, fz, plan);
        m.theta[9] += 0.03 * (t / 0.5).min(1.0); // left knee
        let e = *update(&model, &mut est, &m).unwrap();
        let c = (e.quality.contact_r, e.quality.contact_l);
        if let Some(p) = prev {
            let step = (e.state.r_base_w - p).length();
            max_step = max_step.max(step);
            if (c.0 && !last_contacts.0) || (c.1 && !last_contacts.1) {
                touchdown_steps.push(step);
            }
        }
        last_contacts = c;
        max_disagree = max_disagree.max(e.quality.feet_disagreement_m);
        prev = Some(e.state.r_base_w);
    }
    assert_eq!(touchdown_steps.len(), 2, "two touch-downs");
    assert!(max_disagree > 2e-3, "the feet disagree: {max_disagree} m");
    assert!(
        max_step < 0.1 * max_disagree,
        "largest per-tick move {max_step} m vs disagreement {max_disagree} m"
    );
    for s in touchdown_steps {
        assert!(s < 1e-5, "a touch-down moved the estimate by {s} m");
    }
}

#[test]
fn contact_needs_the_plan_and_the_force_with_hysteresis() {
    let mut h = ContactHysteresis::default();
    let mode = ContactMode::PlanAndForce;
    let seq = [
        (0.0, true, false),
        (7.0, true, false), // between off (4) and on (10): stays off
        (12.0, true, true),
        (7.0, true, true),    // stays on
        (12.0, false, false), // plan says swing
        (12.0, true, true),
        (3.0, true, false),
    ];
    for (i, (f, plan, want)) in seq.into_iter().enumerate() {
        assert_eq!(h.update(f, plan, 10.0, 4.0, mode), want, "step {i}");
    }
    let mut h = ContactHysteresis::default();
    assert!(h.update(12.0, false, 10.0, 4.0, ContactMode::Force));
    assert!(h.update(0.0, true, 10.0, 4.0, ContactMode::Plan));
    // Through the estimator.
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    est.reset(x0.r_base_w, x0.quat_base_w);
    let tr = Truth::standing(&x0);
    let mut c = vec![];
    for (k, fr) in [0.0, 7.0, 12.0, 7.0, 3.0].into_iter().enumerate() {
        let e = update(
            &model,
            &mut est,
            &tr.measure(k as f64 * DT, (fr, 40.0), (true, true)),
        )
        .unwrap();
        c.push(e.quality.contact_r);
        assert!(e.quality.contact_l);
    }
    assert_eq!(c, [false, false, true, true, false]);
}

#[test]
fn every_bad_input_is_an_error_named() {
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    est.reset(x0.r_base_w, x0.quat_base_w);
    let tr = Truth::standing(&x0);
    let good = |k: usize| tr.measure(k as f64 * DT, (35.0, 35.0), (true, true));
    let last = *update(&model, &mut est, &good(0)).unwrap();
    type Spoil = fn(&mut Measurements<NJ>);
    let cases: [(&str, Spoil); 10] = [
        ("t", |m| m.t = f64::NAN),
        ("theta", |m| m.theta[4] = f64::NAN),
        ("theta_dot", |m| m.theta_dot[0] = f64::INFINITY),
        ("gyro_imu", |m| m.gyro_imu.y = f64::NAN),
        ("acc_imu", |m| m.acc_imu.z = f64::NEG_INFINITY),
        ("quat_imu_w", |m| {
            m.quat_imu_w = Some(DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0))
        }),
        ("wrench_r_w", |m| m.wrench_r_w[2] = f64::NAN),
        ("wrench_l_w", |m| m.wrench_l_w[4] = f64::NAN),
        ("plan_sole_z_r_w", |m| m.plan_sole_z_r_w = Some(f64::NAN)),
        ("plan_sole_z_l_w", |m| {
            m.plan_sole_z_l_w = Some(f64::INFINITY)
        }),
    ];
    for (field, spoil) in cases {
        let mut m = good(1);
        spoil(&mut m);
        assert_eq!(
            update(&model, &mut est, &m).err(),
            Some(EstimateError::NonFinite { field })
        );
        assert_eq!(*est.estimate(), last, "{field}: the last estimate is kept");
    }
    let mut m = good(1);
    m.quat_imu_w = Some(DQuat::from_xyzw(0.0, 0.0, 0.0, 1.1));
    assert!(matches!(
        update(&model, &mut est, &m),
        Err(EstimateError::AttitudeInputNorm { .. })
    ));
    assert!(matches!(
        update(&model, &mut est, &good(0)),
        Err(EstimateError::TimeStep { .. })
    ));
    assert!(matches!(
        update(&model, &mut est, &good(100)),
        Err(EstimateError::TimeStep { .. })
    ));
    update(&model, &mut est, &good(1)).unwrap();
}

#[test]
fn a_diverging_estimate_is_an_error() {
    // Speed: a large horizontal acceleration with no foot to correct it.
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    est.reset(x0.r_base_w, x0.quat_base_w);
    let tr = Truth {
        a: DVec3::new(20.0, 0.0, 0.0),
        ..Truth::standing(&x0)
    };
    let r = (0..200).find_map(|k| {
        update(
            &model,
            &mut est,
            &tr.measure(k as f64 * DT, (0.0, 0.0), (false, false)),
        )
        .err()
    });
    assert!(matches!(r, Some(EstimateError::Speed { .. })), "{r:?}");

    // Attitude innovation: a gyro bias far beyond what the filter can hold.
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    est.reset(x0.r_base_w, x0.quat_base_w);
    let tr = Truth::standing(&x0);
    let r = (0..5000).find_map(|k| {
        let mut m = tr.measure(k as f64 * DT, (0.0, 0.0), (false, false));
        m.gyro_imu.x += 1.0;
        update(&model, &mut est, &m).err()
    });
    assert!(
        matches!(r, Some(EstimateError::AttitudeInnovation { .. })),
        "{r:?}"
    );

    // Feet disagree: one leg's reading jumps while both feet are anchored.
    let (model, mut est, x0) = setup(EstimatorConfig::default());
    est.reset(x0.r_base_w, x0.quat_base_w);
    let tr = Truth::standing(&x0);
    update(
        &model,
        &mut est,
        &tr.measure(0.0, (35.0, 35.0), (true, true)),
    )
    .unwrap();
    let mut m = tr.measure(DT, (35.0, 35.0), (true, true));
    m.theta[9] += 0.5;
    assert!(matches!(
        update(&model, &mut est, &m),
        Err(EstimateError::FeetDisagree { .. })
    ));
}

#[test]
fn attitude_input_corrects_roll_and_pitch_only() {
    let cfg = EstimatorConfig {
        attitude_kp: 0.0,
        attitude_input_kp: 1.0,
        attitude_input_yaw_kp: 0.0,
        init_tilt_from_accelerometer: false,
        ..Default::default()
    };
    let (model, mut est, x0) = setup(cfg);
    let q_true = DQuat::from_rotation_x(0.1);
    est.reset(x0.r_base_w, DQuat::IDENTITY);
    let tr = Truth {
        q: q_true,
        ..Truth::standing(&x0)
    };
    let mut x = None;
    for k in 0..30_000 {
        let mut m = tr.measure(k as f64 * DT, (0.0, 0.0), (false, false));
        m.quat_imu_w = Some(DQuat::from_rotation_z(0.5) * q_true); // drifted yaw
        x = Some(update(&model, &mut est, &m).unwrap().state);
    }
    let q = x.unwrap().quat_base_w;
    assert!(tilt_error_deg(q, q_true) < 1e-3);
    assert!(angle_deg(q, q_true) < 1e-3, "yaw stays the gyro's");
}

/// Heading error (deg, wrapped) of `est` against `truth`.
fn yaw_error_deg(est: DQuat, truth: DQuat) -> f64 {
    let h = |q: DQuat| {
        let x = q * DVec3::X;
        x.y.atan2(x.x)
    };
    let d = h(est) - h(truth);
    d.sin().atan2(d.cos()).abs().to_degrees()
}

/// Standing base, yaw-axis gyro bias; the attitude input sees the true attitude behind its own
/// yaw origin (`yaw0_input`), from `t_input_on` to `t_input_off`. Returns the yaw error (deg)
/// and the estimated yaw bias at the end, at `t_end`, and the largest yaw error after `t_check`.
fn yaw_run(
    yaw_kp: f64,
    yaw_rate: f64,
    input: (f64, f64),
    t_end: f64,
    t_check: f64,
) -> (f64, f64, f64) {
    let cfg = EstimatorConfig {
        attitude_input_yaw_kp: yaw_kp,
        ..Default::default()
    };
    let (model, mut est, x0) = setup(cfg);
    let bias = DVec3::new(0.0, 0.0, 2e-3);
    let yaw0_input = 0.9;
    let q_start = DQuat::from_rotation_z(3.0) * x0.quat_base_w;
    est.reset(x0.r_base_w, q_start);
    let n = (t_end / DT).round() as usize;
    let (mut err, mut worst, mut b) = (0.0, 0.0f64, 0.0);
    for k in 0..=n {
        let t = k as f64 * DT;
        let q = DQuat::from_rotation_z(yaw_rate * t) * q_start;
        let tr = Truth {
            q,
            omega_w: DVec3::Z * yaw_rate,
            ..Truth::standing(&x0)
        };
        // No stance feet: a base turning over fixed joints would drag anchored soles.
        let mut m = tr.measure(t, (0.0, 0.0), (false, false));
        m.gyro_imu += bias;
        if t >= input.0 && t < input.1 {
            m.quat_imu_w = Some(DQuat::from_rotation_z(yaw0_input) * q);
        }
        let e = update(&model, &mut est, &m).unwrap();
        assert_eq!(
            e.quality.yaw_input_used,
            yaw_kp > 0.0 && k > 0 && m.quat_imu_w.is_some()
        );
        err = yaw_error_deg(e.state.quat_base_w, q);
        if t >= t_check {
            worst = worst.max(err);
        }
        b = e.quality.gyro_bias_imu.z;
    }
    (err, b, worst)
}

#[test]
fn attitude_input_heading_holds_the_yaw_and_its_gyro_bias() {
    // The input's heading change since its first sample corrects yaw; its yaw origin (0.9 rad
    // off the walk's frame) does not matter. 2e-3 rad/s yaw bias for 40 s: the gyro integral
    // alone drifts 4.6 deg.
    let (e, b, _) = yaw_run(1.0, 0.0, (0.0, 1e9), 40.0, 0.0);
    assert!(e < 1e-3, "yaw error with the input's heading: {e} deg");
    assert!((b - 2e-3).abs() < 1e-5, "yaw gyro bias {b}");
    let (e, b, _) = yaw_run(0.0, 0.0, (0.0, 1e9), 40.0, 0.0);
    assert!(e > 4.0, "yaw gain 0: the gyro's drift {e} deg");
    assert!(b.abs() < 1e-9, "yaw bias unobservable: {b}");
    // No input at all (the sensor block's NaN quaternion): the gyro fallback.
    let (e, _, _) = yaw_run(1.0, 0.0, (1e9, 1e9), 40.0, 0.0);
    assert!(e > 4.0, "no input: the gyro's drift {e} deg");
    // The input appearing late (at 5 s) takes its yaw origin then: the gyro drift of the first
    // 5 s (2e-3 rad/s · 5 s = 0.573 deg) stays, none is added after, the bias converges.
    let (e, b, _) = yaw_run(1.0, 0.0, (5.0, 1e9), 45.0, 0.0);
    let before = (2e-3 * 5.0f64).to_degrees();
    assert!(
        (e - before).abs() < 1e-3,
        "late input: {e} deg (drift before it {before})"
    );
    assert!((b - 2e-3).abs() < 1e-5, "late input: bias {b}");
    // The input dropping out after 30 s: yaw goes on with the estimated bias (10 s more).
    let (e, _, _) = yaw_run(1.0, 0.0, (0.0, 30.0), 40.0, 0.0);
    assert!(e < 0.01, "after the input dropped out: {e} deg");
}

#[test]
fn attitude_input_heading_follows_a_turn_across_the_wrap() {
    // 0.5 rad/s for 20 s from yaw 3 rad: the heading crosses ±π three times (wrapped errors).
    let (_, _, worst) = yaw_run(1.0, 0.5, (0.0, 1e9), 20.0, 15.0);
    assert!(worst < 1e-3, "yaw error while turning: {worst} deg");
    let (_, _, worst) = yaw_run(0.0, 0.5, (0.0, 1e9), 20.0, 15.0);
    assert!(worst > 1.5, "gyro only: {worst} deg");
}

/// Standing base whose estimate starts `dz` m too high; the left foot, then the right lifts
/// (0.2 s) and touches down again at its true place, with the plan's sole height
/// `true z + plan_err`. Returns the base height error at the end (m), the corrections reported
/// at the two touch-downs (left, right) and whether a touch-down was rejected.
fn anchor_run(cfg: EstimatorConfig, dz: f64, plan_err: f64) -> (f64, [f64; 2], bool) {
    let (model, mut est, x0) = setup(cfg);
    est.reset(x0.r_base_w + DVec3::new(0.0, 0.0, dz), x0.quat_base_w);
    let tr = Truth::standing(&x0);
    let soles = soles_b(&model, &x0.theta).map(|p| x0.r_base_w + x0.quat_base_w * p);
    let (mut corr, mut rejected, mut k) = ([0.0; 2], false, 0usize);
    let mut e = None;
    // Both down 0.2 s, left up 0.2 s, both 0.2 s, right up 0.2 s, both 0.5 s.
    for (phase, (dur, r, l)) in [
        (200, true, true),
        (200, true, false),
        (200, true, true),
        (200, false, true),
        (500, true, true),
    ]
    .into_iter()
    .enumerate()
    {
        for _ in 0..dur {
            let fz = (if r { 35.0 } else { 0.0 }, if l { 35.0 } else { 0.0 });
            let mut m = tr.measure(k as f64 * DT, fz, (r, l));
            if k > 0 {
                m.plan_sole_z_r_w = Some(soles[0].z + plan_err);
                m.plan_sole_z_l_w = Some(soles[1].z + plan_err);
            }
            let q = update(&model, &mut est, &m).unwrap().quality;
            if q.anchor_height_correction_m != 0.0 && phase % 2 == 0 && phase > 0 {
                corr[phase / 2 - 1] = q.anchor_height_correction_m;
            }
            rejected |= q.anchor_height_rejected;
            e = Some(est.estimate().state.r_base_w.z - x0.r_base_w.z);
            k += 1;
        }
    }
    (e.unwrap(), corr, rejected)
}

#[test]
fn a_touch_down_anchors_the_height_at_the_plan_foothold() {
    // The estimate starts 2 mm high (as after steps with a tilt error): each foot's touch-down
    // on its planned height removes its share; after both, the height is right.
    let dz = 2e-3;
    let (e, corr, rejected) = anchor_run(EstimatorConfig::default(), dz, 0.0);
    assert!(e.abs() < 1e-6, "height error after two touch-downs: {e} m");
    assert!(!rejected);
    // Left: −dz; with the left the only stance foot the base converges to its anchor, so the
    // right touches down where the estimate already is (correction ≈ 0).
    assert!((corr[0] + dz).abs() < 1e-5, "corrections {corr:?}");
    assert!(corr[1].abs() < 1e-6, "corrections {corr:?}");
    // Off: the error stays.
    let off = EstimatorConfig {
        anchor_height_from_plan: false,
        ..Default::default()
    };
    let (e, corr, _) = anchor_run(off, dz, 0.0);
    assert!((e - dz).abs() < 1e-5, "option off: {e} m");
    assert_eq!(corr, [0.0; 2]);
    // A plan height 6 mm off the estimate (> the 5 mm gate): not used, reported.
    let (e, corr, rejected) = anchor_run(EstimatorConfig::default(), 0.0, 6e-3);
    assert!(
        rejected && corr == [0.0; 2] && e.abs() < 1e-5,
        "{e} {corr:?}"
    );
    // Inside the gate the plan wins (4 mm plan error moves the estimate 4 mm).
    let (e, _, rejected) = anchor_run(EstimatorConfig::default(), 0.0, 4e-3);
    assert!(!rejected && (e - 4e-3).abs() < 1e-5, "{e}");
}

/// Static stance with both soles flat on the floor, accelerometer biased by `acc_bias`:
/// the tilt error (deg) after 30 s.
fn sole_tilt_run(cfg: EstimatorConfig, acc_bias: DVec3) -> f64 {
    let (model, mut est, x0) = setup(cfg);
    // The base orientation that makes the (symmetric) crouch's soles flat.
    let rot = LegChain::new(&model, "r_sole")
        .unwrap()
        .forward(&model, &x0.theta, &x0.theta_dot)
        .rot_sole_b;
    let q_true = DQuat::from_mat3(&rot.transpose()).normalize();
    est.reset(x0.r_base_w, q_true);
    let tr = Truth {
        q: q_true,
        ..Truth::standing(&x0)
    };
    let mut e = 0.0;
    for k in 0..30_000 {
        let mut m = tr.measure(k as f64 * DT, (35.0, 35.0), (true, true));
        m.acc_imu += acc_bias;
        e = tilt_error_deg(
            update(&model, &mut est, &m).unwrap().state.quat_base_w,
            q_true,
        );
    }
    e
}

#[test]
fn flat_stance_soles_give_the_tilt_despite_an_accelerometer_bias() {
    // 0.05 m/s² bias: the accelerometer alone tilts the estimate by 0.29 deg.
    let bias = DVec3::new(0.05, 0.0, 0.0);
    let acc_only = sole_tilt_run(
        EstimatorConfig {
            attitude_sole_kp: 0.0,
            ..Default::default()
        },
        bias,
    );
    assert!(acc_only > 0.25, "accelerometer only: {acc_only} deg");
    let both = EstimatorConfig {
        attitude_sole_kp: 3.0,
        ..Default::default()
    };
    let e = sole_tilt_run(both, bias);
    // Equilibrium of the two references: the bias's share k_a / (k_a + k_s) = 1/4.
    assert!(
        (e - acc_only / 4.0).abs() < 0.01,
        "soles k 3 + accelerometer k 1: {e} deg"
    );
    // The default k_s = 2: a third.
    let e = sole_tilt_run(EstimatorConfig::default(), bias);
    assert!((e - acc_only / 3.0).abs() < 0.01, "defaults: {e} deg");
    let soles_only = EstimatorConfig {
        attitude_kp: 0.0,
        attitude_sole_kp: 3.0,
        ..Default::default()
    };
    assert!(sole_tilt_run(soles_only, bias) < 1e-3);
    // A sole normal outside the gate (here: every one) is not used.
    let gated = EstimatorConfig {
        attitude_sole_kp: 3.0,
        attitude_sole_gate_deg: 1e-4,
        ..Default::default()
    };
    let e = sole_tilt_run(gated, bias);
    assert!((e - acc_only).abs() < 0.01, "gated: {e} deg");
}

#[test]
fn config_ranges_are_checked_by_field() {
    assert_eq!(EstimatorConfig::default().validate(), Ok(()));
    let e = EstimatorConfig {
        attitude_input_yaw_kp: -0.1,
        ..Default::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.0, "attitude_input_yaw_kp");
    let e = EstimatorConfig {
        attitude_input_yaw_kp: f64::NAN,
        ..Default::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.0, "attitude_input_yaw_kp");
    let e = EstimatorConfig {
        anchor_height_max_correction_m: 0.0,
        ..Default::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.0, "anchor_height_max_correction_m");
}

#[test]
fn update_does_not_allocate() {
    assert!(dcmwalk::alloc_count::installed());
    let (model, mut est, x0) = setup(EstimatorConfig {
        joint_velocity_cutoff_hz: 30.0,
        attitude_input_kp: 0.5,
        attitude_input_yaw_kp: 1.0,
        ..Default::default()
    });
    est.reset(x0.r_base_w, x0.quat_base_w);
    let mut total = 0;
    for k in 0..3000 {
        let t = k as f64 * DT;
        let tr = leg_motion(&model, &x0, t);
        let phase = (k / 400) % 3;
        let (fz, plan) = match phase {
            0 => ((35.0, 35.0), (true, true)),
            1 => ((70.0, 0.0), (true, false)),
            _ => ((0.0, 70.0), (false, true)),
        };
        let mut m = tr.measure(t, fz, plan);
        m.quat_imu_w = Some(tr.q);
        (m.plan_sole_z_r_w, m.plan_sole_z_l_w) = (Some(0.0), Some(0.0));
        let (r, n) = dcmwalk::alloc_count::count_in(|| update(&model, &mut est, &m).is_ok());
        std::hint::black_box(r);
        total += n;
    }
    assert_eq!(total, 0);
}

/// A 4-joint chain with negative principal axes, a general axis and rotated joint origins.
fn odd_chain_urdf() -> String {
    let link = |n: &str| {
        format!(
            r#"<link name="{n}"><inertial><origin xyz="0.01 0 -0.02" rpy="0 0 0"/><mass value="0.3"/>
<inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="1.5e-4"/></inertial></link>"#
        )
    };
    let joint = |n: &str, p: &str, c: &str, xyz: &str, rpy: &str, axis: &str| {
        format!(
            r#"<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/>
<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="5" velocity="5"/></joint>"#
        )
    };
    format!(
        r#"<?xml version="1.0"?><robot name="odd">{}{}{}{}{}
<link name="tip"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1e-6"/>
<inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial></link>
{}{}{}{}
<joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/><origin xyz="0.02 -0.01 -0.05" rpy="0.1 0 0.2"/></joint>
</robot>"#,
        link("base"),
        link("l1"),
        link("l2"),
        link("l3"),
        link("l4"),
        joint("j1", "base", "l1", "0 -0.05 0", "0 0 0", "0 -1 0"),
        joint("j2", "l1", "l2", "0 0 -0.1", "0.3 0 0", "-1 0 0"),
        joint("j3", "l2", "l3", "0.01 0 -0.1", "0 0 0", "0 0 -1"),
        joint("j4", "l3", "l4", "0 0 -0.05", "0 0.2 0", "0.6 0 0.8"),
    )
}

#[test]
fn leg_fk_handles_negative_general_axes_and_rotated_origins() {
    let model = Model::<4>::from_urdf_str(&odd_chain_urdf()).expect("odd chain URDF");
    let chain = LegChain::new(&model, "tip").unwrap();
    assert_eq!(chain.joints(), [0, 1, 2, 3]);
    let mut n = Noise(5);
    for _ in 0..20 {
        let s = RobotState::<4> {
            theta: SVector::from_fn(|_, _| n.normal()),
            theta_dot: SVector::from_fn(|_, _| n.normal()),
            ..Default::default()
        };
        let mut d = Data::<4, 10>::new(&model);
        kinematics(&model, &mut d, &s);
        let id = model.frame_id("tip").unwrap();
        let (p, rot) = frame_placement(&model, &d, id);
        let v = frame_velocity(&model, &d, id);
        let k = chain.forward(&model, &s.theta, &s.theta_dot);
        assert!((k.p_sole_b - p).length() < 1e-12);
        assert!(k.rot_sole_b.abs_diff_eq(rot, 1e-12));
        assert!((k.v_sole_rel_b - DVec3::new(v[0], v[1], v[2])).length() < 1e-12);
        assert!((k.omega_sole_rel_b - DVec3::new(v[3], v[4], v[5])).length() < 1e-12);
    }
}
