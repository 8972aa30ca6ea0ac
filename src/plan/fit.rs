//! The step timing fitted to the joint speed limits at plan time (setup; docs/limits.md "At
//! plan time", `control.gains.fit_timing`): the plan's joint motion ([`plan_joint_use`]); every
//! footstep whose swing (and the double support after it) needs more than
//! [`FIT_SPEED_RATIO`] of a joint's speed limit gets its single support stretched by that
//! excess — speeds along a time-stretched path scale as its inverse; the CoM's motion across a
//! step transition does not, hence the passes — rounded up to 10 ms, and the walk is planned
//! again, at most [`FIT_PASSES`] times or until a pass no longer lowers the largest ratio.
//! Footsteps, double supports and swing heights stay as given; a preset's VRP gets the
//! heel-to-toe shift first ([`shape_vrp`]). Positions come before the
//! speed margin: a stretch that takes a joint beyond a position limit is scaled back
//! ([`fit_walk_timing`]). A plan that still needs more than a joint's speed limit (ratio 1), or
//! that takes a joint beyond a position limit (gaits and footstep lists: the presets'
//! positions are reported, as their reach is not checked), is an error naming the footstep and the joint ([`WalkError::JointSpeed`],
//! [`WalkError::JointPosition`]), as the reach check names a footstep; between the margin and 1
//! the tick has the smaller reserve (the fit's report says how much).
use super::joint_use::{plan_joint_use, JointUseError, PlanJointUse};
use super::walk_config::{ResolvedWalk, WalkError};
use super::{HeelToe, Plan, StepTiming};
use crate::geom::to_na;
use crate::model::{FrameId, Model};
use crate::rbd::{com, kinematics, Data, RobotState};
use crate::robot::{JointLimits, RobotSpec};
use nalgebra::Vector3;

/// The planned joint speed the fit aims at, as a fraction of each joint's limit (the rest is
/// the tick's, for feedback and disturbances).
pub const FIT_SPEED_RATIO: f64 = 0.85;

/// Most re-plans of the fit (each stretches the footsteps still too fast).
pub const FIT_PASSES: usize = 4;

/// The single support is stretched in steps of this [s].
pub const FIT_ROUND_S: f64 = 0.01;

/// A plan fitted to the joint speeds.
#[derive(Debug)]
pub struct TimingFit<const NJ: usize> {
    /// What still does not fit (a speed beyond its limit, a position beyond its range), when
    /// the fit does not refuse it ([`FitRobot::refuse`] off): the error it would be.
    pub beyond: Option<WalkError>,
    pub plan: Plan,
    /// The fitted plan's joint motion against the limits.
    pub joint_use: PlanJointUse<NJ>,
    /// The largest speed ratio of the walk as given (pass 0).
    pub given_speed_ratio: f64,
    /// Footsteps (1-based) whose single support was stretched.
    pub stretched: Vec<usize>,
    /// Plans made (1 = the given timing fitted).
    pub passes: usize,
}

/// What the fit needs of the robot: its model, soles (right first), limits, and whether a plan
/// that still does not fit is refused (`control.gains.fit_refuse`) or only reported.
#[derive(Clone, Copy)]
pub struct FitRobot<'a, const NJ: usize> {
    pub model: &'a Model<NJ>,
    pub soles: [FrameId; 2],
    pub limits: &'a JointLimits<NJ>,
    pub refuse: bool,
    /// The VRP shift first ([`shape_vrp`], `control.gains.fit_vrp`).
    pub vrp: bool,
}

/// One plan of a walk, its joint use and the timing it was made with.
type Trial<const NJ: usize> = (Plan, PlanJointUse<NJ>, Vec<StepTiming>);

