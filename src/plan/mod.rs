//! Walking pattern (method.md §3, §10): footsteps → VRP waypoints → DCM by backward recursion
//! with quintic double-support blends (Englsberger et al., IROS 2014) → swing-foot paths.
//!
//! [`Plan::new`] / [`Plan::with_timing`] fill fixed-capacity arrays without heap allocation:
//! at setup, and for a step command in the tick that receives it ([`replan`], a bounded
//! amount of work). [`Plan::sample`] is the per-tick call: no allocation, no panic, defined
//! output for every `t` (see its doc).
//!
//! Timeline (all choices documented where made):
//! - `[0, t_rest0)`: at rest, both feet, `ξ = r_vrp = r_com0` (initial CoM).
//! - `[t_rest0, t_rest0 + t_blend_first)`: first blend from rest into the exponential of the
//!   first single-support VRP (§10: 0.4 s → 1.05 s); both feet.
//! - step i = 1…N: a segment of `t_step` on the stance VRP; single support (the swing of
//!   footstep i) from `(1 − α_DS) t_ds` after its start to `α_DS t_ds` before its end; each
//!   transition is a quintic blend over the double support `t_ds` (α_DS = 0.5: centred).
//! - last blend: from `α_DS t_ds` before the end of step N, `t_blend_last` long, to rest on
//!   the final VRP (midpoint of the feet-together stance); then `finished`.

pub mod adjust;
pub mod dcm;
pub mod fit;
pub mod footsteps;
pub mod joint_use;
pub mod reach;
pub mod replan;
pub mod replan_ds;
pub mod replan_foothold;
pub mod replan_swing;
mod standing;
pub mod step_adjuster;
pub mod swing;
pub mod toe_off;
pub mod touchdown;
pub mod walk_config;

pub use dcm::{
    exp_state, recursion, vrp_from_dcm, xi_ini, DcmPhase, DcmSegment, PhaseKind, Quintic3, Waypoint,
};
pub use footsteps::{
    flat, stairs, stairs_boxes, FlatParams, Footstep, InitialFeet, Side, StairBox, StairsParams,
};
pub use swing::ToePitch;
pub use swing::{bump, rot_z, smooth5, FootRef, SwingProfile, SwingTrajectory};
pub use toe_off::ToeOff;
pub use walk_config::{
    BoxSpec, Crouch, FootstepSpec, LegReach, Preset, ResolvedWalk, WalkConfig, WalkError,
    WalkLimits,
};

use nalgebra::{Matrix3, Vector3};

/// Footstep capacity of a [`Plan`].
pub const MAX_STEPS: usize = 32;
/// VRP waypoint (exponential segment) capacity: two per stance with heel-to-toe.
pub const MAX_WAYPOINTS: usize = 2 * MAX_STEPS;
/// DCM phase capacity: rest, first blend, (exp + blend) per waypoint, final rest.
pub const MAX_PHASES: usize = 2 * MAX_WAYPOINTS + 3;

/// Setup errors; each names the field or cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("no footsteps given")]
    NoSteps,
    #[error("{count} footsteps exceed the capacity MAX_STEPS = {max}")]
    TooManySteps { count: usize, max: usize },
    #[error("parameter `{field}` = {value}: {why}")]
    BadParam {
        field: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("footstep {index}: timing `{field}` = {value}: {why}")]
    BadStepTiming {
        index: usize,
        field: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("footstep {index}: `{field}` is not finite")]
    NonFiniteFootstep { index: usize, field: &'static str },
    #[error("footstep {index} is on the same side as the foot that moved before it (sides must alternate)")]
    SameSideTwice { index: usize },
    #[error("initial CoM height above the feet midpoint differs from z_bar by {dz} m (> 5 mm): inconsistent r_com0_w / z_bar")]
    ComHeightMismatch { dz: f64 },
    #[error("footstep {index}: timing does not fit: the single support (t_step minus the double supports around it, minus the heel-to-toe blend) would be {t_ss} s")]
    TimingDoesNotFit { index: usize, t_ss: f64 },
    #[error(
        "blends overlap on VRP segment {index}: the exponential part would be {length} s long"
    )]
    BlendsOverlap { index: usize, length: f64 },
    /// A re-plan's first blend cannot keep the desired VRP's speed bound
    /// (`replan::VRP_SPEED_MAX`) even at its longest length.
    #[error("re-plan: the desired VRP would move at up to {speed:.2} m/s (> {max} m/s) even with a first blend of {blend} s")]
    ReplanVrpSpeed { blend: f64, speed: f64, max: f64 },
}

