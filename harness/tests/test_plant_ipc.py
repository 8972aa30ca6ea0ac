"""The plant process end to end against the Python echo controller (two processes, real
shared memory): lockstep answers every seq once; free-running counts misses; a missing
controller ends the handshake with exit 4."""
import json
import os
import subprocess
import sys

import pytest

HARNESS = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
ENV = dict(os.environ, PYTHONPATH=HARNESS)


def _run_plant(args, timeout=180):
    r = subprocess.run([sys.executable, "-m", "dcmwalk_harness.plant", *args], env=ENV, capture_output=True,
                       text=True, timeout=timeout)
    line = next(x for x in r.stdout.splitlines() if x.startswith("SUMMARY "))
    return r.returncode, json.loads(line[len("SUMMARY "):]), r.stderr


def _echo(instance):
    return subprocess.Popen([sys.executable, "-m", "dcmwalk_harness.ipc_bench", "--echo", "--instance", instance],
                            env=ENV)


@pytest.mark.parametrize("run", ["lockstep", "free"])
def test_plant_with_python_echo(run, tmp_path):
    inst = f"pytest-plant-{os.getpid()}-{run}"
    echo = _echo(inst)
    try:
        log = tmp_path / "log.npz"
        # zero-damping answers: the robot collapses, so keep running after the fall
        args = ["--instance", inst, "--duration", "0.3", "--init", "direct", "--no-fall-stop", "--run", run,
                "--log", str(log)]
        if run == "free":
            args += ["--deadline-us", "1"]
        code, s, err = _run_plant(args)
        assert code == 0, err
        assert s["ticks"] == 300
        assert s["duplicates"] == 0 and s["unexpected"] == 0
        if run == "lockstep":
            assert s["answered"] == 300 and s["misses"] == 0 and s["late"] == 0
        else:
            assert s["answered"] + s["misses"] == 300
        assert echo.wait(timeout=20) == 0  # the echo got SENSOR_FLAG_SHUTDOWN
        import numpy as np

        d = np.load(log)
        assert d["t"].shape == (300,) and d["q"].shape == (300, 20)
        assert d["t"][1] - d["t"][0] == pytest.approx(1e-3)
    finally:
        if echo.poll() is None:
            echo.kill()
            echo.wait()


def test_plant_handshake_timeout_without_controller():
    code, s, err = _run_plant(["--instance", f"pytest-nobody-{os.getpid()}", "--init", "direct",
                               "--handshake-timeout", "0.5"])
    assert code == 4
    assert "handshake" in s["error"]
