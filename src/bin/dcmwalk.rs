//! `dcmwalk` command-line tool.
//! - `dcmwalk model X.urdf [--joints N]`: the URDF's joints, limits and total mass, for any URDF
//!   whose joint count is compiled in (`dispatch_joint_count!`); with the robot description
//!   beside it (`X.toml`), the CoM heights above its feet, `z̄` and `ω_X` of its default crouch.
//! - `dcmwalk robot [--robot models/hoap2.toml] [--package-path DIR] [--json]`: the robot spec
//!   (the description resolved against its URDF: feet in order, soles, μ, gravity, damped
//!   joints, crouch postures, joint limits), what the Python plants read.
//! - `dcmwalk plan [flat|stairs|stand] [--config FILE] [--robot FILE] [--fit-timing BOOL]
//!   [--json]`: a resolved walk, its timing fitted to the joint speeds as the daemon would
//!   (`control.gains.fit_timing`: docs/limits.md "At plan time").
//!
//! Exit codes: 0 done; 1 the robot (description, URDF) refused; 2 the command line (clap);
//! 3 a file that cannot be read or parsed; 4 the walk refused (`[walk]`, naming the field or the
//! footstep).
use clap::{Parser, Subcommand};
use dcmwalk::dispatch_joint_count;
use dcmwalk::model::{urdf_file_joint_count, Model, ModelError};
use dcmwalk::plan::fit::fit_nominal;
use dcmwalk::plan::walk_config::{leg_extension, resolve_nominal, ResolvedWalk, WalkError};
use dcmwalk::plan::{Plan, Preset, WalkConfig};
use dcmwalk::robot::{RobotDescription, RobotError};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dcmwalk",
    version,
    about = "Whole-body DCM/VRP walking controller tools"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load a URDF and print joints, limits, mass (and, with the description beside it, the CoM
    /// heights above its feet, z̄ and ω_X).
    Model {
        /// URDF file (e.g. models/hoap2.urdf).
        urdf: PathBuf,
        /// Number of revolute joints expected; detected from the file when omitted.
        #[arg(long)]
        joints: Option<usize>,
    },
    /// Print the robot spec: the description resolved against its URDF, with the facts derived
    /// from it (total mass, joint order, feet, damped joints, limits, per crouch posture: joint
    /// angles, base height, z̄ and ω_X).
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
    /// Resolve a walk (`[walk]` table, docs/walking.md) for the robot standing in a crouch
    /// posture of its description on z = 0 and print its footsteps, timing and terrain. The
    /// controller resolves the same walk against the stance it measures at the hand-over.
    Plan {
        /// A paper preset by name (when no --config is given).
        #[arg(value_enum)]
        scenario: Option<PlanScenario>,
        /// TOML file with a `[walk]` table (a daemon config or a gait file) or `scenario`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Robot description (its URDF, `package://` in $DCMWALK_PACKAGE_PATH, and its feet,
        /// postures and limits).
        #[arg(long, default_value = "models/hoap2.toml")]
        robot: PathBuf,
        /// Fit the step timing to the joint speed limits (`control.gains.fit_timing`, docs/limits.md
        /// "At plan time"); default: as the daemon would with this config and robot (the
        /// config's `control.gains.fit_timing`, else off for `control.preset = "paper"`, else the
        /// robot description's `[gains]`, the `robust` preset's).
        #[arg(long)]
        fit_timing: Option<bool>,
        /// Refuse (exit 4) a fitted plan still beyond a joint limit (`control.gains.fit_refuse`;
        /// default: the robot description's); without, a warning on stderr.
        #[arg(long)]
        fit_refuse: bool,
        /// Plan the trailing foot's toe-off (`control.gains.toe_off`, docs/limits.md "Toe-off");
        /// default: as the daemon would (the config's `control.gains.toe_off`, else off for
        /// `control.preset = "paper"`, else the robot description's `[gains]`).
        #[arg(long)]
        toe_off: Option<bool>,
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

/// Why a command failed; each kind has its exit code ([`CliError::code`]).
#[derive(Debug, thiserror::Error)]
enum CliError {
    #[error("{path}: {source}")]
    Robot { path: PathBuf, source: RobotError },
    #[error("{path}: {source}")]
    Model { path: PathBuf, source: ModelError },
    #[error("{path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Parse { path: PathBuf, why: String },
    #[error("{0}")]
    Usage(&'static str),
    #[error("{0}")]
    Walk(#[from] WalkError),
}

impl CliError {
    /// The exit code of this kind of failure (the module doc's table).
    fn code(&self) -> u8 {
        match self {
            CliError::Robot { .. } | CliError::Model { .. } => 1,
            CliError::Usage(_) => 2,
            CliError::Read { .. } | CliError::Parse { .. } => 3,
            CliError::Walk(_) => 4,
        }
    }
}

/// Package directories: `--package-path` then `$DCMWALK_PACKAGE_PATH` (`:`-separated).
fn package_dirs(cli: &[PathBuf]) -> Vec<PathBuf> {
    let env = std::env::var_os("DCMWALK_PACKAGE_PATH").unwrap_or_default();
    cli.iter()
        .cloned()
        .chain(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()))
        .collect()
}

fn robot_err(path: &Path) -> impl Fn(RobotError) -> CliError + '_ {
    move |source| CliError::Robot {
        path: path.to_path_buf(),
        source,
    }
}

/// The walk of a TOML file: its `[walk]` table, else its `scenario`, else the paper flat walk.
fn walk_of_file(path: &Path) -> Result<WalkConfig, CliError> {
    let parse = |why: String| CliError::Parse {
        path: path.to_path_buf(),
        why,
    };
    let text = std::fs::read_to_string(path).map_err(|source| CliError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| parse(e.to_string()))?;
    match (table.get("walk").cloned(), table.get("scenario").cloned()) {
        (Some(_), Some(_)) => Err(parse(
            "give either `scenario` or a `[walk]` table, not both".into(),
        )),
        (Some(w), None) => w
            .try_into::<WalkConfig>()
            .map_err(|e| parse(format!("[walk]: {e}"))),
        (None, Some(s)) => {
            let s: dcmwalk::controller::Scenario =
                s.try_into().map_err(|e| parse(format!("scenario: {e}")))?;
            Ok(WalkConfig::preset(s.preset()))
        }
        (None, None) => Ok(WalkConfig::default()),
    }
}

/// A resolved walk, its plan, and the timing fit's report (`None`: not fitted).
type Resolved = (ResolvedWalk, Option<Plan>, Option<serde_json::Value>);

/// `dcmwalk plan`'s arguments.
struct PlanArgs {
    scenario: Option<PlanScenario>,
    config: Option<PathBuf>,
    robot: PathBuf,
    fit_timing: Option<bool>,
    fit_refuse: bool,
    toe_off: Option<bool>,
    json: bool,
}

/// The walk resolved for the robot of description `path` (dispatched on its joint count), its
/// timing fitted to the joint speeds when `fit` says so and with the toe-off when `toe` does
/// (`None`: the description's gains).
fn resolve_for(
    path: &Path,
    walk: &WalkConfig,
    fit: (Option<bool>, bool),
    toe: Option<bool>,
) -> Result<Resolved, CliError> {
    fn resolve<const NJ: usize, const NV: usize>(
        path: &Path,
        walk: &WalkConfig,
        (fit, refuse): (Option<bool>, bool),
        toe: Option<bool>,
    ) -> Result<Resolved, CliError> {
        let spec = dcmwalk::robot::RobotSpec::<NJ>::load(path, &package_dirs(&[]))
            .map_err(robot_err(path))?;
        let g = spec.gains();
        let walk = &WalkConfig {
            toe_off: toe.unwrap_or(g.toe_off),
            ..walk.clone()
        };
        let (mut resolved, plan) = resolve_nominal::<NJ, NV>(&spec, walk)?;
        if !fit.unwrap_or(g.fit_timing) {
            return Ok((resolved, plan, None));
        }
        let fitted =
            fit_nominal::<NJ, NV>(&spec, &mut resolved, refuse || g.fit_refuse, g.fit_vrp)?;
        if let Some(e) = fitted.as_ref().and_then(|f| f.beyond.as_ref()) {
            eprintln!("dcmwalk plan: warning: the fitted plan is beyond a joint limit: {e}");
        }
        let report = fitted
            .as_ref()
            .map(|f| plan_json::fit(f, &spec.model().joint_names));
        Ok((resolved, fitted.map(|f| f.plan), report))
    }
    let n = RobotDescription::load(path)
        .map_err(robot_err(path))?
        .joint_count;
    dispatch_joint_count!(in [20 26] [25 31] [29 35] [32 38]; n, resolve(path, walk, fit, toe))
        .map_err(|e| robot_err(path)(RobotError::Model(e)))?
}

/// A daemon config's switch `control.gains.<key>` (`fit_timing`, `toe_off`), else off for
/// `control.preset = "paper"`; `None`: it does not say (the robot's `robust` gains decide).
fn gain_of_file(path: &Path, key: &str) -> Result<Option<bool>, CliError> {
    let text = std::fs::read_to_string(path).map_err(|source| CliError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| CliError::Parse {
        path: path.to_path_buf(),
        why: e.to_string(),
    })?;
    let control = table.get("control").and_then(|c| c.as_table());
    let key = control
        .and_then(|c| c.get("gains"))
        .and_then(|g| g.get(key))
        .and_then(|v| v.as_bool());
    let paper = control
        .and_then(|c| c.get("preset"))
        .and_then(|p| p.as_str())
        == Some("paper");
    Ok(key.or(paper.then_some(false)))
}

fn plan_cmd(a: &PlanArgs) -> Result<String, CliError> {
    let walk = match (&a.config, a.scenario) {
        (Some(_), Some(_)) => return Err(CliError::Usage("give a scenario or --config, not both")),
        (Some(c), None) => walk_of_file(c)?,
        (None, s) => WalkConfig::preset(match s.unwrap_or(PlanScenario::Flat) {
            PlanScenario::Flat => Preset::PaperFlat,
            PlanScenario::Stairs => Preset::PaperStairs,
            PlanScenario::Stand => Preset::Stand,
        }),
    };
    let fit = match (a.fit_timing, &a.config) {
        (Some(f), _) => Some(f),
        (None, Some(c)) => gain_of_file(c, "fit_timing")?,
        (None, None) => None,
    };
    let toe = match (a.toe_off, &a.config) {
        (Some(t), _) => Some(t),
        (None, Some(c)) => gain_of_file(c, "toe_off")?,
        (None, None) => None,
    };
    let (resolved, plan, fit) = resolve_for(&a.robot, &walk, (fit, a.fit_refuse), toe)?;
    if a.json {
        let mut v = plan_json::walk(&resolved, plan.as_ref());
        v["fit"] = fit.unwrap_or(serde_json::Value::Null);
        return Ok(v.to_string());
    }
    Ok(plan_table(&resolved, plan.as_ref()))
}

/// The resolved walk as a table (`dcmwalk plan`).
fn plan_table(resolved: &ResolvedWalk, plan: Option<&Plan>) -> String {
    let mut out = String::new();
    let swings = plan.map(|p| p.swings()).unwrap_or(&[]);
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
    let duration = plan.map_or("- (standing)".to_string(), |p| {
        format!("{:.3} s", p.duration())
    });
    out.push_str(&format!(
        "{} footsteps, {} terrain boxes, plan duration {duration}\n",
        resolved.footsteps.len(),
        resolved.terrain.len(),
    ));
    if let Some(p) = plan {
        let e = leg_extension(p, &resolved.reach);
        out.push_str(&format!(
            "max leg extension {:.3} of the straight leg ({:?} leg, t = {:.3} s, step {})\n",
            e.ratio, e.side, e.t, e.step
        ));
    }
    out
}

/// `dcmwalk model`: the URDF's joint count (or `--joints`) picks the instantiation.
fn model_cmd(urdf: &Path, joints: Option<usize>) -> Result<(), CliError> {
    let model_err = |source| CliError::Model {
        path: urdf.to_path_buf(),
        source,
    };
    let found = urdf_file_joint_count(urdf).map_err(model_err)?;
    if let Some(expected) = joints.filter(|&n| n != found) {
        return Err(model_err(ModelError::JointCount { found, expected }));
    }
    dispatch_joint_count!(found, report(urdf)).map_err(model_err)?
}

fn report<const NJ: usize, const NV: usize>(urdf: &Path) -> Result<(), CliError> {
    let model = Model::<NJ>::from_urdf_file(urdf).map_err(|source| CliError::Model {
        path: urdf.to_path_buf(),
        source,
    })?;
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
    // The feet and the crouch are the robot description's: the one beside the URDF, if any.
    let beside = urdf.with_extension("toml");
    if !beside.is_file() {
        let mut data = dcmwalk::rbd::Data::<NJ, NV>::new(&model);
        dcmwalk::rbd::kinematics(&model, &mut data, &Default::default());
        dcmwalk::rbd::com(&model, &mut data);
        let c = data.r_com_w;
        println!(
            "CoM at q = 0 in the base frame: ({:.5}, {:.5}, {:.5}) m (feet and crouch: \
             `dcmwalk robot --robot <description>.toml`)",
            c.x, c.y, c.z
        );
        return Ok(());
    }
    let desc = RobotDescription::load(&beside).map_err(robot_err(&beside))?;
    let spec = dcmwalk::robot::RobotSpec::from_model(desc, model).map_err(robot_err(&beside))?;
    report_crouch::<NJ, NV>(&spec, &beside);
    Ok(())
}

/// The CoM heights above the feet of `spec` at q = 0 and in its default crouch, z̄ and ω_X.
fn report_crouch<const NJ: usize, const NV: usize>(
    spec: &dcmwalk::robot::RobotSpec<NJ>,
    path: &Path,
) {
    use dcmwalk::rbd::{posture, Data};
    let (model, feet) = (spec.model(), &spec.feet().frames);
    let mut data = Data::<NJ, NV>::new(model);
    let z0 = posture::com_height_above_feet(model, &mut data, &nalgebra::SVector::zeros(), feet);
    println!("CoM height above the soles, q = 0 (legs straight, arms forward): {z0:.5} m");
    let gait = &spec.description().default_gait;
    let z_bar = posture::com_height_above_feet(model, &mut data, spec.default_crouch(), feet);
    println!(
        "CoM height above the soles, crouch `{gait}` of {}: {z_bar:.5} m",
        path.display()
    );
    let omega_x = dcmwalk::lipm::omega_x(model.g(), z_bar);
    println!("z_bar = {z_bar:.5} m, omega_X = sqrt(g / z_bar) = {omega_x:.4} rad/s");
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan {
            scenario,
            config,
            robot,
            fit_timing,
            fit_refuse,
            toe_off,
            json,
        } => plan_cmd(&PlanArgs {
            scenario,
            config,
            robot,
            fit_timing,
            fit_refuse,
            toe_off,
            json,
        })
        .map(|out| println!("{}", out.trim_end())),
        Command::Robot {
            robot,
            package_path,
            json,
        } => robot_cmd::run(&robot, &package_dirs(&package_path), json),
        Command::Model { urdf, joints } => model_cmd(&urdf, joints),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.code())
        }
    }
}

