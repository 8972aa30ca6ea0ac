//! Terrain and clearance: sole rectangles and their gaps (separating axes), how a swinging sole
//! lies over the terrain boxes ([`swing_clearance`]), the lowest swing height that keeps an edge
//! clearance ([`swing_height_for_clearance`]), the walk's boxes (given or derived from raised
//! footsteps) with every footstep checked to stand on one.

use super::error::{field, step_err};
use super::resolve::Steps;
use super::soles::{corners, quad_gap};
use super::{WalkConfig, WalkError};
use crate::contact::SoleRect;
use crate::plan::footsteps::{Footstep, InitialFeet, StairBox};
use crate::plan::swing::{SwingProfile, SwingTrajectory};
use crate::plan::StepTiming;
use nalgebra::Vector3;

/// Footstep heights closer than this are the same tread (m).
pub(super) const Z_TOL: f64 = 1e-6;

/// A footstep's height and the terrain top under its sole agree within this (m): the ground is
/// the measured initial soles' midpoint, which a soft contact leaves below the nominal floor
/// (MuJoCo: HOAP-2's soles 0.12 mm down at the hand-over, docs/mujoco.md), while a walk file
/// writes a ground footstep at z = 0; the two initial soles may differ by 1 mm (controller
/// setup).
pub(super) const SUPPORT_Z_TOL: f64 = 1e-3;

/// Samples per swing of the clearance analysis (u = j / N, j = 0…N).
pub(super) const CLEARANCE_SAMPLES: usize = 1000;

/// Sole below a tread top it lies fully over by at most this is not a penetration (m; the
/// terrain check's tolerance of a footstep on its tread).
pub(super) const TREAD_TOL: f64 = 1e-4;

/// How a sole rectangle (corners) lies over a box's footprint: `None` apart (or touching),
/// `Some(true)` straddling one of its edges, `Some(false)` fully over its top face.
pub(super) fn over_box(c: &[[f64; 2]; 4], b: &StairBox) -> Option<bool> {
    let (hx, hy) = (0.5 * b.size[0], 0.5 * b.size[1]);
    let (cx, cy) = (b.centre_w.x, b.centre_w.y);
    let bc = [
        [cx - hx, cy - hy],
        [cx + hx, cy - hy],
        [cx + hx, cy + hy],
        [cx - hx, cy + hy],
    ];
    if quad_gap(c, &bc) >= -1e-9 {
        return None;
    }
    let inside = c
        .iter()
        .all(|p| (p[0] - cx).abs() <= hx + 1e-9 && (p[1] - cy).abs() <= hy + 1e-9);
    Some(!inside)
}

/// [`over_box`] for a swing that lifts off from `from`: a box under the lift-off sole counts as
/// a tread all along (the sole leaves it from its top: it must not enter it, and the edge it
/// moves off is below it), every other box by its edges.
pub(super) fn over_box_from(
    c: &[[f64; 2]; 4],
    b: &StairBox,
    from: &Footstep,
    sole: &SoleRect,
) -> Option<bool> {
    let o = over_box(c, b)?;
    Some(o && over_box(&corners(from, sole), b).is_none())
}

/// The sole along a swing above the terrain (m; +∞ where no box is concerned): `edge`, the
/// smallest height of the sole above the top of a box whose edge its rectangle straddles (not
/// the box it lifts off from: [`over_box_from`]), and `tread`, above the top of a box it lies
/// fully over or lifts off from (< 0: it enters the box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingClearance {
    pub edge: f64,
    /// Swing phase u ∈ [0, 1] of `edge`.
    pub u_edge: f64,
    pub tread: f64,
}

