//! [`WalkConfig::resolve`]: the walk, against the initial feet, into footsteps, per-step timing
//! and terrain ([`ResolvedWalk`]), each footstep checked by the step rules ([`super::check_step`])
//! and the plan along the reach ([`super::leg_extension`]).

use super::error::{field, step_err};
use super::rules::{check_step, StepCheck, STEP_Z_MIN};
use super::soles::swing_origins;
use super::{leg_extension, LegReach, Preset, WalkConfig, WalkError};
use crate::contact::SoleRect;
use crate::plan::footsteps::{
    flat, stairs, stairs_boxes, FlatParams, Footstep, InitialFeet, StairBox, StairsParams,
};
use crate::plan::swing::SwingProfile;
use crate::plan::{HeelToe, Plan, PlanParams, StepTiming, ToeOff, MAX_STEPS};
use nalgebra::Vector3;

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
    /// The crouch posture (of the robot's description) it was resolved in (set by
    /// [`resolve_nominal`]; `None` when resolved against a measured stance).
    pub crouch: Option<String>,
    /// That posture's right-leg hip pitch, knee and ankle pitch [deg] when the description has
    /// several postures (the plan JSON's `crouch_legs_deg`; `None` otherwise).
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
            let e = leg_extension(&plan, &reach);
            if e.ratio > max_ext {
                return Err(WalkError::OutOfReach {
                    index: e.step.max(1),
                    t: e.t,
                    side: e.side,
                    ratio: e.ratio,
                    leg_mm: reach.leg_length * 1e3,
                    max: max_ext,
                });
            }
        }
        Ok(Some(plan))
    }
}

/// A footstep with its optional per-step fields.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StepSpec {
    pub(super) f: Option<Footstep>,
    pub(super) t_step: Option<f64>,
    pub(super) t_ds: Option<f64>,
    pub(super) swing_height: Option<f64>,
    pub(super) edge_clearance: Option<f64>,
    pub(super) com_dz: Option<f64>,
}

/// The `[walk]` timing values of [`WalkConfig::resolve`], checked (defaults filled in).
#[derive(Clone, Copy, Debug)]
pub(super) struct StepDefaults {
    pub(super) t_step: f64,
    pub(super) t_ds: f64,
    pub(super) swing_height: f64,
    pub(super) edge_clearance: Option<f64>,
    /// `tread_com_drop`.
    pub(super) drop: f64,
}

impl StepDefaults {
    /// The plan parameters: the flat walk's with these timings (the last blend = `t_ds`).
    fn plan_params(&self, z_bar: f64, g: f64, heel_to_toe: bool) -> PlanParams {
        let mut params = PlanParams::flat(z_bar, g);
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
pub(super) struct Steps<'a> {
    pub(super) specs: &'a [StepSpec],
    pub(super) footsteps: &'a [Footstep],
    pub(super) froms: &'a [Footstep],
}

/// Paper flat defaults of the timing fields.
const T_STEP: f64 = 0.5;

const T_DS: f64 = 0.1;

const SWING_HEIGHT: f64 = 0.02;

/// Longest `[walk] rest_s` (s): an hour at rest before the first step.
pub const MAX_REST_S: f64 = 3600.0;

/// `rest_s` checked: finite, in `[0, MAX_REST_S]`.
pub(super) fn rest_s(r: f64) -> Result<f64, WalkError> {
    if (0.0..=MAX_REST_S).contains(&r) {
        Ok(r)
    } else {
        Err(field(
            "rest_s",
            format!("{r}: must be finite and in [0, {MAX_REST_S}] s"),
        ))
    }
}

pub(super) fn finite(name: &'static str, v: f64) -> Result<f64, WalkError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(field(name, format!("{v} is not finite")))
    }
}

