//! Foot wrenches without foot F/T (the G1 has none): from the joint torques the motors report
//! (`tau_est`), quasi-statically through each leg's Jacobian. The leg-joint rows of the
//! floating-base statics `g(q) = τ + Σ_c J_cᵀ w_c` (each foot's Jacobian has columns only on its
//! own leg) give, per foot, `J_legᵀ w = g_leg − τ_leg`: a 6×6 solve for the wrench `w = [f; m]`,
//! world-aligned, about the sole origin (the sensor block's convention). The base orientation
//! is the IMU's (only the gravity direction matters); the legs' accelerations are neglected
//! (a swing leg reads a few N of phantom force: the estimator's contact takes the plan too).
//! Setup allocates (model, data); `estimate` does not.
use dcmwalk::estimate::LegChain;
use dcmwalk::model::{FrameId, Model};
#[cfg(test)]
use dcmwalk::rbd::kinematics;
use dcmwalk::rbd::{frame_jacobian, frame_placement, gravity, placements, Data, RobotState};
use dcmwalk::robot::Feet;
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};

/// Smallest singular value of a leg Jacobian, relative to its largest, still solved.
const SINGULAR: f64 = 1e-4;

/// Per-foot quasi-static wrench estimator of one model.
pub struct FootForce<const NJ: usize, const NV: usize> {
    model: Model<NJ>,
    data: Data<NJ, NV>,
    soles: [FrameId; 2],
    legs: [[usize; 6]; 2],
    jac: SMatrix<f64, 6, NV>,
}

impl<const NJ: usize, const NV: usize> FootForce<NJ, NV> {
    /// For the robot spec's feet `feet` (right, left) of `model` (the spec's), each sole on a
    /// chain of six joints (setup).
    pub fn new(model: Model<NJ>, feet: &Feet) -> Result<Self, String> {
        let soles = feet.frames;
        let mut legs = [[0usize; 6]; 2];
        for (k, name) in feet.names.iter().enumerate() {
            let chain = LegChain::new(&model, name).map_err(|e| e.to_string())?;
            legs[k] = chain.joints().try_into().map_err(|_| {
                format!(
                    "sole `{name}` hangs on {} joints, not 6",
                    chain.joints().len()
                )
            })?;
        }
        Ok(Self {
            data: Data::new(&model),
            model,
            soles,
            legs,
            jac: SMatrix::zeros(),
        })
    }

    /// The hand-over mark of a robot without ground truth: the base pose in a world whose
    /// origin is below the mid-point of the soles, on the lower sole (z = 0), with the base's
    /// orientation `quat_base_w` (the IMU's). dcmwalkd starts its estimator there (the hello's
    /// `gt_*` fields).
    pub fn hand_over_mark(&mut self, q: &[f64; NJ], quat_base_w: DQuat) -> DVec3 {
        let state = RobotState {
            r_base_w: DVec3::ZERO,
            quat_base_w,
            theta: SVector::from(*q),
            ..RobotState::default()
        };
        placements(&self.model, &mut self.data, &state);
        let (r, _) = frame_placement(&self.model, &self.data, self.soles[0]);
        let (l, _) = frame_placement(&self.model, &self.data, self.soles[1]);
        -DVec3::new(0.5 * (r.x + l.x), 0.5 * (r.y + l.y), r.z.min(l.z))
    }

    /// The wrenches (right, left) for joint positions `q`, measured torques `tau`, base
    /// orientation `quat_base_w`; `None` for a foot whose leg Jacobian is singular.
    pub fn estimate(
        &mut self,
        q: &[f64; NJ],
        tau: &[f64; NJ],
        quat_base_w: DQuat,
    ) -> [Option<[f64; 6]>; 2] {
        let state = RobotState {
            r_base_w: DVec3::ZERO,
            quat_base_w,
            theta: SVector::from(*q),
            ..RobotState::default()
        };
        placements(&self.model, &mut self.data, &state);
        let g = *gravity(&self.model, &mut self.data);
        std::array::from_fn(|k| {
            frame_jacobian(&self.model, &self.data, self.soles[k], &mut self.jac);
            let mut a = SMatrix::<f64, 6, 6>::zeros();
            let mut b = SVector::<f64, 6>::zeros();
            for (c, &j) in self.legs[k].iter().enumerate() {
                a.set_column(c, &self.jac.column(6 + j));
                b[c] = g[6 + j] - tau[j];
            }
            // A leg at (or next to) a singularity, e.g. a straight knee: no estimate.
            let sv = a.singular_values();
            if sv.min().is_nan() || sv.min() <= SINGULAR * sv.max() {
                return None;
            }
            let w = a.transpose().lu().solve(&b)?;
            w.iter()
                .all(|x| x.is_finite())
                .then(|| std::array::from_fn(|i| w[i]))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An identity oracle on HOAP-2 (six joints per leg, in the tree): torques made from known
    /// foot wrenches by the statics, `τ = g − Σ J_cᵀ w_c`, give those wrenches back.
    #[test]
    fn recovers_the_wrenches_the_statics_made() {
        let spec = dcmwalk::robot::RobotSpec::hoap2().unwrap();
        let (model, feet) = (spec.model().clone(), spec.feet());
        let mut ff = FootForce::<20, 26>::new(model.clone(), feet).unwrap();
        let mut q = [0.0; 20];
        for (k, v) in q.iter_mut().enumerate() {
            *v = 0.05 * ((k as f64) * 0.7).sin() + 0.02;
        }
        let quat = DQuat::from_euler(glam::EulerRot::XYZ, 0.05, -0.03, 0.4);
        let st = RobotState {
            quat_base_w: quat,
            theta: SVector::from(q),
            ..RobotState::default()
        };
        let mut data = Data::<20, 26>::new(&model);
        kinematics(&model, &mut data, &st);
        let g = *gravity(&model, &mut data);
        let w = [
            SVector::<f64, 6>::from([3.0, -2.0, 40.0, 0.3, -0.5, 0.1]),
            SVector::<f64, 6>::from([-1.0, 1.5, 35.0, -0.2, 0.4, -0.05]),
        ];
        let mut tau_v = g;
        for (k, f) in feet.frames.iter().enumerate() {
            let mut j = SMatrix::<f64, 6, 26>::zeros();
            frame_jacobian(&model, &data, *f, &mut j);
            tau_v -= j.transpose() * w[k];
        }
        let tau: [f64; 20] = std::array::from_fn(|k| tau_v[6 + k]);
        let est = ff.estimate(&q, &tau, quat);
        for k in 0..2 {
            let e = est[k].expect("regular leg");
            for i in 0..6 {
                assert!(
                    (e[i] - w[k][i]).abs() < 1e-9,
                    "foot {k} [{i}]: {} vs {}",
                    e[i],
                    w[k][i]
                );
            }
        }
        // Straight legs: the knee's Jacobian is singular (rank < 6), no estimate for that foot.
        assert_eq!(ff.estimate(&[0.0; 20], &tau, quat), [None, None]);
        // The mark puts the lower sole on z = 0 below the base, soles centred on the origin.
        let r = ff.hand_over_mark(&q, quat);
        let st = RobotState { r_base_w: r, ..st };
        kinematics(&model, &mut data, &st);
        let ids = feet.frames;
        let (pr, _) = frame_placement(&model, &data, ids[0]);
        let (pl, _) = frame_placement(&model, &data, ids[1]);
        assert!(
            pr.z.min(pl.z).abs() < 1e-12
                && (pr.x + pl.x).abs() < 1e-12
                && (pr.y + pl.y).abs() < 1e-12
        );
    }
}
