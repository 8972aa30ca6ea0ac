//! The plan-time timing fit (`dcmwalk::plan::fit`, docs/limits.md "At plan time"): the joint
//! speeds the plan needs against finite differences of its postures; the paper's flat and
//! stairs walks fitted inside 0.85 of every speed limit with only their single supports
//! stretched (10 ms grid); a walk that cannot fit and one beyond a position limit refused at
//! load naming the footstep and the joint (the library's error, `dcmwalk plan`'s exit code 4);
//! the controller's plan fitted with `robust` and as given with `paper`.
#[allow(unused_imports)]
use crate::common;

use crate::common::{crouch_state, hoap2, hoap2_spec, NJ, NV};
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::fit::{fit_nominal, FIT_SPEED_RATIO};
use dcmwalk::plan::joint_use::{plan_motion, JointUseError};
use dcmwalk::plan::walk_config::resolve_nominal;
use dcmwalk::plan::{Preset, WalkConfig, WalkError};
use dcmwalk::robot::{RobotDescription, RobotSpec};

fn fitted(
    spec: &RobotSpec<NJ>,
    preset: Preset,
) -> (
    dcmwalk::plan::ResolvedWalk,
    Result<Option<dcmwalk::plan::fit::TimingFit<NJ>>, WalkError>,
) {
    let (mut r, _) = resolve_nominal::<NJ, NV>(spec, &WalkConfig::preset(preset)).unwrap();
    let fit = fit_nominal::<NJ, NV>(spec, &mut r, true, true);
    (r, fit)
}

/// The speeds of the posture solve are the rates of its postures: central differences of the
/// joint angles at 1 ms over the paper's flat walk agree with the Jacobian's speeds.
#[test]
fn joint_speeds_are_the_rates_of_the_postures() {
    let spec = hoap2_spec();
    let (_, plan) = resolve_nominal::<NJ, NV>(spec, &WalkConfig::default()).unwrap();
    let plan = plan.unwrap();
    let state0 = spec.standing::<NV>(spec.default_crouch());
    let dt = 1e-3;
    let mut th = Vec::new();
    let mut thd = Vec::new();
    plan_motion::<NJ, NV>(
        spec.model(),
        spec.feet().frames,
        &plan,
        &state0,
        dt,
        |_, s| {
            th.push(s.theta);
            thd.push(s.theta_dot);
        },
    )
    .unwrap();
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for i in 1..th.len() - 1 {
        let fd = (th[i + 1] - th[i - 1]) / (2.0 * dt);
        worst = worst.max((fd - thd[i]).amax());
        peak = peak.max(thd[i].amax());
    }
    eprintln!("speeds vs central differences: worst {worst:.4} rad/s of peak {peak:.2} rad/s");
    assert!(
        peak > 5.0,
        "the paper's walk needs > 5 rad/s somewhere ({peak})"
    );
    assert!(worst < 0.02 * peak, "{worst} rad/s off (peak {peak})");
}

/// A sole on a chain of fewer than 6 joints (here the right shank: 4) cannot be posed: refused
/// naming the sole and its chain's length (the count is the robot's, not a number in the code).
#[test]
fn a_leg_of_fewer_than_six_joints_is_refused_naming_the_sole() {
    let spec = hoap2_spec();
    let (_, plan) = resolve_nominal::<NJ, NV>(spec, &WalkConfig::default()).unwrap();
    let state0 = spec.standing::<NV>(spec.default_crouch());
    let model = spec.model();
    let soles = [model.frame_id("r_shank").unwrap(), spec.feet().frames[1]];
    let e =
        plan_motion::<NJ, NV>(model, soles, &plan.unwrap(), &state0, 1e-3, |_, _| {}).unwrap_err();
    assert_eq!(e, JointUseError::LegJoints { sole: 0, joints: 4 }, "{e}");
    assert!(
        e.to_string().contains("right sole's chain has 4 joints"),
        "{e}"
    );
}

