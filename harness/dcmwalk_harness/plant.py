"""Plant process: a physics engine stepped at 1 kHz in lockstep with a controller over iceoryx2
(protocol: ipc/README.md). `python -m dcmwalk_harness.plant --help`. The robot is HOAP-2 by
default, any robot description with `--robot models/<robot>.toml` (docs/robots.md); the engine
`--engine pybullet` (default; engine.ENGINES lists the others).

One loop for every engine (plant_loop.py: lockstep answers, hold, fall check, summary,
telemetry, pushes); the engine gives the physics step and the true state (engine.py: the
contract; engines/pybullet_engine.py its settings). Sensors (encoders, driver velocity, IMU,
attitude, F/T, latency: sensors.py, applied by the loop to the engine's truth) and plant-only
perturbations (masses, CoM offsets, joint friction, terrain friction, solver iterations):
harness/plant.toml, `--plant-config`, flags (docs/robustness.md). The gt_* fields of the sensor
block stay exact. The robot's facts (joint and feet order, gravity, crouch postures) come from
`dcmwalk robot --json` (robot.facts).

SUMMARY {json} on stdout at the end: counters, `end` (why it ended, outcome.py), `fall` (t_s,
while_holding, base_z_m, tilt_deg, or null), `controller_status`, `error` (for people).
Exit codes (outcome.EXIT): 0 done, or the controller shut down with a nominal last command;
1 an unexpected error; 2 bad arguments, plant config, robot model or engine setting; 3 the
controller stopped answering (dead or stalled) / link failure; 4 handshake timeout; 5 the robot
fell; 6 the controller shut down after a command with a fault status (e.g. 10: it found the
plant missing); 130 terminated by a signal.
"""
import argparse
import json
import sys
import traceback

import numpy as np

from . import ipc_types as T
from . import outcome as O
from . import robot as robot_description
from .engine import DEFAULT_ENGINE, DT, ENGINES, EngineError, EngineSetup, Perturbation, make_engine
from .terrain import UNPLANNED_HELP, parse_unplanned

NJ_MAX = T.NJ_MAX  # joints an IPC block carries
INIT_MODES = {"ruckig": "ruckig", "direct": "stand"}  # --init -> engine settle mode
HOLD_AFTER_S = 0.2  # --hold-after of an engine with a safe hold


def crouch_posture(names, scenario="flat", description=robot_description.DEFAULT):
    """Joint vector (rad, in the order of `names`) of the initial walking crouch for `scenario`
    (its posture of the robot description, default models/hoap2.toml, method.md §3), from the
    description's facts (robot.facts)."""
    f = robot_description.facts(description)
    by_name = dict(zip(f.joint_order, f.crouch(scenario)))
    missing = [n for n in names if n not in by_name]
    if missing:
        raise KeyError(f"{description}: no joints {missing}")
    return np.array([by_name[n] for n in names])


def plant_terrain(args):
    """Terrain boxes: none with --no-terrain, else the `--plan` JSON's, else the scenario preset's
    (`dcmwalk plan`)."""
    from .scenarios import WalkPlan, load_plan

    if args.no_terrain:
        return []
    if args.plan:
        with open(args.plan) as f:
            return WalkPlan.from_json(args.plan, json.load(f)).terrain
    return load_plan(args.scenario).terrain if args.scenario == "stairs" else []


def plant_config_from_args(args):
    """The plant config: harness/plant.toml, `--plant-config`, then the flags that were given."""
    from .sensors import load_config

    over = {}
    for flag, field in (("sensors", "sensors.mode"), ("sensor_noise_scale", "sensors.noise_scale"),
                        ("sensor_latency", "sensors.latency_ticks"), ("mass_scale", "perturbation.mass_scale"),
                        ("base_mass_scale", "perturbation.base_mass_scale"),
                        ("com_offset", "perturbation.com_offset_m"),
                        ("joint_damping", "perturbation.joint_viscous_damping"),
                        ("joint_coulomb", "perturbation.joint_coulomb_friction")):
        v = getattr(args, flag, None)
        if v is not None:
            over[field] = v
    return load_config(args.plant_config, over)


