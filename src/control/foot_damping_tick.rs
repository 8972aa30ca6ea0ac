//! Foot damping in the tick (`control.gains.foot_damping`; issue 25 item 2, not in the paper):
//! per contact foot, [`super::foot_damping`]'s roll/pitch offset `θ` from the error between the
//! measured (F/T) and the commanded ankle moments, applied to that foot's contact task of the IK
//! (task 1, (18)). Without foot damping the contact task asks for zero sole acceleration; with
//! it, the sole holds an orientation target: the sole's measured orientation at the tick its
//! contact began (`R_a`, the anchor) turned by `θ` about the sole's x (roll) and y (pitch),
//!
//! `ω̇_c^ref = K_O,c e_O(R_a Rot(θ_x, θ_y, 0), R) − K_ω,c ω`,
//!
//! (21)'s orientation law with the contact's own gains (`foot_damping_k_o`, `foot_damping_k_w`)
//! and no rate feed-forward: the offset's rate
//! `θ̇` is the moment error times `A`, and fed to the sole's velocity target it passed the F/T
//! noise through `K_ω` (G1 on MuJoCo with the realistic sensors fell while standing, within
//! 0.12 s). At `θ = 0` the target is where the sole met the ground. A foot not in contact resets its
//! offset; a new contact re-anchors. The moments are read about the sole origin in the sole's
//! measured frame. Tick-safe: fixed-size, no heap, no panic; a non-finite measurement holds the
//! offset (the law's rule), a non-finite anchor or state gives a zero reference.
use super::angular::rotation_error;
use super::foot_damping::{FootDamping, FootDampingGains};
use super::Gains;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// One foot's measured state and moments for a tick (world-aligned, at the sole origin).
#[derive(Clone, Copy, Debug)]
pub struct FootDampingInput {
    /// The foot carries the robot this tick (the tick's contact state).
    pub in_contact: bool,
    /// The sole's measured orientation and angular velocity.
    pub rot_w: Matrix3<f64>,
    pub omega_w: Vector3<f64>,
    /// Measured (F/T; NaN: not measured) and commanded (16) moments [N·m].
    pub m_meas_w: Vector3<f64>,
    pub m_des_w: Vector3<f64>,
}

/// One foot's damping state across ticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootDampingFoot {
    /// The offset and its rate (zero off contact).
    pub damping: FootDamping,
    /// The sole's orientation when its contact began.
    pub anchor_w: Matrix3<f64>,
    /// The foot was a contact last tick.
    pub in_contact: bool,
}

impl Default for FootDampingFoot {
    fn default() -> Self {
        Self {
            damping: FootDamping::default(),
            anchor_w: Matrix3::identity(),
            in_contact: false,
        }
    }
}

/// The law's settings of `g` (`foot_damping_leak_s = 0`: no leak, `T = ∞`).
pub fn damping_gains(g: &Gains) -> FootDampingGains {
    FootDampingGains {
        admittance: g.foot_damping_admittance,
        leak_s: if g.foot_damping_leak_s > 0.0 {
            g.foot_damping_leak_s
        } else {
            f64::INFINITY
        },
        max_rad: g.foot_damping_max_rad,
    }
}

/// `(x, y)` of `R_wᵀ m_w`: a world-aligned moment in the sole frame.
fn sole_xy(rot_w: &Matrix3<f64>, m_w: &Vector3<f64>) -> [f64; 2] {
    let m_s = rot_w.transpose() * m_w;
    [m_s.x, m_s.y]
}

