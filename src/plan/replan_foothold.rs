//! The foothold re-plan of blind terrain (issue 25 item 2; docs/step-adjustment.md "Blind
//! terrain"): a footstep that touched down off its planned tread (a step down found by the late
//! foot's descent, a step up by an early touch-down) moves the walk's later footsteps to the
//! height it measured, so the next swing starts from where the foot is and the desired VRP (and
//! with it the CoM) follows the ground.
//!
//! The new [`Plan`] is built as the step commands' re-plan builds one ([`Plan::replan`]) from the
//! safe point at that touch-down: [`Plan::with_timing`] of the footsteps after it (`dz` higher,
//! their timing kept) from the feet as they landed (the landed foot `dz` higher), its first blend
//! (the double support) starting at the planned touch-down from the old plan's desired DCM state
//! there (C² in the DCM, the VRP continuous). The blend keeps the planned double support's
//! length (`replan` would lengthen it while its VRP speed bound, conservative from the quintic's
//! coefficients, exceeds 2 m/s: that delayed every re-planned step by 0.1 s, and the old blend,
//! which differs only in its end's height, never had the check), so the walk keeps its timing.
//! Tick-safe: fixed-capacity arrays, no heap, no panic.

use super::{
    DcmSegment, Footstep, Plan, PlanError, PlanParams, Quintic3, Side, StepTiming, MAX_STEPS,
};
use nalgebra::Vector3;

impl Plan {
    /// The plan after footstep `k` (an index into [`Plan::footsteps`]) landed `dz` (m) above its
    /// planned tread: the walk from its planned touch-down on, the landed foot and every later
    /// footstep `dz` higher (see the module doc); `timing[j]` is footstep j's of this plan. Its
    /// footstep 0 is footstep `k + 1` of this plan; the timing per footstep comes with it.
    /// Errors: no footstep `k`, a non-finite `dz`, the planner's own.
    pub fn replan_foothold(
        &self,
        k: usize,
        dz: f64,
        params: &PlanParams,
        timing: &[StepTiming],
    ) -> Result<(Plan, [StepTiming; MAX_STEPS]), PlanError> {
        let bad = |field: &'static str, value: f64, why: &'static str| PlanError::BadParam {
            field,
            value,
            why,
        };
        let w = *self
            .swings()
            .get(k)
            .ok_or(bad("k", k as f64, "no such footstep"))?;
        if !dz.is_finite() {
            return Err(bad("dz", dz, "must be finite"));
        }
        let mut placed = *self
            .placed
            .get(k + 1)
            .ok_or(bad("k", k as f64, "no such footstep"))?;
        match w.to.side {
            Side::Left => placed.left.r_sole_w.z += dz,
            Side::Right => placed.right.r_sole_w.z += dz,
        }
        let n = self.n_steps().saturating_sub(k + 1);
        let up = Vector3::new(0.0, 0.0, dz);
        let mut steps = [w.to; MAX_STEPS];
        let mut tim = [StepTiming::uniform(params); MAX_STEPS];
        for j in 0..n {
            if let Some(f) = self.footsteps().get(k + 1 + j) {
                steps[j] = Footstep {
                    r_sole_w: f.r_sole_w + up,
                    ..*f
                };
            }
            if let Some(st) = timing.get(k + 1 + j) {
                tim[j] = *st;
            }
        }
        if n == 0 {
            // The last footstep landed: the re-plan path's stop from the DCM state there.
            let sp = self
                .next_touchdown(w.t_touch - 1e-9)
                .ok_or(bad("k", k as f64, "landed"))?;
            let sp = super::replan::SafePoint { placed, ..sp };
            return Ok((self.replan(&sp, params, &[], &[])?, tim));
        }
        let t0 = w.t_touch;
        let p = PlanParams {
            t_rest0: t0,
            t_blend_first: tim[0].t_ds,
            ..*params
        };
        let z_up = Vector3::new(0.0, 0.0, params.z_bar);
        let offset = self.vrp_offset_for(params.z_bar, &placed);
        let r_rest = placed.midpoint_w() + z_up + offset;
        let mut plan = Plan::with_timing(&p, &placed, &steps[..n], &tim[..n], &r_rest)?;
        let s = self.sample(t0);
        // Phase 0 is the rest before `t0`, phase 1 the first blend: from the old plan's state.
        if let Some(ph) = plan.phases.get_mut(1) {
            if let DcmSegment::Blend { q } = ph.segment {
                let end = q.eval(q.duration());
                let start = [s.xi_w, s.xi_dot_w, s.xi_ddot_w];
                ph.segment = DcmSegment::Blend {
                    q: Quintic3::new(&start, &end, ph.t_end - ph.t_start),
                };
            }
        }
        plan.com_start = (t0, self.com_at(t0));
        Ok((plan, tim))
    }
}