/// The paper's flat and stairs walks: as given they need more than a joint's speed limit;
/// fitted, at most 0.85 of each (or less stretched where a position limit binds, the speeds
/// then inside their limits), only single supports stretched (by whole 10 ms), the footsteps
/// and double supports as given; the flat walk inside every position limit (the paper's stairs
/// are beyond one as given: reported, not refused, as a preset's reach is not checked).
#[test]
fn paper_walks_fit_inside_the_margin() {
    let spec = hoap2_spec();
    for preset in [Preset::PaperFlat, Preset::PaperStairs] {
        let (given, _) = resolve_nominal::<NJ, NV>(spec, &WalkConfig::preset(preset)).unwrap();
        let (r, fit) = fitted(spec, preset);
        let fit = fit.unwrap().expect("a walk");
        let (j, p) = fit.joint_use.worst_speed();
        let (jp, pp) = fit.joint_use.worst_position();
        let names = &spec.model().joint_names;
        eprintln!(
            "{preset:?}: given {:.3}, fitted {:.3} ({} at footstep {}), {} passes, stretched {:?}, \
             t_step {:?}, duration {:.3} s; position {:.3} ({})",
            fit.given_speed_ratio,
            p.ratio,
            names[j],
            p.step,
            fit.passes,
            fit.stretched,
            r.timing.iter().map(|t| t.t_step).collect::<Vec<_>>(),
            fit.plan.duration(),
            pp.ratio,
            names[jp]
        );
        assert!(
            fit.given_speed_ratio > 1.0,
            "{preset:?} as given fits already"
        );
        // Inside the margin, or the stretch scaled back to the largest that keeps a position
        // limit (then that joint is at it) and the speeds inside their limits.
        assert!(p.ratio <= 1.0, "{preset:?}: {}", p.ratio);
        if preset == Preset::PaperFlat {
            assert!(pp.ratio <= 1.0, "{}", pp.ratio);
            assert!(p.ratio <= FIT_SPEED_RATIO || pp.ratio > 0.97);
        }
        assert!(!fit.stretched.is_empty());
        assert_eq!(r.footsteps, given.footsteps);
        for (k, (a, b)) in given.timing.iter().zip(&r.timing).enumerate() {
            assert_eq!(a.t_ds, b.t_ds);
            assert_eq!(a.swing, b.swing);
            assert_eq!(a.com_dz, b.com_dz);
            let grid = ((b.t_step - b.t_ds) / 0.01).round() * 0.01;
            assert!((b.t_step - b.t_ds - grid).abs() < 1e-9, "{k}: {}", b.t_step);
            assert_eq!(fit.stretched.contains(&(k + 1)), b.t_step > a.t_step);
            assert!(b.t_step >= a.t_step);
        }
    }
}

fn spec_with(edit: impl Fn(&mut RobotDescription)) -> RobotSpec<NJ> {
    let mut d = RobotDescription::hoap2().unwrap();
    edit(&mut d);
    RobotSpec::from_model(d, hoap2()).unwrap()
}

/// Speed limits a fifth of the URDF's: the initial weight shift alone needs more than they
/// allow (it has no single support to stretch), so the fit refuses the walk, naming the
/// footstep and the joint.
#[test]
fn a_walk_that_cannot_fit_is_refused_naming_footstep_and_joint() {
    let spec = spec_with(|d| d.limits.velocity_scale = 0.2);
    let (_, fit) = fitted(&spec, Preset::PaperFlat);
    match fit {
        Err(WalkError::JointSpeed {
            index,
            ref joint,
            ratio,
            limit,
            ..
        }) => {
            eprintln!("{}", fit.as_ref().unwrap_err());
            assert!(index >= 1 && ratio > 1.0 && (limit - 1.0).abs() < 1e-12);
            assert!(spec.model().joint_index(joint).is_ok());
        }
        other => panic!("not refused for speed: {other:?}"),
    }
}

