//! The feet's sole rectangle and μ come from the robot description (`[[contacts]]`), one place,
//! through the robot spec: HOAP-2's description with G1's sole rectangle (`models/g1.toml`:
//! x −0.05…0.12, y ±0.025 m; HOAP-2's: x −0.040…0.058, y ±0.0315 m) reaches the footstep rules,
//! the walk's JSON, the derived terrain and the distribution's CoP report — on HOAP-2's model and
//! crouch, so that only the sole differs. The oracles are the rectangles' own arithmetic. Also:
//! the description's contact checks (a bad sole or μ is refused there, naming the field).
#[allow(unused_imports)] // the shared helpers' re-exports this test does not use
use crate::common;

use crate::common::{crouch_state, hoap2, hoap2_sole, hoap2_spec, walk, NJ, NV};
use dcmwalk::contact::{FootContact, SoleRect};
use dcmwalk::control::ControlConfig;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario, SetupError};
use dcmwalk::plan::walk_config::{resolve_nominal, sole_gap};
use dcmwalk::plan::WalkConfig;
use dcmwalk::robot::{RobotDescription, RobotSpec, HOAP2_TOML};
use serde_json::json;

fn g1_feet() -> FootContact {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/g1.toml");
    RobotDescription::load(path)
        .and_then(|r| r.foot_contact())
        .expect("models/g1.toml gives the feet's contact")
}

/// HOAP-2's description text with the feet's sole rectangle `s`.
fn hoap2_toml_with_sole(s: &SoleRect) -> String {
    let mut text = HOAP2_TOML.to_string();
    for (k, v) in [
        ("x_min_m = -0.040", format!("x_min_m = {:?}", s.x_min)),
        ("x_max_m = 0.058", format!("x_max_m = {:?}", s.x_max)),
        ("y_min_m = -0.0315", format!("y_min_m = {:?}", s.y_min)),
        ("y_max_m = 0.0315", format!("y_max_m = {:?}", s.y_max)),
    ] {
        text = text.replace(k, &v);
    }
    text
}

/// HOAP-2's spec with the feet's sole rectangle `s`.
fn hoap2_with_sole(s: &SoleRect) -> RobotSpec<NJ> {
    let d = RobotDescription::from_toml_str(&hoap2_toml_with_sole(s)).expect("a valid sole");
    RobotSpec::from_model(d, hoap2()).expect("HOAP-2's spec")
}

/// A sole rectangle symmetric about its x axis.
fn rect(x_min: f64, x_max: f64, half_width: f64) -> SoleRect {
    SoleRect {
        x_min,
        x_max,
        y_min: -half_width,
        y_max: half_width,
    }
}

/// A 60 mm wide gait: G1's soles (50 mm wide) leave a 10 mm gap, HOAP-2's (63 mm) overlap.
fn narrow_gait() -> WalkConfig {
    WalkConfig {
        n_steps: Some(2),
        step_length: Some(0.04),
        step_width: Some(0.06),
        ..Default::default()
    }
}

#[test]
fn the_descriptions_give_their_own_soles() {
    let g1 = g1_feet();
    assert_eq!((g1.sole, g1.friction_mu), (rect(-0.05, 0.12, 0.025), 1.0));
    let h = hoap2_sole();
    assert_eq!(h, rect(-0.040, 0.058, 0.0315));
    // The spec's feet are the description's (no copy of the numbers).
    assert_eq!(hoap2_spec().feet().contact.sole, h);
    assert_eq!(hoap2_with_sole(&g1.sole).feet().contact.sole, g1.sole);
}

