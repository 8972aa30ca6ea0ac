//! The walk as data (the daemon's `[walk]` table, docs/walking.md "Gaits as data"): a paper
//! preset, a gait, or an explicit footstep list, plus the terrain. [`WalkConfig::resolve`]
//! turns it, against the initial feet, into footsteps, per-step timing and terrain boxes
//! ([`ResolvedWalk`]) and validates it: leg reach from the model's kinematics ([`LegReach`]),
//! step length / width / height / yaw limits, overlapping soles, timing that does not fit.
//! Every error names the field or the footstep index. Setup code: allocates, no I/O.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::footsteps::{
    flat, stairs, stairs_boxes, FlatParams, Footstep, InitialFeet, Side, StairBox, StairsParams,
};
use super::swing::{rot_z, SwingProfile, SwingTrajectory};
use super::{HeelToe, Plan, PlanError, PlanParams, StepTiming, MAX_STEPS};
use crate::contact::{SoleRect, SOLE_FRAMES};
use crate::model::{Model, ModelError};
use crate::rbd::{frame_placement, kinematics, Data, RobotState};

/// The walks compiled in: exactly the paper's (method.md §3) and standing still.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// 0.10 m steps to 0.70 m, 0.5 s period, 0.1 s double support, 20 mm swing apex.
    PaperFlat,
    /// Stairs up and down (facts.md "Stairs"): 0.07 m steps, 20 mm risers, 0.8 s, 0.2 s DS.
    PaperStairs,
    /// Both feet, desired DCM = VRP = the initial CoM, forever.
    Stand,
}

/// One explicit footstep (`[[walk.footsteps]]`): sole-frame pose in world (m, degrees) and
/// optional per-step timing (defaults: the `[walk]` values).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FootstepSpec {
    pub side: Side,
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub z: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_step: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_ds: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swing_height: Option<f64>,
    /// Edge clearance of this footstep's swing (m; default `walk.edge_clearance`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_clearance: Option<f64>,
    /// CoM height offset while standing on this footstep (m; default from
    /// `walk.tread_com_drop`): [`StepTiming::com_dz`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com_dz: Option<f64>,
}

/// One terrain box (`[[walk.terrain]]`), standing on the ground: bottom-face centre (world, m),
/// footprint (x, y) and height (m); axis-aligned.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub centre: [f64; 3],
    pub size: [f64; 2],
    pub height: f64,
}

/// Validation limits (`[walk.limits]`); the defaults suit HOAP-2.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct WalkLimits {
    /// |x| of a footstep in the frame of the stance foot it steps from (m).
    pub max_step_length: f64,
    /// Lateral distance of a footstep from its stance foot, outward (m).
    pub max_step_width: f64,
    /// |z| difference between a footstep and its stance foot (m).
    pub max_step_height: f64,
    /// |yaw| difference between a footstep and its stance foot (deg).
    pub max_step_yaw_deg: f64,
    /// Smallest gap between the two sole rectangles of a stance (m); < 0 is never allowed.
    pub min_sole_gap: f64,
    /// Hip-to-ankle distance as a fraction of the straight leg ([`LegReach`]).
    pub max_leg_extension: f64,
    /// Shortest single support (s).
    pub min_single_support: f64,
    /// Highest swing apex / clearance (m).
    pub max_swing_height: f64,
    /// Largest |CoM height offset| of a stance (`com_dz`, `tread_com_drop`) (m).
    pub max_com_offset: f64,
}

impl Default for WalkLimits {
    fn default() -> Self {
        WalkLimits {
            max_step_length: 0.16,
            max_step_width: 0.16,
            max_step_height: 0.08,
            max_step_yaw_deg: 30.0,
            min_sole_gap: 0.002,
            max_leg_extension: 0.95,
            min_single_support: 0.15,
            max_swing_height: 0.08,
            max_com_offset: 0.08,
        }
    }
}

/// `[walk]`: exactly one of `preset`, the gait fields (`n_steps` …) or `footsteps`; nothing
/// given = `preset = "paper_flat"`. Timing fields apply to the gait and are the defaults of
/// the footstep list.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct WalkConfig {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Gait: footsteps of motion; one more brings the feet together.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_steps: Option<usize>,
    /// Gait: advance of each footstep over the previous one (m); negative = backward.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_length: Option<f64>,
    /// Gait: lateral distance of the two feet (m); default: the initial stance width.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_width: Option<f64>,
    /// Gait: sideways advance per footstep (m, + = left).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_step: Option<f64>,
    /// Gait: turn per footstep (deg, + = left, about world z).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yaw_per_step_deg: Option<f64>,
    /// Gait: the foot that swings first (default: left, or right when turning or stepping
    /// to the right).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_foot: Option<Side>,
    /// Time at rest in the initial stance before the first step starts (s; default 0.4, the
    /// paper's `t_rest0`); at most [`MAX_REST_S`]. A robot that should stand a while after the
    /// hand-over and then walk, in one run, sets it (e.g. 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rest_s: Option<f64>,
    /// Step period (s); default 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_step: Option<f64>,
    /// Double support (s); default 0.1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_ds: Option<f64>,
    /// Swing apex above the higher sole (m); default 0.02. On a step between two heights it
    /// is the clearance above the higher tread.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swing_height: Option<f64>,
    /// Heel-to-toe VRP shift (method.md §3); default false.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heel_to_toe: Option<bool>,
    /// Edge clearance (m; default none = the swing as given): while the swing foot moves, its
    /// sole stays this far above the top of every terrain box whose edge it straddles; the
    /// swing height is raised to the lowest that achieves it ([`swing_height_for_clearance`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_clearance: Option<f64>,
    /// CoM drop per tread, a fraction in [0, 1] (default 0 = the paper: z̄ above the stance
    /// sole): standing on a footstep, the CoM is lowered by this fraction of the height by
    /// which that sole is above the lower of the next swing's lift-off and touch-down soles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tread_com_drop: Option<f64>,
    /// Steps up swing with [`SwingProfile::ForwardLift`] (default false: `LiftAcrossLower`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub forward_lift: Option<bool>,
    /// Explicit footsteps in order (sides alternate); the last two form the end stance.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub footsteps: Vec<FootstepSpec>,
    /// Terrain boxes.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub terrain: Vec<BoxSpec>,
    /// One box under every footstep above the ground (instead of `terrain`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terrain_from_footsteps: Option<bool>,
    /// Margin of a derived box around the sole rectangle (m); default 0.005.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terrain_margin: Option<f64>,
    /// Initial crouch the walk is planned for (and the plant starts in); default `auto`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crouch: Option<Crouch>,
    pub limits: WalkLimits,
}

