"""The ctypes mirror equals the golden layout ipc/layout.txt (the Rust side checks the same file)."""
import ctypes

from dcmwalk_harness import ipc_types as t


def test_blocks_match_golden_layout():
    golden = t.read_layout_file()
    for cls in (t.SensorBlock, t.CommandBlock, t.TelemetryBlock, t.StepCommandBlock):
        want = golden["blocks"][cls.__name__]
        got = t.ctypes_layout(cls)
        assert got["type_name"] == want["type_name"]
        assert got["size"] == want["size"]
        assert got["align"] == want["align"]
        assert got["fields"] == want["fields"]


def test_constants_and_services_match_golden_layout():
    golden = t.read_layout_file()
    for name, value in golden["consts"].items():
        assert getattr(t, name) == value, name
    names = t.service_names("{instance}")
    assert names == golden["services"]


def test_type_names_are_versioned():
    for cls in (t.SensorBlock, t.CommandBlock, t.TelemetryBlock, t.StepCommandBlock):
        assert cls.type_name().endswith(f"::v{t.LAYOUT_VERSION}")


def test_roundtrip_bytes():
    s = t.SensorBlock()
    s.seq = 123456789012
    s.q.v[19] = -1.5
    s.gt_omega_base_w.v[2] = 7.0
    raw = bytes(s)
    assert len(raw) == ctypes.sizeof(t.SensorBlock)
    back = t.SensorBlock.from_buffer_copy(raw)
    assert back.seq == 123456789012 and back.q.v[19] == -1.5 and back.gt_omega_base_w.v[2] == 7.0
    # last field ends the block: a dropped or reordered field would move this offset
    assert t.SensorBlock.gt_omega_base_w.offset + 24 == ctypes.sizeof(t.SensorBlock)
