//! DCM tracking → desired linear momentum rate (method.md §2, §4; paper (3), (5), (10)–(12)).
use super::{Stage, StageError};
use nalgebra::Vector3;

/// (3) `ω_X` (defined in [`crate::lipm`], shared with the planner).
pub use crate::lipm::omega_x;

/// (5) DCM `r_X = r_C + ṙ_C / ω_X`.
pub fn dcm(r_com_w: &Vector3<f64>, v_com_w: &Vector3<f64>, omega_x: f64) -> Vector3<f64> {
    r_com_w + v_com_w / omega_x
}

/// (12) `ṙ_X^ref = ṙ_X^des + K_X (r_X^des − r_X)`.
pub fn dcm_rate_ref(
    r_dcm_des_w: &Vector3<f64>,
    v_dcm_des_w: &Vector3<f64>,
    r_dcm_w: &Vector3<f64>,
    k_x: f64,
) -> Vector3<f64> {
    v_dcm_des_w + k_x * (r_dcm_des_w - r_dcm_w)
}

/// (11) `r_vrp^ref = r_X − ṙ_X^ref / ω_X`.
pub fn vrp_ref(r_dcm_w: &Vector3<f64>, v_dcm_ref_w: &Vector3<f64>, omega_x: f64) -> Vector3<f64> {
    r_dcm_w - v_dcm_ref_w / omega_x
}

/// (10) `ṗ^ref = M ω_X² (r_C − r_vrp^ref)` [N].
pub fn linear_momentum_rate_ref(
    mass: f64,
    omega_x: f64,
    r_com_w: &Vector3<f64>,
    r_vrp_ref_w: &Vector3<f64>,
) -> Vector3<f64> {
    mass * omega_x * omega_x * (r_com_w - r_vrp_ref_w)
}

/// Output of the DCM stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DcmRef {
    /// Measured DCM `r_X` (5).
    pub r_dcm_w: Vector3<f64>,
    /// `ṙ_X^ref` (12).
    pub v_dcm_ref_w: Vector3<f64>,
    /// `r_vrp^ref` (11).
    pub r_vrp_ref_w: Vector3<f64>,
    /// `ṗ^ref` (10).
    pub p_dot_ref_w: Vector3<f64>,
}

/// Inputs of the DCM stage (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcmInput {
    /// Total mass `M` [kg].
    pub mass: f64,
    /// `ω_X` [1/s] of (3).
    pub omega_x: f64,
    /// DCM feedback gain `K_X` [1/s] of (12).
    pub k_x: f64,
    /// Measured CoM position and velocity.
    pub r_com_w: Vector3<f64>,
    pub v_com_w: Vector3<f64>,
    /// Desired DCM `r_X^des` and its rate (planner).
    pub r_dcm_des_w: Vector3<f64>,
    pub v_dcm_des_w: Vector3<f64>,
}

/// The DCM stage: (5) → (12) → (11) → (10). Errors on `ω_X ≤ 0` or non-finite results.
pub fn dcm_stage(x: &DcmInput) -> Result<DcmRef, StageError> {
    let omega_x = x.omega_x;
    if !(omega_x.is_finite() && omega_x > 0.0) {
        return Err(StageError::BadOmega);
    }
    let r_dcm_w = dcm(&x.r_com_w, &x.v_com_w, omega_x);
    let v_dcm_ref_w = dcm_rate_ref(&x.r_dcm_des_w, &x.v_dcm_des_w, &r_dcm_w, x.k_x);
    let r_vrp_ref_w = vrp_ref(&r_dcm_w, &v_dcm_ref_w, omega_x);
    let p_dot_ref_w = linear_momentum_rate_ref(x.mass, omega_x, &x.r_com_w, &r_vrp_ref_w);
    if !(p_dot_ref_w.iter().all(|x| x.is_finite()) && r_vrp_ref_w.iter().all(|x| x.is_finite())) {
        return Err(StageError::NonFinite(Stage::Dcm));
    }
    Ok(DcmRef {
        r_dcm_w,
        v_dcm_ref_w,
        r_vrp_ref_w,
        p_dot_ref_w,
    })
}