/// The initial crouch (leg pitch angles; arms as the paper's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Crouch {
    /// −30/+60/−30° (method.md §3).
    Paper,
    /// [`DEEP_CROUCH_LEGS_DEG`]: lower hips, more reach.
    Deep,
    /// Paper, unless the walk has terrain or is out of reach in it (then deep).
    Auto,
}

/// Why a walk cannot be used; names the field or the footstep (1-based, as in the docs).
#[derive(Debug, thiserror::Error)]
pub enum WalkError {
    #[error("walk.{field}: {why}")]
    Field { field: &'static str, why: String },
    #[error("walk footstep {index}: {why}")]
    Footstep { index: usize, why: String },
    #[error("walk: {0}")]
    Plan(#[from] PlanError),
    #[error("walk: leg reach from the model: {0}")]
    Model(#[from] ModelError),
    #[error("walk: the robot description: {0}")]
    Robot(#[from] crate::robot::RobotError),
}

fn field(field: &'static str, why: impl Into<String>) -> WalkError {
    WalkError::Field {
        field,
        why: why.into(),
    }
}

fn step_err(index: usize, why: impl Into<String>) -> WalkError {
    WalkError::Footstep {
        index,
        why: why.into(),
    }
}

/// What the robot's legs can reach, from its kinematics in the initial posture, and the sole
/// rectangle its feet stand on (from its description): what the footstep rules check against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegReach {
    /// Hip-pitch axis to ankle-pitch axis with the knee straight (m).
    pub leg_length: f64,
    /// Hip-pitch joints above the mean sole plane in the initial posture (m).
    pub hip_height: f64,
    /// Hip-pitch joints ahead of the feet midpoint (m).
    pub hip_ahead: f64,
    /// Half the lateral distance of the two hip-pitch joints (m).
    pub hip_half_width: f64,
    /// Ankle-pitch joint above its sole frame (m).
    pub ankle_height: f64,
    /// Hip-pitch joints' midpoint minus the CoM in the initial posture (world, m).
    pub hip_from_com: Vector3<f64>,
    /// Sole rectangle of both feet in their sole frames (the description's `[[contacts]]`).
    pub sole: SoleRect,
}

impl LegReach {
    /// From `model` at `state0` (standing on both soles, base yaw ≈ 0): the leg length by
    /// kinematics at the straight leg, the hip placement at `state0`; `sole` as given.
    pub fn from_model<const NJ: usize, const NV: usize>(
        model: &Model<NJ>,
        state0: &RobotState<NJ>,
        sole: &SoleRect,
    ) -> Result<Self, ModelError> {
        let [r_sole, l_sole] = sole_frames(model)?;
        let mut data = Data::<NJ, NV>::new(model);
        kinematics(model, &mut data, state0);
        let names = ["r_hip_pitch", "r_knee", "r_ankle_pitch", "l_hip_pitch"];
        let [hip_r, knee_r, ankle_r, hip_l] = names.map(|n| model.joint_index(n));
        let (hip_r, knee_r, ankle_r, hip_l) = match (hip_r, knee_r, ankle_r, hip_l) {
            (Ok(a), Ok(b), Ok(c), Ok(d)) => (a, b, c, d),
            // Another robot (docs/robots.md): its legs' pitch joints by structure.
            _ => {
                let [a, b, c] = leg_pitch_joints(model, &data, r_sole)?;
                (a, b, c, leg_pitch_joints(model, &data, l_sole)?[0])
            }
        };
        let p = |k: usize| data.bodies[k].r_w;
        let (s_r, s_l) = (
            frame_placement(model, &data, r_sole).0,
            frame_placement(model, &data, l_sole).0,
        );
        let mid = 0.5 * (s_r + s_l);
        let hips = 0.5 * (p(hip_r) + p(hip_l));
        let hip_height = hips.z - mid.z;
        let hip_ahead = hips.x - mid.x;
        let hip_half_width = 0.5 * (p(hip_l) - p(hip_r)).length();
        let ankle_height = p(ankle_r).z - s_r.z;
        // Straight leg: thigh + shank lengths (the joint points do not depend on the angles
        // of the joints between them).
        let leg_length = (p(knee_r) - p(hip_r)).length() + (p(ankle_r) - p(knee_r)).length();
        crate::rbd::com(model, &mut data);
        let hip_from_com = crate::geom::to_na(hips - data.r_com_w);
        Ok(LegReach {
            leg_length,
            hip_height,
            hip_ahead,
            hip_half_width,
            ankle_height,
            hip_from_com,
            sole: *sole,
        })
    }
}

/// The frames of [`SOLE_FRAMES`] (right, left).
fn sole_frames<const NJ: usize>(
    model: &Model<NJ>,
) -> Result<[crate::model::FrameId; 2], ModelError> {
    Ok([
        model.frame_id(SOLE_FRAMES[0])?,
        model.frame_id(SOLE_FRAMES[1])?,
    ])
}

/// Hip pitch, knee and ankle pitch of the leg ending at frame `sole` of a robot without HOAP-2's
/// joint names: the first three joints of the base → sole chain whose axis is lateral
/// (`|axis_w.y| > 0.9` in `data`'s posture), as for G1 and Talos.
fn leg_pitch_joints<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    sole: crate::model::FrameId,
) -> Result<[usize; 3], ModelError> {
    let mut chain = Vec::new();
    let mut b = model.frame(sole).and_then(|f| f.body);
    while let Some(k) = b {
        chain.push(k);
        b = model.bodies[k].parent;
    }
    let pitch: Vec<usize> = chain
        .into_iter()
        .rev()
        .filter(|&k| data.bodies[k].axis_w.y.abs() > 0.9)
        .take(3)
        .collect();
    pitch.try_into().map_err(|_| ModelError::UnknownJoint {
        name: format!(
            "hip pitch / knee / ankle pitch of the leg to frame #{} (no r_hip_pitch, r_knee, \
             r_ankle_pitch, l_hip_pitch and fewer than three lateral-axis joints in the chain)",
            sole.index()
        ),
    })
}

/// The largest hip-to-ankle distance of a plan as a fraction of the straight leg, and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegExtension {
    pub ratio: f64,
    pub t: f64,
    /// The plan's step counter there (0 before the first lift-off).
    pub step: usize,
    pub side: Side,
}

/// Leg extension along `plan`: the CoM follows the desired DCM by `ẋ = ω (ξ − x)` from
/// `r_com0_w` (exact over each 2 ms step with ξ held); the hips sit at the CoM + the initial
/// hip offset, turned with the base yaw reference, ±`hip_half_width` across; each ankle
/// `ankle_height` above its foot reference (stance or swing).
pub fn leg_extension(plan: &Plan, reach: &LegReach, r_com0_w: &Vector3<f64>) -> LegExtension {
    let dt = 2e-3;
    let decay = (-plan.omega() * dt).exp();
    let mut com = *r_com0_w;
    let yaw0 = plan.sample(0.0).base.yaw;
    let mut worst = LegExtension {
        ratio: 0.0,
        t: 0.0,
        step: 0,
        side: Side::Left,
    };
    let n = (plan.duration() / dt).ceil() as usize + 1;
    for i in 0..=n {
        let t = i as f64 * dt;
        let s = plan.sample(t);
        let rot = rot_z(s.base.yaw - yaw0);
        let hips = com + rot * reach.hip_from_com;
        for (side, foot) in [(Side::Left, &s.left), (Side::Right, &s.right)] {
            let hip = hips
                + rot_z(s.base.yaw) * Vector3::new(0.0, side.sign() * reach.hip_half_width, 0.0);
            let ankle = foot.r_w + Vector3::new(0.0, 0.0, reach.ankle_height);
            let ratio = (hip - ankle).norm() / reach.leg_length;
            if ratio > worst.ratio {
                worst = LegExtension {
                    ratio,
                    t,
                    step: s.step,
                    side,
                };
            }
        }
        com = s.xi_w + (com - s.xi_w) * decay;
    }
    worst
}

/// The walk resolved against the initial feet: what the controller plans and the plant builds.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedWalk {
    /// `None`: stand still.
    pub preset: Option<Preset>,
    pub initial: InitialFeet,
    pub params: PlanParams,
    pub footsteps: Vec<Footstep>,
    pub timing: Vec<StepTiming>,
    pub terrain: Vec<StairBox>,
    /// The footsteps were given in world coordinates (`[[walk.footsteps]]`); otherwise they
    /// follow the initial feet (presets and gaits).
    pub world_frame: bool,
    pub reach: LegReach,
    /// Leg pitch angles (hip, knee, ankle; deg) of the crouch it was resolved in (set by
    /// [`resolve_nominal`]; `None` when resolved against a measured stance).
    pub crouch_legs_deg: Option<[f64; 3]>,
    /// The reach limit [`ResolvedWalk::plan`] checks along the plan (`None` for the presets:
    /// they are exactly the paper's walks).
    pub max_leg_extension: Option<f64>,
}

