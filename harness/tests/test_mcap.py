"""dcmwalkd's MCAP telemetry read back with the Python `mcap` reader: the daemon beside the scripted
fake plant (stand scenario, unique iceoryx2 instance), `telemetry.format = "mcap"`, stopped by
SIGTERM after the telemetry flush. Oracles: the daemon's SUMMARY (tick count, allocations), the
TelemetryBlocks the daemon published on iceoryx2 during the same run (the controller report
recorded another way), a CSV run against the same scripted plant (same columns, same values),
and the committed URDF."""
import ctypes
import math
import os
import signal
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dcmwalk_harness import ipc_types as T
from dcmwalk_harness.fake_plant import ROOT, Child, daemon_binary
from dcmwalk_harness.telemetry import read_mcap, read_mcap_messages, read_table

PY = sys.executable
EVERY_3D = 7
TOPICS = {"/tick": "dcmwalk.Tick", "/state": "dcmwalk.State", "/tf": "foxglove.FrameTransforms",
          "/scene/markers": "foxglove.SceneUpdate", "/scene/footsteps": "foxglove.SceneUpdate",
          "/scene/terrain": "foxglove.SceneUpdate", "/robot_description": "std_msgs/msg/String"}
# Timing-dependent columns (two runs differ): tick times and the stall accounting.
TIMING = ("compute_us", "wake_us", "misses", "gap_max_us")


def run_daemon(tmp_path, fmt, collect_blocks=False, ticks=400):
    """Daemon + fake plant for `ticks` ticks (max_ticks), telemetry in `fmt`. Returns (summary,
    file, {seq: TelemetryBlock} received live)."""
    inst = f"tmcap-{fmt}-{os.getpid()}"
    path = tmp_path / f"tel.{fmt}"
    cfg = tmp_path / f"d-{fmt}.toml"
    cfg.write_text(f'scenario = "stand"\nestimator = "ground_truth"\n[loop]\nsample_timeout_ms = 500\nconnect_timeout_ms = 20000\n'
                   f'max_ticks = {ticks}\n[telemetry]\nfile = "{path}"\nformat = "{fmt}"\nmcap_3d_every = {EVERY_3D}\n')
    d = Child([daemon_binary(), "--config", str(cfg), "--instance", inst, "--no-rt"], str(tmp_path), f"daemon-{fmt}")
    fp = Child([PY, "-m", "dcmwalk_harness.fake_plant", "--instance", inst, "--fault", "run", "--good-ticks", "0"],
               str(tmp_path), f"fake-{fmt}")
    blocks = {}
    try:
        if collect_blocks:
            from dcmwalk_harness.lockstep import _block_service, _iox

            iox = _iox()
            node = iox.NodeBuilder.new().name(iox.NodeName.new("test-mcap")).create(iox.ServiceType.Ipc)
            svc = _block_service(iox, node, T.service_names(inst)["telemetry"], T.TelemetryBlock)
            sub = svc.subscriber_builder().buffer_size(T.SUBSCRIBER_BUFFER).create()
            t0 = time.perf_counter()
            while d.proc.poll() is None and time.perf_counter() - t0 < 60:
                s = sub.receive()
                if s is None:
                    time.sleep(0.0002)
                    continue
                b = T.TelemetryBlock()
                ctypes.memmove(ctypes.addressof(b), s.payload_ptr, ctypes.sizeof(b))
                s.delete()
                blocks[b.seq] = b
            sub.delete()
            del svc, node
        assert d.wait(60) == 0, d.stderr()
        fp.wait(20)
        summ = d.json_line("SUMMARY")
        assert summ["exit"] == "max_ticks" and summ["ticks"] == ticks, summ
        return summ, path, blocks
    finally:
        fp.close()
        d.close()


@pytest.fixture(scope="module")
def mcap_run(tmp_path_factory):
    return run_daemon(tmp_path_factory.mktemp("mcap"), "mcap", collect_blocks=True)


