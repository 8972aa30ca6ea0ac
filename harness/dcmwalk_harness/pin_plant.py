"""An independent plant for the controller: the plant loop (plant_loop.py, the same as the
pybullet plant's) on the Pinocchio engine (engines/pinocchio_engine.py: the `pin` wheel's
rigid-body dynamics with rigid unilateral sole contacts on the ground z = 0), in lockstep with
`dcmwalkd` over iceoryx2 (ipc/README.md).

`python -m dcmwalk_harness.pin_plant --instance X --scenario stand|flat|stairs --duration S
[--log FILE.npz]` = `python -m dcmwalk_harness.plant --engine pinocchio` with this engine's
settings: placed in the crouch (`--init direct`), the ground plane only (stairs: the stairs
posture on flat ground), ideal sensors, no hold. Prints `SUMMARY {json}`; exit codes as the
plant's (outcome.py).
"""
import argparse
import sys

from . import plant


def plant_argv(args):
    """The plant's arguments of a pin_plant command line."""
    argv = ["--engine", "pinocchio", "--instance", args.instance,
            "--scenario", "stairs" if args.scenario == "stairs" else "flat", "--no-terrain", "--init", "direct",
            "--hold-after", "0", "--sensors", "ideal", "--duration", str(args.duration),
            "--handshake-timeout", str(args.handshake_timeout), "--peer-timeout", str(args.peer_timeout)]
    for flag, v in (("--urdf", args.urdf), ("--log", args.log), ("--robot", args.robot)):
        if v:
            argv += [flag, v]
    return argv


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instance", required=True)
    ap.add_argument("--scenario", choices=("stand", "flat", "stairs"), default="stand",
                    help="initial crouch (stairs: the stairs posture; the ground stays flat)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s")
    ap.add_argument("--robot", default=None, help="robot description (default HOAP-2's)")
    ap.add_argument("--urdf", default=None, help="default: the robot description's URDF")
    ap.add_argument("--log", default=None, help="write the per-tick log (npz)")
    ap.add_argument("--handshake-timeout", type=float, default=60.0)
    ap.add_argument("--peer-timeout", type=float, default=10.0)
    return plant.main(plant_argv(ap.parse_args(argv)))


if __name__ == "__main__":
    sys.exit(main())