/// State of the DCM integral term (config `control.gains.k_xi`, `xi_leak`, `xi_max`): a leaky
/// integrator of the horizontal DCM error, `ẏ = (r_X^des − r_X)_xy − λ y`, each axis bounded by
/// `|y| ≤ y_max` (the anti-windup bound; a bounded axis is reported in [`Self::saturated`]),
/// frozen while the reference VRP is held at the sole edge (conditional integration). Its term
/// `K_I y` adds to (12). Time steps come from the tick times; a step outside (0, 50 ms] (the
/// first tick, a time jump) integrates nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DcmIntegral {
    /// `y` [m·s], world x and y (z is 0).
    pub y_w: Vector3<f64>,
    /// The bound `y_max` held an axis this tick.
    pub saturated: bool,
    /// Time of the last update [s] (`None` before the first).
    t_prev: Option<f64>,
}

/// Largest tick step the integral integrates [s].
pub const DCM_INTEGRAL_MAX_STEP_S: f64 = 0.05;

impl DcmIntegral {
    /// One update at time `t` with DCM error `e_w = r_X^des − r_X`, leak rate `leak` [1/s] and
    /// bound `y_max` [m·s]; `freeze` skips the integration (the bound still applies).
    pub fn update(&mut self, t: f64, e_w: &Vector3<f64>, leak: f64, y_max: f64, freeze: bool) {
        let dt = self.t_prev.map_or(0.0, |t0| t - t0);
        self.t_prev = Some(t);
        if !freeze && dt > 0.0 && dt <= DCM_INTEGRAL_MAX_STEP_S {
            // Exact discretisation of the leak (stable for any λ dt ≥ 0).
            let (a, b) = if leak > 0.0 {
                let a = (-leak * dt).exp();
                (a, (1.0 - a) / leak)
            } else {
                (1.0, dt)
            };
            for i in 0..2 {
                self.y_w[i] = a * self.y_w[i] + b * e_w[i];
            }
        }
        self.saturated = false;
        for i in 0..2 {
            if self.y_w[i].abs() > y_max {
                self.y_w[i] = y_max.copysign(self.y_w[i]);
                self.saturated = true;
            }
        }
        self.y_w.z = 0.0;
    }
}

/// The horizontal region the reference VRP is held in (CoP hold, config
/// `control.gains.cop_hold_inset`): the stance sole's rectangle, shrunk by an inset, about the
/// sole frame turned by its yaw only (the VRP is at CoM height; the sole is level).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VrpHold {
    /// Sole frame origin (world) and its yaw [rad].
    pub r_sole_w: Vector3<f64>,
    pub yaw: f64,
    /// The rectangle in the sole frame [m] (already shrunk).
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
}

/// `r_vrp` held in `hold` horizontally (z unchanged) and whether it had to move.
pub fn hold_vrp(r_vrp_w: &Vector3<f64>, hold: &VrpHold) -> (Vector3<f64>, bool) {
    let (s, c) = hold.yaw.sin_cos();
    let d = r_vrp_w - hold.r_sole_w;
    // World → sole (yaw only).
    let (x, y) = (c * d.x + s * d.y, -s * d.x + c * d.y);
    let (xc, yc) = (
        x.max(hold.x_min).min(hold.x_max),
        y.max(hold.y_min).min(hold.y_max),
    );
    if xc == x && yc == y {
        return (*r_vrp_w, false);
    }
    let held = Vector3::new(
        hold.r_sole_w.x + c * xc - s * yc,
        hold.r_sole_w.y + s * xc + c * yc,
        r_vrp_w.z,
    );
    (held, true)
}

/// The support region the reference VRP is held in: the stance sole (single support) or the
/// convex hull of both soles (double support).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HoldRegion {
    One(VrpHold),
    Two([VrpHold; 2]),
}

