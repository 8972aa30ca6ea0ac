//! `dcmwalkd`: the control daemon beside a plant (lands with the daemon issue).
// The loop that uses every piece lands with the daemon issue.
#![allow(dead_code)]
mod config;
mod histogram;
mod rt;

use clap::Parser;
use std::path::PathBuf;

/// Command line; flags override the config file.
#[derive(Parser, Debug)]
#[command(
    name = "dcmwalkd",
    about = "Whole-body walking controller daemon (HOAP-2)"
)]
struct Cli {
    /// TOML config file (defaults: the paper's gains, models/hoap2.urdf).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the effective config and exit.
    #[arg(long)]
    print_config: bool,
    /// Loop mode (overrides `loop.mode`).
    #[arg(long, value_enum)]
    mode: Option<config::LoopMode>,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let mut cfg = match &cli.config {
        Some(p) => match config::Config::from_file(p) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("dcmwalkd: {e}");
                return std::process::ExitCode::from(2);
            }
        },
        None => config::Config::default(),
    };
    if let Some(m) = cli.mode {
        cfg.loop_.mode = m;
    }
    if cli.print_config {
        print!("{}", cfg.to_toml());
        return std::process::ExitCode::SUCCESS;
    }
    for w in rt::setup(&cfg.rt) {
        eprintln!("dcmwalkd: warning: {w}");
    }
    let mut h = histogram::Histogram::new();
    h.record(rt::now_ns() % 1000);
    eprintln!("dcmwalkd: the control loop lands with the daemon issue");
    std::process::ExitCode::from(3)
}
