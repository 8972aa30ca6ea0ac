"""Seeded random HOAP-2 states shared by the peer (Pinocchio C++) and the Rust benchmarks.

One file, `out/bench/states.json`, format `dcmwalk-bench-states/1` (see
`benches/peers/README.md`). Each state carries the usual coordinates of
`docs/conventions.md` (URDF joint order, world-frame base velocity and classical acceleration)
and the same state in Pinocchio's coordinates (`pin_q`, `pin_v`, `pin_a`, Pinocchio joint order,
free-flyer velocity in the base frame), so neither side has to re-derive the other's conversion.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "dcmwalk-bench-states/1"
DEFAULT_SEED = 20261213
DEFAULT_COUNT = 64

# Sampling ranges (SI). Joints: uniform inside the URDF limits shrunk by LIMIT_MARGIN of the range.
LIMIT_MARGIN = 0.05
R_BASE_XY_M = 0.5
R_BASE_Z_M = (0.15, 0.30)
ROT_ANGLE_RAD = (0.6, 2.6)  # rotation angle of quat_base_w: far from the identity
V_BASE_MPS = 0.5
OMEGA_BASE_RADPS = 2.0
THETA_DOT_RADPS = 3.0  # below the 5 rad/s URDF velocity limit
A_BASE_MPS2 = 3.0
ALPHA_BASE_RADPS2 = 10.0
THETA_DDOT_RADPS2 = 30.0


@dataclass(frozen=True)
class UrdfJoint:
    """A revolute joint of the URDF, in file order."""

    name: str
    lower_rad: float
    upper_rad: float
    velocity_radps: float


def urdf_revolute_joints(urdf_path: Path) -> list[UrdfJoint]:
    """Revolute joints of `urdf_path` in file order (= the project's joint order)."""
    root = ET.parse(urdf_path).getroot()
    joints = []
    for j in root.findall("joint"):
        if j.get("type") != "revolute":
            continue
        lim = j.find("limit")
        if lim is None:
            raise ValueError(f"{urdf_path}: joint {j.get('name')} has no <limit>")
        joints.append(
            UrdfJoint(
                j.get("name"),
                float(lim.get("lower")),
                float(lim.get("upper")),
                float(lim.get("velocity")),
            )
        )
    return joints


def quat_xyzw_to_rot(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix (base → world) of a unit quaternion in (x, y, z, w) order."""
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def to_pinocchio(state: dict, joint_names: list[str], pin_joint_names: list[str]):
    """Usual coordinates (conventions.md) → Pinocchio (q, v, a) with a free flyer.

    `v_pin = [Rᵀ v_base_w; Rᵀ omega_base_w; θ̇]`; `a_pin` is its time derivative:
    `[Rᵀ a_base_w − (Rᵀ ω) × (Rᵀ v); Rᵀ alpha_base_w; θ̈]`, joints permuted by name.
    """
    index = {n: i for i, n in enumerate(joint_names)}
    perm = [index[n] for n in pin_joint_names]
    rot = quat_xyzw_to_rot(np.asarray(state["quat_base_w"]))
    v_b = rot.T @ np.asarray(state["v_base_w"])
    w_b = rot.T @ np.asarray(state["omega_base_w"])
    a_b = rot.T @ np.asarray(state["a_base_w"]) - np.cross(w_b, v_b)
    alpha_b = rot.T @ np.asarray(state["alpha_base_w"])
    th = np.asarray(state["theta"])[perm]
    thd = np.asarray(state["theta_dot"])[perm]
    thdd = np.asarray(state["theta_ddot"])[perm]
    q = np.concatenate([state["r_base_w"], state["quat_base_w"], th])
    v = np.concatenate([v_b, w_b, thd])
    a = np.concatenate([a_b, alpha_b, thdd])
    return q, v, a


def pinocchio_joint_names(urdf_path: Path) -> list[str]:
    """Revolute joint names in Pinocchio's order (free-flyer model of `urdf_path`)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
    return [n for n in list(model.names)[2:]]


def generate_states(urdf_path: Path, count: int = DEFAULT_COUNT, seed: int = DEFAULT_SEED) -> dict:
    """`count` states drawn from `numpy.random.default_rng(seed)`; the document of states.json."""
    joints = urdf_revolute_joints(urdf_path)
    names = [j.name for j in joints]
    pin_names = pinocchio_joint_names(urdf_path)
    if sorted(pin_names) != sorted(names):
        raise ValueError(f"Pinocchio joints {pin_names} differ from the URDF's {names}")
    lo = np.array([j.lower_rad for j in joints])
    hi = np.array([j.upper_rad for j in joints])
    margin = LIMIT_MARGIN * (hi - lo)
    rng = np.random.default_rng(seed)
    nj = len(joints)
    states = []
    for _ in range(count):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(*ROT_ANGLE_RAD)
        quat = np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])
        s = {
            "r_base_w": [
                rng.uniform(-R_BASE_XY_M, R_BASE_XY_M),
                rng.uniform(-R_BASE_XY_M, R_BASE_XY_M),
                rng.uniform(*R_BASE_Z_M),
            ],
            "quat_base_w": quat.tolist(),
            "theta": rng.uniform(lo + margin, hi - margin).tolist(),
            "v_base_w": rng.uniform(-V_BASE_MPS, V_BASE_MPS, 3).tolist(),
            "omega_base_w": rng.uniform(-OMEGA_BASE_RADPS, OMEGA_BASE_RADPS, 3).tolist(),
            "theta_dot": rng.uniform(-THETA_DOT_RADPS, THETA_DOT_RADPS, nj).tolist(),
            "a_base_w": rng.uniform(-A_BASE_MPS2, A_BASE_MPS2, 3).tolist(),
            "alpha_base_w": rng.uniform(-ALPHA_BASE_RADPS2, ALPHA_BASE_RADPS2, 3).tolist(),
            "theta_ddot": rng.uniform(-THETA_DDOT_RADPS2, THETA_DDOT_RADPS2, nj).tolist(),
        }
        q, v, a = to_pinocchio(s, names, pin_names)
        s["pin_q"], s["pin_v"], s["pin_a"] = q.tolist(), v.tolist(), a.tolist()
        states.append(s)
    return {
        "format": FORMAT,
        "seed": seed,
        "count": count,
        "model": "models/hoap2.urdf",
        "nj": nj,
        "nv": nj + 6,
        "joint_names": names,
        "pin_joint_names": pin_names,
        "states": states,
    }


def write_states(path: Path, doc: dict) -> None:
    """Write `doc` as JSON (full float precision: `repr` round-trips)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)


def read_states(path: Path) -> dict:
    """Read and check the format tag of a states file."""
    doc = json.loads(Path(path).read_text())
    if doc.get("format") != FORMAT:
        raise ValueError(f"{path}: format {doc.get('format')!r}, expected {FORMAT!r}")
    return doc
