"""The double-support distribution rules side by side on the flat walk (not in CI: 5 walks).

Each rule is selected through a daemon TOML config (`[control] distribution`, `vrp_index`);
everything else is the paper's setting (Table 1 gains, ground-truth base, ideal sensors). Writes out/compare/rules.md (one table) and
out/compare/<rule>/ (summary.json, walk.mcap).

    PYTHONPATH=harness .venv/bin/python -m dcmwalk_harness.compare_rules

Columns: fell; min CoP margin and max friction usage of the commanded wrenches (f_n > 1 N);
the lifting foot's load at lift-off (f_z of the foot that lifts, at the last double-support
tick before lift-off: commanded, and measured from pybullet's contact points), max over the
lift-offs; DCM tracking max; tick compute time p50 / p99 / max (µs); allocations in ticks.
The QP rule is iterative and allocates in the tick: a comparison, not a real-time rule.
"""
import argparse
import json
import os
import sys

from . import walk as W

RULES = (
    ("VRP pseudo-inverse, desired VRP index (paper)", "vrp_desired", {"distribution": "vrp_lever", "vrp_index": "desired"}),
    ("VRP pseudo-inverse, reference VRP index", "vrp_reference", {"distribution": "vrp_lever", "vrp_index": "reference"}),
    ("uniform (0.5 / 0.5)", "uniform", {"distribution": "uniform"}),
    ("DCM generalized inverse (simple form)", "dcm_gi", {"distribution": "dcm_generalized_inverse"}),
    ("QP: min-norm, friction cones, CoP bounds (clarabel)", "qp", {"distribution": "qp"}),
)


def _f(v, scale=1.0, fmt="{:.1f}"):
    return "—" if v is None else fmt.format(v * scale)


def _fell(s):
    if not s["fell"]:
        return "no"
    out = f"**yes**, t = {_f(s.get('fell_at_s'), 1, '{:.2f}')} s"
    if s.get("first_fault_t_s") is not None:
        out += f" (daemon fault at {s['first_fault_t_s']:.3f} s: {s['first_fault']})"
    return out


def table(rows):
    head = ("| rule | fell | steps | min CoP margin [mm] | max friction usage | lifting-foot f_z at lift-off "
            "[N] cmd / meas | DCM err max [mm] | tick p50 / p99 / max [µs] | allocs in ticks |\n"
            "|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for label, s in rows:
        lines.append(
            f"| {label} | {_fell(s)} | {s['steps_completed']}/{s['steps_planned']} | "
            f"{_f(s['min_cop_margin_m'], 1e3)} | {_f(s['max_friction_usage'], 1, '{:.3f}')} | "
            f"{_f(s['max_liftoff_load_n'], 1, '{:.2f}')} / {_f(s.get('max_liftoff_load_measured_n'), 1, '{:.2f}')} | "
            f"{_f(s['max_dcm_tracking_error_m'], 1e3, '{:.2f}')} | "
            f"{_f(s['tick_us_p50'])} / {_f(s['tick_us_p99'])} / {_f(s['tick_us_max'], 1, '{:.0f}')} | "
            f"{s['allocations_in_ticks']} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(W.ROOT, "out", "compare"))
    ap.add_argument("--only", help="comma-separated rule keys (vrp_desired,vrp_reference,uniform,dcm_gi,qp)")
    a = ap.parse_args(argv)
    W.build_binaries()
    rows = []
    only = set(a.only.split(",")) if a.only else None
    for label, key, control in RULES:
        if only and key not in only:
            continue
        out = os.path.join(a.out, key)
        # The paper's setting: Table 1, ground-truth base, ideal sensors (the rules, not the sensors).
        s = W.walk("flat", out, control={**control, "preset": "paper"}, sensors="ideal",
                   extra_config={"estimator": "ground_truth"}, plots=False, progress=False, build=False)
        print(f"{key:14s} fell {s['fell']}  min CoP margin {_f(s['min_cop_margin_m'], 1e3)} mm  lift-off load "
              f"{_f(s['max_liftoff_load_n'], 1, '{:.2f}')} N", flush=True)
        rows.append((label, s))
    md = ("# Double-support distribution rules, flat walk (paper gains, lockstep pybullet)\n\n"
          "Written by `python -m dcmwalk_harness.compare_rules`; see docs/walking.md.\n\n" + table(rows))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "rules.md"), "w") as f:
        f.write(md)
    with open(os.path.join(a.out, "rules.json"), "w") as f:
        json.dump({key: s for (label, s), (_, key, _) in zip(rows, [r for r in RULES if not only or r[1] in only])},
                  f, indent=1, default=str)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
