"""Start the G1 bridge chain: the robot double (cyclonedds), `dcmwalk-g1bridge` (rustdds ↔
iceoryx2) and a controller (dcmwalkd free-running at the robot's period, or the tests' scripted
one). One command stands the G1 double through the bridge:

    python -m dcmwalk_harness.unitree.launch --engine pybullet --scenario stand --duration 8

`--duration` is the daemon's run (`--max-ticks` = duration × rate); then its shutdown flag ends
the bridge (damping first) and the double. Exit 0 when every process ended cleanly and the
robot stayed upright (tilt < 10°, base above 0.5 m) while the controller commanded it.

Everything stays on the loopback interface (Cyclone on `lo`, rustdds restricted to 127.0.0.1).
"""
import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from .. import robot as robot_description
from ..engine import ROTOR_INERTIA_ENGINES
from . import interface

ROOT = interface.ROOT
BRIDGE = os.path.join(ROOT, "target", "debug", "dcmwalk-g1bridge")
DAEMON = os.path.join(ROOT, "target", "release", "dcmwalkd")


def build_bridge():
    """target/debug/dcmwalk-g1bridge of the `test` profile with the `dds` feature."""
    subprocess.run(["cargo", "build", "--quiet", "--profile", "test", "--features", "dds", "--bin",
                    "dcmwalk-g1bridge"], cwd=ROOT, check=True, timeout=1800)
    return BRIDGE


def env():
    e = dict(os.environ)
    e["DCMWALK_PACKAGE_PATH"] = robot_description.example_robot_data_share()
    e["CYCLONEDDS_URI"] = interface.cyclone_loopback_xml()
    e["PYTHONPATH"] = os.path.join(ROOT, "harness") + (":" + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    return e


def _py(module, args, out):
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=ROOT, env=env(),
                            stdout=out, stderr=subprocess.STDOUT, text=True)


def start_double(args, out=subprocess.PIPE, ready_timeout_s=120.0):
    """The double, returned once it publishes (its `DOUBLE-READY` line: its log's t = 0)."""
    p = _py("dcmwalk_harness.unitree.double", args, out)
    if out is subprocess.PIPE:
        t0 = time.monotonic()
        while time.monotonic() - t0 < ready_timeout_s:
            line = p.stdout.readline()
            if not line or line.startswith("DOUBLE-READY"):
                break
        if p.poll() is not None:
            raise RuntimeError(f"the robot double exited ({p.returncode}): {p.stdout.read()}")
    return p


def start_fake_controller(args, out=subprocess.PIPE):
    return _py("dcmwalk_harness.unitree.fake_controller", args, out)


def start_bridge(args, bridge=BRIDGE, out=subprocess.PIPE):
    return subprocess.Popen([bridge, *args], cwd=ROOT, env=env(), stdout=out, stderr=subprocess.PIPE,
                            text=True)


def tagged(text, tag):
    """The JSON after `TAG ` on the last such line of `text`."""
    lines = [ln for ln in text.splitlines() if ln.startswith(tag + " ")]
    if not lines:
        raise AssertionError(f"no {tag} line in:\n{text}")
    return json.loads(lines[-1][len(tag) + 1:])


def daemon_config(cfg, path, engine="pybullet", wake="sample"):
    """The daemon's config for the bridge: free-running at the robot's period, woken by each
    state (`loop.wake`: "sample", the default here, or "period"; docs/g1-bridge.md "The tick
    period"); the joint armature feed-forward off unless the double's engine models the motors'
    rotor inertia (`engine.ROTOR_INERTIA_ENGINES`: the MuJoCo G1)."""
    period_us = round(1e6 / cfg["rate_hz"])
    with open(path, "w") as f:
        f.write(f"[loop]\nmode = \"free-running\"\nwake = \"{wake}\"\nperiod_us = {period_us}\n"
                f"sample_timeout_ms = 5000\n"
                f"[model]\nrobot = \"models/g1.toml\"\n")
        if engine not in ROTOR_INERTIA_ENGINES:
            f.write("[control.gains]\narmature_ff = false\n")
    return path


def lockstep_args(args):
    """The double's lockstep test mode (`double.py --lockstep`), when asked."""
    if getattr(args, "lockstep_delay", None) is None:
        return []
    return ["--lockstep", "--lockstep-delay", str(args.lockstep_delay)]


def telemetry_args(args):
    """dcmwalkd's per-tick telemetry file (`--telemetry`: CSV, or MCAP by its suffix)."""
    if not getattr(args, "telemetry", None):
        return []
    fmt = "mcap" if args.telemetry.endswith(".mcap") else "csv"
    return ["--telemetry", args.telemetry, "--telemetry-format", fmt]


def _wait(p, timeout):
    try:
        o, e = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        o, e = p.communicate()
    return p.returncode, o or "", e or ""


def _is_damping(c, kd):
    return all(k == kd for k in c["kd"]) and all(t == 0.0 for t in c["tau"])


