"""Unitree's `unitree_hg` low-level messages (G1) as PyPI cyclonedds IDL types.

Written from Unitree's public IDL (`unitree_hg/msg/{LowCmd,LowState,MotorCmd,MotorState,
IMUState}.msg`): field names, types and order as there; the DDS type names are the ones the
robot and unitree_mujoco use (`unitree_hg::msg::dds_::LowCmd_`, ...). Plain (final) structs,
serialized as XCDR1 little-endian (encapsulation `00 01 00 00`). The Rust side is
src/bin/dcmwalk-g1bridge/msg.rs; `test_g1_bridge_golden.py` compares both byte for byte.
"""
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t

N_MOTORS = 35
"""Motor slots in LowCmd_/LowState_ (the 29-dof G1 uses 0..28)."""


@dataclass
class MotorCmd_(IdlStruct, typename="unitree_hg.msg.dds_.MotorCmd_"):
    mode: t.uint8
    q: t.float32
    dq: t.float32
    tau: t.float32
    kp: t.float32
    kd: t.float32
    reserve: t.uint32


@dataclass
class LowCmd_(IdlStruct, typename="unitree_hg.msg.dds_.LowCmd_"):
    mode_pr: t.uint8
    mode_machine: t.uint8
    motor_cmd: t.array[MotorCmd_, N_MOTORS]
    reserve: t.array[t.uint32, 4]
    crc: t.uint32


@dataclass
class IMUState_(IdlStruct, typename="unitree_hg.msg.dds_.IMUState_"):
    quaternion: t.array[t.float32, 4]
    gyroscope: t.array[t.float32, 3]
    accelerometer: t.array[t.float32, 3]
    rpy: t.array[t.float32, 3]
    temperature: t.int16


@dataclass
class MotorState_(IdlStruct, typename="unitree_hg.msg.dds_.MotorState_"):
    mode: t.uint8
    q: t.float32
    dq: t.float32
    ddq: t.float32
    tau_est: t.float32
    temperature: t.array[t.int16, 2]
    vol: t.float32
    sensor: t.array[t.uint32, 2]
    motorstate: t.uint32
    reserve: t.array[t.uint32, 4]


@dataclass
class LowState_(IdlStruct, typename="unitree_hg.msg.dds_.LowState_"):
    version: t.array[t.uint32, 2]
    mode_pr: t.uint8
    mode_machine: t.uint8
    tick: t.uint32
    imu_state: IMUState_
    motor_state: t.array[MotorState_, N_MOTORS]
    wireless_remote: t.array[t.uint8, 40]
    reserve: t.array[t.uint32, 4]
    crc: t.uint32


def zero_lowcmd():
    return LowCmd_(mode_pr=0, mode_machine=0,
                   motor_cmd=[MotorCmd_(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0) for _ in range(N_MOTORS)],
                   reserve=[0] * 4, crc=0)


def zero_lowstate():
    imu = IMUState_([1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3, [0.0] * 3, 0)
    ms = [MotorState_(0, 0.0, 0.0, 0.0, 0.0, [0, 0], 0.0, [0, 0], 0, [0] * 4) for _ in range(N_MOTORS)]
    return LowState_([0, 0], 0, 0, 0, imu, ms, [0] * 40, [0] * 4, 0)
