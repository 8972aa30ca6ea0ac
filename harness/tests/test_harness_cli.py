"""The harness entry points as a user meets them, without walking: a refused gait is one line and a
nonzero exit (no traceback); the main job builds its two binaries in one release cargo call and
runs that `dcmwalk` from then on; `--engine` everywhere, an unknown engine refused."""
import os
import subprocess
import sys

import pytest

from dcmwalk_harness import binaries
from dcmwalk_harness import robustness as R
from dcmwalk_harness import steer
from dcmwalk_harness import walk as W
from dcmwalk_harness.engine import ENGINES, EngineError, EngineSetup, make_engine

PY = sys.executable
HARNESS = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))


def _walk_cli(tmp_path, tool, *args):
    env = dict(os.environ, PYTHONPATH=HARNESS, DCMWALK_TOOL=tool)
    return subprocess.run([PY, "-m", "dcmwalk_harness.walk", "--no-build", "--no-plots", "--out", str(tmp_path / "out"),
                           *args], env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("gait, field", [("[walk]\nt_ds = -0.1\n", "walk."), ("[walk]\nfootsteps = 3\n", "footsteps")])
def test_a_refused_gait_is_one_line_and_exit_2(tmp_path, dcmwalk_cli, gait, field):
    bad = tmp_path / "bad.toml"
    bad.write_text(gait)
    r = _walk_cli(tmp_path, dcmwalk_cli, "--walk", str(bad))
    assert r.returncode == W.EXIT_REFUSED, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("harness/walk: dcmwalk plan"), r.stderr
    assert field in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "out" / "plant.log").exists()  # nothing was started


def test_a_missing_walk_file_is_one_line_and_exit_2(tmp_path, dcmwalk_cli):
    r = _walk_cli(tmp_path, dcmwalk_cli, "--walk", str(tmp_path / "nope.toml"))
    assert r.returncode == W.EXIT_REFUSED and "nope.toml" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_the_main_job_builds_both_binaries_in_one_release_call(monkeypatch):
    """harness/walk's build: one `cargo build --release --no-default-features --features daemon,qp
    --bin dcmwalkd --bin dcmwalk` (the release feature set without the bridge's `dds`, which
    harness/check's release build shares); from then on `dcmwalk plan` / `dcmwalk robot` (here
    and in the children) run the release dcmwalk, so no test-profile build follows (issue 22
    item 9)."""
    calls = []
    monkeypatch.setattr(binaries.subprocess, "run", lambda argv, **kw: calls.append(argv))
    monkeypatch.setenv(binaries.TOOL_ENV, "")  # recorded, so the test's setting is undone after it
    monkeypatch.delenv(binaries.TOOL_ENV)
    monkeypatch.setattr(binaries, "_BUILT", {})
    assert W.build_binaries(quiet=True) == binaries.DAEMON
    assert calls == [["cargo", "build", "--release", "--no-default-features", "--features", "daemon,qp",
                      "--bin", "dcmwalkd", "--bin", "dcmwalk"]]
    assert binaries.tool() == binaries.RELEASE_TOOL and os.environ[binaries.TOOL_ENV] == binaries.RELEASE_TOOL
    assert binaries.child_env({})[binaries.TOOL_ENV] == binaries.RELEASE_TOOL
    assert len(calls) == 1  # tool() built nothing


def test_harness_check_builds_the_release_daemon_with_the_walks_features():
    """harness/check's background release build is the walk's feature set (so neither rebuilds
    the other's library): the command it runs, printed by binaries.py without the venv."""
    out = subprocess.run([sys.executable, os.path.join(binaries.ROOT, "harness", "dcmwalk_harness", "binaries.py"),
                          "release-command", "dcmwalkd"], capture_output=True, text=True, check=True).stdout
    assert out.split("\n")[:-1] == binaries.release_build_command("dcmwalkd")
    assert out.split("\n")[:6] == ["cargo", "build", "--release", "--no-default-features", "--features", "daemon,qp"]
    check = open(os.path.join(binaries.ROOT, "harness", "check")).read()
    assert "binaries.py release-command dcmwalkd" in check


def test_a_given_tool_wins(monkeypatch):
    monkeypatch.setenv(binaries.TOOL_ENV, "/opt/dcmwalk")
    monkeypatch.setattr(binaries, "_BUILT", {})
    binaries.use_release_tool()
    assert binaries.tool() == "/opt/dcmwalk"


def test_engine_flags_and_an_unknown_engine():
    assert "pybullet" in ENGINES and "pinocchio" in ENGINES
    assert W.build_parser().parse_args(["--engine", "pinocchio"]).engine == "pinocchio"
    assert W.build_parser().parse_args([]).engine == "pybullet"
    assert R.build_parser().parse_args(["--engine", "pybullet", "--engine", "pinocchio"]).engine == ["pybullet",
                                                                                                     "pinocchio"]
    a = steer.build_parser().parse_args(["--instance", "x", "run", "--engine", "pinocchio"])
    assert a.cmd == "run" and a.engine == "pinocchio" and a.walk == "stand"
    for parser, argv in ((W.build_parser(), ["--engine", "bullet"]), (R.build_parser(), ["--engine", "bullet"]),
                         (steer.build_parser(), ["run", "--engine", "bullet"])):
        with pytest.raises(SystemExit):
            parser.parse_args(argv)
    with pytest.raises(EngineError, match="unknown engine 'bullet'"):
        make_engine("bullet", EngineSetup(robot="x", facts=None))


def test_robustness_cases_per_engine():
    cases = R.make_cases("flat", {"friction": (0.6,)}, [("robust", {"preset": "robust"})], ["ground_truth"],
                         engines=("pybullet", "pinocchio"))
    assert [(c.axis, c.engine) for c in cases] == [("nominal", "pybullet"), ("nominal", "pinocchio"),
                                                   ("friction", "pybullet"), ("friction", "pinocchio")]
    assert cases[0].config == "robust/ground_truth/realistic" and cases[1].config == "pinocchio/robust/ground_truth/realistic"
    assert len({c.case_id for c in cases}) == 4