/// Optional heel-to-toe VRP shift (method.md §3, Englsberger 2014 §IV): two waypoints per
/// stance foot, in the sole frame: heel `(heel_x, inward)`, toe `(toe_x, inward)`, inward =
/// toward the other foot. The heel segment ends (and the toe one starts) in the middle of the
/// single support; the heel→toe blend lasts `blend` s, centred there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeelToe {
    pub heel_x: f64,
    pub toe_x: f64,
    pub inward: f64,
    pub blend: f64,
}

impl Default for HeelToe {
    /// −15 mm / +25 mm along the sole, 10 mm inward (method.md §3); blend 0.2 s.
    fn default() -> Self {
        HeelToe {
            heel_x: -0.015,
            toe_x: 0.025,
            inward: 0.010,
            blend: 0.2,
        }
    }
}

/// Timing and shape parameters of the pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanParams {
    /// CoM height above the sole plane in the initial posture (m); `ω_X = sqrt(g / z̄)`.
    pub z_bar: f64,
    /// Gravity magnitude along −z (m/s²): the model's (`Model::g`).
    pub g: f64,
    /// Step period (s): one VRP segment per step, double support included.
    pub t_step: f64,
    /// Double-support duration (s) = length of each transition blend.
    pub t_ds: f64,
    /// Fraction of the double support before the VRP transition (0.5: centred).
    pub alpha_ds: f64,
    /// Standing time before the first blend starts (s).
    pub t_rest0: f64,
    /// Duration of the first blend, from rest into the first single-support exponential (s).
    pub t_blend_first: f64,
    /// Duration of the last blend, from the last step's exponential to rest (s).
    pub t_blend_last: f64,
    pub swing: SwingProfile,
    /// `None` (default): one VRP waypoint per stance foot, at its sole frame.
    pub heel_to_toe: Option<HeelToe>,
    /// `None` (default, the paper's flat sole): the trailing foot's toe-off
    /// ([`toe_off`], `control.gains.toe_off`).
    pub toe_off: Option<ToeOff>,
}

impl PlanParams {
    /// Flat walk of the paper: 0.5 s steps, 0.1 s double support, 20 mm swing apex;
    /// first blend 0.4 s → 1.05 s (§10). Last blend = t_ds (our choice): the VRP then moves
    /// monotonically from the last stance foot to the feet midpoint (tested); shorter blends
    /// undershoot (0.05 s: back by 46 % of the way), longer ones overshoot past the midpoint
    /// (0.3 s: by 29 %, still between the feet).
    pub fn flat(z_bar: f64, g: f64) -> Self {
        PlanParams {
            z_bar,
            g,
            t_step: 0.5,
            t_ds: 0.1,
            alpha_ds: 0.5,
            t_rest0: 0.4,
            t_blend_first: 0.65,
            t_blend_last: 0.1,
            swing: SwingProfile::Bump { height: 0.020 },
            heel_to_toe: None,
            toe_off: None,
        }
    }

    /// Stairs of the paper: 0.8 s steps, 0.2 s double support, swing 10 mm above the higher
    /// tread; first blend 0.4 s → 1.05 s as on flat ground; last blend = t_ds = 0.2 s.
    pub fn stairs(z_bar: f64, g: f64) -> Self {
        PlanParams {
            t_step: 0.8,
            t_ds: 0.2,
            t_blend_last: 0.2,
            swing: SwingProfile::LiftAcrossLower { clearance: 0.010 },
            ..Self::flat(z_bar, g)
        }
    }

    /// `ω_X = sqrt(g / z̄)` (method.md (3)).
    pub fn omega(&self) -> f64 {
        crate::lipm::omega_x(self.g, self.z_bar)
    }

    fn check(&self) -> Result<(), PlanError> {
        let bad = |field: &'static str, value: f64, why: &'static str| {
            Err(PlanError::BadParam { field, value, why })
        };
        let positive = [
            ("z_bar", self.z_bar),
            ("g", self.g),
            ("t_step", self.t_step),
            ("t_ds", self.t_ds),
            ("t_blend_first", self.t_blend_first),
            ("t_blend_last", self.t_blend_last),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "must be finite and > 0");
            }
        }
        if !(self.t_rest0.is_finite() && self.t_rest0 >= 0.0) {
            return bad("t_rest0", self.t_rest0, "must be finite and >= 0");
        }
        if !(0.0..=1.0).contains(&self.alpha_ds) {
            return bad("alpha_ds", self.alpha_ds, "must be in [0, 1]");
        }
        if self.t_ds >= self.t_step {
            return bad("t_ds", self.t_ds, "must be shorter than t_step");
        }
        let h = self.swing.height();
        if !(h.is_finite() && h >= 0.0) {
            return bad("swing height/clearance", h, "must be finite and >= 0");
        }
        if let Some(ht) = self.heel_to_toe {
            for (field, v) in [
                ("heel_to_toe.heel_x", ht.heel_x),
                ("heel_to_toe.toe_x", ht.toe_x),
                ("heel_to_toe.inward", ht.inward),
            ] {
                if !v.is_finite() {
                    return bad(field, v, "must be finite");
                }
            }
            let t_ss = self.t_step - self.t_ds;
            if !(ht.blend > 0.0 && ht.blend < t_ss) {
                return bad(
                    "heel_to_toe.blend",
                    ht.blend,
                    "must be > 0 and shorter than the single support",
                );
            }
        }
        if let Some((field, value, why)) = self.toe_off.and_then(|t| t.invalid()) {
            return bad(field, value, why);
        }
        Ok(())
    }
}

