//! Setup (may allocate and fail): the interface file, the robot description resolved into its
//! spec (model, feet, limits, joint names, postures), the joint map and the start-up posture;
//! the exit codes.
use crate::config::{BridgeConfig, ConfigError};
use crate::footforce::FootForce;
use crate::joints::{JointMap, MapError};
use crate::params::Params;
use dcmwalk::robot::{RobotDescription, RobotError, RobotSpec};
use std::path::{Path, PathBuf};

/// Exit code: bad CLI or configuration (the field named).
pub const EXIT_CONFIG: u8 = 2;
/// Exit code: the robot's state stopped after start-up, or an iceoryx2 link failed.
pub const EXIT_PEER: u8 = 3;
/// Exit code: no valid state, or the start-up gate not passed, within `connect_timeout_ms`.
pub const EXIT_NO_ROBOT: u8 = 4;
/// Exit code: setup failed (robot description, URDF, joint map, DDS, iceoryx2).
pub const EXIT_SETUP: u8 = 5;

/// The joint count of the G1 this bridge is compiled for.
pub const NJ: usize = 29;

#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("robot description {path}: {source}")]
    Robot { path: String, source: RobotError },
    #[error("{path}: {source}")]
    Map { path: String, source: MapError },
    #[error("robot description {path}: foot-force estimator: {why}")]
    Feet { path: String, why: String },
    #[error("robot description {path}: {n} joints; this bridge is for the 29-dof G1")]
    JointCount { path: String, n: usize },
}

impl SetupError {
    pub fn code(&self) -> u8 {
        match self {
            SetupError::Config(_) => EXIT_CONFIG,
            _ => EXIT_SETUP,
        }
    }
}

/// What setup hands the loop.
pub struct Setup {
    pub cfg: BridgeConfig,
    pub params: Params<NJ>,
    pub joint_names: [String; NJ],
    pub feet: FootForce<NJ, 35>,
}

/// Reads everything the bridge needs, checking it.
pub fn load(config: &Path, package_dirs: &[PathBuf]) -> Result<Setup, SetupError> {
    let cfg = BridgeConfig::load(config)?;
    let rpath = cfg.robot.display().to_string();
    let robot = |source| SetupError::Robot {
        path: rpath.clone(),
        source,
    };
    let desc = RobotDescription::load(&cfg.robot).map_err(robot)?;
    if desc.joint_count != NJ {
        return Err(SetupError::JointCount {
            path: rpath.clone(),
            n: desc.joint_count,
        });
    }
    let dir = cfg.robot.parent().unwrap_or(Path::new("."));
    let model = desc.load_model::<NJ>(dir, package_dirs).map_err(robot)?;
    let spec = RobotSpec::from_model(desc, model).map_err(robot)?;
    let model = spec.model();
    let map = JointMap::new(&model.joint_names, &cfg.motors).map_err(|source| SetupError::Map {
        path: config.display().to_string(),
        source,
    })?;
    let limits = spec.limits();
    let params = Params {
        map,
        effort: limits.effort,
        velocity: limits.velocity,
        crouch_q: (*spec.default_crouch()).into(),
        safety: cfg.safety,
        period_ns: cfg.period_ns(),
        tick_s: cfg.tick_s,
        mode_pr: cfg.mode_pr,
    };
    let joint_names = model.joint_names.clone();
    let feet = spec.feet().clone();
    let feet = FootForce::new(spec.into_model(), &feet).map_err(|why| SetupError::Feet {
        path: rpath.clone(),
        why,
    })?;
    Ok(Setup {
        joint_names,
        cfg,
        params,
        feet,
    })
}

/// Package directories: the flags, then `$DCMWALK_PACKAGE_PATH` (`:`-separated).
pub fn package_dirs(flags: &[PathBuf]) -> Vec<PathBuf> {
    let mut v = flags.to_vec();
    if let Ok(env) = std::env::var("DCMWALK_PACKAGE_PATH") {
        v.extend(env.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
    }
    v
}
