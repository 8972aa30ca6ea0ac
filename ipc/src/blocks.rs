//! The two blocks exchanged every tick (`SensorBlock` plant → controller, `CommandBlock`
//! controller → plant), the telemetry and step-command blocks, their flags and modes, the layout version and the service names.
//! Conventions: `docs/conventions.md` (world x fwd / y left / z up, SI, quaternions x,y,z,w,
//! wrenches `[f; m]` world-aligned, the environment on the robot, about the sole-frame origin).
use iceoryx2::prelude::ZeroCopySend;

/// Joint capacity of the blocks: every joint vector holds `NJ_MAX` values, of which the first
/// `n_joints` (the robot's joint count, URDF order) are valid and the rest zero. 32 covers every
/// compiled joint count (`dispatch_joint_count!`: 6, 20, 25, 29, 32) and the 32 bits of
/// `tau_sat_mask` / `qd_limit_mask`.
pub const NJ_MAX: usize = 32;

/// Version of the block layout. It is part of the type names (`...::v5`): a layout change
/// bumps it here, in the `type_name` attributes, in `ipc/layout.txt` and in the Python mirror.
/// v5: the telemetry's step adjustment, blind-terrain, foot-damping and joint-limit fields.
/// v4: joint vectors of `NJ_MAX` values with `n_joints` valid (v3: 20, HOAP-2 only).
pub const LAYOUT_VERSION: u32 = 5;

/// iceoryx2 type name of [`SensorBlock`] (must equal the `#[type_name]` attribute).
pub const SENSOR_TYPE_NAME: &str = "dcmwalk::SensorBlock::v5";
/// iceoryx2 type name of [`CommandBlock`] (must equal the `#[type_name]` attribute).
pub const COMMAND_TYPE_NAME: &str = "dcmwalk::CommandBlock::v5";
/// iceoryx2 type name of [`TelemetryBlock`] (must equal the `#[type_name]` attribute; same
/// layout version as the lockstep pair). v2 added `misses` and `gap_max_ns`, v3 the steering
/// status (`steer_*`, `step_*`, `landing_w`); v4 the stabilizer (`stabilizer`, `n_joints`,
/// `dcm_integral_w`); v5 the step adjustment (`adjust_*`), blind terrain (`touchdown`,
/// `plan_lag_s`, `foothold_dz_m`), foot damping (`fd_*`), the joint limits (`swing_scale*`,
/// `limit_*`, the masks) and the estimated contacts (`contact_est`).
pub const TELEMETRY_TYPE_NAME: &str = "dcmwalk::TelemetryBlock::v5";

/// Sensor flag: handshake sample (seq 0); the controller answers with seq 0 and `CMD_FLAG_HELLO`.
pub const SENSOR_FLAG_HELLO: u32 = 1;
/// Sensor flag: the plant is shutting down cleanly; do not answer, exit with success.
pub const SENSOR_FLAG_SHUTDOWN: u32 = 1 << 1;
/// Sensor flag: the plant runs free (steps after its deadline even without an answer).
pub const SENSOR_FLAG_FREE_RUNNING: u32 = 1 << 2;

/// Command flag: answer to the handshake sample.
pub const CMD_FLAG_HELLO: u32 = 1;
/// Command flag: the controller is shutting down cleanly; the plant stops with success.
pub const CMD_FLAG_SHUTDOWN: u32 = 1 << 1;

/// Mode: apply `tau` as joint torques.
pub const MODE_TORQUE: u32 = 1;
/// Mode: joint damping only, `tau_j = -kd_j qd_j` (a safe mode).
pub const MODE_DAMPING: u32 = 2;
/// Mode: joint PD evaluated by the plant on the state it sent,
/// `tau_j = tau_j + kp_j (q_ref_j - q_j) - kd_j qd_j`.
pub const MODE_HOLD: u32 = 3;

/// Fixed-size vector of `NJ_MAX` joint values (rad, rad/s or N·m; URDF joint order): the first
/// `n_joints` of the block are valid, the others zero.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct JointVector {
    pub v: [f64; NJ_MAX],
}

/// 3-vector (x, y, z).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct Vec3 {
    pub v: [f64; 3],
}

/// Unit quaternion, order x, y, z, w (glam `DQuat` order).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct Quat {
    pub xyzw: [f64; 4],
}

