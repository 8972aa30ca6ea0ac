//! DCM recursion and double-support blends (method.md §3, Englsberger et al. IROS 2014).
//!
//! The DCM dynamics with a piecewise-constant VRP: (4) `ṙ_X = ω (r_X − r_vrp)`. On a segment
//! with constant VRP `v` that ends at `ξ_eos` after duration `T`,
//! `ξ(τ) = v + e^(ω(τ − T)) (ξ_eos − v)`, `ξ̇ = ω (ξ − v)`, `ξ̈ = ω ξ̇`.
//! Around each waypoint transition a quintic in time replaces the exponentials; it matches
//! position, velocity and acceleration of both neighbours, so `r_vrp = ξ − ξ̇/ω` is C¹.

use nalgebra::Vector3;

/// Backward recursion of method.md §3: `ξ_ini,i = r_vrp,i + e^(−ω T_i) (ξ_eos,i − r_vrp,i)`.
#[inline]
pub fn xi_ini(r_vrp: &Vector3<f64>, xi_eos: &Vector3<f64>, omega: f64, t_seg: f64) -> Vector3<f64> {
    r_vrp + (-omega * t_seg).exp() * (xi_eos - r_vrp)
}

/// DCM state `(ξ, ξ̇, ξ̈)` on an exponential segment (constant VRP `r_vrp`, end value `xi_eos`
/// reached `dt_to_end` seconds after the sampled instant; equation (4) solved forward).
#[inline]
pub fn exp_state(
    r_vrp: &Vector3<f64>,
    xi_eos: &Vector3<f64>,
    omega: f64,
    dt_to_end: f64,
) -> [Vector3<f64>; 3] {
    let xi = r_vrp + (-omega * dt_to_end).exp() * (xi_eos - r_vrp);
    let xi_d = omega * (xi - r_vrp);
    [xi, xi_d, omega * xi_d]
}

/// VRP from the DCM, equation (4): `r_vrp = ξ − ξ̇ / ω`.
#[inline]
pub fn vrp_from_dcm(xi: &Vector3<f64>, xi_d: &Vector3<f64>, omega: f64) -> Vector3<f64> {
    xi - xi_d / omega
}

/// Quintic polynomial in time for a 3-vector: `p(τ) = Σ c_k τ^k`, τ ∈ [0, T].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quintic3 {
    c: [Vector3<f64>; 6],
    duration: f64,
}

impl Quintic3 {
    /// Unique quintic with `p, ṗ, p̈` = `start` at τ = 0 and `end` at τ = `duration` (> 0).
    /// Each of `start`, `end` is `[position, velocity, acceleration]`.
    pub fn new(start: &[Vector3<f64>; 3], end: &[Vector3<f64>; 3], duration: f64) -> Self {
        let t = duration;
        let [p0, v0, a0] = *start;
        let [p1, v1, a1] = *end;
        let dp = p1 - p0;
        let t2 = t * t;
        let t3 = t2 * t;
        let c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3);
        let c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2)
            / (2.0 * t3 * t);
        let c5 = (12.0 * dp - 6.0 * (v1 + v0) * t + (a1 - a0) * t2) / (2.0 * t3 * t2);
        Quintic3 {
            c: [p0, v0, 0.5 * a0, c3, c4, c5],
            duration,
        }
    }

    /// Duration T (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// `[p, ṗ, p̈]` at τ, clamped to [0, T] (so out-of-range τ gives the end values, with the
    /// end derivatives).
    pub fn eval(&self, tau: f64) -> [Vector3<f64>; 3] {
        let s = tau.clamp(0.0, self.duration);
        let [c0, c1, c2, c3, c4, c5] = &self.c;
        let p = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
        let v = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
        let a = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
        [p, v, a]
    }
}

/// What the DCM does in one phase of the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DcmSegment {
    /// At rest on a VRP waypoint: `ξ = r_vrp`, `ξ̇ = 0` (start and end of the walk).
    Rest { r_vrp_w: Vector3<f64> },
    /// Exponential on a constant VRP, reaching `xi_eos_w` at absolute time `t_eos`.
    Exp {
        r_vrp_w: Vector3<f64>,
        xi_eos_w: Vector3<f64>,
        t_eos: f64,
    },
    /// Quintic blend starting at the phase start time.
    Blend { q: Quintic3 },
}

/// Kind of a DCM phase (reported in the sample).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseKind {
    Rest,
    Exp,
    Blend,
}

impl DcmSegment {
    /// Its kind.
    pub fn kind(&self) -> PhaseKind {
        match self {
            DcmSegment::Rest { .. } => PhaseKind::Rest,
            DcmSegment::Exp { .. } => PhaseKind::Exp,
            DcmSegment::Blend { .. } => PhaseKind::Blend,
        }
    }

