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
    SOLE_HALF_WIDTH, SOLE_X_MAX, SOLE_X_MIN,
};
use super::swing::{rot_z, SwingProfile};
use super::{HeelToe, Plan, PlanError, PlanParams, StepTiming, MAX_STEPS};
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

/// What the robot's legs can reach, from its kinematics in the initial posture.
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
}

impl LegReach {
    /// From `model` at `state0` (standing on both soles, base yaw ≈ 0): the leg length by
    /// kinematics at the straight leg, the hip placement at `state0`.
    pub fn from_model<const NJ: usize, const NV: usize>(
        model: &Model<NJ>,
        state0: &RobotState<NJ>,
    ) -> Result<Self, ModelError> {
        let (r_sole, l_sole) = (model.frame_id("r_sole")?, model.frame_id("l_sole")?);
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
        })
    }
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

/// A footstep with its optional `t_step`, `t_ds`, `swing_height`.
type StepSpec = (Footstep, Option<f64>, Option<f64>, Option<f64>);

/// Paper flat defaults of the timing fields.
const T_STEP: f64 = 0.5;
const T_DS: f64 = 0.1;
const SWING_HEIGHT: f64 = 0.02;
/// Footstep heights closer than this are the same tread (m).
const Z_TOL: f64 = 1e-6;
/// A swing between footsteps whose heights differ by more than this takes the stairs profile
/// (m); the two initial soles may differ by up to 1 mm at the hand-over (controller setup).
const STEP_Z_MIN: f64 = 0.002;

fn finite(name: &'static str, v: f64) -> Result<f64, WalkError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(field(name, format!("{v} is not finite")))
    }
}

/// Sole rectangle corners (x, y) of a footstep in world.
fn corners(f: &Footstep) -> [[f64; 2]; 4] {
    let (s, c) = f.yaw.sin_cos();
    let local = [
        [SOLE_X_MIN, -SOLE_HALF_WIDTH],
        [SOLE_X_MAX, -SOLE_HALF_WIDTH],
        [SOLE_X_MAX, SOLE_HALF_WIDTH],
        [SOLE_X_MIN, SOLE_HALF_WIDTH],
    ];
    local.map(|[x, y]| [f.r_sole_w.x + c * x - s * y, f.r_sole_w.y + s * x + c * y])
}

