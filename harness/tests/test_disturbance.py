"""The disturbance matrix's pieces (issue 25): unplanned terrain in the plant (harness/dcmwalk_harness/
terrain.py `--unplanned-terrain`), checked by pybullet ray casts against the heights the spec
names; bad specs are errors naming the problem; the push cases' timing and impulse.
The walks themselves: harness/tests/test_robustness.py (CI walks) and `harness/robustness
--disturbance` (the matrix, docs/robustness.md).
"""
import math

import pybullet as pb
import pytest

from dcmwalk_harness import disturbance as D
from dcmwalk_harness.terrain import build_terrain, parse_unplanned


def ground_z(cid, x, y=0.0):
    """Height of the first surface hit by a ray straight down at (x, y)."""
    hit = pb.rayTest([x, y, 1.0], [x, y, -1.0], physicsClientId=cid)[0]
    assert hit[2] < 1.0, f"no ground at ({x}, {y})"  # hit fraction: a surface before the ray's end
    return hit[3][2]


@pytest.fixture
def cid():
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


@pytest.mark.parametrize("dz", [-0.02, -0.005, 0.01])
def test_a_step_is_where_the_spec_says(cid, dz):
    build_terrain(pb, cid, [], 1.0, f"step:0.259:{dz}")
    assert ground_z(cid, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert ground_z(cid, 0.25) == pytest.approx(0.0, abs=1e-9)
    assert ground_z(cid, 0.27) == pytest.approx(dz, abs=1e-9)
    assert ground_z(cid, 1.5, 0.3) == pytest.approx(dz, abs=1e-9)


def test_a_slope_rises_from_its_start(cid):
    build_terrain(pb, cid, [], 1.0, "slope:0.06:3")
    assert ground_z(cid, 0.0) == pytest.approx(0.0, abs=1e-9)
    for x in (0.1, 0.5, 1.0):
        assert ground_z(cid, x) == pytest.approx((x - 0.06) * math.tan(math.radians(3)), abs=1e-6)


def test_tiles_stay_within_their_amplitude_and_the_start_is_level(cid):
    build_terrain(pb, cid, [], 1.0, "tiles:0.06:0.005:1")
    assert ground_z(cid, 0.0, 0.039) == pytest.approx(0.0, abs=1e-9)
    zs = [ground_z(cid, 0.06 + 0.025 + 0.05 * i, -0.175 + 0.05 * j) for i in range(20) for j in range(8)]
    assert all(-0.005 - 1e-9 <= z <= 0.005 + 1e-9 for z in zs)
    assert max(zs) - min(zs) > 0.006  # not all level


@pytest.mark.parametrize("spec", ["step:1", "hill:0:1", "tiles:0:-1:3", "slope:0:45", "step:a:b"])
def test_bad_specs_name_the_problem(spec):
    with pytest.raises(ValueError, match="unplanned terrain"):
        parse_unplanned(spec)


def test_push_cases_put_the_impulse_in_the_phase():
    start, end, _ = D.load_plan("flat").single_support_windows()[2]
    c = D.push_case("left", "late_ss", 0.05, 3.0, None, "kinematic_inertial", 60.0)
    force, _, window = c.push[0].partition("@")
    t0, dur = (float(v) for v in window.split(":")[1:])
    assert [float(v) for v in force.split(",")] == [0.0, 60.0, 0.0]
    assert dur == 0.05 and t0 + dur == pytest.approx(end - 0.05, abs=1e-3)
    assert D.push_case("forward", "early_ss", 0.1, 2.0, None, "kinematic_inertial", 60.0).push[0].startswith("20,0,0@")
    assert D.push_window("ds", 0.1) == ("flat", end)
    assert D.push_window("standing", 0.1)[0] == "stand"
    assert start < D.push_window("early_ss", 0.1)[1] < end
    # Every push lies inside its walk: standing, the run lasts STAND_DURATION_S (the stand plan
    # has no length, so plan + 1 s ended at the push: every standing row once "survived" 6 N·s
    # it never felt); walking, the plan + 1 s.
    for phase in D.PHASES:
        c = D.push_case("forward", phase, 0.1, 2.0, None, "kinematic_inertial", 60.0)
        t0, dur = (float(v) for v in c.push[0].partition("@")[2].split(":")[1:])
        run_s = c.duration_s if c.duration_s is not None else D.load_plan(c.scenario).duration + 1.0
        assert t0 + dur + 1.0 <= run_s, (phase, t0, dur, run_s)
    assert D.push_case("left", "standing", 0.05, 1.0, None, "kinematic_inertial", 60.0).duration_s == D.STAND_DURATION_S


def test_cases_carry_their_label_and_the_default_engine():
    # The label was once passed where the Case's engine now is: every row crashed.
    from dcmwalk_harness import robustness as R

    t = D.terrain_case("step_down_10mm", "step:0.259:-0.010", None, "kinematic_inertial", 60.0)
    assert t.perturbation == "step_down_10mm" and t.engine == R.DEFAULT_ENGINE
    assert t.plant_args[-2:] == ["--unplanned-terrain", "step:0.259:-0.010"]
    assert t.gains == {} and t.preset == "default"
    p = D.push_case("left", "ds", 0.1, 2.0, "paper", "kinematic_inertial", 60.0)
    assert p.engine == R.DEFAULT_ENGINE and p.gains == {"preset": "paper"}
    g = D.terrain_case("tiles_3mm", "tiles:0.06:0.003:1", R.parse_preset("robust:descent=false"),
                       "kinematic_inertial", 60.0)
    assert g.gains == {"preset": "robust", "descent": False} and g.preset == "robust:descent=false"


@pytest.mark.usefixtures("example_robot_data_share")
def test_another_robots_pushes_are_in_its_walk_and_scaled_to_its_size():
    """`--robot models/g1.toml`: the push windows from G1's flat walk (harness/gaits/g1_flat.toml,
    10 s at rest first), the scan's impulses scaled by M sqrt(g z̄) (HOAP-2: 1), the case walked
    with the description and named after it."""
    import math
    import os

    from dcmwalk_harness import robot as RD

    g1 = os.path.join(D.R.ROOT, "models", "g1.toml")
    assert D.impulse_scale() == 1.0
    m, z = RD.facts(g1).total_mass_kg, RD.facts(g1).raw["derived"]["crouch"]["flat"]["z_bar_m"]
    assert 25.0 < m < 45.0 and 0.5 < z < 0.75, (m, z)
    assert D.impulse_scale(g1) == pytest.approx(m * math.sqrt(z) / (6.2432 * math.sqrt(0.24006)), rel=1e-3)
    start, end, _ = D.load_plan(os.path.join(D.R.ROOT, "harness", "gaits", "g1_flat.toml"),
                                robot=g1).single_support_windows()[2]
    assert start > 10.0
    c = D.push_case("forward", "early_ss", 0.1, 30.0, None, "kinematic_inertial", 60.0, robot=g1)
    assert c.robot == g1 and c.scenario == "flat" and c.case_id.startswith("g1-")
    t0 = float(c.push[0].partition("@")[2].split(":")[1])
    assert start < t0 < end and c.push[0].startswith("300,0,0@")
