//! The daemon's setup (may allocate, fail and log; every failure a typed [`DaemonError`]): the
//! robot (a description or a bare URDF) and its model, the iceoryx2 services, the handshake
//! with the plant, and after its hello the library runtime and the telemetry sinks.

use crate::config::{self, Config, TelemetryFormat};
use crate::error::DaemonError;
use crate::mcap_log::{self, RunFacts};
use crate::sinks::Sinks;
use dcmwalk::bin_support::wire;
use dcmwalk::controller::ControllerConfig;
use dcmwalk::model::{urdf_file_joint_count, Model};
use dcmwalk::robot::{RobotDescription, RobotSpec};
use dcmwalk::runtime::{Runtime, RuntimeConfig};
use dcmwalk_ipc::lockstep::{Inbox, Outbox};
use dcmwalk_ipc::{
    ControllerPort, LinkError, LockstepConfig, SensorBlock, ServiceNames, StepCommandBlock,
    TelemetryBlock, WaitMode, SENSOR_FLAG_HELLO,
};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The robot of the run: a description (`model.robot`) or a bare URDF (`model.urdf`), its
/// joint count, the URDF file and the package directories.
pub struct Robot {
    /// The file the user named (description or URDF), for messages.
    pub source: PathBuf,
    /// The description and its directory (relative URDF paths start there).
    pub description: Option<(RobotDescription, PathBuf)>,
    pub urdf: PathBuf,
    package_dirs: Vec<PathBuf>,
    pub joint_count: usize,
}

impl Robot {
    /// The robot `cfg` names, its package directories from `--package-path`,
    /// `model.package_path` and `$DCMWALK_PACKAGE_PATH`.
    pub fn from_config(cfg: &Config, cli_package_path: &[PathBuf]) -> Result<Self, DaemonError> {
        let env = std::env::var_os("DCMWALK_PACKAGE_PATH").unwrap_or_default();
        let package_dirs: Vec<PathBuf> = cli_package_path
            .iter()
            .chain(&cfg.model.package_path)
            .cloned()
            .chain(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()))
            .collect();
        // The description `model.robot` names, read with the config (`Config::load`).
        match &cfg.robot {
            Some(config::RobotSource { path, description }) => {
                let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
                let urdf = description
                    .resolve_urdf(&dir, &package_dirs)
                    .map_err(|source| DaemonError::Robot {
                        path: path.clone(),
                        source,
                    })?;
                Ok(Self {
                    source: path.clone(),
                    joint_count: description.joint_count,
                    description: Some((description.clone(), dir)),
                    urdf,
                    package_dirs,
                })
            }
            None => {
                let urdf = cfg.model.urdf.clone();
                let joint_count =
                    urdf_file_joint_count(&urdf).map_err(|source| DaemonError::Model {
                        path: urdf.clone(),
                        source,
                    })?;
                Ok(Self {
                    source: urdf.clone(),
                    description: None,
                    urdf,
                    package_dirs,
                    joint_count,
                })
            }
        }
    }

    /// The `NJ`-joint robot spec: the description's ([`RobotDescription::load_model`]: URDF,
    /// extra frames, checks), or for a bare URDF `X.urdf` the description `X.toml` beside it
    /// (its feet, soles, postures and limits: a URDF alone has none).
    pub fn spec<const NJ: usize>(&self) -> Result<RobotSpec<NJ>, DaemonError> {
        let robot_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| DaemonError::Robot { path, source }
        };
        let (desc, model, path) = match &self.description {
            Some((desc, dir)) => {
                let model = desc
                    .load_model::<NJ>(dir, &self.package_dirs)
                    .map_err(robot_err(&self.source))?;
                (desc.clone(), model, self.source.clone())
            }
            None => {
                let beside = self.urdf.with_extension("toml");
                if !beside.is_file() {
                    return Err(DaemonError::NoDescription {
                        urdf: self.urdf.clone(),
                        beside,
                    });
                }
                let desc = RobotDescription::load(&beside).map_err(robot_err(&beside))?;
                let model = Model::<NJ>::from_urdf_file(&self.urdf).map_err(|source| {
                    DaemonError::Model {
                        path: self.urdf.clone(),
                        source,
                    }
                })?;
                (desc, model, beside)
            }
        };
        RobotSpec::from_model(desc, model).map_err(robot_err(&path))
    }
}

/// The lockstep port, the telemetry outbox and the step-command inbox.
pub struct Services {
    pub port: ControllerPort,
    pub telemetry: Outbox<TelemetryBlock>,
    pub steps: Inbox<StepCommandBlock>,
}