impl ResolvedWalk {
    /// True when the walk is standing still (no plan).
    pub fn is_stand(&self) -> bool {
        self.preset == Some(Preset::Stand)
    }

    /// The plan of this walk (`None` when standing), with the leg reach checked along it
    /// ([`leg_extension`] ≤ `limits.max_leg_extension`, the footstep named).
    pub fn plan(&self, r_com0_w: &Vector3<f64>) -> Result<Option<Plan>, WalkError> {
        if self.is_stand() {
            return Ok(None);
        }
        let plan = Plan::with_timing(
            &self.params,
            &self.initial,
            &self.footsteps,
            &self.timing,
            r_com0_w,
        )?;
        if let Some(max_ext) = self.max_leg_extension {
            let reach = self.reach;
            let e = leg_extension(&plan, &reach, r_com0_w);
            if e.ratio > max_ext {
                return Err(step_err(
                    e.step.max(1),
                    format!(
                        "out of reach at t = {:.3} s: the {:?} hip-to-ankle distance is {:.3} of the straight leg ({:.1} mm) > limits.max_leg_extension = {max_ext}",
                        e.t, e.side, e.ratio, reach.leg_length * 1e3
                    ),
                ));
            }
        }
        Ok(Some(plan))
    }
}

/// A footstep with its optional per-step fields.
#[derive(Clone, Copy, Debug, Default)]
struct StepSpec {
    f: Option<Footstep>,
    t_step: Option<f64>,
    t_ds: Option<f64>,
    swing_height: Option<f64>,
    edge_clearance: Option<f64>,
    com_dz: Option<f64>,
}

/// The `[walk]` timing values of [`WalkConfig::resolve`], checked (defaults filled in).
#[derive(Clone, Copy, Debug)]
struct StepDefaults {
    t_step: f64,
    t_ds: f64,
    swing_height: f64,
    edge_clearance: Option<f64>,
    /// `tread_com_drop`.
    drop: f64,
}

impl StepDefaults {
    /// The plan parameters: the flat walk's with these timings (the last blend = `t_ds`).
    fn plan_params(&self, z_bar: f64, heel_to_toe: bool) -> PlanParams {
        let mut params = PlanParams::flat(z_bar);
        params.t_step = self.t_step;
        params.t_ds = self.t_ds;
        params.t_blend_last = self.t_ds;
        params.swing = SwingProfile::Bump {
            height: self.swing_height,
        };
        params.heel_to_toe = heel_to_toe.then(HeelToe::default);
        params
    }
}

/// The footsteps of a walk being resolved: with their per-step fields, and the foot each one's
/// swing lifts off from.
struct Steps<'a> {
    specs: &'a [StepSpec],
    footsteps: &'a [Footstep],
    froms: &'a [Footstep],
}

/// Paper flat defaults of the timing fields.
const T_STEP: f64 = 0.5;
const T_DS: f64 = 0.1;
const SWING_HEIGHT: f64 = 0.02;
/// Footstep heights closer than this are the same tread (m).
const Z_TOL: f64 = 1e-6;
/// A swing between footsteps whose heights differ by more than this takes the stairs profile
/// (m); the two initial soles may differ by up to 1 mm at the hand-over (controller setup).
const STEP_Z_MIN: f64 = 0.002;

/// Longest `[walk] rest_s` (s): an hour at rest before the first step.
pub const MAX_REST_S: f64 = 3600.0;

/// `rest_s` checked: finite, in `[0, MAX_REST_S]`.
fn rest_s(r: f64) -> Result<f64, WalkError> {
    if (0.0..=MAX_REST_S).contains(&r) {
        Ok(r)
    } else {
        Err(field(
            "rest_s",
            format!("{r}: must be finite and in [0, {MAX_REST_S}] s"),
        ))
    }
}

fn finite(name: &'static str, v: f64) -> Result<f64, WalkError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(field(name, format!("{v} is not finite")))
    }
}

/// The swing profile of a footstep from `from` to `to` with apex / clearance `h`: across the
/// lower tread when their heights differ, else the flat bump.
pub fn swing_for(from: &Footstep, to: &Footstep, h: f64) -> SwingProfile {
    if (to.r_sole_w.z - from.r_sole_w.z).abs() > STEP_Z_MIN {
        SwingProfile::LiftAcrossLower { clearance: h }
    } else {
        SwingProfile::Bump { height: h }
    }
}