def test_channels_schemas_and_one_message_per_tick(mcap_run):
    summ, path, _ = mcap_run
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        chans = {c.topic: (s.schemas[c.schema_id].name, c.message_encoding, s.schemas[c.schema_id].encoding)
                 for c in s.channels.values()}
        counts = {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}
        attachments = list(r.iter_attachments())
        metadata = {m.name: m.metadata for m in r.iter_metadata()}
    assert {t: v[0] for t, v in chans.items()} == TOPICS
    assert all(enc == "json" and senc == "jsonschema" for _, enc, senc in chans.values())
    n = summ["ticks"]
    assert summ["telemetry_rows"] == n and summ["telemetry_dropped"] == 0
    assert counts["/tick"] == n and counts["/state"] == n
    assert counts["/tf"] == counts["/scene/markers"] == math.ceil(n / EVERY_3D)
    # statics at t = 0 and then once per second of plant time (400 ticks at 1 ms: once)
    assert counts["/scene/terrain"] == counts["/robot_description"] == 1
    urdf = open(os.path.join(ROOT, "models", "hoap2.urdf")).read()
    assert [(a.name, a.media_type) for a in attachments] == [("hoap2.urdf", "application/xml")]
    assert attachments[0].data.decode() == urdf
    assert metadata["dcmwalk.writer"]["records"] == str(n)
    assert "Stand" in metadata["dcmwalk.run"]["walk"]
    # zero allocations in the tick: the writer runs on its own thread
    assert summ["allocations_in_ticks"] == 0
    msgs = read_mcap_messages(path, topics=["/robot_description"])
    assert msgs["/robot_description"][0]["data"] == urdf


def test_tick_values_equal_the_published_blocks(mcap_run):
    summ, path, blocks = mcap_run
    d = read_mcap(path)
    assert len(d) == summ["ticks"]
    np.testing.assert_array_equal(d["seq"], np.arange(1, summ["ticks"] + 1))
    by_seq = {int(s): i for i, s in enumerate(d["seq"])}
    assert len(blocks) > 20, "too few live blocks to compare"
    pairs = [("r_dcm_w", "dcm"), ("r_dcm_des_w", "dcm_des"), ("r_vrp_des_w", "vrp_des"), ("r_vrp_ref_w", "vrp_ref"),
             ("r_com_w", "com")]
    for seq, b in blocks.items():
        i = by_seq[seq]
        assert d["t"][i] == pytest.approx(b.t, abs=1e-6)
        assert d["status"][i] == b.status and d["support"][i] == b.support and d["mode"][i] == b.mode
        for f, c in pairs:
            got = [d[f"{c}_{a}"][i] for a in "xyz"]
            assert got == pytest.approx(list(getattr(b, f).v), rel=1e-9, abs=1e-12), (seq, c)
        for f, foot in (("wrench_r_sole_w", "r"), ("wrench_l_sole_w", "l")):
            got = [d[f"f{foot}_{k}"][i] for k in ("fx", "fy", "fz", "mx", "my", "mz")]
            assert got == pytest.approx(list(getattr(b, f).fm), rel=1e-6, abs=1e-9), (seq, f)
        for k in ("cop_margin_r", "cop_margin_l", "friction_r", "friction_l"):
            want = getattr(b, k)
            if math.isnan(want):
                assert math.isnan(d[k][i]), (seq, k)
            else:
                assert d[k][i] == pytest.approx(want, rel=1e-6, abs=1e-12), (seq, k)
        assert d["compute_us"][i] == pytest.approx(b.compute_ns / 1e3, abs=1e-3)
        assert d["base_residual"][i] == pytest.approx(np.linalg.norm(b.base_residual.fm), rel=1e-6, abs=1e-12)
        _assert_v5_fields_equal(d, i, b)


