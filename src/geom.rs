//! The one place where glam 3-D types meet nalgebra's fixed-size matrices, and the one
//! definition of each angle and height the layers share: [`z_bar`], [`tilt`], [`yaw`],
//! [`wrap_angle`] (the harness's Python twins are tested against `tests/fixtures/angles.json`,
//! which `tests/integration/robot_angles.rs` regenerates from these).
use glam::{DMat3, DQuat, DVec3};
use nalgebra::{Matrix3, Vector3};

/// `z̄` of method.md (3): the CoM height above the mean height of the two soles [m].
#[inline]
pub fn z_bar(com_z: f64, sole_z: [f64; 2]) -> f64 {
    com_z - 0.5 * (sole_z[0] + sole_z[1])
}

/// Tilt of a frame [rad]: the angle between its z axis and world z, in [0, π], from its
/// orientation `q` (frame → world; any nonzero norm: normalized here). `R_zz = 1 − 2 (x² + y²)/|q|²`.
#[inline]
pub fn tilt(q: DQuat) -> f64 {
    let n2 = q.length_squared();
    (1.0 - 2.0 * (q.x * q.x + q.y * q.y) / n2)
        .clamp(-1.0, 1.0)
        .acos()
}

/// Yaw (heading) of a frame [rad], in (−π, π]: the direction of its x axis `x_axis_w`
/// (world; the first column of its rotation) in the world's horizontal plane, `atan2(x_y, x_x)`.
#[inline]
pub fn yaw(x_axis_w: &Vector3<f64>) -> f64 {
    x_axis_w.y.atan2(x_axis_w.x)
}

/// [`yaw`] of the frame of orientation `q` (frame → world).
#[inline]
pub fn yaw_of_quat(q: DQuat) -> f64 {
    yaw(&to_na(q * DVec3::X))
}

/// [`yaw`] of the frame of rotation `rot` (frame → world).
#[inline]
pub fn yaw_of_rot(rot: &Matrix3<f64>) -> f64 {
    yaw(&rot.column(0).into_owned())
}

/// An angle (or an angle difference) wrapped to [−π, π) [rad]: `(a + π) mod 2π − π` (the
/// Euclidean remainder; 0 stays exactly 0, other angles within one rounding of π's).
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

/// glam vector → nalgebra vector.
#[inline]
pub fn to_na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra vector → glam vector.
#[inline]
pub fn to_glam(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// glam matrix → nalgebra matrix (same entries, glam is column-major too).
#[inline]
pub fn mat_to_na(m: DMat3) -> Matrix3<f64> {
    Matrix3::from_column_slice(&m.to_cols_array())
}

/// nalgebra matrix → glam matrix.
#[inline]
pub fn mat_to_glam(m: &Matrix3<f64>) -> DMat3 {
    DMat3::from_cols_slice(m.as_slice())
}

/// Skew-symmetric cross-product matrix `[v]×` (nalgebra).
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn round_trip_and_skew() {
        let m = DMat3::from_cols_array(&[1., 2., 3., 4., 5., 6., 7., 8., 9.]);
        let n = mat_to_na(m);
        assert_eq!(n[(0, 1)], 4.0);
        assert_eq!(mat_to_glam(&n), m);
        let a = Vector3::new(0.3, -1.2, 2.0);
        let b = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
        assert_eq!(
            to_glam(&to_na(DVec3::new(1., 2., 3.))),
            DVec3::new(1., 2., 3.)
        );
    }
}