/// Gap between two convex quadrilaterals by separating axes (m; < 0: they overlap, then
/// minus the smallest penetration).
pub fn sole_gap(a: &Footstep, b: &Footstep) -> f64 {
    let (ca, cb) = (corners(a), corners(b));
    let mut gap = f64::NEG_INFINITY;
    for poly in [&ca, &cb] {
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
            let ((alo, ahi), (blo, bhi)) = (proj(&ca), proj(&cb));
            gap = gap.max((blo - ahi).max(alo - bhi));
        }
    }
    gap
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
        let gait = self.gait_fields();
        let timing_set = [
            ("t_step", self.t_step.is_some()),
            ("t_ds", self.t_ds.is_some()),
            ("swing_height", self.swing_height.is_some()),
            ("heel_to_toe", self.heel_to_toe.is_some()),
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
            return self.resolve_preset(p, initial, z_bar, reach);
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
            return self.resolve_preset(Preset::PaperFlat, initial, z_bar, reach);
        }
        self.check_limits()?;
        let t_step = finite("t_step", self.t_step.unwrap_or(T_STEP))?;
        let t_ds = finite("t_ds", self.t_ds.unwrap_or(T_DS))?;
        let swing_height = finite("swing_height", self.swing_height.unwrap_or(SWING_HEIGHT))?;
        let mut params = PlanParams::flat(z_bar);
        params.t_step = t_step;
        params.t_ds = t_ds;
        params.t_blend_last = t_ds;
        params.swing = SwingProfile::Bump {
            height: swing_height,
        };
        params.heel_to_toe = self.heel_to_toe.unwrap_or(false).then(HeelToe::default);
        let specs: Vec<StepSpec> = if self.footsteps.is_empty() {
            self.gait_footsteps(initial)?
                .into_iter()
                .map(|f| (f, None, None, None))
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
        let footsteps: Vec<Footstep> = specs.iter().map(|s| s.0).collect();
        let mut timing = Vec::with_capacity(specs.len());
        let mut placed = *initial;
        for (f, ts, td, sh) in specs.iter() {
            let from = *placed.foot(f.side);
            let h = sh.unwrap_or(swing_height);
            let swing = if (f.r_sole_w.z - from.r_sole_w.z).abs() > STEP_Z_MIN {
                SwingProfile::LiftAcrossLower { clearance: h }
            } else {
                SwingProfile::Bump { height: h }
            };
            timing.push(StepTiming {
                t_step: ts.unwrap_or(t_step),
                t_ds: td.unwrap_or(t_ds),
                swing,
            });
            match f.side {
                Side::Left => placed.left = *f,
                Side::Right => placed.right = *f,
            }
        }
        self.check_steps(initial, &footsteps, &timing, &params, reach)?;
        let terrain = self.terrain_boxes(initial, &footsteps)?;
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
    fn gait_footsteps(&self, initial: &InitialFeet) -> Result<Vec<Footstep>, WalkError> {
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
        if w < 2.0 * SOLE_HALF_WIDTH + lim.min_sole_gap {
            return Err(field(
                "step_width",
                format!(
                    "{w} m: the soles ({} m wide) would overlap (limits.min_sole_gap = {} m)",
                    2.0 * SOLE_HALF_WIDTH,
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
            ] {
                if let Some(v) = v {
                    if !v.is_finite() {
                        return Err(step_err(k, format!("`{name}` = {v} is not finite")));
                    }
                }
            }
            out.push((
                Footstep {
                    side: s.side,
                    r_sole_w: Vector3::new(s.x, s.y, s.z),
                    yaw: s.yaw_deg.to_radians(),
                },
                s.t_step,
                s.t_ds,
                s.swing_height,
            ));
        }
        Ok(out)
    }

    /// Per-footstep checks, in the frame of the stance foot each footstep steps from.
    fn check_steps(
        &self,
        initial: &InitialFeet,
        steps: &[Footstep],
        timing: &[StepTiming],
        params: &PlanParams,
        reach: &LegReach,
    ) -> Result<(), WalkError> {
        let lim = &self.limits;
        let mut placed = *initial;
        let alpha = params.alpha_ds;
        for (i, f) in steps.iter().enumerate() {
            let k = i + 1;
            if i > 0 && steps[i - 1].side == f.side {
                return Err(step_err(
                    k,
                    "same side as the footstep before it (sides alternate)",
                ));
            }
            let st = timing[i];
            let next_ds = timing.get(i + 1).map_or(st.t_ds, |n| n.t_ds);
            if !(st.t_step > 0.0 && st.t_ds > 0.0 && st.t_ds < st.t_step) {
                return Err(step_err(
                    k,
                    format!(
                        "t_step = {} s, t_ds = {} s: need 0 < t_ds < t_step",
                        st.t_step, st.t_ds
                    ),
                ));
            }
            let t_ss = st.t_step - (1.0 - alpha) * st.t_ds - alpha * next_ds;
            if t_ss < lim.min_single_support {
                return Err(step_err(
                    k,
                    format!(
                        "timing does not fit: single support {t_ss:.3} s < limits.min_single_support = {} s",
                        lim.min_single_support
                    ),
                ));
            }
            let h = match st.swing {
                SwingProfile::Bump { height } => height,
                SwingProfile::LiftAcrossLower { clearance } => clearance,
            };
            if !(0.0..=lim.max_swing_height).contains(&h) {
                return Err(step_err(
                    k,
                    format!(
                        "swing_height = {h} m: must be in [0, limits.max_swing_height = {}]",
                        lim.max_swing_height
                    ),
                ));
            }
            let stance = *placed.foot(f.side.other());
            let d = rot_z(-stance.yaw) * (f.r_sole_w - stance.r_sole_w);
            if d.x.abs() > lim.max_step_length {
                return Err(step_err(
                    k,
                    format!(
                        "step length {:.3} m from the stance foot exceeds limits.max_step_length = {} m",
                        d.x, lim.max_step_length
                    ),
                ));
            }
            let outward = f.side.sign() * d.y;
            if outward > lim.max_step_width {
                return Err(step_err(
                    k,
                    format!(
                        "step width {outward:.3} m from the stance foot exceeds limits.max_step_width = {} m",
                        lim.max_step_width
                    ),
                ));
            }
            if d.z.abs() > lim.max_step_height {
                return Err(step_err(
                    k,
                    format!(
                        "height {:.3} m above the stance foot exceeds limits.max_step_height = {} m",
                        d.z, lim.max_step_height
                    ),
                ));
            }
            let dyaw = wrap_deg((f.yaw - stance.yaw).to_degrees());
            if dyaw.abs() > lim.max_step_yaw_deg {
                return Err(step_err(
                    k,
                    format!(
                        "yaw {dyaw:.1} deg from the stance foot exceeds limits.max_step_yaw_deg = {} deg",
                        lim.max_step_yaw_deg
                    ),
                ));
            }
            let gap = sole_gap(f, &stance);
            if gap < lim.min_sole_gap {
                return Err(step_err(
                    k,
                    format!(
                        "feet overlap: sole gap to the stance foot {:.1} mm < limits.min_sole_gap = {:.1} mm",
                        gap * 1e3,
                        lim.min_sole_gap * 1e3
                    ),
                ));
            }
            match f.side {
                Side::Left => placed.left = *f,
                Side::Right => placed.right = *f,
            }
            check_reach(k, &placed, reach, lim.max_leg_extension)?;
        }
        Ok(())
    }

    fn terrain_boxes(
        &self,
        initial: &InitialFeet,
        steps: &[Footstep],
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
                let c = corners(f);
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
            let top = support_height(&out, f, ground);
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
fn support_height(boxes: &[StairBox], f: &Footstep, ground: f64) -> f64 {
    let c = corners(f);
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

/// Both hips (above the feet midpoint at the posture's height, turned with the mean yaw) within
/// `max_ext` of the straight leg from their ankles.
fn check_reach(
    k: usize,
    placed: &InitialFeet,
    reach: &LegReach,
    max_ext: f64,
) -> Result<(), WalkError> {
    let mid = placed.midpoint_w();
    let dyaw = wrap_deg((placed.left.yaw - placed.right.yaw).to_degrees()).to_radians();
    let yaw = placed.right.yaw + 0.5 * dyaw;
    let rot = rot_z(yaw);
    for f in [&placed.left, &placed.right] {
        let hip = mid
            + rot * Vector3::new(reach.hip_ahead, f.side.sign() * reach.hip_half_width, 0.0)
            + Vector3::new(0.0, 0.0, reach.hip_height);
        let ankle = f.r_sole_w + Vector3::new(0.0, 0.0, reach.ankle_height);
        let d = (hip - ankle).norm();
        if d > max_ext * reach.leg_length {
            return Err(step_err(
                k,
                format!(
                    "out of reach: hip-to-ankle {:.1} mm of the {:?} leg > {max_ext} x leg length {:.1} mm (limits.max_leg_extension)",
                    d * 1e3,
                    f.side,
                    reach.leg_length * 1e3
                ),
            ));
        }
    }
    Ok(())
}

/// Leg pitch angles (hip, knee, ankle; deg) of the initial crouch for a walk with terrain:
/// deeper than the paper's −30/+60/−30 (facts.md "Stairs": −35° completes the paper's stairs,
/// −30° falls going up; the lower hips leave the trailing leg more reach).
pub const DEEP_CROUCH_LEGS_DEG: [f64; 3] = [-35.0, 70.0, -35.0];

/// Resolves `walk` for `model` standing in its crouch ([`Crouch`]; the paper's tried first
/// for `auto`) with its soles on z = 0: the load-time check of a config, and what `dcmwalk
/// plan` prints (with the crouch, for the plant). The controller resolves the same walk
/// against the stance it measures at the hand-over.
pub fn resolve_nominal<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &WalkConfig,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    const PAPER: [f64; 3] = [-30.0, 60.0, -30.0];
    let legs = match walk.crouch.unwrap_or(Crouch::Auto) {
        Crouch::Paper => PAPER,
        Crouch::Deep => DEEP_CROUCH_LEGS_DEG,
        Crouch::Auto => {
            let paper = resolve_in_crouch::<NJ, NV>(model, walk, PAPER);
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
    resolve_in_crouch::<NJ, NV>(model, walk, legs)
}

fn resolve_in_crouch<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    walk: &WalkConfig,
    legs_deg: [f64; 3],
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    let mut data = Data::<NJ, NV>::new(model);
    let mut crouch = crate::rbd::posture::paper_crouch(model)?;
    for side in ["r", "l"] {
        for (joint, deg) in ["hip_pitch", "knee", "ankle_pitch"].iter().zip(legs_deg) {
            crouch[model.joint_index(&format!("{side}_{joint}"))?] = deg.to_radians();
        }
    }
    let state0 = crate::rbd::posture::standing_on_soles(model, &mut data, &crouch)?;
    kinematics(model, &mut data, &state0);
    crate::rbd::com(model, &mut data);
    let (r_sole, l_sole) = (model.frame_id("r_sole")?, model.frame_id("l_sole")?);
    let p_r = crate::geom::to_na(frame_placement(model, &data, r_sole).0);
    let p_l = crate::geom::to_na(frame_placement(model, &data, l_sole).0);
    let r_com0_w = crate::geom::to_na(data.r_com_w);
    let initial = InitialFeet::new(p_l, p_r);
    let z_bar = r_com0_w.z - 0.5 * (p_l.z + p_r.z);
    let reach = LegReach::from_model::<NJ, NV>(model, &state0)?;
    let mut resolved = walk.resolve(&initial, z_bar, &reach)?;
    resolved.crouch_legs_deg = Some(legs_deg);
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
    /// yaw, t_step, t_ds, swing, swing_height, t_lift, t_touch}…], "duration", "frame"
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
                };
                v["k"] = json!(i + 1);
                v["t_step"] = json!(t.t_step);
                v["t_ds"] = json!(t.t_ds);
                v["swing"] = json!(kind);
                v["swing_height"] = json!(h);
                if let Some(s) = swings.get(i) {
                    v["t_lift"] = json!(s.t_lift);
                    v["t_touch"] = json!(s.t_touch);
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
        json!({
            "preset": preset,
            "crouch_legs_deg": self.crouch_legs_deg,
            "max_leg_extension": ext.map(|e| e.ratio),
            "initial": [foot(&self.initial.left), foot(&self.initial.right)],
            "footsteps": steps,
            "duration": plan.map(|p| p.duration()),
            "frame": if self.world_frame { "world" } else { "initial_feet" },
            "sole": {"x_min": SOLE_X_MIN, "x_max": SOLE_X_MAX, "half_width": SOLE_HALF_WIDTH},
            "terrain": terrain,
        })
    }
}
