//! `[walk]` resolution and validation (src/plan/walk_config/): the presets are exactly the
//! paper's plans; a gait and a footstep list give the footsteps their definitions say
//! (independent arithmetic here); every validation error names its field or footstep.

#[allow(unused_imports)]
use crate::common;

use crate::common::{hoap2, hoap2_sole, hoap2_spec, walk, NJ, NV};
use dcmwalk::plan::walk_config::{resolve_nominal, sole_gap};
use dcmwalk::plan::*;
use nalgebra::Vector3;

fn resolve(w: &WalkConfig) -> Result<(ResolvedWalk, Option<Plan>), WalkError> {
    resolve_nominal::<NJ, NV>(hoap2_spec(), w)
}

fn err(toml_text: &str) -> String {
    match resolve(&walk(toml_text)) {
        Ok(_) => panic!("accepted: {toml_text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn presets_are_the_paper_plans() {
    let (r, plan) = resolve(&WalkConfig::default()).unwrap();
    let flat_steps = flat(&FlatParams::paper(r.initial)).unwrap();
    assert_eq!(r.preset, Some(Preset::PaperFlat));
    assert_eq!(r.footsteps, flat_steps);
    assert!(r.terrain.is_empty());
    let plan = plan.unwrap();
    let c0 = plan.initial_vrp();
    let direct = Plan::new(&r.params, &r.initial, &flat_steps, &c0).unwrap();
    assert_eq!(plan.duration(), direct.duration());
    assert_eq!(plan.phases(), direct.phases());
    assert_eq!(r.params, PlanParams::flat(r.params.z_bar, common::G));

    let (s, plan) = resolve(&WalkConfig::preset(Preset::PaperStairs)).unwrap();
    let sp = StairsParams::paper(s.initial, &common::hoap2_sole());
    assert_eq!(s.footsteps, stairs(&sp).unwrap());
    assert_eq!(s.terrain, stairs_boxes(&sp).unwrap());
    assert_eq!(s.params, PlanParams::stairs(s.params.z_bar, common::G));
    assert_eq!(plan.unwrap().n_steps(), 16);

    let (st, plan) = resolve(&WalkConfig::preset(Preset::Stand)).unwrap();
    assert!(st.is_stand() && plan.is_none());
}

#[test]
fn gait_footsteps_follow_their_definition() {
    // Backward, 4 steps of 0.05 m: footstep k at x_mid − 0.05 k on its side, then feet together.
    let (r, plan) = resolve(&walk(
        "[walk]\nn_steps = 4\nstep_length = -0.05\nt_step = 0.6\nt_ds = 0.15\n",
    ))
    .unwrap();
    let mid = r.initial.midpoint_w();
    let w = r.initial.left.r_sole_w.y - r.initial.right.r_sole_w.y;
    assert_eq!(r.footsteps.len(), 5);
    for (i, f) in r.footsteps.iter().enumerate() {
        let k = (i + 1).min(4) as f64;
        let side = if i % 2 == 0 { Side::Left } else { Side::Right };
        assert_eq!(f.side, side);
        let want = Vector3::new(mid.x - 0.05 * k, mid.y + side.sign() * 0.5 * w, mid.z);
        assert!((f.r_sole_w - want).norm() < 1e-12, "{i}: {f:?}");
        assert_eq!(f.yaw, 0.0);
    }
    // Timing: t_rest0 + t_blend_first + 5 periods ends the last exponential; + last blend.
    let plan = plan.unwrap();
    let s = plan.swings();
    assert!((s[0].t_lift - 1.05).abs() < 1e-12, "{}", s[0].t_lift);
    for (i, sw) in s.iter().enumerate() {
        assert!((sw.t_touch - sw.t_lift - (0.6 - 0.15)).abs() < 1e-12, "{i}");
    }

    // Turn in place, 4 × 22.5°: every footstep at distance w/2 from the start midpoint, the
    // feet together at 90° at the end.
    let (t, _) = resolve(&walk(
        "[walk]\nn_steps = 4\nyaw_per_step_deg = 22.5\nstep_width = 0.09\n",
    ))
    .unwrap();
    for (i, f) in t.footsteps.iter().enumerate() {
        let d = f.r_sole_w - t.initial.midpoint_w();
        assert!((d.norm() - 0.045).abs() < 1e-12, "{i}");
        let k = (i + 1).min(4) as f64;
        assert!((f.yaw - (22.5 * k).to_radians()).abs() < 1e-12, "{i}");
        // Left foot to the left of the turned frame: d ⟂ heading, on its side.
        let heading = Vector3::new(f.yaw.cos(), f.yaw.sin(), 0.0);
        assert!(d.dot(&heading).abs() < 1e-12);
    }
    assert_eq!(t.footsteps[0].side, Side::Left);
    // Stepping right: the right foot leads.
    let (sr, _) = resolve(&walk(
        "[walk]\nn_steps = 4\nlateral_step = -0.02\nstep_width = 0.09\n",
    ))
    .unwrap();
    assert_eq!(sr.footsteps[0].side, Side::Right);
}

#[test]
fn footstep_list_with_per_step_timing_and_derived_terrain() {
    let (r, plan) = resolve(&walk(
        r#"[walk]
t_step = 0.8
t_ds = 0.2
swing_height = 0.015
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
t_step = 1.0
[[walk.footsteps]]
side = "left"
x = 0.14
y = 0.039
z = 0.02
swing_height = 0.02
"#,
    ))
    .unwrap();
    assert!(r.world_frame);
    assert_eq!(r.footsteps.len(), 3);
    assert_eq!(r.timing[1].t_step, 1.0);
    assert_eq!(r.timing[0].t_step, 0.8);
    assert_eq!(
        r.timing[1].swing,
        SwingProfile::LiftAcrossLower { clearance: 0.015 }
    );
    assert_eq!(r.timing[0].swing, SwingProfile::Bump { height: 0.015 });
    assert_eq!(
        r.timing[2].swing,
        SwingProfile::LiftAcrossLower { clearance: 0.02 }
    );
    // One box under each raised footstep, covering its sole rectangle + 5 mm.
    assert_eq!(r.terrain.len(), 2);
    let b = r.terrain[0];
    assert!((b.height - 0.02).abs() < 1e-12);
    let sole = hoap2_sole();
    assert!((b.size[0] - (sole.x_max - sole.x_min + 0.01)).abs() < 1e-12);
    assert!((b.centre_w.x - (0.10 + 0.5 * (sole.x_min + sole.x_max))).abs() < 1e-12);
    // The longer step 2 shows in the timeline: its swing lasts 1.0 − 0.2 s.
    let s = plan.unwrap();
    let sw = s.swings();
    assert!((sw[1].t_touch - sw[1].t_lift - 0.8).abs() < 1e-12);
    assert!((sw[2].t_lift - sw[1].t_touch - 0.2).abs() < 1e-12);
}

#[test]
fn sole_gap_is_the_distance_of_the_rectangles() {
    let a = Footstep::new(Side::Left, Vector3::new(0.0, 0.039, 0.0));
    let b = Footstep::new(Side::Right, Vector3::new(0.0, -0.039, 0.0));
    let sole = hoap2_sole();
    assert!((sole_gap(&a, &b, &sole) - (0.078 - (sole.y_max - sole.y_min))).abs() < 1e-12);
    let c = Footstep::new(Side::Right, Vector3::new(0.0, 0.0, 0.0));
    assert!(sole_gap(&a, &c, &sole) < 0.0);
    // Ahead by more than the sole length: the gap is along x.
    let d = Footstep::new(Side::Right, Vector3::new(0.2, 0.039, 0.0));
    assert!((sole_gap(&a, &d, &sole) - (0.2 - (sole.x_max - sole.x_min))).abs() < 1e-12);
}

#[test]
fn each_error_names_its_field_or_footstep() {
    let cases: &[(&str, &[&str])] = &[
        (
            "[walk]\npreset = \"paper_flat\"\nn_steps = 3\n",
            &["walk.preset", "n_steps"],
        ),
        (
            "[walk]\nn_steps = 2\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\n",
            &["walk.footsteps", "n_steps"],
        ),
        ("[walk]\nt_step = 0.6\n", &["walk.n_steps"]),
        ("[walk]\nn_steps = 0\n", &["walk.n_steps"]),
        ("[walk]\nn_steps = 40\n", &["walk.n_steps", "capacity"]),
        (
            "[walk]\nn_steps = 3\nstep_length = 0.3\n",
            &["walk.step_length", "max_step_length"],
        ),
        (
            "[walk]\nn_steps = 3\nyaw_per_step_deg = 45\n",
            &["walk.yaw_per_step_deg"],
        ),
        (
            "[walk]\nn_steps = 3\nstep_width = 0.05\n",
            &["walk.step_width", "overlap"],
        ),
        (
            "[walk]\nn_steps = 3\nstep_width = 0.3\n",
            &["walk.step_width", "max_step_width"],
        ),
        (
            "[walk]\nn_steps = 3\nt_step = 0.24\nt_ds = 0.1\n",
            &["footstep 1", "timing does not fit"],
        ),
        (
            "[walk]\nn_steps = 3\nt_step = 0.5\nt_ds = 0.6\n",
            &["walk.t_ds", "shorter than t_step"],
        ),
        // Found by trying (issue 22): a walk-level value out of range names `walk.<key>`, not
        // a footstep; an empty footstep list is refused, not taken as "nothing given".
        ("[walk]\nn_steps = 3\nt_ds = -0.1\n", &["walk.t_ds", "> 0"]),
        ("[walk]\nn_steps = 3\nt_step = 0.0\n", &["walk.t_step", "> 0"]),
        ("[walk]\nfootsteps = []\n", &["walk.footsteps", "empty list"]),
        (
            "[walk]\nn_steps = 3\nswing_height = 0.2\n",
            &["walk.swing_height", "max_swing_height"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\nt_ds = -0.1\n",
            &["footstep 1", "t_ds"],
        ),
        (
            "[walk]\nn_steps = 3\nt_step = nan\n",
            &["walk.t_step", "not finite"],
        ),
        // Reach: a 0.16 m step passes the length limit but not the leg (raise the length limit).
        (
            "[walk]\nn_steps = 3\nstep_length = 0.2\n[walk.limits]\nmax_step_length = 0.5\n",
            &["footstep", "out of reach"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\n[[walk.footsteps]]\nside = \"left\"\nx = 0.1\ny = 0.039\n",
            &["footstep 2", "alternate"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.0\ny = -0.02\n",
            &["footstep 1", "overlap"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\nyaw_deg = 50\n",
            &["footstep 1", "max_step_yaw_deg"],
        ),
        (
            "[walk]\nterrain_from_footsteps = true\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\nz = 0.1\n",
            &["footstep 1", "max_step_height"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\nz = 0.02\n",
            &["footstep 1", "terrain under its sole"],
        ),
        (
            "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = inf\n",
            &["footstep 1", "`y`"],
        ),
        (
            "[walk]\nn_steps = 2\nterrain_from_footsteps = true\n[[walk.terrain]]\ncentre = [0.5, 0.0, 0.0]\nsize = [0.1, 0.1]\nheight = 0.02\n",
            &["walk.terrain_from_footsteps"],
        ),
        (
            "[walk]\nn_steps = 2\n[[walk.terrain]]\ncentre = [0.5, 0.0, 0.0]\nsize = [0.1, -0.1]\nheight = 0.02\n",
            &["walk.terrain", "box 1"],
        ),
        (
            "[walk]\nn_steps = 2\n[walk.limits]\nmax_leg_extension = 1.5\n",
            &["walk.limits.max_leg_extension"],
        ),
    ];
    for (text, want) in cases {
        let e = err(text);
        for w in *want {
            assert!(e.contains(w), "error {e:?} lacks {w:?} for {text:?}");
        }
    }
}

#[test]
fn unknown_walk_keys_are_refused_by_name() {
    #[derive(serde::Deserialize, Debug)]
    #[allow(dead_code)]
    struct F {
        walk: WalkConfig,
    }
    let e = toml::from_str::<F>("[walk]\nn_step = 3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("n_step"), "{e}");
    let e = toml::from_str::<F>("[walk]\npreset = \"paper_hills\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("paper_hills"), "{e}");
}

#[test]
fn leg_reach_is_the_models() {
    let model = hoap2();
    let s0 = common::crouch_state(&model, (-30.0, 60.0, -30.0));
    let r = LegReach::from_model::<NJ, NV>(&model, hoap2_spec().feet(), &s0).unwrap();
    // In the crouch (knee 60°, thigh and shank about equal) the hip-to-ankle distance is
    // about cos 30° of the straight leg; the hips stand above the feet, ~ ±39 mm apart.
    let hip_ankle = (r.hip_height - r.ankle_height).hypot(r.hip_ahead);
    let ratio = hip_ankle / r.leg_length;
    assert!(
        (ratio - 30f64.to_radians().cos()).abs() < 0.03,
        "{r:?} {ratio}"
    );
    assert!((r.hip_half_width - 0.039).abs() < 0.01, "{r:?}");
    assert!(r.leg_length > 0.15 && r.leg_length < 0.30, "{r:?}");
}

#[test]
fn rest_s_stands_that_long_before_the_first_step() {
    // The same gait with 10 s at rest instead of the default 0.4 s: every phase after the rest
    // starts 9.6 s later, the plan lasts 9.6 s longer, the footsteps are the same.
    let gait = "[walk]\nn_steps = 4\nstep_length = 0.05\n";
    let (r0, p0) = resolve(&walk(gait)).unwrap();
    let (r1, p1) = resolve(&walk(&format!("{gait}rest_s = 10.0\n"))).unwrap();
    let (p0, p1) = (p0.unwrap(), p1.unwrap());
    assert_eq!(r0.params.t_rest0, 0.4);
    assert_eq!(r1.params.t_rest0, 10.0);
    assert_eq!(r0.footsteps, r1.footsteps);
    assert!((p1.duration() - p0.duration() - 9.6).abs() < 1e-12);
    // At rest until 10 s: the reference VRP stays on the initial CoM, then it moves.
    let c0 = p1.initial_vrp();
    for t in [0.0, 5.0, 9.99] {
        assert!((p1.sample(t).r_vrp_w - c0).norm() < 1e-12, "t = {t}");
    }
    for (a, b) in [(0.5, 10.1), (1.0, 10.6), (2.0, 11.6)] {
        let (s0, s1) = (p0.sample(a), p1.sample(b));
        assert!((s0.r_vrp_w - s1.r_vrp_w).norm() < 1e-9, "t = {a} / {b}");
    }
    // Bad values name the field; a preset is exactly the paper's walk.
    for bad in ["-0.1", "nan", "3600.5", "inf"] {
        let e = err(&format!("{gait}rest_s = {bad}\n"));
        assert!(e.contains("rest_s"), "{bad}: {e}");
    }
    let e = err("[walk]\npreset = \"paper_flat\"\nrest_s = 2.0\n");
    assert!(e.contains("walk.rest_s"), "{e}");
}

#[test]
fn footsteps_on_the_ground_accept_soles_sunk_into_a_soft_floor() {
    // A walk file's ground footsteps are at z = 0; the daemon resolves the walk from the
    // measured soles, which a soft contact leaves below that (MuJoCo: 0.12 mm for HOAP-2).
    let w = walk(
        "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.05\ny = 0.039\nz = 0.0\n\
         [[walk.footsteps]]\nside = \"right\"\nx = 0.10\ny = -0.039\nz = 0.0\n",
    );
    let (r, _) = resolve(&w).unwrap();
    let mut sunk = r.initial;
    sunk.left.r_sole_w.z -= 1.2e-4;
    sunk.right.r_sole_w.z -= 1.2e-4;
    let again = w
        .resolve(&sunk, (r.params.z_bar, r.params.g), &r.reach)
        .unwrap();
    assert_eq!(again.footsteps.len(), r.footsteps.len());
    // 2 mm below is no longer the same floor: the ground footstep is refused, naming it.
    let mut deep = r.initial;
    deep.left.r_sole_w.z -= 2e-3;
    deep.right.r_sole_w.z -= 2e-3;
    let e = w
        .resolve(&deep, (r.params.z_bar, r.params.g), &r.reach)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("footstep 1") && e.contains("terrain under its sole"),
        "{e}"
    );
}

/// `dcmwalk plan ARGS`: (exit code, stderr).
fn dcmwalk_plan(args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dcmwalk"))
        .arg("plan")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dcmwalk");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The CLI's errors are typed, each kind with its exit code: 4 a refused walk (one line naming
/// the field), 3 a file that cannot be read or parsed, 1 a bad robot description, 2 usage.
#[test]
fn dcmwalk_plan_exit_codes_name_the_cause() {
    let dir = std::env::temp_dir().join(format!("plan-exit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gait = dir.join("empty.toml");
    std::fs::write(&gait, "[walk]\nfootsteps = []\n").unwrap();
    let (code, err) = dcmwalk_plan(&["--config", gait.to_str().unwrap()]);
    assert_eq!(code, 4, "{err}");
    assert!(
        err.starts_with("error: walk.footsteps: an empty list") && err.lines().count() == 1,
        "{err}"
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[walk\n").unwrap();
    let (code, err) = dcmwalk_plan(&["--config", bad.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    let (code, err) = dcmwalk_plan(&["--config", "no/such/gait.toml"]);
    assert!(code == 3 && err.contains("no/such/gait.toml"), "{err}");
    let (code, err) = dcmwalk_plan(&["--robot", "no/such/robot.toml"]);
    assert!(code == 1 && err.contains("no/such/robot.toml"), "{err}");
    let (code, _) = dcmwalk_plan(&["--config", gait.to_str().unwrap(), "flat"]);
    assert_eq!(code, 2);
    let (code, _) = dcmwalk_plan(&["--bogus"]);
    assert_eq!(code, 2, "clap's usage error");
    std::fs::remove_dir_all(&dir).ok();
}
