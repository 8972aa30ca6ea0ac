//! The `[walk]` table as data: a paper preset, a gait or an explicit footstep list, the terrain,
//! the limits the walk is checked against, the initial crouch (serde, every key checked).

use crate::plan::Side;
use serde::{Deserialize, Serialize};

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
    /// paper's `t_rest0`); at most [`super::MAX_REST_S`]. A robot that should stand a while after the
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
    /// Explicit footsteps in order (sides alternate); the last two form the end stance. An
    /// empty list is refused (not taken as "nothing given").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footsteps: Option<Vec<FootstepSpec>>,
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
    /// The trailing foot's toe-off (`crate::plan::toe_off`): not a `[walk]` key but the
    /// controller's `control.gains.toe_off`, set by whoever resolves the walk for it (the
    /// daemon's load check, the controller, `dcmwalk plan`), so that the plan and its reach
    /// and joint checks have the pitched sole.
    #[serde(skip)]
    pub toe_off: bool,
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

impl WalkConfig {
    /// The explicit footsteps (none when `footsteps` is not given).
    pub fn footstep_list(&self) -> &[FootstepSpec] {
        self.footsteps.as_deref().unwrap_or(&[])
    }

    /// A preset walk.
    pub fn preset(p: Preset) -> Self {
        WalkConfig {
            preset: Some(p),
            ..Default::default()
        }
    }

    /// Names of the gait-only fields that are set.
    pub(super) fn gait_fields(&self) -> Vec<&'static str> {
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
}
