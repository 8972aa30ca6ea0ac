//! The feet's sole rectangle and μ come from the robot description (`[[contacts]]`), one place:
//! another robot's sole (G1's, `models/g1.toml`) given to the walk resolution and the controller
//! reaches the footstep rules, the walk's JSON, the derived terrain and the distribution's CoP
//! report — on HOAP-2's model and crouch, so that only the sole differs (G1's: x −0.05…0.12,
//! y ±0.025 m; HOAP-2's: x −0.040…0.058, y ±0.0315 m). The oracles are the rectangles' own
//! arithmetic. Also: the description's contact checks, and the controller's refusal of a bad
//! sole or μ.
#[allow(unused_imports)] // the shared helpers' re-exports this test does not use
mod common;

use common::{crouch_state, hoap2, hoap2_sole, NJ, NV};
use dcmwalk::contact::{FootContact, SoleRect};
use dcmwalk::control::ControlConfig;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::walk_config::{resolve_nominal, sole_gap};
use dcmwalk::plan::WalkConfig;
use dcmwalk::robot::{RobotDescription, HOAP2_TOML};
use serde_json::json;

fn g1_feet() -> FootContact {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/g1.toml");
    RobotDescription::load(path)
        .and_then(|r| r.foot_contact())
        .expect("models/g1.toml gives the feet's contact")
}

fn walk(toml_text: &str) -> WalkConfig {
    #[derive(serde::Deserialize)]
    struct F {
        walk: WalkConfig,
    }
    toml::from_str::<F>(toml_text).expect("valid TOML").walk
}

#[test]
fn the_descriptions_give_their_own_soles() {
    let g1 = g1_feet();
    let want = SoleRect {
        x_min: -0.05,
        x_max: 0.12,
        y_min: -0.025,
        y_max: 0.025,
    };
    assert_eq!((g1.sole, g1.friction_mu), (want, 1.0));
    let h = hoap2_sole();
    let want = SoleRect {
        x_min: -0.040,
        x_max: 0.058,
        y_min: -0.0315,
        y_max: 0.0315,
    };
    assert_eq!(h, want);
    // The library's HOAP-2 default is the description's (no copy of the numbers).
    assert_eq!(FootContact::hoap2().unwrap().sole, h);
    assert_eq!(ControlConfig::default().sole, h);
    assert_eq!(ControlConfig::default().with_feet(&g1).sole, g1.sole);
}

#[test]
fn the_walk_takes_the_sole_it_is_given() {
    let model = hoap2();
    let g1 = g1_feet();
    // A 60 mm wide gait: G1's soles (50 mm wide) leave a 10 mm gap, HOAP-2's (63 mm) overlap.
    let narrow = WalkConfig {
        n_steps: Some(2),
        step_length: Some(0.04),
        step_width: Some(0.06),
        ..Default::default()
    };
    let e = resolve_nominal::<NJ, NV>(&model, &narrow, &hoap2_sole())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("step_width") && e.contains("0.063 m wide"),
        "{e}"
    );
    let (r, plan) = resolve_nominal::<NJ, NV>(&model, &narrow, &g1.sole).unwrap();
    assert!(plan.is_some());
    let j = r.to_json(plan.as_ref());
    assert_eq!(
        j["sole"],
        json!({"x_min": -0.05, "x_max": 0.12, "half_width": 0.025})
    );
    let n = r.footsteps.len();
    let gap = sole_gap(&r.footsteps[n - 1], &r.footsteps[n - 2], &g1.sole);
    assert!((gap - (0.06 - 0.05)).abs() < 1e-12, "{gap}");

    // Terrain derived from raised footsteps: G1's longer sole on footstep 1 (front edge at
    // x = 0.15 m) would stand on the box of footstep 3 (from x = 0.14 − 0.055 m); HOAP-2's
    // (to x = 0.088 m) does not.
    let up = walk(
        r#"[walk]
t_step = 0.8
t_ds = 0.2
terrain_from_footsteps = true
[[walk.footsteps]]
side = "left"
x = 0.03
y = 0.039
[[walk.footsteps]]
side = "right"
x = 0.10
y = -0.039
z = 0.02
[[walk.footsteps]]
side = "left"
x = 0.14
y = 0.039
z = 0.02
"#,
    );
    assert!(resolve_nominal::<NJ, NV>(&model, &up, &hoap2_sole()).is_ok());
    let e = resolve_nominal::<NJ, NV>(&model, &up, &g1.sole)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("footstep 1") && e.contains("terrain under its sole is at 0.0200 m"),
        "{e}"
    );
    // A smaller sole (synthetic) fits where HOAP-2's does: its boxes are smaller.
    let small = SoleRect {
        x_min: -0.03,
        x_max: 0.05,
        y_min: -0.02,
        y_max: 0.02,
    };
    for (sole, len) in [(small, 0.08), (hoap2_sole(), 0.098)] {
        let (r, _) = resolve_nominal::<NJ, NV>(&model, &up, &sole).unwrap();
        // The box under footstep 2 covers its sole + the 5 mm margin.
        let b = r.terrain[0];
        assert!((b.size[0] - (len + 0.01)).abs() < 1e-12, "{:?}", b.size);
        assert!((b.size[1] - (sole.y_max - sole.y_min + 0.01)).abs() < 1e-12);
        assert!((b.centre_w.x - (0.10 + 0.5 * (sole.x_min + sole.x_max))).abs() < 1e-12);
    }
}

