//! The walk resolved for the robot standing in a crouch posture of its description, its soles on
//! z = 0 (the load-time check of a config, `dcmwalk plan`): which posture (`paper`, `deep`,
//! `auto`), the stance and `z̄` there.

use super::{Crouch, LegReach, ResolvedWalk, WalkConfig, WalkError};
use crate::plan::footsteps::InitialFeet;
use crate::plan::Plan;
use crate::rbd::{frame_placement, kinematics, Data};
use crate::robot::RobotSpec;

/// Resolves `walk` for the robot of `spec` standing in a crouch posture of its description
/// with its soles on z = 0 ([`Crouch`]: `paper` = its `default_gait` posture, `deep` = its
/// lowest one, `auto` = the first unless the walk has terrain or is out of reach in it): the
/// load-time check of a config, and what `dcmwalk plan` prints (with the posture, for the
/// plant). The controller resolves the same walk against the stance it measures at the
/// hand-over.
pub fn resolve_nominal<const NJ: usize, const NV: usize>(
    spec: &RobotSpec<NJ>,
    walk: &WalkConfig,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    let paper = spec.description().default_gait.as_str();
    let deep = deepest_posture::<NJ, NV>(spec);
    let posture = match walk.crouch.unwrap_or(Crouch::Auto) {
        Crouch::Paper => paper,
        Crouch::Deep => deep,
        Crouch::Auto => {
            let first = resolve_in_posture::<NJ, NV>(spec, walk, paper);
            match &first {
                Ok((r, _)) if r.terrain.is_empty() => return first,
                Ok(_) => deep,
                Err(e) if e.is_out_of_reach() => deep,
                Err(_) => return first,
            }
        }
    };
    resolve_in_posture::<NJ, NV>(spec, walk, posture)
}

/// The crouch posture whose base stands lowest above the soles (the most bent legs: the most
/// reach for the trailing leg; HOAP-2's `stairs`, −35/70/−35°, facts.md "Stairs": −35° completes
/// the paper's stairs, −30° falls going up).
pub(super) fn deepest_posture<const NJ: usize, const NV: usize>(spec: &RobotSpec<NJ>) -> &str {
    let mut best: Option<(&str, f64)> = None;
    for (name, theta) in spec.crouch_postures() {
        let h = spec.standing::<NV>(theta).r_base_w.z;
        if best.is_none_or(|(_, b)| h < b) {
            best = Some((name, h));
        }
    }
    best.map_or(spec.description().default_gait.as_str(), |(n, _)| n)
}

/// Resolves `walk` for the robot of `spec` standing with its soles on z = 0 in its crouch
/// posture `posture` ([`resolve_nominal`] picks it).
pub fn resolve_in_posture<const NJ: usize, const NV: usize>(
    spec: &RobotSpec<NJ>,
    walk: &WalkConfig,
    posture: &str,
) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    let model = spec.model();
    let theta = spec.crouch(posture)?;
    let state0 = spec.standing::<NV>(theta);
    let mut data = Data::<NJ, NV>::new(model);
    kinematics(model, &mut data, &state0);
    crate::rbd::com(model, &mut data);
    let [r_sole, l_sole] = spec.feet().frames;
    let p_r = crate::geom::to_na(frame_placement(model, &data, r_sole).0);
    let p_l = crate::geom::to_na(frame_placement(model, &data, l_sole).0);
    let r_com0_w = crate::geom::to_na(data.r_com_w);
    let initial = InitialFeet::new(p_l, p_r);
    let z_bar = crate::geom::z_bar(r_com0_w.z, [p_r.z, p_l.z]);
    let reach = LegReach::from_model::<NJ, NV>(model, spec.feet(), &state0)?;
    let mut resolved = walk.resolve(&initial, (z_bar, model.g()), &reach)?;
    resolved.crouch = Some(posture.to_string());
    resolved.crouch_legs_deg = legs_deg::<NJ, NV>(spec, posture, &state0);
    let plan = resolved.plan(&r_com0_w)?;
    Ok((resolved, plan))
}

/// The right leg's hip pitch, knee and ankle pitch angles [deg] of crouch posture `posture`, as
/// the description gives them, when the description has more than one posture (the plan JSON's
/// `crouch_legs_deg`, by which the harness picks among them; `crouch` names the posture).
pub(super) fn legs_deg<const NJ: usize, const NV: usize>(
    spec: &RobotSpec<NJ>,
    posture: &str,
    state0: &crate::rbd::RobotState<NJ>,
) -> Option<[f64; 3]> {
    let desc = spec.description();
    if desc.crouch.postures.len() < 2 {
        return None;
    }
    let model = spec.model();
    let mut data = Data::<NJ, NV>::new(model);
    kinematics(model, &mut data, state0);
    let joints = crate::plan::reach::leg_pitch_joints(model, &data, spec.feet().frames[0]).ok()?;
    let deg = desc.crouch_deg(posture).ok()?;
    Some(joints.map(|k| {
        let name = &model.joint_names[k];
        deg.iter()
            .find(|(n, _)| *n == name)
            .map_or(0.0, |(_, d)| *d)
    }))
}