/// The lockstep port and the telemetry and step-command services.
pub fn open_services(cfg: &Config) -> Result<Services, DaemonError> {
    let Some(wait) = WaitMode::parse(&cfg.ipc.wait) else {
        return Err(DaemonError::WaitMode(cfg.ipc.wait.clone()));
    };
    let ipc = |what: &'static str| move |source| DaemonError::Ipc { what, source };
    let port = ControllerPort::open(&LockstepConfig {
        instance: cfg.ipc.instance.clone(),
        node_name: "dcmwalkd".into(),
        wait,
        spin_budget: Duration::from_micros(cfg.ipc.spin_budget_us),
    })
    .map_err(ipc("iceoryx2 setup"))?;
    let names = ServiceNames::new(&cfg.ipc.instance);
    let telemetry =
        Outbox::<TelemetryBlock>::open(port.node(), &names.telemetry, &names.telemetry_event)
            .map_err(ipc("iceoryx2 telemetry service"))?;
    let steps = Inbox::<StepCommandBlock>::open(port.node(), &names.steps, &names.steps_event)
        .map_err(ipc("iceoryx2 steps service"))?;
    Ok(Services {
        port,
        telemetry,
        steps,
    })
}

/// Waits (bounded) for the plant's hello sample: the hand-over state (the newest pending hello:
/// a plant holding on its own sends one per step). A stop/continue of either side in between
/// is retried by the wait.
pub fn handshake(port: &ControllerPort, timeout: Duration) -> Result<SensorBlock, DaemonError> {
    let mut s = SensorBlock::default();
    let deadline = std::time::Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match port.wait_sensor(&mut s, left) {
            Ok(()) if s.flags & SENSOR_FLAG_HELLO != 0 => {
                let mut newer = SensorBlock::default();
                if let Ok(true) = port.poll_latest_sensor(&mut newer) {
                    if newer.flags & SENSOR_FLAG_HELLO != 0 {
                        s = newer;
                    }
                }
                return Ok(s);
            }
            Ok(()) => {} // a sample of an earlier session: wait for the hello
            Err(LinkError::Timeout) => {
                return Err(DaemonError::NoPlant {
                    ms: timeout.as_millis(),
                })
            }
            Err(LinkError::Terminated) => return Err(DaemonError::SignalBeforePlant),
            Err(e) => return Err(DaemonError::Handshake(e)),
        }
    }
}

/// The library runtime's settings of the config.
pub fn runtime_config(cfg: &Config) -> RuntimeConfig {
    RuntimeConfig {
        safety: cfg.safety,
        period_s: cfg.loop_.period_us as f64 * 1e-6,
        allow_seq_gaps: cfg.loop_.mode == config::LoopMode::FreeRunning,
        estimator: cfg.estimator,
        estimator_config: cfg.kinematic_inertial,
    }
}

/// After the plant's hello: its joint count checked, the runtime set up on the hello's state
/// (state source, controller, plan), the telemetry sinks. `fitted_timing`: the walk's timing as
/// fitted at load (the controller plans it as given). An error: the caller shuts the plant down.
pub fn after_hello<const NJ: usize, const NV: usize>(
    cfg: &Config,
    robot: &Robot,
    spec: &RobotSpec<NJ>,
    hello: &SensorBlock,
    fitted_timing: Option<Vec<dcmwalk::plan::StepTiming>>,
) -> Result<(Runtime<NJ, NV>, Sinks<NJ>), DaemonError> {
    if hello.n_joints as usize != NJ {
        return Err(DaemonError::HelloJointCount {
            got: hello.n_joints,
            expected: NJ,
            path: robot.source.clone(),
        });
    }
    let controller = ControllerConfig {
        control: cfg.control,
        walk: Some(cfg.walk()),
        fitted_timing,
        ..Default::default()
    };
    let hello = wire::sensors::<NJ>(hello);
    let runtime = Runtime::new(spec, controller, runtime_config(cfg), &hello)?;
    let mcap = match (cfg.telemetry.format, &cfg.telemetry.file) {
        (TelemetryFormat::Mcap, Some(_)) => {
            let c = runtime.controller();
            let steps = c.plan().map_or(&[][..], |p| p.footsteps());
            let walk = cfg.walk();
            let run = RunFacts {
                walk: &walk,
                every_3d: cfg.telemetry.mcap_3d_every,
                config_toml: cfg.to_toml(),
            };
            let state0 = runtime.hand_over_state();
            Some(mcap_log::Setup::from_daemon::<NV>(
                run,
                &robot.urdf,
                c.model(),
                spec.feet(),
                steps,
                state0,
            )?)
        }
        _ => None,
    };
    let sinks = Sinks::<NJ>::start::<NV>(cfg.telemetry.file.clone(), mcap)?;
    Ok((runtime, sinks))
}
