"""The committed URDF is what the fact tables give, and loads with the right mass in pybullet."""
import os
import subprocess
import sys

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
FACTS = os.path.join(ROOT, "..", "shared", "models", "hoap2")
URDF = os.path.join(ROOT, "models", "hoap2.urdf")


@pytest.mark.skipif(not os.path.isdir(FACTS), reason="fact tables (../shared) not beside the checkout")
def test_urdf_matches_fact_tables():
    gen = os.path.join(ROOT, "harness", "tools", "gen_urdf.py")
    r = subprocess.run([sys.executable, gen, "--facts", FACTS, "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_pybullet_total_mass():
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        b = p.loadURDF(URDF, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = p.getNumJoints(b, physicsClientId=cid)
        total = sum(p.getDynamicsInfo(b, i, physicsClientId=cid)[0] for i in range(-1, n))
        # 6.2432 kg from check.py; the four frame links add 4e-6 kg.
        assert abs(total - 6.2432) < 1e-3
        assert n == 24
    finally:
        p.disconnect(cid)
