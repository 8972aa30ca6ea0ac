//! Shared helpers of the control tests: a fixed-seed LCG and random fixed-size matrices.
#![allow(dead_code)]
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};

/// 64-bit LCG (Knuth's MMIX constants), uniform in [−1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    pub fn mat<const R: usize, const C: usize>(&mut self) -> SMatrix<f64, R, C> {
        SMatrix::from_fn(|_, _| self.next_f64())
    }
    pub fn vec<const R: usize>(&mut self) -> SVector<f64, R> {
        SVector::from_fn(|_, _| self.next_f64())
    }
    pub fn vec3(&mut self) -> Vector3<f64> {
        self.vec::<3>()
    }
    pub fn rotation(&mut self, max_angle: f64) -> Matrix3<f64> {
        let axis = self.vec3().normalize();
        let angle = max_angle * self.next_f64();
        *Rotation3::from_scaled_axis(axis * angle).matrix()
    }
}

/// Max-abs of a difference, for readable asserts.
pub fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}