/// Spatial force `[f; m]` (N, N·m).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct Wrench {
    pub fm: [f64; 6],
}

/// Plant → controller, one per tick. Field order keeps every member naturally aligned with
/// no padding (checked by the layout test).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("dcmwalk::SensorBlock::v5")]
pub struct SensorBlock {
    /// Tick number: 0 = handshake, then 1, 2, … one per plant step.
    pub seq: u64,
    /// Simulated time of this state since the hand-over (s); tick n is at (n − 1)·dt.
    pub t_sim: f64,
    /// `SENSOR_FLAG_*` bits.
    pub flags: u32,
    /// Number of valid joints: the plant's robot (the controller faults on a count other than
    /// its model's); the joint vectors hold values `0..n_joints`, zeros after.
    pub n_joints: u32,
    /// Joint positions (rad).
    pub q: JointVector,
    /// Joint velocities (rad/s).
    pub qd: JointVector,
    /// Joint torques applied during the previous step, after saturation (N·m).
    pub tau_meas: JointVector,
    /// IMU orientation, rotation IMU → world (the IMU sits at the base-link origin, base axes).
    pub imu_quat_w: Quat,
    /// IMU angular velocity in IMU axes (rad/s).
    pub imu_omega_imu: Vec3,
    /// IMU specific force `R^T (a - g)` in IMU axes (m/s²; +9.81 z at rest).
    pub imu_acc_imu: Vec3,
    /// Right-foot contact wrench `[f; m]`, world-aligned, about the `r_sole` origin.
    pub wrench_r_sole_w: Wrench,
    /// Left-foot contact wrench `[f; m]`, world-aligned, about the `l_sole` origin.
    pub wrench_l_sole_w: Wrench,
    /// 1 when the right foot has a contact point with positive normal force.
    pub contact_r: u32,
    /// 1 when the left foot has a contact point with positive normal force.
    pub contact_l: u32,
    /// Bit j set: joint j's torque was clipped to its URDF effort limit in the previous step.
    pub tau_sat_mask: u32,
    /// Bit j set: |qd_j| exceeds the URDF velocity limit.
    pub qd_limit_mask: u32,
    /// Deadline misses so far (free-running mode).
    pub misses: u64,
    /// Ground truth: base-link origin in world (m).
    pub gt_r_base_w: Vec3,
    /// Ground truth: base-link orientation, rotation base → world.
    pub gt_quat_base_w: Quat,
    /// Ground truth: velocity of the base-link origin, world (m/s).
    pub gt_v_base_w: Vec3,
    /// Ground truth: base angular velocity, world (rad/s).
    pub gt_omega_base_w: Vec3,
}

/// Controller → plant, one per tick, answering the sensor sample with the same `seq`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("dcmwalk::CommandBlock::v5")]
pub struct CommandBlock {
    /// The sensor `seq` this command answers.
    pub seq: u64,
    /// `MODE_*`.
    pub mode: u32,
    /// `CMD_FLAG_*` bits.
    pub flags: u32,
    /// Controller status code (0 = nominal; otherwise the controller's own code).
    pub status: u32,
    /// Number of valid joints (the controller's model); values past it are zero.
    pub n_joints: u32,
    /// Joint torques (N·m): the command in `MODE_TORQUE`, a feed-forward in `MODE_HOLD`.
    pub tau: JointVector,
    /// PD position targets for `MODE_HOLD` (rad).
    pub q_ref: JointVector,
    /// PD stiffness for `MODE_HOLD` (N·m/rad).
    pub kp: JointVector,
    /// Damping for `MODE_HOLD` / `MODE_DAMPING` (N·m·s/rad).
    pub kd: JointVector,
    /// Wall time the controller spent on this tick (ns), from sample receipt to send.
    pub compute_ns: u64,
}

/// Support phase codes of [`TelemetryBlock::support`].
pub const SUPPORT_BOTH: u32 = 0;
/// Left foot on the ground (right swings).
pub const SUPPORT_LEFT: u32 = 1;
/// Right foot on the ground (left swings).
pub const SUPPORT_RIGHT: u32 = 2;

