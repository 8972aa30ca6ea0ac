//! Swing-foot trajectories (method.md §3 "Swing foot", §10).
//!
//! Fifth-order interpolation with zero velocity and acceleration at lift-off and touch-down.
//! The sole stays flat (the paper's); its yaw follows the horizontal interpolation (constant
//! when lift-off and touch-down yaws are equal, as in both paper scenarios, so ω = α = 0 then).
//! A trailing foot's swing may add a toe-off ([`super::toe_off`], `control.gains.toe_off`, not
//! in the paper): the sole pitched about its toe line in the first part of the swing.

use nalgebra::{Matrix3, Vector3};

use super::dcm::Quintic3;
use super::footsteps::Footstep;

/// Shape of the swing path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SwingProfile {
    /// Flat ground (§10): x, y, yaw by one quintic over the whole swing,
    /// `z = z_a + (z_b − z_a) s(u) + h · 64 u³ (1 − u)³` (apex h at u = 0.5 on level ground).
    Bump { height: f64 },
    /// Stairs (§10): lift to `clearance` above the higher of the two treads for u ∈ [0, 0.4],
    /// move x, y, yaw across for u ∈ [0.2, 0.8], lower onto the tread for u ∈ [0.6, 1]; each
    /// part a quintic with zero end velocity and acceleration.
    LiftAcrossLower { clearance: f64 },
    /// Stairs up from a trailing foot (`walk.forward_lift`): as `LiftAcrossLower`, but x, y, yaw
    /// move across from the lift-off, u ∈ [0, 0.8], so the foot comes forward under the hip
    /// while it rises (a trailing foot lifted straight up behind the hip needs the ankle-pitch
    /// and knee joints far bent); the last 20 % is still a vertical descent.
    ForwardLift { clearance: f64 },
}

impl SwingProfile {
    /// The height parameter: the apex of `Bump`, the clearance above the higher tread otherwise.
    pub fn height(&self) -> f64 {
        match *self {
            SwingProfile::Bump { height } => height,
            SwingProfile::LiftAcrossLower { clearance }
            | SwingProfile::ForwardLift { clearance } => clearance,
        }
    }

    /// The same profile with height parameter `h`.
    pub fn with_height(&self, h: f64) -> Self {
        match self {
            SwingProfile::Bump { .. } => SwingProfile::Bump { height: h },
            SwingProfile::LiftAcrossLower { .. } => SwingProfile::LiftAcrossLower { clearance: h },
            SwingProfile::ForwardLift { .. } => SwingProfile::ForwardLift { clearance: h },
        }
    }
}

/// u-windows of the stairs profile (fractions of the swing time).
const LIFT: (f64, f64) = (0.0, 0.4);
const ACROSS: (f64, f64) = (0.2, 0.8);
const ACROSS_FORWARD: (f64, f64) = (0.0, 0.8);
const LOWER: (f64, f64) = (0.6, 1.0);

/// Quintic smoothstep `s(u) = 10u³ − 15u⁴ + 6u⁵` on u ∈ [0, 1] (clamped outside) and its
/// first two derivatives in u: s(0) = 0, s(1) = 1, s' = s'' = 0 at both ends.
#[inline]
pub fn smooth5(u: f64) -> [f64; 3] {
    if u <= 0.0 {
        return [0.0, 0.0, 0.0];
    }
    if u >= 1.0 {
        return [1.0, 0.0, 0.0];
    }
    let u2 = u * u;
    let u3 = u2 * u;
    [
        u3 * (10.0 + u * (-15.0 + 6.0 * u)),
        30.0 * u2 * (1.0 - u) * (1.0 - u),
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    ]
}

/// `smooth5` over the window [u0, u1] of u, derivatives in u.
#[inline]
fn window(u: f64, (u0, u1): (f64, f64)) -> [f64; 3] {
    let w = u1 - u0;
    let [s, ds, dds] = smooth5((u - u0) / w);
    [s, ds / w, dds / (w * w)]
}

/// Bump `b(u) = 64 u³ (1 − u)³` (b(0.5) = 1, zero value, slope and curvature at both ends)
/// and its derivatives in u.
#[inline]
pub fn bump(u: f64) -> [f64; 3] {
    if !(0.0..=1.0).contains(&u) {
        return [0.0, 0.0, 0.0];
    }
    let v = 1.0 - u;
    [
        64.0 * u * u * u * v * v * v,
        192.0 * u * u * v * v * (v - u),
        384.0 * u * v * (v * v - 3.0 * u * v + u * u),
    ]
}