/// The rectangle's corners (world x, y), counter-clockwise.
fn corners(h: &VrpHold) -> [[f64; 2]; 4] {
    let (s, c) = h.yaw.sin_cos();
    [
        (h.x_min, h.y_min),
        (h.x_max, h.y_min),
        (h.x_max, h.y_max),
        (h.x_min, h.y_max),
    ]
    .map(|(x, y)| [h.r_sole_w.x + c * x - s * y, h.r_sole_w.y + s * x + c * y])
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull of `p` (Andrew's monotone chain, counter-clockwise) into `hull`; its length.
fn convex_hull(mut p: [[f64; 2]; 8], hull: &mut [[f64; 2]; 16]) -> usize {
    p.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut k = 0;
    for &q in &p {
        while k >= 2 && cross(hull[k - 2], hull[k - 1], q) <= 0.0 {
            k -= 1;
        }
        hull[k] = q;
        k += 1;
    }
    let lower = k + 1;
    for &q in p[..7].iter().rev() {
        while k >= lower && cross(hull[k - 2], hull[k - 1], q) <= 0.0 {
            k -= 1;
        }
        hull[k] = q;
        k += 1;
    }
    k - 1 // the last point repeats the first
}

/// `r_vrp` held horizontally in the convex hull of both rectangles (z unchanged): the nearest
/// hull point when outside; and whether it had to move.
fn hold_vrp_two(r_vrp_w: &Vector3<f64>, h: &[VrpHold; 2]) -> (Vector3<f64>, bool) {
    let (a, b) = (corners(&h[0]), corners(&h[1]));
    let pts = [a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]];
    let mut hull = [[0.0; 2]; 16];
    let n = convex_hull(pts, &mut hull);
    let q = [r_vrp_w.x, r_vrp_w.y];
    if (0..n).all(|i| cross(hull[i], hull[(i + 1) % n], q) >= 0.0) {
        return (*r_vrp_w, false);
    }
    let (mut best, mut d2) = (q, f64::INFINITY);
    for i in 0..n {
        let (p0, p1) = (hull[i], hull[(i + 1) % n]);
        let e = [p1[0] - p0[0], p1[1] - p0[1]];
        let len2 = e[0] * e[0] + e[1] * e[1];
        let u = if len2 > 0.0 {
            (((q[0] - p0[0]) * e[0] + (q[1] - p0[1]) * e[1]) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let c = [p0[0] + u * e[0], p0[1] + u * e[1]];
        let dd = (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2);
        if dd < d2 {
            (best, d2) = (c, dd);
        }
    }
    (Vector3::new(best[0], best[1], r_vrp_w.z), true)
}

/// `r_vrp` held in `region` horizontally (z unchanged) and whether it had to move.
pub fn hold_vrp_in(r_vrp_w: &Vector3<f64>, region: &HoldRegion) -> (Vector3<f64>, bool) {
    match region {
        HoldRegion::One(h) => hold_vrp(r_vrp_w, h),
        HoldRegion::Two(h) => hold_vrp_two(r_vrp_w, h),
    }
}

/// What the tick adds to the paper's DCM stage (all off in the `paper` preset).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DcmExtras {
    /// The integral term `K_I y` [m/s] added to (12).
    pub v_integral_w: Vector3<f64>,
    /// Hold the reference VRP (11) in this region, else `None`.
    pub hold: Option<HoldRegion>,
    /// The CoP's horizontal offset from the VRP that the angular-momentum rate adds,
    /// `(−l̇_y, l̇_x, 0) / f_z` (see [`cop_shift`]): the hold keeps `VRP + shift` in the region.
    pub cop_shift_w: Vector3<f64>,
}

/// The CoP's horizontal offset from the VRP for a centroidal moment `l̇` and vertical force
/// `f_z` [N]: `(−l̇_y, l̇_x, 0) / f_z` (the moment balance about the CoM of one ground force);
/// zero for `f_z ≤ 0`.
pub fn cop_shift(l_dot_w: &Vector3<f64>, f_z: f64) -> Vector3<f64> {
    if f_z > 0.0 {
        Vector3::new(-l_dot_w.y / f_z, l_dot_w.x / f_z, 0.0)
    } else {
        Vector3::zeros()
    }
}

/// Output of [`dcm_stage_with`]: the DCM stage's and whether the VRP was held.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DcmRefExt {
    pub dcm: DcmRef,
    /// The reference VRP was moved to the edge of the hold region this tick.
    pub vrp_held: bool,
}

/// [`dcm_stage`] with the integral term added to (12) and, when `extras.hold` is set, the
/// reference VRP (11) held in the region before (10): `ṙ_X^ref = ω_X (r_X − r_vrp^ref)` is
/// recomputed from the held VRP, so (10)–(12) stay consistent. With no extras the result is
/// [`dcm_stage`]'s, bit for bit.
pub fn dcm_stage_with(x: &DcmInput, extras: &DcmExtras) -> Result<DcmRefExt, StageError> {
    let mut out = dcm_stage(x)?;
    if extras.v_integral_w == Vector3::zeros() && extras.hold.is_none() {
        return Ok(DcmRefExt {
            dcm: out,
            vrp_held: false,
        });
    }
    let omega_x = x.omega_x;
    out.v_dcm_ref_w += extras.v_integral_w;
    out.r_vrp_ref_w = vrp_ref(&out.r_dcm_w, &out.v_dcm_ref_w, omega_x);
    let mut vrp_held = false;
    if let Some(hold) = &extras.hold {
        let (cop, held) = hold_vrp_in(&(out.r_vrp_ref_w + extras.cop_shift_w), hold);
        if held {
            let r = cop - extras.cop_shift_w;
            out.r_vrp_ref_w = r;
            out.v_dcm_ref_w = omega_x * (out.r_dcm_w - r);
            vrp_held = true;
        }
    }
    out.p_dot_ref_w = linear_momentum_rate_ref(x.mass, omega_x, &x.r_com_w, &out.r_vrp_ref_w);
    if !(out.p_dot_ref_w.iter().all(|x| x.is_finite())
        && out.r_vrp_ref_w.iter().all(|x| x.is_finite()))
    {
        return Err(StageError::NonFinite(Stage::Dcm));
    }
    Ok(DcmRefExt { dcm: out, vrp_held })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> DcmInput {
        DcmInput {
            mass: 7.0,
            omega_x: 6.4,
            k_x: 30.0,
            r_com_w: Vector3::new(0.01, -0.02, 0.24),
            v_com_w: Vector3::new(0.1, 0.05, 0.0),
            r_dcm_des_w: Vector3::new(0.03, -0.01, 0.24),
            v_dcm_des_w: Vector3::new(0.2, 0.0, 0.0),
        }
    }

    fn hold() -> VrpHold {
        VrpHold {
            r_sole_w: Vector3::new(0.0, -0.04, 0.0),
            yaw: 0.0,
            x_min: -0.035,
            x_max: 0.053,
            y_min: -0.0265,
            y_max: 0.0265,
        }
    }

    #[test]
    fn integral_matches_the_closed_forms_and_reports_its_bound() {
        let e = Vector3::new(0.002, -0.001, 0.5);
        // Pure integral: y = e T after T (the first update only starts the clock; z stays 0).
        let mut y = DcmIntegral::default();
        for k in 0..=100 {
            y.update(k as f64 * 1e-3, &e, 0.0, 1.0, false);
        }
        assert!((y.y_w.x - 0.1 * e.x).abs() < 1e-15 && (y.y_w.y - 0.1 * e.y).abs() < 1e-15);
        assert_eq!(y.y_w.z, 0.0);
        assert!(!y.saturated);
        // Leaky: y = e (1 − exp(−λT)) / λ.
        let (lam, mut y) = (2.0, DcmIntegral::default());
        for k in 0..=1000 {
            y.update(k as f64 * 1e-3, &e, lam, 1.0, false);
        }
        let want = e.x * (1.0 - (-lam * 1.0f64).exp()) / lam;
        assert!((y.y_w.x - want).abs() < 1e-12, "{} vs {want}", y.y_w.x);
        // The bound holds each axis and says so; the unbounded axis keeps its value.
        let mut y = DcmIntegral::default();
        for k in 0..=100 {
            y.update(k as f64 * 1e-3, &e, 0.0, 1.5e-4, false);
        }
        assert!(y.saturated);
        assert_eq!(y.y_w.x, 1.5e-4);
        assert!((y.y_w.y + 1e-4).abs() < 1e-15);
        // Frozen: no integration; a time jump integrates nothing.
        let before = y.y_w;
        y.update(0.101, &e, 0.0, 1.0, true);
        y.update(0.5, &e, 0.0, 1.0, false);
        assert_eq!(y.y_w, before);
        assert!(!y.saturated);
    }

    #[test]
    fn hold_keeps_inside_points_and_moves_outside_ones_to_the_edge() {
        let h = hold();
        let inside = Vector3::new(0.01, -0.03, 0.24);
        assert_eq!(hold_vrp(&inside, &h), (inside, false));
        let (r, held) = hold_vrp(&Vector3::new(0.2, 0.05, 0.24), &h);
        assert!(held);
        assert_eq!(r, Vector3::new(0.053, -0.04 + 0.0265, 0.24));
        // Turned by 90°: the sole's x runs along world y.
        let h90 = VrpHold {
            yaw: core::f64::consts::FRAC_PI_2,
            ..h
        };
        let (r, held) = hold_vrp(&Vector3::new(0.0, 0.2, 0.24), &h90);
        assert!(held);
        assert!(
            (r - Vector3::new(0.0, -0.04 + 0.053, 0.24)).norm() < 1e-15,
            "{r}"
        );
    }

    #[test]
    fn double_support_hold_is_the_hull_of_both_soles() {
        let right = hold();
        let left = VrpHold {
            r_sole_w: Vector3::new(0.1, 0.04, 0.0),
            ..right
        };
        let two = HoldRegion::Two([right, left]);
        // Between the feet (inside the hull, outside both rectangles): unchanged.
        let mid = Vector3::new(0.05, 0.0, 0.24);
        assert_eq!(hold_vrp_in(&mid, &two), (mid, false));
        // Beyond the left sole's outer edge: onto that edge (y = 0.04 + 0.0265).
        let (r, held) = hold_vrp_in(&Vector3::new(0.12, 0.2, 0.24), &two);
        assert!(held);
        assert!((r - Vector3::new(0.12, 0.0665, 0.24)).norm() < 1e-15, "{r}");
        // Beside the hull's diagonal edge (right sole's rear-left corner to the left sole's
        // rear-left corner): the foot of the perpendicular on it.
        let (p0, p1) = ([-0.035, -0.04 + 0.0265], [0.1 - 0.035, 0.04 + 0.0265]);
        let q = [0.0, 0.06];
        let (r, held) = hold_vrp_in(&Vector3::new(q[0], q[1], 0.24), &two);
        let e = [p1[0] - p0[0], p1[1] - p0[1]];
        let u = ((q[0] - p0[0]) * e[0] + (q[1] - p0[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]);
        assert!(held && (0.0..=1.0).contains(&u));
        assert!(
            (r.x - (p0[0] + u * e[0])).abs() < 1e-12 && (r.y - (p0[1] + u * e[1])).abs() < 1e-12
        );
    }

    #[test]
    fn extras_off_is_the_paper_stage_and_on_keeps_10_to_12_consistent() {
        let x = input();
        let paper = dcm_stage(&x).unwrap();
        let ext = dcm_stage_with(&x, &DcmExtras::default()).unwrap();
        assert_eq!(ext.dcm, paper);
        assert!(!ext.vrp_held);
        // Integral term: (12) shifted by it, (11) and (10) follow.
        let v_i = Vector3::new(0.01, -0.02, 0.0);
        let ext = dcm_stage_with(
            &x,
            &DcmExtras {
                v_integral_w: v_i,
                hold: None,
                cop_shift_w: Vector3::zeros(),
            },
        )
        .unwrap()
        .dcm;
        assert!((ext.v_dcm_ref_w - paper.v_dcm_ref_w - v_i).norm() < 1e-15);
        assert!((ext.r_vrp_ref_w - (paper.r_vrp_ref_w - v_i / x.omega_x)).norm() < 1e-15);
        // Hold: this VRP is far outside the sole; held on its edge, (10)–(12) recomputed.
        let far = DcmInput {
            r_dcm_des_w: Vector3::new(0.2, 0.1, 0.24),
            ..x
        };
        let ext = dcm_stage_with(
            &far,
            &DcmExtras {
                v_integral_w: Vector3::zeros(),
                hold: Some(HoldRegion::One(hold())),
                cop_shift_w: Vector3::zeros(),
            },
        )
        .unwrap();
        assert!(ext.vrp_held);
        let d = ext.dcm;
        // The desired DCM is ahead: the VRP runs behind, to the rear-right corner.
        assert!((d.r_vrp_ref_w.x + 0.035).abs() < 1e-15);
        assert!((d.r_vrp_ref_w.y - (-0.04 - 0.0265)).abs() < 1e-15);
        let w = far.omega_x;
        assert!((d.v_dcm_ref_w - w * (d.r_dcm_w - d.r_vrp_ref_w)).norm() < 1e-12);
        let p = far.mass * w * w * (far.r_com_w - d.r_vrp_ref_w);
        assert!((d.p_dot_ref_w - p).norm() < 1e-12);
        assert_eq!(d.r_dcm_w, paper.r_dcm_w);
        // With an angular-momentum rate, VRP + its CoP shift is what lies on the edge.
        let l_dot = Vector3::new(0.7, -0.3, 0.0);
        let shift = cop_shift(&l_dot, 61.0);
        assert!((shift - Vector3::new(0.3 / 61.0, 0.7 / 61.0, 0.0)).norm() < 1e-15);
        let d = dcm_stage_with(
            &far,
            &DcmExtras {
                v_integral_w: Vector3::zeros(),
                hold: Some(HoldRegion::One(hold())),
                cop_shift_w: shift,
            },
        )
        .unwrap()
        .dcm;
        let cop = d.r_vrp_ref_w + shift;
        assert!((cop.x + 0.035).abs() < 1e-15 && (cop.y - (-0.04 - 0.0265)).abs() < 1e-15);
        assert_eq!(cop_shift(&l_dot, 0.0), Vector3::zeros());
    }
}