/// Controller → anyone listening (telemetry readers), one per tick, published by the tick after
/// its command. Undefined values (CoP margin, friction usage of an unloaded foot) are NaN.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("dcmwalk::TelemetryBlock::v5")]
pub struct TelemetryBlock {
    /// The sensor `seq` of this tick.
    pub seq: u64,
    /// Plant time of the sample (s).
    pub t: f64,
    /// 0 nominal, else the fault code (the `CommandBlock::status` sent).
    pub status: u32,
    /// `SUPPORT_*` of the plan at `t`.
    pub support: u32,
    /// Walking step index of the plan.
    pub step: u32,
    /// `MODE_*` of the command sent.
    pub mode: u32,
    /// DCM (m, world).
    pub r_dcm_w: Vec3,
    /// Desired DCM (m, world).
    pub r_dcm_des_w: Vec3,
    /// Desired VRP from the planner (m, world).
    pub r_vrp_des_w: Vec3,
    /// Reference VRP of the DCM feedback (m, world).
    pub r_vrp_ref_w: Vec3,
    /// Centre of mass (m, world).
    pub r_com_w: Vec3,
    /// Commanded right-foot contact wrench `[f; m]`, world-aligned, about the `r_sole` origin.
    pub wrench_r_sole_w: Wrench,
    /// Commanded left-foot contact wrench `[f; m]`, world-aligned, about the `l_sole` origin.
    pub wrench_l_sole_w: Wrench,
    /// CoP distance to the nearest sole edge, right / left (m, < 0 outside; NaN unloaded).
    pub cop_margin_r: f64,
    pub cop_margin_l: f64,
    /// Friction usage |f_t| / (μ f_n), right / left (NaN unloaded).
    pub friction_r: f64,
    pub friction_l: f64,
    /// Wall time of the tick, sample receipt to command sent (ns).
    pub compute_ns: u64,
    /// Six base rows of `M q̈ + c + g − Σ Jᵀ F` at the references `[force; moment]` (≈ 0).
    pub base_residual: Wrench,
    /// Periods missed between sensor samples so far (stalls of either side; `docs/daemon.md`).
    pub misses: u64,
    /// Longest time between two sensor samples so far (ns).
    pub gap_max_ns: u64,
    /// Steering (v3): `seq` of the newest step command received (0: none yet).
    pub steer_seq: u64,
    /// `STEER_*` of that command.
    pub steer_state: u32,
    /// `STEP_REFUSED_*` when refused, else 0.
    pub steer_reason: u32,
    /// The command's footstep (1-based) the refusal names; 0 = the command as a whole.
    pub steer_index: u32,
    /// Footsteps of the walk (1-based, counted across re-plans): the last one that lifted off.
    pub step_started: u32,
    /// The last one that touched down (its landing: `landing_w`).
    pub step_completed: u32,
    /// Footsteps planned so far (the last index of the current plan).
    pub steps_planned: u32,
    /// Measured sole-frame position of footstep `step_completed` at its touch-down (m, world).
    pub landing_w: Vec3,
    /// Stabilizer (v4): `STAB_*` bits of this tick (CoP hold, DCM-integral bound, landing).
    pub stabilizer: u32,
    /// Joint count of the controller's model (the robot; `CommandBlock::n_joints`).
    pub n_joints: u32,
    /// DCM integral `y` of the feedback (m·s, world; zero when `control.gains.k_xi` is off).
    pub dcm_integral_w: Vec3,
    /// Step adjustment (v5; `docs/step-adjustment.md`): the reason code (0 off, 1 nominal,
    /// 2 moved, 3 moved and re-timed, 4 at the reach limit, 5 frozen, 6 a standing recovery
    /// step, 7 refused by the planner).
    pub adjust_reason: u32,
    /// Blind terrain (v5): `TOUCHDOWN_*` of the last swing whose touch-down window has come.
    pub touchdown: u32,
    /// The footstep the adjustment gives the swing in the air (m, world; NaN when none).
    pub adjust_footstep_w: Vec3,
    /// Its touch-down (s, plan time; NaN when none).
    pub adjust_t_touch: f64,
    /// The capture's shortfall (m).
    pub adjust_gap_m: f64,
    /// Foot damping's sole offsets, right roll / pitch, left roll / pitch (rad; 0 off contact
    /// or when off).
    pub fd_roll_r: f64,
    pub fd_pitch_r: f64,
    pub fd_roll_l: f64,
    pub fd_pitch_l: f64,
    /// The plan's time held for late feet so far (s).
    pub plan_lag_s: f64,
    /// The last foothold's height off its tread (m).
    pub foothold_dz_m: f64,
    /// Joint limits (v5; `docs/limits.md` "Report"): the swing task's scale (1 = unscaled).
    pub swing_scale: f64,
    /// The largest of every joint's position, speed and torque ratio this tick (1 at a limit).
    pub limit_ratio: f64,
    /// The joint whose bound set `swing_scale < 1` ([`NO_JOINT`]: none).
    pub swing_scale_joint: u32,
    /// The joint of `limit_ratio` ([`NO_JOINT`]: every ratio 0, or no joint).
    pub limit_joint: u32,
    /// `LIMIT_*` of `limit_ratio` (0 with `NO_JOINT`).
    pub limit_kind: u32,
    /// Joints whose commanded acceleration is outside its bound after the scaling: bit j.
    pub accel_unmet_mask: u32,
    /// Joints whose torque was clamped to its effort limit: bit j.
    pub torque_clamped_mask: u32,
    /// The estimator's contacts: bit 0 right foot, bit 1 left.
    pub contact_est: u32,
}

