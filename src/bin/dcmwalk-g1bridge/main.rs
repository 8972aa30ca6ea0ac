//! `dcmwalk-g1bridge`: the bridge between `dcmwalkd` (iceoryx2 blocks, the daemon free-running)
//! and a Unitree G1's low-level DDS interface (`rt/lowstate` → the sensor block, the command
//! block → `rt/lowcmd`). docs/g1-bridge.md. The pure parts (messages, CDR, CRC, joint map,
//! the command safety logic) build and test without the `dds` feature.
// Without `dds` the transport's consumers (topics, exit codes of the loop) are not compiled.
#![cfg_attr(not(feature = "dds"), allow(dead_code))]
mod config;
mod convert;
mod core;
mod crc;
#[cfg(feature = "dds")]
mod dds;
mod footforce;
#[cfg(test)]
mod golden_tests;
mod joints;
mod msg;
mod params;
#[cfg(feature = "dds")]
mod run;
mod setup;
#[cfg(test)]
mod tests;
mod wire;

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Bridge dcmwalkd (iceoryx2) to a Unitree G1 (DDS rt/lowstate, rt/lowcmd).
#[derive(Parser, Debug)]
#[command(version)]
struct Cli {
    /// The robot interface file (rate, DDS, safety, motor index).
    #[arg(long, default_value = "models/g1_dds.toml")]
    config: PathBuf,
    /// Directory holding the URDF's package (repeatable; then $DCMWALK_PACKAGE_PATH).
    #[arg(long)]
    package_path: Vec<PathBuf>,
    /// iceoryx2 instance shared with dcmwalkd.
    #[arg(long, default_value = "default")]
    instance: String,
    /// DDS domain (overrides the file: 1 = the double / unitree_mujoco, 0 = the robot).
    #[arg(long)]
    domain: Option<u16>,
    /// Local address of the interface DDS uses (overrides the file).
    #[arg(long)]
    interface_ip: Option<std::net::IpAddr>,
    /// Stop (damping first) after this many seconds.
    #[arg(long)]
    max_seconds: Option<f64>,
    /// Check the set-up (file, description, URDF, joint map), print the map, exit.
    #[arg(long)]
    check: bool,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() {
                setup::EXIT_CONFIG
            } else {
                0
            });
        }
    };
    let mut s = match setup::load(&cli.config, &setup::package_dirs(&cli.package_path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("dcmwalk-g1bridge: error: {e}");
            return ExitCode::from(e.code());
        }
    };
    if let Some(d) = cli.domain {
        s.cfg.dds.domain = d;
    }
    if let Some(ip) = cli.interface_ip {
        s.cfg.dds.interface_ip = ip;
    }
    if cli.check {
        for (j, name) in s.joint_names.iter().enumerate() {
            println!("joint {j:2} {name:28} motor {:2}", s.params.map.motor[j]);
        }
        println!(
            "rate {} Hz (dcmwalkd: --mode free-running, loop.period_us = {}), domain {}, interface {}",
            s.cfg.rate_hz,
            s.params.period_ns / 1000,
            s.cfg.dds.domain,
            s.cfg.dds.interface_ip
        );
        return ExitCode::SUCCESS;
    }
    run_bridge(s, &cli)
}

#[cfg(not(feature = "dds"))]
fn run_bridge(_s: setup::Setup, _cli: &Cli) -> ExitCode {
    eprintln!(
        "dcmwalk-g1bridge: error: built without the `dds` feature (cargo build --release \
         --features dds --bin dcmwalk-g1bridge); only --check works"
    );
    ExitCode::from(setup::EXIT_CONFIG)
}

#[cfg(feature = "dds")]
fn run_bridge(s: setup::Setup, cli: &Cli) -> ExitCode {
    let dds = match dds::Dds::open(&s.cfg.dds) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("dcmwalk-g1bridge: error: {e}");
            return ExitCode::from(setup::EXIT_SETUP);
        }
    };
    eprintln!(
        "dcmwalk-g1bridge: domain {} on {}, {} Hz, instance {:?}",
        s.cfg.dds.domain, s.cfg.dds.interface_ip, s.cfg.rate_hz, cli.instance
    );
    match run::run(s, dds, &cli.instance, cli.max_seconds) {
        Ok(r) => {
            summary(&r);
            if r.end != run::End::Shutdown {
                eprintln!("dcmwalk-g1bridge: error: {}", r.end.name());
            }
            ExitCode::from(r.end.code())
        }
        Err(e) => {
            eprintln!("dcmwalk-g1bridge: error: {e}");
            ExitCode::from(setup::EXIT_SETUP)
        }
    }
}

#[cfg(feature = "dds")]
fn summary(r: &run::Report) {
    let (n, end) = (&r.n, r.end);
    let v = serde_json::json!({
        "exit": end.name(),
        "code": end.code(),
        "phase": run::describe(r.phase),
        "safe_since_s": r.safe_since_s,
        "feet_fz_mean_n": r.feet_fz_mean_n,
        "states_ok": n.states_ok,
        "bad_crc": n.bad_crc,
        "bad_decode": n.bad_decode,
        "stale_ticks": n.stale_ticks,
        "commands_applied": n.commands_applied,
        "commands_stale": n.commands_stale,
        "commands_old": n.commands_old,
        "damping_sent": n.damping_sent,
        "tau_clipped": n.tau_clipped,
        "lowcmd_sent": n.lowcmd_sent,
        "state_gap_max_ms": n.state_gap_max_ns as f64 * 1e-6,
        "latency_n": r.lat.us.len(),
        "latency_p50_us": r.lat.quantile(0.5),
        "latency_p99_us": r.lat.quantile(0.99),
        "latency_max_us": r.lat.quantile(1.0),
    });
    println!("SUMMARY {v}");
}
