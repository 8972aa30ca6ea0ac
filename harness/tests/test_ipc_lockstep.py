"""Python side of the lockstep link over real shared memory (two processes)."""
import os
import subprocess
import sys
import time

import pytest

from dcmwalk_harness import ipc_types as T
from dcmwalk_harness.ipc_bench import ping
from dcmwalk_harness.lockstep import PlantLink

HARNESS = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))


def _echo(instance, wait):
    env = dict(os.environ, PYTHONPATH=HARNESS)
    return subprocess.Popen(
        [sys.executable, "-m", "dcmwalk_harness.ipc_bench", "--echo", "--instance", instance, "--wait", wait],
        env=env,
    )


@pytest.mark.parametrize("wait", ["listener", "hybrid", "spin"])
def test_python_pair_round_trips(wait):
    inst = f"pytest-rt-{os.getpid()}-{wait}"
    proc = _echo(inst, wait)
    try:
        rts = ping(inst, wait, samples=300, warmup=10)  # raises when a seq is not answered
        assert len(rts) == 300 and min(rts) > 0
        assert proc.wait(timeout=20) == 0  # the echo saw SENSOR_FLAG_SHUTDOWN
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_wait_is_bounded_without_peer():
    inst = f"pytest-alone-{os.getpid()}"
    link = PlantLink(inst, "listener")
    try:
        c = T.CommandBlock()
        t0 = time.perf_counter()
        assert link.wait_one(c, 0.2) is False
        assert time.perf_counter() - t0 < 5.0
    finally:
        link.close()


def test_dead_echo_is_detected():
    """The echo is killed mid-run: the next round trip times out instead of hanging."""
    inst = f"pytest-dead-{os.getpid()}"
    proc = _echo(inst, "listener")
    link = PlantLink(inst, "listener")
    try:
        s, c = T.SensorBlock(), T.CommandBlock()
        s.flags = T.SENSOR_FLAG_HELLO
        for _ in range(500):
            link.send(s)
            if link.wait_one(c, 0.02) and c.flags & T.CMD_FLAG_HELLO:
                break
        else:
            pytest.fail("no handshake")
        proc.kill()
        proc.wait()
        while link.take_one(c):
            pass
        s.flags, s.seq = 0, 1
        link.send(s)
        assert link.wait_one(c, 0.5) is False
    finally:
        link.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
