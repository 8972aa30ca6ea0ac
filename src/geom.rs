//! The one place where glam 3-D types meet nalgebra's fixed-size matrices.
use glam::{DMat3, DVec3};
use nalgebra::{Matrix3, Vector3};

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
