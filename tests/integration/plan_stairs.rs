//! Stairs of any riser (docs/walking.md "Stairs of any riser"): the stairs swing against finite
//! differences and its own end conditions, the edge clearance against an independent dense
//! box check, the CoM height per tread in the VRP waypoints, and the validation errors.

#[allow(unused_imports)]
use crate::common;

use crate::common::{hoap2_sole, hoap2_spec, walk, NJ, NV};
use dcmwalk::plan::walk_config::{
    leg_extension, resolve_nominal, swing_clearance, swing_height_for_clearance,
};
use dcmwalk::plan::*;
use nalgebra::Vector3;

fn resolve(text: &str) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    resolve_nominal::<NJ, NV>(hoap2_spec(), &walk(text))
}

/// The paper's stairs layout (as harness/tools/riser_sweep.py writes it): 70 mm steps, one
/// 0.10 × 0.10 m box per raised footstep, 9 mm ahead, at y = ±0.05 m; `head`: the `[walk]` lines.
fn stairs_toml(riser: f64, head: &str) -> String {
    const LEVELS: [u32; 15] = [0, 1, 2, 3, 4, 5, 6, 6, 5, 4, 3, 2, 1, 0, 0];
    let mut s = format!(
        "[walk]\nt_step = 0.8\nt_ds = 0.2\nswing_height = 0.01\ncrouch = \"deep\"\n{head}\n"
    );
    for k in 1..=16usize {
        let lvl = LEVELS[k.min(15) - 1] as f64;
        let x = 0.07 * k.min(15) as f64;
        let (side, y, by) = if k % 2 == 1 {
            ("left", 0.039, 0.05)
        } else {
            ("right", -0.039, -0.05)
        };
        s += &format!(
            "[[walk.footsteps]]\nside = \"{side}\"\nx = {x}\ny = {y}\nz = {}\n",
            riser * lvl
        );
        if lvl > 0.0 {
            s += &format!(
                "[[walk.terrain]]\ncentre = [{}, {by}, 0.0]\nsize = [0.1, 0.1]\nheight = {}\n",
                x + 0.009,
                riser * lvl
            );
        }
    }
    s
}

fn swing(from: Footstep, to: Footstep, profile: SwingProfile) -> SwingTrajectory {
    SwingTrajectory::planned(from, to, 2.0, 2.6, profile)
}

/// Independent of the library's separating-axis test (yaw 0 only): the sole's x and y
/// intervals against the box's; `Some(true)` = straddles an edge.
fn over_box_axis_aligned(r: &Vector3<f64>, b: &StairBox) -> Option<bool> {
    let sole = hoap2_sole();
    let (sx, sy) = (
        (r.x + sole.x_min, r.x + sole.x_max),
        (r.y + sole.y_min, r.y + sole.y_max),
    );
    let bx = (
        b.centre_w.x - 0.5 * b.size[0],
        b.centre_w.x + 0.5 * b.size[0],
    );
    let by = (
        b.centre_w.y - 0.5 * b.size[1],
        b.centre_w.y + 0.5 * b.size[1],
    );
    let overlap = sx.0 < bx.1 && bx.0 < sx.1 && sy.0 < by.1 && by.0 < sy.1;
    if !overlap {
        return None;
    }
    let inside =
        sx.0 >= bx.0 - 1e-9 && sx.1 <= bx.1 + 1e-9 && sy.0 >= by.0 - 1e-9 && sy.1 <= by.1 + 1e-9;
    Some(!inside)
}

/// Smallest sole height above a straddled box top over 20 001 samples (the box under the
/// lift-off sole excluded: it must only not be entered, `dense_margins`).
fn dense_edge_margin(s: &SwingTrajectory, boxes: &[StairBox]) -> f64 {
    dense_margins(s, boxes).0
}

/// (edge margin, smallest height above a box top the sole is fully over or lifts off from).
fn dense_margins(s: &SwingTrajectory, boxes: &[StairBox]) -> (f64, f64) {
    let n = 20_000;
    let (mut m, mut tread) = (f64::INFINITY, f64::INFINITY);
    for j in 0..=n {
        let t = s.t_lift + (s.t_touch - s.t_lift) * j as f64 / n as f64;
        let r = s.eval(t).r_w;
        for b in boxes {
            let lift_off_box = over_box_axis_aligned(&s.from.r_sole_w, b).is_some();
            match over_box_axis_aligned(&r, b) {
                Some(true) if !lift_off_box => m = m.min(r.z - b.top_z()),
                Some(_) => tread = tread.min(r.z - b.top_z()),
                None => {}
            }
        }
    }
    (m, tread)
}

