"""The project's binaries as the harness runs them: each built once, in one profile.

- `tool()`, the `dcmwalk` that `dcmwalk plan --json` and `dcmwalk robot --json` run:
  `$DCMWALK_TOOL` when set; else target/release/dcmwalk once the main job chose it; else
  target/debug/dcmwalk of the `test` profile (what `cargo test` builds; a no-op after it),
  built once per process.
- The main job (harness/walk, harness/robustness, harness/steer run) builds `dcmwalkd` and
  `dcmwalk` together in release, one cargo call (`build_release`), and chooses the release
  `dcmwalk` for this process and its children (`$DCMWALK_TOOL`, `child_env`): no binary is
  built twice, no second profile compiled.
- A plant started by hand (`python -m dcmwalk_harness.plant` without `$DCMWALK_TOOL`) runs the
  release `dcmwalk`, built if needed (`use_release_tool(build=True)`): the profile of the
  release daemon beside it, never a test-profile build. The tests set `$DCMWALK_TOOL` to the
  test profile's for their whole session (harness/tests/conftest.py).
- `test_daemon()`: `$DCMWALK_DAEMON`, else the `test` profile's dcmwalkd, built once.
- Every release build of the harness (the main job's, the tests', harness/check's:
  `release_build_command`) has the same feature set, `RELEASE_FEATURES`, so that none rebuilds
  another's: the package's default features without `dds`. The daemon and the tool do not use
  the G1 bridge's DDS transport, and rustdds with the 26 crates only it pulls in is a large share
  of a cold fat-LTO build (the bridge's own release build, harness/bench and docs/g1-bridge.md,
  passes `--features dds`).
"""
import sys
import os
import subprocess

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
RELEASE_DIR = os.path.join(ROOT, "target", "release")
TEST_DIR = os.path.join(ROOT, "target", "debug")
DAEMON = os.path.join(RELEASE_DIR, "dcmwalkd")
RELEASE_TOOL = os.path.join(RELEASE_DIR, "dcmwalk")
TOOL_ENV, DAEMON_ENV = "DCMWALK_TOOL", "DCMWALK_DAEMON"
BUILD_TIMEOUT_S = 1800
RELEASE_FEATURES = ("--no-default-features", "--features", "daemon,qp")

_BUILT = {}


def release_build_command(*bins):
    """The cargo command that builds `bins` in release with the harness's feature set."""
    return ["cargo", "build", "--release", *RELEASE_FEATURES] + [a for b in bins for a in ("--bin", b)]


def build_release(quiet=False):
    """`cargo build --release --bin dcmwalkd --bin dcmwalk` (one call; a no-op when up to date),
    then `dcmwalk` is the release one here and in the children. Returns the daemon's path."""
    out = subprocess.DEVNULL if quiet else None
    subprocess.run(release_build_command("dcmwalkd", "dcmwalk"), cwd=ROOT, check=True, stdout=out,
                   stderr=out, timeout=BUILD_TIMEOUT_S)
    use_release_tool()
    return DAEMON


def use_release_tool(build=False):
    """target/release/dcmwalk from now on, here and in the children (also Ray workers started
    from here), unless `$DCMWALK_TOOL` names one already; `build`: `cargo build --release --bin
    dcmwalk` first (a no-op when up to date)."""
    if os.environ.get(TOOL_ENV) or _BUILT.get("tool") == RELEASE_TOOL:
        return
    if build:
        print("building target/release/dcmwalk (the robot facts and plans; set $DCMWALK_TOOL to use "
              "another)", file=sys.stderr, flush=True)
        subprocess.run(release_build_command("dcmwalk") + ["--quiet"], cwd=ROOT, check=True,
                       timeout=BUILD_TIMEOUT_S)
    _BUILT["tool"] = RELEASE_TOOL
    os.environ[TOOL_ENV] = RELEASE_TOOL


def _test_profile(name, key):
    if key not in _BUILT:
        subprocess.run(["cargo", "build", "--quiet", "--profile", "test", "--bin", name], cwd=ROOT, check=True,
                       timeout=BUILD_TIMEOUT_S)
        _BUILT[key] = os.path.join(TEST_DIR, name)
    return _BUILT[key]


def tool():
    """Path of `dcmwalk` (see the module docstring)."""
    env = os.environ.get(TOOL_ENV)
    if env:
        return env
    if "tool" in _BUILT:
        return _BUILT["tool"]
    return _test_profile("dcmwalk", "tool")


def test_daemon():
    """Path of dcmwalkd for the tests: `$DCMWALK_DAEMON`, else target/debug/dcmwalkd of the
    `test` profile (opt-level 2, what `cargo test` builds), built once per process."""
    env = os.environ.get(DAEMON_ENV)
    if env:
        return env
    return _test_profile("dcmwalkd", "test_daemon")


def child_env(env=None):
    """`env` (default os.environ) with `$DCMWALK_TOOL` set to this process's `dcmwalk`, so a child
    harness process builds nothing."""
    out = dict(os.environ if env is None else env)
    out[TOOL_ENV] = tool()
    return out


if __name__ == "__main__":
    # `python3 harness/dcmwalk_harness/binaries.py release-command BIN...`: the command, one
    # argument per line (harness/check's release build; no import beyond the standard library).
    if len(sys.argv) < 3 or sys.argv[1] != "release-command":
        sys.exit("usage: binaries.py release-command BIN...")
    print("\n".join(release_build_command(*sys.argv[2:])))
