"""Orientation helpers of the harness, one function per quantity, the same definitions as the
Rust ones (src/geom.rs; tests/fixtures/angles.json holds their inputs and Rust's outputs,
harness/tests/test_angles.py compares):

- `tilt_rad`: the angle between the base z axis and the world's up, acos(R[2, 2]);
- `yaw_rad`: the heading of the base x axis in the horizontal plane, atan2(R[1, 0], R[0, 0]);
- `wrap_angle`: an angle wrapped to [-pi, pi);
- `z_bar`: the CoM height above the mean of the two soles' heights.

Quaternions are (x, y, z, w), base -> world."""
import math

import numpy as np


def quat_to_matrix(q):
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def tilt_rad(q):
    """Tilt of the base (rad, 0...pi): the angle between its z axis and the world's up."""
    x, y, _, _ = q
    return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))


def tilt_deg(q):
    return math.degrees(tilt_rad(q))


def yaw_rad(q):
    """Heading of the base x axis in the world's horizontal plane (rad, (-pi, pi])."""
    x, y, z, w = q
    return math.atan2(2 * (x * y + z * w), 1 - 2 * (y * y + z * z))


def wrap_angle(a):
    """`a` wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def z_bar(r_com_w, r_sole_r_w, r_sole_l_w):
    """CoM height above the soles' mean height (m)."""
    return r_com_w[2] - 0.5 * (r_sole_r_w[2] + r_sole_l_w[2])


def up_in_base(q):
    """R^T e_z (the world's up in base axes) of (n, 4) quaternion rows: roll and pitch only."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)


def angle_between(u, v):
    """Angle (rad) between unit vectors (rows): 2 atan2(|u - v|, |u + v|), accurate near 0."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    return 2.0 * np.arctan2(np.linalg.norm(u - v, axis=-1), np.linalg.norm(u + v, axis=-1))


def quat_angle(qa, qb):
    """Angle (rad) of the rotation between (n, 4) quaternion rows: 4 atan2(|a - b|, |a + b|) with
    the signs aligned (accurate near 0, unlike 2 acos(a . b))."""
    qa = np.asarray(qa, float)
    qb = np.asarray(qb, float)
    qa = qa / np.linalg.norm(qa, axis=-1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=-1, keepdims=True)
    qb = qb * np.where(np.sum(qa * qb, axis=-1) < 0.0, -1.0, 1.0)[..., None]
    return 4.0 * np.arctan2(np.linalg.norm(qa - qb, axis=-1), np.linalg.norm(qa + qb, axis=-1))
