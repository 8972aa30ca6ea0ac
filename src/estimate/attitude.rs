//! Attitude filter: a Mahony-type nonlinear complementary filter on SO(3) with a gyro-bias
//! integral (Mahony, Hamel, Pflimlin 2008, "explicit complementary filter").
//!
//! With `u = R̂ᵀ e_z` the estimated "up" direction in IMU axes and reference directions `v_i`
//! measured in IMU axes (the accelerometer's gravity direction, the stance soles' normals,
//! optionally the "up" of an attitude-quaternion input), the correction `ω_mes = Σ k_i (v_i × u)` drives
//! `R̂̇ = R̂ [ω_gyro − b̂ + ω_mes]×` and `b̂̇ = −k_b ω_mes`. Only the directions of gravity are
//! references, so roll and pitch (and the roll/pitch gyro biases) converge; yaw is the gyro
//! integral (its bias is not observable here) unless an attitude input's heading is fused: then
//! `ω_mes` gains `k_ψ wrap(ψ_input + ψ_0 − ψ̂) u` (a rate about world "up"), and the yaw bias
//! converges too.

use glam::{DQuat, DVec3};

/// Attitude filter state: `R̂` (IMU = base → world) and the gyro bias `b̂` (IMU axes, rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attitude {
    pub quat_base_w: DQuat,
    pub gyro_bias_imu: DVec3,
}

impl Default for Attitude {
    fn default() -> Self {
        Self {
            quat_base_w: DQuat::IDENTITY,
            gyro_bias_imu: DVec3::ZERO,
        }
    }
}

/// The zero-yaw-change rotation `R` (IMU → world) with `Rᵀ e_z = up_imu`: roll and pitch from
/// one measured "up" direction.
pub fn tilt_from_up(up_imu: DVec3) -> DQuat {
    // Rᵀ e_z = up  ⇔  R up = e_z: the shortest arc from `up` to e_z.
    DQuat::from_rotation_arc(up_imu.normalize(), DVec3::Z)
}

/// Heading of the base x axis in the world's horizontal plane [rad] (yaw: `geom::yaw_of_quat`).
pub fn heading(q: DQuat) -> f64 {
    crate::geom::yaw_of_quat(q)
}

/// Keeps the yaw (heading of the base x axis) of `yaw_of` and the tilt of `tilt_of`.
pub fn with_yaw_of(tilt_of: DQuat, yaw_of: DQuat) -> DQuat {
    let dyaw = heading(yaw_of) - heading(tilt_of);
    (DQuat::from_rotation_z(dyaw) * tilt_of).normalize()
}

impl Attitude {
    /// Gyro prediction over `dt`: `R̂ exp((ω_gyro − b̂) dt)` (not stored).
    pub fn predict(&self, gyro_imu: DVec3, dt: f64) -> DQuat {
        (self.quat_base_w * DQuat::from_scaled_axis((gyro_imu - self.gyro_bias_imu) * dt))
            .normalize()
    }

    /// Stores `R̂ = predicted · exp(ω_mes dt)` and integrates the bias, `b̂ −= k_b ω_mes dt`, for
    /// the correction `omega_mes = Σ k_i (v_i × u)` (rad/s, IMU axes) formed on the prediction.
    pub fn correct(&mut self, predicted: DQuat, omega_mes: DVec3, k_b: f64, dt: f64) {
        self.gyro_bias_imu -= omega_mes * (k_b * dt);
        // exp of the small correction angle (|ω_mes dt| ≲ 1e-3): first order, then normalised.
        let h = omega_mes * (0.5 * dt);
        self.quat_base_w = (predicted * DQuat::from_xyzw(h.x, h.y, h.z, 1.0)).normalize();
    }
}
