//! The record of one tick: what the telemetry takes (the daemon's CSV / MCAP writers and its
//! iceoryx2 telemetry block), copied out of the runtime after [`super::Runtime::step`].

use super::sensors::CommandMode;
use crate::controller::TickReport;
use crate::plan::replan::SteerStatus;

/// One tick of an `NJ`-joint robot as recorded.
#[derive(Clone, Copy, Debug)]
pub struct TickRecord<const NJ: usize> {
    pub seq: u64,
    /// Plant time of the sample (s).
    pub t_sim: f64,
    /// 0 nominal, else the latched fault's code.
    pub status: u32,
    /// The command's mode.
    pub mode: CommandMode,
    /// The controller's report (of the last nominal tick once a fault has latched).
    pub report: TickReport<NJ>,
    /// Base state used by the tick vs ground truth (the state source).
    pub base: BaseRecord,
    /// Base pose of the sample (ground truth: world; quaternion x, y, z, w, base → world) and
    /// joint positions (rad): the MCAP writer's forward kinematics.
    pub r_base_w: [f64; 3],
    pub quat_base_w: [f64; 4],
    pub q: [f64; NJ],
    /// Steering status (docs/walking.md "Steering").
    pub steer: SteerStatus,
    /// Step commands waiting after this tick (at most one is taken per tick) and the
    /// commands so far that waited at least one tick.
    pub steer_queued: usize,
    pub steer_deferred: u64,
}

impl<const NJ: usize> Default for TickRecord<NJ> {
    fn default() -> Self {
        Self {
            seq: 0,
            t_sim: 0.0,
            status: 0,
            mode: CommandMode::Torque,
            report: TickReport::default(),
            base: BaseRecord::default(),
            r_base_w: [0.0; 3],
            quat_base_w: [0.0, 0.0, 0.0, 1.0],
            q: [0.0; NJ],
            steer: SteerStatus::default(),
            steer_queued: 0,
            steer_deferred: 0,
        }
    }
}

/// The tick's base state and the simulator's ground truth, each `[r; quat xyzw; v; ω]`
/// (world), and the feet the estimator used as contacts (the sender's contact flags with the
/// ground-truth source). CSV columns `est_*`, `gt_*`, `est_contact_r/l`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaseRecord {
    pub est: [f64; 13],
    pub gt: [f64; 13],
    pub contact_r: bool,
    pub contact_l: bool,
}
