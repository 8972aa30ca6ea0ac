"""The physics engine behind the plant loop (plant_loop.py): everything engine-specific.

The plant loop (lockstep answers, hold, fall check, summary, telemetry, pushes, sensor models,
latency) is written once; an engine gives it the physics step and the true state. An engine is
built by `make_engine(name, setup)` from an `EngineSetup` (robot, terrain, perturbation) and
implements `Engine`. The engines: `ENGINES` (the `--engine` choices of the plant, harness/walk,
harness/robustness and harness/steer).

Contract (every engine keeps it; the loop relies on nothing else):

- The tick is `DT` = 1 ms; sub-steps are the engine's business.
- Joint vectors are in the robot description's joint order (`names`, the URDF's revolute joints
  in file order: `urdf.joint_order`).
- `truth()` is the state AFTER the last `step()` (or after `settle`/`release` before the first),
  in world coordinates: the base-link origin's position, orientation (x, y, z, w), linear
  velocity and angular velocity; the contact wrenches [f; m] of the environment on each foot,
  world-aligned, about the sole-frame origin, summed over the last step's contacts; the contact
  flags; the sole-frame poses. Feet in the description's order (`end_effectors.feet`: right,
  left).
- `apply_torques`, `apply_push` and `damp` act on the next `step()` only; `hold` and the
  position servo of `settle` stay on until `release()`.
- The sensor models (sensors.SensorModel) are the loop's, applied to `truth()`; an engine never
  adds noise or delay.
- Perturbations (`Perturbation`) are arguments of the engine's construction; each engine maps
  them to its own parameters and says how in its docstring, and refuses (EngineError, naming
  the field) one it cannot model.
- Terrain: the boxes of `dcmwalk plan --json` (`scenarios.Box`), the same for every engine, on
  the ground plane z = 0.
- Setup errors (a bad model, an unsupported setting) raise EngineError with the cause.
"""
import importlib
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

DT = 1e-3

# name -> (module, class) of each engine; built lazily so an engine's package is only imported
# when it is used (`--engine mujoco` needs mujoco, `pybullet` does not).
ENGINES = {
    "pybullet": ("dcmwalk_harness.engines.pybullet_engine", "PybulletEngine"),
    "pinocchio": ("dcmwalk_harness.engines.pinocchio_engine", "PinocchioEngine"),
    "mujoco": ("dcmwalk_harness.engines.mujoco_engine", "MujocoEngine"),
}
DEFAULT_ENGINE = "pybullet"
# The engines whose robot models carry the motors' rotor inertia (joint armature: MuJoCo's G1,
# docs/mujoco.md "G1's flat gait"); on the others the controller's armature feed-forward
# (`gains.armature_ff`) would add torque for an inertia the plant does not have. Read by
# harness/walk and the bridge's launcher (its MuJoCo double is this engine's G1).
ROTOR_INERTIA_ENGINES = frozenset({"mujoco"})
SETTLE_MODES = ("ruckig", "stand")

# The settle trajectory's joint limits at the reference robot size (HOAP-2's base height, the
# robot the values were tuned on); other robots are slowed by the time scale of dynamic
# similarity, sqrt(size ratio): G1 x 0.55 (at 1 rad/s it tips over its heels crouching).
SETTLE_REF_BASE_HEIGHT_M = 0.2102
SETTLE_MAX_VEL = 1.0  # rad/s
SETTLE_MAX_ACC = 4.0  # rad/s^2
SETTLE_MAX_JERK = 40.0  # rad/s^3


class EngineError(RuntimeError):
    """An engine cannot be set up as asked (the message names the field or the cause)."""