#[test]
fn the_walk_takes_the_sole_of_its_spec() {
    let g1 = g1_feet();
    let g1_spec = hoap2_with_sole(&g1.sole);
    let e = resolve_nominal::<NJ, NV>(hoap2_spec(), &narrow_gait())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("step_width") && e.contains("0.063 m wide"),
        "{e}"
    );
    let (r, plan) = resolve_nominal::<NJ, NV>(&g1_spec, &narrow_gait()).unwrap();
    assert!(plan.is_some());
    assert_eq!(r.reach.sole, g1.sole);
    let n = r.footsteps.len();
    let gap = sole_gap(&r.footsteps[n - 1], &r.footsteps[n - 2], &g1.sole);
    assert!((gap - (0.06 - 0.05)).abs() < 1e-12, "{gap}");

    // Terrain derived from raised footsteps (harness/gaits/footsteps_up.toml): G1's longer sole
    // on footstep 1 (x = 0.06 m, front edge at 0.18 m) would stand on the box of footstep 3
    // (x = 0.20 m, from 0.20 − 0.055 m); HOAP-2's (to 0.118 m) does not.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("harness/gaits/footsteps_up.toml");
    let up = walk(&std::fs::read_to_string(path).expect("gait file"));
    assert!(resolve_nominal::<NJ, NV>(hoap2_spec(), &up).is_ok());
    let e = resolve_nominal::<NJ, NV>(&g1_spec, &up)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("footstep 1") && e.contains("terrain under its sole is at 0.0200 m"),
        "{e}"
    );
    // A smaller sole (synthetic) fits where HOAP-2's does: its boxes are smaller.
    for sole in [rect(-0.03, 0.05, 0.02), hoap2_sole()] {
        let (r, _) = resolve_nominal::<NJ, NV>(&hoap2_with_sole(&sole), &up).unwrap();
        // The box under footstep 2 (x = 0.13 m) covers its sole + the 5 mm margin.
        let b = r.terrain[0];
        assert!(
            (b.size[0] - (sole.x_max - sole.x_min + 0.01)).abs() < 1e-12,
            "{:?}",
            b.size
        );
        assert!((b.size[1] - (sole.y_max - sole.y_min + 0.01)).abs() < 1e-12);
        assert!((b.centre_w.x - (0.13 + 0.5 * (sole.x_min + sole.x_max))).abs() < 1e-12);
    }
}

/// The controller on `spec` in the paper's crouch with `walk` (`None`: standing).
fn controller(
    spec: &RobotSpec<NJ>,
    walk: Option<WalkConfig>,
) -> Result<Controller<NJ, NV>, SetupError> {
    let s0 = crouch_state(spec.model(), (-30.0, 60.0, -30.0));
    let cfg = ControllerConfig {
        control: ControlConfig::default(),
        scenario: Scenario::Stand,
        walk,
        fitted_timing: None,
    };
    Controller::<NJ, NV>::new(spec, cfg, &s0)
}