/// `dcmwalk robot`: the spec, as JSON or text.
mod robot_cmd {
    use super::{robot_err, CliError};
    use dcmwalk::dispatch_joint_count;
    use dcmwalk::rbd::{posture, Data};
    use dcmwalk::robot::{RobotDescription, RobotError, RobotSpec};
    use serde_json::{json, Value};
    use std::path::{Path, PathBuf};

    pub fn run(path: &Path, dirs: &[PathBuf], as_json: bool) -> Result<(), CliError> {
        let robot = RobotDescription::load(path).map_err(robot_err(path))?;
        let v = dispatch_joint_count!(robot.joint_count, derived(path, dirs))
            .map_err(|e| robot_err(path)(RobotError::Model(e)))??;
        let out = json!({ "robot_file": path.display().to_string(), "robot": robot, "derived": v });
        if as_json {
            println!("{out}");
        } else {
            print_text(&out);
        }
        Ok(())
    }

    /// The spec's facts (`derived`): what the description and its URDF resolve to.
    fn derived<const NJ: usize, const NV: usize>(
        path: &Path,
        dirs: &[PathBuf],
    ) -> Result<Value, CliError> {
        let spec = RobotSpec::<NJ>::load(path, dirs).map_err(robot_err(path))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let urdf = spec
            .description()
            .resolve_urdf(dir, dirs)
            .map_err(robot_err(path))?;
        let model = spec.model();
        let names = &model.joint_names;
        Ok(json!({
            "urdf": urdf.display().to_string(),
            "joint_order": names.to_vec(),
            "feet": feet(&spec),
            "damped_joints": names
                .iter()
                .zip(spec.damped())
                .filter(|(_, d)| **d)
                .map(|(n, _)| n.clone())
                .collect::<Vec<_>>(),
            "total_mass_kg": model.total_mass(),
            "gravity_m_s2": model.g(),
            "gravity_w": model.gravity.to_array(),
            "crouch": crouch::<NJ, NV>(&spec),
            "limits": limits(&spec),
        }))
    }