/// Desired pose, twist and acceleration of one foot (world-aligned; sole-frame origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootRef {
    /// In contact according to the plan (the contact switch follows the plan, not the sensor).
    pub contact: bool,
    pub r_w: Vector3<f64>,
    pub v_w: Vector3<f64>,
    pub a_w: Vector3<f64>,
    /// Yaw about world z (rad) of the flat sole (a toe-off pitches it: `rot_w`).
    pub yaw: f64,
    /// Rotation sole → world, `R_z(yaw)` (times the toe-off's pitch about the sole's y).
    pub rot_w: Matrix3<f64>,
    pub omega_w: Vector3<f64>,
    pub alpha_w: Vector3<f64>,
}

/// The toe-off of one swing ([`super::toe_off`]), in absolute plan time (a retarget that moves the touch-down keeps
/// it: `SwingTrajectory::retargeted`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToePitch {
    /// The toe line's x in the sole frame [m].
    pub x_toe: f64,
    /// The largest pitch, heel up [rad], reached at `t_peak`.
    pub pitch: f64,
    /// The lift-off [s]: the pitch rises from 0 here…
    pub t_lift: f64,
    /// …to `pitch` here [s]…
    pub t_peak: f64,
    /// …and is back to 0 here [s].
    pub t_level: f64,
}

impl ToePitch {
    /// `φ`, `φ̇`, `φ̈` at `t` (0 outside `(t_lift, t_level)`).
    pub fn angle(&self, t: f64) -> [f64; 3] {
        let (up, down) = (self.t_peak - self.t_lift, self.t_level - self.t_peak);
        let [a, da, dda] = smooth5((t - self.t_lift) / up);
        let [b, db, ddb] = smooth5((t - self.t_peak) / down);
        [
            self.pitch * (a - b),
            self.pitch * (da / up - db / down),
            self.pitch * (dda / (up * up) - ddb / (down * down)),
        ]
    }

    /// `f` (the flat sole's reference at `t`) turned by the pitch about its toe line. With the
    /// flat sole's pose `(r, R)` and twist, the pitched sole is `(r + R c, R R_y(φ))`,
    /// `c = (I − R_y(φ)) (x_toe, 0, 0)`: its velocity and acceleration by the rigid-body
    /// composition of a motion `c(t)`, `R_y(φ(t))` relative to the flat sole's frame.
    pub fn apply(&self, f: &mut FootRef, t: f64) {
        let [phi, dphi, ddphi] = self.angle(t);
        if phi == 0.0 && dphi == 0.0 && ddphi == 0.0 {
            return;
        }
        let (s, c) = phi.sin_cos();
        let x = self.x_toe;
        // Relative motion in the flat sole's frame.
        let p_rel = Vector3::new(x * (1.0 - c), 0.0, x * s);
        let v_rel = Vector3::new(x * s, 0.0, x * c) * dphi;
        let a_rel = Vector3::new(x * s, 0.0, x * c) * ddphi
            + Vector3::new(x * c, 0.0, -x * s) * (dphi * dphi);
        let rot_rel = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
        let (w_rel, al_rel) = (Vector3::y() * dphi, Vector3::y() * ddphi);
        let (rot, w, al) = (f.rot_w, f.omega_w, f.alpha_w);
        let (r, v, a) = (rot * p_rel, rot * v_rel, rot * a_rel);
        let (w_r, al_r) = (rot * w_rel, rot * al_rel);
        f.a_w += al.cross(&r) + w.cross(&w.cross(&r)) + 2.0 * w.cross(&v) + a;
        f.v_w += w.cross(&r) + v;
        f.r_w += r;
        f.alpha_w += al_r + w.cross(&w_r);
        f.omega_w += w_r;
        f.rot_w = rot * rot_rel;
    }
}

/// `R_z(yaw)`.
#[inline]
pub fn rot_z(yaw: f64) -> Matrix3<f64> {
    let (s, c) = yaw.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

impl FootRef {
    /// A foot standing still on `f`.
    pub fn standing(f: &Footstep) -> Self {
        FootRef {
            contact: true,
            r_w: f.r_sole_w,
            v_w: Vector3::zeros(),
            a_w: Vector3::zeros(),
            yaw: f.yaw,
            rot_w: rot_z(f.yaw),
            omega_w: Vector3::zeros(),
            alpha_w: Vector3::zeros(),
        }
    }
}

/// One swing from `from` (lift-off at `t_lift`) to `to` (touch-down at `t_touch`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingTrajectory {
    pub from: Footstep,
    pub to: Footstep,
    pub t_lift: f64,
    pub t_touch: f64,
    pub profile: SwingProfile,
    /// A mid-swing retarget ([`SwingTrajectory::retargeted`]); `None`: the planned swing.
    pub retarget: Option<SwingRetarget>,
    /// The toe-off of a trailing foot ([`super::toe_off`]); `None`: the sole stays flat.
    pub toe: Option<ToePitch>,
}

