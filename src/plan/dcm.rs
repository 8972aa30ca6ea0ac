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

    /// An upper bound on the speed of the VRP `p − ṗ/ω` (4) over [0, T] [m/s], from the
    /// coefficients: the derivative `ṗ − p̈/ω` is a quartic; on each of [`SPEED_PIECES`] equal
    /// pieces of [0, T] its Bernstein control points bound it (the convex-hull property), so the
    /// largest control-point norm bounds the speed. A fixed sequence of ≈ 800 flops (no sampling,
    /// no iteration; tick-safe); it exceeds the true maximum by O((T / pieces)²) (tested against
    /// dense sampling in `tests/integration/plan_replan.rs`).
    pub fn vrp_speed_bound(&self, omega: f64) -> f64 {
        let c = &self.c;
        // u(τ) = ṗ − p̈/ω = Σ u_k τ^k, k = 0…4.
        let mut u = [Vector3::zeros(); 5];
        for (k, uk) in u.iter_mut().enumerate() {
            let d = (k + 1) as f64 * c[k + 1];
            let e = if k + 2 < 6 {
                ((k + 1) * (k + 2)) as f64 * c[k + 2]
            } else {
                Vector3::zeros()
            };
            *uk = d - e / omega;
        }
        let h = self.duration / SPEED_PIECES as f64;
        let mut bound = 0.0_f64;
        for piece in 0..SPEED_PIECES {
            // Taylor shift to τ0 (repeated synthetic division), then scale to s ∈ [0, 1].
            let tau0 = piece as f64 * h;
            let mut a = u;
            for i in 0..4 {
                for k in (i..4).rev() {
                    let next = a[k + 1];
                    a[k] += tau0 * next;
                }
            }
            let mut hj = 1.0;
            for ak in a.iter_mut() {
                *ak *= hj;
                hj *= h;
            }
            // Power → Bernstein (degree 4): β_i = Σ_{j ≤ i} C(i, j) / C(4, j) b_j.
            const BINOM4: [f64; 5] = [1.0, 4.0, 6.0, 4.0, 1.0];
            for i in 0..5 {
                let mut beta = Vector3::zeros();
                let mut cij = 1.0; // C(i, j)
                for (j, aj) in a.iter().enumerate().take(i + 1) {
                    beta += (cij / BINOM4[j]) * aj;
                    cij = cij * (i - j) as f64 / (j + 1) as f64;
                }
                bound = bound.max(beta.norm());
            }
        }
        bound
    }

    /// The particular solution of the CoM lag `ẋ = ω (p − x)` driven by this quintic:
    /// `x_p = Σ_k (−1/ω)^k p⁽ᵏ⁾` (a quintic), at τ ∈ [0, T].
    fn com_particular(&self, omega: f64, tau: f64) -> Vector3<f64> {
        let c = &self.c;
        let s = tau.clamp(0.0, self.duration);
        // g_j = Σ_{k=0}^{5−j} (−1/ω)^k (j+k)!/j! c_{j+k}
        let mut x = Vector3::zeros();
        for j in (0..6).rev() {
            let mut g = Vector3::zeros();
            let mut f = 1.0; // (−1/ω)^k (j+k)!/j!
            for k in 0..(6 - j) {
                g += f * c[j + k];
                f *= -((j + k + 1) as f64) / omega;
            }
            x = x * s + g;
        }
        x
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

/// Equal pieces of a blend in [`Quintic3::vrp_speed_bound`].
pub const SPEED_PIECES: usize = 16;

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

impl DcmSegment {
    /// The CoM of the linear inverted pendulum following this phase's DCM, `ẋ = ω (ξ − x)`
    /// (method.md (4)–(5)), at absolute time `t1` from `x0` at `t0` (both in the phase starting
    /// at `t_start`), in closed form: the particular solution driven by ξ (rest: the VRP; exp:
    /// `v + (ξ_eos − v)/2 · e^(ω(t − t_eos))`; blend: [`Quintic3::com_particular`]) plus
    /// `(x0 − x_p(t0)) e^(−ω (t1 − t0))`. No iteration (tick-safe).
    pub fn com_at(
        &self,
        omega: f64,
        t_start: f64,
        (t0, x0): (f64, &Vector3<f64>),
        t1: f64,
    ) -> Vector3<f64> {
        let particular = |t: f64| match self {
            DcmSegment::Rest { r_vrp_w } => *r_vrp_w,
            DcmSegment::Exp {
                r_vrp_w,
                xi_eos_w,
                t_eos,
            } => r_vrp_w + 0.5 * (omega * (t - t_eos)).exp() * (xi_eos_w - r_vrp_w),
            DcmSegment::Blend { q } => q.com_particular(omega, t - t_start),
        };
        let decay = (-omega * (t1 - t0)).exp();
        particular(t1) + (x0 - particular(t0)) * decay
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

    /// The VRP speed bound is above the speed sampled densely and within 1 % of it (random
    /// quintics of blend size).
    #[test]
    fn vrp_speed_bound_brackets_the_sampled_speed() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut r = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let w = (9.81f64 / 0.24).sqrt();
        for _ in 0..200 {
            let mut v = || Vector3::new(r(), r(), 0.1 * r());
            let start = [0.1 * v(), 0.5 * v(), 3.0 * v()];
            let end = [0.1 * v(), 0.5 * v(), 3.0 * v()];
            let dur = 0.05 + 0.6 * (0.5 + 0.5 * r());
            let q = Quintic3::new(&start, &end, dur);
            let n = 20_000;
            let mut sampled = 0.0_f64;
            for k in 0..=n {
                let [_, v, a] = q.eval(dur * k as f64 / n as f64);
                // d/dτ (p − ṗ/ω) = ṗ − p̈/ω.
                sampled = sampled.max((v - a / w).norm());
            }
            let bound = q.vrp_speed_bound(w);
            assert!(bound >= sampled * (1.0 - 1e-12), "{bound} < {sampled}");
            assert!(bound <= 1.01 * sampled + 1e-12, "{bound} vs {sampled}");
        }
    }

    /// The closed-form CoM obeys `ẋ = ω (ξ − x)` (central differences) in each kind of phase
    /// and starts where it is told.
    #[test]
    fn com_at_solves_the_pendulum_lag() {
        let w = (9.81f64 / 0.24).sqrt();
        let q = Quintic3::new(
            &[
                Vector3::new(0.0, 0.01, 0.24),
                Vector3::new(0.2, -0.1, 0.0),
                Vector3::new(1.0, 2.0, 0.0),
            ],
            &[
                Vector3::new(0.05, -0.02, 0.24),
                Vector3::new(0.4, 0.1, 0.0),
                Vector3::new(-2.0, 0.5, 0.0),
            ],
            0.3,
        );
        let v = Vector3::new(0.1, 0.039, 0.24);
        let segments = [
            (DcmSegment::Rest { r_vrp_w: v }, 0.0),
            (
                DcmSegment::Exp {
                    r_vrp_w: v,
                    xi_eos_w: Vector3::new(0.15, 0.0, 0.24),
                    t_eos: 1.4,
                },
                1.0,
            ),
            (DcmSegment::Blend { q }, 1.0),
        ];
        let x0 = Vector3::new(0.02, 0.0, 0.23);
        for (seg, t_start) in segments {
            let t0 = t_start + 0.01;
            assert!((seg.com_at(w, t_start, (t0, &x0), t0) - x0).norm() < 1e-15);
            for t in [t0 + 0.05, t0 + 0.17, t0 + 0.28] {
                let h = 1e-6;
                let (xm, xp) = (
                    seg.com_at(w, t_start, (t0, &x0), t - h),
                    seg.com_at(w, t_start, (t0, &x0), t + h),
                );
                let x = seg.com_at(w, t_start, (t0, &x0), t);
                let xi = seg.state(w, t_start, t)[0];
                let lhs = (xp - xm) / (2.0 * h);
                assert!((lhs - w * (xi - x)).norm() < 1e-6, "{seg:?} t {t}");
            }
        }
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