@dataclass(frozen=True)
class Perturbation:
    """Plant-only model errors (the controller is not told): harness/plant.toml
    `[perturbation]`, plus the terrain friction and the solver iterations (plant flags)."""

    mass_scale: float = 1.0  # every link's mass and inertia x this
    base_mass_scale: float = 1.0  # the base link's, on top
    com_offset_m: float = 0.0  # every link's CoM moved this far, seeded direction
    friction: float = 1.0  # effective sole-terrain friction coefficient
    solver_iterations: int | None = None  # contact solver iterations; None: the engine's default
    solver_tolerance: float | None = None  # contact solver tolerance; None: the engine's default
    joint_viscous_damping: float = 0.0  # b, N*m*s/rad: tau_f = -b*qd - c*tanh(qd/eps)
    joint_coulomb_friction: float = 0.0  # c, N*m
    coulomb_velocity_eps: float = 0.01  # eps, rad/s
    seed: int = 0  # of the CoM-offset directions

    @classmethod
    def from_config(cls, pert, friction=1.0, solver_iterations=None, seed=0):
        """From the plant config's `[perturbation]` table (sensors.load_config) and the flags."""
        return cls(mass_scale=pert["mass_scale"], base_mass_scale=pert["base_mass_scale"],
                   com_offset_m=pert["com_offset_m"], friction=friction, solver_iterations=solver_iterations,
                   joint_viscous_damping=pert["joint_viscous_damping"],
                   joint_coulomb_friction=pert["joint_coulomb_friction"],
                   coulomb_velocity_eps=pert["coulomb_velocity_eps"], seed=seed)

    def joint_friction_torque(self, qd):
        """The unmodelled joint friction at the true joint velocity: -b*qd - c*tanh(qd/eps)."""
        qd = np.asarray(qd)
        return (-self.joint_viscous_damping * qd
                - self.joint_coulomb_friction * np.tanh(qd / self.coulomb_velocity_eps))


@dataclass(frozen=True)
class EngineSetup:
    """What an engine is built from. `robot`: the description (models/<robot>.toml); `urdf`: a
    URDF to load instead of the description's (same joints); `model`: an engine-specific model
    file (e.g. an MJCF; the engine's docstring says what it accepts); `terrain`:
    `scenarios.Box`es; `facts`: the description's resolved facts (robot.facts: joint order,
    feet, gravity, crouch base height); `gui`: a viewer if the engine has one."""

    robot: str
    facts: object
    urdf: str | None = None
    model: str | None = None
    terrain: tuple = ()
    # Ground the plan does not know (plant --unplanned-terrain; terrain.parse_unplanned), or None.
    unplanned: str | None = None
    perturbation: Perturbation = field(default_factory=Perturbation)
    gui: bool = False


@dataclass
class Truth:
    """The true state after the last step (world coordinates; feet right, left)."""

    q: np.ndarray  # (nj,) rad
    qd: np.ndarray  # (nj,) rad/s
    r_base_w: np.ndarray  # (3,) base-link origin, m
    quat_base_w: np.ndarray  # (4,) x, y, z, w: base -> world
    v_base_w: np.ndarray  # (3,) velocity of the base-link origin, m/s
    omega_base_w: np.ndarray  # (3,) rad/s
    wrench_r: np.ndarray  # (6,) [f; m] on the right foot about its sole origin, world axes
    wrench_l: np.ndarray  # (6,)
    contact_r: int  # 1: the right foot touches (a positive normal force)
    contact_l: int
    sole_poses: list  # [(origin (3,), quaternion x, y, z, w (4,))] right, left