/// What a mid-swing retarget adds to the planned swing to its new target: from `t0` to the
/// touch-down, a quintic offset of the position and one of the yaw (in `x`) that start at the
/// difference between the old swing and the new planned one at `t0` (value, rate and
/// acceleration: the foot reference is C² there) and end at zero with zero rate and
/// acceleration at the touch-down (the foot lands on the new target at rest).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingRetarget {
    pub t0: f64,
    pub dr_w: Quintic3,
    pub dyaw: Quintic3,
}

impl SwingTrajectory {
    /// Reference at absolute time t (clamped into [t_lift, t_touch]; `contact` false on
    /// [t_lift, t_touch), the same half-open convention as the plan's phases).
    pub fn eval(&self, t: f64) -> FootRef {
        let dur = self.t_touch - self.t_lift;
        let u = ((t - self.t_lift) / dur).clamp(0.0, 1.0);
        let inv = 1.0 / dur;
        let pa = self.from.r_sole_w;
        let pb = self.to.r_sole_w;
        let dyaw = crate::geom::wrap_angle(self.to.yaw - self.from.yaw);
        // Horizontal weight h(u) and vertical z(u), with derivatives in u.
        let (hor, z) = match self.profile {
            SwingProfile::Bump { height } => {
                let s = smooth5(u);
                let b = bump(u);
                let dz = pb.z - pa.z;
                (
                    s,
                    [
                        pa.z + dz * s[0] + height * b[0],
                        dz * s[1] + height * b[1],
                        dz * s[2] + height * b[2],
                    ],
                )
            }
            SwingProfile::LiftAcrossLower { clearance }
            | SwingProfile::ForwardLift { clearance } => {
                let across = match self.profile {
                    SwingProfile::ForwardLift { .. } => ACROSS_FORWARD,
                    _ => ACROSS,
                };
                let apex = pa.z.max(pb.z) + clearance;
                let up = window(u, LIFT);
                let down = window(u, LOWER);
                let (rise, fall) = (apex - pa.z, pb.z - apex);
                (
                    window(u, across),
                    [
                        pa.z + rise * up[0] + fall * down[0],
                        rise * up[1] + fall * down[1],
                        rise * up[2] + fall * down[2],
                    ],
                )
            }
        };
        let dxy = Vector3::new(pb.x - pa.x, pb.y - pa.y, 0.0);
        let r_w = Vector3::new(pa.x + dxy.x * hor[0], pa.y + dxy.y * hor[0], z[0]);
        let v_w = (dxy * hor[1] + Vector3::new(0.0, 0.0, z[1])) * inv;
        let a_w = (dxy * hor[2] + Vector3::new(0.0, 0.0, z[2])) * (inv * inv);
        let yaw = self.from.yaw + dyaw * hor[0];
        let mut f = FootRef {
            contact: !(t >= self.t_lift && t < self.t_touch),
            r_w,
            v_w,
            a_w,
            yaw,
            rot_w: rot_z(yaw),
            omega_w: Vector3::new(0.0, 0.0, dyaw * hor[1] * inv),
            alpha_w: Vector3::new(0.0, 0.0, dyaw * hor[2] * inv * inv),
        };
        if let Some(c) = &self.retarget {
            if t >= c.t0 {
                let ([dr, dv, da], [dy, dw, dal]) = (c.dr_w.eval(t - c.t0), c.dyaw.eval(t - c.t0));
                f.r_w += dr;
                f.v_w += dv;
                f.a_w += da;
                f.yaw += dy.x;
                f.rot_w = rot_z(f.yaw);
                f.omega_w.z += dw.x;
                f.alpha_w.z += dal.x;
            }
        }
        if let Some(toe) = &self.toe {
            toe.apply(&mut f, t);
        }
        f
    }

    /// The planned swing from `from` to `to` (no retarget).
    pub fn planned(
        from: Footstep,
        to: Footstep,
        t_lift: f64,
        t_touch: f64,
        profile: SwingProfile,
    ) -> Self {
        SwingTrajectory {
            from,
            to,
            t_lift,
            t_touch,
            profile,
            retarget: None,
            toe: None,
        }
    }

