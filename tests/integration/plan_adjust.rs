//! The step adjustment's capture computation (src/plan/adjust.rs) against independent oracles:
//! a brute-force search over footstep positions on a grid and step times (each candidate
//! checked by solving for the constant CoP it needs, in world coordinates), and a forward
//! integration of the DCM dynamics `ξ̇ = ω (ξ − c)` with the CoP it implies. Also: the reach
//! rectangle of HOAP-2's description passes the walk's own footstep check, the deadband keeps the
//! footstep continuous in the DCM, and the tick-path function allocates nothing.

#[allow(unused_imports)]
use crate::common;

use crate::common::{hoap2, hoap2_sole, NJ, NV};
use dcmwalk::plan::adjust::{
    capture, capture_before_lift, lift_off_of, reach_rect, standing_step, AdjustConfig,
    AdjustLimits, AdjustReason, Capture, CaptureInput, Rect, StandingInput,
};
use dcmwalk::plan::walk_config::{check_step, StepCheck};
use dcmwalk::plan::*;
use nalgebra::{Vector2, Vector3};

const OMEGA: f64 = 6.393;

/// A small deterministic generator (uniform in [0, 1)).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// HOAP-2-like limits (sole 98 × 63 mm less 10 mm; a reach box like the description's).
fn limits() -> AdjustLimits {
    AdjustLimits {
        cop: Rect::new(-0.030, 0.048, -0.0215, 0.0215),
        reach_left: Rect::new(-0.14, 0.14, 0.066, 0.13),
        t_swing_min: 0.15,
        swing_ratio_min: 0.0,
        swing_stretch_max: 1.3,
        t_freeze: 0.02,
        deadband: 0.0,
    }
}

/// World → stance frame (2-D).
fn to_stance(stance: &Footstep, p_w: &Vector3<f64>) -> Vector2<f64> {
    let (s, c) = stance.yaw.sin_cos();
    let d = p_w - stance.r_sole_w;
    Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
}

fn in_rect(r: &Rect, p: &Vector2<f64>, tol: f64) -> bool {
    p.x >= r.x.lo - tol && p.x <= r.x.hi + tol && p.y >= r.y.lo - tol && p.y <= r.y.hi + tol
}

/// L1 distance of `p` from `r`.
fn l1_out(r: &Rect, p: &Vector2<f64>) -> f64 {
    let d = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
    d(p.x, r.x.lo, r.x.hi) + d(p.y, r.y.lo, r.y.hi)
}

/// The reach box of the swing side, stance frame.
fn reach_of(lim: &AdjustLimits, side: Side) -> Rect {
    match side {
        Side::Left => lim.reach_left,
        Side::Right => lim.reach_left.mirrored(),
    }
}

/// The constant CoP (world) that takes the DCM from `x.xi_w` to `p_w + b` in `t` + the segment
/// tail: `c = (ξ τ − (p + b)) / (τ − 1)`.
fn cop_needed(x: &CaptureInput, p_w: &Vector3<f64>, t_to_touch: f64) -> Vector3<f64> {
    let tau = (OMEGA * (t_to_touch + x.t_touch_to_eos)).exp();
    (x.xi_w * tau - (p_w + x.b_eos_w)) / (tau - 1.0)
}

