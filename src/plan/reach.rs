//! What the legs can reach: the robot's leg geometry from its kinematics ([`LegReach`], setup)
//! and the hip-to-ankle distance along a plan ([`leg_extension`], tick-safe: a fixed number of
//! samples per DCM phase, the CoM in closed form). The load-time check of a walk
//! (`ResolvedWalk::plan`) and of a step command's re-planned walk (`plan::replan`) are this one
//! function.
use nalgebra::Vector3;

use super::footsteps::Side;
use super::swing::rot_z;
use super::Plan;
use crate::contact::SoleRect;
use crate::model::{FrameId, Model, ModelError};
use crate::rbd::{frame_placement, kinematics, Data, RobotState};
use crate::robot::Feet;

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
    /// Hip-pitch joints' midpoint minus the CoM in the initial posture (world axes at base yaw
    /// 0: a walk's frame starts at yaw 0, m).
    pub hip_from_com: Vector3<f64>,
    /// Sole rectangle of both feet in their sole frames (the description's `[[contacts]]`).
    pub sole: SoleRect,
}

impl LegReach {
    /// From `model` at `state0` (standing on both feet, base yaw ≈ 0): the leg length by
    /// kinematics at the straight leg, the hip placement at `state0`; the feet's frames and
    /// sole from the robot spec. The legs' hip pitch, knee and ankle pitch are found by
    /// structure ([`leg_pitch_joints`]), for any robot.
    pub fn from_model<const NJ: usize, const NV: usize>(
        model: &Model<NJ>,
        feet: &Feet,
        state0: &RobotState<NJ>,
    ) -> Result<Self, ModelError> {
        let [r_sole, l_sole] = feet.frames;
        let sole = &feet.contact.sole;
        let mut data = Data::<NJ, NV>::new(model);
        kinematics(model, &mut data, state0);
        let [hip_r, knee_r, ankle_r] = leg_pitch_joints(model, &data, r_sole)?;
        let hip_l = leg_pitch_joints(model, &data, l_sole)?[0];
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

/// Hip pitch, knee and ankle pitch of the leg ending at frame `sole`: the first three joints of
/// the base → sole chain whose axis is lateral (`|axis_w.y| > 0.9` in `data`'s posture, base
/// yaw ≈ 0). HOAP-2: r_hip_pitch, r_knee, r_ankle_pitch (after hip yaw and roll); G1 and Talos
/// alike.
pub fn leg_pitch_joints<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    sole: FrameId,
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
            "hip pitch / knee / ankle pitch of the leg to frame #{} (fewer than three \
             lateral-axis joints in the chain)",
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

/// Intervals of [`leg_extension`] per DCM phase (its ends and the points between, equally
/// spaced): the extensions peak at the ends of the phases (lift-off, touch-down), inside the
/// short double-support blends, and in a single support once (refined by one more sample).
pub const REACH_SAMPLES_PER_PHASE: usize = 16;

/// Leg extension along `plan` from its CoM start ([`Plan::com_start`]) to its end: the CoM is
/// the pendulum following the desired DCM ([`Plan::com_at`], closed form); the hips sit at the
/// CoM + the initial hip offset, turned with the base yaw reference, ±`hip_half_width` across;
/// each ankle `ankle_height` along its foot reference's sole z axis (stance or swing; pitched by
/// a toe-off). Per phase
/// [`REACH_SAMPLES_PER_PHASE`] + 1 samples, and one more at the vertex of the parabola through
/// the largest interior sample and its neighbours: bounded by construction (≤ 18 ×
/// `MAX_PHASES` plan samples), no allocation (a step command's re-plan is checked with it in
/// the tick).
pub fn leg_extension(plan: &Plan, reach: &LegReach) -> LegExtension {
    let (mut t0, mut x0) = plan.com_start();
    let t_end = plan.duration();
    let mut worst = LegExtension {
        ratio: 0.0,
        t: t0,
        step: 0,
        side: Side::Left,
    };
    let omega = plan.omega();
    const N: usize = REACH_SAMPLES_PER_PHASE;
    for p in plan.phases() {
        if p.t_end <= t0 {
            continue;
        }
        if t0 >= t_end {
            break;
        }
        let b = p.t_end.min(t_end);
        let h = (b - t0) / N as f64;
        let at = |t: f64| {
            let com = p.segment.com_at(omega, p.t_start, (t0, &x0), t);
            extension_at(plan, reach, t, &com)
        };
        let mut f = [0.0; N + 1];
        let mut best = 0;
        for k in 0..=N {
            let e = at(t0 + h * k as f64);
            f[k] = e.ratio;
            if e.ratio > worst.ratio {
                worst = e;
            }
            if f[k] > f[best] {
                best = k;
            }
        }
        if (1..N).contains(&best) {
            // The parabola through the largest sample and its neighbours peaks at t0 + h (k + δ).
            let (fm, fc, fp) = (f[best - 1], f[best], f[best + 1]);
            let curv = fm - 2.0 * fc + fp;
            if curv < 0.0 {
                let delta = (0.5 * (fm - fp) / curv).clamp(-1.0, 1.0);
                let e = at(t0 + h * (best as f64 + delta));
                if e.ratio > worst.ratio {
                    worst = e;
                }
            }
        }
        x0 = p.segment.com_at(omega, p.t_start, (t0, &x0), b);
        t0 = b;
    }
    worst
}

/// The larger of both legs' extensions at `t` with the CoM at `com`.
fn extension_at(plan: &Plan, reach: &LegReach, t: f64, com: &Vector3<f64>) -> LegExtension {
    let s = plan.sample(t);
    let rot = rot_z(s.base.yaw);
    let hips = com + rot * reach.hip_from_com;
    let mut out = LegExtension {
        ratio: f64::NEG_INFINITY,
        t,
        step: s.step,
        side: Side::Left,
    };
    for (side, foot) in [(Side::Left, &s.left), (Side::Right, &s.right)] {
        let hip = hips + rot * Vector3::new(0.0, side.sign() * reach.hip_half_width, 0.0);
        // The sole's z axis: a toe-off's pitched sole has its ankle higher and further forward.
        let ankle = foot.r_w + foot.rot_w * Vector3::new(0.0, 0.0, reach.ankle_height);
        let ratio = (hip - ankle).norm() / reach.leg_length;
        if ratio > out.ratio {
            out.ratio = ratio;
            out.side = side;
        }
    }
    out
}
