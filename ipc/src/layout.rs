//! The layout table of the blocks (type name, size, alignment, field offsets, service names,
//! constants) as text. The golden copy is `ipc/layout.txt`; `ipc/tests/layout.rs` compares it
//! with this table (built with `core::mem::offset_of!`), `harness/tests/test_ipc_layout.py`
//! compares it with the ctypes mirror.
use crate::blocks::*;
use core::mem::{align_of, offset_of, size_of};
use iceoryx2::prelude::ZeroCopySend;

/// Element-type spelling of a field in the table.
pub trait LayoutType {
    /// `u32`, `u64`, `f64`, `f64[N]` or `u32[N]`.
    const NAME: &'static str;
}
impl LayoutType for u32 {
    const NAME: &'static str = "u32";
}
impl LayoutType for u64 {
    const NAME: &'static str = "u64";
}
impl LayoutType for f64 {
    const NAME: &'static str = "f64";
}
impl LayoutType for JointVector {
    /// `f64[NJ_MAX]` (checked by `tests/layout.rs`).
    const NAME: &'static str = "f64[32]";
}
impl LayoutType for Vec3 {
    const NAME: &'static str = "f64[3]";
}
impl LayoutType for Quat {
    const NAME: &'static str = "f64[4]";
}
impl LayoutType for Wrench {
    const NAME: &'static str = "f64[6]";
}
impl LayoutType for StepU32 {
    const NAME: &'static str = "u32[16]";
}
impl LayoutType for StepF64 {
    const NAME: &'static str = "f64[16]";
}

/// One field of a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    pub ty: &'static str,
}

/// One block: Rust name, iceoryx2 type name, size, alignment, fields in declaration order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    pub name: &'static str,
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<Field>,
}

fn size_of_field<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}
fn ty_of_field<T, F: LayoutType>(_: fn(&T) -> &F) -> &'static str {
    F::NAME
}

macro_rules! block {
    ($t:ident; $($f:ident),* $(,)?) => {
        Block {
            name: stringify!($t),
            // SAFETY: `type_name` only returns the `#[type_name]` literal.
            type_name: unsafe { <$t as ZeroCopySend>::type_name() },
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$(Field {
                name: stringify!($f),
                offset: offset_of!($t, $f),
                size: size_of_field(|s: &$t| &s.$f),
                ty: ty_of_field(|s: &$t| &s.$f),
            }),*],
        }
    };
}

/// Every block with every field (declaration order).
pub fn blocks() -> Vec<Block> {
    vec![
        block!(SensorBlock; seq, t_sim, flags, n_joints, q, qd, tau_meas, imu_quat_w,
            imu_omega_imu, imu_acc_imu, wrench_r_sole_w, wrench_l_sole_w, contact_r, contact_l,
            tau_sat_mask, qd_limit_mask, misses, gt_r_base_w, gt_quat_base_w, gt_v_base_w,
            gt_omega_base_w),
        block!(CommandBlock; seq, mode, flags, status, n_joints, tau, q_ref, kp, kd, compute_ns),
        block!(TelemetryBlock; seq, t, status, support, step, mode, r_dcm_w, r_dcm_des_w,
            r_vrp_des_w, r_vrp_ref_w, r_com_w, wrench_r_sole_w, wrench_l_sole_w, cop_margin_r,
            cop_margin_l, friction_r, friction_l, compute_ns, base_residual, misses, gap_max_ns, steer_seq, steer_state, steer_reason,
            steer_index, step_started, step_completed, steps_planned, landing_w, stabilizer, n_joints,
            dcm_integral_w, adjust_reason, touchdown, adjust_footstep_w, adjust_t_touch,
            adjust_gap_m, fd_roll_r, fd_pitch_r, fd_roll_l, fd_pitch_l, plan_lag_s, foothold_dz_m,
            swing_scale, limit_ratio, swing_scale_joint, limit_joint, limit_kind, accel_unmet_mask,
            torque_clamped_mask, contact_est),
        block!(StepCommandBlock; seq, version, mode, n_steps, flags, side, x, y, z, yaw, t_step,
            t_ds, swing_height, v_x, v_y, yaw_rate),
    ]
}