/// [`TelemetryBlock::touchdown`] (`dcmwalk::plan::touchdown::Touchdown`): in the air before
/// the early window (forces ignored; also before the first swing).
pub const TOUCHDOWN_SWINGING: u32 = 0;
/// In the early window or at the planned time, no contact yet.
pub const TOUCHDOWN_DESCENDING: u32 = 1;
/// A contact before the planned touch-down (latched for the step).
pub const TOUCHDOWN_EARLY: u32 = 2;
/// Past the planned touch-down without contact: the foot descends, the plan waits.
pub const TOUCHDOWN_LATE: u32 = 3;
/// A contact at or after the planned touch-down.
pub const TOUCHDOWN_LANDED: u32 = 4;
/// No contact by the end of the descent and the wait: the plan goes on.
pub const TOUCHDOWN_MISSED: u32 = 5;

/// [`TelemetryBlock::limit_kind`]: the largest ratio is a position (`|θ − mid| / half range`).
pub const LIMIT_POSITION: u32 = 1;
/// A speed (`|θ̇| / v_max`).
pub const LIMIT_VELOCITY: u32 = 2;
/// A torque (`|τ| / effort`, before any clamp).
pub const LIMIT_TORQUE: u32 = 3;
/// No joint (the joint fields' "none").
pub const NO_JOINT: u32 = u32::MAX;

/// [`TelemetryBlock::stabilizer`] bit: the CoP hold moved the reference VRP to the stance
/// sole's (inset) edge this tick.
pub const STAB_VRP_HELD: u32 = 1;
/// Bit: the anti-windup bound of the DCM integral held an axis this tick.
pub const STAB_DCM_INTEGRAL_SATURATED: u32 = 1 << 1;
/// Bit: the swing foot touched down early (landing rule): this single support runs as double
/// support.
pub const STAB_EARLY_TOUCHDOWN: u32 = 1 << 2;

impl Default for TelemetryBlock {
    fn default() -> Self {
        Self {
            seq: 0,
            t: 0.0,
            status: 0,
            support: SUPPORT_BOTH,
            step: 0,
            mode: 0,
            r_dcm_w: Vec3::ZERO,
            r_dcm_des_w: Vec3::ZERO,
            r_vrp_des_w: Vec3::ZERO,
            r_vrp_ref_w: Vec3::ZERO,
            r_com_w: Vec3::ZERO,
            wrench_r_sole_w: Wrench::ZERO,
            wrench_l_sole_w: Wrench::ZERO,
            cop_margin_r: f64::NAN,
            cop_margin_l: f64::NAN,
            friction_r: f64::NAN,
            friction_l: f64::NAN,
            compute_ns: 0,
            base_residual: Wrench::ZERO,
            misses: 0,
            gap_max_ns: 0,
            steer_seq: 0,
            steer_state: STEER_NONE,
            steer_reason: 0,
            steer_index: 0,
            step_started: 0,
            step_completed: 0,
            steps_planned: 0,
            landing_w: Vec3 { v: [f64::NAN; 3] },
            stabilizer: 0,
            n_joints: 0,
            dcm_integral_w: Vec3::ZERO,
            adjust_reason: 0,
            touchdown: TOUCHDOWN_SWINGING,
            adjust_footstep_w: Vec3 { v: [f64::NAN; 3] },
            adjust_t_touch: f64::NAN,
            adjust_gap_m: 0.0,
            fd_roll_r: 0.0,
            fd_pitch_r: 0.0,
            fd_roll_l: 0.0,
            fd_pitch_l: 0.0,
            plan_lag_s: 0.0,
            foothold_dz_m: 0.0,
            swing_scale: 1.0,
            limit_ratio: 0.0,
            swing_scale_joint: NO_JOINT,
            limit_joint: NO_JOINT,
            limit_kind: 0,
            accel_unmet_mask: 0,
            torque_clamped_mask: 0,
            contact_est: 0,
        }
    }
}

