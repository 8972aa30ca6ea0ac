//! The wire conversions, in one leaf module: the iceoryx2 blocks of `dcmwalk_ipc` (layout v5,
//! `ipc/README.md`) to and from the library runtime's types — `SensorBlock` → [`Sensors`],
//! [`Command`] → `CommandBlock`, [`TickRecord`] → `TelemetryBlock`, `StepCommandBlock` →
//! [`StepInput`] — and the wire's codes (mode, support, steering, stabilizer bits, touch-down,
//! the worst joint limit). Used by
//! `dcmwalkd` (its loop and its CSV columns) and `dcmwalk-hold`. No allocation; it uses nothing
//! of the binaries.

use crate::control::limits::LimitReport;
use crate::controller::TickReport;
use crate::plan::replan::MAX_COMMAND_STEPS;
use crate::plan::replan::{Refusal, SteerState, SteerStatus, StepCommand, StepMode};
use crate::plan::{Footstep, Side, Support};
use crate::runtime::{BaseTruth, Command, CommandMode, Sensors, StepInput, TickRecord};
use dcmwalk_ipc::{
    CommandBlock, JointVector, SensorBlock, StepCommandBlock, TelemetryBlock, Vec3, Wrench,
    LIMIT_POSITION, LIMIT_TORQUE, LIMIT_VELOCITY, MODE_DAMPING, MODE_TORQUE, NJ_MAX, NO_JOINT,
    STAB_DCM_INTEGRAL_SATURATED, STAB_EARLY_TOUCHDOWN, STAB_VRP_HELD, STEER_APPLIED, STEER_NONE,
    STEER_PENDING, STEER_REFUSED, STEPS_MAX, STEP_COMMAND_VERSION, STEP_MODE_APPEND,
    STEP_MODE_OVERRIDE, STEP_MODE_STOP, STEP_MODE_VELOCITY, STEP_SIDE_LEFT, STEP_SIDE_RIGHT,
    SUPPORT_BOTH, SUPPORT_LEFT, SUPPORT_RIGHT,
};
use glam::{DQuat, DVec3};
use nalgebra::Vector6;

/// The sample of a `SensorBlock` for an `NJ`-joint model: its first `NJ` joint values (the
/// block's `n_joints` is passed on for the supervisor's check). An `imu_quat_w` with a NaN/Inf
/// component or all zero means the IMU gives no attitude (`None`); any other value is passed on
/// as is (the estimator checks its norm).
pub fn sensors<const NJ: usize>(b: &SensorBlock) -> Sensors<NJ> {
    const { assert!(NJ <= NJ_MAX, "more joints than the IPC blocks carry") };
    let q = b.imu_quat_w.xyzw;
    let g = b.gt_quat_base_w.xyzw;
    Sensors {
        seq: b.seq,
        t_sim: b.t_sim,
        n_joints: b.n_joints,
        q: b.q.head(),
        qd: b.qd.head(),
        imu_quat_w: if q == [0.0; 4] || !q.iter().all(|x| x.is_finite()) {
            None
        } else {
            Some(DQuat::from_xyzw(q[0], q[1], q[2], q[3]))
        },
        imu_omega_imu: DVec3::from_array(b.imu_omega_imu.v),
        imu_acc_imu: DVec3::from_array(b.imu_acc_imu.v),
        wrench_r_sole_w: Vector6::from(b.wrench_r_sole_w.fm),
        wrench_l_sole_w: Vector6::from(b.wrench_l_sole_w.fm),
        contact_r: b.contact_r != 0,
        contact_l: b.contact_l != 0,
        gt: BaseTruth {
            r_base_w: DVec3::from_array(b.gt_r_base_w.v),
            quat_base_w: DQuat::from_xyzw(g[0], g[1], g[2], g[3]),
            v_base_w: DVec3::from_array(b.gt_v_base_w.v),
            omega_base_w: DVec3::from_array(b.gt_omega_base_w.v),
        },
    }
}

/// `MODE_*` of a command mode.
pub fn mode_code(m: CommandMode) -> u32 {
    match m {
        CommandMode::Torque => MODE_TORQUE,
        CommandMode::Damping => MODE_DAMPING,
    }
}

