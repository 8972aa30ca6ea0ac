//! Unitree messages ↔ the project's blocks, in joint order through the [`JointMap`]: the
//! lowstate as a `SensorBlock`, a `CommandBlock` as the lowcmd (with the bridge's torque limit),
//! the bridge's damping command.
use crate::msg::{LowCmd, LowState, MotorCmd};
use crate::params::Params;
use dcmwalk_ipc::{
    CommandBlock, JointVector, Quat, SensorBlock, Vec3, Wrench, MODE_DAMPING, MODE_HOLD,
    MODE_TORQUE, SENSOR_FLAG_FREE_RUNNING, SENSOR_FLAG_HELLO,
};

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3 {
        v: a.map(f64::from),
    }
}

/// The sensor block of `s`. The G1 has no foot F/T: the wrenches are zero and the contact
/// flags 0 (the controller's estimator takes contact from elsewhere); no ground truth (NaN).
/// The IMU (`imu_in_pelvis`, axes of the pelvis) is passed as the base IMU; its offset from the
/// pelvis origin is not compensated (docs/g1-bridge.md).
pub fn sensor_block<const NJ: usize>(
    s: &LowState,
    p: &Params<NJ>,
    seq: u64,
    t_sim: f64,
    sat_mask: u32,
    out: &mut SensorBlock,
) {
    let m = |j: usize| &s.motor_state[p.map.motor[j]];
    let q: [f64; NJ] = std::array::from_fn(|j| f64::from(m(j).q));
    let qd: [f64; NJ] = std::array::from_fn(|j| f64::from(m(j).dq));
    let tau: [f64; NJ] = std::array::from_fn(|j| f64::from(m(j).tau_est));
    let over = (0..NJ).filter(|&j| qd[j].is_nan() || qd[j].abs() > p.velocity[j]);
    let [w, x, y, z] = s.imu_state.quaternion.map(f64::from);
    let nan3 = Vec3 { v: [f64::NAN; 3] };
    *out = SensorBlock {
        seq,
        t_sim,
        flags: SENSOR_FLAG_FREE_RUNNING | if seq == 0 { SENSOR_FLAG_HELLO } else { 0 },
        n_joints: NJ as u32,
        q: JointVector::from_head(&q),
        qd: JointVector::from_head(&qd),
        tau_meas: JointVector::from_head(&tau),
        imu_quat_w: Quat { xyzw: [x, y, z, w] },
        imu_omega_imu: v3(s.imu_state.gyroscope),
        imu_acc_imu: v3(s.imu_state.accelerometer),
        wrench_r_sole_w: Wrench::ZERO,
        wrench_l_sole_w: Wrench::ZERO,
        contact_r: 0,
        contact_l: 0,
        tau_sat_mask: sat_mask,
        qd_limit_mask: over.fold(0, |acc, j| acc | 1 << j),
        misses: 0,
        gt_r_base_w: nan3,
        gt_quat_base_w: Quat {
            xyzw: [f64::NAN; 4],
        },
        gt_v_base_w: nan3,
        gt_omega_base_w: nan3,
    };
}

/// A lowcmd with every mapped motor enabled (mode 1) at zero, the others off.
fn enabled<const NJ: usize>(p: &Params<NJ>) -> LowCmd {
    let mut c = LowCmd::default();
    for &m in &p.map.motor {
        c.motor_cmd[m].mode = 1;
    }
    c
}

/// kp 0, τ 0, kd `kd` on every mapped motor.
pub fn damping<const NJ: usize>(p: &Params<NJ>, kd: f64) -> LowCmd {
    let mut c = enabled(p);
    for &m in &p.map.motor {
        c.motor_cmd[m].kd = kd as f32;
    }
    c
}

/// The lowcmd of a command block and the joints whose feed-forward torque was clipped to the
/// effort limit (bit j); `Err(joint)` for a non-finite value (or an unknown mode: joint 0).
/// `MODE_HOLD`'s PD acts on the motor (τ + kp(q_ref − q) + kd(0 − q̇), the block's law).
pub fn lowcmd<const NJ: usize>(c: &CommandBlock, p: &Params<NJ>) -> Result<(LowCmd, u32), usize> {
    let mut out = enabled(p);
    let mut clipped = 0u32;
    for j in 0..NJ {
        let (tau, q_ref, kp, kd) = (c.tau.v[j], c.q_ref.v[j], c.kp.v[j], c.kd.v[j]);
        let m = match c.mode {
            MODE_TORQUE => (tau, 0.0, 0.0, 0.0),
            MODE_HOLD => (tau, q_ref, kp, kd),
            MODE_DAMPING => (0.0, 0.0, 0.0, kd),
            _ => return Err(0),
        };
        let (tau, q, kp, kd) = m;
        if !(tau.is_finite() && q.is_finite() && kp.is_finite() && kd.is_finite()) {
            return Err(j);
        }
        if kp < 0.0 || kd < 0.0 {
            return Err(j);
        }
        let lim = p.effort[j];
        let tau_c = tau.clamp(-lim, lim);
        if tau_c != tau {
            clipped |= 1 << j;
        }
        out.motor_cmd[p.map.motor[j]] = MotorCmd {
            mode: 1,
            q: q as f32,
            dq: 0.0,
            tau: tau_c as f32,
            kp: kp as f32,
            kd: kd as f32,
            reserve: 0,
        };
    }
    Ok((out, clipped))
}