def _unplanned(spec):
    """argparse type of `--unplanned-terrain`: the spec, checked."""
    try:
        parse_unplanned(spec)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return spec


def parse_push(s):
    """'fx,fy,fz@px,py,pz:start:duration' (N, base-link frame point in m, s since hand-over)."""
    try:
        force, rest = s.split("@")
        point, start, dur = rest.split(":")
        f = [float(x) for x in force.split(",")]
        pt = [float(x) for x in point.split(",")]
        if len(f) != 3 or len(pt) != 3:
            raise ValueError
        return {"force_w": np.array(f), "point_b": np.array(pt), "start": float(start), "duration": float(dur)}
    except ValueError:
        raise argparse.ArgumentTypeError(f"push {s!r}: expected fx,fy,fz@px,py,pz:start:duration") from None


def _physics_args(ap):
    ap.add_argument("--engine", choices=sorted(ENGINES), default=DEFAULT_ENGINE,
                    help=f"physics engine (default {DEFAULT_ENGINE}; harness/dcmwalk_harness/engine.py)")
    ap.add_argument("--scenario", choices=("flat", "stairs"), default="flat",
                    help="initial crouch; terrain too unless --plan or --no-terrain is given")
    ap.add_argument("--plan", help="terrain from this `dcmwalk plan --json` file (default: the scenario's preset)")
    ap.add_argument("--no-terrain", action="store_true", help="the ground plane only, whatever the scenario")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds after the hand-over")
    ap.add_argument("--gui", action="store_true", help="the engine's viewer (pybullet GUI; off by default)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sensor noise and the CoM-offset directions")
    ap.add_argument("--log", help="per-tick log (.npz)")
    ap.add_argument("--summary", help="write the JSON summary to this file too (it always goes to stdout)")
    ap.add_argument("--friction", type=float, default=1.0, help="effective sole-terrain friction coefficient")
    ap.add_argument("--unplanned-terrain", type=_unplanned, help=UNPLANNED_HELP)
    ap.add_argument("--solver-iterations", type=int,
                    help="contact solver iterations (default: the engine's, pybullet 50)")
    ap.add_argument("--push", type=parse_push, action="append", default=[],
                    help="external force on the base: fx,fy,fz@px,py,pz:start:duration (world N, base-frame m, s); repeatable")
    ap.add_argument("--init", choices=tuple(INIT_MODES),
                    help="ruckig (default where the engine has it): zero posture -> crouch under the engine's "
                         "position servo, settle, hand over; direct: crouch set directly, soles on the ground, "
                         "zero velocity")
    ap.add_argument("--settle", type=float, default=0.5, help="ruckig: s held at the crouch before the hand-over")
    ap.add_argument("--robot", default=robot_description.DEFAULT,
                    help="robot description (models/<robot>.toml; default HOAP-2's, docs/robots.md)")
    ap.add_argument("--urdf", help="URDF to load instead of the description's (same joints)")
    ap.add_argument("--no-fall-stop", action="store_true", help="keep running after a fall (default: exit 5)")


