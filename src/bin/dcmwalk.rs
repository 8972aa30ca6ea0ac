//! `dcmwalk` command-line tool. `dcmwalk model models/hoap2.urdf [--joints 20|25]` prints the
//! joint list, total mass, CoM heights (q = 0 and the paper's crouch), `z̄` and `ω_X`.
use clap::{Parser, Subcommand};
use dcmwalk::model::{Model, ModelError, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{posture, Data, G_W};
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

/// Supported joint counts (one model instantiation each).
#[derive(Clone, Copy, clap::ValueEnum)]
enum Joints {
    #[value(name = "20")]
    J20,
    #[value(name = "25")]
    J25,
}

#[derive(Subcommand)]
enum Command {
    /// Load a URDF and print joints, mass, CoM heights, z̄ and ω_X.
    Model {
        /// URDF file (e.g. models/hoap2.urdf).
        urdf: PathBuf,
        /// Number of revolute joints; detected from the file when omitted.
        #[arg(long, value_enum)]
        joints: Option<Joints>,
    },
    /// Print a scenario's planned footsteps (and the stairs boxes) as JSON, for the HOAP-2
    /// initial stance (sole frames at y = ±0.039 m on z = 0). The controller plans the same
    /// rule from the measured hand-over stance.
    Plan {
        #[arg(value_enum)]
        scenario: PlanScenario,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum PlanScenario {
    Flat,
    Stairs,
}

fn plan_json(scenario: PlanScenario) -> Result<String, dcmwalk::plan::PlanError> {
    use dcmwalk::plan::{
        boxes_json, flat, stairs, stairs_boxes, FlatParams, InitialFeet, Side, StairsParams,
    };
    let initial = InitialFeet::hoap2();
    let (steps, boxes) = match scenario {
        PlanScenario::Flat => (flat(&FlatParams::paper(initial))?, String::from("[]")),
        PlanScenario::Stairs => {
            let p = StairsParams::paper(initial);
            (stairs(&p)?, boxes_json(&stairs_boxes(&p)?))
        }
    };
    let steps: Vec<String> = steps
        .iter()
        .map(|f| {
            let side = if f.side == Side::Left {
                "left"
            } else {
                "right"
            };
            format!(
                "{{\"side\":\"{side}\",\"r_sole_w\":[{:?},{:?},{:?}],\"yaw\":{:?}}}",
                f.r_sole_w.x, f.r_sole_w.y, f.r_sole_w.z, f.yaw
            )
        })
        .collect();
    Ok(format!(
        "{{\"footsteps\":[{}],\"boxes\":{boxes}}}",
        steps.join(",")
    ))
}

fn report<const NJ: usize, const NV: usize>(urdf: &PathBuf) -> Result<(), ModelError> {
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
    let z0 = posture::com_height_above_soles(&model, &mut data, &nalgebra::SVector::zeros())?;
    println!("CoM height above the soles, q = 0 (legs straight, arms forward): {z0:.5} m");
    let crouch = posture::paper_crouch(&model)?;
    let z_bar = posture::com_height_above_soles(&model, &mut data, &crouch)?;
    println!("CoM height above the soles, paper's crouch (-30/+60/-30 deg, shoulder +100, elbow -30): {z_bar:.5} m");
    let omega_x = (-G_W.z / z_bar).sqrt();
    println!("z_bar = {z_bar:.5} m, omega_X = sqrt(g / z_bar) = {omega_x:.4} rad/s");
    Ok(())
}

fn run(urdf: &PathBuf, joints: Option<Joints>) -> Result<(), ModelError> {
    match joints {
        Some(Joints::J20) => report::<HOAP2_NJ, HOAP2_NV>(urdf),
        Some(Joints::J25) => report::<25, 31>(urdf),
        None => match report::<HOAP2_NJ, HOAP2_NV>(urdf) {
            Err(ModelError::JointCount { found: 25, .. }) => report::<25, 31>(urdf),
            r => r,
        },
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Plan { scenario } => match plan_json(scenario) {
            Ok(j) => {
                println!("{j}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Command::Model { urdf, joints } => match run(&urdf, joints) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}