/// Sole rectangle corners (x, y) of a footstep in world.
fn corners(f: &Footstep, sole: &SoleRect) -> [[f64; 2]; 4] {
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
fn swing_origins(initial: &InitialFeet, steps: &[Footstep]) -> Vec<Footstep> {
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

/// Samples per swing of the clearance analysis (u = j / N, j = 0…N).
const CLEARANCE_SAMPLES: usize = 1000;
/// Sole below a tread top it lies fully over by at most this is not a penetration (m; the
/// terrain check's tolerance of a footstep on its tread).
const TREAD_TOL: f64 = 1e-4;

/// How a sole rectangle (corners) lies over a box's footprint: `None` apart (or touching),
/// `Some(true)` straddling one of its edges, `Some(false)` fully over its top face.
fn over_box(c: &[[f64; 2]; 4], b: &StairBox) -> Option<bool> {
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
fn over_box_from(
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

fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

impl WalkConfig {
    /// A preset walk.
    pub fn preset(p: Preset) -> Self {
        WalkConfig {
            preset: Some(p),
            ..Default::default()
        }
    }

    /// Names of the gait-only fields that are set.
    fn gait_fields(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        let set = [
            ("n_steps", self.n_steps.is_some()),
            ("step_length", self.step_length.is_some()),
            ("step_width", self.step_width.is_some()),
            ("lateral_step", self.lateral_step.is_some()),
            ("yaw_per_step_deg", self.yaw_per_step_deg.is_some()),
            ("first_foot", self.first_foot.is_some()),
        ];
        for (n, s) in set {
            if s {
                v.push(n);
            }
        }
        v
    }

    /// Resolves and validates the walk (setup). `initial`: the sole frames at the start;
    /// `z_bar`: CoM height above them (the plan's `ω_X`); `reach`: from the model.
    pub fn resolve(
        &self,
        initial: &InitialFeet,
        z_bar: f64,
        reach: &LegReach,
    ) -> Result<ResolvedWalk, WalkError> {
        if let Some(p) = self.preset_to_resolve()? {
            return self.resolve_preset(p, initial, z_bar, reach);
        }
        self.check_limits()?;
        let d = self.step_defaults()?;
        let mut params = d.plan_params(z_bar, self.heel_to_toe.unwrap_or(false));
        if let Some(r) = self.rest_s {
            params.t_rest0 = rest_s(r)?;
        }
        let specs = self.step_specs(initial, &reach.sole)?;
        let footsteps: Vec<Footstep> = specs.iter().filter_map(|s| s.f).collect();
        let froms = swing_origins(initial, &footsteps);
        let steps = Steps {
            specs: &specs,
            footsteps: &footsteps,
            froms: &froms,
        };
        let mut timing = self.step_timing(&steps, &d)?;
        self.check_steps(initial, &footsteps, &timing, &params, reach)?;
        let terrain = self.terrain_boxes(initial, &footsteps, &reach.sole)?;
        self.raise_for_clearance(&steps, &terrain, d.edge_clearance, &reach.sole, &mut timing)?;
        Ok(ResolvedWalk {
            preset: None,
            initial: *initial,
            params,
            footsteps,
            timing,
            terrain,
            world_frame: !self.footsteps.is_empty(),
            reach: *reach,
            crouch_legs_deg: None,
            max_leg_extension: Some(self.limits.max_leg_extension),
        })
    }

    /// The preset to resolve: `preset` (nothing else may be given with it), or the paper's flat
    /// walk when neither a gait nor footsteps are (nor timing or terrain); `None` for a gait or a
    /// footstep list (not both).
    fn preset_to_resolve(&self) -> Result<Option<Preset>, WalkError> {
        let gait = self.gait_fields();
        let timing_set = [
            ("rest_s", self.rest_s.is_some()),
            ("t_step", self.t_step.is_some()),
            ("t_ds", self.t_ds.is_some()),
            ("swing_height", self.swing_height.is_some()),
            ("heel_to_toe", self.heel_to_toe.is_some()),
            ("edge_clearance", self.edge_clearance.is_some()),
            ("tread_com_drop", self.tread_com_drop.is_some()),
            ("forward_lift", self.forward_lift.is_some()),
        ];
        if let Some(p) = self.preset {
            let other = gait
                .iter()
                .copied()
                .chain(timing_set.iter().filter(|(_, s)| *s).map(|(n, _)| *n))
                .chain((!self.footsteps.is_empty()).then_some("footsteps"))
                .chain((!self.terrain.is_empty()).then_some("terrain"))
                .chain(
                    self.terrain_from_footsteps
                        .map(|_| "terrain_from_footsteps"),
                )
                .next();
            if let Some(f) = other {
                return Err(field(
                    "preset",
                    format!("a preset is exactly the paper's walk: remove walk.{f}"),
                ));
            }
            return Ok(Some(p));
        }
        if !self.footsteps.is_empty() {
            if let Some(f) = gait.first() {
                return Err(field(
                    "footsteps",
                    format!("an explicit footstep list excludes the gait field walk.{f}"),
                ));
            }
        }
        if self.footsteps.is_empty() && gait.is_empty() {
            if timing_set.iter().any(|(_, s)| *s) || !self.terrain.is_empty() {
                return Err(field(
                    "n_steps",
                    "timing or terrain given without a gait (n_steps …) or footsteps",
                ));
            }
            return Ok(Some(Preset::PaperFlat));
        }
        Ok(None)
    }

    /// The `[walk]` values every footstep defaults to, checked.
    fn step_defaults(&self) -> Result<StepDefaults, WalkError> {
        let t_step = finite("t_step", self.t_step.unwrap_or(T_STEP))?;
        let t_ds = finite("t_ds", self.t_ds.unwrap_or(T_DS))?;
        let swing_height = finite("swing_height", self.swing_height.unwrap_or(SWING_HEIGHT))?;
        let edge_clearance = match self.edge_clearance {
            Some(c) if !(c.is_finite() && c >= 0.0) => {
                return Err(field(
                    "edge_clearance",
                    format!("{c}: must be finite and >= 0"),
                ))
            }
            c => c,
        };
        let drop = finite("tread_com_drop", self.tread_com_drop.unwrap_or(0.0))?;
        if !(0.0..=1.0).contains(&drop) {
            return Err(field(
                "tread_com_drop",
                format!("{drop}: must be in [0, 1]"),
            ));
        }
        Ok(StepDefaults {
            t_step,
            t_ds,
            swing_height,
            edge_clearance,
            drop,
        })
    }

    /// The footsteps with their per-step fields: the gait's, or the list's (within capacity).
    fn step_specs(
        &self,
        initial: &InitialFeet,
        sole: &SoleRect,
    ) -> Result<Vec<StepSpec>, WalkError> {
        let specs: Vec<StepSpec> = if self.footsteps.is_empty() {
            self.gait_footsteps(initial, sole)?
                .into_iter()
                .map(|f| StepSpec {
                    f: Some(f),
                    ..Default::default()
                })
                .collect()
        } else {
            self.list_footsteps()?
        };
        if specs.len() > MAX_STEPS {
            return Err(field(
                if self.footsteps.is_empty() {
                    "n_steps"
                } else {
                    "footsteps"
                },
                format!("{} footsteps exceed the capacity {MAX_STEPS}", specs.len()),
            ));
        }
        Ok(specs)
    }

    /// Each footstep's timing: its own fields or the defaults; the swing profile from the
    /// heights it moves between; the CoM height offset of its stance (given, or from
    /// `tread_com_drop`), within `limits.max_com_offset`.
    fn step_timing(&self, s: &Steps, d: &StepDefaults) -> Result<Vec<StepTiming>, WalkError> {
        let (footsteps, froms) = (s.footsteps, s.froms);
        let mut timing = Vec::with_capacity(s.specs.len());
        for (i, (sp, f)) in s.specs.iter().zip(footsteps).enumerate() {
            let from = froms[i];
            let h = sp.swing_height.unwrap_or(d.swing_height);
            let up = f.r_sole_w.z - from.r_sole_w.z;
            let swing = if up > STEP_Z_MIN && self.forward_lift.unwrap_or(false) {
                SwingProfile::ForwardLift { clearance: h }
            } else if up.abs() > STEP_Z_MIN {
                SwingProfile::LiftAcrossLower { clearance: h }
            } else {
                SwingProfile::Bump { height: h }
            };
            // Standing on f: lowered by `drop` × its height above the lower sole of the next swing.
            let auto_dz = match (footsteps.get(i + 1), froms.get(i + 1)) {
                (Some(to), Some(from)) => {
                    let low = to.r_sole_w.z.min(from.r_sole_w.z);
                    -d.drop * (f.r_sole_w.z - low).max(0.0)
                }
                _ => 0.0,
            };
            let com_dz = sp.com_dz.unwrap_or(auto_dz);
            if com_dz.abs() > self.limits.max_com_offset {
                return Err(step_err(
                    i + 1,
                    format!(
                        "CoM height offset {com_dz:.3} m exceeds limits.max_com_offset = {} m",
                        self.limits.max_com_offset
                    ),
                ));
            }
            timing.push(StepTiming {
                t_step: sp.t_step.unwrap_or(d.t_step),
                t_ds: sp.t_ds.unwrap_or(d.t_ds),
                swing,
                com_dz,
            });
        }
        Ok(timing)
    }

    /// Raises the swing of every footstep with an edge clearance (its own, else `edge_clearance`)
    /// to the lowest height that keeps it ([`swing_height_for_clearance`]), within
    /// `limits.max_swing_height`.
    fn raise_for_clearance(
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

    fn resolve_preset(
        &self,
        p: Preset,
        initial: &InitialFeet,
        z_bar: f64,
        reach: &LegReach,
    ) -> Result<ResolvedWalk, WalkError> {
        let (params, footsteps, terrain) = match p {
            Preset::PaperFlat => (
                PlanParams::flat(z_bar),
                flat(&FlatParams::paper(*initial))?,
                Vec::new(),
            ),
            Preset::PaperStairs => {
                let sp = StairsParams::paper(*initial);
                (PlanParams::stairs(z_bar), stairs(&sp)?, stairs_boxes(&sp)?)
            }
            Preset::Stand => (PlanParams::flat(z_bar), Vec::new(), Vec::new()),
        };
        let timing = vec![StepTiming::uniform(&params); footsteps.len()];
        Ok(ResolvedWalk {
            preset: Some(p),
            initial: *initial,
            params,
            footsteps,
            timing,
            terrain,
            world_frame: false,
            reach: *reach,
            crouch_legs_deg: None,
            max_leg_extension: None,
        })
    }

    fn check_limits(&self) -> Result<(), WalkError> {
        let l = &self.limits;
        for (name, v) in [
            ("limits.max_step_length", l.max_step_length),
            ("limits.max_step_width", l.max_step_width),
            ("limits.max_step_height", l.max_step_height),
            ("limits.max_step_yaw_deg", l.max_step_yaw_deg),
            ("limits.max_leg_extension", l.max_leg_extension),
            ("limits.min_single_support", l.min_single_support),
            ("limits.max_swing_height", l.max_swing_height),
            ("limits.max_com_offset", l.max_com_offset),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(field(name, format!("{v}: must be finite and > 0")));
            }
        }
        if !(l.min_sole_gap.is_finite() && l.min_sole_gap >= 0.0) {
            return Err(field("limits.min_sole_gap", "must be finite and >= 0"));
        }
        if l.max_leg_extension > 1.0 {
            return Err(field(
                "limits.max_leg_extension",
                "must be <= 1 (a fraction of the straight leg)",
            ));
        }
        Ok(())
    }

    /// Gait footsteps: the walking frame (midpoint, yaw ψ) starts at the initial feet; footstep
    /// k = 1…n turns it to ψ_k = k Δψ and moves it by R(ψ_k) (L, s); the footstep sits at
    /// ±w/2 across that frame. Footstep n + 1 brings the other foot beside footstep n.
    fn gait_footsteps(
        &self,
        initial: &InitialFeet,
        sole: &SoleRect,
    ) -> Result<Vec<Footstep>, WalkError> {
        let n = self.n_steps.unwrap_or(0);
        if n == 0 {
            return Err(field("n_steps", "must be >= 1 for a gait"));
        }
        if n + 1 > MAX_STEPS {
            return Err(field(
                "n_steps",
                format!("{n} + 1 closing footstep exceed the capacity {MAX_STEPS}"),
            ));
        }
        let l = finite("step_length", self.step_length.unwrap_or(0.0))?;
        let s = finite("lateral_step", self.lateral_step.unwrap_or(0.0))?;
        let dyaw_deg = finite("yaw_per_step_deg", self.yaw_per_step_deg.unwrap_or(0.0))?;
        let lim = &self.limits;
        if l.abs() > lim.max_step_length {
            return Err(field(
                "step_length",
                format!(
                    "|{l}| m exceeds limits.max_step_length = {} m",
                    lim.max_step_length
                ),
            ));
        }
        if dyaw_deg.abs() > lim.max_step_yaw_deg {
            return Err(field(
                "yaw_per_step_deg",
                format!(
                    "|{dyaw_deg}| deg exceeds limits.max_step_yaw_deg = {} deg",
                    lim.max_step_yaw_deg
                ),
            ));
        }
        let d0 = initial.left.r_sole_w - initial.right.r_sole_w;
        let w0 = (d0.x * d0.x + d0.y * d0.y).sqrt();
        let w = finite("step_width", self.step_width.unwrap_or(w0))?;
        if w < sole.width() + lim.min_sole_gap {
            return Err(field(
                "step_width",
                format!(
                    "{w} m: the soles ({} m wide) would overlap (limits.min_sole_gap = {} m)",
                    sole.width(),
                    lim.min_sole_gap
                ),
            ));
        }
        if w > lim.max_step_width {
            return Err(field(
                "step_width",
                format!(
                    "{w} m exceeds limits.max_step_width = {} m",
                    lim.max_step_width
                ),
            ));
        }
        let first = self.first_foot.unwrap_or(if dyaw_deg < 0.0 || s < 0.0 {
            Side::Right
        } else {
            Side::Left
        });
        let mid = initial.midpoint_w();
        let yaw0 = 0.5 * (initial.left.yaw + initial.right.yaw);
        let dyaw = dyaw_deg.to_radians();
        let mut frame = mid;
        let mut yaw = yaw0;
        let mut side = first;
        let mut out = Vec::with_capacity(n + 1);
        for k in 1..=n + 1 {
            if k <= n {
                yaw = yaw0 + k as f64 * dyaw;
                frame += rot_z(yaw) * Vector3::new(l, s, 0.0);
            }
            let r = frame + rot_z(yaw) * Vector3::new(0.0, side.sign() * 0.5 * w, 0.0);
            out.push(Footstep {
                side,
                r_sole_w: Vector3::new(r.x, r.y, mid.z),
                yaw,
            });
            side = side.other();
        }
        Ok(out)
    }

    fn list_footsteps(&self) -> Result<Vec<StepSpec>, WalkError> {
        let mut out = Vec::with_capacity(self.footsteps.len());
        for (i, s) in self.footsteps.iter().enumerate() {
            let k = i + 1;
            for (name, v) in [("x", s.x), ("y", s.y), ("z", s.z), ("yaw_deg", s.yaw_deg)] {
                if !v.is_finite() {
                    return Err(step_err(k, format!("`{name}` = {v} is not finite")));
                }
            }
            for (name, v) in [
                ("t_step", s.t_step),
                ("t_ds", s.t_ds),
                ("swing_height", s.swing_height),
                ("edge_clearance", s.edge_clearance),
                ("com_dz", s.com_dz),
            ] {
                if let Some(v) = v {
                    if !v.is_finite() {
                        return Err(step_err(k, format!("`{name}` = {v} is not finite")));
                    }
                }
            }
            if let Some(c) = s.edge_clearance {
                if c < 0.0 {
                    return Err(step_err(k, format!("`edge_clearance` = {c}: must be >= 0")));
                }
            }
            out.push(StepSpec {
                f: Some(Footstep {
                    side: s.side,
                    r_sole_w: Vector3::new(s.x, s.y, s.z),
                    yaw: s.yaw_deg.to_radians(),
                }),
                t_step: s.t_step,
                t_ds: s.t_ds,
                swing_height: s.swing_height,
                edge_clearance: s.edge_clearance,
                com_dz: s.com_dz,
            });
        }
        Ok(out)
    }

    /// Per-footstep checks ([`check_step`]), in the frame of the stance foot each footstep
    /// steps from.
    fn check_steps(
        &self,
        initial: &InitialFeet,
        steps: &[Footstep],
        timing: &[StepTiming],
        params: &PlanParams,
        reach: &LegReach,
    ) -> Result<(), WalkError> {
        let mut placed = *initial;
        for (i, f) in steps.iter().enumerate() {
            let prev = i.checked_sub(1).map(|j| steps[j].side);
            let next_ds = timing.get(i + 1).map_or(timing[i].t_ds, |n| n.t_ds);
            let step = StepCheck {
                prev_side: prev,
                timing: &timing[i],
                next_t_ds: next_ds,
                alpha_ds: params.alpha_ds,
                prev_com_dz: if i == 0 { 0.0 } else { timing[i - 1].com_dz },
            };
            check_step(&self.limits, reach, &mut placed, f, &step)
                .map_err(|v| step_err(i + 1, v.to_string()))?;
        }
        Ok(())
    }

    fn terrain_boxes(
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
        if derive {
            let m = self.terrain_margin.unwrap_or(0.005);
            if !(m.is_finite() && m >= 0.0) {
                return Err(field("terrain_margin", "must be finite and >= 0"));
            }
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
        }
        // Every footstep stands on the ground or on the top of a box it lies on.
        for (i, f) in steps.iter().enumerate() {
            let top = support_height(&out, f, ground, sole);
            if (f.r_sole_w.z - top).abs() > 1e-4 {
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
}

/// Highest terrain top under a sole rectangle (the ground when no box is under it).
fn support_height(boxes: &[StairBox], f: &Footstep, ground: f64, sole: &SoleRect) -> f64 {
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

/// Both hips (above the feet midpoint at the posture's height + `com_dz`, turned with the mean
/// yaw) within `max_ext` of the straight leg from their ankles.
fn check_reach(
    placed: &InitialFeet,
    reach: &LegReach,
    max_ext: f64,
    com_dz: f64,
) -> Result<(), StepViolation> {
    let mid = placed.midpoint_w();
    let dyaw = wrap_deg((placed.left.yaw - placed.right.yaw).to_degrees()).to_radians();
    let yaw = placed.right.yaw + 0.5 * dyaw;
    let rot = rot_z(yaw);
    for f in [&placed.left, &placed.right] {
        let hip = mid
            + rot * Vector3::new(reach.hip_ahead, f.side.sign() * reach.hip_half_width, 0.0)
            + Vector3::new(0.0, 0.0, reach.hip_height + com_dz);
        let ankle = f.r_sole_w + Vector3::new(0.0, 0.0, reach.ankle_height);
        let d = (hip - ankle).norm();
        if d > max_ext * reach.leg_length {
            return Err(StepViolation::Reach {
                d,
                side: f.side,
                max_ext,
                leg_length: reach.leg_length,
            });
        }
    }
    Ok(())
}

/// What [`check_step`] needs besides the footstep and the feet it steps from.
#[derive(Clone, Copy, Debug)]
pub struct StepCheck<'a> {
    /// Side of the footstep before it (`None`: the first; any side may start).
    pub prev_side: Option<Side>,
    pub timing: &'a StepTiming,
    /// `t_ds` of the footstep after it (its own when it is the last).
    pub next_t_ds: f64,
    /// [`PlanParams::alpha_ds`].
    pub alpha_ds: f64,
    /// `com_dz` of the footstep before it (m; 0 for the first): the reach is checked at the
    /// mean of the two CoM height offsets.
    pub prev_com_dz: f64,
}

/// Why a footstep breaks the walk limits ([`check_step`]; no allocation: the daemon's step
/// commands are checked with it in the tick). `Display` is the message of the load error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepViolation {
    SameSide,
    TimingOrder {
        t_step: f64,
        t_ds: f64,
    },
    SingleSupport {
        t_ss: f64,
        min: f64,
    },
    SwingHeight {
        h: f64,
        max: f64,
    },
    Length {
        d: f64,
        max: f64,
    },
    Width {
        d: f64,
        max: f64,
    },
    Height {
        d: f64,
        max: f64,
    },
    Yaw {
        deg: f64,
        max: f64,
    },
    Overlap {
        gap: f64,
        min: f64,
    },
    Reach {
        d: f64,
        side: Side,
        max_ext: f64,
        leg_length: f64,
    },
}

impl core::fmt::Display for StepViolation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::SameSide => write!(f, "same side as the footstep before it (sides alternate)"),
            Self::TimingOrder { t_step, t_ds } => {
                write!(f, "t_step = {t_step} s, t_ds = {t_ds} s: need 0 < t_ds < t_step")
            }
            Self::SingleSupport { t_ss, min } => write!(
                f,
                "timing does not fit: single support {t_ss:.3} s < limits.min_single_support = {min} s"
            ),
            Self::SwingHeight { h, max } => write!(
                f,
                "swing_height = {h} m: must be in [0, limits.max_swing_height = {max}]"
            ),
            Self::Length { d, max } => write!(
                f,
                "step length {d:.3} m from the stance foot exceeds limits.max_step_length = {max} m"
            ),
            Self::Width { d, max } => write!(
                f,
                "step width {d:.3} m from the stance foot exceeds limits.max_step_width = {max} m"
            ),
            Self::Height { d, max } => write!(
                f,
                "height {d:.3} m above the stance foot exceeds limits.max_step_height = {max} m"
            ),
            Self::Yaw { deg, max } => write!(
                f,
                "yaw {deg:.1} deg from the stance foot exceeds limits.max_step_yaw_deg = {max} deg"
            ),
            Self::Overlap { gap, min } => write!(
                f,
                "feet overlap: sole gap to the stance foot {:.1} mm < limits.min_sole_gap = {:.1} mm",
                gap * 1e3,
                min * 1e3
            ),
            Self::Reach {
                d,
                side,
                max_ext,
                leg_length,
            } => write!(
                f,
                "out of reach: hip-to-ankle {:.1} mm of the {side:?} leg > {max_ext} x leg length {:.1} mm (limits.max_leg_extension)",
                d * 1e3,
                leg_length * 1e3
            ),
        }
    }
}

/// One footstep `f` against `lim`, in the frame of the stance foot it steps from (the other
/// foot of `placed`), then the reach of the stance it makes; on success `placed` holds the
/// new stance. The load-time check of every walk and of the daemon's step commands (no
/// allocation, no panic). The footstep and timing must be finite (checked before).
pub fn check_step(
    lim: &WalkLimits,
    reach: &LegReach,
    placed: &mut InitialFeet,
    f: &Footstep,
    step: &StepCheck,
) -> Result<(), StepViolation> {
    if step.prev_side == Some(f.side) {
        return Err(StepViolation::SameSide);
    }
    let st = step.timing;
    if !(st.t_step > 0.0 && st.t_ds > 0.0 && st.t_ds < st.t_step) {
        return Err(StepViolation::TimingOrder {
            t_step: st.t_step,
            t_ds: st.t_ds,
        });
    }
    let alpha = step.alpha_ds;
    let t_ss = st.t_step - (1.0 - alpha) * st.t_ds - alpha * step.next_t_ds;
    if t_ss < lim.min_single_support {
        return Err(StepViolation::SingleSupport {
            t_ss,
            min: lim.min_single_support,
        });
    }
    let h = st.swing.height();
    if !(0.0..=lim.max_swing_height).contains(&h) {
        return Err(StepViolation::SwingHeight {
            h,
            max: lim.max_swing_height,
        });
    }
    let stance = *placed.foot(f.side.other());
    let d = rot_z(-stance.yaw) * (f.r_sole_w - stance.r_sole_w);
    if d.x.abs() > lim.max_step_length {
        return Err(StepViolation::Length {
            d: d.x,
            max: lim.max_step_length,
        });
    }
    let outward = f.side.sign() * d.y;
    if outward > lim.max_step_width {
        return Err(StepViolation::Width {
            d: outward,
            max: lim.max_step_width,
        });
    }
    if d.z.abs() > lim.max_step_height {
        return Err(StepViolation::Height {
            d: d.z,
            max: lim.max_step_height,
        });
    }
    let dyaw = wrap_deg((f.yaw - stance.yaw).to_degrees());
    if dyaw.abs() > lim.max_step_yaw_deg {
        return Err(StepViolation::Yaw {
            deg: dyaw,
            max: lim.max_step_yaw_deg,
        });
    }
    let gap = sole_gap(f, &stance, &reach.sole);
    if gap < lim.min_sole_gap {
        return Err(StepViolation::Overlap {
            gap,
            min: lim.min_sole_gap,
        });
    }
    let mut next = *placed;
    match f.side {
        Side::Left => next.left = *f,
        Side::Right => next.right = *f,
    }
    let com_dz = 0.5 * (step.prev_com_dz + st.com_dz);
    check_reach(&next, reach, lim.max_leg_extension, com_dz)?;
    *placed = next;
    Ok(())
}

/// Leg pitch angles (hip, knee, ankle; deg) of the initial crouch for a walk with terrain:
/// deeper than the paper's −30/+60/−30 (facts.md "Stairs": −35° completes the paper's stairs,
/// −30° falls going up; the lower hips leave the trailing leg more reach).
pub const DEEP_CROUCH_LEGS_DEG: [f64; 3] = [-35.0, 70.0, -35.0];

/// Resolves `walk` for `model` standing in its crouch ([`Crouch`]; the paper's tried first
/// for `auto`) with its soles on z = 0: the load-time check of a config, and what `dcmwalk
/// plan` prints (with the crouch, for the plant). The controller resolves the same walk
/// against the stance it measures at the hand-over. `sole`: the feet's rectangle, from the
/// robot's description (`RobotDescription::foot_contact`).
pub fn resolve_nominal<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &WalkConfig,
    sole: &SoleRect,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    const PAPER: [f64; 3] = [-30.0, 60.0, -30.0];
    let legs = match walk.crouch.unwrap_or(Crouch::Auto) {
        Crouch::Paper => PAPER,
        Crouch::Deep => DEEP_CROUCH_LEGS_DEG,
        Crouch::Auto => {
            let paper = resolve_in_crouch::<NJ, NV>(model, walk, PAPER, sole);
            match &paper {
                Ok((r, _)) if r.terrain.is_empty() => return paper,
                Ok(_) => DEEP_CROUCH_LEGS_DEG,
                Err(WalkError::Footstep { why, .. }) if why.contains("out of reach") => {
                    DEEP_CROUCH_LEGS_DEG
                }
                Err(_) => return paper,
            }
        }
    };
    resolve_in_crouch::<NJ, NV>(model, walk, legs, sole)
}

fn resolve_in_crouch<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &WalkConfig,
    legs_deg: [f64; 3],
    sole: &SoleRect,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    let mut crouch = crate::rbd::posture::paper_crouch(model)?;
    for side in ["r", "l"] {
        for (joint, deg) in ["hip_pitch", "knee", "ankle_pitch"].iter().zip(legs_deg) {
            crouch[model.joint_index(&format!("{side}_{joint}"))?] = deg.to_radians();
        }
    }
    let (mut resolved, plan) = resolve_in_posture::<NJ, NV>(model, walk, &crouch, sole)?;
    resolved.crouch_legs_deg = Some(legs_deg);
    Ok((resolved, plan))
}

/// [`resolve_nominal`] for a model with HOAP-2's leg joints (the paper's crouch angles set by
/// name); any other robot (`robot`: its description) in the description's `default_gait`
/// crouch posture ([`resolve_in_posture`]). `sole` as [`resolve_nominal`].
pub fn resolve_nominal_for<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &WalkConfig,
    sole: &SoleRect,
    robot: Option<&crate::robot::RobotDescription>,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    match robot {
        Some(r) if crate::rbd::posture::paper_crouch(model).is_err() => {
            let crouch = crate::rbd::posture::crouch(model, r, &r.default_gait)?;
            resolve_in_posture::<NJ, NV>(model, walk, &crouch, sole)
        }
        _ => resolve_nominal::<NJ, NV>(model, walk, sole),
    }
}

