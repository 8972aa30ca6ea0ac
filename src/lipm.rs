//! The linear inverted pendulum's time constant, shared by the planner (`crate::plan`) and the
//! controller (`crate::control::dcm`): one definition of ω_X.

/// (3) `ω_X = sqrt(g / z̄)` [rad/s] from gravity magnitude `g` [m/s²] and CoM height `z̄` [m].
#[inline]
pub fn omega_x(g: f64, z_bar: f64) -> f64 {
    (g / z_bar).sqrt()
}
