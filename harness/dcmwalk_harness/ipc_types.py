"""ctypes mirror of the IPC blocks of ipc/src/blocks.rs (checked against ipc/layout.txt).

Each field is defined once in Rust and mirrored once here, in the same order. `type_name()`
returns the versioned iceoryx2 type name, so a service only matches a peer with the same layout.
"""
import ctypes
import os

# Joint capacity of the blocks: each joint vector holds NJ_MAX values, the first `n_joints` valid
# (the robot's joint count, URDF order), zeros after (ipc/src/blocks.rs).
NJ_MAX = 32
# HOAP-2's joint count, the default robot (callers that are not yet per-robot use it; a block's
# valid count is its `n_joints`).
NJ = 20
LAYOUT_VERSION = 5

SENSOR_FLAG_HELLO = 1
SENSOR_FLAG_SHUTDOWN = 1 << 1
SENSOR_FLAG_FREE_RUNNING = 1 << 2
CMD_FLAG_HELLO = 1
CMD_FLAG_SHUTDOWN = 1 << 1
MODE_TORQUE = 1
MODE_DAMPING = 2
MODE_HOLD = 3
SUPPORT_BOTH = 0
SUPPORT_LEFT = 1
SUPPORT_RIGHT = 2
SUBSCRIBER_BUFFER = 4
MAX_PORTS = 2
DEFAULT_INSTANCE = "default"
# CommandBlock.status: 0 nominal, else the daemon's fault code (docs/daemon.md "Faults"); the
# one the harness branches on: no sensor sample within the sample timeout (plant missing).
STATUS_PLANT_MISSING = 10
# TelemetryBlock.stabilizer bits (since v4): CoP hold active, DCM-integral bound hit, early touch-down.
STAB_VRP_HELD = 1
STAB_DCM_INTEGRAL_SATURATED = 1 << 1
STAB_EARLY_TOUCHDOWN = 1 << 2
# TelemetryBlock.touchdown (v5): the last swing whose touch-down window has come.
TOUCHDOWN_SWINGING = 0
TOUCHDOWN_DESCENDING = 1
TOUCHDOWN_EARLY = 2
TOUCHDOWN_LATE = 3
TOUCHDOWN_LANDED = 4
TOUCHDOWN_MISSED = 5
# TelemetryBlock.limit_kind (v5): which ratio `limit_ratio` is; NO_JOINT: the joint fields' none.
LIMIT_POSITION = 1
LIMIT_VELOCITY = 2
LIMIT_TORQUE = 3
NO_JOINT = 0xFFFF_FFFF

# Step commands (StepCommandBlock, dcmwalk/<instance>/steps; docs/walking.md "Steering").
STEPS_MAX = 16
STEP_COMMAND_VERSION = 1
STEP_MODE_APPEND = 1
STEP_MODE_OVERRIDE = 2
STEP_MODE_STOP = 3
STEP_MODE_VELOCITY = 4
STEP_SIDE_LEFT = 1
STEP_SIDE_RIGHT = 2
STEER_NONE = 0
STEER_PENDING = 1
STEER_APPLIED = 2
STEER_REFUSED = 3
STEP_REFUSED = {
    "VERSION": 1, "SEQ": 2, "MODE": 3, "COUNT": 4, "NON_FINITE": 5, "SIDE": 6, "LENGTH": 7,
    "WIDTH": 8, "HEIGHT": 9, "YAW": 10, "OVERLAP": 11, "REACH": 12, "TIMING": 13,
    "SWING_HEIGHT": 14, "CAPACITY": 15, "PLAN": 16, "VELOCITY": 17,
}
for _k, _v in STEP_REFUSED.items():
    globals()["STEP_REFUSED_" + _k] = _v
STEP_REFUSED_NAME = {v: k.lower() for k, v in STEP_REFUSED.items()}

LAYOUT_FILE = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "ipc", "layout.txt"))


class JointVector(ctypes.Structure):
    """NJ_MAX joint values (URDF joint order): the block's first `n_joints` valid, zeros after."""

    _fields_ = [("v", ctypes.c_double * NJ_MAX)]


