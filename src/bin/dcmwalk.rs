//! `dcmwalk` command-line tool. `dcmwalk model models/hoap2.urdf [--joints N]` prints the
//! joint list, total mass, CoM heights (q = 0 and, for HOAP-2, the paper's crouch), `z̄` and
//! `ω_X`, for any URDF whose joint count is compiled in (`dispatch_joint_count!`);
//! `dcmwalk robot [--robot models/hoap2.toml] [--package-path DIR] [--json]` the robot
//! description resolved, with the facts derived from it.
//! `dcmwalk plan [flat|stairs|stand] [--config FILE] [--json]` prints a resolved walk.
use clap::{Parser, Subcommand};
use dcmwalk::contact::{SoleRect, SOLE_FRAMES};
use dcmwalk::dispatch_joint_count;
use dcmwalk::lipm;
use dcmwalk::model::{urdf_file_joint_count, Model, ModelError, HOAP2_NJ, HOAP2_NV};
use dcmwalk::plan::walk_config::{
    leg_extension, resolve_nominal, resolve_nominal_for, ResolvedWalk,
};
use dcmwalk::plan::{Plan, Preset, WalkConfig};
use dcmwalk::rbd::{posture, Data, G_W};
use dcmwalk::robot::{RobotDescription, RobotError};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dcmwalk",
    version,
    about = "HOAP-2 whole-body DCM/VRP walking controller tools"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load a URDF and print joints, mass, CoM heights, z̄ and ω_X.
    Model {
        /// URDF file (e.g. models/hoap2.urdf).
        urdf: PathBuf,
        /// Number of revolute joints expected; detected from the file when omitted.
        #[arg(long)]
        joints: Option<usize>,
    },
    /// Print the robot description resolved, with the facts derived from it (total mass,
    /// joint order, per crouch posture: joint angles, base height, z̄ and ω_X).
    Robot {
        /// Robot description file.
        #[arg(long, default_value = "models/hoap2.toml")]
        robot: PathBuf,
        /// A directory holding packages, for a `package://<package>/…` URDF (repeatable; searched
        /// before the `:`-separated directories of $DCMWALK_PACKAGE_PATH).
        #[arg(long)]
        package_path: Vec<PathBuf>,
        /// Print JSON (for the harness) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Resolve a walk (`[walk]` table, docs/walking.md) for the model standing in the paper's
    /// crouch on z = 0 and print its footsteps, timing and terrain. The controller resolves
    /// the same walk against the stance it measures at the hand-over.
    Plan {
        /// A paper preset by name (when no --config is given).
        #[arg(value_enum)]
        scenario: Option<PlanScenario>,
        /// TOML file with a `[walk]` table (a daemon config or a gait file) or `scenario`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// URDF (the leg reach and the stance come from its kinematics).
        #[arg(long, default_value = "models/hoap2.urdf")]
        urdf: PathBuf,
        /// Robot description: the feet's sole rectangle (the footstep rules, the terrain); a
        /// robot other than HOAP-2 (another joint count) is loaded from it entirely (its URDF,
        /// `package://` in $DCMWALK_PACKAGE_PATH; the walk resolved in its `default_gait` crouch).
        #[arg(long, default_value = "models/hoap2.toml")]
        robot: PathBuf,
        /// Print JSON (footsteps, timing, terrain); default: a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum PlanScenario {
    Flat,
    Stairs,
    Stand,
}

/// The walk of a TOML file: its `[walk]` table, else its `scenario`, else the paper flat walk.
fn walk_of_file(path: &PathBuf) -> Result<WalkConfig, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let scenario = table.get("scenario").cloned();
    match (table.get("walk").cloned(), scenario) {
        (Some(_), Some(_)) => Err(format!(
            "{}: give either `scenario` or a `[walk]` table, not both",
            path.display()
        )),
        (Some(w), None) => w
            .try_into::<WalkConfig>()
            .map_err(|e| format!("{}: [walk]: {e}", path.display())),
        (None, Some(s)) => {
            let s: dcmwalk::controller::Scenario = s
                .try_into()
                .map_err(|e| format!("{}: scenario: {e}", path.display()))?;
            Ok(WalkConfig::preset(s.preset()))
        }
        (None, None) => Ok(WalkConfig::default()),
    }
}