impl WalkConfig {
    /// Resolves and validates the walk (setup). `initial`: the sole frames at the start;
    /// `z_bar`: CoM height above them and `g` gravity along −z (the plan's `ω_X`, the model's
    /// `Model::g`); `reach`: from the model.
    pub fn resolve(
        &self,
        initial: &InitialFeet,
        (z_bar, g): (f64, f64),
        reach: &LegReach,
    ) -> Result<ResolvedWalk, WalkError> {
        if let Some(p) = self.preset_to_resolve()? {
            return self.resolve_preset(p, initial, (z_bar, g), reach);
        }
        self.check_limits()?;
        let d = self.step_defaults()?;
        let mut params = d.plan_params(z_bar, g, self.heel_to_toe.unwrap_or(false));
        params.toe_off = self.toe_off.then(|| ToeOff::for_sole(&reach.sole));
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
            world_frame: self.footsteps.is_some(),
            reach: *reach,
            crouch: None,
            crouch_legs_deg: None,
            max_leg_extension: Some(self.limits.max_leg_extension),
        })
    }

    /// The preset to resolve: `preset` (nothing else may be given with it), or the paper's flat
    /// walk when neither a gait nor footsteps are (nor timing or terrain); `None` for a gait or a
    /// footstep list (not both).
    pub(super) fn preset_to_resolve(&self) -> Result<Option<Preset>, WalkError> {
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
                .chain(self.footsteps.is_some().then_some("footsteps"))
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
        if self.footsteps.as_ref().is_some_and(Vec::is_empty) {
            return Err(field(
                "footsteps",
                "an empty list: give at least one [[walk.footsteps]] entry, or leave the key \
                 out (no gait and no footsteps: the paper's flat walk)",
            ));
        }
        if self.footsteps.is_some() {
            if let Some(f) = gait.first() {
                return Err(field(
                    "footsteps",
                    format!("an explicit footstep list excludes the gait field walk.{f}"),
                ));
            }
        }
        if self.footsteps.is_none() && gait.is_empty() {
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
    pub(super) fn step_defaults(&self) -> Result<StepDefaults, WalkError> {
        let (t_step, t_ds, swing_height) = self.timing_defaults()?;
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

    /// `[walk]` `t_step`, `t_ds`, `swing_height` (or their defaults), each in its range, the
    /// error naming `walk.<key>` (a footstep's own value is checked with the footstep).
    fn timing_defaults(&self) -> Result<(f64, f64, f64), WalkError> {
        let t_step = finite("t_step", self.t_step.unwrap_or(T_STEP))?;
        let t_ds = finite("t_ds", self.t_ds.unwrap_or(T_DS))?;
        let swing_height = finite("swing_height", self.swing_height.unwrap_or(SWING_HEIGHT))?;
        if t_step <= 0.0 {
            return Err(field("t_step", format!("{t_step} s: must be > 0")));
        }
        if !(t_ds > 0.0 && t_ds < t_step) {
            return Err(field(
                "t_ds",
                format!("{t_ds} s: must be > 0 and shorter than t_step = {t_step} s"),
            ));
        }
        let max = self.limits.max_swing_height;
        if !(0.0..=max).contains(&swing_height) {
            return Err(field(
                "swing_height",
                format!("{swing_height} m: must be in [0, limits.max_swing_height = {max}] m"),
            ));
        }
        Ok((t_step, t_ds, swing_height))
    }

    /// The footsteps with their per-step fields: the gait's, or the list's (within capacity).
    pub(super) fn step_specs(
        &self,
        initial: &InitialFeet,
        sole: &SoleRect,
    ) -> Result<Vec<StepSpec>, WalkError> {
        let specs: Vec<StepSpec> = if self.footsteps.is_none() {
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
                if self.footsteps.is_none() {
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
    pub(super) fn step_timing(
        &self,
        s: &Steps,
        d: &StepDefaults,
    ) -> Result<Vec<StepTiming>, WalkError> {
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

    pub(super) fn resolve_preset(
        &self,
        p: Preset,
        initial: &InitialFeet,
        (z_bar, g): (f64, f64),
        reach: &LegReach,
    ) -> Result<ResolvedWalk, WalkError> {
        let (mut params, footsteps, terrain) = match p {
            Preset::PaperFlat => (
                PlanParams::flat(z_bar, g),
                flat(&FlatParams::paper(*initial))?,
                Vec::new(),
            ),
            Preset::PaperStairs => {
                let sp = StairsParams::paper(*initial, &reach.sole);
                (
                    PlanParams::stairs(z_bar, g),
                    stairs(&sp)?,
                    stairs_boxes(&sp)?,
                )
            }
            Preset::Stand => (PlanParams::flat(z_bar, g), Vec::new(), Vec::new()),
        };
        params.toe_off = self.toe_off.then(|| ToeOff::for_sole(&reach.sole));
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
            crouch: None,
            crouch_legs_deg: None,
            max_leg_extension: None,
        })
    }

    pub(super) fn check_limits(&self) -> Result<(), WalkError> {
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

    pub(super) fn list_footsteps(&self) -> Result<Vec<StepSpec>, WalkError> {
        let list = self.footstep_list();
        let mut out = Vec::with_capacity(list.len());
        for (i, s) in list.iter().enumerate() {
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
    pub(super) fn check_steps(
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
            check_step(&self.limits, reach, &mut placed, f, &step).map_err(|violation| {
                WalkError::Step {
                    index: i + 1,
                    violation,
                }
            })?;
        }
        Ok(())
    }
}