def set_joints(jv, values):
    """Writes `values` (len <= NJ_MAX) into the head of JointVector `jv` and zeros after."""
    values = [float(x) for x in values]
    if len(values) > NJ_MAX:
        raise ValueError(f"{len(values)} joint values, the blocks carry at most {NJ_MAX}")
    jv.v[:] = values + [0.0] * (NJ_MAX - len(values))


def joints(jv, n):
    """The first `n` values of JointVector `jv` (a list)."""
    if not 0 <= n <= NJ_MAX:
        raise ValueError(f"n_joints = {n}, the blocks carry 0..{NJ_MAX}")
    return jv.v[:n]


class Vec3(ctypes.Structure):
    _fields_ = [("v", ctypes.c_double * 3)]


class Quat(ctypes.Structure):
    """Unit quaternion x, y, z, w."""

    _fields_ = [("xyzw", ctypes.c_double * 4)]


class Wrench(ctypes.Structure):
    """[f; m] (N, N·m)."""

    _fields_ = [("fm", ctypes.c_double * 6)]


class SensorBlock(ctypes.Structure):
    """Plant -> controller, one per tick (field docs: ipc/src/blocks.rs)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("t_sim", ctypes.c_double),
        ("flags", ctypes.c_uint32),
        ("n_joints", ctypes.c_uint32),
        ("q", JointVector),
        ("qd", JointVector),
        ("tau_meas", JointVector),
        ("imu_quat_w", Quat),
        ("imu_omega_imu", Vec3),
        ("imu_acc_imu", Vec3),
        ("wrench_r_sole_w", Wrench),
        ("wrench_l_sole_w", Wrench),
        ("contact_r", ctypes.c_uint32),
        ("contact_l", ctypes.c_uint32),
        ("tau_sat_mask", ctypes.c_uint32),
        ("qd_limit_mask", ctypes.c_uint32),
        ("misses", ctypes.c_uint64),
        ("gt_r_base_w", Vec3),
        ("gt_quat_base_w", Quat),
        ("gt_v_base_w", Vec3),
        ("gt_omega_base_w", Vec3),
    ]

    @staticmethod
    def type_name() -> str:
        return "dcmwalk::SensorBlock::v5"


class CommandBlock(ctypes.Structure):
    """Controller -> plant, answering the sensor sample with the same seq."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("mode", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("n_joints", ctypes.c_uint32),
        ("tau", JointVector),
        ("q_ref", JointVector),
        ("kp", JointVector),
        ("kd", JointVector),
        ("compute_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "dcmwalk::CommandBlock::v5"


class TelemetryBlock(ctypes.Structure):
    """Controller -> telemetry readers, one per tick (NaN = undefined; docs: ipc/src/blocks.rs)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("t", ctypes.c_double),
        ("status", ctypes.c_uint32),
        ("support", ctypes.c_uint32),
        ("step", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("r_dcm_w", Vec3),
        ("r_dcm_des_w", Vec3),
        ("r_vrp_des_w", Vec3),
        ("r_vrp_ref_w", Vec3),
        ("r_com_w", Vec3),
        ("wrench_r_sole_w", Wrench),
        ("wrench_l_sole_w", Wrench),
        ("cop_margin_r", ctypes.c_double),
        ("cop_margin_l", ctypes.c_double),
        ("friction_r", ctypes.c_double),
        ("friction_l", ctypes.c_double),
        ("compute_ns", ctypes.c_uint64),
        ("base_residual", Wrench),
        ("misses", ctypes.c_uint64),
        ("gap_max_ns", ctypes.c_uint64),
        ("steer_seq", ctypes.c_uint64),
        ("steer_state", ctypes.c_uint32),
        ("steer_reason", ctypes.c_uint32),
        ("steer_index", ctypes.c_uint32),
        ("step_started", ctypes.c_uint32),
        ("step_completed", ctypes.c_uint32),
        ("steps_planned", ctypes.c_uint32),
        ("landing_w", Vec3),
        ("stabilizer", ctypes.c_uint32),
        ("n_joints", ctypes.c_uint32),
        ("dcm_integral_w", Vec3),
        ("adjust_reason", ctypes.c_uint32),
        ("touchdown", ctypes.c_uint32),
        ("adjust_footstep_w", Vec3),
        ("adjust_t_touch", ctypes.c_double),
        ("adjust_gap_m", ctypes.c_double),
        ("fd_roll_r", ctypes.c_double),
        ("fd_pitch_r", ctypes.c_double),
        ("fd_roll_l", ctypes.c_double),
        ("fd_pitch_l", ctypes.c_double),
        ("plan_lag_s", ctypes.c_double),
        ("foothold_dz_m", ctypes.c_double),
        ("swing_scale", ctypes.c_double),
        ("limit_ratio", ctypes.c_double),
        ("swing_scale_joint", ctypes.c_uint32),
        ("limit_joint", ctypes.c_uint32),
        ("limit_kind", ctypes.c_uint32),
        ("accel_unmet_mask", ctypes.c_uint32),
        ("torque_clamped_mask", ctypes.c_uint32),
        ("contact_est", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "dcmwalk::TelemetryBlock::v5"


class StepU32(ctypes.Structure):
    _fields_ = [("v", ctypes.c_uint32 * STEPS_MAX)]


class StepF64(ctypes.Structure):
    _fields_ = [("v", ctypes.c_double * STEPS_MAX)]


class StepCommandBlock(ctypes.Structure):
    """Any client -> controller: a step command while walking (docs: ipc/src/blocks.rs)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("n_steps", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("side", StepU32),
        ("x", StepF64),
        ("y", StepF64),
        ("z", StepF64),
        ("yaw", StepF64),
        ("t_step", StepF64),
        ("t_ds", StepF64),
        ("swing_height", StepF64),
        ("v_x", ctypes.c_double),
        ("v_y", ctypes.c_double),
        ("yaw_rate", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "dcmwalk::StepCommandBlock::v5"


def service_names(instance: str = DEFAULT_INSTANCE) -> dict:
    """The service names of one plant/controller pair: the lockstep four, telemetry, steps (ipc/src/blocks.rs ServiceNames)."""
    return {
        "sensor": f"dcmwalk/{instance}/sensor",
        "command": f"dcmwalk/{instance}/command",
        "sensor_event": f"dcmwalk/{instance}/sensor_ready",
        "command_event": f"dcmwalk/{instance}/command_ready",
        "telemetry": f"dcmwalk/{instance}/telemetry",
        "telemetry_event": f"dcmwalk/{instance}/telemetry_ready",
        "steps": f"dcmwalk/{instance}/steps",
        "steps_event": f"dcmwalk/{instance}/steps_ready",
    }


_SCALAR = {ctypes.c_uint32: "u32", ctypes.c_uint64: "u64", ctypes.c_double: "f64"}
_ARRAY = {JointVector: f"f64[{NJ_MAX}]", Vec3: "f64[3]", Quat: "f64[4]", Wrench: "f64[6]",
          StepU32: f"u32[{STEPS_MAX}]", StepF64: f"f64[{STEPS_MAX}]"}


def ctypes_layout(block) -> dict:
    """{'type_name', 'size', 'align', 'fields': [(name, offset, size, type)]} of a block class."""
    fields = []
    for name, t in block._fields_:
        desc = getattr(block, name)
        fields.append((name, desc.offset, desc.size, _SCALAR.get(t) or _ARRAY[t]))
    return {
        "type_name": block.type_name(),
        "size": ctypes.sizeof(block),
        "align": ctypes.alignment(block),
        "fields": fields,
    }


def read_layout_file(path: str = LAYOUT_FILE) -> dict:
    """Parses ipc/layout.txt: {'services', 'consts', 'blocks': {rust name: layout dict}}."""
    out = {"services": {}, "consts": {}, "blocks": {}}
    cur = None
    with open(path) as f:
        for line in f:
            w = line.split()
            if not w or w[0].startswith("#"):
                continue
            if w[0] == "service":
                out["services"][w[1]] = w[2]
            elif w[0] == "const":
                out["consts"][w[1]] = int(w[2])
            elif w[0] == "block":
                cur = {"type_name": w[2], "size": int(w[4]), "align": int(w[6]), "fields": []}
                out["blocks"][w[1]] = cur
            elif w[0] == "field":
                cur["fields"].append((w[1], int(w[2]), int(w[3]), w[4]))
            elif w[0] == "end":
                cur = None
    return out