def _link_args(ap):
    ap.add_argument("--run", choices=("lockstep", "free"), default="lockstep",
                    help="lockstep: step only after the answer; free: step at the deadline, a late answer is a miss")
    ap.add_argument("--deadline-us", type=float, default=1000.0, help="free-running: wait for the answer this long")
    ap.add_argument("--peer-timeout", type=float, default=2.0,
                    help="s without an answer before the plant declares the controller dead (exit 3)")
    ap.add_argument("--hold-after", type=float,
                    help=f"lockstep: s without the answer before the plant holds on its own (damping, then a "
                         f"position hold of the last posture) and waits for a controller's handshake; 0 = never "
                         f"(default {HOLD_AFTER_S:g}, 0 for an engine without a hold)")
    ap.add_argument("--hold-damping", type=float, default=0.02, help="hold: s of joint damping before the position hold")
    ap.add_argument("--hold-kd", type=float, default=0.05, help="hold: joint damping (N m s/rad; <= 0.05, facts.md)")
    ap.add_argument("--hold-settle", type=float, default=0.3,
                    help="hold: s of position hold before the plant offers its state to a new controller (hello)")
    ap.add_argument("--handshake-timeout", type=float, default=30.0, help="s to wait for the controller at start")
    ap.add_argument("--instance", default=T.DEFAULT_INSTANCE, help="service instance (dcmwalk/<instance>/...)")
    ap.add_argument("--wait", choices=("listener", "spin", "hybrid"), default="listener")
    ap.add_argument("--spin-budget-us", type=float, default=50.0, help="hybrid: busy-poll time before sleeping")
    ap.add_argument("--realtime", action="store_true",
                    help="no faster than real time (to steer by hand); default: each tick as soon as answered")


def _sensor_args(ap):
    # Sensors and plant-only perturbations: every setting in harness/plant.toml; the flags
    # override the main ones (default: the config's value).
    ap.add_argument("--plant-config", help="plant config TOML (fields of harness/plant.toml to override)")
    ap.add_argument("--sensors", choices=("realistic", "ideal"), help="ideal: exact values, no delay")
    ap.add_argument("--sensor-noise-scale", type=float, help="x every sensor noise/bias/offset/drift")
    ap.add_argument("--sensor-latency", type=int, help="sensor delay line, ticks (0...3)")
    ap.add_argument("--mass-scale", type=float, help="every link's mass and inertia x this")
    ap.add_argument("--base-mass-scale", type=float, help="the base link's mass and inertia x this")
    ap.add_argument("--com-offset", type=float, help="every link's CoM moved this far (m), seeded direction")
    ap.add_argument("--joint-damping", type=float, help="unmodelled joint viscous damping (N*m*s/rad)")
    ap.add_argument("--joint-coulomb", type=float, help="unmodelled joint Coulomb friction (N*m)")


