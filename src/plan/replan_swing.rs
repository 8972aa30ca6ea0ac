//! The mid-swing re-plan of the step adjustment (issue 25; docs/walking.md "Step adjustment"):
//! the footstep in the air lands elsewhere (and maybe sooner), the later footsteps move with it,
//! and the new plan is swapped in at once.
//!
//! The new [`Plan`] is [`Plan::with_timing`] of the footsteps from the one in the air on, from the
//! feet at its lift-off, with the old plan's VRP offset, timed so that its first swing lifts off
//! when the old one did, and its swing the old swing retargeted at `t`
//! ([`SwingTrajectory::retargeted`]: the foot reference is C² at `t` and lands at rest on the new
//! footstep). Its desired DCM is the backward recursion through the moved footsteps, as IHMC's
//! ICP plan is recomputed from its adjusted footsteps: the desired VRP stays on the stance foot
//! (continuous across the swap), and the desired DCM moves by the adjustment's share
//! `Δ e^{−ω (t_eos − t)}` (`Δ` the footstep's move since the last re-plan, `t_eos` the end of the
//! stance's VRP segment): the DCM error the push left shrinks by what the moved footstep will
//! catch, the DCM feedback keeps the rest. The footstep is continuous in the measured DCM (the
//! soft deadband of [`super::adjust::capture`]), so re-planned every tick these moves are small;
//! a C² blend into the new plan was tried and caught less (docs/walking.md "Step adjustment").
//!
//! Before `t` the new plan holds its own walk's phases (its rest and first blend up to the
//! lift-off), not what ran: the tick never samples the past. Tick-safe: fixed-capacity arrays,
//! no heap, no panic.

use super::replan::VRP_SPEED_MAX;
use super::{
    DcmSegment, Footstep, Plan, PlanError, PlanParams, StepTiming, SwingTrajectory, MAX_STEPS,
};
use nalgebra::Vector3;

/// The swing in the air at `t` and what the capture computation needs of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingAt {
    /// Its index in [`Plan::footsteps`].
    pub index: usize,
    pub swing: SwingTrajectory,
    /// The stance foot.
    pub stance: Footstep,
    /// The desired DCM at the end of the stance's VRP segment, and when that is (s).
    pub xi_eos_w: Vector3<f64>,
    pub t_eos: f64,
}

impl Plan {
    /// The swing in the air at `t` (`t_lift ≤ t < t_touch`), or `None`.
    pub fn swing_at(&self, t: f64) -> Option<SwingAt> {
        let swings = self.swings();
        let index = swings.partition_point(|s| s.t_lift <= t).checked_sub(1)?;
        let swing = *swings.get(index)?;
        if t >= swing.t_touch {
            return None;
        }
        self.swing_info(index)
    }

    /// The footsteps from `now`'s on, `now`'s moved to `to` and every later one by the same
    /// shift in x, y (heights and yaws kept), with their timing (`timing`'s where it has one,
    /// else the walk's): the re-plans' footstep lists (mid-swing and before a lift-off).
    pub(super) fn moved_from(
        &self,
        now: &SwingAt,
        to: Footstep,
        params: &PlanParams,
        timing: &[StepTiming],
    ) -> ([Footstep; MAX_STEPS], [StepTiming; MAX_STEPS]) {
        let k = now.index;
        let mut steps = [to; MAX_STEPS];
        let mut tim = [StepTiming::uniform(params); MAX_STEPS];
        let shift = Vector3::new(
            to.r_sole_w.x - now.swing.to.r_sole_w.x,
            to.r_sole_w.y - now.swing.to.r_sole_w.y,
            0.0,
        );
        for j in 0..self.n_steps - k {
            let (f, st) = (self.footsteps[k + j], timing.get(k + j).copied());
            steps[j] = Footstep {
                r_sole_w: f.r_sole_w + shift,
                ..f
            };
            tim[j] = st.unwrap_or(tim[j]);
        }
        steps[0] = to;
        (steps, tim)
    }

    /// [`SwingAt`] of footstep `index`'s swing (`None` past the plan's footsteps).
    pub(super) fn swing_info(&self, index: usize) -> Option<SwingAt> {
        let swing = *self.swings().get(index)?;
        let stance = *self.placed.get(index)?.foot(swing.to.side.other());
        // The stance's last VRP segment (one or, heel-to-toe, two per step): the recursion's
        // ξ_eos (the plan's footsteps, whatever its phases before the touch-down), ending
        // `blend_before_end` after the touch-down.
        let per_step = self.n_waypoints / self.n_steps.max(1);
        let w = (index + 1) * per_step.max(1) - 1;
        let xi_eos_w = *self.xi_eos().get(w)?;
        let t_eos = swing.t_touch + self.waypoints().get(w)?.blend_before_end;
        Some(SwingAt {
            index,
            swing,
            stance,
            xi_eos_w,
            t_eos,
        })
    }

