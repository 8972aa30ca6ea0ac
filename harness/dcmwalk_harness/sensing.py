"""Sensor blocks from an engine's truth: the loop's sensing, the same for every engine.

The IMU sits at the base-link origin with base axes: gyro R^T omega, accelerometer the specific
force R^T (a - g) with a the finite difference of the origin's velocity over the last step. The
true values go through the sensor models (sensors.SensorModel: encoders, driver velocity, IMU
noise and bias, attitude, F/T, latency); the gt_* fields carry the truth of the tick, exact."""
import numpy as np

from . import ipc_types as T
from .angles import quat_to_matrix
from .engine import DT


def ideal_sensor_model(n_joints=T.NJ):
    """The sensor models with `sensors.mode = "ideal"`: exact values, no delay."""
    from .sensors import SensorModel, load_config

    return SensorModel(load_config(overrides={"sensors.mode": "ideal"}), 0, n_joints, DT)


class Sensing:
    """Fills SensorBlocks from `engine.Truth`s through the sensor models `model`; `vel_limit`
    (rad/s) for the block's qd_limit_mask, `gravity_w` (3,) for the accelerometer."""

    def __init__(self, model, vel_limit, gravity_w, dt=DT):
        self.model, self.vel_limit, self.dt = model, np.asarray(vel_limit), dt
        self.g_w = np.asarray(gravity_w, float)
        self.v_prev = None
        self.q_meas = self.qd_meas = None

    def fill(self, s, truth, seq, t, flags, tau_meas, sat, misses):
        """Fills `s` from `truth`; returns R_base_w. The measured joints are in self.q_meas,
        self.qd_meas."""
        r_b, quat_b, v_b, w_b = truth.r_base_w, truth.quat_base_w, truth.v_base_w, truth.omega_base_w
        R = quat_to_matrix(quat_b)
        a_b = np.zeros(3) if self.v_prev is None else (v_b - self.v_prev) / self.dt
        self.v_prev = v_b
        m = self.model.measure({"q": truth.q, "qd": truth.qd, "gyro": R.T @ w_b, "acc": R.T @ (a_b - self.g_w),
                                "quat": quat_b, "wrench_r": truth.wrench_r, "wrench_l": truth.wrench_l})
        self.q_meas, self.qd_meas = m["q"], m["qd"]
        s.seq, s.t_sim, s.flags, s.n_joints = seq, t, flags, len(truth.q)
        T.set_joints(s.q, m["q"])
        T.set_joints(s.qd, m["qd"])
        T.set_joints(s.tau_meas, tau_meas)
        s.imu_quat_w.xyzw[:] = m["quat"].tolist()
        s.imu_omega_imu.v[:] = m["gyro"].tolist()
        s.imu_acc_imu.v[:] = m["acc"].tolist()
        s.wrench_r_sole_w.fm[:] = m["wrench_r"].tolist()
        s.wrench_l_sole_w.fm[:] = m["wrench_l"].tolist()
        s.contact_r, s.contact_l = truth.contact_r, truth.contact_l
        s.tau_sat_mask = sat
        mask = 0
        for j in np.nonzero(np.abs(truth.qd) > self.vel_limit)[0]:
            mask |= 1 << int(j)
        s.qd_limit_mask = mask
        s.misses = misses
        s.gt_r_base_w.v[:] = r_b.tolist()
        s.gt_quat_base_w.xyzw[:] = quat_b.tolist()
        s.gt_v_base_w.v[:] = v_b.tolist()
        s.gt_omega_base_w.v[:] = w_b.tolist()
        return R


def command_torques(c, q, qd):
    """Joint torques of a CommandBlock evaluated on the state (q, qd) the plant sent (its first
    len(q) joint values)."""
    n = len(q)
    tau = np.array(T.joints(c.tau, n))
    if c.mode == T.MODE_TORQUE:
        return tau
    kd = np.array(T.joints(c.kd, n))
    if c.mode == T.MODE_DAMPING:
        return -kd * qd
    if c.mode == T.MODE_HOLD:
        return tau + np.array(T.joints(c.kp, n)) * (np.array(T.joints(c.q_ref, n)) - q) - kd * qd
    return np.zeros(n)