/// The paper's flat walk as a gait (0.10 m steps, so its positions are checked, as its reach
/// is) with the knee's range tightened 3 deg inside where the plan as given takes it: refused
/// naming the knee; with its range as it is, accepted.
#[test]
fn a_walk_beyond_a_position_limit_is_refused_naming_the_joint() {
    let gait = common::walk("[walk]\nn_steps = 7\nstep_length = 0.1\n");
    let fit_of = |spec: &RobotSpec<NJ>| {
        let (mut r, _) = resolve_nominal::<NJ, NV>(spec, &gait).unwrap();
        fit_nominal::<NJ, NV>(spec, &mut r, true, true)
    };
    assert!(fit_of(hoap2_spec()).unwrap().unwrap().beyond.is_none());
    // The knee's extreme along the plan as given (the stretch then cannot help it).
    let spec0 = hoap2_spec();
    let (_, plan) = resolve_nominal::<NJ, NV>(spec0, &gait).unwrap();
    let state0 = spec0.standing::<NV>(spec0.default_crouch());
    let u = dcmwalk::plan::joint_use::plan_joint_use::<NJ, NV>(
        spec0.model(),
        spec0.feet().frames,
        &plan.unwrap(),
        &state0,
        spec0.limits(),
    )
    .unwrap();
    let model = spec0.model();
    let knee = model.joint_index("r_knee").unwrap();
    let v = u.position[knee].value.to_degrees();
    let mid = 0.5 * (model.lower[knee] + model.upper[knee]).to_degrees();
    let spec = spec_with(|d| {
        let tighter = dcmwalk::robot::limits::JointLimitSpec {
            lower_deg: (v < mid).then_some(v + 3.0),
            upper_deg: (v >= mid).then_some(v - 3.0),
            ..Default::default()
        };
        d.limits.joints.insert("r_knee".into(), tighter);
    });
    match fit_of(&spec) {
        Err(e @ WalkError::JointPosition { .. }) => {
            eprintln!("{e}");
            let WalkError::JointPosition {
                index, joint, deg, ..
            } = e
            else {
                unreachable!()
            };
            assert_eq!(joint, "r_knee");
            let beyond = if v < mid {
                deg < v + 3.0
            } else {
                deg > v - 3.0
            };
            assert!(index >= 1 && beyond, "{deg} vs {v}");
        }
        other => panic!("not refused for position: {other:?}"),
    }
}

