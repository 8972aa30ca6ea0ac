//! Cost of one kinematic-inertial estimator `update` at HOAP-2 size (the tick grows by it when
//! `estimator = "kinematic_inertial"`), its leg FK alone, and the whole-body `kinematics` for
//! scale. Inputs cycle through 64 noisy standing samples with both feet loaded.
use criterion::{criterion_group, criterion_main, Criterion};
use dcmwalk::estimate::{update, EstimatorConfig, EstimatorState, LegChain, Measurements};
use dcmwalk::model::{Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{kinematics, posture, Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::SVector;
use std::hint::black_box;

const NJ: usize = HOAP2_NJ;

#[path = "../tests/integration/control_common/mod.rs"]
mod control_common;
use control_common::Lcg;

fn bench(c: &mut Criterion) {
    let model =
        Model::<NJ>::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/models/hoap2.urdf"))
            .expect("models/hoap2.urdf");
    let robot = dcmwalk::robot::RobotDescription::hoap2().expect("models/hoap2.toml");
    let theta0 = posture::crouch(&model, &robot, "flat").expect("crouch");
    let mut rng = Lcg(7);
    let samples: Vec<Measurements<NJ>> = (0..64)
        .map(|_| {
            let mut m = Measurements::<NJ> {
                theta: theta0,
                ..Default::default()
            };
            for j in 0..NJ {
                m.theta[j] += 1e-3 * rng.next_f64();
                m.theta_dot[j] = 0.05 * rng.next_f64();
            }
            m.gyro_imu = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 0.01;
            m.acc_imu += DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 0.05;
            m.quat_imu_w = Some(DQuat::IDENTITY);
            m.wrench_r_w[2] = 35.0;
            m.wrench_l_w[2] = 35.0;
            m
        })
        .collect();
    let cfg = EstimatorConfig {
        joint_velocity_cutoff_hz: 50.0,
        attitude_input_kp: 0.5,
        ..Default::default()
    };
    let mut est = EstimatorState::new(&model, robot.feet(), cfg).expect("estimator");
    est.reset(DVec3::new(0.0, 0.0, 0.25), DQuat::IDENTITY);
    let mut k = 0usize;
    c.bench_function("estimate/update (both feet, all options)", |b| {
        b.iter(|| {
            let mut m = samples[k % samples.len()];
            m.t = k as f64 * 1e-3;
            k += 1;
            black_box(update(&model, &mut est, black_box(&m)).is_ok())
        })
    });
    let chain = LegChain::new(&model, "r_sole").expect("r_sole");
    let th: SVector<f64, NJ> = samples[0].theta;
    let thd: SVector<f64, NJ> = samples[0].theta_dot;
    c.bench_function("estimate/leg FK (one leg)", |b| {
        b.iter(|| black_box(chain.forward(&model, black_box(&th), black_box(&thd))))
    });
    let mut data = Data::<NJ, HOAP2_NV>::new(&model);
    let s = RobotState::<NJ> {
        theta: th,
        theta_dot: thd,
        ..Default::default()
    };
    c.bench_function("estimate/rbd kinematics (whole body, for scale)", |b| {
        b.iter(|| kinematics(&model, &mut data, black_box(&s)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
