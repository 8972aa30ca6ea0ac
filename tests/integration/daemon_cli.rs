//! The `dcmwalkd` binary's config handling, run as a process (no plant needed): a bad config
//! file, an unknown key and an out-of-range value (in the file or from a flag) exit 2 with the
//! field named; `--print-config` prints the defaults, and its output read back as a config file
//! prints the same text (round trip), flags included; a robot description's `[gains]` and
//! `[safety]` are that robot's defaults, under the file's keys and the flags.
use std::path::PathBuf;
use std::process::{Command, Output};

fn daemon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dcmwalkd"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dcmwalkd")
}

fn tmp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dcmwalkd-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write config");
    p
}

fn refused(args: &[&str], needles: &[&str]) {
    let out = daemon(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks {n:?}: {err}");
    }
    assert!(out.stdout.is_empty(), "nothing on stdout when refused");
}

#[test]
fn bad_config_file_exits_2_naming_the_problem() {
    let p = tmp_file("syntax.toml", "[loop\nperiod_us = 1000\n");
    refused(&["--config", p.to_str().unwrap()], &["syntax.toml"]);
    refused(
        &["--config", "/nonexistent/dcmwalkd.toml"],
        &["cannot read config"],
    );
    let p = tmp_file("type.toml", "[loop]\nperiod_us = \"fast\"\n");
    refused(&["--config", p.to_str().unwrap()], &["period_us"]);
}

#[test]
fn unknown_key_exits_2_naming_the_key() {
    let p = tmp_file("unknown.toml", "[safety]\nmax_tilt = 10.0\n");
    refused(&["--config", p.to_str().unwrap()], &["max_tilt"]);
    let p = tmp_file("unknown_top.toml", "scenery = \"flat\"\n");
    refused(&["--config", p.to_str().unwrap()], &["scenery"]);
}

#[test]
fn out_of_range_exits_2_naming_the_field() {
    let p = tmp_file("range.toml", "[safety]\nsafe_damping = 3.0\n");
    refused(&["--config", p.to_str().unwrap()], &["safety.safe_damping"]);
    let p = tmp_file("range2.toml", "[control.gains]\nk_x = -1.0\n");
    refused(&["--config", p.to_str().unwrap()], &["control.gains.k_x"]);
    // a flag is checked like the file
    refused(
        &["--k-x=-5", "--print-config"],
        &["control.gains.k_x", "command-line"],
    );
    refused(
        &["--sample-timeout-ms", "0", "--print-config"],
        &["loop.sample_timeout_ms"],
    );
}

#[test]
fn print_config_round_trips() {
    let out = daemon(&["--print-config"]);
    assert_eq!(out.status.code(), Some(0));
    let defaults = String::from_utf8(out.stdout).unwrap();
    for key in [
        "preset = \"robust\"",
        "k_x = 30.0",
        "[safety]",
        "[loop]",
        "mode = \"lockstep\"",
        "hoap2.urdf",
        "estimator = \"kinematic_inertial\"",
        "[kinematic_inertial]",
    ] {
        assert!(defaults.contains(key), "defaults lack {key:?}:\n{defaults}");
    }
    let p = tmp_file("defaults.toml", &defaults);
    let again = daemon(&["--config", p.to_str().unwrap(), "--print-config"]);
    assert_eq!(String::from_utf8(again.stdout).unwrap(), defaults);
    // flags override the file, and the printed result reads back to itself
    let out = daemon(&[
        "--config",
        p.to_str().unwrap(),
        "--k-x",
        "300",
        "--mode",
        "free-running",
        "--instance",
        "cli-x",
        "--estimator",
        "ground_truth",
        "--print-config",
    ]);
    let changed = String::from_utf8(out.stdout).unwrap();
    assert!(changed.contains("k_x = 300.0") && changed.contains("free-running"));
    assert!(changed.contains("estimator = \"ground_truth\""));
    assert!(changed.contains("instance = \"cli-x\""));
    let p2 = tmp_file("changed.toml", &changed);
    let back = daemon(&["--config", p2.to_str().unwrap(), "--print-config"]);
    assert_eq!(String::from_utf8(back.stdout).unwrap(), changed);
}

/// `d_js = <v>` of `[control.gains]` in printed TOML.
fn printed_d_js(text: &str) -> f64 {
    let gains = &text[text.find("[control.gains]").expect("[control.gains]")..];
    let line = gains
        .lines()
        .find(|l| l.starts_with("d_js = "))
        .expect("d_js");
    line["d_js = ".len()..].parse().expect("a number")
}

