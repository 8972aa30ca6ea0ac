//! The fixed facts of one bridge run, made at setup and read by the core and the conversions.
use crate::config::SafetyConfig;
use crate::joints::JointMap;

/// Fixed facts of one bridge run (setup).
#[derive(Clone, Debug)]
pub struct Params<const NJ: usize> {
    pub map: JointMap<NJ>,
    /// Effort limit per joint (N·m; the robot spec's: the URDF's, tightened by `[limits]`): the
    /// bridge clips the feed-forward torque to it.
    pub effort: [f64; NJ],
    /// Velocity limit per joint (rad/s; the robot spec's): above it the bridge latches damping.
    pub velocity: [f64; NJ],
    /// The start-up posture (the description's default crouch), rad, joint order.
    pub crouch_q: [f64; NJ],
    pub safety: SafetyConfig,
    pub period_ns: u64,
    pub tick_s: f64,
    pub mode_pr: u8,
}
