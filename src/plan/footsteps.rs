//! Footsteps and the two paper scenarios (method.md §3, facts.md "Stairs").
//!
//! Everything here is setup code: generators return `Vec`s, errors name the field.
//! A footstep is the sole-frame pose (`r_sole` / `l_sole`, on the sole plane, 9 mm behind the
//! centre of the sole rectangle) where a foot lands; the walk is the list of footsteps in order,
//! sides alternating, starting from two feet on the ground ([`InitialFeet`]).

use nalgebra::Vector3;

use super::PlanError;

/// Which foot (`"left"` / `"right"` in config files).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// The other foot.
    #[inline]
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// Lateral sign in the foot frame: +1 left, −1 right (y is left).
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// One foot placement: sole-frame origin in world (m) and yaw about world z (rad).
/// The sole is always flat (roll = pitch = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footstep {
    pub side: Side,
    pub r_sole_w: Vector3<f64>,
    pub yaw: f64,
}

impl Footstep {
    /// Footstep with yaw 0.
    pub fn new(side: Side, r_sole_w: Vector3<f64>) -> Self {
        Footstep {
            side,
            r_sole_w,
            yaw: 0.0,
        }
    }
}

/// The two sole frames at t = 0, both on the ground (given by the caller, e.g. from forward
/// kinematics of the initial posture: HOAP-2 has them at y = ±0.039 m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialFeet {
    pub left: Footstep,
    pub right: Footstep,
}

impl InitialFeet {
    /// Both feet with yaw 0 at the given sole-frame positions.
    pub fn new(r_sole_l_w: Vector3<f64>, r_sole_r_w: Vector3<f64>) -> Self {
        InitialFeet {
            left: Footstep::new(Side::Left, r_sole_l_w),
            right: Footstep::new(Side::Right, r_sole_r_w),
        }
    }

    /// The foot of `side`.
    #[inline]
    pub fn foot(&self, side: Side) -> &Footstep {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// Midpoint of the two sole frames.
    pub fn midpoint_w(&self) -> Vector3<f64> {
        0.5 * (self.left.r_sole_w + self.right.r_sole_w)
    }
}

/// Straight walk along world +x (flat scenario of the paper, method.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatParams {
    pub initial: InitialFeet,
    /// Forward distance of the feet-together end stance from the initial feet midpoint (m).
    pub distance: f64,
    /// Step length: x advance of each footstep over the previous one (m).
    pub step_length: f64,
    /// The foot that swings first.
    pub first: Side,
}

impl FlatParams {
    /// Paper: 0.70 m in steps of 0.10 m (7 footsteps + 1 that brings the feet together).
    /// The first swing foot is not given by the paper; we swing the left foot first.
    pub fn paper(initial: InitialFeet) -> Self {
        FlatParams {
            initial,
            distance: 0.70,
            step_length: 0.10,
            first: Side::Left,
        }
    }
}

/// Number of whole steps of `step_length` in `distance`, or an error naming the fields.
fn whole_steps(distance: f64, step_length: f64) -> Result<usize, PlanError> {
    if !(step_length.is_finite() && step_length > 0.0) {
        return Err(PlanError::BadParam {
            field: "step_length",
            value: step_length,
            why: "must be finite and > 0",
        });
    }
    if !(distance.is_finite() && distance > 0.0) {
        return Err(PlanError::BadParam {
            field: "distance",
            value: distance,
            why: "must be finite and > 0",
        });
    }
    let n = (distance / step_length).round();
    if (n * step_length - distance).abs() > 1e-9 || !(1.0..=1.0e6).contains(&n) {
        return Err(PlanError::BadParam {
            field: "distance",
            value: distance,
            why: "must be a whole number of step lengths",
        });
    }
    Ok(n as usize)
}

/// Footstep k = 1…n at x = x_mid0 + k·L on the side's initial y and z, sides alternating from
/// `first`; footstep n + 1 brings the other foot beside footstep n (same x). Yaw 0.
fn straight(
    initial: &InitialFeet,
    first: Side,
    n: usize,
    step_length: f64,
    tread_z: impl Fn(usize) -> f64,
) -> Vec<Footstep> {
    let x0 = initial.midpoint_w().x;
    let mut steps = Vec::with_capacity(n + 1);
    let mut side = first;
    for k in 1..=n + 1 {
        let x = x0 + step_length * (k.min(n) as f64);
        let y = initial.foot(side).r_sole_w.y;
        steps.push(Footstep::new(side, Vector3::new(x, y, tread_z(k))));
        side = side.other();
    }
    steps
}

/// Flat scenario footsteps (method.md §3): the last one brings the feet together at `distance`.
pub fn flat(p: &FlatParams) -> Result<Vec<Footstep>, PlanError> {
    let n = whole_steps(p.distance, p.step_length)?;
    let z0 = p.initial.midpoint_w().z;
    Ok(straight(&p.initial, p.first, n, p.step_length, |_| z0))
}

