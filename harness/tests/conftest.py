"""Shared pytest set-up for harness/tests.

- Each binary is built once per session: `release_daemon` (target/release/dcmwalkd, fat LTO,
  for every walking test; harness/check builds it in one step before pytest and sets
  DCMWALK_RELEASE_BUILT=1), `dcmwalk_cli` (target/debug/dcmwalk of the `test` profile, the
  binary `cargo test` builds, so no second profile is compiled); that dcmwalk is $DCMWALK_TOOL
  for every process of the session (pytest_configure), unless it is set already.
- The C++ peers' oracle tests (fixture `peers_bin` of test_bench_peers.py) compile C++ for
  minutes: they run when harness/bench has built the peers (out/bench/peers-bin/) or with
  DCMWALK_PEERS_TESTS=1 (build here), and are skipped, with that reason, otherwise.
- `example_robot_data_share`: the package's share directory (G1's URDF); it is pinned in
  harness/requirements.txt, so a test that needs it fails without it, never skips.
"""
import os
import subprocess

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
PEERS_BIN = os.path.join(ROOT, "out", "bench", "peers-bin")
PEERS = ("pin_kernels", "pin_robots", "qp_wbc")


def _peers_built():
    return all(os.access(os.path.join(PEERS_BIN, b), os.X_OK) for b in PEERS)


def pytest_collection_modifyitems(config, items):
    if os.environ.get("DCMWALK_PEERS_TESTS") == "1" or _peers_built():
        return
    skip = pytest.mark.skip(reason="C++ peers not built: harness/bench builds them (out/bench/peers-bin/); "
                                   "DCMWALK_PEERS_TESTS=1 builds them inside pytest")
    for item in items:
        if "peers_bin" in getattr(item, "fixturenames", ()):
            item.add_marker(skip)


def pytest_configure(config):
    """Every harness process the tests start runs the `test` profile's dcmwalk (the robot facts,
    the plans): built once here (a no-op after `cargo test`), named in $DCMWALK_TOOL."""
    from dcmwalk_harness import binaries

    os.environ.setdefault(binaries.TOOL_ENV, binaries.tool())


@pytest.fixture(scope="session")
def release_daemon():
    """target/release/dcmwalkd, built once for the session (a no-op after harness/check's step)."""
    from dcmwalk_harness import walk as W

    if os.environ.get("DCMWALK_RELEASE_BUILT") != "1":
        W.build_daemon(quiet=True)
    assert os.access(W.DAEMON, os.X_OK), W.DAEMON
    return W.DAEMON


@pytest.fixture(scope="session")
def dcmwalk_cli():
    """target/debug/dcmwalk of the `test` profile (what `cargo test` builds), built once."""
    subprocess.run(["cargo", "build", "--quiet", "--profile", "test", "--bin", "dcmwalk"], cwd=ROOT,
                   check=True, timeout=900)
    path = os.path.join(ROOT, "target", "debug", "dcmwalk")
    assert os.access(path, os.X_OK), path
    return path


@pytest.fixture(scope="session")
def example_robot_data_share():
    """example-robot-data's share directory; the requesting test fails when it is missing."""
    from dcmwalk_harness import robot

    share = robot.example_robot_data_share()
    assert share is not None, "example-robot-data is not installed (pip install -r harness/requirements.txt)"
    return share