/// The plan of `walk` as its timing stands and its joint use (`None`: standing).
fn trial<const NJ: usize, const NV: usize>(
    robot: FitRobot<'_, NJ>,
    walk: &ResolvedWalk,
    state0: &RobotState<NJ>,
    r_com0_w: &Vector3<f64>,
) -> Result<Option<Trial<NJ>>, WalkError> {
    let Some(plan) = walk.plan(r_com0_w)? else {
        return Ok(None);
    };
    let u = plan_joint_use::<NJ, NV>(robot.model, robot.soles, &plan, state0, robot.limits)
        .map_err(|source| WalkError::JointUse {
            index: match source {
                JointUseError::NoPosture { step, .. } => step,
                JointUseError::LegJoints { .. } => 0,
            },
            source,
        })?;
    Ok(Some((plan, u, walk.timing.clone())))
}

fn speed_of<const NJ: usize>(t: &Trial<NJ>) -> f64 {
    t.1.worst_speed().1.ratio
}

fn positions_beyond<const NJ: usize>(t: &Trial<NJ>) -> bool {
    t.1.worst_position().1.ratio > 1.0
}

/// The heel-to-toe VRP shift of the fit ([`shape_vrp`]) as fractions of the stance sole
/// (`reach.sole`, in the sole frame): the heel waypoint [`FIT_HEEL_OF_LENGTH`] of the sole's
/// length behind the sole frame, the toe one [`FIT_TOE_OF_LENGTH`] ahead, both
/// [`FIT_INWARD_OF_WIDTH`] of its width inward (HOAP-2's 98 × 63 mm sole: −14.7 mm, +24.5 mm,
/// 5.0 mm; method.md §3's −15 mm / +25 mm along the sole, half its 10 mm inward); the blend is
/// [`HeelToe::default`]'s 0.2 s.
pub const FIT_HEEL_OF_LENGTH: f64 = 0.15;
/// See [`FIT_HEEL_OF_LENGTH`].
pub const FIT_TOE_OF_LENGTH: f64 = 0.25;
/// See [`FIT_HEEL_OF_LENGTH`]. Half the method's 10 mm on HOAP-2: 10 mm inward leaves the CoP
/// 10 mm less room toward the sole's inner edge, where a push toward the swing side needs it
/// (the 1 N·s lateral push in single support falls with 10 mm, walks with 5 mm and 0 mm; with
/// 0 mm mass × 0.9 needs 1.02 of an ankle roll's speed limit: docs/robustness.md).
pub const FIT_INWARD_OF_WIDTH: f64 = 0.08;

/// The fit's heel-to-toe shift for `walk`'s sole ([`FIT_HEEL_OF_LENGTH`]).
pub fn fit_heel_to_toe(walk: &ResolvedWalk) -> HeelToe {
    let sole = &walk.reach.sole;
    HeelToe {
        heel_x: -FIT_HEEL_OF_LENGTH * sole.length(),
        toe_x: FIT_TOE_OF_LENGTH * sole.length(),
        inward: FIT_INWARD_OF_WIDTH * sole.width(),
        ..HeelToe::default()
    }
}

/// The VRP of the fit ([`fit_walk_timing`]'s first act, with [`FitRobot::vrp`]): the paper's
/// presets (a gait or footstep list keeps its own `heel_to_toe`, default off) are planned with
/// a heel-to-toe shift ([`fit_heel_to_toe`]) when a plan with it can be made on the timing as
/// given (every single support longer than the shift's 0.2 s blend; else it stays as given). Why: the single supports the fit stretches, with the VRP on the sole
/// frame, let the CoM come nearly over the stance foot — the stance hip roll at its stop — and
/// far ahead of the trailing foot at lift-off — the trailing knee 18° from straight, 2.5 mm of
/// leg length, which a CoM 4 mm high (mass × 0.9) takes to the stop; the shift keeps the CoM
/// behind and inward and lowers the swing's speeds as well, so the single supports are
/// stretched less (docs/limits.md "At plan time"). Returns whether it shifted.
pub fn shape_vrp(walk: &mut ResolvedWalk, r_com0_w: &Vector3<f64>) -> bool {
    if walk.preset.is_none() || walk.params.heel_to_toe.is_some() || walk.is_stand() {
        return false;
    }
    walk.params.heel_to_toe = Some(fit_heel_to_toe(walk));
    if walk.plan(r_com0_w).is_ok() {
        return true;
    }
    walk.params.heel_to_toe = None;
    false
}