    /// This swing retargeted at time `t` to land on `to` at `t_touch` (tick-safe): the planned
    /// swing from `from` to `to` over `[t_lift, t_touch]` plus a [`SwingRetarget`] that takes up,
    /// from `t` to `t_touch`, the difference between this swing's reference at `t` and the new
    /// one's: position, velocity, acceleration, yaw and its rate and acceleration are
    /// continuous at `t`, and the foot arrives on `to` with zero velocity and acceleration. Before
    /// the lift-off it is just the planned swing to `to`. `None` when `t_touch` is not after
    /// `t` (and the lift-off), or a value is not finite; a retarget of a retargeted swing starts
    /// from where that one is at `t`.
    pub fn retargeted(&self, t: f64, to: Footstep, t_touch: f64) -> Option<Self> {
        let finite = t.is_finite() && t_touch.is_finite() && to.yaw.is_finite();
        if !(finite && to.r_sole_w.iter().all(|v| v.is_finite())) {
            return None;
        }
        if !(t_touch > t && t_touch > self.t_lift) {
            return None;
        }
        // The toe-off keeps its times (the pitch is continuous at `t`); the retarget offsets
        // the flat sole it pitches.
        let planned = SwingTrajectory {
            toe: self.toe,
            ..Self::planned(self.from, to, self.t_lift, t_touch, self.profile)
        };
        if t <= self.t_lift {
            return Some(planned);
        }
        let (old, new) = (self.eval(t), planned.eval(t));
        let dr = [old.r_w - new.r_w, old.v_w - new.v_w, old.a_w - new.a_w];
        let yaw0 = crate::geom::wrap_angle(old.yaw - new.yaw);
        let dyaw = [
            Vector3::new(yaw0, 0.0, 0.0),
            Vector3::new(old.omega_w.z - new.omega_w.z, 0.0, 0.0),
            Vector3::new(old.alpha_w.z - new.alpha_w.z, 0.0, 0.0),
        ];
        let zero = [Vector3::zeros(); 3];
        let dur = t_touch - t;
        Some(SwingTrajectory {
            retarget: Some(SwingRetarget {
                t0: t,
                dr_w: Quintic3::new(&dr, &zero, dur),
                dyaw: Quintic3::new(&dyaw, &zero, dur),
            }),
            ..planned
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values and derivatives of the shape functions against their definitions (central
    /// differences), and the end conditions.
    #[test]
    fn shape_functions() {
        let h = 1e-6;
        for f in [smooth5 as fn(f64) -> [f64; 3], bump] {
            for k in 1..20 {
                let u = k as f64 / 20.0;
                let (m, c, p) = (f(u - h), f(u), f(u + h));
                assert!(((p[0] - m[0]) / (2.0 * h) - c[1]).abs() < 1e-6);
                assert!(((p[1] - m[1]) / (2.0 * h) - c[2]).abs() < 1e-5);
            }
            for u in [0.0, 1.0] {
                let v = f(u);
                assert!(v[1].abs() < 1e-12 && v[2].abs() < 1e-12);
            }
        }
        assert_eq!(smooth5(1.0)[0], 1.0);
        assert!((bump(0.5)[0] - 1.0).abs() < 1e-15);
        // 3π wraps to ±π (the boundary of [−π, π), within a rounding).
        let w = crate::geom::wrap_angle(3.0 * std::f64::consts::PI);
        assert!((w.abs() - std::f64::consts::PI).abs() < 1e-12, "{w}");
    }

    /// A yawing swing gives ω_z = d(yaw)/dt and the yaw ends at the touch-down yaw.
    #[test]
    fn yaw_is_interpolated() {
        let from = Footstep::new(super::super::Side::Left, Vector3::zeros());
        let to = Footstep {
            yaw: 0.3,
            r_sole_w: Vector3::new(0.1, 0.0, 0.0),
            ..from
        };
        let s = SwingTrajectory::planned(from, to, 1.0, 1.4, SwingProfile::Bump { height: 0.02 });
        let h = 1e-6;
        let (m, c, p) = (s.eval(1.1 - h), s.eval(1.1), s.eval(1.1 + h));
        assert!(((p.yaw - m.yaw) / (2.0 * h) - c.omega_w.z).abs() < 1e-7);
        assert!(((p.omega_w.z - m.omega_w.z) / (2.0 * h) - c.alpha_w.z).abs() < 1e-5);
        assert!((s.eval(1.4).yaw - 0.3).abs() < 1e-15 && s.eval(1.4).contact);
        assert!(!s.eval(1.0).contact && s.eval(0.9).contact);
    }
}
