"""State → command latency through the G1 bridge (harness/bench's row): the robot double (rotor
engine) publishes rt/lowstate at 500 Hz; `dcmwalk-g1bridge` (release) measures, per applied
command, lowstate received → lowcmd sent (its SUMMARY `latency_*`). Two controllers: the
scripted one answering each sample at once (the bridge and iceoryx2 round trip; rotor
engine), and dcmwalkd free-running at the robot's 2 ms period standing the pybullet G1 (what the
robot sees: + the daemon's period phase).
Writes a JSON list of rows; asserts nothing about time.

    python -m dcmwalk_harness.unitree.bench --seconds 5 --out out/bench/g1bridge.json
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

from . import interface, launch

RELEASE = os.path.join(launch.ROOT, "target", "release", "dcmwalk-g1bridge")


def one(bridge, daemon, controller, seconds, tmp, domain, wake="sample"):
    # Stale bounds relaxed as in the tests: on a loaded machine the shipped 10 / 20 ms latch
    # damping within a second and leave nothing to measure.
    cfg = launch.write_config(os.path.join(tmp, "g1_dds.toml"),
                              {"command_stale_ms": 100, "state_stale_ms": 150})
    inst = f"g1bench-{os.getpid()}-{controller}"
    # dcmwalkd's torques need the real G1 (pybullet); the echo's hold suits the rotor engine.
    engine = "rotor" if controller == "echo" else "pybullet"
    d = launch.start_double(["--config", cfg, "--engine", engine, "--domain", str(domain),
                             "--duration", str(seconds + 3)])
    if controller == "echo":
        c = launch.start_fake_controller(["--instance", inst, "--duration", str(seconds + 2)])
    else:
        dcfg = launch.daemon_config(interface.load(cfg), os.path.join(tmp, "daemon.toml"), wake=wake)
        c = subprocess.Popen([daemon, "--config", dcfg, "--instance", inst, "--scenario", "stand",
                              "--no-rt"], cwd=launch.ROOT, env=launch.env(), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    b = launch.start_bridge(["--config", cfg, "--domain", str(domain), "--instance", inst,
                             "--max-seconds", str(seconds)], bridge)
    out, err = b.communicate(timeout=seconds + 60)
    for p in (c, d):
        try:
            p.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
    s = launch.tagged(out, "SUMMARY")
    return {"controller": controller, "n": s["latency_n"], "p50_us": s["latency_p50_us"],
            "p99_us": s["latency_p99_us"], "max_us": s["latency_max_us"], "states_ok": s["states_ok"],
            "commands_applied": s["commands_applied"], "state_gap_max_ms": s["state_gap_max_ms"],
            "phase": s["phase"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--bridge", default=RELEASE)
    ap.add_argument("--daemon", default=launch.DAEMON)
    ap.add_argument("--controllers", default="echo,dcmwalkd")
    ap.add_argument("--wake", choices=("sample", "period"), default="sample",
                    help="what wakes dcmwalkd's free-running tick (loop.wake)")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="dcmwalk-g1bench-") as tmp:
        for k, ctl in enumerate(a.controllers.split(",")):
            rows.append(one(a.bridge, a.daemon, ctl, a.seconds, tmp, 150 + k, a.wake))
            print(json.dumps(rows[-1]), flush=True)
    with open(a.out, "w") as f:
        json.dump(rows, f, indent=1)
    return 0 if all(r["n"] > 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