/// Fits `walk`'s timing (see the module doc) for the robot standing in `state0` with its CoM at
/// `r_com0_w` at plan time 0; `walk.timing` holds the fitted timing. A stretched plan that is
/// out of reach or no slower than the one before ends the passes. When the stretch takes a
/// joint beyond a position limit the walk as given stays inside (a longer single support swings
/// the CoM further over the stance foot), the stretch is scaled back by bisection to the
/// largest that keeps every position inside, and the speeds then need only fit their limits
/// (ratio ≤ 1): positions before the speed margin. `None`: the walk stands.
pub fn fit_walk_timing<const NJ: usize, const NV: usize>(
    robot: FitRobot<'_, NJ>,
    walk: &mut ResolvedWalk,
    state0: &RobotState<NJ>,
    r_com0_w: &Vector3<f64>,
) -> Result<Option<TimingFit<NJ>>, WalkError> {
    if robot.vrp {
        shape_vrp(walk, r_com0_w);
    }
    let given_timing = walk.timing.clone();
    let Some(first) = trial::<NJ, NV>(robot, walk, state0, r_com0_w)? else {
        return Ok(None);
    };
    let (given, first_beyond) = (speed_of(&first), positions_beyond(&first));
    let mut passes = 1;
    let mut best = first.clone();
    while speed_of(&best) > FIT_SPEED_RATIO && passes <= FIT_PASSES {
        walk.timing = best.2.clone();
        stretch(walk, &best.1.step_speed);
        passes += 1;
        match trial::<NJ, NV>(robot, walk, state0, r_com0_w) {
            Ok(Some(t)) if speed_of(&t) < speed_of(&best) => best = t,
            _ => break,
        }
    }
    if positions_beyond(&best) && !first_beyond {
        let fitted = best.2.clone();
        let (mut lo, mut hi) = (0.0, 1.0);
        best = first;
        for _ in 0..FIT_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            walk.timing = blend(&given_timing, &fitted, mid);
            passes += 1;
            match trial::<NJ, NV>(robot, walk, state0, r_com0_w) {
                Ok(Some(t)) if !positions_beyond(&t) => (lo, best) = (mid, t),
                _ => hi = mid,
            }
        }
    }
    let (plan, joint_use, timing) = best;
    let stretched = (0..timing.len())
        .filter(|&k| given_timing.get(k) != timing.get(k))
        .map(|k| k + 1)
        .collect();
    walk.timing = timing;
    // Positions are checked as the reach is: for gaits and footstep lists, not the presets
    // (exactly the paper's walks: the paper's stairs already take a hip roll beyond its limit;
    // reported in `joint_use`, docs/limits.md).
    let positions = walk.max_leg_extension.is_some();
    let beyond = match check(&joint_use, robot.model, robot.limits, positions) {
        Err(e) if robot.refuse => return Err(e),
        r => r.err(),
    };
    Ok(Some(TimingFit {
        beyond,
        stretched,
        plan,
        joint_use,
        given_speed_ratio: given,
        passes,
    }))
}

/// Bisections of the stretch when it takes a joint beyond a position limit.
const FIT_BISECTIONS: usize = 6;

/// The timing `λ` of the way from `given` to `fitted` in single support, on the 10 ms grid.
fn blend(given: &[StepTiming], fitted: &[StepTiming], lambda: f64) -> Vec<StepTiming> {
    given
        .iter()
        .zip(fitted)
        .map(|(g, f)| {
            let (g_ss, f_ss) = (g.t_step - g.t_ds, f.t_step - f.t_ds);
            if f_ss <= g_ss {
                return *g;
            }
            let t_ss = on_grid(g_ss + lambda * (f_ss - g_ss)).max(g_ss);
            StepTiming {
                t_step: g.t_ds + t_ss,
                ..*g
            }
        })
        .collect()
}

