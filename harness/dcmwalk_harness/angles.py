"""Orientation helpers of the harness, one function per quantity, the same definitions as the
Rust ones (src/geom.rs; tests/fixtures/angles.json holds their inputs and Rust's outputs,
harness/tests/test_angles.py compares):

- `tilt_rad`: the angle between the frame's z axis and the world's up, acos(R_zz), in [0, pi],
  R_zz = 1 - 2 (x^2 + y^2) / |q|^2 (any nonzero norm);
- `yaw_rad`: the heading of the frame's x axis in the horizontal plane, atan2(R_yx, R_xx), in
  (-pi, pi] (the x axis as glam rotates it: (w^2 + x^2 - y^2 - z^2, 2xy + 2wz, ...));
- `wrap_angle`: an angle wrapped to [-pi, pi), (a + pi) mod 2 pi - pi with the Euclidean
  remainder (as Rust's rem_euclid: fmod, plus 2 pi when negative);
- `z_bar`: the CoM height above the mean of the two soles' heights.

Quaternions are (x, y, z, w), frame -> world."""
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
    """Tilt of a frame (rad, 0...pi): the angle between its z axis and the world's up."""
    x, y, z, w = (float(c) for c in q)
    n2 = x * x + y * y + z * z + w * w
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y) / n2)))


def tilt_deg(q):
    return math.degrees(tilt_rad(q))


def yaw_rad(q):
    """Heading of a frame's x axis in the world's horizontal plane (rad, (-pi, pi])."""
    x, y, z, w = (float(c) for c in q)
    b2 = x * x + y * y + z * z
    return math.atan2(2.0 * x * y + 2.0 * w * z, (w * w - b2) + 2.0 * x * x)


def wrap_angle(a):
    """`a` wrapped to [-pi, pi): (a + pi) mod 2 pi - pi, the Euclidean remainder (Rust's
    `(a + PI).rem_euclid(TAU) - PI`, bit for bit; 0 stays 0, other angles within a rounding)."""
    r = math.fmod(a + math.pi, math.tau)
    if r < 0.0:
        r += math.tau
    return r - math.pi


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
