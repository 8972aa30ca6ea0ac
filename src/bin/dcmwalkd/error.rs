//! The daemon's errors at its edge: every way the setup can fail, typed, each with its exit
//! code (docs/daemon.md "Exit codes"); `main` prints the message and exits with the code.

use crate::config::ConfigError;
use crate::mcap_log::McapSetupError;
use crate::sinks::SinkError;
use dcmwalk::model::ModelError;
use dcmwalk::plan::walk_config::WalkError;
use dcmwalk::robot::RobotError;
use dcmwalk_ipc::lockstep::SetupError as IpcSetupError;
use dcmwalk_ipc::LinkError;
use std::path::PathBuf;

/// Exit code: bad CLI or config.
pub const EXIT_CONFIG: u8 = 2;
/// Exit code 3 (plant missing after the handshake, or an iceoryx2 link failure): the pacer's.
pub use dcmwalk::bin_support::pacer::EXIT_PEER;
/// Exit code: no plant within `loop.connect_timeout_ms`.
pub const EXIT_NO_PLANT: u8 = 4;
/// Exit code: setup failed (URDF, services, controller, telemetry file, threads).
pub const EXIT_SETUP: u8 = 5;

/// Why the daemon did not get to its loop.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The config file, the robot description's defaults or a flag (the field named).
    #[error("{0}")]
    Config(#[from] ConfigError),
    #[error("{0} (after command-line overrides)")]
    Overrides(ConfigError),
    /// The walk refused at load (the field or footstep named).
    #[error("config: {0}")]
    Walk(#[from] WalkError),
    #[error("ipc.wait = {0:?}")]
    WaitMode(String),
    /// The robot description against its URDF, or its feet.
    #[error("{path}: {source}")]
    Robot { path: PathBuf, source: RobotError },
    /// A bare URDF (`model.urdf`) without the robot description beside it.
    #[error(
        "{urdf}: no robot description beside it ({beside}): a URDF has no feet, soles or \
         crouch postures; give --robot FILE"
    )]
    NoDescription { urdf: PathBuf, beside: PathBuf },
    /// The URDF, or a joint count without a compiled instantiation.
    #[error("{path}: {source}")]
    Model { path: PathBuf, source: ModelError },
    #[error("{what}: {source}")]
    Ipc {
        what: &'static str,
        source: IpcSetupError,
    },
    #[error("no plant within {ms} ms (is the plant running with the same instance?)")]
    NoPlant { ms: u128 },
    #[error("terminated by signal before the plant came")]
    SignalBeforePlant,
    #[error("waiting for the plant: {0}")]
    Handshake(LinkError),
    #[error(
        "the plant's hello has sensor field `n_joints` = {got}, the model ({path}) has \
         {expected} joints: plant and controller run different robots"
    )]
    HelloJointCount {
        got: u32,
        expected: usize,
        path: PathBuf,
    },
    #[error(transparent)]
    Runtime(#[from] dcmwalk::runtime::SetupError),
    #[error(transparent)]
    Mcap(#[from] McapSetupError),
    #[error(transparent)]
    Sink(#[from] SinkError),
    #[error("cannot start the SIGUSR1 reporter: {0}")]
    Reporter(std::io::Error),
    #[error("cannot answer the plant's hello")]
    AnswerHello,
}

impl DaemonError {
    /// The process exit code.
    pub fn code(&self) -> u8 {
        use DaemonError::*;
        match self {
            Config(_) | Overrides(_) | Walk(_) | WaitMode(_) => EXIT_CONFIG,
            NoPlant { .. } => EXIT_NO_PLANT,
            SignalBeforePlant => 0,
            Handshake(_) | AnswerHello => EXIT_PEER,
            Robot { .. }
            | NoDescription { .. }
            | Model { .. }
            | Ipc { .. }
            | HelloJointCount { .. }
            | Runtime(_)
            | Mcap(_)
            | Sink(_)
            | Reporter(_) => EXIT_SETUP,
        }
    }

    /// How `main` prints it: a config error as `dcmwalkd: <message>`, the others as
    /// `dcmwalkd: error: <message>`.
    pub fn print(&self) {
        match self {
            DaemonError::Config(_) | DaemonError::Overrides(_) => eprintln!("dcmwalkd: {self}"),
            _ => eprintln!("dcmwalkd: error: {self}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented codes: 2 config, 3 peer, 4 no plant, 5 setup, 0 a signal before the
    /// plant came.
    #[test]
    fn each_error_has_its_documented_exit_code() {
        let cases = [
            (DaemonError::WaitMode("x".into()), 2),
            (DaemonError::Handshake(LinkError::Receive), 3),
            (DaemonError::AnswerHello, 3),
            (DaemonError::NoPlant { ms: 200 }, 4),
            (DaemonError::SignalBeforePlant, 0),
            (
                DaemonError::HelloJointCount {
                    got: 25,
                    expected: 20,
                    path: "m.urdf".into(),
                },
                5,
            ),
            (DaemonError::Reporter(std::io::Error::other("x")), 5),
            (
                DaemonError::NoDescription {
                    urdf: "m.urdf".into(),
                    beside: "m.toml".into(),
                },
                5,
            ),
        ];
        for (e, code) in cases {
            assert_eq!(e.code(), code, "{e}");
        }
        let e = DaemonError::NoPlant { ms: 200 }.to_string();
        assert!(e.starts_with("no plant within 200 ms"), "{e}");
    }
}
