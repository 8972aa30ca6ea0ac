//! Foot damping (CoP admittance; issue 25 item 2, not in the paper): a contact foot's roll and
//! pitch offset follows the error of its measured ankle torque, so that a sole that lands tilted
//! or on an edge turns until the measured CoP comes to the commanded one (Kajita et al. 2010's
//! damping control; mc_rtc's stabilizer `copAdmittance`, clamped there to ≤ 0.1).
//!
//! Law, per axis of the sole frame (x: roll, y: pitch; the moments about the sole origin):
//! `θ̇ = A (τ_meas − τ_des) − θ / T`, with `θ` bounded to `±θ_max`. Sign: a measured moment
//! larger than commanded about +x means the ground pushes harder under the sole's +y half
//! (it is higher there); a positive roll lifts that half. Likewise about y. Discretised exactly
//! for a torque error held over the tick, `θ⁺ = θ e^{−dt/T} + A T (1 − e^{−dt/T}) (τ_meas − τ_des)`
//! (`T = ∞`: `θ⁺ = θ + A dt (τ_meas − τ_des)`). Tick-safe: no heap, no panic; a non-finite
//! measurement leaves the offset unchanged.

/// The law's settings (`[control.gains]` `foot_damping_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootDampingGains {
    /// `A` [rad/(s·N·m)] (0: off).
    pub admittance: f64,
    /// `T` [s], the return of the offset to zero (∞: none).
    pub leak_s: f64,
    /// `θ_max` [rad].
    pub max_rad: f64,
}

/// One foot's offset `θ = (roll, pitch)` [rad] and its rate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootDamping {
    pub theta: [f64; 2],
    pub theta_dot: [f64; 2],
    /// An axis was at its bound this tick.
    pub saturated: bool,
}

impl FootDamping {
    /// One tick of `dt` s with the measured and commanded moments `(τ_x, τ_y)` about the sole
    /// origin in the sole frame [N·m].
    pub fn update(
        &mut self,
        tau_meas: &[f64; 2],
        tau_des: &[f64; 2],
        dt: f64,
        g: &FootDampingGains,
    ) -> &Self {
        let finite = tau_meas.iter().chain(tau_des).all(|v| v.is_finite());
        if !(finite && dt > 0.0) {
            self.theta_dot = [0.0; 2];
            return self;
        }
        let (decay, gain) = if g.leak_s.is_finite() {
            let d = (-dt / g.leak_s).exp();
            (d, g.admittance * g.leak_s * (1.0 - d))
        } else {
            (1.0, g.admittance * dt)
        };
        self.saturated = false;
        for k in 0..2 {
            let next = self.theta[k] * decay + gain * (tau_meas[k] - tau_des[k]);
            let held = next.clamp(-g.max_rad, g.max_rad);
            self.saturated |= held != next;
            self.theta_dot[k] = (held - self.theta[k]) / dt;
            self.theta[k] = held;
        }
        self
    }
}
