"""Walks per minute per core of the robustness matrix's case, per engine (docs/bench.md "Walks per
minute"): `python -m dcmwalk_harness.engines.mujoco_walkrate [--engine pybullet --engine mujoco]
[--walks 3]`. Each walk is what harness/robustness runs for a case (walk.walk: the release daemon
beside the plant in lockstep, flat, the robust preset on the estimator, realistic sensors, the
matrix's long waits); the figure is walks per CPU-minute of the walk's processes (plant and
daemon, from RUSAGE_CHILDREN), so a machine shared with other runs gives the per-core rate of an
idle one; the wall time is printed beside it.
"""
import argparse
import os
import resource
import sys
import tempfile
import time

from .. import robustness as R
from .. import walk as W


def _children_cpu_s():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def rate(engine, walks, scenario="flat"):
    """(walks per CPU-minute, CPU s per walk, wall s per walk, every walk passed) of `walks` walks."""
    cpu = wall = 0.0
    ok = True
    with tempfile.TemporaryDirectory(prefix="walkrate-") as tmp:
        for i in range(walks):
            c0, t0 = _children_cpu_s(), time.monotonic()
            s = W.walk(scenario, os.path.join(tmp, str(i)), plots=False, progress=False, build=False, engine=engine,
                       plant_args=list(R.PLANT_WAIT_ARGS), extra_config=R.estimator_config("kinematic_inertial"))
            cpu += _children_cpu_s() - c0
            wall += time.monotonic() - t0
            ok = ok and not s["fell"] and s["plan_finished"]
    return 60.0 * walks / cpu, cpu / walks, wall / walks, ok


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dcmwalk_harness.engines.mujoco_walkrate", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--engine", action="append", default=[], help="engine (repeatable; default pybullet, mujoco)")
    ap.add_argument("--walks", type=int, default=3, help="walks per engine")
    a = ap.parse_args(argv)
    for eng in a.engine or ["pybullet", "mujoco"]:
        per_min, cpu, wall, ok = rate(eng, a.walks)
        print(f"{eng}: {per_min:.1f} walks per CPU-minute (plant + daemon {cpu:.2f} CPU s per walk; "
              f"wall {wall:.1f} s per walk here), {'all passed' if ok else 'NOT all passed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
