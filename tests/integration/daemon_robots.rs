//! `dcmwalkd` with other robots: the joint count of the URDF (`--urdf`) or of the robot
//! description (`--robot`) picks the compiled instantiation at setup. No plant here: a supported
//! robot gets through the model, the walk check and the iceoryx2 setup to the handshake and
//! ends there with "no plant" (exit 4); an unsupported count is refused at setup (exit 5)
//! naming the file and the supported counts; a description whose `package://` URDF is not
//! found is refused naming the search path. The runs with a plant: `tests/integration/daemon_robot_run.rs`.
use std::process::{Command, Output};

fn daemon(args: &[&str], tag: &str) -> Output {
    let instance = format!("daemon-robots-{tag}-{}", std::process::id());
    Command::new(env!("CARGO_BIN_EXE_dcmwalkd"))
        .args(args)
        .args([
            "--instance",
            &instance,
            "--no-rt",
            "--connect-timeout-ms",
            "300",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("DCMWALK_PACKAGE_PATH")
        .output()
        .expect("run dcmwalkd")
}

/// Runs the daemon with `args`: it exits with `code`, its stderr containing each of `needles`.
fn assert_exit(args: &[&str], tag: &str, code: i32, needles: &[&str]) {
    let out = daemon(args, tag);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{err}");
    for needle in needles {
        assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
    }
}

/// A floating base with a chain of three revolute joints (a joint count with no instantiation).
fn three_joint_urdf() -> String {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
        )
    };
    let joint = |k: usize, parent: &str, child: &str| {
        format!(
            r#"<joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="0 0 -0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>"#
        )
    };
    format!(
        r#"<robot name="three">{}{}{}{}{}{}{}</robot>"#,
        link("base"),
        link("a"),
        link("b"),
        link("c"),
        joint(0, "base", "a"),
        joint(1, "a", "b"),
        joint(2, "b", "c"),
    )
}

#[test]
fn the_25_joint_urdf_is_set_up_until_the_handshake() {
    assert_exit(
        &["--urdf", "models/hoap2_25.urdf"],
        "h25",
        4,
        &["no plant within 300 ms", "waiting for the plant"],
    );
}

#[test]
fn an_unsupported_joint_count_is_refused_naming_the_supported_ones() {
    let dir = std::env::temp_dir().join(format!("daemon-robots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("three.urdf");
    std::fs::write(&urdf, three_joint_urdf()).unwrap();
    assert_exit(
        &["--urdf", urdf.to_str().unwrap()],
        "three",
        5,
        &[
            "three.urdf",
            "3 revolute joints",
            // The daemon's sizes: the controller compiles for NV >= 18, not for Bolt's 6 joints.
            "supported joint counts: [20, 25, 29, 32]",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_description_without_its_package_directory_is_refused_naming_the_search() {
    assert_exit(
        &["--robot", "models/g1.toml"],
        "g1-nopkg",
        5,
        &[
            "models/g1.toml",
            "package://example-robot-data",
            "--package-path",
        ],
    );
}

#[test]
fn robot_and_urdf_together_are_refused_naming_both() {
    assert_exit(
        &[
            "--robot",
            "models/g1.toml",
            "--urdf",
            "models/hoap2_25.urdf",
        ],
        "both",
        2,
        &["model.urdf", "model.robot"],
    );
}

/// The HOAP-2 description gives the same robot as the default URDF: set up to the handshake.
#[test]
fn the_hoap2_description_is_set_up_until_the_handshake() {
    assert_exit(&["--robot", "models/hoap2.toml"], "hoap2-desc", 4, &[]);
}

/// The stairs walk passes the load-time check both ways: the HOAP-2 description and the bare
/// URDF (with the description beside it), both `resolve_nominal` on the robot spec.
#[test]
fn the_stairs_walk_is_set_up_with_the_description_and_with_the_urdf() {
    assert_exit(
        &["--robot", "models/hoap2.toml", "--scenario", "stairs"],
        "hoap2-stairs",
        4,
        &[],
    );
    assert_exit(
        &["--urdf", "models/hoap2.urdf", "--scenario", "stairs"],
        "urdf-stairs",
        4,
        &[],
    );
}

/// A walk the description's robot cannot take is refused at load (exit 2) naming the field.
#[test]
fn a_walk_refused_with_the_description_names_the_field() {
    let dir = std::env::temp_dir().join(format!("daemon-robots-walk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let walk = dir.join("long.toml");
    std::fs::write(&walk, "[walk]\nn_steps = 4\nstep_length = 0.5\n").unwrap();
    assert_exit(
        &[
            "--robot",
            "models/hoap2.toml",
            "--walk",
            walk.to_str().unwrap(),
        ],
        "long-walk",
        2,
        &["config: walk.step_length"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}
