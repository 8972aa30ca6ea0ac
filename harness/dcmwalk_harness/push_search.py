"""Largest survived lateral push on the flat walk, by bisection (not in CI: ~10 walks).

The push: a force along +y (or -y) at the base-link origin for `--duration` s, starting
`--offset` s into the single support of footstep `--step` (default: footstep 3, right stance,
2.05–2.45 s). A walk "survives" when the plant reports no fall and the plan finishes with every
footstep touched down. Bisection on the force between a survived and a fallen bracket until the
bracket is narrower than `--tol` N; the result (impulse in N·s = force × duration) goes to
out/flat/push_summary.json.

    PYTHONPATH=harness .venv/bin/python -m dcmwalk_harness.push_search [--direction -1]
"""
import argparse
import json
import os
import sys
import tempfile

from . import walk as W
from .scenarios import load_plan


def survived(force_y, start, duration, config=None, gains=None, keep=None):
    push = f"0,{force_y:.6g},0@0,0,0:{start:.6g}:{duration:.6g}"
    with tempfile.TemporaryDirectory() as tmp:
        s = W.walk("flat", keep or tmp, push=[push], config=config, gains=gains, plots=False,
                   progress=False, build=False)
    ok = (not s["fell"]) and s["plan_finished"] and s["steps_completed"] == s["steps_planned"]
    return ok, s


def search(direction=1.0, step=3, offset=0.1, duration=0.1, lo=0.0, hi=40.0, tol=0.25, config=None,
           gains=None, log=print):
    start, end, stance = load_plan("flat").single_support_windows()[step - 1]
    t0 = start + offset
    if t0 + duration > end:
        raise ValueError(f"push {t0:.3f}+{duration} s leaves the single support {start:.3f}–{end:.3f} s")
    runs = []

    def probe(f):
        ok, s = survived(direction * f, t0, duration, config, gains)
        runs.append({"force_n": f, "survived": ok, "max_tilt_deg": s["max_base_tilt_deg"],
                     "steps_completed": s["steps_completed"]})
        log(f"  push {direction * f:+7.3f} N × {duration} s at t = {t0:.3f} s: "
            f"{'survived' if ok else 'fell'} (steps {s['steps_completed']}/{s['steps_planned']})")
        return ok

    if not probe(lo):
        raise RuntimeError(f"the walk falls with a {lo} N push: nothing to search")
    while probe(hi):
        lo, hi = hi, 2 * hi
        if hi > 1e3:
            raise RuntimeError("survives 1 kN: check that the push is applied")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if probe(mid):
            lo = mid
        else:
            hi = mid
    return {"direction_y": direction, "stance": stance, "start_s": t0, "duration_s": duration,
            "largest_survived_force_n": lo, "smallest_fallen_force_n": hi,
            "largest_survived_impulse_ns": lo * duration, "tolerance_n": tol, "runs": runs}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--direction", type=float, default=1.0, choices=(1.0, -1.0), help="+1: push toward +y (left)")
    ap.add_argument("--step", type=int, default=3, help="footstep whose single support is pushed (1-based)")
    ap.add_argument("--offset", type=float, default=0.1, help="s after the single support starts")
    ap.add_argument("--duration", type=float, default=0.1, help="push duration (s)")
    ap.add_argument("--hi", type=float, default=40.0, help="first upper bracket (N)")
    ap.add_argument("--tol", type=float, default=0.25, help="bracket width to stop at (N)")
    ap.add_argument("--config", help="daemon TOML config")
    ap.add_argument("--gains", type=W.parse_gains, help="gain overrides, e.g. k_x=30")
    ap.add_argument("--out", default=os.path.join(W.ROOT, "out", "flat", "push_summary.json"))
    a = ap.parse_args(argv)
    W.build_binaries()
    r = search(a.direction, a.step, a.offset, a.duration, 0.0, a.hi, a.tol, a.config, a.gains)
    r["gains"] = a.gains
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(r, f, indent=1)
    print(f"largest survived lateral push: {r['largest_survived_force_n']:.2f} N × {a.duration} s = "
          f"{r['largest_survived_impulse_ns']:.3f} N·s (fell at {r['smallest_fallen_force_n']:.2f} N); "
          f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