/// The `CommandBlock` of a command (`n_joints` = `NJ`, zeros past it) with its compute time.
pub fn command_block<const NJ: usize>(c: &Command<NJ>, compute_ns: u64) -> CommandBlock {
    CommandBlock {
        seq: c.seq,
        mode: mode_code(c.mode),
        status: c.status,
        n_joints: NJ as u32,
        tau: JointVector::from_head(&c.tau),
        kd: JointVector::from_head(&c.kd),
        compute_ns,
        ..CommandBlock::default()
    }
}

/// `SUPPORT_*` of a support phase (also the CSV `support` column).
pub fn support_code(s: Support) -> u32 {
    match s {
        Support::Both => SUPPORT_BOTH,
        Support::Left => SUPPORT_LEFT,
        Support::Right => SUPPORT_RIGHT,
    }
}

fn v3(v: &nalgebra::Vector3<f64>) -> Vec3 {
    Vec3 { v: [v.x, v.y, v.z] }
}

fn w6(v: &nalgebra::Vector6<f64>) -> Wrench {
    Wrench {
        fm: [v[0], v[1], v[2], v[3], v[4], v[5]],
    }
}

/// The steering fields of the telemetry (the rest at their defaults); the CSV's steering
/// columns take the same codes.
pub fn steer_fields(st: &SteerStatus) -> TelemetryBlock {
    let (state, reason, index) = match st.state {
        SteerState::None => (STEER_NONE, 0, 0),
        SteerState::Pending => (STEER_PENDING, 0, 0),
        SteerState::Applied => (STEER_APPLIED, 0, 0),
        SteerState::Refused { reason, index } => (STEER_REFUSED, reason.code(), index as u32),
    };
    TelemetryBlock {
        steer_seq: st.seq,
        steer_state: state,
        steer_reason: reason,
        steer_index: index,
        step_started: st.started as u32,
        step_completed: st.completed as u32,
        steps_planned: st.planned as u32,
        landing_w: v3(&st.landing_w),
        ..TelemetryBlock::default()
    }
}

/// The `STAB_*` bits of a tick's report.
pub fn stabilizer_bits<const NJ: usize>(r: &TickReport<NJ>) -> u32 {
    let bit = |on: bool, b: u32| if on { b } else { 0 };
    bit(r.vrp_held, STAB_VRP_HELD)
        | bit(r.dcm_integral_saturated, STAB_DCM_INTEGRAL_SATURATED)
        | bit(r.early_touchdown, STAB_EARLY_TOUCHDOWN)
}

/// The loop's own figures of a tick for the telemetry block: compute time, missed periods and
/// the longest gap between samples so far (ns).
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopFigures {
    pub compute_ns: u64,
    pub misses: u64,
    pub gap_max_ns: u64,
}

/// The `TelemetryBlock` of a tick's record (undefined CoP margins and friction usages NaN).
pub fn telemetry_block<const NJ: usize>(t: &TickRecord<NJ>, f: LoopFigures) -> TelemetryBlock {
    let r = &t.report;
    let nan = f64::NAN;
    TelemetryBlock {
        seq: t.seq,
        t: t.t_sim,
        status: t.status,
        support: support_code(r.support),
        step: r.step as u32,
        mode: mode_code(t.mode),
        r_dcm_w: v3(&r.r_dcm_w),
        r_dcm_des_w: v3(&r.r_dcm_des_w),
        r_vrp_des_w: v3(&r.r_vrp_des_w),
        r_vrp_ref_w: v3(&r.r_vrp_ref_w),
        r_com_w: v3(&r.r_com_w),
        wrench_r_sole_w: w6(&r.f_right_w),
        wrench_l_sole_w: w6(&r.f_left_w),
        cop_margin_r: r.foot_right.cop_margin_m.unwrap_or(nan),
        cop_margin_l: r.foot_left.cop_margin_m.unwrap_or(nan),
        friction_r: r.foot_right.friction_usage.unwrap_or(nan),
        friction_l: r.foot_left.friction_usage.unwrap_or(nan),
        compute_ns: f.compute_ns,
        base_residual: w6(&r.base_residual),
        misses: f.misses,
        gap_max_ns: f.gap_max_ns,
        stabilizer: stabilizer_bits(r),
        n_joints: NJ as u32,
        dcm_integral_w: v3(&r.dcm_integral_w),
        ..footstep_limit_fields(t)
    }
}