/// Every HOAP-2 gait of harness/gaits/ (the pybullet walks of harness/tests/test_gaits.py, on
/// the daemon's defaults, `fit_refuse` off): fitted and accepted; the ones still beyond a limit
/// are those docs/limits.md names, with the joint it names.
#[test]
fn the_gait_files_fit() {
    let gaits = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("harness/gaits");
    assert!(is_other_robots_gait(&gaits.join("talos_flat.toml")));
    assert!(is_other_robots_gait(&gaits.join("g1_turn.toml")));
    assert!(!is_other_robots_gait(&gaits.join("side_step.toml")));
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("harness/gaits");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| !is_other_robots_gait(p))
        .collect();
    names.sort();
    assert!(names.len() >= 9, "{names:?}");
    let mut failed = Vec::new();
    for p in &names {
        let gait = common::walk(&std::fs::read_to_string(p).unwrap());
        let spec = hoap2_spec();
        let (mut r, given) = resolve_nominal::<NJ, NV>(spec, &gait).unwrap();
        let given = given.map_or(0.0, |g| g.duration());
        match fit_nominal::<NJ, NV>(spec, &mut r, false, true) {
            Ok(Some(f)) => {
                let file = p.file_name().unwrap().to_string_lossy().to_string();
                let beyond = f.beyond.as_ref().map(|e| e.to_string());
                let want = BEYOND.iter().find(|(n, _)| *n == file).map(|(_, j)| *j);
                eprintln!("  beyond: {beyond:?}");
                match (want, &beyond) {
                    (None, None) => {}
                    (Some(j), Some(e)) if e.contains(j) => {}
                    _ => failed.push(p.clone()),
                }
                let ((j, s), (jp, pp)) = (f.joint_use.worst_speed(), f.joint_use.worst_position());
                let names = &spec.model().joint_names;
                eprintln!(
                    "{}: speed {:.3} -> {:.3} ({}), position {:.3} ({}), duration {given:.2} -> {:.2} s",
                    p.display(),
                    f.given_speed_ratio,
                    s.ratio,
                    names[j],
                    pp.ratio,
                    names[jp],
                    f.plan.duration()
                );
            }
            Ok(None) => eprintln!("{}: standing", p.display()),
            Err(e) => {
                eprintln!("{}: {e}", p.display());
                failed.push(p.clone());
            }
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

/// Another robot's gait (`<robot>_<gait>.toml` with a `models/<robot>.toml` other than HOAP-2's):
/// HOAP-2 does not walk it.
fn is_other_robots_gait(p: &std::path::Path) -> bool {
    let name = p.file_name().unwrap().to_string_lossy();
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    name.split_once('_')
        .is_some_and(|(robot, _)| robot != "hoap2" && models.join(format!("{robot}.toml")).exists())
}

/// The gait files still beyond a limit after the fit, and the joint (docs/limits.md).
const BEYOND: [(&str, &str); 5] = [
    ("footsteps_up.toml", "r_ankle_pitch"),
    ("long_steps.toml", "r_knee"),
    ("side_step.toml", "r_ankle_roll"),
    ("slow.toml", "r_hip_roll"),
    ("stairs_20mm.toml", "r_hip_roll"),
];

/// The controller's plan: fitted with `robust` (`fit_timing` on), as given with `paper`.
#[test]
fn controller_plans_fitted_with_robust_only() {
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let plan_of = |gains: dcmwalk::control::Gains| {
        let mut cfg = ControllerConfig {
            scenario: Scenario::Flat,
            ..Default::default()
        };
        cfg.control.gains = gains;
        let c = Controller::<NJ, NV>::new(hoap2_spec(), cfg, &s0).unwrap();
        c.plan().unwrap().duration()
    };
    let (_, given) = resolve_nominal::<NJ, NV>(hoap2_spec(), &WalkConfig::default()).unwrap();
    let (_, fit) = fitted(hoap2_spec(), Preset::PaperFlat);
    let (given, fitted) = (
        given.unwrap().duration(),
        fit.unwrap().unwrap().plan.duration(),
    );
    assert!(fitted > given + 0.5, "{fitted} vs {given}");
    assert_eq!(plan_of(dcmwalk::control::Gains::paper()), given);
    let robust = plan_of(dcmwalk::control::Gains::robust());
    assert!((robust - fitted).abs() < 1e-9, "{robust} vs {fitted}");
}

/// A timing fitted at load (`ControllerConfig::fitted_timing`, the daemon's): the controller
/// plans it as given (one footstep 0.1 s longer lengthens the plan by 0.1 s: no second fit
/// undoes it); one of another length is refused naming both counts.
#[test]
fn controller_plans_a_fitted_timing_as_given() {
    let model = hoap2();
    let s0 = crouch_state(&model, (-30.0, 60.0, -30.0));
    let (walk, fit) = fitted(hoap2_spec(), Preset::PaperFlat);
    let fit = fit.unwrap().unwrap();
    let fitted_duration = fit.plan.duration();
    let controller = |timing: Vec<dcmwalk::plan::StepTiming>| {
        let mut cfg = ControllerConfig {
            scenario: Scenario::Flat,
            fitted_timing: Some(timing),
            ..Default::default()
        };
        cfg.control.gains = dcmwalk::control::Gains::robust();
        Controller::<NJ, NV>::new(hoap2_spec(), cfg, &s0)
    };
    let as_fitted = controller(walk.timing.clone()).unwrap();
    let d = as_fitted.plan().unwrap().duration();
    // The fit's VRP as well: two waypoints per stance (heel, toe), as in the fitted plan.
    let n_vrp = as_fitted.plan().unwrap().waypoints().len();
    assert_eq!(n_vrp, fit.plan.waypoints().len());
    assert_eq!(n_vrp, 2 * walk.footsteps.len());
    assert!(
        (d - fitted_duration).abs() < 1e-9,
        "{d} vs {fitted_duration}"
    );
    let mut longer = walk.timing.clone();
    longer[2].t_step += 0.1;
    let d = controller(longer).unwrap().plan().unwrap().duration();
    assert!(
        (d - fitted_duration - 0.1).abs() < 1e-9,
        "{d} vs {fitted_duration} + 0.1"
    );
    let n = walk.timing.len();
    let e = controller(walk.timing[..n - 1].to_vec())
        .err()
        .expect("refused");
    let msg = e.to_string();
    assert!(
        msg.contains(&format!("{} footsteps", n - 1)) && msg.contains(&n.to_string()),
        "{msg}"
    );
}

/// The smallest angle of each knee (deg) and the largest position ratio of the hip rolls along
/// the plan of `walk`, standing in the description's crouch.
fn knee_and_hip_roll(walk: &dcmwalk::plan::ResolvedWalk) -> (f64, f64) {
    let spec = hoap2_spec();
    let model = spec.model();
    let state0 = spec.standing::<NV>(spec.default_crouch());
    let mut data = dcmwalk::rbd::Data::<NJ, NV>::new(model);
    dcmwalk::rbd::kinematics(model, &mut data, &state0);
    dcmwalk::rbd::com(model, &mut data);
    let c = data.r_com_w;
    let plan = walk
        .plan(&nalgebra::Vector3::new(c.x, c.y, c.z))
        .unwrap()
        .unwrap();
    let idx = |n: &str| model.joint_names.iter().position(|x| x == n).unwrap();
    let (knees, rolls) = (
        [idx("r_knee"), idx("l_knee")],
        [idx("r_hip_roll"), idx("l_hip_roll")],
    );
    let lim = spec.limits();
    let (mut knee, mut roll) = (f64::INFINITY, 0.0f64);
    plan_motion::<NJ, NV>(model, spec.feet().frames, &plan, &state0, 2e-3, |_, st| {
        for (&k, &r) in knees.iter().zip(&rolls) {
            knee = knee.min(st.theta[k].to_degrees());
            let half = 0.5 * (lim.upper[r] - lim.lower[r]);
            let mid = 0.5 * (lim.upper[r] + lim.lower[r]);
            roll = roll.max((st.theta[r] - mid).abs() / half);
        }
    })
    .unwrap();
    (knee, roll)
}

/// The fit's VRP (`shape_vrp`): the paper's flat walk fitted with the heel-to-toe shift keeps
/// the trailing knee ≥ 30° from straight and the stance hip roll ≤ 0.9 of its range, where the
/// same timing fit on the VRP as given takes the knee to 18° and the hip roll to its stop
/// (0.998); its single supports are stretched less, inside 0.85 of every speed limit. A gait
/// keeps its own VRP (`heel_to_toe`, default off).
#[test]
fn the_fit_shifts_the_vrp_for_the_knee_and_hip_roll_margins() {
    let spec = hoap2_spec();
    let (r, fit) = fitted(spec, Preset::PaperFlat);
    let fit = fit.unwrap().unwrap();
    assert!(r.params.heel_to_toe.is_some());
    let (knee, roll) = knee_and_hip_roll(&r);
    let t_max = r.timing.iter().map(|t| t.t_step).fold(0.0, f64::max);
    let speed = fit.joint_use.worst_speed().1.ratio;
    eprintln!("shifted: knee >= {knee:.1} deg, hip roll <= {roll:.3}, t_step <= {t_max:.2} s, speed {speed:.3}");
    assert!(knee >= 30.0 && roll <= 0.9 && t_max < 0.9 && speed <= FIT_SPEED_RATIO);
    // The same timing fit with the VRP on the sole frames (`fit_vrp` off).
    let (mut g, _) =
        resolve_nominal::<NJ, NV>(spec, &WalkConfig::preset(Preset::PaperFlat)).unwrap();
    fit_nominal::<NJ, NV>(spec, &mut g, false, false)
        .unwrap()
        .unwrap();
    assert_eq!(g.params.heel_to_toe, None);
    // A gait keeps its own VRP (`heel_to_toe`, default off).
    let gait = common::walk("[walk]\nn_steps = 4\nstep_length = 0.08\n");
    let (mut w, _) = resolve_nominal::<NJ, NV>(spec, &gait).unwrap();
    fit_nominal::<NJ, NV>(spec, &mut w, false, true)
        .unwrap()
        .unwrap();
    assert_eq!(w.params.heel_to_toe, None);
    let (knee0, roll0) = knee_and_hip_roll(&g);
    eprintln!("as given: knee >= {knee0:.1} deg, hip roll <= {roll0:.3}");
    assert!(knee0 < knee - 5.0 && roll0 > roll + 0.1, "{knee0} {roll0}");
}

/// `dcmwalk plan --fit-refuse` with the robot's limits too tight: exit code 4, the joint
/// named; without `--fit-refuse` a warning and exit 0; with `--fit-timing false` the walk is
/// planned as given.
#[test]
fn dcmwalk_plan_refuses_with_exit_code_4() {
    let dir = std::env::temp_dir().join(format!("dcmwalk-plan-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("models/hoap2.toml")).unwrap();
    let urdf = root.join("models/hoap2.urdf");
    let text = text.replace(
        "urdf = \"hoap2.urdf\"",
        &format!("urdf = {:?}", urdf.display().to_string()),
    );
    assert!(
        text.contains(&urdf.display().to_string()),
        "the description names its URDF"
    );
    let desc = dir.join("tight.toml");
    std::fs::write(&desc, format!("{text}\n[limits]\nvelocity_scale = 0.2\n")).unwrap();
    let run = |fit: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_dcmwalk"))
            .args(["plan", "flat", "--robot"])
            .arg(&desc)
            .args(fit)
            .output()
            .unwrap()
    };
    let out = run(&["--fit-refuse"]);
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("rad/s") && err.contains("footstep"), "{err}");
    assert_eq!(run(&["--fit-timing", "false"]).status.code(), Some(0));
    let warned = run(&[]);
    assert_eq!(warned.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&warned.stderr).contains("warning"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `dcmwalk plan --json`'s `fit`, the report the gait walks are held to (harness/tests/
/// test_gaits.py): long_steps beyond the knee's speed limit at footstep 2 (`beyond` names it,
/// as the load warning does), fast stretched to fit (`beyond` null, its speeds within the fit's
/// margin), and no report when the timing is not fitted.
#[test]
fn dcmwalk_plan_json_reports_the_fit() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let plan = |gait: &str, extra: &[&str]| -> serde_json::Value {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_dcmwalk"))
            .current_dir(root)
            .args(["plan", "--json", "--config"])
            .arg(root.join("harness/gaits").join(gait))
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["fit"].clone()
    };
    let long = plan("long_steps.toml", &[]);
    let beyond = &long["beyond"];
    assert_eq!(beyond["joint"], "r_knee", "{long}");
    assert_eq!(beyond["limit"], "velocity", "{long}");
    assert_eq!(beyond["footstep"], 2, "{long}");
    assert!(long["speed"]["ratio"].as_f64().unwrap() > 1.0, "{long}");
    let fast = plan("fast.toml", &[]);
    assert!(fast["beyond"].is_null(), "{fast}");
    let ratio = fast["speed"]["ratio"].as_f64().unwrap();
    assert!(ratio <= FIT_SPEED_RATIO + 1e-9, "{fast}");
    assert!(fast["given_speed_ratio"].as_f64().unwrap() > 1.0, "{fast}");
    assert!(!fast["stretched"].as_array().unwrap().is_empty(), "{fast}");
    assert!(plan("fast.toml", &["--fit-timing", "false"]).is_null());
}