    /// The plan with the swing in the air at `t` landing on `to` at `t_touch` instead, every later
    /// footstep moved by the same horizontal shift (`to − its planned footstep`), re-timed by the
    /// same change of the touch-down; `timing[j]` is footstep j's of this plan (see the module
    /// doc). Footstep 0 of the new plan is the one in the air; its timing per footstep comes
    /// with it (the first step's period changed, the double support after it maybe longer). Errors: no swing in the air at `t`, a touch-down not after `t`,
    /// the planner's own.
    pub fn replan_swing(
        &self,
        t: f64,
        params: &PlanParams,
        timing: &[StepTiming],
        to: Footstep,
        t_touch: f64,
    ) -> Result<(Plan, [StepTiming; MAX_STEPS]), PlanError> {
        let bad = |field: &'static str, value: f64, why: &'static str| PlanError::BadParam {
            field,
            value,
            why,
        };
        let now = self
            .swing_at(t)
            .ok_or(bad("t", t, "no swing in the air then"))?;
        if !(t_touch > t && t_touch.is_finite()) {
            return Err(bad("t_touch", t_touch, "must be after now"));
        }
        let n = self.n_steps - now.index;
        let (steps, mut tim) = self.moved_from(&now, to, params, timing);
        // The double support after the touch-down: lengthened (doubled, up to 4 × the walk's
        // t_ds) while its VRP is faster than VRP_SPEED_MAX (a wider or longer step has further
        // to go); kept in the timing returned, so the next re-plan starts from it (the DCM does
        // not move back and forth with it). The longest is kept when none is slow enough: a
        // fast load transfer beats a fall. At most two more builds (t_ds → 2 t_ds → 4 t_ds).
        let mut plan =
            self.replan_swing_with(&now, t, params, &steps[..n], &mut tim[..n], t_touch)?;
        while n > 1 && tim[1].t_ds < 4.0 * params.t_ds && plan.ds_vrp_speed(t_touch) > VRP_SPEED_MAX
        {
            // The swing after keeps its length: its step period grows by the part of the longer
            // double support that falls in it.
            tim[1].t_step += (1.0 - params.alpha_ds) * tim[1].t_ds;
            tim[1].t_ds *= 2.0;
            plan = self.replan_swing_with(&now, t, params, &steps[..n], &mut tim[..n], t_touch)?;
        }
        Ok((plan, tim))
    }

    /// [`Plan::replan_swing`] with the new footsteps and their timing (`tim[0].t_step` is set
    /// here: the first swing from the old lift-off to `t_touch`).
    fn replan_swing_with(
        &self,
        now: &SwingAt,
        t: f64,
        params: &PlanParams,
        steps: &[Footstep],
        tim: &mut [StepTiming],
        t_touch: f64,
    ) -> Result<Plan, PlanError> {
        let n = steps.len();
        let alpha = params.alpha_ds;
        let after = (1.0 - alpha) * tim[0].t_ds;
        let before = alpha * if n > 1 { tim[1].t_ds } else { tim[0].t_ds };
        let t_lift = now.swing.t_lift;
        let first_blend = tim[0].t_ds.min(t_lift).max(1e-3);
        let t_s1 = t_lift - after;
        tim[0].t_step = t_touch - t_s1 + before;
        let p = PlanParams {
            t_rest0: t_lift - first_blend,
            t_blend_first: first_blend,
            ..*params
        };
        let initial = self.placed[now.index];
        let z_up = Vector3::new(0.0, 0.0, params.z_bar);
        let offset = self.vrp_offset_for(params.z_bar, &initial);
        let r_rest = initial.midpoint_w() + z_up + offset;
        let mut plan = Plan::with_timing(&p, &initial, steps, tim, &r_rest)?;
        // The planner's CoM model (the reach check of a later step command) goes on from this
        // plan's at `t`.
        plan.com_start = (t, self.com_at(t));
        plan.swings[0] = now
            .swing
            .retargeted(t, steps[0], t_touch)
            .ok_or(PlanError::BadParam {
                field: "t_touch",
                value: t_touch,
                why: "the swing cannot be retargeted",
            })?;
        Ok(plan)
    }

    /// A bound on the desired-VRP speed (m/s) of the double-support blend starting at
    /// `t_touch` ([`super::Quintic3::vrp_speed_bound`]: from its coefficients; 0 when no blend
    /// starts then).
    pub(super) fn ds_vrp_speed(&self, t_touch: f64) -> f64 {
        self.phases()
            .iter()
            .find(|p| (p.t_start - t_touch).abs() < 1e-9)
            .map_or(0.0, |p| match p.segment {
                DcmSegment::Blend { q } => q.vrp_speed_bound(self.omega),
                _ => 0.0,
            })
    }
}