/// Timing, swing and stance height of one footstep (see [`Plan::with_timing`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTiming {
    /// VRP segment of this step (s), double support included.
    pub t_step: f64,
    /// Double support before this step's swing (s).
    pub t_ds: f64,
    pub swing: SwingProfile,
    /// CoM height offset while the robot stands on this footstep (m; 0 = the paper's z̄ above
    /// the stance sole): the VRP of the next step's stance segment (the final rest for the last
    /// footstep) sits `z̄ + com_dz` above this sole; ω_X stays sqrt(g / z̄) (docs/walking.md
    /// "CoM height per tread").
    pub com_dz: f64,
}

impl StepTiming {
    /// The timing of [`PlanParams`] for every step.
    pub fn uniform(p: &PlanParams) -> Self {
        StepTiming {
            t_step: p.t_step,
            t_ds: p.t_ds,
            swing: p.swing,
            com_dz: 0.0,
        }
    }

    fn check(&self, index: usize) -> Result<(), PlanError> {
        let bad = |field: &'static str, value: f64, why: &'static str| {
            Err(PlanError::BadStepTiming {
                index,
                field,
                value,
                why,
            })
        };
        if !(self.t_step.is_finite() && self.t_step > 0.0) {
            return bad("t_step", self.t_step, "must be finite and > 0");
        }
        if !(self.t_ds.is_finite() && self.t_ds > 0.0 && self.t_ds < self.t_step) {
            return bad("t_ds", self.t_ds, "must be > 0 and shorter than t_step");
        }
        let h = self.swing.height();
        if !(h.is_finite() && h >= 0.0) {
            return bad("swing height/clearance", h, "must be finite and >= 0");
        }
        if !self.com_dz.is_finite() {
            return bad("com_dz", self.com_dz, "must be finite");
        }
        Ok(())
    }
}

/// Which feet carry the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    Both,
    Left,
    Right,
}

/// Everything the controller needs at one tick (method.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanSample {
    /// The time actually sampled: `t` clamped to `>= 0`; NaN → 0.
    pub t: f64,
    /// False when the requested time was NaN (the sample is then the t = 0 one).
    pub time_valid: bool,
    /// Desired DCM `r_X^des`, its rate and second derivative (world, m, m/s, m/s²).
    pub xi_w: Vector3<f64>,
    pub xi_dot_w: Vector3<f64>,
    pub xi_ddot_w: Vector3<f64>,
    /// Desired VRP `r_vrp^des = ξ − ξ̇/ω` (exactly the waypoint on rest and exponential phases).
    pub r_vrp_w: Vector3<f64>,
    pub support: Support,
    pub left: FootRef,
    pub right: FootRef,
    /// Base-orientation reference: yaw halfway between the two feet (docs/walking.md
    /// "Turning"; the paper keeps it fixed). `base.yaw` is relative to world x.
    pub base: BaseRef,
    /// Index into [`Plan::phases`].
    pub phase_index: usize,
    pub phase_kind: PhaseKind,
    /// 0 before the first lift-off; i (1-based) from the lift-off of footstep i until the next
    /// lift-off (so during the swing of footstep i and the double support after it).
    pub step: usize,
    /// `t >= duration()`: standing at rest on the final VRP.
    pub finished: bool,
}

/// Desired base yaw about world z with its rate and acceleration: the mean of the two feet
/// yaws (wrap-aware), so constant in double support and following half the swing foot's
/// quintic yaw in single support (C² across touch-down and lift-off: the swing yaw has zero
/// rate and acceleration there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseRef {
    pub yaw: f64,
    pub rot_w: Matrix3<f64>,
    pub omega_w: Vector3<f64>,
    pub alpha_w: Vector3<f64>,
}

