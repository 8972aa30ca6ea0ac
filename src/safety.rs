//! The supervisor's bounds (robot description `[safety]`, the daemon config's `[safety]` filled
//! from it): plain data, read by the runtime's supervisor (src/runtime/supervisor.rs), and their
//! ranges ([`SafetyConfig::validate`], the one check of both files). No defaults here: they are
//! each robot's (its description).

/// Bounds of the checks (every key required: a config's missing keys come from the robot's
/// description).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Base tilt (angle between base z and world z, `geom::tilt`) beyond which the robot has
    /// fallen [deg].
    pub max_tilt_deg: f64,
    /// CoM more than this below the desired DCM height: fallen [m].
    pub max_com_drop_m: f64,
    /// Joint position beyond its limit by more than this [rad].
    pub joint_limit_margin_rad: f64,
    /// Largest plausible joint speed [rad/s] (a sensor glitch beyond it is bad input).
    pub max_joint_speed: f64,
    /// Joint damping of the safe state [N·m·s/rad] (≲ 0.05 at 1 ms for HOAP-2) and its duration
    /// [ms] before the torques go to zero.
    pub safe_damping: f64,
    pub safe_damping_ms: u64,
}

/// A `[safety]` value out of its range: the field (`safety.<key>`), the value and the range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyError {
    pub field: &'static str,
    pub value: f64,
    pub why: &'static str,
}

impl SafetyConfig {
    /// Checks every bound (setup): the daemon config's `[safety]` and a robot description's
    /// `[safety]` are refused with the same field and reason.
    pub fn validate(&self) -> Result<(), SafetyError> {
        // (field, value, 0 allowed, upper bound, the range for the message)
        for (field, value, zero_ok, hi, why) in [
            (
                "safety.max_tilt_deg",
                self.max_tilt_deg,
                false,
                90.0,
                "must be in (0, 90] deg",
            ),
            (
                "safety.max_com_drop_m",
                self.max_com_drop_m,
                false,
                1.0,
                "must be in (0, 1] m",
            ),
            (
                "safety.joint_limit_margin_rad",
                self.joint_limit_margin_rad,
                false,
                1.0,
                "must be in (0, 1] rad",
            ),
            (
                "safety.max_joint_speed",
                self.max_joint_speed,
                false,
                1e3,
                "must be in (0, 1000] rad/s",
            ),
            (
                "safety.safe_damping",
                self.safe_damping,
                true,
                1.0,
                "must be in [0, 1] N·m·s/rad (≲ 0.05 is stable at 1 ms)",
            ),
        ] {
            let ok = value.is_finite() && value <= hi && (value > 0.0 || zero_ok && value == 0.0);
            if !ok {
                return Err(SafetyError { field, value, why });
            }
        }
        if self.safe_damping_ms == 0 {
            return Err(SafetyError {
                field: "safety.safe_damping_ms",
                value: 0.0,
                why: "must be > 0 ms",
            });
        }
        Ok(())
    }
}
