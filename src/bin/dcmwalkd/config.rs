//! The daemon's one TOML config. Each value comes from, lowest first: the built-in defaults
//! (HOAP-2's: the `robust` preset, HOAP-2's model), the robot description's `[safety]` and
//! `[gains]` (`model.robot`), the config file's keys (key by key), the command-line flags.
//! Unknown keys and out-of-range values are refused with the field (and the file) named.

use dcmwalk::bin_support::rt::RtConfig;
use dcmwalk::control::{ControlConfig, DistributionRule, GainPreset, Gains};
use dcmwalk::controller::Scenario;
use dcmwalk::estimate::EstimatorConfig;
use dcmwalk::plan::WalkConfig;
use dcmwalk::robot::{RobotDescription, RobotError};
use dcmwalk::runtime::{EstimatorKind, SafetyConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the daemon paces its ticks.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum LoopMode {
    /// Wait for each sensor sample and answer it (the plant steps on our answer).
    Lockstep,
    /// Tick at a fixed period with absolute-time sleeps; use the newest sample.
    FreeRunning,
}

/// What wakes a free-running tick.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Wake {
    /// The daemon's own period (`period_us`, absolute deadlines), the newest sample then: the
    /// sample waits up to one period for the tick.
    Period,
    /// Each new sample as it arrives (the newest if several are pending), the plant keeping its
    /// own clock: the answer follows the state at once (a robot's controller; the G1 bridge).
    Sample,
}

/// `[loop]`: pacing and the bounded waits.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    pub mode: LoopMode,
    /// Free-running: what wakes a tick (`period` by default; lockstep ignores it).
    pub wake: Wake,
    /// Tick period in free-running mode [µs] (the plant's with `wake = "sample"`: the overrun
    /// threshold, the missed periods, the safe state's clock without `t_sim`).
    pub period_us: u64,
    /// No sensor sample within this time: the plant is considered gone [ms].
    pub sample_timeout_ms: u64,
    /// How long to wait for the plant at start (handshake) [ms].
    pub connect_timeout_ms: u64,
    /// Stop after this many ticks (0 = until the plant stops or a signal).
    pub max_ticks: u64,
}

impl LoopConfig {
    /// What wakes a tick, for the start-up line ("" in lockstep).
    pub fn wake_text(&self) -> &'static str {
        match (self.mode, self.wake) {
            (LoopMode::Lockstep, _) => "",
            (LoopMode::FreeRunning, Wake::Period) => ", woken by the period",
            (LoopMode::FreeRunning, Wake::Sample) => ", woken by each sample",
        }
    }
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            mode: LoopMode::Lockstep,
            wake: Wake::Period,
            period_us: 1000,
            sample_timeout_ms: 100,
            connect_timeout_ms: 30_000,
            max_ticks: 0,
        }
    }
}

/// `[model]`: the robot, a robot description (`robot`, docs/robots.md) or a bare URDF (`urdf`,
/// HOAP-2's by default). The joint count of the one given picks the compiled instantiation.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// URDF path, relative to the working directory (used when `robot` is not given).
    pub urdf: PathBuf,
    /// Robot description (`models/<robot>.toml`), relative to the working directory; its URDF
    /// (relative to the description, or `package://`) replaces `urdf`, its `[gains]` and
    /// `[safety]` are the defaults of `[control.gains]` and `[safety]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<PathBuf>,
    /// Directories holding packages for a `package://` URDF, searched after `--package-path`
    /// and before `$DCMWALK_PACKAGE_PATH`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub package_path: Vec<PathBuf>,
}

/// The default `model.urdf` (HOAP-2).
pub const DEFAULT_URDF: &str = "models/hoap2.urdf";

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            urdf: PathBuf::from(DEFAULT_URDF),
            robot: None,
            package_path: Vec::new(),
        }
    }
}

/// `[ipc]`: which plant to talk to and how to wait.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct IpcConfig {
    /// Service instance: `dcmwalk/<instance>/...` (one plant/controller pair per instance).
    pub instance: String,
    /// `listener` (sleep in the event listener), `spin` (busy poll), `hybrid` (spin, then sleep).
    pub wait: String,
    /// Hybrid mode: busy-poll time before sleeping [µs].
    pub spin_budget_us: u64,
}

