//! The double-support re-plan of the step adjustment (issue 25; docs/step-adjustment.md "In
//! double support"): the swing still to come lands elsewhere, and may lift off sooner, before
//! it has lifted off; the later footsteps move with it, and the new plan is swapped in at once.
//!
//! The new [`Plan`] is [`Plan::replan`] (the steering's re-plan path) from a safe point now: the
//! feet as they stand, the old plan's desired DCM state (ξ, ξ̇, ξ̈) now, so the desired DCM is C²
//! across the swap and the desired VRP `ξ − ξ̇/ω` continuous. Its first blend is the rest of the
//! double support, from now to the (maybe sooner) lift-off; its first footstep the moved one,
//! every later one moved by the same horizontal shift and re-timed by the same change of the
//! touch-down. A blend that the VRP speed bound would lengthen (the lift-off later than asked)
//! is refused: the adjustment never delays a step. The double support after the touch-down is
//! lengthened as [`Plan::replan_swing`] does it. Tick-safe: fixed-capacity arrays, no heap, no
//! panic.

use super::replan::{SafePoint, VRP_SPEED_MAX};
use super::replan_swing::SwingAt;
use super::{Footstep, Plan, PlanError, PlanParams, StepTiming, MAX_STEPS};

impl Plan {
    /// The swing still to come at `t` with both feet down (after the previous touch-down, before
    /// its lift-off, in a walk: not in a rest), or `None`.
    pub fn coming_swing(&self, t: f64) -> Option<SwingAt> {
        let swings = self.swings();
        let index = swings.partition_point(|s| s.t_lift <= t);
        swings.get(index)?;
        if index > 0 && swings[index - 1].t_touch > t {
            return None;
        }
        if self.sample(t).phase_kind == super::PhaseKind::Rest {
            return None;
        }
        self.swing_info(index)
    }

    /// The plan with the swing still to come at `t` lifting off at `t_lift` (not after its
    /// planned lift-off) and landing on `to` at `t_touch`, every later footstep moved by the same
    /// horizontal shift, re-timed by the same change of the touch-down; `timing[j]` is footstep
    /// j's of this plan (see the module doc). Footstep 0 of the new plan is the coming one; its
    /// timing per footstep comes with it. Errors: no swing to come at `t`, a lift-off not after
    /// `t` or later than planned, a touch-down not after the lift-off, a weight shift the VRP
    /// speed bound would lengthen, the planner's own.
    pub fn replan_before_lift(
        &self,
        t: f64,
        params: &PlanParams,
        timing: &[StepTiming],
        to: Footstep,
        t_lift: f64,
        t_touch: f64,
    ) -> Result<(Plan, [StepTiming; MAX_STEPS]), PlanError> {
        let bad = |field: &'static str, value: f64, why: &'static str| PlanError::BadParam {
            field,
            value,
            why,
        };
        let now =
            self.coming_swing(t)
                .ok_or(bad("t", t, "no swing to come with both feet down"))?;
        if !(t_lift > t && t_lift <= now.swing.t_lift + 1e-9) {
            return Err(bad(
                "t_lift",
                t_lift,
                "must be after now, not after the plan's",
            ));
        }
        if !(t_touch > t_lift && t_touch.is_finite()) {
            return Err(bad("t_touch", t_touch, "must be after the lift-off"));
        }
        let (k, n) = (now.index, self.n_steps - now.index);
        let (steps, mut tim) = self.moved_from(&now, to, params, timing);
        tim[0].t_ds = t_lift - t;
        let s = self.sample(t);
        let sp = SafePoint {
            t,
            t_walk: t,
            committed: k,
            placed: self.placed[k],
            state: [s.xi_w, s.xi_dot_w, s.xi_ddot_w],
            at_rest: false,
            last_side: k.checked_sub(1).map(|j| self.footsteps[j].side),
            com_w: self.com_at(t),
        };
        let mut plan = self.replan_ds_with(&sp, params, &steps[..n], &mut tim[..n], t_touch)?;
        // The double support after the touch-down, as `replan_swing` lengthens it.
        while n > 1 && tim[1].t_ds < 4.0 * params.t_ds && plan.ds_vrp_speed(t_touch) > VRP_SPEED_MAX
        {
            tim[1].t_step += (1.0 - params.alpha_ds) * tim[1].t_ds;
            tim[1].t_ds *= 2.0;
            plan = self.replan_ds_with(&sp, params, &steps[..n], &mut tim[..n], t_touch)?;
        }
        if (plan.swings()[0].t_lift - t_lift).abs() > 1e-9 {
            return Err(bad(
                "t_lift",
                plan.swings()[0].t_lift,
                "the weight shift would be faster than the VRP speed bound",
            ));
        }
        Ok((plan, tim))
    }

    /// [`Plan::replan`] from `sp` with the footsteps and their timing (`tim[0].t_step` is set
    /// here: from the lift-off `sp.t + tim[0].t_ds` to `t_touch`).
    fn replan_ds_with(
        &self,
        sp: &SafePoint,
        params: &PlanParams,
        steps: &[Footstep],
        tim: &mut [StepTiming],
        t_touch: f64,
    ) -> Result<Plan, PlanError> {
        let alpha = params.alpha_ds;
        let before = alpha
            * if tim.len() > 1 {
                tim[1].t_ds
            } else {
                tim[0].t_ds
            };
        // Step 0 starts at t_s1 = sp.t + α t_ds0 (its first blend ends (1 − α) t_ds0 later, at
        // the lift-off); its touch-down is t_s1 + t_step − before.
        let t_s1 = sp.t + alpha * tim[0].t_ds;
        tim[0].t_step = t_touch - t_s1 + before;
        self.replan(sp, params, steps, tim)
    }
}
