//! The recorded walks every tick figure replays: the flat and stairs walks of HOAP-2 in closed
//! loop with the model plant (`dcmwalk::sim::ModelPlant`, whole plan), the ideal sensor values
//! of each recorded tick, and the recording file of `outputs --recording`.

use crate::error::BenchError;
use crate::{NJ, NV};
use dcmwalk::control::Gains;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::estimate::{EstimatorConfig, EstimatorState, Measurements};
use dcmwalk::model::{FrameId, Model};
use dcmwalk::plan::Support;
use dcmwalk::rbd::RobotState;
use dcmwalk::robot::{RobotDescription, RobotSpec};
use dcmwalk::sim::{integrate, ModelPlant};
use glam::{DQuat, DVec3};
use nalgebra::SVector;
use std::path::Path;

/// HOAP-2's robot spec (`models/hoap2.toml`, embedded) for `model`.
pub fn hoap2_spec(model: &Model<NJ>) -> Result<RobotSpec<NJ>, BenchError> {
    Ok(RobotSpec::from_model(
        RobotDescription::hoap2()?,
        model.clone(),
    )?)
}

/// The feet's frames (right, left) of HOAP-2's spec.
pub fn sole_frame_ids(model: &Model<NJ>) -> Result<[FrameId; 2], BenchError> {
    Ok(hoap2_spec(model)?.feet().frames)
}

/// The estimator of HOAP-2's spec (its feet), default config.
pub fn estimator(model: &Model<NJ>) -> Result<EstimatorState<NJ>, BenchError> {
    let spec = hoap2_spec(model)?;
    let [r, l] = &spec.feet().names;
    Ok(EstimatorState::new(
        model,
        [r, l],
        EstimatorConfig::default(),
    )?)
}

/// The initial crouch of a scenario: its posture of `models/hoap2.toml` (stand: `flat`),
/// standing on the soles.
pub fn initial_state(model: &Model<NJ>, scenario: Scenario) -> Result<RobotState<NJ>, BenchError> {
    let name = match scenario {
        Scenario::Stairs => "stairs",
        _ => "flat",
    };
    let spec = hoap2_spec(model)?;
    let theta = spec.crouch(name)?;
    Ok(spec.standing::<NV>(theta))
}

/// One recorded walk: the initial state and every `(t, state, support)` the controller saw.
pub struct Recording {
    pub name: &'static str,
    pub scenario: Scenario,
    pub state0: RobotState<NJ>,
    pub ticks: Vec<(f64, RobotState<NJ>, Support)>,
    /// Footsteps walked, plan finished, largest DCM tracking error (m) of the recording run.
    pub steps: usize,
    pub finished: bool,
    pub dcm_error_max_m: f64,
}

/// A controller of `scenario` set up on `s0` (the library's default configuration).
pub fn new_controller(
    model: &Model<NJ>,
    scenario: Scenario,
    s0: &RobotState<NJ>,
) -> Result<Controller<NJ, NV>, BenchError> {
    new_controller_with(model, scenario, s0, None)
}

/// [`new_controller`] with `gains` instead of the default ones (`None`: the default).
pub fn new_controller_with(
    model: &Model<NJ>,
    scenario: Scenario,
    s0: &RobotState<NJ>,
    gains: Option<&Gains>,
) -> Result<Controller<NJ, NV>, BenchError> {
    let mut cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    if let Some(g) = gains {
        cfg.control.gains = *g;
    }
    Ok(Controller::new(&hoap2_spec(model)?, cfg, s0)?)
}

/// The plant's rigid contacts for a support phase.
pub fn contacts(support: Support, soles: &[FrameId; 2]) -> &[FrameId] {
    match support {
        Support::Both => &soles[..],
        Support::Right => &soles[..1],
        Support::Left => &soles[1..],
    }
}

/// Closed loop over the whole plan (+0.2 s standing) with the model plant, 1 ms.
pub fn record(
    model: &Model<NJ>,
    name: &'static str,
    scenario: Scenario,
) -> Result<Recording, BenchError> {
    let s0 = initial_state(model, scenario)?;
    let mut c = new_controller(model, scenario, &s0)?;
    let duration = c
        .plan()
        .map(|p| p.duration())
        .ok_or(BenchError::NoPlan(name))?
        + 0.2;
    let soles = sole_frame_ids(model)?;
    let mut plant = ModelPlant::<NJ, NV>::new(model);
    let dt = 1e-3;
    let n = (duration / dt) as usize;
    let mut s = s0;
    let mut ticks = Vec::with_capacity(n);
    let mut dcm_error_max_m = 0.0f64;
    for k in 0..n {
        let t = k as f64 * dt;
        c.tick(t, &s).map_err(|source| BenchError::Tick {
            what: name.into(),
            t,
            source,
        })?;
        let r = c.report();
        dcm_error_max_m = dcm_error_max_m.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        ticks.push((t, s, r.support));
        let qdd = plant
            .qdd(model, &s, &r.tau, contacts(r.support, &soles))
            .ok_or(BenchError::Singular { what: name, t })?;
        integrate(&mut s, &qdd, dt);
    }
    let r = c.report();
    Ok(Recording {
        name,
        scenario,
        state0: s0,
        ticks,
        steps: r.step,
        finished: r.finished,
        dcm_error_max_m,
    })
}

