//! The standing plan: both feet on their initial soles, desired DCM = VRP = the CoM at the
//! hand-over, forever (the controller's `Scenario::Stand`).
use super::{
    check_start, DcmPhase, DcmSegment, InitialFeet, Plan, PlanError, SwingProfile, SwingTrajectory,
    Waypoint, MAX_PHASES, MAX_STEPS, MAX_WAYPOINTS,
};
use nalgebra::Vector3;

impl Plan {
    /// A plan with no step: one rest phase on `r_com0_w` from t = 0 to ∞. Every sample has
    /// `ξ = r_vrp = r_com0_w`, `ξ̇ = ξ̈ = 0`, both feet standing on `initial`, step 0, and is
    /// `finished` only at t = +∞ (`duration()` is ∞). `omega` = `ω_X` [1/s] (reported by
    /// [`Plan::omega`]). Errors on non-finite input, naming the field.
    pub fn standing(
        initial: &InitialFeet,
        r_com0_w: &Vector3<f64>,
        omega: f64,
    ) -> Result<Plan, PlanError> {
        check_start(initial, r_com0_w)?;
        if !(omega.is_finite() && omega > 0.0) {
            return Err(PlanError::BadParam {
                field: "omega",
                value: omega,
                why: "must be finite and > 0",
            });
        }
        let mut phases = [DcmPhase::default(); MAX_PHASES];
        phases[0] = DcmPhase {
            t_start: 0.0,
            t_end: f64::INFINITY,
            segment: DcmSegment::Rest { r_vrp_w: *r_com0_w },
        };
        Ok(Plan {
            omega,
            n_steps: 0,
            footsteps: [initial.left; MAX_STEPS],
            swings: [SwingTrajectory {
                from: initial.left,
                to: initial.left,
                t_lift: f64::INFINITY,
                t_touch: f64::INFINITY,
                profile: SwingProfile::Bump { height: 0.0 },
                retarget: None,
                toe: None,
            }; MAX_STEPS],
            placed: [*initial; MAX_STEPS + 1],
            n_waypoints: 0,
            waypoints: [Waypoint::default(); MAX_WAYPOINTS],
            xi_eos: [Vector3::zeros(); MAX_WAYPOINTS],
            n_phases: 1,
            phases,
            r_vrp0_w: *r_com0_w,
            r_vrp_final_w: *r_com0_w,
            t_end: f64::INFINITY,
            com_start: (0.0, *r_com0_w),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{FootRef, PhaseKind, Support};

    /// Every sample, from t < 0 to t = 10⁶ s, is the hand-over CoM at rest on both initial feet.
    #[test]
    fn standing_samples_the_handover_com_on_both_feet_forever() {
        let initial = InitialFeet::new(
            Vector3::new(0.0, 0.039, 0.0),
            Vector3::new(0.0, -0.039, 0.0),
        );
        let r_c = Vector3::new(-0.012, 0.001, 0.24);
        let plan = Plan::standing(&initial, &r_c, 6.4).unwrap();
        assert_eq!(plan.n_steps(), 0);
        assert_eq!(plan.duration(), f64::INFINITY);
        for t in [-1.0, 0.0, 0.5, 3.7, 1e6] {
            let s = plan.sample(t);
            assert_eq!((s.xi_w, s.r_vrp_w), (r_c, r_c), "t = {t}");
            assert_eq!(
                (s.xi_dot_w, s.xi_ddot_w),
                (Vector3::zeros(), Vector3::zeros())
            );
            assert_eq!(s.support, Support::Both);
            assert_eq!(s.left, FootRef::standing(&initial.left));
            assert_eq!(s.right, FootRef::standing(&initial.right));
            assert_eq!(
                (s.step, s.phase_index, s.phase_kind),
                (0, 0, PhaseKind::Rest)
            );
            assert!(!s.finished);
        }
        let mut bad = r_c;
        bad.y = f64::NAN;
        assert!(matches!(
            Plan::standing(&initial, &bad, 6.4),
            Err(PlanError::BadParam {
                field: "r_com0_w",
                ..
            })
        ));
        assert!(matches!(
            Plan::standing(&initial, &r_c, 0.0),
            Err(PlanError::BadParam { field: "omega", .. })
        ));
    }
}