def _assert_v5_fields_equal(d, i, b):
    """The block's v5 fields (step adjustment, blind terrain, foot damping, joint limits,
    estimated contacts) equal their `/tick` columns."""
    same = {"adjust_reason": "adjust_reason", "touchdown": "touchdown", "adjust_gap_m": "adjust_gap",
            "plan_lag_s": "plan_lag_s", "foothold_dz_m": "foothold_dz", "swing_scale": "swing_scale",
            "limit_ratio": "limit_ratio", "limit_kind": "limit_kind", "accel_unmet_mask": "accel_unmet_mask",
            "torque_clamped_mask": "torque_clamped_mask", **{k: k for k in ("fd_roll_r", "fd_pitch_r", "fd_roll_l",
                                                                            "fd_pitch_l")}}
    for f, c in same.items():
        assert d[c][i] == pytest.approx(getattr(b, f), rel=1e-6, abs=1e-12), (b.seq, f)
    for f, c in (("limit_joint", "limit_joint"), ("swing_scale_joint", "swing_scale_joint")):
        want = getattr(b, f)
        assert (math.isnan(d[c][i]) if want == T.NO_JOINT else d[c][i] == want), (b.seq, f, d[c][i])
    assert b.contact_est == int(d["est_contact_r"][i]) | int(d["est_contact_l"][i]) << 1, b.seq


def test_tf_and_state_match(mcap_run):
    _, path, _ = mcap_run
    m = read_mcap_messages(path, topics=["/state", "/tf", "/scene/markers"])
    joints = [(j.find("parent").get("link"), j.find("child").get("link"))
              for j in ET.parse(os.path.join(ROOT, "models", "hoap2.urdf")).getroot().iter("joint")]
    tf0 = m["/tf"][0]["transforms"]
    assert [(t["parent_frame_id"], t["child_frame_id"]) for t in tf0] == [("world", "base_link")] + joints
    st = m["/state"][0]
    assert tf0[0]["translation"] == st["base"]["position"] and tf0[0]["rotation"] == st["base"]["orientation"]
    assert len(st["q"]) == T.NJ
    # every joint transform is rigid: unit quaternion
    for t in tf0:
        q = t["rotation"]
        assert math.isclose(sum(q[k] ** 2 for k in "xyzw"), 1.0, rel_tol=0, abs_tol=1e-9)
    spheres = m["/scene/markers"][0]["entities"][0]["spheres"]
    assert len(spheres) == 5


def test_same_table_as_the_csv_of_a_run_against_the_same_script(mcap_run, tmp_path):
    summ, path, _ = mcap_run
    summ_c, csv_path, _ = run_daemon(tmp_path, "csv")
    a, c = read_mcap(path), read_table(csv_path)
    assert a.dtype.names == c.dtype.names
    assert len(a) == len(c) == summ["ticks"] == summ_c["ticks"]
    for k in a.dtype.names:
        if k in TIMING:
            continue
        np.testing.assert_array_equal(a[k], c[k], err_msg=k)


def test_committed_layout_is_generated_and_names_recorded_fields(mcap_run):
    import json

    from dcmwalk_harness.telemetry import foxglove_layout

    with open(os.path.join(ROOT, "docs", "foxglove-layout.json")) as f:
        committed = json.load(f)
    assert committed == foxglove_layout(), "regenerate: python -m dcmwalk_harness.telemetry layout"
    _, path, _ = mcap_run
    cols = set(read_mcap(path).dtype.names)
    paths = [p["value"] for k, c in committed["configById"].items() if k.startswith("Plot!") for p in c["paths"]]
    assert len(paths) >= 20
    for p in paths:
        topic, _, field = p.partition(".")
        assert topic == "/tick" and field in cols, p
    three = committed["configById"]["3D!robot"]
    assert set(three["topics"]) <= set(TOPICS)
    assert three["layers"]["urdf"]["topic"] in TOPICS

    def panels(node):
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])

    assert sorted(panels(committed["layout"])) == sorted(committed["configById"])