impl Default for IpcConfig {
    fn default() -> Self {
        Self {
            instance: dcmwalk_ipc::DEFAULT_INSTANCE.to_string(),
            wait: "listener".to_string(),
            spin_budget_us: 50,
        }
    }
}

/// Telemetry file format (docs/telemetry.md).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TelemetryFormat {
    /// One CSV row per tick.
    #[default]
    Csv,
    /// MCAP with Foxglove schemas: the CSV columns per tick, the robot in 3-D, scene markers.
    Mcap,
}

/// `[telemetry]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TelemetryConfig {
    /// File the non-RT writer records to; none = publish only.
    pub file: Option<PathBuf>,
    /// `csv` or `mcap`.
    pub format: TelemetryFormat,
    /// MCAP: the 3-D channels (`/tf`, `/scene/markers`) every this many ticks (>= 1).
    pub mcap_3d_every: u32,
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        Self {
            file: None,
            format: TelemetryFormat::Csv,
            mcap_3d_every: 10,
        }
    }
}

/// The whole config.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The paper's walks by name (`flat | stairs | stand`, kept for compatibility); excludes
    /// `[walk]`. Neither given: the paper's flat walk.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scenario: Option<Scenario>,
    /// `[walk]`: a preset, a gait or a footstep list, and the terrain (docs/walking.md).
    pub walk: WalkConfig,
    pub model: ModelConfig,
    /// Gains (`control.preset`: `robust` by default, the robot description's `[gains]` if any;
    /// `paper` = Table 1; `[control.gains]` overrides single gains), distribution rule, IK
    /// damping, μ, sole.
    pub control: ControlConfig,
    pub safety: SafetyConfig,
    /// Source of the base state: `ground_truth` (simulator) or `kinematic_inertial`.
    pub estimator: EstimatorKind,
    /// Parameters of the kinematic-inertial estimator (a table of its own: TOML cannot give
    /// `estimator` both a value and a table).
    pub kinematic_inertial: EstimatorConfig,
    pub ipc: IpcConfig,
    #[serde(rename = "loop")]
    pub loop_: LoopConfig,
    pub rt: RtConfig,
    pub telemetry: TelemetryConfig,
    /// The description `model.robot` names, read once at load: its `[safety]` and `[gains]`
    /// are the defaults under the file's keys (not a key itself).
    #[serde(skip)]
    pub robot: Option<RobotSource>,
}

/// A robot description and the file it was read from.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSource {
    pub path: PathBuf,
    pub description: RobotDescription,
}

impl RobotSource {
    /// Reads and checks the description (setup): a bad value is refused naming the file and
    /// the field (`safety.*` with the config's ranges, `gains.*`).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let description = RobotDescription::load(path).map_err(|source| ConfigError::Robot {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            description,
        })
    }
}

/// A config that cannot be used, with the field named.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("config {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("config field `kinematic_inertial.{field}` = {value}: {why}")]
    Estimator {
        field: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("config field `{field}` = {value}: {why}")]
    Range {
        field: &'static str,
        value: String,
        why: &'static str,
    },
    /// A gain out of its range ([`Gains::validate`]).
    #[error("config field `control.gains.{}` = {}: {}", .0.key, .0.value, .0.why)]
    Gains(dcmwalk::control::GainError),
    /// The robot description `model.robot` names cannot be read or has a bad value.
    #[error("{path}: {source}")]
    Robot { path: PathBuf, source: RobotError },
}

impl Default for Config {
    /// What works best on a robot: the `robust` gain preset and the kinematic-inertial estimator
    /// (the paper's Table 1 is `control.preset = "paper"`).
    fn default() -> Self {
        Self {
            scenario: None,
            walk: WalkConfig::default(),
            model: ModelConfig::default(),
            control: ControlConfig {
                preset: GainPreset::Robust,
                gains: GainPreset::Robust.gains(),
                ..ControlConfig::default()
            },
            // The built-in robot is HOAP-2: its description's [safety].
            safety: RobotDescription::hoap2()
                .expect(
                    "models/hoap2.toml (embedded) parses (tests/integration/robot_description.rs)",
                )
                .safety,
            estimator: EstimatorKind::default(),
            kinematic_inertial: EstimatorConfig::default(),
            ipc: IpcConfig::default(),
            loop_: LoopConfig::default(),
            rt: RtConfig::default(),
            telemetry: TelemetryConfig::default(),
            robot: None,
        }
    }
}