class Engine(Protocol):
    """One robot in one physics world (see the module docstring for the contract)."""

    name: str  # the ENGINES key
    dt: float  # DT
    names: list  # joint names, the description's order
    nj: int
    mass: float  # total mass of the plant's model (kg, perturbed)
    vel_limit: np.ndarray  # (nj,) rad/s, from the model
    effort_limit: np.ndarray  # (nj,) N*m
    lower: np.ndarray  # (nj,) rad, joint position limits
    upper: np.ndarray
    base_height_flat_m: float  # the description's, for the fall threshold
    settle_modes: tuple  # the SETTLE_MODES it supports, the default first
    can_hold: bool  # hold() is a safe position hold (else the loop never holds)

    def settle(self, q0, settle_s: float, mode: str) -> float:
        """Initial posture `q0`: 'ruckig' (from the zero posture on the ground, a position servo
        along `ruckig_path`, then `settle_s` held) or 'stand' (placed: joints set, base upright,
        the lower sole on the ground, zero velocity). Returns the simulated seconds used."""

    def release(self) -> None:
        """The hand-over: from now on only the commanded torques act."""

    def hold(self, q_hold) -> None:
        """The safe hold: a position servo on `q_hold` (until release)."""

    def damp(self, kd: float) -> None:
        """Joint damping torque -kd*qd (true qd) for the next step."""

    def apply_torques(self, tau) -> tuple:
        """Joint torques for the next step: clipped to the effort limits, the joint-friction
        perturbation added. Returns (the clipped torques (nj,), the saturation bit mask: bit j
        = |tau_j| above its limit)."""

    def apply_push(self, force_w, point_b) -> None:
        """External force (world, N) at a base-link-frame point (m) for the next step."""

    def step(self) -> None:
        """Advances DT."""

    def truth(self) -> Truth:
        """The state after the last step."""

    def close(self) -> None:
        """Frees the engine's resources."""


def make_engine(name, setup: EngineSetup):
    """The engine `name` (an ENGINES key) built from `setup`."""
    if name not in ENGINES:
        raise EngineError(f"unknown engine {name!r} (engines: {', '.join(ENGINES)})")
    module, cls = ENGINES[name]
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        raise EngineError(f"engine {name!r}: cannot import {module}: {e} "
                          "(pip install -r harness/requirements.txt)") from None
    return getattr(mod, cls)(setup)


def add_wrench(w, sign, f, p, r):
    """w += sign · [f; (p − r) × f]: a contact force `f` at point `p` summed into the wrench `w`
    about `r` (lists or tuples of floats; `w` of 6, the others of 3). Plain floats: a foot has a
    handful of contacts, and numpy's per-call cost on 3-vectors exceeds the arithmetic."""
    fx, fy, fz = sign * f[0], sign * f[1], sign * f[2]
    dx, dy, dz = p[0] - r[0], p[1] - r[1], p[2] - r[2]
    w[0] += fx
    w[1] += fy
    w[2] += fz
    w[3] += dy * fz - dz * fy
    w[4] += dz * fx - dx * fz
    w[5] += dx * fy - dy * fx


def saturation(tau, effort_limit):
    """(tau clipped to +-effort_limit, bit mask of the joints above their limit)."""
    tau = np.asarray(tau)
    sat = 0
    for j in np.nonzero(np.abs(tau) > effort_limit)[0]:
        sat |= 1 << int(j)
    return np.clip(tau, -effort_limit, effort_limit), sat


def settle_time_scale(base_height_flat_m):
    """sqrt(reference base height / this robot's): the settle's speed factor."""
    return math.sqrt(SETTLE_REF_BASE_HEIGHT_M / base_height_flat_m)


def ruckig_path(q_goal, base_height_flat_m, dt=DT):
    """The zero posture -> `q_goal` (rest to rest) as a jerk-limited ruckig trajectory: yields
    (position, velocity) lists each `dt`, the goal last. Limits SETTLE_MAX_* scaled by
    settle_time_scale."""
    from ruckig import InputParameter, OutputParameter, Result, Ruckig

    n = len(q_goal)
    otg = Ruckig(n, dt)
    inp, out = InputParameter(n), OutputParameter(n)
    inp.current_position = [0.0] * n
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = list(q_goal)
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    ts = settle_time_scale(base_height_flat_m)
    inp.max_velocity = [SETTLE_MAX_VEL * ts] * n
    inp.max_acceleration = [SETTLE_MAX_ACC * ts * ts] * n
    inp.max_jerk = [SETTLE_MAX_JERK * ts * ts * ts] * n
    while True:
        res = otg.update(inp, out)
        yield out.new_position, out.new_velocity
        out.pass_to_input(inp)
        if res == Result.Finished:
            return
        if res != Result.Working:
            raise EngineError(f"ruckig failed: {res}")
