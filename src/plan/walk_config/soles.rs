//! Footstep geometry the step rules, the resolver and the terrain checks share: sole rectangles
//! in the world, the gap between two of them (separating axes), the foot each swing lifts off
//! from.

use crate::contact::SoleRect;
use crate::plan::footsteps::{Footstep, InitialFeet, Side};

/// Sole rectangle corners (x, y) of a footstep in world.
pub(super) fn corners(f: &Footstep, sole: &SoleRect) -> [[f64; 2]; 4] {
    let (s, c) = f.yaw.sin_cos();
    sole.corners()
        .map(|[x, y]| [f.r_sole_w.x + c * x - s * y, f.r_sole_w.y + s * x + c * y])
}

/// Gap between the sole rectangles of two footsteps ([`quad_gap`]).
pub fn sole_gap(a: &Footstep, b: &Footstep, sole: &SoleRect) -> f64 {
    quad_gap(&corners(a, sole), &corners(b, sole))
}

/// Gap between two convex quadrilaterals (corners in order) by separating axes (m; < 0: they
/// overlap, then minus the smallest penetration).
pub fn quad_gap(ca: &[[f64; 2]; 4], cb: &[[f64; 2]; 4]) -> f64 {
    let mut gap = f64::NEG_INFINITY;
    for poly in [ca, cb] {
        for i in 0..4 {
            let (p, q) = (poly[i], poly[(i + 1) % 4]);
            let n = [q[1] - p[1], p[0] - q[0]];
            let len = (n[0] * n[0] + n[1] * n[1]).sqrt();
            let n = [n[0] / len, n[1] / len];
            let proj = |c: &[[f64; 2]; 4]| {
                c.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        let d = v[0] * n[0] + v[1] * n[1];
                        (lo.min(d), hi.max(d))
                    })
            };
            let ((alo, ahi), (blo, bhi)) = (proj(ca), proj(cb));
            gap = gap.max((blo - ahi).max(alo - bhi));
        }
    }
    gap
}

/// The foot each footstep's swing lifts off from (the initial foot or that side's previous
/// footstep).
pub(super) fn swing_origins(initial: &InitialFeet, steps: &[Footstep]) -> Vec<Footstep> {
    let mut placed = *initial;
    steps
        .iter()
        .map(|f| {
            let from = *placed.foot(f.side);
            match f.side {
                Side::Left => placed.left = *f,
                Side::Right => placed.right = *f,
            }
            from
        })
        .collect()
}