/// The largest of a report's position, speed and torque ratios: `(ratio, joint, LIMIT_*)`; a
/// NaN ratio is the largest (the first one found), `(0, NO_JOINT, 0)` when every ratio is 0.
pub fn worst_limit<const NJ: usize>(l: &LimitReport<NJ>) -> (f64, u32, u32) {
    let mut worst: (f64, u32, u32) = (0.0, NO_JOINT, 0);
    let kinds = [
        (LIMIT_POSITION, &l.position_ratio),
        (LIMIT_VELOCITY, &l.velocity_ratio),
        (LIMIT_TORQUE, &l.torque_ratio),
    ];
    for (kind, ratios) in kinds {
        for (j, &x) in ratios.iter().enumerate() {
            if !worst.0.is_nan() && (x.is_nan() || x > worst.0) {
                worst = (x, j as u32, kind);
            }
        }
    }
    worst
}

/// The v5 fields of a tick's record (step adjustment, blind terrain, foot damping, joint
/// limits, estimated contacts) over its steering fields. The masks are `u32`: `NJ ≤ NJ_MAX =
/// 32` joints.
fn footstep_limit_fields<const NJ: usize>(t: &TickRecord<NJ>) -> TelemetryBlock {
    let r = &t.report;
    let [fd_r, fd_l] = [r.foot_damping[0].theta, r.foot_damping[1].theta];
    let (limit_ratio, limit_joint, limit_kind) = worst_limit(&r.limits);
    TelemetryBlock {
        adjust_reason: r.adjust_reason.code(),
        touchdown: r.touchdown.code() as u32,
        adjust_footstep_w: v3(&r.adjust_footstep_w),
        adjust_t_touch: r.adjust_t_touch,
        adjust_gap_m: r.adjust_gap_m,
        fd_roll_r: fd_r[0],
        fd_pitch_r: fd_r[1],
        fd_roll_l: fd_l[0],
        fd_pitch_l: fd_l[1],
        plan_lag_s: r.plan_lag_s,
        foothold_dz_m: r.foothold_dz_m,
        swing_scale: r.limits.swing_scale,
        limit_ratio,
        swing_scale_joint: r.limits.swing_scale_joint.map_or(NO_JOINT, |j| j as u32),
        limit_joint,
        limit_kind,
        accel_unmet_mask: r.limits.accel_unmet as u32,
        torque_clamped_mask: r.limits.torque_clamped as u32,
        contact_est: t.base.contact_r as u32 | (t.base.contact_l as u32) << 1,
        ..steer_fields(&t.steer)
    }
}

/// The library command of a `StepCommandBlock`, or the wire-level refusal (version, mode,
/// count, side code) with the footstep (1-based) it names. No allocation.
pub fn step_command(b: &StepCommandBlock) -> Result<StepCommand, (Refusal, usize)> {
    if b.version != STEP_COMMAND_VERSION {
        return Err((Refusal::Version, 0));
    }
    let mode = match b.mode {
        STEP_MODE_APPEND => StepMode::Append,
        STEP_MODE_OVERRIDE => StepMode::Override,
        STEP_MODE_STOP => StepMode::Stop,
        STEP_MODE_VELOCITY => StepMode::Velocity {
            v_x: b.v_x,
            v_y: b.v_y,
            yaw_rate: b.yaw_rate,
        },
        _ => return Err((Refusal::Mode, 0)),
    };
    let n = b.n_steps as usize;
    if n > STEPS_MAX || n > MAX_COMMAND_STEPS {
        return Err((Refusal::Count, 0));
    }
    let mut cmd = StepCommand::new(b.seq, mode);
    for i in 0..n {
        let side = match b.side.v[i] {
            STEP_SIDE_LEFT => Side::Left,
            STEP_SIDE_RIGHT => Side::Right,
            _ => return Err((Refusal::Side, i + 1)),
        };
        cmd.push(Footstep {
            side,
            r_sole_w: nalgebra::Vector3::new(b.x.v[i], b.y.v[i], b.z.v[i]),
            yaw: b.yaw.v[i],
        });
        cmd.t_step[i] = b.t_step.v[i];
        cmd.t_ds[i] = b.t_ds.v[i];
        cmd.swing_height[i] = b.swing_height.v[i];
    }
    Ok(cmd)
}