    /// The feet in their order (right, left): frame, side, sole rectangle, μ.
    fn feet<const NJ: usize>(spec: &RobotSpec<NJ>) -> Value {
        let f = spec.feet();
        let s = f.contact.sole;
        let one = |i: usize, side: &str| {
            json!({"frame": f.names[i], "side": side,
                   "sole": {"x_min": s.x_min, "x_max": s.x_max, "y_min": s.y_min, "y_max": s.y_max},
                   "friction_mu": f.contact.friction_mu})
        };
        json!([one(0, "right"), one(1, "left")])
    }

    /// Per crouch posture: joint angles, base height above the soles, z̄, ω_X.
    fn crouch<const NJ: usize, const NV: usize>(spec: &RobotSpec<NJ>) -> Value {
        let (model, feet) = (spec.model(), &spec.feet().frames);
        let mut data = Data::<NJ, NV>::new(model);
        let mut out = serde_json::Map::new();
        for (name, theta) in spec.crouch_postures() {
            let z_bar = posture::com_height_above_feet(model, &mut data, theta, feet);
            let s = posture::standing_on_feet(model, &mut data, theta, feet);
            out.insert(
                name.to_string(),
                json!({
                    "theta_rad": theta.iter().copied().collect::<Vec<f64>>(),
                    "base_height_above_soles_m": s.r_base_w.z,
                    "z_bar_m": z_bar,
                    "omega_x": dcmwalk::lipm::omega_x(model.g(), z_bar),
                }),
            );
        }
        Value::Object(out)
    }

