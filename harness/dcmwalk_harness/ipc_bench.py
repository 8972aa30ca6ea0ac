"""Python pinger of the IPC benchmark (ipc/src/bin/ipc_bench.rs starts it): plays the plant,
sends SensorBlocks and times the round trip to the CommandBlock with the same seq.
Prints one line `RTT_NS <ns> <ns> ...` with the measured round trips."""
import argparse
import sys
import time

from . import ipc_types as T
from .lockstep import PlantLink


def ping(instance, wait, samples, warmup):
    link = PlantLink(instance, wait, 50e-6, node_name="dcmwalk-bench-pyping")
    try:
        s, c = T.SensorBlock(), T.CommandBlock()
        s.flags = T.SENSOR_FLAG_HELLO
        t0 = time.perf_counter()
        while True:
            link.send(s)
            if link.wait_one(c, 0.02) and c.flags & T.CMD_FLAG_HELLO:
                break
            if time.perf_counter() - t0 > 30:
                raise RuntimeError("echo did not answer the handshake")
        time.sleep(0.05)
        while link.take_one(c):
            pass
        s.flags = 0
        rts = []
        clock = time.perf_counter_ns
        for i in range(warmup + samples):
            s.seq = i + 1
            t = clock()
            link.send(s)
            while True:
                if not link.wait_one(c, 5.0):
                    raise RuntimeError(f"no answer to seq {s.seq}")
                if c.seq == s.seq:
                    break
            if i >= warmup:
                rts.append(clock() - t)
        s.flags = T.SENSOR_FLAG_SHUTDOWN
        link.send(s)
        return rts
    finally:
        link.close()


def echo(instance, wait, peer_timeout=10.0):
    """Python controller side (tests): answers every sensor seq with a zero-damping command."""
    from .lockstep import ControllerLink

    link = ControllerLink(instance, wait)
    try:
        s, c = T.SensorBlock(), T.CommandBlock()
        while True:
            if not link.wait_one(s, peer_timeout):
                return 3
            if s.flags & T.SENSOR_FLAG_SHUTDOWN:
                return 0
            c.seq = s.seq
            c.flags = T.CMD_FLAG_HELLO if s.flags & T.SENSOR_FLAG_HELLO else 0
            link.send(c)
    finally:
        link.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--instance", required=True)
    ap.add_argument("--echo", action="store_true", help="be the controller side instead of the pinger")
    ap.add_argument("--wait", choices=("listener", "spin", "hybrid"), default="listener")
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--warmup", type=int, default=1000)
    a = ap.parse_args(argv)
    if a.echo:
        return echo(a.instance, a.wait)
    rts = ping(a.instance, a.wait, a.samples, a.warmup)
    print("RTT_NS " + " ".join(map(str, rts)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
