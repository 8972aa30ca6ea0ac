"""Fast byte codecs of LowCmd_ / LowState_ for the robot double (500 Hz in Python): one flat
tuple of field values (IDL order) packed by `struct` into either the XCDR1 body (each
primitive aligned to its size from the body start, structs unpadded) or the C layout the CRC
covers (`clayout.py`: structs aligned and padded). cyclonedds's own serializer takes ~1 ms per
LowState_ here; this ~20 µs. `test_g1_bridge_golden.py` checks both against cyclonedds.
"""
import struct

from . import crc as C

HEADER = b"\x00\x01\x00\x00"  # XCDR1, little endian
_MS = "4f2hf2II4I"  # a MotorState_ after its mode byte (q dq ddq tau_est, temperature, vol, ...)
_MC = "5fI"  # a MotorCmd_ after its mode byte
# Motor 0 of LowState_ follows the IMU's int16 at body offset 68: mode at 70, one pad byte.
LOWSTATE_CDR = struct.Struct("<2IBB2xI13fh" + "Bx" + _MS + ("B3x" + _MS) * 34 + "40B4II")
LOWSTATE_C = struct.Struct("<2IBB2xI13fh2x" + ("B3x" + _MS) * 35 + "40B4II")
# Motor 0 of LowCmd_ follows the two mode bytes: mode at 2, one pad byte.
LOWCMD_CDR = struct.Struct("<BB" + "Bx" + _MC + ("B3x" + _MC) * 34 + "4II")
LOWCMD_C = struct.Struct("<BB2x" + ("B3x" + _MC) * 35 + "4II")
assert LOWSTATE_CDR.size == 2088 and LOWSTATE_C.size == 2092
assert LOWCMD_CDR.size == 1000 and LOWCMD_C.size == 1004

# Flat-tuple indices.
ST_TICK, ST_MODE_MACHINE, ST_IMU = 4, 3, 5  # imu: quaternion 4, gyro 3, acc 3, rpy 3, temp
ST_MOTOR0, ST_MOTOR_LEN = 19, 15  # per motor: mode q dq ddq tau_est t0 t1 vol s0 s1 ms r0..r3
CMD_MOTOR0, CMD_MOTOR_LEN = 2, 7  # per motor: mode q dq tau kp kd reserve


def lowstate_flat(m):
    """The flat tuple of an `idl.LowState_`."""
    i = m.imu_state
    out = [*m.version, m.mode_pr, m.mode_machine, m.tick, *i.quaternion, *i.gyroscope,
           *i.accelerometer, *i.rpy, i.temperature]
    for s in m.motor_state:
        out += [s.mode, s.q, s.dq, s.ddq, s.tau_est, *s.temperature, s.vol, *s.sensor, s.motorstate,
                *s.reserve]
    return out + [*m.wireless_remote, *m.reserve, m.crc]


def lowcmd_flat(m):
    out = [m.mode_pr, m.mode_machine]
    for c in m.motor_cmd:
        out += [c.mode, c.q, c.dq, c.tau, c.kp, c.kd, c.reserve]
    return out + [*m.reserve, m.crc]


def seal_lowstate(flat):
    """Sets the CRC (last value) from the C layout; returns the DDS payload (header + body)."""
    flat[-1] = C.crc32_le(LOWSTATE_C.pack(*flat)[:-4])
    return HEADER + LOWSTATE_CDR.pack(*flat)


def lowcmd_from_payload(payload):
    """(flat tuple, CRC right?) of a lowcmd payload; ValueError for a wrong header or size."""
    if payload[:2] != HEADER[:2] or len(payload) < 4 + LOWCMD_CDR.size:
        raise ValueError(f"lowcmd payload of {len(payload)} bytes, header {payload[:4].hex()}")
    flat = LOWCMD_CDR.unpack_from(payload, 4)
    ok = C.crc32_le(LOWCMD_C.pack(*flat)[:-4]) == flat[-1]
    return flat, ok


def lowcmd_payload(flat):
    """A lowcmd payload with its CRC set (a Python sender, for the tests)."""
    flat = list(flat)
    flat[-1] = C.crc32_le(LOWCMD_C.pack(*flat)[:-4])
    return HEADER + LOWCMD_CDR.pack(*flat)
