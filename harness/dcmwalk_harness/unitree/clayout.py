"""The C struct layout of Unitree's `unitree_hg` messages (what the CRC covers): every member
at its natural alignment, padding bytes zero, the struct padded to its largest alignment.
MotorCmd_ 28 B, LowCmd_ 1004 B, IMUState_ 56 B, MotorState_ 56 B, LowState_ 2092 B; the `crc`
word is the last 4 bytes. Built from the IDL types of `idl.py` with `struct` (independent of
the CDR serializer and of the Rust side).
"""
import struct

from . import crc as C

MOTOR_CMD = struct.Struct("<B3x5fI")
LOWCMD_HEAD = struct.Struct("<BB2x")
IMU = struct.Struct("<4f3f3f3fh2x")
MOTOR_STATE = struct.Struct("<B3x4f2hf2II4I")
LOWSTATE_HEAD = struct.Struct("<2IBB2xI")
LOWCMD_SIZE = 1004
LOWSTATE_SIZE = 2092


def lowcmd_bytes(m):
    out = bytearray(LOWCMD_HEAD.pack(m.mode_pr, m.mode_machine))
    for c in m.motor_cmd:
        out += MOTOR_CMD.pack(c.mode, c.q, c.dq, c.tau, c.kp, c.kd, c.reserve)
    out += struct.pack("<4II", *m.reserve, m.crc)
    assert len(out) == LOWCMD_SIZE, len(out)
    return bytes(out)


def lowstate_bytes(m):
    i = m.imu_state
    out = bytearray(LOWSTATE_HEAD.pack(*m.version, m.mode_pr, m.mode_machine, m.tick))
    out += IMU.pack(*i.quaternion, *i.gyroscope, *i.accelerometer, *i.rpy, i.temperature)
    for s in m.motor_state:
        out += MOTOR_STATE.pack(s.mode, s.q, s.dq, s.ddq, s.tau_est, *s.temperature, s.vol,
                                *s.sensor, s.motorstate, *s.reserve)
    out += bytes(m.wireless_remote) + struct.pack("<4II", *m.reserve, m.crc)
    assert len(out) == LOWSTATE_SIZE, len(out)
    return bytes(out)


def lowcmd_crc(m):
    """The CRC the message must carry (its own `crc` field is not covered)."""
    return C.crc32_le(lowcmd_bytes(m)[:-4])


def lowstate_crc(m):
    return C.crc32_le(lowstate_bytes(m)[:-4])