/// Resolves `walk` for `model` standing with its soles on z = 0 at the joint angles `crouch`
/// (any robot: its description's crouch posture, `rbd::posture::crouch`; HOAP-2's
/// [`resolve_nominal`] picks it among the paper's). `crouch_legs_deg` stays `None`; `sole` as
/// [`resolve_nominal`].
pub fn resolve_in_posture<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &WalkConfig,
    crouch: &nalgebra::SVector<f64, NJ>,
    sole: &SoleRect,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    let mut data = Data::<NJ, NV>::new(model);
    let state0 = crate::rbd::posture::standing_on_soles(model, &mut data, crouch)?;
    kinematics(model, &mut data, &state0);
    crate::rbd::com(model, &mut data);
    let [r_sole, l_sole] = sole_frames(model)?;
    let p_r = crate::geom::to_na(frame_placement(model, &data, r_sole).0);
    let p_l = crate::geom::to_na(frame_placement(model, &data, l_sole).0);
    let r_com0_w = crate::geom::to_na(data.r_com_w);
    let initial = InitialFeet::new(p_l, p_r);
    let z_bar = r_com0_w.z - 0.5 * (p_l.z + p_r.z);
    let reach = LegReach::from_model::<NJ, NV>(model, &state0, sole)?;
    let resolved = walk.resolve(&initial, z_bar, &reach)?;
    let plan = resolved.plan(&r_com0_w)?;
    Ok((resolved, plan))
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Left => "left",
        Side::Right => "right",
    }
}