/// Stairs up and down (facts.md "Stairs"): one box per footstep, alternating sides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StairsParams {
    pub initial: InitialFeet,
    /// x advance per footstep (m).
    pub step_length: f64,
    /// Riser height (m).
    pub riser: f64,
    /// Steps up (= steps down): boxes riser·1 … riser·n_up.
    pub n_up: usize,
    /// Box footprint (x, y) (m).
    pub box_size: [f64; 2],
    /// Box centre ahead of its footstep's sole frame (m): the sole rectangle's centre.
    pub box_ahead: f64,
    /// Box centre |y| from the initial feet midpoint (m), on the footstep's side.
    pub box_y: f64,
    /// The foot that swings first.
    pub first: Side,
}

impl StairsParams {
    /// The paper's layout (facts.md): 70 mm steps, 20 mm risers, 6 up, 1 level, 6 down, 2 on
    /// the ground, 1 to bring the feet together at 1.05 m; boxes 0.10 × 0.10 m centred under
    /// the sole rectangle `sole` (its centre ahead of the sole frame: 9 mm for HOAP-2), y = ±0.05 m.
    /// With HOAP-2's soles at y = ±0.039 m the sole (|y − 0.039| ≤ 0.0315) spans
    /// y ∈ [0.0075, 0.0705] inside the box's [0, 0.10]: 7.5 mm inner and 29.5 mm outer margin
    /// (tested).
    pub fn paper(initial: InitialFeet, sole: &crate::contact::SoleRect) -> Self {
        StairsParams {
            initial,
            step_length: 0.07,
            riser: 0.02,
            n_up: 6,
            box_size: [0.10, 0.10],
            box_ahead: 0.5 * (sole.x_min + sole.x_max),
            box_y: 0.05,
            first: Side::Left,
        }
    }

    /// Footsteps before the closing one: 1 ground, n_up up, 1 level, n_up − 1 down, 2 ground.
    pub fn n_treads(&self) -> usize {
        2 * self.n_up + 3
    }

    /// Tread height above the ground of footstep k (1-based, k ≤ n_treads + 1).
    /// k = 1 ground (a box would overlap the same foot's initial footprint), k = 2…n_up+1 up,
    /// k = n_up+2 level, then down by one riser per footstep to the ground.
    pub fn tread_height(&self, k: usize) -> f64 {
        let n = self.n_up;
        let level = if k <= 1 {
            0
        } else if k <= n + 1 {
            k - 1
        } else if k == n + 2 {
            n
        } else if k <= 2 * n + 1 {
            2 * n + 2 - k
        } else {
            0
        };
        self.riser * level as f64
    }
}

/// One terrain box standing on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StairBox {
    /// Centre of the box's bottom face, on the ground plane (world, m).
    pub centre_w: Vector3<f64>,
    /// Footprint (x, y) (m).
    pub size: [f64; 2],
    /// Height of the top face above the bottom face (m).
    pub height: f64,
}

impl StairBox {
    /// Plain data row: `[cx, cy, cz, size_x, size_y, height]` (bottom-face centre).
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.centre_w.x,
            self.centre_w.y,
            self.centre_w.z,
            self.size[0],
            self.size[1],
            self.height,
        ]
    }

    /// Top-face height in world (m).
    pub fn top_z(&self) -> f64 {
        self.centre_w.z + self.height
    }
}

fn check_stairs(p: &StairsParams) -> Result<(), PlanError> {
    let pos = |field: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(PlanError::BadParam {
                field,
                value: v,
                why: "must be finite and > 0",
            })
        }
    };
    pos("step_length", p.step_length)?;
    pos("riser", p.riser)?;
    pos("box_size[0]", p.box_size[0])?;
    pos("box_size[1]", p.box_size[1])?;
    if !(p.box_ahead.is_finite() && p.box_y.is_finite()) {
        return Err(PlanError::BadParam {
            field: "box_ahead/box_y",
            value: f64::NAN,
            why: "must be finite",
        });
    }
    if p.n_up == 0 || p.n_up > 1000 {
        return Err(PlanError::BadParam {
            field: "n_up",
            value: p.n_up as f64,
            why: "must be in 1..=1000",
        });
    }
    Ok(())
}

/// Stairs footsteps: k = 1…n_treads at x = x_mid0 + k·L on tread k, k = n_treads + 1 brings
/// the feet together on the ground (facts.md: 16 footsteps, 1.05 m for the paper layout).
pub fn stairs(p: &StairsParams) -> Result<Vec<Footstep>, PlanError> {
    check_stairs(p)?;
    let z0 = p.initial.midpoint_w().z;
    Ok(straight(
        &p.initial,
        p.first,
        p.n_treads(),
        p.step_length,
        |k| z0 + p.tread_height(k),
    ))
}

/// The stairs terrain from the same definition as [`stairs`]: one box under every footstep
/// whose tread is above the ground, centred `box_ahead` ahead of the footstep, at
/// y = y_mid0 ± box_y on the footstep's side, standing on the initial sole plane.
pub fn stairs_boxes(p: &StairsParams) -> Result<Vec<StairBox>, PlanError> {
    let steps = stairs(p)?;
    let mid = p.initial.midpoint_w();
    Ok(steps
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let height = p.tread_height(i + 1);
            (height > 0.0).then(|| StairBox {
                centre_w: Vector3::new(
                    s.r_sole_w.x + p.box_ahead,
                    mid.y + s.side.sign() * p.box_y,
                    mid.z,
                ),
                size: p.box_size,
                height,
            })
        })
        .collect())
}