#[test]
fn a_robot_description_gives_its_defaults_under_the_file_and_the_flags() {
    // G1's description: d_js 30 and max_com_drop_m 0.2 (models/g1.toml), the comment names it.
    let out = daemon(&["--robot", "models/g1.toml", "--print-config"]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let g1 = String::from_utf8(out.stdout).unwrap();
    assert!(
        g1.lines().next().unwrap().contains("models/g1.toml"),
        "{g1}"
    );
    assert_eq!(printed_d_js(&g1), 30.0, "{g1}");
    assert!(g1.contains("max_com_drop_m = 0.2\n"), "{g1}");
    // Without it: HOAP-2's D_js 100.
    let hoap2 = String::from_utf8(daemon(&["--print-config"]).stdout).unwrap();
    assert_eq!(printed_d_js(&hoap2), 100.0);
    // A file's key overrides the description's, the other keys stay; a flag overrides both.
    let p = tmp_file(
        "g1_djs.toml",
        "[model]\nrobot = \"models/g1.toml\"\n[control.gains]\nd_js = 40.0\nk_x = 25.0\n",
    );
    let out = daemon(&[
        "--config",
        p.to_str().unwrap(),
        "--k-x",
        "12",
        "--print-config",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(printed_d_js(&text), 40.0, "{text}");
    assert!(
        text.contains("k_x = 12.0") && text.contains("max_com_drop_m = 0.2\n"),
        "{text}"
    );
    // The printed config reads back to itself.
    let p2 = tmp_file("g1_printed.toml", &g1);
    let back = daemon(&["--config", p2.to_str().unwrap(), "--print-config"]);
    assert_eq!(String::from_utf8(back.stdout).unwrap(), g1);
}

#[test]
fn a_bad_robot_description_exits_2_naming_the_file_and_the_field() {
    let g1 =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/g1.toml"))
            .unwrap();
    let bad = tmp_file(
        "g1_bad.toml",
        &g1.replace("max_tilt_deg = 30.0", "max_tilt_deg = 120.0"),
    );
    let b = bad.to_str().unwrap();
    refused(
        &["--robot", b, "--print-config"],
        &["g1_bad.toml", "`safety.max_tilt_deg`", "(0, 90]"],
    );
    // The config's own [safety] is refused with the same field and range.
    let own = tmp_file("tilt.toml", "[safety]\nmax_tilt_deg = 120.0\n");
    refused(
        &["--config", own.to_str().unwrap()],
        &["`safety.max_tilt_deg`", "(0, 90]"],
    );
}

#[test]
fn no_plant_exits_4_in_bounded_time() {
    let out = daemon(&[
        "--instance",
        &format!("cli-noplant-{}", std::process::id()),
        "--connect-timeout-ms",
        "200",
        "--no-rt",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("no plant within 200 ms"), "{err}");
}

#[test]
fn walk_file_and_walk_table_are_checked_at_load() {
    // A gait with a step too long for the limits: refused before waiting for any plant.
    let p = tmp_file("long.toml", "[walk]\nn_steps = 3\nstep_length = 0.3\n");
    refused(
        &["--walk", p.to_str().unwrap(), "--no-rt"],
        &["walk.step_length", "max_step_length"],
    );
    refused(
        &["--config", p.to_str().unwrap(), "--no-rt"],
        &["walk.step_length"],
    );
    // A footstep out of the leg's reach names its index.
    let p = tmp_file(
        "reach.toml",
        "[walk]\n[[walk.footsteps]]\nside = \"left\"\nx = 0.12\ny = 0.039\n[[walk.footsteps]]\nside = \"right\"\nx = 0.33\ny = -0.039\n[walk.limits]\nmax_step_length = 0.5\n",
    );
    refused(&["--walk", p.to_str().unwrap()], &["footstep 2", "reach"]);
    // `scenario` and `[walk]` together are refused; --walk takes only a [walk] table.
    let p = tmp_file("both.toml", "scenario = \"flat\"\n[walk]\nn_steps = 2\n");
    refused(&["--config", p.to_str().unwrap()], &["scenario", "[walk]"]);
    refused(&["--walk", p.to_str().unwrap()], &["scenario"]);
    // A valid walk file prints back in the effective config.
    let p = tmp_file("ok.toml", "[walk]\nn_steps = 2\nstep_length = -0.04\n");
    let out = daemon(&["--walk", p.to_str().unwrap(), "--print-config"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("[walk]") && text.contains("step_length = -0.04"),
        "{text}"
    );
    assert!(!text.contains("scenario"), "{text}");
}