/// A random single-support situation: stance anywhere, turned, the planned step 0…0.12 m
/// ahead at the stance width, a DCM error up to ±8 cm, a plan offset like the walk's.
fn random_input(g: &mut Lcg) -> CaptureInput {
    let side = if g.next() < 0.5 {
        Side::Left
    } else {
        Side::Right
    };
    let yaw = g.range(-0.6, 0.6);
    let stance = Footstep {
        side: side.other(),
        r_sole_w: Vector3::new(g.range(-1.0, 1.0), g.range(-1.0, 1.0), 0.0),
        yaw,
    };
    let rot = rot_z(yaw);
    let planned_s = Vector3::new(g.range(0.0, 0.12), side.sign() * 0.078, 0.0);
    let planned = Footstep {
        side,
        r_sole_w: stance.r_sole_w + rot * planned_s,
        yaw: yaw + g.range(-0.1, 0.1),
    };
    let t_since_lift = g.range(0.0, 0.35);
    let t_to_touch = (0.4 - t_since_lift).max(0.03);
    let t_touch_to_eos = 0.05;
    // The planned DCM at the segment end (b) behind and inside the footstep; the nominal DCM now
    // from it, then an error.
    let b_eos_w = rot * Vector3::new(g.range(-0.03, 0.0), -side.sign() * g.range(0.0, 0.03), 0.0);
    let tau = (OMEGA * (t_to_touch + t_touch_to_eos)).exp();
    let vrp = stance.r_sole_w;
    let xi_nom = vrp + (planned.r_sole_w + b_eos_w - vrp) / tau;
    let err = Vector3::new(g.range(-0.08, 0.08), g.range(-0.08, 0.08), 0.0);
    CaptureInput {
        omega: OMEGA,
        xi_w: xi_nom + err,
        stance,
        planned,
        b_eos_w,
        t_since_lift,
        t_to_touch,
        t_touch_to_eos,
    }
}

/// The step-time bounds the capture may use (s from now), as the module doc states them.
fn t_bounds(x: &CaptureInput, lim: &AdjustLimits) -> (f64, f64) {
    let planned = x.t_since_lift + x.t_to_touch;
    let lo =
        (lim.t_swing_min.max(lim.swing_ratio_min * planned) - x.t_since_lift).max(lim.t_freeze);
    let hi = (lim.swing_stretch_max * planned - x.t_since_lift).max(lo);
    (lo, hi)
}

/// Brute force at step time `t`: the footsteps of a 1 mm grid over the reach box that the
/// DCM can be captured with (CoP solved, checked in C), and the least L1 distance of the
/// needed CoP from C scaled to footstep distance (τ − 1)·|c − C|₁ over the whole grid.
struct Grid {
    nearest_captured: Option<f64>,
    least_gap_l1: f64,
}

fn brute_force(x: &CaptureInput, lim: &AdjustLimits, t: f64, h: f64) -> Grid {
    let k = reach_of(lim, x.planned.side);
    let rot = rot_z(x.stance.yaw);
    let p_plan = to_stance(&x.stance, &x.planned.r_sole_w);
    let tau = (OMEGA * (t + x.t_touch_to_eos)).exp();
    let (nx, ny) = (
        ((k.x.hi - k.x.lo) / h).round() as usize,
        ((k.y.hi - k.y.lo) / h).round() as usize,
    );
    let mut out = Grid {
        nearest_captured: None,
        least_gap_l1: f64::INFINITY,
    };
    for i in 0..=nx {
        for j in 0..=ny {
            let ps = Vector2::new(k.x.lo + i as f64 * h, k.y.lo + j as f64 * h);
            let p_w = x.stance.r_sole_w + rot * Vector3::new(ps.x, ps.y, 0.0);
            let c_s = to_stance(&x.stance, &cop_needed(x, &p_w, t));
            let gap = (tau - 1.0) * l1_out(&lim.cop, &c_s);
            out.least_gap_l1 = out.least_gap_l1.min(gap);
            if gap == 0.0 {
                let d = (ps - p_plan).norm();
                out.nearest_captured = Some(out.nearest_captured.map_or(d, |n: f64| n.min(d)));
            }
        }
    }
    out
}