impl JointVector {
    /// All zeros.
    pub const ZERO: Self = Self { v: [0.0; NJ_MAX] };

    /// The first `N` values (the valid ones of an `N`-joint robot). `N > NJ_MAX` does not
    /// compile. No allocation.
    #[inline]
    pub fn head<const N: usize>(&self) -> [f64; N] {
        const { assert!(N <= NJ_MAX, "more joints than the blocks carry (NJ_MAX)") };
        core::array::from_fn(|j| self.v[j])
    }

    /// `head` in its first `N` values, zeros after. `N > NJ_MAX` does not compile.
    #[inline]
    pub fn from_head<const N: usize>(head: &[f64; N]) -> Self {
        const { assert!(N <= NJ_MAX, "more joints than the blocks carry (NJ_MAX)") };
        let mut out = Self::ZERO;
        out.v[..N].copy_from_slice(head);
        out
    }
}
impl Vec3 {
    /// All zeros.
    pub const ZERO: Self = Self { v: [0.0; 3] };
}
impl Quat {
    /// The identity rotation.
    pub const IDENTITY: Self = Self {
        xyzw: [0.0, 0.0, 0.0, 1.0],
    };
}
impl Wrench {
    /// All zeros.
    pub const ZERO: Self = Self { fm: [0.0; 6] };
}

impl Default for SensorBlock {
    /// All zero (`n_joints` 0: the sender sets its robot's count), identity quaternions.
    fn default() -> Self {
        Self {
            seq: 0,
            t_sim: 0.0,
            flags: 0,
            n_joints: 0,
            q: JointVector::ZERO,
            qd: JointVector::ZERO,
            tau_meas: JointVector::ZERO,
            imu_quat_w: Quat::IDENTITY,
            imu_omega_imu: Vec3::ZERO,
            imu_acc_imu: Vec3::ZERO,
            wrench_r_sole_w: Wrench::ZERO,
            wrench_l_sole_w: Wrench::ZERO,
            contact_r: 0,
            contact_l: 0,
            tau_sat_mask: 0,
            qd_limit_mask: 0,
            misses: 0,
            gt_r_base_w: Vec3::ZERO,
            gt_quat_base_w: Quat::IDENTITY,
            gt_v_base_w: Vec3::ZERO,
            gt_omega_base_w: Vec3::ZERO,
        }
    }
}

impl Default for CommandBlock {
    /// Zero damping command (`MODE_DAMPING`, kd = 0): the plant applies no torque (`n_joints`
    /// 0: the sender sets its model's count).
    fn default() -> Self {
        Self {
            seq: 0,
            mode: MODE_DAMPING,
            flags: 0,
            status: 0,
            n_joints: 0,
            tau: JointVector::ZERO,
            q_ref: JointVector::ZERO,
            kp: JointVector::ZERO,
            kd: JointVector::ZERO,
            compute_ns: 0,
        }
    }
}

/// Capacity of a [`StepCommandBlock`] (footsteps per command).
pub const STEPS_MAX: usize = 16;
/// Version of the step-command format carried in [`StepCommandBlock::version`].
pub const STEP_COMMAND_VERSION: u32 = 1;
/// iceoryx2 type name of [`StepCommandBlock`] (must equal the `#[type_name]` attribute).
pub const STEP_COMMAND_TYPE_NAME: &str = "dcmwalk::StepCommandBlock::v5";