/// A step up by two risers of 50 mm onto a box, as in the staggered layout.
fn step_up() -> (Footstep, Footstep, Vec<StairBox>) {
    let from = Footstep::new(Side::Left, Vector3::new(0.0, 0.039, 0.05));
    let to = Footstep::new(Side::Left, Vector3::new(0.14, 0.039, 0.15));
    let b = |x: f64, h: f64| StairBox {
        centre_w: Vector3::new(x + 0.009, 0.05, 0.0),
        size: [0.1, 0.1],
        height: h,
    };
    (from, to, vec![b(0.0, 0.05), b(0.14, 0.15)])
}

#[test]
fn stairs_swing_matches_its_derivatives_and_ends() {
    let (from, to, _) = step_up();
    let s = swing(from, to, SwingProfile::LiftAcrossLower { clearance: 0.02 });
    let h = 1e-6;
    let mut last = s.eval(s.t_lift);
    for j in 1..600 {
        let t = s.t_lift + j as f64 * 1e-3;
        let (m, c, p) = (s.eval(t - h), s.eval(t), s.eval(t + h));
        let v_fd = (p.r_w - m.r_w) / (2.0 * h);
        let a_fd = (p.v_w - m.v_w) / (2.0 * h);
        assert!(
            (v_fd - c.v_w).norm() < 1e-5,
            "t {t}: v {:?} fd {:?}",
            c.v_w,
            v_fd
        );
        assert!(
            (a_fd - c.a_w).norm() < 1e-3,
            "t {t}: a {:?} fd {:?}",
            c.a_w,
            a_fd
        );
        // Continuity over 1 ms: no jump in position or velocity beyond the bound of the rate.
        assert!((c.r_w - last.r_w).norm() < 1e-3 * 1.5, "t {t}");
        assert!((c.v_w - last.v_w).norm() < 1e-3 * 40.0, "t {t}");
        last = c;
    }
    for (t, f) in [(s.t_lift, &from), (s.t_touch, &to)] {
        let e = s.eval(t);
        assert!((e.r_w - f.r_sole_w).norm() < 1e-15);
        assert!(e.v_w.norm() < 1e-15 && e.a_w.norm() < 1e-12);
    }
    // Vertical lift over the first 20 % and vertical descent over the last 20 % of the swing;
    // the apex 20 mm above the higher tread in between.
    let dur = s.t_touch - s.t_lift;
    for j in 0..=100 {
        let u = j as f64 / 100.0;
        let e = s.eval(s.t_lift + u * dur);
        let hor = (e.r_w.xy()
            - if u <= 0.2 {
                from.r_sole_w.xy()
            } else {
                to.r_sole_w.xy()
            })
        .norm();
        if u <= 0.2 || u >= 0.8 {
            assert!(hor < 1e-15 && e.v_w.xy().norm() < 1e-12, "u {u}");
        }
        if (0.4..=0.6).contains(&u) {
            assert!((e.r_w.z - 0.17).abs() < 1e-12, "u {u}: {}", e.r_w.z);
        }
    }
}