def build_parser():
    ap = argparse.ArgumentParser(prog="python -m dcmwalk_harness.plant", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    _physics_args(ap)
    _link_args(ap)
    _sensor_args(ap)
    return ap


def loop_options(args):
    from .plant_loop import LoopOptions

    return LoopOptions(duration=args.duration, run=args.run, deadline_us=args.deadline_us,
                       peer_timeout=args.peer_timeout, hold_after=args.hold_after, hold_damping=args.hold_damping,
                       hold_kd=args.hold_kd, hold_settle=args.hold_settle, handshake_timeout=args.handshake_timeout,
                       fall_stop=not args.no_fall_stop, pushes=list(args.push), log=args.log,
                       realtime=args.realtime)


def _engine_defaults(args, engine):
    """--init and --hold-after when not given: ruckig where the engine has it (else its first
    settle mode), HOLD_AFTER_S where it can hold (else 0: never)."""
    if args.init is None:
        by_mode = {v: k for k, v in INIT_MODES.items()}
        args.init = "ruckig" if "ruckig" in engine.settle_modes else by_mode[engine.settle_modes[0]]
    if args.hold_after is None:
        args.hold_after = HOLD_AFTER_S if engine.can_hold else 0.0


def build_engine(args, pcfg):
    """The engine of the run, settled and released. Raises EngineError, DescriptionError,
    OSError or ValueError (a bad plan file) on bad input."""
    facts = robot_description.facts(args.robot)
    pert = Perturbation.from_config(pcfg["perturbation"], args.friction, args.solver_iterations, args.seed)
    setup = EngineSetup(robot=args.robot, facts=facts, urdf=args.urdf, terrain=tuple(plant_terrain(args)),
                        unplanned=args.unplanned_terrain, perturbation=pert, gui=args.gui)
    engine = make_engine(args.engine, setup)
    try:
        if engine.nj > NJ_MAX:
            raise EngineError(f"{engine.nj} joints, the IPC blocks carry at most {NJ_MAX}")
        _engine_defaults(args, engine)
        mode = INIT_MODES[args.init]
        if mode not in engine.settle_modes:
            raise EngineError(f"engine {args.engine}: --init {args.init} is not supported "
                              f"(settle modes: {', '.join(engine.settle_modes)})")
        if args.run == "lockstep" and args.hold_after > 0 and not engine.can_hold:
            raise EngineError(f"engine {args.engine} has no safe hold: give --hold-after 0")
        q0 = crouch_posture(engine.names, args.scenario, args.robot)
        settle_s = engine.settle(q0, args.settle, mode)
        engine.release()  # hand-over: from here on only the commanded torques act
    except BaseException:
        engine.close()
        raise
    return engine, facts, settle_s


def _handover_figures(summary, engine, settle_s, pcfg):
    t = engine.truth()
    ground_z = min(pos[2] for pos, _ in t.sole_poses)
    summary.update(plant_config=pcfg, settle_s=settle_s, base_z_handover=float(t.r_base_w[2] - ground_z),
                   mass=engine.mass)


def run_loop(args, engine, facts, pcfg, summary):
    """The handshake and the ticks; returns the exit code (the link closed)."""
    from .lockstep import PlantLink
    from .plant_loop import PlantLoop
    from .sensing import Sensing
    from .sensors import SensorModel

    link = PlantLink(args.instance, args.wait, args.spin_budget_us * 1e-6)
    try:
        sens = Sensing(SensorModel(pcfg, args.seed, engine.nj, DT), engine.vel_limit, facts.gravity_w())
        loop = PlantLoop(engine, link, sens, loop_options(args), summary)
        if not loop.handshake():
            return summary["exit"]
        print(f"plant: handshake done, instance {args.instance!r}, {args.run}, wait {args.wait}",
              file=sys.stderr, flush=True)
        return loop.run()
    except BaseException as e:
        _say_bye(link, summary)
        if isinstance(e, _link_terminated()):
            return O.end(summary, O.END_SIGNAL, f"terminated by a signal: {e}")
        raise
    finally:
        link.close()


def _link_terminated():
    from .lockstep import LinkTerminated

    return LinkTerminated


def _say_bye(link, summary):
    """Tells the controller we stop (so it stops cleanly too), best effort."""
    bye = T.SensorBlock()
    bye.seq, bye.flags = summary["ticks"] + 1, T.SENSOR_FLAG_SHUTDOWN
    try:
        link.send(bye)
    except Exception:
        pass


def run(args) -> int:
    from .sensors import ConfigError

    summary = O.new_summary(scenario=args.scenario, run=args.run, wait=args.wait, engine=args.engine)
    engine = None
    try:
        try:
            pcfg = plant_config_from_args(args)
            engine, facts, settle_s = build_engine(args, pcfg)
        except (ConfigError, EngineError, robot_description.DescriptionError, OSError, KeyError, ValueError) as e:
            return O.end(summary, O.END_SETUP, str(e).strip("'\""))
        _handover_figures(summary, engine, settle_s, pcfg)
        return run_loop(args, engine, facts, pcfg, summary)
    except Exception as e:  # a crash is still a summary, with its reason
        traceback.print_exc()
        return O.end(summary, O.END_ERROR, f"{type(e).__name__}: {e}")
    finally:
        if engine is not None:
            engine.close()
        report(summary, args.summary)


def report(summary, path=None):
    """SUMMARY {json} on stdout, the error on stderr, the JSON into `path` too."""
    line = json.dumps(summary)
    print("SUMMARY " + line, flush=True)
    if summary["error"]:
        print(f"plant: error: {summary['error']}", file=sys.stderr, flush=True)
    if path:
        with open(path, "w") as f:
            f.write(line + "\n")


def main(argv=None) -> int:
    from . import binaries

    args = build_parser().parse_args(argv)
    binaries.use_release_tool(build=True)  # started by hand: the release dcmwalk ($DCMWALK_TOOL wins)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