/// Step command mode: append the footsteps after the planned ones.
pub const STEP_MODE_APPEND: u32 = 1;
/// Step command mode: replace the footsteps not yet committed, from the next safe point.
pub const STEP_MODE_OVERRIDE: u32 = 2;
/// Step command mode: bring the feet together and stop at the next double support.
pub const STEP_MODE_STOP: u32 = 3;
/// Step command mode: walk by the velocity `(v_x, v_y, yaw_rate)` (a step generator).
pub const STEP_MODE_VELOCITY: u32 = 4;

/// Footstep side codes of [`StepCommandBlock::side`].
pub const STEP_SIDE_LEFT: u32 = 1;
/// Right foot.
pub const STEP_SIDE_RIGHT: u32 = 2;

/// Steering state of the newest step command ([`TelemetryBlock`] `steer_state`): none yet.
pub const STEER_NONE: u32 = 0;
/// Accepted, waiting for its safe point.
pub const STEER_PENDING: u32 = 1;
/// Applied: the plan was re-planned with it.
pub const STEER_APPLIED: u32 = 2;
/// Refused (`steer_reason` says why); the walk goes on unchanged.
pub const STEER_REFUSED: u32 = 3;

/// Refusal reasons (`steer_reason`): `version` is not `STEP_COMMAND_VERSION`.
pub const STEP_REFUSED_VERSION: u32 = 1;
/// `seq` not greater than the last command's.
pub const STEP_REFUSED_SEQ: u32 = 2;
/// Unknown `mode`.
pub const STEP_REFUSED_MODE: u32 = 3;
/// `n_steps` out of range for the mode.
pub const STEP_REFUSED_COUNT: u32 = 4;
/// A NaN or infinite pose or velocity (timing fields: NaN means default, ±inf is refused).
pub const STEP_REFUSED_NON_FINITE: u32 = 5;
/// A side code other than `STEP_SIDE_*`, or sides that do not alternate.
pub const STEP_REFUSED_SIDE: u32 = 6;
/// Step length beyond `walk.limits.max_step_length`.
pub const STEP_REFUSED_LENGTH: u32 = 7;
/// Step width beyond `walk.limits.max_step_width`.
pub const STEP_REFUSED_WIDTH: u32 = 8;
/// Step height beyond `walk.limits.max_step_height`.
pub const STEP_REFUSED_HEIGHT: u32 = 9;
/// Yaw change beyond `walk.limits.max_step_yaw_deg`.
pub const STEP_REFUSED_YAW: u32 = 10;
/// The soles would overlap (gap < `walk.limits.min_sole_gap`).
pub const STEP_REFUSED_OVERLAP: u32 = 11;
/// Out of the leg's reach (`walk.limits.max_leg_extension`).
pub const STEP_REFUSED_REACH: u32 = 12;
/// Timing that does not fit (t_ds, t_step, single support < `walk.limits.min_single_support`).
pub const STEP_REFUSED_TIMING: u32 = 13;
/// Swing height outside `[0, walk.limits.max_swing_height]`.
pub const STEP_REFUSED_SWING_HEIGHT: u32 = 14;
/// The plan would exceed its footstep capacity.
pub const STEP_REFUSED_CAPACITY: u32 = 15;
/// The planner refused the re-plan (a `PlanError`).
pub const STEP_REFUSED_PLAN: u32 = 16;
/// The velocity mode could not plan its next footsteps (the mode ends; the planned ones are
/// walked to a stop).
pub const STEP_REFUSED_VELOCITY: u32 = 17;

/// `STEPS_MAX` unsigned values (one per footstep).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct StepU32 {
    pub v: [u32; STEPS_MAX],
}

/// `STEPS_MAX` values (one per footstep; NaN = default where the field says so).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct StepF64 {
    pub v: [f64; STEPS_MAX],
}