/// [`SwingClearance`] of `swing` over `boxes` ([`CLEARANCE_SAMPLES`] samples of its time), the
/// foot's sole being `sole`.
pub fn swing_clearance(
    swing: &SwingTrajectory,
    boxes: &[StairBox],
    sole: &SoleRect,
) -> SwingClearance {
    let mut out = SwingClearance {
        edge: f64::INFINITY,
        u_edge: 0.0,
        tread: f64::INFINITY,
    };
    let dur = swing.t_touch - swing.t_lift;
    for j in 0..=CLEARANCE_SAMPLES {
        let u = j as f64 / CLEARANCE_SAMPLES as f64;
        let r = swing.eval(swing.t_lift + u * dur);
        let c = corners(
            &Footstep {
                side: swing.to.side,
                r_sole_w: r.r_w,
                yaw: r.yaw,
            },
            sole,
        );
        for b in boxes {
            let dz = r.r_w.z - b.top_z();
            match over_box_from(&c, b, &swing.from, sole) {
                Some(true) if dz < out.edge => {
                    out.edge = dz;
                    out.u_edge = u;
                }
                Some(false) => out.tread = out.tread.min(dz),
                _ => {}
            }
        }
    }
    out
}

/// The lowest height `h` of `profile` (its `height` / `clearance`) with which the swing from
/// `from` to `to` keeps its sole (rectangle `sole`) `edge_clearance` above every box edge it
/// straddles and does not enter a box it lies over ([`swing_clearance`], same samples); +∞ when
/// no height does (an
/// edge straddled at touch-down, where the profile cannot rise). The sole height
/// is affine in `h` at every u, with the horizontal path independent of `h` (both profiles).
pub fn swing_height_for_clearance(
    from: &Footstep,
    to: &Footstep,
    profile: SwingProfile,
    boxes: &[StairBox],
    edge_clearance: f64,
    sole: &SoleRect,
) -> f64 {
    let with = |h: f64| SwingTrajectory {
        from: *from,
        to: *to,
        t_lift: 0.0,
        t_touch: 1.0,
        profile: profile.with_height(h),
        retarget: None,
        toe: None,
    };
    let (s0, s1) = (with(0.0), with(1.0));
    let mut need = 0.0_f64;
    for j in 0..=CLEARANCE_SAMPLES {
        let u = j as f64 / CLEARANCE_SAMPLES as f64;
        let (r0, r1) = (s0.eval(u), s1.eval(u));
        let (z0, g) = (r0.r_w.z, r1.r_w.z - r0.r_w.z);
        let c = corners(
            &Footstep {
                side: to.side,
                r_sole_w: r0.r_w,
                yaw: r0.yaw,
            },
            sole,
        );
        for b in boxes {
            let (min_z, tol) = match over_box_from(&c, b, from, sole) {
                Some(true) => (b.top_z() + edge_clearance, 0.0),
                Some(false) => (b.top_z(), TREAD_TOL),
                None => continue,
            };
            if z0 >= min_z - tol {
                continue;
            }
            if g <= 1e-12 {
                return f64::INFINITY;
            }
            need = need.max((min_z - z0) / g);
        }
    }
    need
}

impl WalkConfig {
    /// Raises the swing of every footstep with an edge clearance (its own, else `edge_clearance`)
    /// to the lowest height that keeps it ([`swing_height_for_clearance`]), within
    /// `limits.max_swing_height`.
    pub(super) fn raise_for_clearance(
        &self,
        s: &Steps,
        terrain: &[StairBox],
        edge_clearance: Option<f64>,
        sole: &SoleRect,
        timing: &mut [StepTiming],
    ) -> Result<(), WalkError> {
        for (i, sp) in s.specs.iter().enumerate() {
            let Some(c) = sp.edge_clearance.or(edge_clearance) else {
                continue;
            };
            let (from, to) = (s.froms[i], s.footsteps[i]);
            let h0 = timing[i].swing.height();
            let need = swing_height_for_clearance(&from, &to, timing[i].swing, terrain, c, sole);
            let max = self.limits.max_swing_height;
            if need > max {
                return Err(step_err(
                    i + 1,
                    if need.is_finite() {
                        format!("edge_clearance = {c} m needs a swing height of {need:.4} m > limits.max_swing_height = {max} m")
                    } else {
                        format!("edge_clearance = {c} m cannot be met by this swing at any height (an edge is straddled where the profile cannot rise)")
                    },
                ));
            }
            timing[i].swing = timing[i].swing.with_height(h0.max(need));
        }
        Ok(())
    }