impl FootDampingFoot {
    /// One tick of `dt` s: the offset updated from `x`'s moments and the contact task's
    /// angular acceleration reference `ω̇_c^ref` [rad/s²] (world); zero off contact.
    pub fn tick(&mut self, x: &FootDampingInput, dt: f64, g: &Gains) -> Vector3<f64> {
        if !x.in_contact {
            *self = Self::default();
            return Vector3::zeros();
        }
        if !self.in_contact {
            self.in_contact = true;
            self.anchor_w = x.rot_w;
            self.damping = FootDamping::default();
        }
        let tau_meas = sole_xy(&x.rot_w, &x.m_meas_w);
        let tau_des = sole_xy(&x.rot_w, &x.m_des_w);
        let d = *self
            .damping
            .update(&tau_meas, &tau_des, dt, &damping_gains(g));
        let offset = Rotation3::new(Vector3::new(d.theta[0], d.theta[1], 0.0));
        let rot_target_w = self.anchor_w * offset.matrix();
        let e_o = rotation_error(&rot_target_w, &x.rot_w);
        let alpha = g.foot_damping_k_o * e_o - g.foot_damping_k_w * x.omega_w;
        if alpha.iter().all(|v| v.is_finite()) {
            alpha
        } else {
            Vector3::zeros()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> Gains {
        Gains {
            foot_damping: true,
            foot_damping_admittance: 2.0,
            foot_damping_leak_s: 0.0,
            foot_damping_max_rad: 0.1,
            ..Gains::robust()
        }
    }

    fn input(m_meas_w: Vector3<f64>, m_des_w: Vector3<f64>) -> FootDampingInput {
        FootDampingInput {
            in_contact: true,
            rot_w: Matrix3::identity(),
            omega_w: Vector3::zeros(),
            m_meas_w,
            m_des_w,
        }
    }

    /// A measured roll moment above the commanded one rolls the target (+x), the sole frame's
    /// axes read through its orientation, and leaving the contact resets it.
    #[test]
    fn a_moment_error_turns_the_target_and_a_lift_off_resets_it() {
        let g = gains();
        let mut f = FootDampingFoot::default();
        let x = input(Vector3::new(0.5, 0.0, 0.0), Vector3::zeros());
        let mut alpha = Vector3::zeros();
        for _ in 0..10 {
            alpha = f.tick(&x, 1e-3, &g);
        }
        // θ_x = A Δτ t = 2 · 0.5 · 0.01 = 0.01 rad; the reference turns the sole towards it
        // (the sole at rest: K_O θ).
        assert!((f.damping.theta[0] - 0.01).abs() < 1e-12, "{:?}", f.damping);
        assert_eq!(f.damping.theta[1], 0.0);
        assert!(alpha.x > 0.0 && alpha.y.abs() < 1e-12 && alpha.z.abs() < 1e-12);
        let expected = g.foot_damping_k_o * 0.01;
        assert!((alpha.x - expected).abs() < 1e-6 * expected, "{alpha}");
        // Off contact: offset and anchor reset, no reference.
        let off = FootDampingInput {
            in_contact: false,
            ..x
        };
        assert_eq!(f.tick(&off, 1e-3, &g), Vector3::zeros());
        assert_eq!(f, FootDampingFoot::default());
    }

    /// A sole yawed by 90°: a world x moment is the sole's −y (pitch), the anchor holds the
    /// yaw, and a non-finite measurement holds the offset.
    #[test]
    fn moments_are_read_in_the_sole_frame_and_nan_holds() {
        let g = gains();
        let mut f = FootDampingFoot::default();
        let rot_w =
            *Rotation3::from_axis_angle(&Vector3::z_axis(), core::f64::consts::FRAC_PI_2).matrix();
        let x = FootDampingInput {
            rot_w,
            ..input(Vector3::new(0.5, 0.0, 0.0), Vector3::zeros())
        };
        f.tick(&x, 1e-3, &g);
        assert!(f.damping.theta[0].abs() < 1e-15);
        assert!((f.damping.theta[1] + 1e-3).abs() < 1e-12, "{:?}", f.damping);
        let held = f.damping.theta;
        let nan = FootDampingInput {
            m_meas_w: Vector3::repeat(f64::NAN),
            ..x
        };
        let alpha = f.tick(&nan, 1e-3, &g);
        assert_eq!(f.damping.theta, held);
        assert!(alpha.iter().all(|v| v.is_finite()));
    }
}