impl BaseRef {
    /// The base reference halfway between two foot references.
    pub fn between(a: &FootRef, b: &FootRef) -> Self {
        let d = crate::geom::wrap_angle(b.yaw - a.yaw);
        let yaw = a.yaw + 0.5 * d;
        BaseRef {
            yaw,
            rot_w: rot_z(yaw),
            omega_w: 0.5 * (a.omega_w + b.omega_w),
            alpha_w: 0.5 * (a.alpha_w + b.alpha_w),
        }
    }
}

impl PlanSample {
    /// The reference of foot `side`.
    pub fn foot(&self, side: Side) -> &FootRef {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

/// A planned walk in fixed-capacity storage.
#[derive(Clone, Debug)]
pub struct Plan {
    omega: f64,
    n_steps: usize,
    footsteps: [Footstep; MAX_STEPS],
    swings: [SwingTrajectory; MAX_STEPS],
    /// Feet placements after step i (index 0: initial feet).
    placed: [InitialFeet; MAX_STEPS + 1],
    n_waypoints: usize,
    waypoints: [Waypoint; MAX_WAYPOINTS],
    xi_eos: [Vector3<f64>; MAX_WAYPOINTS],
    n_phases: usize,
    phases: [DcmPhase; MAX_PHASES],
    r_vrp0_w: Vector3<f64>,
    r_vrp_final_w: Vector3<f64>,
    t_end: f64,
    /// Where the CoM of [`Plan::com_at`] starts: (time, CoM): (0, the initial CoM) for a plan of
    /// a walk, (the swap time, the old plan's CoM there) for a re-plan.
    com_start: (f64, Vector3<f64>),
}

fn check_footstep(index: usize, f: &Footstep) -> Result<(), PlanError> {
    if !f.r_sole_w.iter().all(|v| v.is_finite()) {
        return Err(PlanError::NonFiniteFootstep {
            index,
            field: "r_sole_w",
        });
    }
    if !f.yaw.is_finite() {
        return Err(PlanError::NonFiniteFootstep {
            index,
            field: "yaw",
        });
    }
    Ok(())
}

/// Both initial feet and the initial CoM finite.
fn check_start(initial: &InitialFeet, r_com0_w: &Vector3<f64>) -> Result<(), PlanError> {
    check_footstep(0, &initial.left)?;
    check_footstep(0, &initial.right)?;
    if !r_com0_w.iter().all(|v| v.is_finite()) {
        return Err(PlanError::BadParam {
            field: "r_com0_w",
            value: f64::NAN,
            why: "must be finite",
        });
    }
    Ok(())
}

/// [`Plan::with_timing`]'s input checks, in order: the parameters, the footstep count and the
/// timing's length, every foot and the initial CoM finite, sides alternating.
fn check_inputs(
    params: &PlanParams,
    initial: &InitialFeet,
    footsteps: &[Footstep],
    timing: &[StepTiming],
    r_com0_w: &Vector3<f64>,
) -> Result<(), PlanError> {
    params.check()?;
    let n = footsteps.len();
    if n == 0 {
        return Err(PlanError::NoSteps);
    }
    if n > MAX_STEPS {
        return Err(PlanError::TooManySteps {
            count: n,
            max: MAX_STEPS,
        });
    }
    if timing.len() != n {
        return Err(PlanError::BadParam {
            field: "timing",
            value: timing.len() as f64,
            why: "must have one entry per footstep",
        });
    }
    check_start(initial, r_com0_w)?;
    for (i, f) in footsteps.iter().enumerate() {
        check_footstep(i, f)?;
        if i > 0 && footsteps[i - 1].side == f.side {
            return Err(PlanError::SameSideTwice { index: i });
        }
    }
    Ok(())
}

/// Where a stance's VRP goes: z̄ above its sole frame + the constant CoM offset `r_com0 −
/// (feet midpoint + z̄ ẑ)` (§10) + the heel/toe shift + the stance's CoM height offset. The sole
/// frame, not the sole-rectangle centre 9 mm ahead (method.md §10; the constant CoM offset,
/// −12 mm in x for HOAP-2, dominates that difference anyway).
struct VrpPlacement {
    z_up: Vector3<f64>,
    /// `r_com0 − (feet midpoint + z̄ ẑ)` at the first stance, whose heading is `heading0`.
    offset: Vector3<f64>,
    heading0: f64,
}

/// The heading of a stance (rad): the circular mean of its feet's yaws (the yaw itself, bit
/// for bit, when both are equal).
pub(crate) fn stance_heading(feet: &InitialFeet) -> f64 {
    let (l, r) = (feet.left.yaw, feet.right.yaw);
    if l == r {
        return l;
    }
    (l.sin() + r.sin()).atan2(l.cos() + r.cos())
}

/// `v` turned about z by `yaw` (unchanged, bit for bit, at 0: every straight walk).
pub(crate) fn turned(yaw: f64, v: Vector3<f64>) -> Vector3<f64> {
    if yaw == 0.0 {
        v
    } else {
        rot_z(yaw) * v
    }
}

impl VrpPlacement {
    /// Fails when the offset's vertical part exceeds 5 mm ([`PlanError::ComHeightMismatch`]).
    fn new(
        params: &PlanParams,
        initial: &InitialFeet,
        r_com0_w: &Vector3<f64>,
    ) -> Result<Self, PlanError> {
        let z_up = Vector3::new(0.0, 0.0, params.z_bar);
        let offset = r_com0_w - (initial.midpoint_w() + z_up);
        if offset.z.abs() > 0.005 {
            return Err(PlanError::ComHeightMismatch { dz: offset.z });
        }
        let heading0 = stance_heading(initial);
        Ok(VrpPlacement {
            z_up,
            offset,
            heading0,
        })
    }

    /// The constant offset for a robot heading `yaw`: the CoM's offset from its feet is the
    /// body's, so it turns with the robot (a turn in place would otherwise carry the first
    /// stance's forward offset sideways across the turned soles).
    fn offset_at(&self, yaw: f64) -> Vector3<f64> {
        turned(yaw - self.heading0, self.offset)
    }

    /// The VRP of stance `f` shifted by `local_x` along its sole and `inward` toward the other
    /// foot, raised by `dz` ([`StepTiming::com_dz`]); the offset turned to the sole's yaw.
    fn at(&self, f: &Footstep, local_x: f64, inward: f64, dz: f64) -> Vector3<f64> {
        let rot = rot_z(f.yaw);
        let shift = rot * Vector3::new(local_x, -f.side.sign() * inward, dz);
        f.r_sole_w + self.z_up + self.offset_at(f.yaw) + shift
    }
}

/// One step's stance as [`Plan::push_stance_waypoints`] needs it: the stance foot and its CoM
/// height offset, the step period, the blends after its start and before its end, the single
/// support between them (s).
struct StanceSegment {
    stance: Footstep,
    dz: f64,
    t_step: f64,
    after: f64,
    before: f64,
    t_ss: f64,
}

impl Plan {
    /// Plans the walk (setup; allocates nothing on the heap).
    ///
    /// - `initial`: both sole frames at t = 0 on the ground; `footsteps[0]` is the first swing
    ///   foot's landing, sides must alternate; the last two footsteps form the end stance.
    /// - `r_com0_w`: initial CoM. VRP waypoints are `z̄` above the stance sole frame plus the
    ///   constant offset `r_com0 − (feet midpoint + z̄ ẑ)` (§10), so the first waypoint is
    ///   exactly `r_com0`. The offset is 3-D; its vertical part must be ≤ 5 mm (else the
    ///   caller's `z̄` and `r_com0` disagree: [`PlanError::ComHeightMismatch`]).
    pub fn new(
        params: &PlanParams,
        initial: &InitialFeet,
        footsteps: &[Footstep],
        r_com0_w: &Vector3<f64>,
    ) -> Result<Plan, PlanError> {
        let uniform = StepTiming::uniform(params);
        let timing = [uniform; MAX_STEPS];
        let k = footsteps.len().min(MAX_STEPS);
        Self::with_timing(params, initial, footsteps, &timing[..k], r_com0_w)
    }

    /// [`Plan::new`] with a timing per footstep (`timing[i]` for `footsteps[i]`, same length):
    /// step i's VRP segment lasts `t_step`; the double support before its swing lasts `t_ds`
    /// (the blend from the previous segment, `α_DS t_ds` before and `(1 − α_DS) t_ds` after
    /// the transition); the last step's `t_ds` also sets the `α_DS t_ds` before the last blend.
    /// `timing[i].com_dz` raises (or lowers) the VRP of the stance on `footsteps[i]` (the next
    /// step's segment; the final rest for the last footstep); the first stance has 0.
    /// `params.t_step`, `t_ds`, `swing` are not used (only through [`Plan::new`]).
    pub fn with_timing(
        params: &PlanParams,
        initial: &InitialFeet,
        footsteps: &[Footstep],
        timing: &[StepTiming],
        r_com0_w: &Vector3<f64>,
    ) -> Result<Plan, PlanError> {
        check_inputs(params, initial, footsteps, timing, r_com0_w)?;
        let vrp = VrpPlacement::new(params, initial, r_com0_w)?;
        for (i, st) in timing.iter().enumerate() {
            st.check(i)?;
        }
        let mut plan = Plan::empty(params, initial, footsteps.len(), r_com0_w);
        let t_s1 = plan.place_steps(params, initial, footsteps, timing, &vrp)?;
        let n = footsteps.len();
        let z_final = Vector3::new(0.0, 0.0, params.z_bar + timing[n - 1].com_dz);
        let final_offset = vrp.offset_at(stance_heading(&plan.placed[n]));
        plan.r_vrp_final_w = plan.placed[n].midpoint_w() + z_final + final_offset;
        let nw = plan.n_waypoints;
        recursion(
            &plan.waypoints[..nw],
            &plan.r_vrp_final_w,
            plan.omega,
            &mut plan.xi_eos[..nw],
        );
        plan.build_phases(params, t_s1)?;
        Ok(plan)
    }

    /// A plan of `n` footsteps with nothing placed yet (every array at a neutral value).
    fn empty(
        params: &PlanParams,
        initial: &InitialFeet,
        n: usize,
        r_com0_w: &Vector3<f64>,
    ) -> Plan {
        Plan {
            omega: params.omega(),
            n_steps: n,
            footsteps: [initial.left; MAX_STEPS],
            swings: [SwingTrajectory {
                from: initial.left,
                to: initial.left,
                t_lift: 0.0,
                t_touch: 0.0,
                profile: params.swing,
                retarget: None,
                toe: None,
            }; MAX_STEPS],
            placed: [*initial; MAX_STEPS + 1],
            n_waypoints: 0,
            waypoints: [Waypoint::default(); MAX_WAYPOINTS],
            xi_eos: [Vector3::zeros(); MAX_WAYPOINTS],
            n_phases: 0,
            phases: [DcmPhase::default(); MAX_PHASES],
            r_vrp0_w: *r_com0_w,
            r_vrp_final_w: Vector3::zeros(),
            t_end: 0.0,
            com_start: (0.0, *r_com0_w),
        }
    }

    /// The step timeline: per footstep its swing, the feet placed after it and the VRP
    /// segment(s) of its stance. Step i starts at t_s,i; returns t_s,1 (the first blend ends
    /// (1 − α) t_ds after it).
    fn place_steps(
        &mut self,
        params: &PlanParams,
        initial: &InitialFeet,
        footsteps: &[Footstep],
        timing: &[StepTiming],
        vrp: &VrpPlacement,
    ) -> Result<f64, PlanError> {
        let alpha = params.alpha_ds;
        let after_of = |i: usize| timing.get(i).map_or(0.0, |s| (1.0 - alpha) * s.t_ds);
        let before_of = |i: usize| {
            let next = timing.get(i + 1).or(timing.get(i));
            next.map_or(0.0, |s| alpha * s.t_ds)
        };
        let t_s1 = params.t_rest0 + params.t_blend_first - after_of(0);
        let stance0 = *initial.foot(footsteps[0].side.other());
        let mut placed = *initial;
        let mut t_start = t_s1;
        for (i, f) in footsteps.iter().enumerate() {
            self.footsteps[i] = *f;
            let st = timing[i];
            let (after, before) = (after_of(i), before_of(i));
            let t_ss = st.t_step - after - before;
            if t_ss <= 0.0 || params.heel_to_toe.is_some_and(|ht| ht.blend >= t_ss) {
                return Err(PlanError::TimingDoesNotFit { index: i, t_ss });
            }
            let (from, t_lift, t_touch) = (
                *placed.foot(f.side),
                t_start + after,
                t_start + st.t_step - before,
            );
            let stance = placed.foot(f.side.other());
            self.swings[i] = SwingTrajectory {
                from,
                to: *f,
                t_lift,
                t_touch,
                profile: st.swing,
                retarget: None,
                toe: params
                    .toe_off
                    .and_then(|p| p.for_swing(&from, stance, t_lift, t_touch)),
            };
            match f.side {
                Side::Left => placed.left = *f,
                Side::Right => placed.right = *f,
            }
            self.placed[i + 1] = placed;
            // The VRP segment(s) of step i: support on the foot that does not swing.
            let (stance, dz) = if i == 0 {
                (stance0, 0.0)
            } else {
                (footsteps[i - 1], timing[i - 1].com_dz)
            };
            let segment = StanceSegment {
                stance,
                dz,
                t_step: st.t_step,
                after,
                before,
                t_ss,
            };
            self.push_stance_waypoints(params.heel_to_toe, vrp, &segment);
            t_start += st.t_step;
        }
        Ok(t_s1)
    }

    /// The VRP waypoint(s) of one stance: one at its sole frame, or heel then toe with the
    /// transition in the middle of the single support.
    fn push_stance_waypoints(
        &mut self,
        heel_to_toe: Option<HeelToe>,
        vrp: &VrpPlacement,
        s: &StanceSegment,
    ) {
        let k = self.n_waypoints;
        match heel_to_toe {
            None => {
                self.waypoints[k] = Waypoint {
                    r_vrp_w: vrp.at(&s.stance, 0.0, 0.0, s.dz),
                    duration: s.t_step,
                    blend_after_start: s.after,
                    blend_before_end: s.before,
                };
                self.n_waypoints += 1;
            }
            Some(ht) => {
                let half = 0.5 * ht.blend;
                self.waypoints[k] = Waypoint {
                    r_vrp_w: vrp.at(&s.stance, ht.heel_x, ht.inward, s.dz),
                    duration: s.after + 0.5 * s.t_ss,
                    blend_after_start: s.after,
                    blend_before_end: half,
                };
                self.waypoints[k + 1] = Waypoint {
                    r_vrp_w: vrp.at(&s.stance, ht.toe_x, ht.inward, s.dz),
                    duration: s.before + 0.5 * s.t_ss,
                    blend_after_start: half,
                    blend_before_end: s.before,
                };
                self.n_waypoints += 2;
            }
        }
    }

    /// The DCM phases from the waypoints and their end-of-segment DCMs: rest on the initial
    /// CoM, per waypoint a blend into it and its exponential, the last blend, the final rest.
    fn build_phases(&mut self, params: &PlanParams, t_s1: f64) -> Result<(), PlanError> {
        let omega = self.omega;
        let mut phases = [DcmPhase::default(); MAX_PHASES];
        let mut np = 0;
        let mut push = |t_start: f64, t_end: f64, segment: DcmSegment| {
            phases[np] = DcmPhase {
                t_start,
                t_end,
                segment,
            };
            np += 1;
        };
        let r_com0_w = self.r_vrp0_w;
        push(0.0, params.t_rest0, DcmSegment::Rest { r_vrp_w: r_com0_w });
        let mut t_seg = t_s1;
        let mut blend_start = params.t_rest0;
        let mut blend_from = [r_com0_w, Vector3::zeros(), Vector3::zeros()];
        for (j, (w, xi_eos)) in self.waypoints().iter().zip(self.xi_eos()).enumerate() {
            let t_eos = t_seg + w.duration;
            // Blend into segment j, ending `blend_after_start` after its start.
            let t_in = t_seg + w.blend_after_start;
            let to = exp_state(&w.r_vrp_w, xi_eos, omega, t_eos - t_in);
            push(
                blend_start,
                t_in,
                DcmSegment::Blend {
                    q: Quintic3::new(&blend_from, &to, t_in - blend_start),
                },
            );
            let t_out = t_eos - w.blend_before_end;
            let length = t_out - t_in;
            if length < -1e-12 {
                return Err(PlanError::BlendsOverlap { index: j, length });
            }
            if length > 0.0 {
                push(
                    t_in,
                    t_out,
                    DcmSegment::Exp {
                        r_vrp_w: w.r_vrp_w,
                        xi_eos_w: *xi_eos,
                        t_eos,
                    },
                );
            }
            blend_start = t_out;
            blend_from = exp_state(&w.r_vrp_w, xi_eos, omega, t_eos - t_out);
            t_seg = t_eos;
        }
        // Last blend to rest on the final VRP.
        let t_end = blend_start + params.t_blend_last;
        let rest_final = [self.r_vrp_final_w, Vector3::zeros(), Vector3::zeros()];
        push(
            blend_start,
            t_end,
            DcmSegment::Blend {
                q: Quintic3::new(&blend_from, &rest_final, params.t_blend_last),
            },
        );
        push(
            t_end,
            f64::INFINITY,
            DcmSegment::Rest {
                r_vrp_w: self.r_vrp_final_w,
            },
        );
        self.phases = phases;
        self.n_phases = np;
        self.t_end = t_end;
        Ok(())
    }

    /// Samples the plan at time t (s since the start of the walk). Tick path: no allocation,
    /// no panic. Defined for every t: t < 0 and −∞ give the t = 0 sample (standing on the
    /// initial CoM); t ≥ `duration()` and +∞ give the final rest (`finished`); NaN gives the
    /// t = 0 sample with `time_valid = false`.
    pub fn sample(&self, t: f64) -> PlanSample {
        let time_valid = !t.is_nan();
        let t = if time_valid { t.max(0.0) } else { 0.0 };
        let phases = self.phases();
        let idx = phases.partition_point(|p| p.t_start <= t).saturating_sub(1);
        let (segment, t_start) = match phases.get(idx) {
            Some(p) => (p.segment, p.t_start),
            None => (
                DcmSegment::Rest {
                    r_vrp_w: self.r_vrp0_w,
                },
                0.0,
            ),
        };
        let [xi_w, xi_dot_w, xi_ddot_w] = segment.state(self.omega, t_start, t);
        let r_vrp_w = match segment {
            DcmSegment::Rest { r_vrp_w } | DcmSegment::Exp { r_vrp_w, .. } => r_vrp_w,
            DcmSegment::Blend { .. } => vrp_from_dcm(&xi_w, &xi_dot_w, self.omega),
        };

        // Feet: the last step lifted at or before t.
        let swings = self.swings.get(..self.n_steps).unwrap_or(&[]);
        let step = swings.partition_point(|s| s.t_lift <= t);
        let swing = step.checked_sub(1).and_then(|i| swings.get(i));
        let (support, left, right) = match swing {
            Some(s) if t < s.t_touch => {
                let stance = self
                    .placed
                    .get(step.saturating_sub(1))
                    .copied()
                    .unwrap_or(self.placed[0]);
                let moving = s.eval(t);
                match s.to.side {
                    Side::Left => (Support::Right, moving, FootRef::standing(&stance.right)),
                    Side::Right => (Support::Left, FootRef::standing(&stance.left), moving),
                }
            }
            _ => {
                let p = self.placed.get(step).copied().unwrap_or(self.placed[0]);
                (
                    Support::Both,
                    FootRef::standing(&p.left),
                    FootRef::standing(&p.right),
                )
            }
        };
        PlanSample {
            t,
            time_valid,
            xi_w,
            xi_dot_w,
            xi_ddot_w,
            r_vrp_w,
            support,
            left,
            right,
            base: BaseRef::between(&right, &left),
            phase_index: idx,
            phase_kind: segment.kind(),
            step,
            finished: t >= self.t_end,
        }
    }

    /// Time at which the DCM comes to rest on the final VRP (s).
    pub fn duration(&self) -> f64 {
        self.t_end
    }

    /// Number of footsteps.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// The footsteps, in order.
    pub fn footsteps(&self) -> &[Footstep] {
        self.footsteps.get(..self.n_steps).unwrap_or(&[])
    }

    /// The swing of each footstep (lift-off/touch-down times and poses), in order.
    pub fn swings(&self) -> &[SwingTrajectory] {
        self.swings.get(..self.n_steps).unwrap_or(&[])
    }

    /// The VRP segments of the walk (one per step, two with heel-to-toe).
    pub fn waypoints(&self) -> &[Waypoint] {
        self.waypoints.get(..self.n_waypoints).unwrap_or(&[])
    }

    /// End-of-segment DCM of each waypoint from the backward recursion.
    pub fn xi_eos(&self) -> &[Vector3<f64>] {
        self.xi_eos.get(..self.n_waypoints).unwrap_or(&[])
    }

    /// The DCM phases, sorted by time; the last one is the final rest (t_end = ∞).
    pub fn phases(&self) -> &[DcmPhase] {
        self.phases.get(..self.n_phases).unwrap_or(&[])
    }

    /// Initial VRP = initial CoM.
    pub fn initial_vrp(&self) -> Vector3<f64> {
        self.r_vrp0_w
    }

    /// Final VRP = final DCM (the robot ends at rest).
    pub fn final_dcm(&self) -> Vector3<f64> {
        self.r_vrp_final_w
    }

    /// `ω_X` (rad/s).
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Where [`Plan::com_at`] starts: (time [s], CoM [m, world]).
    pub fn com_start(&self) -> (f64, Vector3<f64>) {
        self.com_start
    }

    /// The CoM of the linear inverted pendulum that follows this plan's desired DCM,
    /// `ẋ = ω (ξ − x)` (method.md (4)–(5)), from [`Plan::com_start`], at time `t` (the start
    /// value before it): closed form per DCM phase ([`DcmSegment::com_at`]), one pass over the
    /// phases up to `t` (≤ [`MAX_PHASES`]; tick-safe). The planner's model of the CoM for its
    /// reach check (`plan::reach::leg_extension`); the controller tracks the DCM, not this.
    pub fn com_at(&self, t: f64) -> Vector3<f64> {
        let (mut t0, mut x) = self.com_start;
        for p in self.phases() {
            if t <= t0 {
                break;
            }
            if p.t_end <= t0 {
                continue;
            }
            let t1 = t.min(p.t_end);
            x = p.segment.com_at(self.omega, p.t_start, (t0, &x), t1);
            t0 = t1;
        }
        x
    }
}