#[test]
fn edge_clearance_is_achieved_against_the_boxes() {
    let c = 0.010;
    let lal = SwingProfile::LiftAcrossLower { clearance: 0.0 };
    // Up: the toe crosses the upper box's edge after the lift (u ≈ 0.42, at the apex), but the
    // heel is over the box's near edge until u ≈ 0.75, while the foot already descends (the
    // lower window starts at 0.6): more than c above the higher tread is needed.
    let (from, to, boxes) = step_up();
    let need = swing_height_for_clearance(&from, &to, lal, &boxes, c, &hoap2_sole());
    assert!(need > 1.2 * c && need < 2.0 * c, "{need}");
    let s = swing(from, to, SwingProfile::LiftAcrossLower { clearance: need });
    let dense = dense_edge_margin(&s, &boxes);
    assert!(dense >= c - 2e-4, "dense edge margin {dense}");
    assert!((swing_clearance(&s, &boxes, &hoap2_sole()).edge - c).abs() < 1e-9);
    // Approach from above: the first sample over the upper box is already c above its top.
    let dur = s.t_touch - s.t_lift;
    let first = (0..=20_000)
        .map(|j| s.eval(s.t_lift + dur * j as f64 / 20_000.0).r_w)
        .find(|r| over_box_axis_aligned(r, &boxes[1]).is_some())
        .unwrap();
    assert!(first.z >= boxes[1].top_z() + c - 2e-4, "{first:?}");

    // Down: the sole leaves the upper tread (only not to enter it) and passes the lower one's
    // edge ≥ 75 mm above it (the heel enters it while the foot descends): no height needed.
    let (down_from, down_to) = (
        Footstep {
            r_sole_w: Vector3::new(0.0, 0.039, 0.15),
            ..from
        },
        Footstep {
            r_sole_w: Vector3::new(0.14, 0.039, 0.05),
            ..to
        },
    );
    let b = |x: f64, h: f64| StairBox {
        centre_w: Vector3::new(x + 0.009, 0.05, 0.0),
        size: [0.1, 0.1],
        height: h,
    };
    let down_boxes = vec![b(0.0, 0.15), b(0.14, 0.05)];
    let need = swing_height_for_clearance(&down_from, &down_to, lal, &down_boxes, c, &hoap2_sole());
    assert_eq!(need, 0.0);
    let s = swing(down_from, down_to, lal);
    let (edge, tread) = dense_margins(&s, &down_boxes);
    assert!(edge > 0.07 && tread >= -1e-12, "{edge} {tread}");
    let lib = swing_clearance(&s, &down_boxes, &hoap2_sole());
    assert!(
        (lib.edge - edge).abs() < 1e-3 && lib.tread >= -1e-12,
        "{lib:?}"
    );

    // Forward lift from the lower tread: the sole moves off it at once (no clearance needed
    // there) and must still cross the upper edge c above it.
    let fl = SwingProfile::ForwardLift { clearance: 0.0 };
    let need = swing_height_for_clearance(&from, &to, fl, &boxes, c, &hoap2_sole());
    assert!(need >= c - 1e-9 && need < 2.0 * c, "{need}");
    let s = swing(from, to, fl.with_height(need));
    let (edge, tread) = dense_margins(&s, &boxes);
    assert!(edge >= c - 2e-4 && tread >= -1e-12, "{edge} {tread}");
    let low = swing(from, to, fl.with_height(need - 0.002));
    assert!(dense_edge_margin(&low, &boxes) < c - 1e-3);

    // Level step over a 15 mm bar between the feet: the bump height that clears it by 5 mm.
    let a = Footstep::new(Side::Right, Vector3::new(0.0, -0.039, 0.0));
    let b = Footstep::new(Side::Right, Vector3::new(0.2, -0.039, 0.0));
    let bar = vec![StairBox {
        centre_w: Vector3::new(0.1, -0.039, 0.0),
        size: [0.02, 0.2],
        height: 0.015,
    }];
    let need = swing_height_for_clearance(
        &a,
        &b,
        SwingProfile::Bump { height: 0.0 },
        &bar,
        0.005,
        &hoap2_sole(),
    );
    let s = swing(a, b, SwingProfile::Bump { height: need });
    let dense = dense_edge_margin(&s, &bar);
    assert!((dense - 0.005).abs() < 2e-4, "{need}: {dense}");
    // A sole that straddles an edge at touch-down cannot get clear at any height.
    let half_on = Footstep::new(Side::Left, Vector3::new(0.08, 0.039, 0.15));
    let inf = swing_height_for_clearance(
        &from,
        &half_on,
        SwingProfile::LiftAcrossLower { clearance: 0.0 },
        &boxes,
        c,
        &hoap2_sole(),
    );
    assert!(inf.is_infinite());
}

