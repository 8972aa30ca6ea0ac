//! The daemon's one TOML config: defaults are the paper's gains and the HOAP-2 model; unknown keys
//! and out-of-range values are refused with the field named. CLI flags override the file.

use crate::rt::RtConfig;
use crate::state_source::EstimatorKind;
use crate::supervisor::SafetyConfig;
use dcmwalk::control::{ControlConfig, DistributionRule, GainPreset};
use dcmwalk::controller::Scenario;
use dcmwalk::estimate::EstimatorConfig;
use dcmwalk::plan::WalkConfig;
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

/// `[loop]`: pacing and the bounded waits.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    pub mode: LoopMode,
    /// Tick period in free-running mode [µs].
    pub period_us: u64,
    /// No sensor sample within this time: the plant is considered gone [ms].
    pub sample_timeout_ms: u64,
    /// How long to wait for the plant at start (handshake) [ms].
    pub connect_timeout_ms: u64,
    /// Stop after this many ticks (0 = until the plant stops or a signal).
    pub max_ticks: u64,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            mode: LoopMode::Lockstep,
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
    /// (relative to the description, or `package://`) replaces `urdf`.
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
    /// Gains (`control.preset`: `robust` by default, `paper` = Table 1; `[control.gains]`
    /// overrides single gains), distribution rule, IK damping, μ, sole.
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
            safety: SafetyConfig::default(),
            estimator: EstimatorKind::default(),
            kinematic_inertial: EstimatorConfig::default(),
            ipc: IpcConfig::default(),
            loop_: LoopConfig::default(),
            rt: RtConfig::default(),
            telemetry: TelemetryConfig::default(),
        }
    }
}

/// Fills the `[control.gains]` keys the text does not give from `control.preset` (default
/// `robust`), so a file states only what differs from its preset.
fn apply_gain_preset(table: &mut toml::Table) -> Result<(), String> {
    let control = table
        .entry("control")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let Some(control) = control.as_table_mut() else {
        return Err("`control` must be a table".into());
    };
    let preset = match control.get("preset") {
        None => GainPreset::Robust,
        Some(v) => v
            .clone()
            .try_into::<GainPreset>()
            .map_err(|e| format!("control.preset: {e}"))?,
    };
    control.insert(
        "preset".into(),
        toml::Value::try_from(preset).map_err(|e| e.to_string())?,
    );
    let gains = control
        .entry("gains")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let Some(gains) = gains.as_table_mut() else {
        return Err("`control.gains` must be a table".into());
    };
    let preset_gains = toml::Table::try_from(preset.gains()).map_err(|e| e.to_string())?;
    for (k, v) in preset_gains {
        gains.entry(k).or_insert(v);
    }
    Ok(())
}

impl Config {
    /// Parses TOML text (`path` only names the source in errors), fills the gains from
    /// `control.preset`, and checks ranges.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let parse_err = |message: String| ConfigError::Parse {
            path: path.to_path_buf(),
            message: message.trim_end().replace('\n', " | "),
        };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse_err(e.to_string()))?;
        apply_gain_preset(&mut table).map_err(parse_err)?;
        let cfg: Config = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| parse_err(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and parses a file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// The walk the controller plans: `[walk]` when given, else the preset of `scenario`.
    pub fn walk(&self) -> WalkConfig {
        match self.scenario {
            Some(s) if self.walk == WalkConfig::default() => WalkConfig::preset(s.preset()),
            _ => self.walk.clone(),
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
        let range = |field, value: String, why| Err(ConfigError::Range { field, value, why });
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
        if dcmwalk_ipc::WaitMode::parse(&self.ipc.wait).is_none() {
            return range(
                "ipc.wait",
                self.ipc.wait.clone(),
                "must be listener, spin or hybrid",
            );
        }
        let g = &self.control.gains;
        for (field, v) in [
            ("control.gains.k_x", g.k_x),
            ("control.gains.k_ob", g.k_ob),
            ("control.gains.k_wb", g.k_wb),
            ("control.gains.d_js", g.d_js),
            ("control.gains.k_theta", g.k_theta),
            ("control.gains.k_r", g.k_r),
            ("control.gains.k_v", g.k_v),
            ("control.gains.k_o", g.k_o),
            ("control.gains.k_w", g.k_w),
            ("control.gains.k_xi", g.k_xi),
            ("control.gains.xi_leak", g.xi_leak),
            ("control.gains.xi_max", g.xi_max),
            ("control.gains.cop_hold_inset", g.cop_hold_inset),
            ("control.gains.landing_force_n", g.landing_force_n),
            ("control.gains.landing_window_s", g.landing_window_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return range(field, v.to_string(), "must be finite and >= 0");
            }
        }
        if !cfg!(feature = "qp") && self.control.distribution == DistributionRule::Qp {
            return range(
                "control.distribution",
                "qp".into(),
                "this build has no `qp` feature (the QP comparison rule needs clarabel)",
            );
        }
        let lam = self.control.pinv_damping;
        if !(lam.is_finite() && (0.0..=1e-2).contains(&lam)) {
            return range(
                "control.pinv_damping",
                lam.to_string(),
                "must be in [0, 1e-2] (<= 1e-4 walked)",
            );
        }
        let s = &self.safety;
        if !(s.max_tilt_deg > 0.0 && s.max_tilt_deg <= 90.0) {
            return range(
                "safety.max_tilt_deg",
                s.max_tilt_deg.to_string(),
                "must be in (0, 90]",
            );
        }
        if !(s.safe_damping >= 0.0 && s.safe_damping <= 1.0) {
            return range(
                "safety.safe_damping",
                s.safe_damping.to_string(),
                "must be in [0, 1] N·m·s/rad (≲ 0.05 is stable at 1 ms)",
            );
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

    /// The effective config as TOML (`--print-config`).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# cannot print config: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Config, ConfigError> {
        Config::from_toml(s, Path::new("test.toml"))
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
        assert!(!Config::default().to_toml().contains("robot"));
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
}