/// One standing tick on `spec`; the report's right-foot CoP (sole frame) and margin.
fn stand_tick(spec: &RobotSpec<NJ>) -> ([f64; 2], f64) {
    let mut c = controller(spec, None).expect("setup");
    let s0 = crouch_state(c.model(), (-30.0, 60.0, -30.0));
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
fn the_distribution_reports_against_the_spec_sole() {
    let g1 = g1_feet();
    let (cop_h, m_h) = stand_tick(hoap2_spec());
    let (cop_g, m_g) = stand_tick(&hoap2_with_sole(&g1.sole));
    // Same robot, same state: the same CoP; only the rectangle it is measured against differs.
    assert!((cop_h[0] - cop_g[0]).abs() < 1e-12 && (cop_h[1] - cop_g[1]).abs() < 1e-12);
    assert!((m_h - margin(cop_h, &hoap2_sole())).abs() < 1e-12, "{m_h}");
    assert!((m_g - margin(cop_g, &g1.sole)).abs() < 1e-12, "{m_g}");
    assert!((m_h - m_g).abs() > 1e-3, "{m_h} vs {m_g}");
}

#[test]
fn a_bad_sole_or_mu_is_refused_by_the_description() {
    let refused = |text: String| match RobotDescription::from_toml_str(&text) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    let e = refused(HOAP2_TOML.replacen("x_min_m = -0.040", "x_min_m = 0.01", 1));
    assert!(
        e.contains("`contacts[0].x_min_m`") && e.contains("must contain the sole frame origin"),
        "{e}"
    );
    let e = refused(HOAP2_TOML.replacen("y_max_m = 0.0315", "y_max_m = nan", 1));
    assert!(
        e.contains("`contacts[0].y_max_m`") && e.contains("finite"),
        "{e}"
    );
    let e = refused(HOAP2_TOML.replacen("friction_mu = 1.0", "friction_mu = 0.0", 1));
    assert!(
        e.contains("`contacts[0].friction_mu`") && e.contains("> 0"),
        "{e}"
    );
}

#[test]
fn the_controller_plans_with_its_spec_sole() {
    // The narrow gait, resolved at the hand-over.
    let e = controller(hoap2_spec(), Some(narrow_gait()))
        .err()
        .expect("HOAP-2's soles overlap");
    assert!(e.to_string().contains("0.063 m wide"), "{e}");
    let c =
        controller(&hoap2_with_sole(&g1_feet().sole), Some(narrow_gait())).expect("G1's soles fit");
    assert_eq!(c.plan().map(|p| p.n_steps()), Some(3));
}

/// `RobotDescription::foot_contact`'s refusal of a (valid) description.
fn foot_contact_err(text: &str) -> String {
    assert_ne!(text, HOAP2_TOML, "not edited");
    let r = RobotDescription::from_toml_str(text).expect("the description itself is valid");
    r.foot_contact().expect_err("must be refused").to_string()
}

#[test]
fn the_feet_must_agree_and_be_symmetric() {
    let left = "frame = \"l_sole\"\nx_min_m = -0.040\nx_max_m = 0.058";
    let e = foot_contact_err(&HOAP2_TOML.replacen(left, &left.replace("0.058", "0.060"), 1));
    assert!(e.contains("`contacts[1]`") && e.contains("differs"), "{e}");
    let mu = "friction_mu = 1.0\n\n# End";
    let e = foot_contact_err(&HOAP2_TOML.replacen(mu, &mu.replace("1.0", "0.8"), 1));
    assert!(e.contains("`contacts[1]`") && e.contains("differs"), "{e}");
    let e = foot_contact_err(&HOAP2_TOML.replace("y_min_m = -0.0315", "y_min_m = -0.0300"));
    assert!(
        e.contains("`contacts[0].y_min_m`") && e.contains("symmetric"),
        "{e}"
    );
    // A foot that is not a contact frame is refused by the description itself.
    let text = HOAP2_TOML.replacen("frame = \"l_sole\"", "frame = \"l_foot\"", 1);
    let e = RobotDescription::from_toml_str(&text)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("end_effectors.feet[1]") && e.contains("not a frame of [[contacts]]"),
        "{e}"
    );
}

/// `dcmwalk plan ARGS` from the package root: (success, stdout, stderr).
fn dcmwalk_plan(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dcmwalk"))
        .arg("plan")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dcmwalk");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.success(), text(&out.stdout), text(&out.stderr))
}

#[test]
fn dcmwalk_plan_takes_the_sole_of_its_robot_description() {
    let sole_of = |args: &[&str]| {
        let (ok, out, err) = dcmwalk_plan(args);
        assert!(ok, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
        v["sole"].clone()
    };
    let hoap2 = json!({"x_min": -0.04, "x_max": 0.058, "half_width": 0.0315});
    assert_eq!(sole_of(&["flat", "--json"]), hoap2);
    // A description with longer soles (HOAP-2's URDF; G1 is loaded from its description:
    // harness/tests/test_robots.py).
    let dir = std::env::temp_dir().join(format!("plan-sole-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let long = dir.join("hoap2_long_soles.toml");
    let urdf = common::urdf_path();
    std::fs::write(
        &long,
        HOAP2_TOML
            .replace("x_max_m = 0.058", "x_max_m = 0.07")
            .replace(
                "urdf = \"hoap2.urdf\"",
                &format!("urdf = {:?}", urdf.display().to_string()),
            ),
    )
    .unwrap();
    assert_eq!(
        sole_of(&["flat", "--robot", long.to_str().unwrap(), "--json"]),
        json!({"x_min": -0.04, "x_max": 0.07, "half_width": 0.0315})
    );
    std::fs::remove_dir_all(&dir).ok();
    let (ok, _, err) = dcmwalk_plan(&["flat", "--robot", "no/such.toml"]);
    assert!(!ok && err.contains("no/such.toml"), "{err}");
}
