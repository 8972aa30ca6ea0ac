//! The bridge's configuration: the robot interface file (`models/g1_dds.toml`: rate, DDS
//! domain and interface, safety, Unitree's motor index per joint), read and checked at setup.
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A configuration that does not read, parse or check; names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Parse { path: String, why: String },
    #[error("{path}: `{field}` = {value}: {why}")]
    Range {
        path: String,
        field: &'static str,
        value: String,
        why: &'static str,
    },
}

/// `[dds]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DdsConfig {
    pub domain: u16,
    pub interface_ip: std::net::IpAddr,
    pub lowstate_topic: String,
    pub lowcmd_topic: String,
}

/// `[safety]` (times in ms, gains in SI units).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    pub command_stale_ms: u64,
    pub state_stale_ms: u64,
    pub damping_kd: f64,
    pub startup_fresh_states: u32,
    pub startup_max_joint_error_deg: f64,
    pub shutdown_damping_ms: u64,
    pub robot_timeout_ms: u64,
    pub connect_timeout_ms: u64,
}

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    pub robot: PathBuf,
    pub rate_hz: f64,
    pub tick_s: f64,
    pub mode_pr: u8,
    pub dds: DdsConfig,
    pub safety: SafetyConfig,
    /// URDF joint name → Unitree motor index.
    pub motors: BTreeMap<String, usize>,
}

impl BridgeConfig {
    /// Reads and checks `path`; `robot` becomes relative to the file's directory.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: p.clone(),
            source,
        })?;
        let mut c: Self = toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: p.clone(),
            why: e.to_string(),
        })?;
        c.validate(&p)?;
        if c.robot.is_relative() {
            c.robot = path.parent().unwrap_or(Path::new(".")).join(&c.robot);
        }
        Ok(c)
    }

    /// The lowcmd period (ns).
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }

    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        let range = |field, value: String, why| ConfigError::Range {
            path: path.to_string(),
            field,
            value,
            why,
        };
        let s = &self.safety;
        if !(self.rate_hz >= 10.0 && self.rate_hz <= 10_000.0) {
            return Err(range(
                "rate_hz",
                self.rate_hz.to_string(),
                "must be in [10, 10000] Hz",
            ));
        }
        if !(self.tick_s > 0.0 && self.tick_s <= 1.0) {
            return Err(range(
                "tick_s",
                self.tick_s.to_string(),
                "must be in (0, 1] s",
            ));
        }
        if self.mode_pr > 1 {
            return Err(range(
                "mode_pr",
                self.mode_pr.to_string(),
                "0 (PR) or 1 (AB)",
            ));
        }
        if self.dds.domain > 232 {
            return Err(range(
                "dds.domain",
                self.dds.domain.to_string(),
                "must be <= 232",
            ));
        }
        if !(s.damping_kd.is_finite() && s.damping_kd > 0.0 && s.damping_kd <= 20.0) {
            return Err(range(
                "safety.damping_kd",
                s.damping_kd.to_string(),
                "must be in (0, 20] N m s/rad",
            ));
        }
        let ms = [
            ("safety.command_stale_ms", s.command_stale_ms),
            ("safety.state_stale_ms", s.state_stale_ms),
            ("safety.shutdown_damping_ms", s.shutdown_damping_ms),
            ("safety.robot_timeout_ms", s.robot_timeout_ms),
            ("safety.connect_timeout_ms", s.connect_timeout_ms),
        ];
        for (field, v) in ms {
            if v == 0 || v > 600_000 {
                return Err(range(field, v.to_string(), "must be in [1, 600000] ms"));
            }
        }
        let e = s.startup_max_joint_error_deg;
        if !(e.is_finite() && e > 0.0 && e <= 90.0) {
            return Err(range(
                "safety.startup_max_joint_error_deg",
                e.to_string(),
                "must be in (0, 90] deg",
            ));
        }
        if s.startup_fresh_states == 0 {
            return Err(range(
                "safety.startup_fresh_states",
                "0".into(),
                "must be >= 1",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> (tempdir::Dir, PathBuf) {
        let d = tempdir::Dir::new();
        let p = d.0.join("b.toml");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    mod tempdir {
        pub struct Dir(pub std::path::PathBuf);
        impl Dir {
            pub fn new() -> Self {
                static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
                let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let p =
                    std::env::temp_dir().join(format!("g1bridge-cfg-{}-{n}", std::process::id()));
                std::fs::create_dir_all(&p).unwrap();
                Self(p)
            }
        }
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    const G1: &str = include_str!("../../../models/g1_dds.toml");

    #[test]
    fn the_g1_file_loads() {
        let (_d, p) = file(G1);
        let c = BridgeConfig::load(&p).unwrap();
        assert_eq!(c.period_ns(), 2_000_000);
        assert_eq!(c.motors.len(), 29);
        assert!(c.robot.ends_with("g1.toml"));
    }

    #[test]
    fn out_of_range_and_unknown_fields_are_named() {
        let (_d, p) = file(&G1.replace("damping_kd = 0.5", "damping_kd = -1.0"));
        let e = BridgeConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("safety.damping_kd") && e.contains("-1"), "{e}");
        let (_d, p) = file(&G1.replace("rate_hz = 500", "rate_hz = 500\nrate = 1"));
        let e = BridgeConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("rate"), "{e}");
        let (_d, p) = file(&G1.replace("command_stale_ms = 10", "command_stale_ms = 0"));
        let e = BridgeConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("safety.command_stale_ms"), "{e}");
    }
}
