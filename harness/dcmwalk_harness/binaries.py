"""The project's binaries as the harness runs them: each built once, in one profile.

- The main job (harness/walk, harness/robustness, harness/steer) builds `dcmwalkd` and `dcmwalk`
  together in release, one cargo call (`build_release`); from then on this process and its
  children (through `$DCMWALK_TOOL`, `child_env`) run target/release/dcmwalk for `dcmwalk plan
  --json` and `dcmwalk robot --json`: no second profile is compiled.
- Without a release build in this process, `tool()` is `$DCMWALK_TOOL` when set, else
  target/debug/dcmwalk of the `test` profile (what `cargo test` builds; a no-op after it), built
  once per process; `test_daemon()` likewise for dcmwalkd (`$DCMWALK_DAEMON`).
"""
import os
import subprocess

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
RELEASE_DIR = os.path.join(ROOT, "target", "release")
TEST_DIR = os.path.join(ROOT, "target", "debug")
DAEMON = os.path.join(RELEASE_DIR, "dcmwalkd")
RELEASE_TOOL = os.path.join(RELEASE_DIR, "dcmwalk")
TOOL_ENV, DAEMON_ENV = "DCMWALK_TOOL", "DCMWALK_DAEMON"
BUILD_TIMEOUT_S = 1800

_BUILT = {}


def build_release(quiet=False):
    """`cargo build --release --bin dcmwalkd --bin dcmwalk` (one call; a no-op when up to date),
    then `dcmwalk` is the release one here and in the children. Returns the daemon's path."""
    out = subprocess.DEVNULL if quiet else None
    subprocess.run(["cargo", "build", "--release", "--bin", "dcmwalkd", "--bin", "dcmwalk"], cwd=ROOT,
                   check=True, stdout=out, stderr=out, timeout=BUILD_TIMEOUT_S)
    use_release_tool()
    return DAEMON


def use_release_tool():
    """target/release/dcmwalk from now on (this process and its children), built or not."""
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
    if "tool" in _BUILT:
        return _BUILT["tool"]
    env = os.environ.get(TOOL_ENV)
    if env:
        return env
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