/// The runtime's input of a received `StepCommandBlock` ([`step_command`], its refusal kept
/// with the block's seq).
pub fn step_input(b: &StepCommandBlock) -> StepInput {
    match step_command(b) {
        Ok(cmd) => StepInput::Command(cmd),
        Err((reason, index)) => StepInput::Refused {
            seq: b.seq,
            reason,
            index,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcmwalk_ipc::*;

    /// The library's refusal codes are the wire's `STEP_REFUSED_*` constants.
    #[test]
    fn refusal_codes_are_the_wire_constants() {
        let pairs = [
            (Refusal::Version, STEP_REFUSED_VERSION),
            (Refusal::Seq, STEP_REFUSED_SEQ),
            (Refusal::Mode, STEP_REFUSED_MODE),
            (Refusal::Count, STEP_REFUSED_COUNT),
            (Refusal::NonFinite, STEP_REFUSED_NON_FINITE),
            (Refusal::Side, STEP_REFUSED_SIDE),
            (Refusal::Length, STEP_REFUSED_LENGTH),
            (Refusal::Width, STEP_REFUSED_WIDTH),
            (Refusal::Height, STEP_REFUSED_HEIGHT),
            (Refusal::Yaw, STEP_REFUSED_YAW),
            (Refusal::Overlap, STEP_REFUSED_OVERLAP),
            (Refusal::Reach, STEP_REFUSED_REACH),
            (Refusal::Timing, STEP_REFUSED_TIMING),
            (Refusal::SwingHeight, STEP_REFUSED_SWING_HEIGHT),
            (Refusal::Capacity, STEP_REFUSED_CAPACITY),
            (Refusal::Plan, STEP_REFUSED_PLAN),
            (Refusal::Velocity, STEP_REFUSED_VELOCITY),
        ];
        for (r, c) in pairs {
            assert_eq!(r.code(), c, "{r:?}");
        }
    }

    /// Wire-level refusals (version, mode, count, side code) and a faithful conversion.
    #[test]
    fn step_blocks_convert_or_are_refused() {
        let mut b = StepCommandBlock {
            seq: 3,
            mode: STEP_MODE_OVERRIDE,
            n_steps: 2,
            ..StepCommandBlock::default()
        };
        b.side.v[..2].copy_from_slice(&[STEP_SIDE_RIGHT, STEP_SIDE_LEFT]);
        b.x.v[1] = 0.25;
        b.yaw.v[1] = 0.1;
        b.t_step.v[1] = 0.6;
        let c = step_command(&b).unwrap();
        assert_eq!((c.seq, c.mode, c.n), (3, StepMode::Override, 2));
        assert_eq!(c.footsteps[0].side, Side::Right);
        assert_eq!((c.footsteps[1].r_sole_w.x, c.footsteps[1].yaw), (0.25, 0.1));
        assert_eq!(c.t_step[1], 0.6);
        assert!(c.t_ds[1].is_nan(), "NaN = default passes through");
        let bad = |f: &dyn Fn(&mut StepCommandBlock)| {
            let mut x = b;
            f(&mut x);
            step_command(&x).err()
        };
        assert_eq!(bad(&|x| x.version = 0), Some((Refusal::Version, 0)));
        assert_eq!(bad(&|x| x.mode = 9), Some((Refusal::Mode, 0)));
        assert_eq!(bad(&|x| x.n_steps = 17), Some((Refusal::Count, 0)));
        assert_eq!(bad(&|x| x.side.v[1] = 0), Some((Refusal::Side, 2)));
        let mut x = b;
        x.side.v[1] = 0;
        let want = StepInput::Refused {
            seq: 3,
            reason: Refusal::Side,
            index: 2,
        };
        assert_eq!(step_input(&x), want, "the refusal keeps the block's seq");
        let v = StepCommandBlock {
            mode: STEP_MODE_VELOCITY,
            v_x: 0.1,
            ..StepCommandBlock::default()
        };
        assert!(matches!(
            step_command(&v).unwrap().mode,
            StepMode::Velocity { v_x, .. } if v_x == 0.1
        ));
    }

    /// Each report flag sets its own `STAB_*` bit of the telemetry.
    #[test]
    fn stabilizer_flags_map_to_their_bits() {
        let mut r = TickReport::<20>::default();
        assert_eq!(stabilizer_bits(&r), 0);
        r.vrp_held = true;
        assert_eq!(stabilizer_bits(&r), STAB_VRP_HELD);
        r.early_touchdown = true;
        assert_eq!(stabilizer_bits(&r), STAB_VRP_HELD | STAB_EARLY_TOUCHDOWN);
        r = TickReport::default();
        r.dcm_integral_saturated = true;
        assert_eq!(stabilizer_bits(&r), STAB_DCM_INTEGRAL_SATURATED);
        assert_eq!(
            STAB_VRP_HELD | STAB_DCM_INTEGRAL_SATURATED | STAB_EARLY_TOUCHDOWN,
            7
        );
    }

    /// Each v5 field carries its report value; the worst limit is the largest ratio of the
    /// three kinds (a NaN first), none with no joint.
    #[test]
    fn footstep_and_limit_fields_land_where_the_block_says() {
        use crate::plan::adjust::AdjustReason;
        use crate::plan::touchdown::Touchdown;
        let mut t = TickRecord::<20>::default();
        let b = telemetry_block(&t, LoopFigures::default());
        assert_eq!((b.touchdown, b.adjust_reason), (TOUCHDOWN_SWINGING, 0));
        assert_eq!((b.swing_scale, b.swing_scale_joint), (1.0, NO_JOINT));
        let r = &mut t.report;
        r.adjust_reason = AdjustReason::Retimed;
        r.touchdown = Touchdown::Late { t_over: 0.02 };
        r.adjust_footstep_w = nalgebra::Vector3::new(0.1, -0.2, 0.03);
        (r.adjust_t_touch, r.adjust_gap_m) = (1.5, 0.004);
        r.foot_damping[0].theta = [0.01, 0.02];
        r.foot_damping[1].theta = [0.03, 0.04];
        (r.plan_lag_s, r.foothold_dz_m) = (0.02, -0.01);
        r.limits.swing_scale = 0.7;
        r.limits.swing_scale_joint = Some(9);
        r.limits.position_ratio[3] = 0.9;
        r.limits.velocity_ratio[7] = 1.2;
        r.limits.torque_ratio[1] = 1.1;
        (r.limits.accel_unmet, r.limits.torque_clamped) = (1 << 19, 0b101);
        t.base.contact_l = true;
        let b = telemetry_block(&t, LoopFigures::default());
        assert_eq!((b.adjust_reason, b.touchdown), (3, TOUCHDOWN_LATE));
        assert_eq!(b.adjust_footstep_w.v, [0.1, -0.2, 0.03]);
        assert_eq!((b.adjust_t_touch, b.adjust_gap_m), (1.5, 0.004));
        assert_eq!(
            [b.fd_roll_r, b.fd_pitch_r, b.fd_roll_l, b.fd_pitch_l],
            [0.01, 0.02, 0.03, 0.04]
        );
        assert_eq!((b.plan_lag_s, b.foothold_dz_m), (0.02, -0.01));
        assert_eq!((b.swing_scale, b.swing_scale_joint), (0.7, 9));
        assert_eq!(
            (b.limit_ratio, b.limit_joint, b.limit_kind),
            (1.2, 7, LIMIT_VELOCITY)
        );
        assert_eq!(
            (b.accel_unmet_mask, b.torque_clamped_mask),
            (1 << 19, 0b101)
        );
        assert_eq!(b.contact_est, 0b10);
        t.report.limits.position_ratio[5] = f64::NAN;
        assert_eq!(
            worst_limit(&t.report.limits).1,
            5,
            "a NaN ratio is the worst"
        );
        let none = worst_limit(&LimitReport::<0>::default());
        assert_eq!((none.1, none.2), (NO_JOINT, 0));
    }

    /// Every sensor field lands in its place; values past the model's joints are not read
    /// (the plant sends zeros there); the IMU attitude is `None` when all zero or not finite.
    #[test]
    fn sensor_fields_land_where_the_block_says() {
        let mut b = SensorBlock {
            seq: 9,
            t_sim: 0.25,
            n_joints: 25,
            contact_l: 1,
            ..SensorBlock::default()
        };
        b.q.v[1] = 0.3;
        b.qd.v[19] = -0.4;
        b.q.v[20] = f64::NAN;
        b.qd.v[NJ_MAX - 1] = 1e9;
        b.imu_omega_imu.v = [0.1, 0.2, 0.3];
        b.imu_acc_imu.v = [0.0, 0.5, 9.8];
        b.wrench_r_sole_w.fm[2] = 30.0;
        b.wrench_l_sole_w.fm[5] = -1.0;
        b.gt_r_base_w.v = [0.1, 0.2, 0.3];
        b.gt_quat_base_w.xyzw = [0.0, 0.0, 2.0, 0.0];
        b.gt_v_base_w.v = [1.0, 2.0, 3.0];
        b.gt_omega_base_w.v = [4.0, 5.0, 6.0];
        b.imu_quat_w.xyzw = [0.0; 4];
        let s = sensors::<20>(&b);
        assert_eq!((s.seq, s.t_sim, s.n_joints), (9, 0.25, 25));
        assert_eq!((s.q[1], s.qd[19]), (0.3, -0.4));
        assert!(s
            .q
            .iter()
            .chain(&s.qd)
            .all(|x| x.is_finite() && x.abs() < 1.0));
        assert_eq!(s.imu_omega_imu, DVec3::new(0.1, 0.2, 0.3));
        assert_eq!(s.imu_acc_imu, DVec3::new(0.0, 0.5, 9.8));
        assert_eq!((s.wrench_r_sole_w[2], s.wrench_l_sole_w[5]), (30.0, -1.0));
        assert_eq!((s.contact_r, s.contact_l), (false, true));
        assert_eq!(s.gt.r_base_w, DVec3::new(0.1, 0.2, 0.3));
        assert_eq!(s.gt.quat_base_w.to_array(), [0.0, 0.0, 2.0, 0.0], "as sent");
        assert_eq!(s.gt.v_base_w, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(s.gt.omega_base_w, DVec3::new(4.0, 5.0, 6.0));
        assert_eq!(s.imu_quat_w, None);
        b.imu_quat_w.xyzw = [f64::NAN; 4];
        assert_eq!(sensors::<20>(&b).imu_quat_w, None);
        b.imu_quat_w.xyzw = [0.0, 0.0, 0.0, 1.0];
        assert_eq!(sensors::<29>(&b).imu_quat_w, Some(DQuat::IDENTITY));
        assert!(
            sensors::<29>(&b).q[20].is_nan(),
            "a 29-joint model reads it"
        );
    }

    /// A command's torques or damping land in the block with the model's joint count.
    #[test]
    fn commands_land_in_the_block() {
        let mut c = Command::<20> {
            seq: 4,
            status: 0,
            ..Command::default()
        };
        c.tau[19] = 1.5;
        let b = command_block(&c, 123);
        assert_eq!(
            (b.seq, b.mode, b.status, b.n_joints),
            (4, MODE_TORQUE, 0, 20)
        );
        assert_eq!((b.tau.v[19], b.tau.v[20], b.compute_ns), (1.5, 0.0, 123));
        let d = Command::<20> {
            mode: CommandMode::Damping,
            status: 7,
            kd: [0.05; 20],
            ..c
        };
        let b = command_block(&d, 0);
        assert_eq!(
            (b.mode, b.status, b.kd.v[0], b.kd.v[20]),
            (MODE_DAMPING, 7, 0.05, 0.0)
        );
    }
}