/// Any client → controller (`dcmwalk/<instance>/steps`): a command while walking
/// (`docs/walking.md` "Steering"). Footsteps in world coordinates, column `i < n_steps` of the
/// per-footstep arrays; the controller refuses a bad command with a reason code
/// (`STEP_REFUSED_*`, reported in the telemetry).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("dcmwalk::StepCommandBlock::v5")]
pub struct StepCommandBlock {
    /// Strictly increasing per controller run (a repeated or older seq is refused).
    pub seq: u64,
    /// `STEP_COMMAND_VERSION`.
    pub version: u32,
    /// `STEP_MODE_*`.
    pub mode: u32,
    /// Footsteps given (append / override: 1..=`STEPS_MAX`; stop / velocity: 0).
    pub n_steps: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// `STEP_SIDE_*` of each footstep.
    pub side: StepU32,
    /// Sole-frame position, world (m).
    pub x: StepF64,
    pub y: StepF64,
    pub z: StepF64,
    /// Sole yaw about world z (rad).
    pub yaw: StepF64,
    /// Step period (s); NaN = the walk's default.
    pub t_step: StepF64,
    /// Double support before the swing (s); NaN = the walk's default.
    pub t_ds: StepF64,
    /// Swing apex above the higher sole (m); NaN = the walk's default.
    pub swing_height: StepF64,
    /// Velocity mode: forward / leftward speed in the heading of the feet (m/s).
    pub v_x: f64,
    pub v_y: f64,
    /// Velocity mode: turn rate about world z (rad/s, + = left).
    pub yaw_rate: f64,
}

impl StepU32 {
    /// All zeros.
    pub const ZERO: Self = Self { v: [0; STEPS_MAX] };
}
impl StepF64 {
    /// All NaN (every optional value at its default).
    pub const NAN: Self = Self {
        v: [f64::NAN; STEPS_MAX],
    };
    /// All zeros.
    pub const ZERO: Self = Self {
        v: [0.0; STEPS_MAX],
    };
}

impl Default for StepCommandBlock {
    /// An empty append command of the current version (seq 0; timing at the defaults).
    fn default() -> Self {
        Self {
            seq: 0,
            version: STEP_COMMAND_VERSION,
            mode: STEP_MODE_APPEND,
            n_steps: 0,
            flags: 0,
            side: StepU32::ZERO,
            x: StepF64::ZERO,
            y: StepF64::ZERO,
            z: StepF64::ZERO,
            yaw: StepF64::ZERO,
            t_step: StepF64::NAN,
            t_ds: StepF64::NAN,
            swing_height: StepF64::NAN,
            v_x: 0.0,
            v_y: 0.0,
            yaw_rate: 0.0,
        }
    }
}

/// The service names of one plant/controller pair (the lockstep four, plus telemetry). `instance` separates pairs running at
/// the same time (tests); the default instance is `"default"`. Pattern: `dcmwalk/<instance>/<x>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// publish-subscribe, `SensorBlock`, plant → controller.
    pub sensor: String,
    /// publish-subscribe, `CommandBlock`, controller → plant.
    pub command: String,
    /// event, notified by the plant after each sensor sample.
    pub sensor_event: String,
    /// event, notified by the controller after each command sample.
    pub command_event: String,
    /// publish-subscribe, `TelemetryBlock`, controller → readers (one sample per tick).
    pub telemetry: String,
    /// event of the telemetry service (created; the tick does not notify: readers poll).
    pub telemetry_event: String,
    /// publish-subscribe, `StepCommandBlock`, any client → controller (read every tick).
    pub steps: String,
    /// event of the steps service (created; the controller polls, it does not wait on it).
    pub steps_event: String,
}

/// Instance name used when none is given.
pub const DEFAULT_INSTANCE: &str = "default";

impl ServiceNames {
    /// Service names of `instance` (setup only: allocates).
    pub fn new(instance: &str) -> Self {
        Self {
            sensor: format!("dcmwalk/{instance}/sensor"),
            command: format!("dcmwalk/{instance}/command"),
            sensor_event: format!("dcmwalk/{instance}/sensor_ready"),
            command_event: format!("dcmwalk/{instance}/command_ready"),
            telemetry: format!("dcmwalk/{instance}/telemetry"),
            telemetry_event: format!("dcmwalk/{instance}/telemetry_ready"),
            steps: format!("dcmwalk/{instance}/steps"),
            steps_event: format!("dcmwalk/{instance}/steps_ready"),
        }
    }
}

/// Subscriber buffer (samples) on both services; with safe overflow the oldest is dropped.
pub const SUBSCRIBER_BUFFER: usize = 4;
/// Maximum publishers / subscribers per service (one pair plus a spare for a restarted peer).
pub const MAX_PORTS: usize = 2;