    /// The walk's terrain boxes: the given ones (checked) or, with `terrain_from_footsteps`,
    /// one under every footstep above the ground; every footstep must stand on the ground or on
    /// the top of a box it lies on.
    pub(super) fn terrain_boxes(
        &self,
        initial: &InitialFeet,
        steps: &[Footstep],
        sole: &SoleRect,
    ) -> Result<Vec<StairBox>, WalkError> {
        let ground = initial.midpoint_w().z;
        let derive = self.terrain_from_footsteps.unwrap_or(false);
        if derive && !self.terrain.is_empty() {
            return Err(field(
                "terrain_from_footsteps",
                "give either terrain boxes or terrain_from_footsteps = true, not both",
            ));
        }
        let out = if derive {
            self.derived_boxes(steps, ground, sole)?
        } else {
            self.given_boxes()?
        };
        for (i, f) in steps.iter().enumerate() {
            let top = support_height(&out, f, ground, sole);
            if (f.r_sole_w.z - top).abs() > SUPPORT_Z_TOL {
                return Err(step_err(
                    i + 1,
                    format!(
                        "z = {:.4} m but the terrain under its sole is at {top:.4} m",
                        f.r_sole_w.z
                    ),
                ));
            }
        }
        Ok(out)
    }

    /// `[[walk.terrain]]`, each box checked (centre finite, size and height finite and > 0).
    fn given_boxes(&self) -> Result<Vec<StairBox>, WalkError> {
        let mut out = Vec::new();
        for (i, b) in self.terrain.iter().enumerate() {
            let ok = b.centre.iter().all(|v| v.is_finite())
                && b.size.iter().all(|v| v.is_finite() && *v > 0.0)
                && b.height.is_finite()
                && b.height > 0.0;
            if !ok {
                return Err(field(
                    "terrain",
                    format!(
                        "box {}: centre finite, size and height finite and > 0",
                        i + 1
                    ),
                ));
            }
            out.push(StairBox {
                centre_w: Vector3::from(b.centre),
                size: b.size,
                height: b.height,
            });
        }
        Ok(out)
    }

    /// One box under every footstep above the ground: its sole's bounding rectangle grown by
    /// `terrain_margin` (default 5 mm), from the ground to the footstep's height.
    fn derived_boxes(
        &self,
        steps: &[Footstep],
        ground: f64,
        sole: &SoleRect,
    ) -> Result<Vec<StairBox>, WalkError> {
        let m = self.terrain_margin.unwrap_or(0.005);
        if !(m.is_finite() && m >= 0.0) {
            return Err(field("terrain_margin", "must be finite and >= 0"));
        }
        let mut out = Vec::new();
        for f in steps {
            let height = f.r_sole_w.z - ground;
            if height < -Z_TOL {
                return Err(field(
                    "terrain_from_footsteps",
                    "a footstep below the ground needs explicit terrain",
                ));
            }
            if height <= Z_TOL {
                continue;
            }
            let c = corners(f, sole);
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in c {
                for a in 0..2 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
            out.push(StairBox {
                centre_w: Vector3::new(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), ground),
                size: [hi[0] - lo[0] + 2.0 * m, hi[1] - lo[1] + 2.0 * m],
                height,
            });
        }
        Ok(out)
    }
}

/// Highest terrain top under a sole rectangle (the ground when no box is under it).
pub(super) fn support_height(
    boxes: &[StairBox],
    f: &Footstep,
    ground: f64,
    sole: &SoleRect,
) -> f64 {
    let c = corners(f, sole);
    boxes
        .iter()
        .filter(|b| {
            c.iter().any(|p| {
                (p[0] - b.centre_w.x).abs() < 0.5 * b.size[0]
                    && (p[1] - b.centre_w.y).abs() < 0.5 * b.size[1]
            })
        })
        .map(|b| b.top_z())
        .fold(ground, f64::max)
}