/// Forward integration (RK4, 0.1 ms) of `ξ̇ = ω (ξ − c)` with a constant CoP for `t` s.
fn integrate_dcm(xi0: &Vector3<f64>, c: &Vector3<f64>, t: f64) -> Vector3<f64> {
    let n = (t / 1e-4).ceil() as usize;
    let h = t / n as f64;
    let f = |xi: &Vector3<f64>| OMEGA * (xi - c);
    let mut xi = *xi0;
    for _ in 0..n {
        let k1 = f(&xi);
        let k2 = f(&(xi + 0.5 * h * k1));
        let k3 = f(&(xi + 0.5 * h * k2));
        let k4 = f(&(xi + h * k3));
        xi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    xi
}

/// The closed form's footstep in the stance frame.
fn result_stance(x: &CaptureInput, c: &Capture) -> Vector2<f64> {
    to_stance(&x.stance, &c.footstep.r_sole_w)
}

/// What [`check_against_grid`] found: the closed form captured (re-timed or not), or not.
enum Outcome {
    Captured { retimed: bool },
    Reach,
}

/// One random case of the closed-form capture `c` against the brute-force grid of footsteps
/// (`h` apart) and step times (5 ms over `t_lo..t_hi`): height and yaw as planned, the reach
/// box, the time bounds; a captured footstep's CoP in C and its DCM at the footstep + b, no
/// grid time or footstep nearer the planned one; else no grid capture and the least gap.
fn check_against_grid(
    case: usize,
    x: &CaptureInput,
    lim: &AdjustLimits,
    c: &Capture,
    (t_lo, t_hi): (f64, f64),
    h: f64,
) -> Outcome {
    let p = result_stance(x, c);
    let k = reach_of(lim, x.planned.side);
    // Height and yaw as planned; within the reach box; the step time within its bounds.
    assert_eq!(c.footstep.r_sole_w.z, x.planned.r_sole_w.z);
    assert_eq!(
        (c.footstep.yaw, c.footstep.side),
        (x.planned.yaw, x.planned.side)
    );
    assert!(in_rect(&k, &p, 1e-12), "case {case}: {p:?} outside {k:?}");
    assert!(
        c.t_to_touch >= t_lo - 1e-9 && c.t_to_touch <= t_hi + 1e-9,
        "case {case}"
    );
    // The grid of step times (5 ms) and their brute-force searches.
    let nt = ((t_hi - t_lo) / 5e-3).ceil().max(1.0) as usize;
    let ts: Vec<f64> = (0..=nt)
        .map(|i| t_lo + (t_hi - t_lo) * i as f64 / nt as f64)
        .collect();
    let grids: Vec<Grid> = ts.iter().map(|&t| brute_force(x, lim, t, h)).collect();
    let any_grid = grids.iter().any(|gr| gr.nearest_captured.is_some());
    if c.captured() {
        // The footstep captures: the CoP it needs lies in C, and integrating the DCM with that
        // CoP ends the segment at the footstep + b.
        let cop = cop_needed(x, &c.footstep.r_sole_w, c.t_to_touch);
        assert!(
            in_rect(&lim.cop, &to_stance(&x.stance, &cop), 1e-9),
            "case {case}"
        );
        let xi_end = integrate_dcm(&x.xi_w, &cop, c.t_to_touch + x.t_touch_to_eos);
        let want = c.footstep.r_sole_w + x.b_eos_w;
        assert!(
            (xi_end - want).xy().norm() < 1e-7,
            "case {case}: {xi_end:?} vs {want:?}"
        );
        // The step time: the planned one when any grid footstep captures at it; otherwise no
        // captured grid time is nearer the planned time than the closed form's (± one grid
        // step of the time and of the footstep).
        let t_nom = x.t_to_touch.clamp(t_lo, t_hi);
        if c.reason == AdjustReason::Retimed {
            let nearest_grid = ts
                .iter()
                .zip(&grids)
                .filter(|(_, gr)| gr.nearest_captured.is_some())
                .map(|(t, _)| (t - t_nom).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest_grid >= (c.t_to_touch - t_nom).abs() - 5e-3 - 1e-9,
                "case {case}: a grid time {nearest_grid} nearer than {}",
                c.t_to_touch - t_nom
            );
        } else {
            assert!((c.t_to_touch - t_nom).abs() < 1e-9, "case {case}");
        }
        // The footstep: no captured grid footstep at its time is nearer the planned one.
        let at = brute_force(x, lim, c.t_to_touch, h);
        let d = (p - to_stance(&x.stance, &x.planned.r_sole_w)).norm();
        if let Some(n) = at.nearest_captured {
            assert!(n >= d - h * 1.5, "case {case}: grid {n} nearer than {d}");
        }
        Outcome::Captured {
            retimed: c.reason == AdjustReason::Retimed,
        }
    } else {
        assert_eq!(c.reason, AdjustReason::Reach, "case {case}");
        // No grid footstep captures at any grid time, and the closed form's gap is the
        // least the grid finds (L1 ≥ Euclidean, so compare its L1 with the grid's).
        assert!(
            !any_grid,
            "case {case}: the grid captures, the closed form does not"
        );
        let best_grid = grids
            .iter()
            .map(|gr| gr.least_gap_l1)
            .fold(f64::INFINITY, f64::min);
        assert!(
            c.gap <= best_grid + 2e-3,
            "case {case}: gap {} > grid's {best_grid}",
            c.gap
        );
        assert!(c.gap > 0.0);
        Outcome::Reach
    }
}

#[test]
fn capture_matches_a_brute_force_search() {
    let lim = limits();
    let mut g = Lcg(25);
    let (mut n_captured, mut n_retimed, mut n_reach) = (0, 0, 0);
    let h = 1e-3;
    for case in 0..160 {
        let x = random_input(&mut g);
        let c = capture(&x, &lim);
        let (t_lo, t_hi) = t_bounds(&x, &lim);
        match check_against_grid(case, &x, &lim, &c, (t_lo, t_hi), h) {
            Outcome::Reach => n_reach += 1,
            Outcome::Captured { retimed } => {
                n_captured += 1;
                n_retimed += usize::from(retimed);
            }
        }
    }
    eprintln!("captured {n_captured} (retimed {n_retimed}), beyond one step {n_reach}");
    assert!(n_captured > 30 && n_retimed > 3 && n_reach > 10);
}

#[test]
fn capture_before_the_lift_off_matches_a_brute_force_search() {
    let lim = limits();
    let mut g = Lcg(2025);
    let (mut n_captured, mut n_retimed, mut n_reach) = (0, 0, 0);
    let h = 1e-3;
    for case in 0..160 {
        // The swing still to come (the feet both down): its lift-off 0…0.1 s ahead, which may
        // come sooner, down to `shift_min` from now (the double support shortened).
        let mut x = random_input(&mut g);
        let swing = x.t_since_lift + x.t_to_touch;
        let lead = g.range(0.0, 0.1);
        x.t_since_lift = -lead;
        x.t_to_touch = lead + swing;
        let shift_min = g.range(0.0, 0.1);
        let c = capture_before_lift(&x, &lim, shift_min);
        let lo = lim.t_swing_min.max(lim.swing_ratio_min * swing) + shift_min.min(lead);
        let (t_lo, t_hi) = (lo, (lim.swing_stretch_max * swing + lead).max(lo));
        // The lift-off it implies: not later than planned, not sooner than allowed.
        let t_lift = lift_off_of(&x, c.t_to_touch, shift_min);
        assert!(t_lift <= lead + 1e-12 && t_lift >= shift_min.min(lead) - 1e-12);
        match check_against_grid(case, &x, &lim, &c, (t_lo, t_hi), h) {
            Outcome::Reach => n_reach += 1,
            Outcome::Captured { retimed } => {
                n_captured += 1;
                n_retimed += usize::from(retimed);
            }
        }
    }
    eprintln!("captured {n_captured} (retimed {n_retimed}), beyond one step {n_reach}");
    assert!(n_captured > 30 && n_retimed > 3 && n_reach > 10);
}

#[test]
fn a_captured_grid_case_is_captured_by_the_closed_form() {
    // The converse direction on purpose-made cases: pushes of growing size to the outside; as
    // long as any grid footstep captures, the closed form does.
    let lim = limits();
    let mut g = Lcg(7);
    let base = random_input(&mut g);
    let mut seen = (false, false);
    for k in 0..40 {
        let push = rot_z(base.stance.yaw)
            * Vector3::new(0.0, base.planned.side.sign() * 0.004 * k as f64, 0.0);
        let x = CaptureInput {
            xi_w: base.xi_w + push,
            ..base
        };
        let c = capture(&x, &lim);
        let (t_lo, t_hi) = t_bounds(&x, &lim);
        let grid_captures = (0..=20).any(|i| {
            let t = t_lo + (t_hi - t_lo) * i as f64 / 20.0;
            brute_force(&x, &lim, t, 1e-3).nearest_captured.is_some()
        });
        if grid_captures {
            assert!(c.captured(), "push {k}: the grid captures");
            seen.0 = true;
        } else {
            seen.1 = true;
        }
    }
    assert!(seen.0 && seen.1);
}

/// A situation on the nominal plan: no DCM error.
fn nominal() -> CaptureInput {
    let stance = Footstep::new(Side::Right, Vector3::new(0.2, -0.039, 0.0));
    let planned = Footstep::new(Side::Left, Vector3::new(0.3, 0.039, 0.0));
    let b_eos_w = Vector3::new(-0.02, -0.012, 0.0);
    let (t_to_touch, t_touch_to_eos) = (0.2, 0.05);
    let tau = (OMEGA * (t_to_touch + t_touch_to_eos)).exp();
    let v = stance.r_sole_w;
    CaptureInput {
        omega: OMEGA,
        xi_w: v + (planned.r_sole_w + b_eos_w - v) / tau,
        stance,
        planned,
        b_eos_w,
        t_since_lift: 0.2,
        t_to_touch,
        t_touch_to_eos,
    }
}

#[test]
fn the_planned_step_stays_and_pushes_move_it_their_way() {
    let lim = AdjustLimits {
        deadband: 0.005,
        ..limits()
    };
    let x = nominal();
    let c = capture(&x, &lim);
    assert_eq!(
        (c.reason, c.footstep, c.t_to_touch),
        (AdjustReason::Nominal, x.planned, 0.2)
    );
    // A DCM error the CoP can take up alone (1 mm): nominal too.
    let small = CaptureInput {
        xi_w: x.xi_w + Vector3::new(0.001, 0.001, 0.0),
        ..x
    };
    assert_eq!(capture(&small, &lim).reason, AdjustReason::Nominal);
    // Outward (+y for a left swing), forward, backward: the footstep follows the push.
    for (dir, axis, sign) in [
        (Vector3::new(0.0, 0.05, 0.0), 1, 1.0),
        (Vector3::new(0.05, 0.0, 0.0), 0, 1.0),
        (Vector3::new(-0.05, 0.0, 0.0), 0, -1.0),
    ] {
        let pushed = CaptureInput {
            xi_w: x.xi_w + dir,
            ..x
        };
        let c = capture(&pushed, &lim);
        let d = c.shift_w(&x.planned);
        assert!(sign * d[axis] > 0.02, "{dir:?}: {d:?} {c:?}");
        assert!(c.reason != AdjustReason::Nominal);
    }
    // Inward (towards the stance side): at most to the minimum width (less the deadband's
    // shortening); no crossing.
    let inward = CaptureInput {
        xi_w: x.xi_w + Vector3::new(0.0, -0.08, 0.0),
        ..x
    };
    let c = capture(&inward, &lim);
    assert_eq!(c.reason, AdjustReason::Reach);
    let y = c.footstep.r_sole_w.y - x.stance.r_sole_w.y;
    let over = y - lim.reach_left.y.lo;
    assert!((0.0..=lim.deadband).contains(&over), "{y}");
}

#[test]
fn the_footstep_is_continuous_in_the_dcm_and_frozen_at_the_end() {
    // Along a growing push, the footstep moves by no more than the DCM times the growth
    // factor e^{ωT} (the deadband shortens the move, it never jumps).
    let lim = AdjustLimits {
        deadband: 0.005,
        ..limits()
    };
    let x = nominal();
    let tau = (OMEGA * (x.t_to_touch + x.t_touch_to_eos)).exp();
    let mut prev = capture(&x, &lim).footstep.r_sole_w;
    let step = Vector3::new(0.0004, 0.0003, 0.0);
    for k in 1..150 {
        let c = capture(
            &CaptureInput {
                xi_w: x.xi_w + step * k as f64,
                ..x
            },
            &lim,
        );
        let p = c.footstep.r_sole_w;
        assert!(
            (p - prev).norm() <= tau * step.norm() + 1e-12,
            "k {k}: {c:?}"
        );
        prev = p;
    }
    let late = CaptureInput {
        t_to_touch: 0.015,
        xi_w: x.xi_w + Vector3::new(0.0, 0.05, 0.0),
        ..x
    };
    assert_eq!(capture(&late, &lim).reason, AdjustReason::Frozen);
    // Non-finite input: the planned footstep, reason Off.
    let bad = CaptureInput {
        xi_w: Vector3::new(f64::NAN, 0.0, 0.0),
        ..x
    };
    let c = capture(&bad, &lim);
    assert_eq!((c.reason, c.footstep), (AdjustReason::Off, x.planned));
}

#[test]
fn a_step_too_late_to_capture_is_shortened() {
    // A push forward that the planned time cannot capture within the reach, but a shorter swing
    // can (the DCM has less time to run away).
    let lim = limits();
    let mut x = nominal();
    x.t_since_lift = 0.05;
    x.t_to_touch = 0.35;
    let tau = (OMEGA * (x.t_to_touch + x.t_touch_to_eos)).exp();
    let v = x.stance.r_sole_w;
    x.xi_w = v + (x.planned.r_sole_w + x.b_eos_w - v) / tau + Vector3::new(0.06, 0.0, 0.0);
    let c = capture(&x, &lim);
    assert_eq!(c.reason, AdjustReason::Retimed, "{c:?}");
    assert!(c.t_to_touch < x.t_to_touch - 0.01 && c.captured());
    // At the reach limit ahead.
    let dx = c.footstep.r_sole_w.x - x.stance.r_sole_w.x;
    assert!((dx - lim.reach_left.x.hi).abs() < 1e-9, "{dx}");
}

#[test]
fn hoap2_reach_rectangle_passes_the_walk_check() {
    let model = hoap2();
    let s0 = common::crouch_state(&model, (-30.0, 60.0, -30.0));
    let reach = LegReach::from_model::<NJ, NV>(&model, common::hoap2_spec().feet(), &s0).unwrap();
    let limits = WalkLimits::default();
    let timing = StepTiming::uniform(&PlanParams::flat(0.24, common::G));
    let k = reach_rect(&limits, &reach, &timing, 0.078).unwrap();
    eprintln!("HOAP-2 reach rectangle: {k:?}");
    let ok = |x: f64, y: f64| {
        let mut placed = common::hoap2_initial_feet();
        placed.right.r_sole_w = Vector3::zeros();
        let st = StepCheck {
            prev_side: Some(Side::Right),
            timing: &timing,
            next_t_ds: timing.t_ds,
            alpha_ds: 0.5,
            prev_com_dz: 0.0,
        };
        let f = Footstep::new(Side::Left, Vector3::new(x, y, 0.0));
        check_step(&limits, &reach, &mut placed, &f, &st).is_ok()
    };
    // Every point of a grid over the rectangle passes; the paper's step (0.1 m, 0.078 m) is in;
    // just outside the width bounds fails (the minimum width is the sole gap's).
    for i in 0..=20 {
        for j in 0..=10 {
            let x = k.x.lo + (k.x.hi - k.x.lo) * i as f64 / 20.0;
            let y = k.y.lo + (k.y.hi - k.y.lo) * j as f64 / 10.0;
            assert!(ok(x, y), "({x}, {y})");
        }
    }
    assert!(in_rect(&k, &Vector2::new(0.1, 0.078), 0.0));
    assert!(!ok(0.0, k.y.lo - 1e-3));
    assert!(k.x.hi > 0.12 && k.y.hi > 0.1, "{k:?}");
    let lim =
        AdjustLimits::from_walk(&AdjustConfig::default(), &limits, &reach, &timing, 0.078).unwrap();
    assert_eq!(lim.reach_left, k);
    assert!((lim.cop.x.lo - (hoap2_sole().x_min + 0.01)).abs() < 1e-15);
    assert_eq!(lim.t_swing_min, limits.min_single_support);
    // Settings that cannot work name their field.
    for (cfg, name) in [
        (
            AdjustConfig {
                cop_margin_m: 0.04,
                ..AdjustConfig::default()
            },
            "cop_margin_m",
        ),
        (
            AdjustConfig {
                swing_stretch_max: 0.9,
                ..AdjustConfig::default()
            },
            "swing_stretch_max",
        ),
        (
            AdjustConfig {
                freeze_s: f64::NAN,
                ..AdjustConfig::default()
            },
            "freeze_s",
        ),
    ] {
        let e = AdjustLimits::from_walk(&cfg, &limits, &reach, &timing, 0.078).unwrap_err();
        assert!(e.to_string().contains(name), "{e}");
    }
}

#[test]
fn capture_allocates_nothing() {
    let lim = limits();
    let mut g = Lcg(3);
    let inputs: Vec<CaptureInput> = (0..2000).map(|_| random_input(&mut g)).collect();
    let mut acc = 0.0;
    let (_, n) = dcmwalk::alloc_count::count_in(|| {
        for x in &inputs {
            let c = capture(x, &lim);
            acc += c.footstep.r_sole_w.x + c.t_to_touch + c.gap;
        }
    });
    std::hint::black_box(acc);
    assert_eq!(n, 0, "capture allocated {n} times");
    assert!(dcmwalk::alloc_count::count_in(|| drop(std::hint::black_box(vec![1u8; 8]))).1 >= 1);
}

#[test]
fn a_push_while_standing_steps_its_way_and_captures() {
    let lim = limits();
    let feet = common::hoap2_initial_feet();
    let mid = feet.midpoint_w();
    // The recovery plan's offsets: a little behind and inside the footstep.
    let b = [
        Vector3::new(-0.005, -0.004, 0.0),
        Vector3::new(-0.005, 0.004, 0.0),
    ];
    let x0 = StandingInput {
        omega: OMEGA,
        xi_w: mid,
        feet,
        b_eos_w: b,
        t_shift: 0.05,
        t_swing: 0.2,
        t_touch_to_eos: 0.05,
    };
    // DCMs just beyond the toes and the heels (the soles span −40…58 mm), one a little to the
    // left, one to the right: the foot on that side stays, the other one steps.
    for (push, side, sign) in [
        (Vector3::new(0.06, 0.012, 0.0), Side::Right, 1.0),
        (Vector3::new(0.06, -0.012, 0.0), Side::Left, 1.0),
        (Vector3::new(-0.042, 0.012, 0.0), Side::Right, -1.0),
    ] {
        let x = StandingInput {
            xi_w: mid + push,
            ..x0
        };
        let c = standing_step(&x, &lim);
        assert_eq!(
            (c.reason, c.footstep.side),
            (AdjustReason::Standing, side),
            "{push:?}"
        );
        assert!(c.captured(), "{push:?}: {c:?}");
        let d = c.footstep.r_sole_w - feet.foot(side).r_sole_w;
        assert!(sign * d.x > 0.02, "{push:?}: {d:?}");
        // It captures: the constant CoP it needs is on the stance sole's C, and the DCM
        // integrated with it ends the segment at the footstep + b.
        let stance = feet.foot(side.other());
        let k = match side {
            Side::Left => 0,
            Side::Right => 1,
        };
        let input = CaptureInput {
            omega: OMEGA,
            xi_w: x.xi_w,
            stance: *stance,
            planned: *feet.foot(side),
            b_eos_w: b[k],
            t_since_lift: -x.t_shift,
            t_to_touch: c.t_to_touch,
            t_touch_to_eos: x.t_touch_to_eos,
        };
        let cop = cop_needed(&input, &c.footstep.r_sole_w, c.t_to_touch);
        assert!(
            in_rect(&lim.cop, &to_stance(stance, &cop), 1e-9),
            "{push:?}"
        );
        let end = integrate_dcm(&x.xi_w, &cop, c.t_to_touch + x.t_touch_to_eos);
        assert!((end - (c.footstep.r_sole_w + b[k])).xy().norm() < 1e-7);
        // The lift-off stays `t_shift` ahead: the swing is at least the shortest one.
        assert!(c.t_to_touch >= x.t_shift + lim.t_swing_min - 1e-12);
    }
    // Far beyond the toes: no single step captures; the step goes to the reach limit ahead.
    let far = StandingInput {
        xi_w: mid + Vector3::new(0.12, 0.0, 0.0),
        ..x0
    };
    let c = standing_step(&far, &lim);
    assert!(!c.captured() && c.reason == AdjustReason::Standing);
    let stance = feet.foot(c.footstep.side.other());
    let dx = c.footstep.r_sole_w.x - stance.r_sole_w.x;
    assert!((dx - lim.reach_left.x.hi).abs() < 1e-9, "{dx}");
}