/// Named constants shared with the Python mirror.
pub fn constants() -> Vec<(&'static str, u64)> {
    vec![
        ("LAYOUT_VERSION", LAYOUT_VERSION as u64),
        ("NJ_MAX", NJ_MAX as u64),
        ("SENSOR_FLAG_HELLO", SENSOR_FLAG_HELLO as u64),
        ("SENSOR_FLAG_SHUTDOWN", SENSOR_FLAG_SHUTDOWN as u64),
        ("SENSOR_FLAG_FREE_RUNNING", SENSOR_FLAG_FREE_RUNNING as u64),
        ("CMD_FLAG_HELLO", CMD_FLAG_HELLO as u64),
        ("CMD_FLAG_SHUTDOWN", CMD_FLAG_SHUTDOWN as u64),
        ("MODE_TORQUE", MODE_TORQUE as u64),
        ("MODE_DAMPING", MODE_DAMPING as u64),
        ("MODE_HOLD", MODE_HOLD as u64),
        ("SUPPORT_BOTH", SUPPORT_BOTH as u64),
        ("SUPPORT_LEFT", SUPPORT_LEFT as u64),
        ("SUPPORT_RIGHT", SUPPORT_RIGHT as u64),
        ("SUBSCRIBER_BUFFER", SUBSCRIBER_BUFFER as u64),
        ("MAX_PORTS", MAX_PORTS as u64),
        ("STEPS_MAX", STEPS_MAX as u64),
        ("STEP_COMMAND_VERSION", STEP_COMMAND_VERSION as u64),
        ("STEP_MODE_APPEND", STEP_MODE_APPEND as u64),
        ("STEP_MODE_OVERRIDE", STEP_MODE_OVERRIDE as u64),
        ("STEP_MODE_STOP", STEP_MODE_STOP as u64),
        ("STEP_MODE_VELOCITY", STEP_MODE_VELOCITY as u64),
        ("STEP_SIDE_LEFT", STEP_SIDE_LEFT as u64),
        ("STEP_SIDE_RIGHT", STEP_SIDE_RIGHT as u64),
        ("TOUCHDOWN_SWINGING", TOUCHDOWN_SWINGING as u64),
        ("TOUCHDOWN_DESCENDING", TOUCHDOWN_DESCENDING as u64),
        ("TOUCHDOWN_EARLY", TOUCHDOWN_EARLY as u64),
        ("TOUCHDOWN_LATE", TOUCHDOWN_LATE as u64),
        ("TOUCHDOWN_LANDED", TOUCHDOWN_LANDED as u64),
        ("TOUCHDOWN_MISSED", TOUCHDOWN_MISSED as u64),
        ("LIMIT_POSITION", LIMIT_POSITION as u64),
        ("LIMIT_VELOCITY", LIMIT_VELOCITY as u64),
        ("LIMIT_TORQUE", LIMIT_TORQUE as u64),
        ("NO_JOINT", NO_JOINT as u64),
        ("STEER_NONE", STEER_NONE as u64),
        ("STEER_PENDING", STEER_PENDING as u64),
        ("STEER_APPLIED", STEER_APPLIED as u64),
        ("STEER_REFUSED", STEER_REFUSED as u64),
        ("STEP_REFUSED_VERSION", STEP_REFUSED_VERSION as u64),
        ("STEP_REFUSED_SEQ", STEP_REFUSED_SEQ as u64),
        ("STEP_REFUSED_MODE", STEP_REFUSED_MODE as u64),
        ("STEP_REFUSED_COUNT", STEP_REFUSED_COUNT as u64),
        ("STEP_REFUSED_NON_FINITE", STEP_REFUSED_NON_FINITE as u64),
        ("STEP_REFUSED_SIDE", STEP_REFUSED_SIDE as u64),
        ("STEP_REFUSED_LENGTH", STEP_REFUSED_LENGTH as u64),
        ("STEP_REFUSED_WIDTH", STEP_REFUSED_WIDTH as u64),
        ("STEP_REFUSED_HEIGHT", STEP_REFUSED_HEIGHT as u64),
        ("STEP_REFUSED_YAW", STEP_REFUSED_YAW as u64),
        ("STEP_REFUSED_OVERLAP", STEP_REFUSED_OVERLAP as u64),
        ("STEP_REFUSED_REACH", STEP_REFUSED_REACH as u64),
        ("STEP_REFUSED_TIMING", STEP_REFUSED_TIMING as u64),
        (
            "STEP_REFUSED_SWING_HEIGHT",
            STEP_REFUSED_SWING_HEIGHT as u64,
        ),
        ("STEP_REFUSED_CAPACITY", STEP_REFUSED_CAPACITY as u64),
        ("STEP_REFUSED_PLAN", STEP_REFUSED_PLAN as u64),
        ("STEP_REFUSED_VELOCITY", STEP_REFUSED_VELOCITY as u64),
        ("STAB_VRP_HELD", STAB_VRP_HELD as u64),
        (
            "STAB_DCM_INTEGRAL_SATURATED",
            STAB_DCM_INTEGRAL_SATURATED as u64,
        ),
        ("STAB_EARLY_TOUCHDOWN", STAB_EARLY_TOUCHDOWN as u64),
    ]
}

/// The table as text, the format of `ipc/layout.txt` (setup/test only: allocates).
pub fn layout_table() -> String {
    let mut s = String::new();
    s.push_str("# Golden layout of the dcmwalk IPC blocks (generated from ipc/src/layout.rs).\n");
    s.push_str("# Checked by ipc/tests/layout.rs (Rust, offset_of!) and by\n");
    s.push_str("# harness/tests/test_ipc_layout.py (ctypes mirror). After a deliberate change:\n");
    s.push_str(
        "# bump LAYOUT_VERSION, then DCMWALK_BLESS=1 cargo test -p dcmwalk-ipc --test layout\n",
    );
    s.push_str("# block <rust name> <iceoryx2 type name> size <bytes> align <bytes>\n");
    s.push_str("# field <name> <offset> <size> <type>\n");
    let names = ServiceNames::new("{instance}");
    for (key, val) in [
        ("sensor", &names.sensor),
        ("command", &names.command),
        ("sensor_event", &names.sensor_event),
        ("command_event", &names.command_event),
        ("telemetry", &names.telemetry),
        ("telemetry_event", &names.telemetry_event),
        ("steps", &names.steps),
        ("steps_event", &names.steps_event),
    ] {
        s.push_str(&format!("service {key} {val}\n"));
    }
    for (k, v) in constants() {
        s.push_str(&format!("const {k} {v}\n"));
    }
    for b in blocks() {
        s.push_str(&format!(
            "block {} {} size {} align {}\n",
            b.name, b.type_name, b.size, b.align
        ));
        for f in &b.fields {
            s.push_str(&format!(
                "field {} {} {} {}\n",
                f.name, f.offset, f.size, f.ty
            ));
        }
        s.push_str("end\n");
    }
    s
}