impl ResolvedWalk {
    /// The walk as JSON (`dcmwalk plan --json`; the plant's terrain and the harness checks):
    /// `{"preset", "initial": [{side, r_sole_w, yaw}…], "footsteps": [{k, side, r_sole_w,
    /// yaw, t_step, t_ds, swing, swing_height, com_dz, t_lift, t_touch, with terrain also
    /// edge_margin, tread_margin ([`swing_clearance`]; null: none)}…], "duration", "frame"
    /// (`world` | `initial_feet`), "sole": {x_min, x_max, half_width}, "terrain": [{centre,
    /// size, height}…]}` (world, m, rad, s; `centre` = bottom-face centre).
    pub fn to_json(&self, plan: Option<&Plan>) -> serde_json::Value {
        use serde_json::json;
        let foot = |f: &Footstep| json!({"side": side_name(f.side), "r_sole_w": [f.r_sole_w.x, f.r_sole_w.y, f.r_sole_w.z], "yaw": f.yaw});
        let swings = plan.map(|p| p.swings()).unwrap_or(&[]);
        let steps: Vec<serde_json::Value> = self
            .footsteps
            .iter()
            .zip(&self.timing)
            .enumerate()
            .map(|(i, (f, t))| {
                let mut v = foot(f);
                let (kind, h) = match t.swing {
                    SwingProfile::Bump { height } => ("bump", height),
                    SwingProfile::LiftAcrossLower { clearance } => ("lift_across_lower", clearance),
                    SwingProfile::ForwardLift { clearance } => ("forward_lift", clearance),
                };
                v["k"] = json!(i + 1);
                v["t_step"] = json!(t.t_step);
                v["t_ds"] = json!(t.t_ds);
                v["swing"] = json!(kind);
                v["swing_height"] = json!(h);
                v["com_dz"] = json!(t.com_dz);
                if let Some(s) = swings.get(i) {
                    v["t_lift"] = json!(s.t_lift);
                    v["t_touch"] = json!(s.t_touch);
                    if !self.terrain.is_empty() {
                        let c = swing_clearance(s, &self.terrain, &self.reach.sole);
                        let fin = |x: f64| x.is_finite().then_some(x);
                        v["edge_margin"] = json!(fin(c.edge));
                        v["tread_margin"] = json!(fin(c.tread));
                    }
                }
                v
            })
            .collect();
        let terrain: Vec<serde_json::Value> = self
            .terrain
            .iter()
            .map(|b| {
                json!({"centre": [b.centre_w.x, b.centre_w.y, b.centre_w.z], "size": b.size, "height": b.height})
            })
            .collect();
        let preset = match self.preset {
            Some(Preset::PaperFlat) => json!("paper_flat"),
            Some(Preset::PaperStairs) => json!("paper_stairs"),
            Some(Preset::Stand) => json!("stand"),
            None => serde_json::Value::Null,
        };
        let ext = plan.map(|p| leg_extension(p, &self.reach, &p.initial_vrp()));
        let sole = &self.reach.sole;
        json!({
            "preset": preset,
            "crouch_legs_deg": self.crouch_legs_deg,
            "max_leg_extension": ext.map(|e| e.ratio),
            "initial": [foot(&self.initial.left), foot(&self.initial.right)],
            "footsteps": steps,
            "duration": plan.map(|p| p.duration()),
            "frame": if self.world_frame { "world" } else { "initial_feet" },
            "sole": {"x_min": sole.x_min, "x_max": sole.x_max, "half_width": 0.5 * sole.width()},
            "terrain": terrain,
        })
    }
}