    /// `[ξ, ξ̇, ξ̈]` at absolute time t of a phase starting at `t_start`.
    #[inline]
    pub fn state(&self, omega: f64, t_start: f64, t: f64) -> [Vector3<f64>; 3] {
        match self {
            DcmSegment::Rest { r_vrp_w } => [*r_vrp_w, Vector3::zeros(), Vector3::zeros()],
            DcmSegment::Exp {
                r_vrp_w,
                xi_eos_w,
                t_eos,
            } => exp_state(r_vrp_w, xi_eos_w, omega, t_eos - t),
            DcmSegment::Blend { q } => q.eval(t - t_start),
        }
    }
}

/// One time interval of the DCM reference: `[t_start, t_end)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcmPhase {
    pub t_start: f64,
    pub t_end: f64,
    pub segment: DcmSegment,
}

impl Default for DcmPhase {
    fn default() -> Self {
        DcmPhase {
            t_start: 0.0,
            t_end: 0.0,
            segment: DcmSegment::Rest {
                r_vrp_w: Vector3::zeros(),
            },
        }
    }
}

/// One exponential segment of the walk: constant VRP `r_vrp_w` for `duration`, with the blend
/// around its end transition starting `blend_before_end` before that end and, on the next
/// segment, ending `blend_after_start` after the next start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    pub r_vrp_w: Vector3<f64>,
    pub duration: f64,
    /// The blend into this segment ends this long after the segment start (s).
    pub blend_after_start: f64,
    /// The blend out of this segment starts this long before the segment end (s).
    pub blend_before_end: f64,
}

impl Default for Waypoint {
    fn default() -> Self {
        Waypoint {
            r_vrp_w: Vector3::zeros(),
            duration: 0.0,
            blend_after_start: 0.0,
            blend_before_end: 0.0,
        }
    }
}

/// Backward recursion over the segments: `xi_eos[i]` for every waypoint, ending at rest on
/// `r_vrp_final_w` (`ξ_eos,last = r_vrp,final`, `ξ_eos,i = ξ_ini,i+1`). Writes `out[..n]`.
pub fn recursion(
    waypoints: &[Waypoint],
    r_vrp_final_w: &Vector3<f64>,
    omega: f64,
    out: &mut [Vector3<f64>],
) {
    let mut xi_next = *r_vrp_final_w;
    for (w, o) in waypoints.iter().zip(out.iter_mut()).rev() {
        *o = xi_next;
        xi_next = xi_ini(&w.r_vrp_w, &xi_next, omega, w.duration);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quintic meets its six boundary conditions (evaluated, not re-derived).
    #[test]
    fn quintic_meets_boundary_conditions() {
        let start = [
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(1.0, 0.5, -0.7),
            Vector3::new(-3.0, 2.0, 4.0),
        ];
        let end = [
            Vector3::new(0.4, 0.1, 0.25),
            Vector3::new(-0.3, 0.9, 0.2),
            Vector3::new(5.0, -1.0, 0.5),
        ];
        let q = Quintic3::new(&start, &end, 0.37);
        let (a, b) = (q.eval(0.0), q.eval(0.37));
        for d in 0..3 {
            assert!((a[d] - start[d]).norm() < 1e-12, "start {d}");
            assert!(
                (b[d] - end[d]).norm() < 1e-9,
                "end {d}: {}",
                (b[d] - end[d]).norm()
            );
        }
        // Derivatives are those of the position (central differences).
        let h = 1e-6;
        let (m, p, c) = (q.eval(0.2 - h), q.eval(0.2 + h), q.eval(0.2));
        assert!(((p[0] - m[0]) / (2.0 * h) - c[1]).norm() < 1e-7);
        assert!(((p[1] - m[1]) / (2.0 * h) - c[2]).norm() < 1e-6);
        // Clamped outside [0, T].
        assert_eq!(q.eval(-1.0), a);
        assert_eq!(q.eval(f64::INFINITY), b);
    }

    #[test]
    fn exp_state_obeys_equation_4() {
        let v = Vector3::new(0.1, 0.039, 0.24);
        let e = Vector3::new(0.15, 0.0, 0.24);
        let w = (9.81f64 / 0.24).sqrt();
        let [x, xd, xdd] = exp_state(&v, &e, w, 0.0);
        assert_eq!(x, e);
        assert!((xd - w * (e - v)).norm() < 1e-15 && (xdd - w * xd).norm() < 1e-12);
        assert!((vrp_from_dcm(&x, &xd, w) - v).norm() < 1e-15);
        let ini = xi_ini(&v, &e, w, 0.5);
        assert!((exp_state(&v, &e, w, 0.5)[0] - ini).norm() < 1e-15);
    }
}
