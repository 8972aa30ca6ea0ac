//! Why `dcmwalk-bench` could not measure (exit 2; `--compare` above its tolerance is exit 1,
//! not an error).

use dcmwalk::control::StageError;
use dcmwalk::estimate::{EstimateError, LegError};
use dcmwalk::model::ModelError;
use dcmwalk::robot::RobotError;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("model {path}: {source}")]
    Model { path: PathBuf, source: ModelError },
    /// A frame or joint the model lacks.
    #[error("{0}")]
    Frames(#[from] ModelError),
    /// HOAP-2's description or one of its crouch postures.
    #[error("{0}")]
    Robot(#[from] RobotError),
    #[error("controller setup: {0}")]
    Controller(#[from] dcmwalk::controller::SetupError),
    #[error("runtime setup: {0}")]
    Runtime(#[from] dcmwalk::runtime::SetupError),
    #[error("estimator setup: {0}")]
    EstimatorSetup(#[from] LegError),
    #[error("{what}: tick at t = {t}: {source}")]
    Tick {
        what: String,
        t: f64,
        source: StageError,
    },
    #[error("{what}: estimator at t = {t}: {source}")]
    Estimate {
        what: String,
        t: f64,
        source: EstimateError,
    },
    #[error("{what}: singular contact dynamics at t = {t}")]
    Singular { what: &'static str, t: f64 },
    #[error("{what}: the runtime faulted at t = {t}: {fault}")]
    Fault {
        what: &'static str,
        t: f64,
        fault: dcmwalk::runtime::Fault,
    },
    #[error("{0}: no plan")]
    NoPlan(&'static str),
    /// A comparison needs a recording of this walk and the recordings have none.
    #[error("no recording of the {0} walk")]
    NoRecording(&'static str),
    #[error("IK kernel: {0}")]
    Ik(StageError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path}: {source} (generate it: harness/bench_peers.py gen-states)")]
    StatesFile {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("states {path}: {source}")]
    States { path: PathBuf, source: StatesError },
    /// A file whose content is not what this binary writes or reads (its format named).
    #[error("{path}: {why}")]
    Content { path: PathBuf, why: String },
}

impl BenchError {
    /// An I/O error on `path`.
    pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| BenchError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// A content error of `path`.
    pub fn content(path: &Path, why: impl Into<String>) -> Self {
        BenchError::Content {
            path: path.to_path_buf(),
            why: why.into(),
        }
    }
}

/// What is wrong with a states file.
#[derive(Debug, thiserror::Error)]
pub enum StatesError {
    #[error("format {0} is not dcmwalk-bench-states/1")]
    Format(String),
    #[error("no joint_names")]
    NoNames,
    #[error("{0} joint names, the model has {1}")]
    NameCount(usize, usize),
    #[error("a joint name is not a string")]
    NameType,
    #[error("{0}")]
    Joint(dcmwalk::model::ModelError),
    #[error("joint {name} at {at}, model index {index}")]
    Order {
        name: String,
        at: usize,
        index: usize,
    },
    #[error("no states array")]
    NoStates,
    #[error("no states")]
    Empty,
    #[error("missing {0}")]
    Missing(String),
    #[error("{key} has {got} values, expected {want}")]
    Length {
        key: String,
        got: usize,
        want: usize,
    },
    #[error("{0} not numeric")]
    NotNumber(String),
}