/// Why the defaults could not be merged into the file's table (a [`ConfigError::Parse`]).
#[derive(Debug, thiserror::Error)]
enum MergeError {
    #[error("`{0}` must be a table")]
    NotTable(&'static str),
    #[error("control.preset: {0}")]
    Preset(toml::de::Error),
    #[error("{0}")]
    Defaults(#[from] toml::ser::Error),
}

/// The table `key` of `table` (created empty when absent).
fn subtable<'a>(
    table: &'a mut toml::Table,
    key: &'static str,
) -> Result<&'a mut toml::Table, MergeError> {
    table
        .entry(key)
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .ok_or(MergeError::NotTable(key))
}

/// Adds to `table` the keys of `defaults` it does not have (key by key: `table` wins).
fn fill_missing<T: Serialize>(table: &mut toml::Table, defaults: &T) -> Result<(), MergeError> {
    for (k, v) in toml::Table::try_from(defaults)? {
        table.entry(k).or_insert(v);
    }
    Ok(())
}

/// Fills the `[control.gains]` keys the text does not give from `control.preset` (default
/// `robust`), so a file states only what differs from its preset. `robust` is the robot's own
/// set (`robot_gains`: its description's `[gains]`, else HOAP-2's [`Gains::robust`]); `paper`
/// is Table 1 whatever the robot.
fn apply_gain_preset(
    table: &mut toml::Table,
    robot_gains: Option<Gains>,
) -> Result<(), MergeError> {
    let control = subtable(table, "control")?;
    let preset = match control.get("preset") {
        None => GainPreset::Robust,
        Some(v) => v
            .clone()
            .try_into::<GainPreset>()
            .map_err(MergeError::Preset)?,
    };
    control.insert("preset".into(), toml::Value::try_from(preset)?);
    let gains = match preset {
        GainPreset::Robust => robot_gains.unwrap_or_else(Gains::robust),
        GainPreset::Paper => Gains::paper(),
    };
    fill_missing(subtable(control, "gains")?, &gains)
}

/// Fills the `[safety]` keys the text does not give from the robot description's `[safety]`
/// (no `model.robot`: the built-in robot's, HOAP-2's).
fn apply_robot_safety(
    table: &mut toml::Table,
    robot: Option<&RobotSource>,
) -> Result<(), MergeError> {
    let defaults = match robot {
        Some(r) => r.description.safety_config(),
        None => Config::default().safety,
    };
    fill_missing(subtable(table, "safety")?, &defaults)
}