/// One standing tick with `control`; the report's right-foot CoP (sole frame) and margin.
fn stand_tick(control: ControlConfig) -> ([f64; 2], f64) {
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let cfg = ControllerConfig {
        control,
        scenario: Scenario::Stand,
        ..Default::default()
    };
    let mut c = Controller::<NJ, NV>::new(model, cfg, &s0).expect("setup");
    c.tick(0.0, &s0).expect("tick");
    let f = c.report().foot_right;
    let cop = f.cop_sole_m.expect("loaded foot");
    ([cop.x, cop.y], f.cop_margin_m.expect("loaded foot"))
}

fn margin(cop: [f64; 2], s: &SoleRect) -> f64 {
    (cop[0] - s.x_min)
        .min(s.x_max - cop[0])
        .min(cop[1] - s.y_min)
        .min(s.y_max - cop[1])
}

#[test]
fn the_distribution_reports_against_the_configured_sole() {
    let g1 = g1_feet();
    let (cop_h, m_h) = stand_tick(ControlConfig::default());
    let (cop_g, m_g) = stand_tick(ControlConfig::default().with_feet(&g1));
    // Same robot, same state: the same CoP; only the rectangle it is measured against differs.
    assert!((cop_h[0] - cop_g[0]).abs() < 1e-12 && (cop_h[1] - cop_g[1]).abs() < 1e-12);
    assert!((m_h - margin(cop_h, &hoap2_sole())).abs() < 1e-12, "{m_h}");
    assert!((m_g - margin(cop_g, &g1.sole)).abs() < 1e-12, "{m_g}");
    assert!((m_h - m_g).abs() > 1e-3, "{m_h} vs {m_g}");
}

#[test]
fn the_controller_refuses_a_bad_sole_or_mu() {
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let setup = |control: ControlConfig| {
        let cfg = ControllerConfig {
            control,
            ..Default::default()
        };
        match Controller::<NJ, NV>::new(hoap2(), cfg, &s0) {
            Ok(_) => panic!("accepted"),
            Err(e) => e.to_string(),
        }
    };
    let mut c = ControlConfig::default();
    c.sole.x_min = 0.01;
    let e = setup(c);
    assert!(e.contains("must contain the sole frame origin"), "{e}");
    c = ControlConfig::default();
    c.sole.y_max = f64::NAN;
    assert!(setup(c).contains("bounds must be finite"));
    c = ControlConfig::default();
    c.friction_mu = 0.0;
    assert!(setup(c).contains("friction_mu = 0: must be finite and > 0"));
}

/// `RobotDescription::foot_contact` on HOAP-2's file with one edit.
fn foot_contact_err(old: &str, new: &str) -> String {
    let text = HOAP2_TOML.replacen(old, new, 1);
    assert_ne!(text, HOAP2_TOML, "edit {old:?} not found");
    let r = RobotDescription::from_toml_str(&text).expect("the description itself is valid");
    r.foot_contact().expect_err("must be refused").to_string()
}

#[test]
fn the_feet_must_agree_and_be_symmetric() {
    let left = "frame = \"l_sole\"\nx_min_m = -0.040\nx_max_m = 0.058";
    let e = foot_contact_err(
        left,
        "frame = \"l_sole\"\nx_min_m = -0.040\nx_max_m = 0.060",
    );
    assert!(e.contains("`contacts[1]`") && e.contains("differs"), "{e}");
    let e = foot_contact_err("friction_mu = 1.0\n\n# End", "friction_mu = 0.8\n\n# End");
    assert!(e.contains("`contacts[1]`") && e.contains("differs"), "{e}");
    let both = |t: &str| t.replace("y_min_m = -0.0315", "y_min_m = -0.0300");
    let text = both(HOAP2_TOML);
    let e = RobotDescription::from_toml_str(&text)
        .unwrap()
        .foot_contact()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`contacts[0].y_min_m`") && e.contains("symmetric"),
        "{e}"
    );
    let text = HOAP2_TOML
        .replacen("frame = \"l_sole\"", "frame = \"l_foot\"", 1)
        .replace(
            "feet = [\"r_sole\", \"l_sole\"]",
            "feet = [\"r_sole\", \"l_foot\"]",
        );
    let e = RobotDescription::from_toml_str(&text)
        .unwrap()
        .foot_contact()
        .unwrap_err()
        .to_string();
    assert!(e.contains("no entry for the sole frame `l_sole`"), "{e}");
}

#[test]
fn the_controller_plans_with_its_configured_sole() {
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    // The 60 mm gait of `the_walk_takes_the_sole_it_is_given`, resolved at the hand-over.
    let narrow = WalkConfig {
        n_steps: Some(2),
        step_length: Some(0.04),
        step_width: Some(0.06),
        ..Default::default()
    };
    let setup = |control: ControlConfig| {
        let cfg = ControllerConfig {
            control,
            walk: Some(narrow.clone()),
            ..Default::default()
        };
        Controller::<NJ, NV>::new(hoap2(), cfg, &s0)
    };
    let e = setup(ControlConfig::default())
        .err()
        .expect("HOAP-2's soles overlap");
    assert!(e.to_string().contains("0.063 m wide"), "{e}");
    let c = setup(ControlConfig::default().with_feet(&g1_feet())).expect("G1's soles fit");
    assert_eq!(c.plan().map(|p| p.n_steps()), Some(3));
}