    /// Per joint (joint order): the spec's limits and the URDF's.
    fn limits<const NJ: usize>(spec: &RobotSpec<NJ>) -> Value {
        let (m, l) = (spec.model(), spec.limits());
        let rows: Vec<Value> = (0..NJ)
            .map(|k| {
                json!({"joint": m.joint_names[k],
                       "lower_rad": l.lower[k], "upper_rad": l.upper[k],
                       "velocity_rad_s": l.velocity[k], "effort_nm": l.effort[k],
                       "urdf": {"lower_rad": m.lower[k], "upper_rad": m.upper[k],
                                "velocity_rad_s": m.velocity[k], "effort_nm": m.effort[k]}})
            })
            .collect();
        Value::Array(rows)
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
        println!("feet (right, left): {}", d["feet"]);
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

/// `dcmwalk plan --json`: the resolved walk for the harness (the plant's terrain and checks).
mod plan_json {
    use dcmwalk::plan::fit::TimingFit;
    use dcmwalk::plan::joint_use::JointPeak;
    use dcmwalk::plan::walk_config::{leg_extension, swing_clearance, ResolvedWalk, WalkError};
    use dcmwalk::plan::{Footstep, Plan, Preset, Side, StepTiming, SwingProfile};
    use serde_json::{json, Value};

    fn side_name(s: Side) -> &'static str {
        match s {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    fn foot(f: &Footstep) -> Value {
        json!({"side": side_name(f.side), "r_sole_w": [f.r_sole_w.x, f.r_sole_w.y, f.r_sole_w.z], "yaw": f.yaw})
    }

    /// One footstep: `{k, side, r_sole_w, yaw, t_step, t_ds, swing, swing_height, com_dz,
    /// t_lift, t_touch}`, with terrain also `edge_margin`, `tread_margin` (`swing_clearance`;
    /// null: none).
    fn step(
        w: &ResolvedWalk,
        plan: Option<&Plan>,
        i: usize,
        f: &Footstep,
        t: &StepTiming,
    ) -> Value {
        let mut v = foot(f);
        let (kind, h) = match t.swing {
            SwingProfile::Bump { height } => ("bump", height),
            SwingProfile::LiftAcrossLower { clearance } => ("lift_across_lower", clearance),
            SwingProfile::ForwardLift { clearance } => ("forward_lift", clearance),
        };
        v["k"] = json!(i + 1);
        v["t_step"] = json!(t.t_step);
        v["t_ds"] = json!(t.t_ds);
        v["swing"] = json!(kind);
        v["swing_height"] = json!(h);
        v["com_dz"] = json!(t.com_dz);
        if let Some(s) = plan.and_then(|p| p.swings().get(i)) {
            v["t_lift"] = json!(s.t_lift);
            v["t_touch"] = json!(s.t_touch);
            if !w.terrain.is_empty() {
                let c = swing_clearance(s, &w.terrain, &w.reach.sole);
                let fin = |x: f64| x.is_finite().then_some(x);
                v["edge_margin"] = json!(fin(c.edge));
                v["tread_margin"] = json!(fin(c.tread));
            }
        }
        v
    }

    /// The timing fit's report (docs/limits.md "At plan time"): `{"given_speed_ratio",
    /// "speed": {joint, ratio, footstep}, "position": {joint, ratio, footstep}, "stretched":
    /// [footstep…], "passes", "beyond": null | {"footstep", "joint", "limit": "velocity" |
    /// "position"}}`; ratios as harness/dcmwalk_harness/limit_report.py takes them (position:
    /// `|θ − mid| / half range`).
    pub fn fit<const NJ: usize>(f: &TimingFit<NJ>, names: &[String; NJ]) -> Value {
        let peak = |(j, p): (usize, JointPeak)| json!({"joint": names[j], "ratio": p.ratio, "footstep": p.step});
        let beyond = match &f.beyond {
            Some(WalkError::JointSpeed { index, joint, .. }) => {
                json!({"footstep": index, "joint": joint, "limit": "velocity"})
            }
            Some(WalkError::JointPosition { index, joint, .. }) => {
                json!({"footstep": index, "joint": joint, "limit": "position"})
            }
            Some(e) => json!({"error": e.to_string()}),
            None => Value::Null,
        };
        json!({
            "given_speed_ratio": f.given_speed_ratio,
            "speed": peak(f.joint_use.worst_speed()),
            "position": peak(f.joint_use.worst_position()),
            "stretched": f.stretched,
            "passes": f.passes,
            "beyond": beyond,
        })
    }

    /// `{"preset", "crouch", "crouch_legs_deg", "max_leg_extension", "initial": [left, right],
    /// "footsteps": [...], "duration", "frame" (`world` | `initial_feet`), "sole": {x_min,
    /// x_max, half_width}, "terrain": [{centre, size, height}…]}` (world, m, rad, s; `centre` =
    /// bottom-face centre).
    pub fn walk(w: &ResolvedWalk, plan: Option<&Plan>) -> Value {
        let steps: Vec<Value> = w
            .footsteps
            .iter()
            .zip(&w.timing)
            .enumerate()
            .map(|(i, (f, t))| step(w, plan, i, f, t))
            .collect();
        let terrain: Vec<Value> = w
            .terrain
            .iter()
            .map(|b| json!({"centre": [b.centre_w.x, b.centre_w.y, b.centre_w.z], "size": b.size, "height": b.height}))
            .collect();
        let preset = match w.preset {
            Some(Preset::PaperFlat) => json!("paper_flat"),
            Some(Preset::PaperStairs) => json!("paper_stairs"),
            Some(Preset::Stand) => json!("stand"),
            None => Value::Null,
        };
        let ext = plan.map(|p| leg_extension(p, &w.reach));
        let sole = &w.reach.sole;
        json!({
            "preset": preset,
            "crouch": w.crouch,
            "crouch_legs_deg": w.crouch_legs_deg,
            "max_leg_extension": ext.map(|e| e.ratio),
            "initial": [foot(&w.initial.left), foot(&w.initial.right)],
            "footsteps": steps,
            "duration": plan.map(|p| p.duration()),
            "frame": if w.world_frame { "world" } else { "initial_feet" },
            "sole": {"x_min": sole.x_min, "x_max": sole.x_max, "half_width": 0.5 * sole.width()},
            "terrain": terrain,
        })
    }
}