impl Config {
    /// Parses TOML text (`path` only names the source in errors), reads the robot description
    /// `robot` names (else the text's `model.robot`, if any), fills the values the text does
    /// not give from the description and the gain preset, and checks ranges (setup).
    pub fn from_toml(text: &str, path: &Path, robot: Option<&Path>) -> Result<Self, ConfigError> {
        let parse_err = |message: String| ConfigError::Parse {
            path: path.to_path_buf(),
            message: message.trim_end().replace('\n', " | "),
        };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse_err(e.to_string()))?;
        if let Some(r) = robot {
            let model = subtable(&mut table, "model").map_err(|e| parse_err(e.to_string()))?;
            let r = toml::Value::try_from(r).map_err(|e| parse_err(e.to_string()))?;
            model.insert("robot".into(), r);
        }
        let robot = match table.get("model").and_then(|m| m.get("robot")) {
            Some(toml::Value::String(p)) => Some(RobotSource::load(Path::new(p))?),
            _ => None, // none, or not a string: refused below by the model table's type
        };
        let robot_gains = robot.as_ref().map(|r| r.description.default_gains());
        apply_gain_preset(&mut table, robot_gains).map_err(|e| parse_err(e.to_string()))?;
        apply_robot_safety(&mut table, robot.as_ref()).map_err(|e| parse_err(e.to_string()))?;
        let mut cfg: Config = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| parse_err(e.to_string()))?;
        cfg.robot = robot;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and parses a config file (none: the empty file), with the robot description
    /// `robot` (a command-line `--robot`) instead of the file's `model.robot`.
    pub fn load(path: Option<&Path>, robot: Option<&Path>) -> Result<Self, ConfigError> {
        let Some(path) = path else {
            return Self::from_toml("", Path::new("(no config file)"), robot);
        };
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path, robot)
    }

    /// The walk the controller plans: `[walk]` when given, else the preset of `scenario`.
    pub fn walk(&self) -> WalkConfig {
        let walk = match self.scenario {
            Some(s) if self.walk == WalkConfig::default() => WalkConfig::preset(s.preset()),
            _ => self.walk.clone(),
        };
        // The toe-off is the controller's gain; the walk carries it to its plan and checks.
        WalkConfig {
            toe_off: self.control.gains.toe_off,
            ..walk
        }
    }

    /// Reads the `[walk]` table of a file (`--walk FILE`; other tables are refused).
    pub fn walk_from_file(path: &Path) -> Result<WalkConfig, ConfigError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct WalkFile {
            walk: WalkConfig,
        }
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let f: WalkFile = toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().replace('\n', " | "),
        })?;
        Ok(f.walk)
    }

    /// Range checks that serde's types cannot express.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_choices()?;
        self.validate_loop()?;
        self.validate_control()?;
        if let Err(e) = self.safety.validate() {
            return range(e.field, e.value.to_string(), e.why);
        }
        if let Err((field, value, why)) = self.kinematic_inertial.validate() {
            return Err(ConfigError::Estimator { field, value, why });
        }
        if self.telemetry.mcap_3d_every == 0 {
            return range(
                "telemetry.mcap_3d_every",
                "0".into(),
                "must be >= 1 (a 3-D message every N ticks)",
            );
        }
        if !(0..=99).contains(&self.rt.fifo_priority) {
            return range(
                "rt.fifo_priority",
                self.rt.fifo_priority.to_string(),
                "must be 0 (off) or 1..=99",
            );
        }
        Ok(())
    }

    /// Keys that exclude each other, and the named choices.
    fn validate_choices(&self) -> Result<(), ConfigError> {
        if self.scenario.is_some() && self.walk != WalkConfig::default() {
            return range(
                "scenario",
                format!("{:?}", self.scenario),
                "give either `scenario` or a `[walk]` table, not both",
            );
        }
        if self.model.robot.is_some() && self.model.urdf != Path::new(DEFAULT_URDF) {
            return range(
                "model.urdf",
                self.model.urdf.display().to_string(),
                "give either `model.robot` (its description names the URDF) or `model.urdf`",
            );
        }
        if dcmwalk_ipc::WaitMode::parse(&self.ipc.wait).is_none() {
            return range(
                "ipc.wait",
                self.ipc.wait.clone(),
                "must be listener, spin or hybrid",
            );
        }
        if !cfg!(feature = "qp") && self.control.distribution == DistributionRule::Qp {
            return range(
                "control.distribution",
                "qp".into(),
                "this build has no `qp` feature (the QP comparison rule needs clarabel)",
            );
        }
        Ok(())
    }

    /// `[loop]`: the period and the bounded waits.
    fn validate_loop(&self) -> Result<(), ConfigError> {
        if !(100..=100_000).contains(&self.loop_.period_us) {
            return range(
                "loop.period_us",
                self.loop_.period_us.to_string(),
                "must be 100..=100000 µs",
            );
        }
        if self.loop_.sample_timeout_ms == 0 {
            return range(
                "loop.sample_timeout_ms",
                "0".into(),
                "must be > 0 (waits are bounded)",
            );
        }
        if self.loop_.connect_timeout_ms == 0 {
            return range(
                "loop.connect_timeout_ms",
                "0".into(),
                "must be > 0 (waits are bounded)",
            );
        }
        Ok(())
    }

    /// `[control]`: the gains ([`Gains::validate`]), the pseudo-inverse damping.
    fn validate_control(&self) -> Result<(), ConfigError> {
        self.control.gains.validate().map_err(ConfigError::Gains)?;
        let lam = self.control.pinv_damping;
        if !(lam.is_finite() && (0.0..=1e-2).contains(&lam)) {
            return range(
                "control.pinv_damping",
                lam.to_string(),
                "must be in [0, 1e-2] (<= 1e-4 walked)",
            );
        }
        Ok(())
    }

    /// Where the robot defaults came from, as the first line of `--print-config`.
    fn defaults_comment(&self) -> String {
        match (&self.robot, self.control.preset) {
            (None, _) => {
                "# robot defaults: built in (HOAP-2's: the [safety] and [gains] values of \
                          models/hoap2.toml)\n"
                    .into()
            }
            (Some(r), GainPreset::Robust) => format!(
                "# robot defaults: [safety] and the robust preset's gains from {} ([safety], \
                 [gains]); the keys below are the effective values\n",
                r.path.display()
            ),
            (Some(r), GainPreset::Paper) => format!(
                "# robot defaults: [safety] from {}; the gains are the paper preset's (Table 1: \
                 the description's [gains] are the robust preset's)\n",
                r.path.display()
            ),
        }
    }

    /// The effective config as TOML (`--print-config`), after a comment line naming where the
    /// robot defaults came from.
    pub fn to_toml(&self) -> String {
        match toml::to_string_pretty(self) {
            Ok(t) => format!("{}{t}", self.defaults_comment()),
            Err(e) => format!("# cannot print config: {e}\n"),
        }
    }
}