def verdict(dlog, kd):
    """(stood?, text) over the controller's part of the run: from its first command to the
    bridge's final damping (the daemon's end: the damping commands that run to the end of the
    log; a single damping frame for one stale command mid-run does not end it)."""
    cmds = dlog["cmds"]
    ctl = [c["t"] for c in cmds if any(k > 0.0 for k in c["kp"]) or any(t != 0.0 for t in c["tau"])]
    if not ctl:
        return False, "no controller command reached the double"
    t_end = cmds[-1]["t"]
    for c in reversed(cmds):
        if c["t"] <= ctl[0] or not _is_damping(c, kd):
            break
        t_end = c["t"]
    truth = [t for t in dlog["truth"] if ctl[0] <= t["t_log"] <= t_end]
    if not truth:
        return False, "no truth sample in the controller's part"
    tilt = max(t["tilt_deg"] for t in truth)
    h = min(t["base_height_m"] for t in truth)
    sim = truth[-1]["t"] - truth[0]["t"]
    return tilt < 10.0 and h > 0.5, (f"controller {ctl[0]:.2f}-{t_end:.2f} s of the double's log "
                                     f"({sim:.2f} s simulated): max tilt {tilt:.1f} deg, min base "
                                     f"height {h:.3f} m")


def stand(args):
    """Runs the chain; prints each process's output and the verdict; 0 when it stood cleanly."""
    r = run_stand(args)
    for name, (rc, o, e) in r["outs"].items():
        print(f"--- {name}: exit {rc}\n{o[-1500:]}{e[-1500:]}")
    print(("RESULT stood: " if r["stood"] else "RESULT fell or did not run: ") + r["text"])
    return 0 if r["stood"] and all(rc == 0 for rc, _, _ in r["outs"].values()) else 1


def run_stand(args):
    """The chain of `stand`: {"outs": {name: (rc, stdout, stderr)}, "stood", "text", "dlog"}."""
    if args.safety:
        tmp_cfg = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False).name
        args.config = write_config(tmp_cfg, dict(kv.split("=", 1) for kv in args.safety), src=args.config)
    cfg = interface.load(args.config)
    bridge = BRIDGE if args.no_build else build_bridge()
    inst = f"g1double-{os.getpid()}"
    with tempfile.TemporaryDirectory(prefix="dcmwalk-g1-") as tmp:
        dcfg = daemon_config(cfg, os.path.join(tmp, "daemon.toml"), args.engine, args.wake)
        log = os.path.join(tmp, "double.json")
        dbl = start_double(["--config", args.config, "--engine", args.engine, "--duration",
                            str(4 * args.duration + 30), "--log", log, *lockstep_args(args)])
        br = start_bridge(["--config", args.config, "--instance", inst], bridge)
        ticks = round(args.duration * cfg["rate_hz"])
        walk = ["--walk", args.walk] if args.walk else ["--scenario", args.scenario]
        dm = subprocess.Popen([args.daemon, "--config", dcfg, "--instance", inst, *walk,
                               "--no-rt", "--max-ticks", str(ticks), *telemetry_args(args)], cwd=ROOT,
                              env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        outs = {"daemon": _wait(dm, 4 * args.duration + 60)}
        outs["bridge"] = _wait(br, 30)  # the daemon's shutdown flag ends it after its damping
        dbl.send_signal(signal.SIGTERM)
        outs["double"] = _wait(dbl, 30)
        with open(log) as f:
            dlog = json.load(f)
        if args.keep:
            shutil.copy(log, args.keep)
    ok, text = verdict(dlog, cfg["safety"]["damping_kd"])
    return {"outs": outs, "stood": ok, "text": text, "dlog": dlog}


def build_parser():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=interface.DEFAULT)
    ap.add_argument("--engine", choices=("rotor", "pybullet", "mujoco"), default="pybullet",
                    help="the double's physics: the rotor engine, pybullet's G1 or the MuJoCo plant's G1")
    ap.add_argument("--scenario", default="stand")
    ap.add_argument("--walk", default=None, help="a gait file for dcmwalkd (e.g. harness/gaits/g1_flat.toml)")
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--daemon", default=DAEMON)
    ap.add_argument("--no-build", action="store_true", help="use the bridge binary as built")
    ap.add_argument("--keep", default=None, help="copy the double's log (JSON) here")
    ap.add_argument("--wake", choices=("sample", "period"), default="sample",
                    help="what wakes dcmwalkd's free-running tick (loop.wake)")
    ap.add_argument("--lockstep-delay", type=int, default=None, metavar="N",
                    help="a test of the chain: the double waits for each command and applies it N "
                         "periods after its state (simulated time; double.py --lockstep)")
    ap.add_argument("--telemetry", default=None, help="dcmwalkd's per-tick telemetry (CSV; .mcap: MCAP)")
    ap.add_argument("--safety", action="append", default=[], metavar="KEY=VALUE",
                    help="override a [safety] value of the interface file (e.g. state_stale_ms=150 "
                         "on a loaded machine)")
    return ap


def main(argv=None):
    return stand(build_parser().parse_args(argv))



def write_config(path, safety=None, motors=None, src=interface.DEFAULT):
    """A copy of the interface file at `path` with `[safety]` values replaced and, optionally,
    another `[motors]` table; `robot` made absolute."""
    import re

    with open(src) as f:
        text = f.read()
    robot = os.path.join(os.path.dirname(src), interface.load(src)["robot"])
    text = re.sub(r'^robot = ".*"$', f'robot = "{robot}"', text, flags=re.M)
    for key, value in (safety or {}).items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
        if n != 1:
            raise KeyError(f"[safety] {key} not in {src}")
    if motors is not None:
        text = text[:text.index("[motors]")] + "[motors]\n" + "".join(
            f"{n} = {i}\n" for n, i in motors.items())
    with open(path, "w") as f:
        f.write(text)
    return path


if __name__ == "__main__":
    sys.exit(main())