#[test]
fn walk_with_edge_clearance_and_tread_com_drop() {
    let riser = 0.04;
    let (r, plan) = resolve(&stairs_toml(
        riser,
        "edge_clearance = 0.01\ntread_com_drop = 1.0\n[walk.limits]\nmax_step_height = 0.2",
    ))
    .unwrap();
    let plan = plan.unwrap();
    // Every swing keeps its sole ≥ 10 mm above each edge it passes over, by the dense check.
    for (i, s) in plan.swings().iter().enumerate() {
        let m = dense_edge_margin(s, &r.terrain);
        assert!(m >= 0.01 - 2e-4, "footstep {}: {m}", i + 1);
    }
    // CoM drop: standing on a tread with the next swing from (up) or to (down) one riser lower,
    // the stance VRP is one riser lower than z̄ above the sole; level and end stances keep 0.
    let f = plan.footsteps();
    let wp = plan.waypoints();
    let z0 = wp[0].r_vrp_w.z - r.initial.right.r_sole_w.z;
    for i in 1..f.len() {
        let from = if i >= 2 {
            f[i - 2].r_sole_w.z
        } else {
            r.initial.foot(f[i].side).r_sole_w.z
        };
        let low = from.min(f[i].r_sole_w.z);
        let want_dz = -(f[i - 1].r_sole_w.z - low).max(0.0);
        assert!((r.timing[i - 1].com_dz - want_dz).abs() < 1e-12, "{i}");
        // Waypoint i (step i + 1) stands on footstep i: z̄ + dz above it (+ the CoM offset).
        let dz_wp = wp[i].r_vrp_w.z - f[i - 1].r_sole_w.z - z0;
        assert!((dz_wp - want_dz).abs() < 1e-12, "{i}: {dz_wp} vs {want_dz}");
    }
    assert!(r.timing.iter().any(|t| (t.com_dz + riser).abs() < 1e-12));
    // The DCM ends at rest on the final VRP: the end stance, z̄ above the ground.
    assert!((plan.final_dcm().z - wp[0].r_vrp_w.z).abs() < 1e-12);
    assert!(leg_extension(&plan, &r.reach).ratio <= 0.95);
    // The lower CoM gives the legs more reach than the paper's height (30 mm risers: near the
    // straight leg without the drop; 40 mm is out of reach without it).
    let lifted = "[walk.limits]\nmax_step_height = 0.2\nmax_leg_extension = 1.0";
    let ext = |text: &str| {
        let (r, p) = resolve(text).unwrap();
        let p = p.unwrap();
        (leg_extension(&p, &r.reach).ratio, r)
    };
    let (e0, r0) = ext(&stairs_toml(0.03, lifted));
    let (e1, _) = ext(&stairs_toml(
        0.03,
        &format!("tread_com_drop = 1.0\n{lifted}"),
    ));
    assert!(e0 > 0.97 && e1 < e0 - 0.05, "{e0} -> {e1}");
    assert!(r0.timing.iter().all(|t| t.com_dz == 0.0));
    let e = resolve(&stairs_toml(riser, lifted))
        .unwrap_err()
        .to_string();
    assert!(e.contains("out of reach"), "{e}");
}

#[test]
fn each_stairs_error_names_its_field_or_footstep() {
    let lifted = "[walk.limits]\nmax_step_height = 0.2\nmax_leg_extension = 1.0\n";
    let cases: Vec<(String, &[&str])> = vec![
        (
            stairs_toml(0.04, &format!("edge_clearance = 0.07\n{lifted}")),
            &["walk footstep 2", "edge_clearance", "limits.max_swing_height"],
        ),
        (
            stairs_toml(0.04, "edge_clearance = -0.01"),
            &["walk.edge_clearance", ">= 0"],
        ),
        (
            stairs_toml(0.04, "tread_com_drop = 1.5"),
            &["walk.tread_com_drop", "[0, 1]"],
        ),
        (
            stairs_toml(0.04, &format!("tread_com_drop = 1.0\n{lifted}max_com_offset = 0.03\n")),
            &["walk footstep 2", "limits.max_com_offset"],
        ),
        (
            "[walk]\npreset = \"paper_stairs\"\nedge_clearance = 0.01\n".to_string(),
            &["walk.preset", "edge_clearance"],
        ),
        (
            "[walk]\npreset = \"paper_stairs\"\ntread_com_drop = 0.5\n".to_string(),
            &["walk.preset", "tread_com_drop"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\nedge_clearance = -0.01\n[[walk.footsteps]]\nside = \"right\"\nx = 0.05\ny = -0.039\n".to_string(),
            &["walk footstep 1", "edge_clearance"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\ncom_dz = 0.5\n[[walk.footsteps]]\nside = \"right\"\nx = 0.05\ny = -0.039\n".to_string(),
            &["walk footstep 1", "max_com_offset"],
        ),
        // A sole half on its tread straddles the edge at lift-off: no height clears it.
        (
            "[walk]\nedge_clearance = 0.01\n[[walk.terrain]]\ncentre = [0.15, 0.05, 0.0]\nsize = [0.1, 0.1]\nheight = 0.02\n[[walk.footsteps]]\nside = \"left\"\nx = 0.07\ny = 0.039\nz = 0.02\n[[walk.footsteps]]\nside = \"right\"\nx = 0.07\ny = -0.039\n".to_string(),
            &["walk footstep 1", "cannot be met"],
        ),
    ];
    for (text, needles) in &cases {
        let e = match resolve(text) {
            Ok(_) => panic!("accepted: {text}"),
            Err(e) => e.to_string(),
        };
        for n in *needles {
            assert!(e.contains(n), "`{e}` lacks `{n}`");
        }
    }
}