/// The walk resolved for the robot of description `path` (dispatched on its joint count).
fn resolve_for_description(
    path: &PathBuf,
    walk: &WalkConfig,
    sole: &SoleRect,
) -> Result<(ResolvedWalk, Option<Plan>), String> {
    fn resolve<const NJ: usize, const NV: usize>(
        path: &std::path::Path,
        walk: &WalkConfig,
        sole: &SoleRect,
    ) -> Result<(ResolvedWalk, Option<Plan>), String> {
        let at = |e: String| format!("{}: {e}", path.display());
        let desc = RobotDescription::load(path).map_err(|e| at(e.to_string()))?;
        let dir = path.parent().unwrap_or(std::path::Path::new("."));
        let env = std::env::var_os("DCMWALK_PACKAGE_PATH").unwrap_or_default();
        let dirs: Vec<PathBuf> = std::env::split_paths(&env)
            .filter(|p| !p.as_os_str().is_empty())
            .collect();
        let model = desc
            .load_model::<NJ>(dir, &dirs)
            .map_err(|e| at(e.to_string()))?;
        resolve_nominal_for::<NJ, NV>(&model, walk, sole, Some(&desc)).map_err(|e| e.to_string())
    }
    let n = RobotDescription::load(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .joint_count;
    dispatch_joint_count!(in [20 26] [25 31] [29 35] [32 38]; n, resolve(path, walk, sole))
        .map_err(|e| format!("{}: {e}", path.display()))?
}

/// `dcmwalk plan`'s arguments.
struct PlanArgs {
    scenario: Option<PlanScenario>,
    config: Option<PathBuf>,
    urdf: PathBuf,
    robot: PathBuf,
    json: bool,
}

fn plan_cmd(a: &PlanArgs) -> Result<String, String> {
    let (scenario, config, urdf, json) = (a.scenario, a.config.as_ref(), &a.urdf, a.json);
    let walk = match (config, scenario) {
        (Some(_), Some(_)) => return Err("give a scenario or --config, not both".into()),
        (Some(c), None) => walk_of_file(c)?,
        (None, s) => WalkConfig::preset(match s.unwrap_or(PlanScenario::Flat) {
            PlanScenario::Flat => Preset::PaperFlat,
            PlanScenario::Stairs => Preset::PaperStairs,
            PlanScenario::Stand => Preset::Stand,
        }),
    };
    let desc =
        RobotDescription::load(&a.robot).map_err(|e| format!("{}: {e}", a.robot.display()))?;
    let feet = desc
        .foot_contact()
        .map_err(|e| format!("{}: {e}", a.robot.display()))?;
    let (resolved, plan) = if desc.joint_count == HOAP2_NJ {
        let model = Model::<HOAP2_NJ>::from_urdf_file(urdf)
            .map_err(|e| format!("{}: {e}", urdf.display()))?;
        resolve_nominal::<HOAP2_NJ, HOAP2_NV>(&model, &walk, &feet.sole)
            .map_err(|e| e.to_string())?
    } else {
        resolve_for_description(&a.robot, &walk, &feet.sole)?
    };
    if json {
        return Ok(resolved.to_json(plan.as_ref()).to_string());
    }
    let mut out = String::new();
    let swings = plan.as_ref().map(|p| p.swings()).unwrap_or(&[]);
    out.push_str("  k  side        x [m]    y [m]    z [m]  yaw [deg]  t_lift [s]  t_touch [s]\n");
    for (i, f) in resolved.footsteps.iter().enumerate() {
        let (tl, tt) = swings
            .get(i)
            .map_or((f64::NAN, f64::NAN), |s| (s.t_lift, s.t_touch));
        out.push_str(&format!(
            "{:>3}  {:<6} {:>9.4} {:>8.4} {:>8.4} {:>10.2} {:>11.3} {:>12.3}\n",
            i + 1,
            format!("{:?}", f.side).to_lowercase(),
            f.r_sole_w.x,
            f.r_sole_w.y,
            f.r_sole_w.z,
            f.yaw.to_degrees(),
            tl,
            tt
        ));
    }
    let duration = plan.as_ref().map_or("- (standing)".to_string(), |p| {
        format!("{:.3} s", p.duration())
    });
    out.push_str(&format!(
        "{} footsteps, {} terrain boxes, plan duration {duration}\n",
        resolved.footsteps.len(),
        resolved.terrain.len(),
    ));
    if let Some(p) = &plan {
        let e = leg_extension(p, &resolved.reach);
        out.push_str(&format!(
            "max leg extension {:.3} of the straight leg ({:?} leg, t = {:.3} s, step {})\n",
            e.ratio, e.side, e.t, e.step
        ));
    }
    Ok(out)
}

fn report<const NJ: usize, const NV: usize>(urdf: &PathBuf) -> Result<(), RobotError> {
    let model = Model::<NJ>::from_urdf_file(urdf)?;
    let mut data = Data::<NJ, NV>::new(&model);
    println!(
        "model {} ({} joints, base link {})",
        urdf.display(),
        NJ,
        model.base_link
    );
    println!(
        "{:>3}  {:<18} {:>24}  {:>9} {:>9} {:>7} {:>7}",
        "idx", "joint", "axis", "lower", "upper", "vel", "effort"
    );
    for k in 0..NJ {
        let a = model.bodies[k].axis;
        println!(
            "{:>3}  {:<18} {:>24}  {:>9.4} {:>9.4} {:>7.2} {:>7.2}",
            k,
            model.joint_names[k],
            format!("({:.3}, {:.3}, {:.3})", a.x, a.y, a.z),
            model.lower[k],
            model.upper[k],
            model.velocity[k],
            model.effort[k]
        );
    }
    println!("total mass: {:.6} kg", model.total_mass());
    let hoap2_like = SOLE_FRAMES.iter().all(|f| model.frame_id(f).is_ok())
        && posture::paper_crouch(&model).is_ok();
    if !hoap2_like {
        // Another robot: its sole frames and crouch are in its robot description (`dcmwalk robot`).
        dcmwalk::rbd::kinematics(&model, &mut data, &Default::default());
        dcmwalk::rbd::com(&model, &mut data);
        let c = data.r_com_w;
        println!(
            "CoM at q = 0 in the base frame: ({:.5}, {:.5}, {:.5}) m (sole frames and crouch: \
             `dcmwalk robot --robot <description>.toml`)",
            c.x, c.y, c.z
        );
        return Ok(());
    }
    let z0 = posture::com_height_above_soles(&model, &mut data, &nalgebra::SVector::zeros())?;
    println!("CoM height above the soles, q = 0 (legs straight, arms forward): {z0:.5} m");
    let crouch = posture::paper_crouch(&model)?;
    let z_bar = posture::com_height_above_soles(&model, &mut data, &crouch)?;
    println!("CoM height above the soles, paper's crouch (-30/+60/-30 deg, shoulder +100, elbow -30): {z_bar:.5} m");
    let omega_x = lipm::omega_x(-G_W.z, z_bar);
    println!("z_bar = {z_bar:.5} m, omega_X = sqrt(g / z_bar) = {omega_x:.4} rad/s");
    Ok(())
}

/// `dcmwalk model`: the URDF's joint count (or `--joints`) picks the instantiation.
fn run(urdf: &PathBuf, joints: Option<usize>) -> Result<(), RobotError> {
    let found = urdf_file_joint_count(urdf)?;
    if let Some(expected) = joints.filter(|&n| n != found) {
        return Err(ModelError::JointCount { found, expected }.into());
    }
    dispatch_joint_count!(found, report(urdf)).map_err(RobotError::from)?
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Plan {
            scenario,
            config,
            urdf,
            robot,
            json,
        } => match plan_cmd(&PlanArgs {
            scenario,
            config,
            urdf,
            robot,
            json,
        }) {
            Ok(j) => {
                println!("{}", j.trim_end());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Command::Robot {
            robot,
            package_path,
            json,
        } => match robot_cmd::run(&robot, &package_path, json) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Command::Model { urdf, joints } => match run(&urdf, joints) {
            Ok(()) => ExitCode::SUCCESS,
            Err(RobotError::Model(e)) => {
                eprintln!("error: {}: {e}", urdf.display());
                ExitCode::FAILURE
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

/// `dcmwalk robot`: the description and the facts derived from it.
mod robot_cmd {
    use dcmwalk::dispatch_joint_count;
    use dcmwalk::lipm;
    use dcmwalk::rbd::{posture, Data, G_W};
    use dcmwalk::robot::{RobotDescription, RobotError};
    use serde_json::{json, Value};
    use std::path::{Path, PathBuf};

    /// Package directories: `--package-path` then `$DCMWALK_PACKAGE_PATH` (`:`-separated).
    fn package_dirs(cli: &[PathBuf]) -> Vec<PathBuf> {
        let env = std::env::var_os("DCMWALK_PACKAGE_PATH").unwrap_or_default();
        cli.iter()
            .cloned()
            .chain(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()))
            .collect()
    }

    pub fn run(path: &Path, package_path: &[PathBuf], as_json: bool) -> Result<(), RobotError> {
        let robot = RobotDescription::load(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let dirs = package_dirs(package_path);
        let v = dispatch_joint_count!(robot.joint_count, derived(&robot, dir, &dirs)).map_err(
            |e| RobotError::Invalid {
                field: "joint_count".into(),
                why: e.to_string(),
            },
        )??;
        let out = json!({ "robot_file": path.display().to_string(), "robot": robot, "derived": v });
        if as_json {
            println!("{out}");
        } else {
            print_text(&out);
        }
        Ok(())
    }

    /// Facts computed from the description and its URDF.
    fn derived<const NJ: usize, const NV: usize>(
        robot: &RobotDescription,
        dir: &Path,
        package_dirs: &[PathBuf],
    ) -> Result<Value, RobotError> {
        let urdf = robot.resolve_urdf(dir, package_dirs)?;
        let model = robot.load_model::<NJ>(dir, package_dirs)?;
        let feet = robot
            .end_effectors
            .feet
            .iter()
            .map(|f| model.frame_id(f))
            .collect::<Result<Vec<_>, _>>()?;
        let mut data = Data::<NJ, NV>::new(&model);
        let g = -G_W.z;
        let mut crouch = serde_json::Map::new();
        for name in robot.posture_names() {
            let theta = posture::crouch(&model, robot, name)?;
            let z_bar = posture::com_height_above_feet(&model, &mut data, &theta, &feet)?;
            let s = posture::standing_on_feet(&model, &mut data, &theta, &feet);
            crouch.insert(
                name.to_string(),
                json!({
                    "theta_rad": theta.iter().copied().collect::<Vec<f64>>(),
                    "base_height_above_soles_m": s.r_base_w.z,
                    "z_bar_m": z_bar,
                    "omega_x": lipm::omega_x(g, z_bar),
                }),
            );
        }
        let damped = robot.damped_mask(&model)?;
        Ok(json!({
            "urdf": urdf.display().to_string(),
            "joint_order": model.joint_names.to_vec(),
            "damped_joints": model
                .joint_names
                .iter()
                .zip(damped)
                .filter(|(_, d)| *d)
                .map(|(n, _)| n.clone())
                .collect::<Vec<_>>(),
            "total_mass_kg": model.total_mass(),
            "gravity_m_s2": g,
            "crouch": crouch,
        }))
    }

    fn print_text(v: &Value) {
        let (r, d) = (&v["robot"], &v["derived"]);
        let s = |x: &Value| x.as_str().unwrap_or("?").to_string();
        println!(
            "robot {} ({}), URDF {}",
            s(&r["name"]),
            s(&v["robot_file"]),
            s(&d["urdf"])
        );
        println!(
            "total mass {:.6} kg",
            d["total_mass_kg"].as_f64().unwrap_or(f64::NAN)
        );
        println!("joint order: {}", d["joint_order"]);
        println!("damped by task 3: {}", d["damped_joints"]);
        println!("contacts: {}", r["contacts"]);
        if let Some(c) = d["crouch"].as_object() {
            for (name, p) in c {
                println!(
                    "crouch {name}: base {:.5} m above the soles, z_bar {:.5} m, omega_X {:.4} rad/s",
                    p["base_height_above_soles_m"].as_f64().unwrap_or(f64::NAN),
                    p["z_bar_m"].as_f64().unwrap_or(f64::NAN),
                    p["omega_x"].as_f64().unwrap_or(f64::NAN),
                );
            }
        }
    }
}