/// `t` rounded up to [`FIT_ROUND_S`] (a value already on the grid stays: the 1e-9 absorbs
/// 0.4 / 0.01 = 40.000000000000004).
fn on_grid(t: f64) -> f64 {
    ((t / FIT_ROUND_S) - 1e-9).ceil() * FIT_ROUND_S
}

/// Stretches the single support of every footstep `k` (1-based: `step_speed[k]`) faster than
/// [`FIT_SPEED_RATIO`] by its excess, rounded up to [`FIT_ROUND_S`] (at least one such step).
fn stretch(walk: &mut ResolvedWalk, step_speed: &[(f64, usize)]) {
    for (k, t) in walk.timing.iter_mut().enumerate() {
        let r = step_speed.get(k + 1).map_or(0.0, |x| x.0);
        if r > FIT_SPEED_RATIO {
            let t_ss = t.t_step - t.t_ds;
            let t_ss_new = on_grid(t_ss * r / FIT_SPEED_RATIO);
            t.t_step = t.t_ds + t_ss_new.max(t_ss + FIT_ROUND_S);
        }
    }
}

/// The fitted plan's joint use against the limits: with `positions` every position inside its
/// limits (the first beyond in time is named), every speed at most its limit (the largest is
/// named).
fn check<const NJ: usize>(
    u: &PlanJointUse<NJ>,
    model: &Model<NJ>,
    lim: &JointLimits<NJ>,
    positions: bool,
) -> Result<(), WalkError> {
    let pos = (0..NJ)
        .filter(|&j| positions && u.position[j].ratio > 1.0)
        .min_by(|&a, &b| u.position[a].t.total_cmp(&u.position[b].t));
    if let Some(j) = pos {
        let p = u.position[j];
        return Err(WalkError::JointPosition {
            index: p.step.max(1),
            joint: model.joint_names[j].clone(),
            deg: p.value.to_degrees(),
            lo_deg: lim.lower[j].to_degrees(),
            hi_deg: lim.upper[j].to_degrees(),
            t: p.t,
        });
    }
    let (j, p) = u.worst_speed();
    if p.ratio > 1.0 {
        return Err(WalkError::JointSpeed {
            index: p.step.max(1),
            joint: model.joint_names[j].clone(),
            value: p.value.abs(),
            ratio: p.ratio,
            limit: lim.velocity[j],
            t: p.t,
        });
    }
    Ok(())
}

/// [`fit_walk_timing`] for a walk resolved in a crouch posture of the robot's description, its
/// soles on z = 0 (`walk.crouch`, as [`super::walk_config::resolve_nominal`] stands it): the
/// plan the daemon checks at load and `dcmwalk plan` prints with the fit on, so that the
/// plant's run length and swing windows follow it.
pub fn fit_nominal<const NJ: usize, const NV: usize>(
    spec: &RobotSpec<NJ>,
    walk: &mut ResolvedWalk,
    refuse: bool,
    vrp: bool,
) -> Result<Option<TimingFit<NJ>>, WalkError> {
    let theta = match &walk.crouch {
        Some(name) => *spec.crouch(name)?,
        None => *spec.default_crouch(),
    };
    let model = spec.model();
    let state0 = spec.standing::<NV>(&theta);
    let mut data = Data::<NJ, NV>::new(model);
    kinematics(model, &mut data, &state0);
    com(model, &mut data);
    let r_com0 = to_na(data.r_com_w);
    let robot = FitRobot {
        model,
        soles: spec.feet().frames,
        limits: spec.limits(),
        refuse,
        vrp,
    };
    fit_walk_timing::<NJ, NV>(robot, walk, &state0, &r_com0)
}