/// A range error for `field`.
fn range(field: &'static str, value: String, why: &'static str) -> Result<(), ConfigError> {
    Err(ConfigError::Range { field, value, why })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Config, ConfigError> {
        Config::from_toml(s, Path::new("test.toml"), None)
    }

    #[test]
    fn empty_file_gives_the_defaults_and_round_trips() {
        let c = parse("").unwrap();
        assert_eq!(c, Config::default());
        assert_eq!(parse(&c.to_toml()).unwrap(), c);
    }

    #[test]
    fn gain_preset_fills_the_gains_not_given() {
        let c = parse("").unwrap();
        assert_eq!(c.control.preset, GainPreset::Robust);
        assert_eq!(c.control.gains.k_x, 30.0);
        let p = parse("[control]\npreset = \"paper\"\n").unwrap();
        assert_eq!(p.control.gains, dcmwalk::control::Gains::paper());
        let o = parse("[control]\npreset = \"paper\"\n[control.gains]\nk_ob = 200.0\n").unwrap();
        assert_eq!((o.control.gains.k_x, o.control.gains.k_ob), (300.0, 200.0));
        let e = parse("[control]\npreset = \"stiff\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("control.preset"), "{e}");
        // The stabilizer options come with the preset too, and a file may switch them.
        assert_eq!(c.control.gains, dcmwalk::control::Gains::robust());
        assert!(c.control.gains.cop_hold && !p.control.gains.cop_hold);
        let l = parse("[control.gains]\nlanding = true\nk_xi = 50.0\n").unwrap();
        assert!(l.control.gains.landing && l.control.gains.cop_hold);
        assert_eq!(l.control.gains.k_xi, 50.0);
        let e = parse("[control.gains]\nxi_max = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("control.gains.xi_max"), "{e}");
    }

    #[test]
    fn estimator_switch_and_parameters_parse() {
        assert_eq!(
            Config::default().estimator,
            EstimatorKind::KinematicInertial
        );
        let c = parse(
            "estimator = \"kinematic_inertial\"\n[kinematic_inertial]\nvelocity_break_hz = 3.0\n",
        )
        .unwrap();
        assert_eq!(c.estimator, EstimatorKind::KinematicInertial);
        assert_eq!(c.kinematic_inertial.velocity_break_hz, 3.0);
        assert_eq!(parse(&c.to_toml()).unwrap(), c);
        assert!(parse("estimator = \"oracle\"\n").is_err());
    }

    #[test]
    fn free_running_wake_parses_and_defaults_to_the_period() {
        assert_eq!(Config::default().loop_.wake, Wake::Period);
        let c = parse("[loop]\nmode = \"free-running\"\nwake = \"sample\"\nperiod_us = 2000\n")
            .unwrap();
        assert_eq!(c.loop_.wake, Wake::Sample);
        assert_eq!(parse(&c.to_toml()).unwrap(), c);
        let e = parse("[loop]\nwake = \"tick\"\n").unwrap_err().to_string();
        assert!(e.contains("wake") && e.contains("tick"), "{e}");
    }

    #[test]
    fn unknown_key_is_refused_with_its_name() {
        let e = parse("[loop]\nperiod_usec = 1000\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("period_usec"), "{e}");
    }

    #[test]
    fn out_of_range_is_refused_with_the_field() {
        let e = parse("[loop]\nperiod_us = 5\n").unwrap_err().to_string();
        assert!(e.contains("loop.period_us"), "{e}");
        let e = parse("[rt]\nfifo_priority = 120\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("rt.fifo_priority"), "{e}");
        let e = parse("[kinematic_inertial]\nvelocity_break_hz = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("kinematic_inertial.velocity_break_hz"), "{e}");
        let e = parse("[telemetry]\nmcap_3d_every = 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("telemetry.mcap_3d_every"), "{e}");
        let e = parse("[telemetry]\nformat = \"xml\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("format") || e.contains("xml"), "{e}");
        assert_eq!(
            parse("[telemetry]\nformat = \"mcap\"\n")
                .unwrap()
                .telemetry
                .format,
            TelemetryFormat::Mcap
        );
        let e = parse("[loop]\nmode = \"sometimes\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mode") || e.contains("sometimes"), "{e}");
    }

    #[test]
    fn model_robot_or_urdf() {
        let c = parse("[model]\nrobot = \"models/g1.toml\"\npackage_path = [\"/p\"]\n").unwrap();
        assert_eq!(c.model.robot, Some(PathBuf::from("models/g1.toml")));
        assert_eq!(c.model.package_path, vec![PathBuf::from("/p")]);
        assert_eq!(parse(&c.to_toml()).unwrap(), c);
        let e = parse("[model]\nrobot = \"models/g1.toml\"\nurdf = \"x.urdf\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.urdf") && e.contains("model.robot"), "{e}");
        assert!(!Config::default().to_toml().contains("robot ="));
    }

    #[test]
    fn walk_table_parses_and_excludes_scenario() {
        let c = parse("[walk]\nn_steps = 4\nstep_length = -0.05\n").unwrap();
        assert_eq!(c.walk.n_steps, Some(4));
        assert_eq!(c.walk().step_length, Some(-0.05));
        assert_eq!(parse(&c.to_toml()).unwrap(), c);
        let e = parse("scenario = \"stairs\"\n[walk]\nn_steps = 4\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("scenario") && e.contains("[walk]"), "{e}");
        let e = parse("[walk]\nn_step = 4\n").unwrap_err().to_string();
        assert!(e.contains("n_step"), "{e}");
        let c = parse("scenario = \"stairs\"\n").unwrap();
        assert_eq!(c.walk().preset, Some(dcmwalk::plan::Preset::PaperStairs));
    }

    const G1: &str = "[model]\nrobot = \"models/g1.toml\"\n";

    #[test]
    fn a_description_gives_the_robots_gains_and_safety() {
        let c = parse(G1).unwrap();
        let g = c.control.gains;
        // models/g1.toml [gains]: d_js 30; the rest of the robust preset's (K_X 30, K_v 200),
        // the preset's CoP hold on.
        assert_eq!(
            (g.d_js, g.k_x, g.k_v, g.k_w, g.k_ob),
            (30.0, 30.0, 200.0, 200.0, 300.0)
        );
        assert!(g.cop_hold && !g.landing);
        assert_eq!(c.control.preset, GainPreset::Robust);
        // models/g1.toml [safety]: max_com_drop_m 0.2 (HOAP-2's 0.08).
        assert_eq!(c.safety.max_com_drop_m, 0.2);
        assert_eq!(c.safety.max_tilt_deg, 30.0);
        // Writing the default preset out changes nothing.
        let explicit = parse(&format!("{G1}[control]\npreset = \"robust\"\n")).unwrap();
        assert_eq!(explicit, c);
    }

    #[test]
    fn config_keys_override_the_description_key_by_key() {
        let c = parse(&format!(
            "{G1}[control.gains]\nd_js = 50.0\n[safety]\nmax_tilt_deg = 20.0\n"
        ))
        .unwrap();
        assert_eq!((c.control.gains.d_js, c.control.gains.k_x), (50.0, 30.0));
        assert_eq!(
            (c.safety.max_tilt_deg, c.safety.max_com_drop_m),
            (20.0, 0.2)
        );
        // The paper preset is Table 1 whatever the robot; the robot's safety stays.
        let p = parse(&format!("{G1}[control]\npreset = \"paper\"\n")).unwrap();
        assert_eq!(p.control.gains, Gains::paper());
        assert_eq!(p.safety.max_com_drop_m, 0.2);
        assert!(p.to_toml().contains("paper preset"), "{}", p.to_toml());
        // A command-line --robot replaces the file's model.robot.
        let h = Config::from_toml(
            G1,
            Path::new("t.toml"),
            Some(Path::new("models/hoap2.toml")),
        );
        assert_eq!(h.unwrap().safety.max_com_drop_m, 0.08);
    }

    #[test]
    fn hoap2s_description_gives_the_built_in_defaults() {
        let c = parse("[model]\nrobot = \"models/hoap2.toml\"\n").unwrap();
        assert_eq!(c.control, Config::default().control);
        assert_eq!(c.safety, Config::default().safety);
        let d = RobotDescription::hoap2().unwrap();
        assert_eq!(d.default_gains(), Config::default().control.gains);
        assert_eq!(d.safety_config(), Config::default().safety);
    }

    #[test]
    fn print_config_names_the_description_and_round_trips() {
        let c = parse(&format!("{G1}[control.gains]\nk_x = 20.0\n")).unwrap();
        let text = c.to_toml();
        let first = text.lines().next().unwrap();
        assert!(
            first.starts_with('#') && first.contains("models/g1.toml"),
            "{first}"
        );
        assert!(
            text.contains("d_js = 30.0") && text.contains("k_x = 20.0"),
            "{text}"
        );
        let back = parse(&text).unwrap();
        assert_eq!((back.to_toml(), &back), (text, &c));
        assert!(Config::default()
            .to_toml()
            .starts_with("# robot defaults: built in"));
    }

    #[test]
    fn a_bad_description_value_is_refused_naming_the_file_and_field() {
        let dir = std::env::temp_dir().join(format!("dcmwalkd-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = std::fs::read_to_string("models/g1.toml").unwrap();
        let bad = |name: &str, old: &str, new: &str| {
            assert_eq!(good.matches(old).count(), 1, "{old}");
            let p = dir.join(name);
            std::fs::write(&p, good.replace(old, new)).unwrap();
            let cfg = format!("[model]\nrobot = \"{}\"\n", p.display());
            (p, parse(&cfg).unwrap_err().to_string())
        };
        let (p, e) = bad("damping.toml", "safe_damping = 0.05", "safe_damping = 5.0");
        assert!(e.contains(&p.display().to_string()), "{e}");
        // The same field and range as the config's own [safety] check.
        let own = parse("[safety]\nsafe_damping = 5.0\n")
            .unwrap_err()
            .to_string();
        let why = "must be in [0, 1] N·m·s/rad";
        assert!(
            e.contains("`safety.safe_damping`") && e.contains(why),
            "{e}"
        );
        assert!(
            own.contains("`safety.safe_damping`") && own.contains(why),
            "{own}"
        );
        let (_, e) = bad("djs.toml", "d_js = 30.0", "d_js = -1.0");
        assert!(e.contains("djs.toml") && e.contains("`gains.d_js`"), "{e}");
        let (_, e) = bad("key.toml", "k_theta = 0.0", "k_theta = 0.0\nk_q = 1.0");
        assert!(e.contains("key.toml") && e.contains("k_q"), "{e}");
        let e = parse("[model]\nrobot = \"/nonexistent/r.toml\"\n").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/r.toml"), "{e}");
    }
}
