"""The G1 bridge's message bytes against PyPI cyclonedds (an independent DDS implementation):
the golden fixture regenerates unchanged (the Rust bridge's unit tests encode the same values
and compare with it: `cargo test --bin dcmwalk-g1bridge`), the fast codec of the robot double
gives cyclonedds's bytes, the CRC's fast form equals its bitwise definition and the CRC-32/MPEG-2
check value, and the sizes are Unitree's (LowCmd_ 1004 B, LowState_ 2092 B in C layout)."""
import random
import struct

import pytest

from dcmwalk_harness.unitree import clayout, crc as C, fastwire as F, golden, idl


def test_the_fixture_is_current():
    with open(golden.PATH) as f:
        assert f.read() == golden.text(), "python -m dcmwalk_harness.unitree.golden --write"


def test_crc_fast_equals_bitwise_and_the_mpeg2_check():
    rng = random.Random(7)
    for n in (4, 1000, 2088):
        b = bytes(rng.randrange(256) for _ in range(n))
        assert C.crc32_le(b) == C.crc32_words_bitwise(C.words_le(b))
    # CRC-32/MPEG-2 (same polynomial, init, no final XOR, MSB first) of "123456789" is
    # 0x0376E6E7; over whole words here: "12345678" read big-endian.
    msb_bytewise = 0xFFFFFFFF
    for byte in b"12345678":
        msb_bytewise ^= byte << 24
        for _ in range(8):
            msb_bytewise = ((msb_bytewise << 1) ^ C.POLY if msb_bytewise & 0x80000000
                            else msb_bytewise << 1) & 0xFFFFFFFF
    words = struct.unpack(">2I", b"12345678")
    assert C.crc32_words_bitwise(words) == msb_bytewise == 0x49E3C2FB
    with pytest.raises(ValueError, match="not a whole number"):
        C.crc32_le(b"abc")


def test_sizes_are_unitrees():
    assert len(clayout.lowcmd_bytes(idl.zero_lowcmd())) == 1004
    assert len(clayout.lowstate_bytes(idl.zero_lowstate())) == 2092
    assert len(idl.zero_lowcmd().serialize()) == 4 + F.LOWCMD_CDR.size
    assert len(idl.zero_lowstate().serialize()) == 4 + F.LOWSTATE_CDR.size


def _random_lowstate(rng):
    m = golden.pattern_lowstate()
    m.tick = rng.randrange(1 << 32)
    for s in m.motor_state:
        s.q, s.dq, s.tau_est = (rng.randrange(-1000, 1000) / 64 for _ in range(3))
        s.temperature = [rng.randrange(-100, 100), rng.randrange(-100, 100)]
    m.imu_state.temperature = rng.randrange(-300, 300)
    return m


def test_fast_codec_gives_cyclonedds_bytes():
    rng = random.Random(3)
    for _ in range(5):
        st = _random_lowstate(rng)
        flat = F.lowstate_flat(st)
        payload = F.seal_lowstate(flat)
        st.crc = clayout.lowstate_crc(st)
        assert payload == st.serialize()
        back = idl.LowState_.deserialize(payload)
        back.wireless_remote = list(back.wireless_remote)  # uint8 arrays come back as bytes
        assert back == st
    cmd = golden.pattern_lowcmd()
    payload = F.lowcmd_payload(F.lowcmd_flat(cmd))
    assert payload == cmd.serialize()
    flat, ok = F.lowcmd_from_payload(payload)
    assert ok and list(flat) == F.lowcmd_flat(cmd)
    bad = bytearray(payload)
    bad[50] ^= 4
    assert F.lowcmd_from_payload(bytes(bad))[1] is False
    with pytest.raises(ValueError, match="lowcmd payload"):
        F.lowcmd_from_payload(payload[:100])