/// What the robot's sensors would read at each recorded tick (ideal values): the encoders, the
/// gyro `Rᵀ ω`, the accelerometer `Rᵀ (a − g)` (a by finite difference), the weight on the
/// plan's stance feet and the attitude quaternion.
pub fn measurements(model: &Model<NJ>, rec: &Recording) -> Vec<Measurements<NJ>> {
    let n = rec.ticks.len();
    (0..n)
        .map(|k| {
            let (t, s, sup) = &rec.ticks[k];
            let (t1, s1, _) = &rec.ticks[(k + 1).min(n - 1)];
            let a_w = if t1 > t {
                (s1.v_base_w - s.v_base_w) / (t1 - t)
            } else {
                DVec3::ZERO
            };
            let q_inv = s.quat_base_w.inverse();
            let (r, l) = match sup {
                Support::Both => (true, true),
                Support::Right => (true, false),
                Support::Left => (false, true),
            };
            let w = model.total_mass() * model.g() / (r as u8 + l as u8) as f64;
            let mut m = Measurements::<NJ> {
                t: *t,
                theta: s.theta,
                theta_dot: s.theta_dot,
                gyro_imu: q_inv * s.omega_base_w,
                acc_imu: q_inv * (a_w - model.gravity),
                quat_imu_w: Some(s.quat_base_w),
                plan_stance_r: r,
                plan_stance_l: l,
                ..Default::default()
            };
            m.wrench_r_w[2] = if r { w } else { 0.0 };
            m.wrench_l_w[2] = if l { w } else { 0.0 };
            m
        })
        .collect()
}

fn state_values(s: &RobotState<NJ>, v: &mut Vec<f64>) {
    let q = s.quat_base_w;
    v.extend(s.r_base_w.to_array());
    v.extend([q.x, q.y, q.z, q.w]);
    v.extend(s.theta.iter());
    v.extend(
        s.v_base_w
            .to_array()
            .iter()
            .chain(&s.omega_base_w.to_array()),
    );
    v.extend(s.theta_dot.iter());
}

fn state_from(v: &[f64]) -> RobotState<NJ> {
    let d3 = |i: usize| DVec3::new(v[i], v[i + 1], v[i + 2]);
    RobotState {
        r_base_w: d3(0),
        quat_base_w: DQuat::from_xyzw(v[3], v[4], v[5], v[6]),
        theta: SVector::from_column_slice(&v[7..7 + NJ]),
        v_base_w: d3(7 + NJ),
        omega_base_w: d3(10 + NJ),
        theta_dot: SVector::from_column_slice(&v[13 + NJ..13 + 2 * NJ]),
    }
}

/// Values of one recorded state in the file.
const SV: usize = 13 + 2 * NJ;

/// The flat and stairs recordings, read from `path` when it exists, else recorded (and written
/// there when a path is given). File: per recording its tick count, the initial state, then
/// per tick `t`, the state, the support (0 both, 1 right, 2 left), f64 little-endian.
pub fn recordings(model: &Model<NJ>, path: Option<&Path>) -> Result<Vec<Recording>, BenchError> {
    let mut recs = vec![
        record(model, "flat", Scenario::Flat)?,
        record(model, "stairs", Scenario::Stairs)?,
    ];
    let Some(path) = path else { return Ok(recs) };
    if let Ok(b) = std::fs::read(path) {
        read_recordings(&b, path, &mut recs)?;
        println!("replaying the recording {}", path.display());
        return Ok(recs);
    }
    write_recordings(&recs, path)?;
    println!("wrote the recording {}", path.display());
    Ok(recs)
}

/// The states and supports of `recs` from the bytes of a recording file.
fn read_recordings(b: &[u8], path: &Path, recs: &mut [Recording]) -> Result<(), BenchError> {
    let v: Vec<f64> = b
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    let mut i = 0;
    for r in recs.iter_mut() {
        let n = *v
            .get(i)
            .ok_or_else(|| BenchError::content(path, "recording file too short"))?
            as usize;
        if v.len() < i + 1 + SV + n * (SV + 2) {
            return Err(BenchError::content(path, "too short"));
        }
        r.state0 = state_from(&v[i + 1..]);
        i += 1 + SV;
        r.ticks = (0..n)
            .map(|k| {
                let x = &v[i + k * (SV + 2)..];
                let sup = match x[1 + SV] as u8 {
                    1 => Support::Right,
                    2 => Support::Left,
                    _ => Support::Both,
                };
                (x[0], state_from(&x[1..]), sup)
            })
            .collect();
        i += n * (SV + 2);
    }
    Ok(())
}

fn write_recordings(recs: &[Recording], path: &Path) -> Result<(), BenchError> {
    let mut v = Vec::new();
    for r in recs {
        v.push(r.ticks.len() as f64);
        state_values(&r.state0, &mut v);
        for (t, s, sup) in &r.ticks {
            v.push(*t);
            state_values(s, &mut v);
            v.push(match sup {
                Support::Both => 0.0,
                Support::Right => 1.0,
                Support::Left => 2.0,
            });
        }
    }
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).map_err(BenchError::io(path))
}
