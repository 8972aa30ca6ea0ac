//! The golden byte test: the messages of `tests/fixtures/g1bridge_msgs.json` (written by PyPI
//! cyclonedds, an independent DDS implementation, with the C layout by Python's `struct` and
//! the CRC by the bitwise definition: `harness/dcmwalk_harness/unitree/golden.py`) encoded
//! here must give the same bytes and CRCs, and the bytes must decode to the same values.
use crate::msg::*;
use crate::wire::{self, Layout};
use serde_json::Value;

const FIXTURE: &str = include_str!("../../../tests/fixtures/g1bridge_msgs.json");

fn fixture() -> Value {
    serde_json::from_str(FIXTURE).expect("fixture parses")
}

fn hex(v: &Value) -> Vec<u8> {
    let s = v.as_str().expect("hex string");
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

fn f(v: &Value) -> f32 {
    v.as_f64().expect("number") as f32
}
fn u(v: &Value) -> u32 {
    v.as_u64().expect("unsigned") as u32
}
fn fs<const N: usize>(v: &Value) -> [f32; N] {
    std::array::from_fn(|i| f(&v[i]))
}
fn us<const N: usize>(v: &Value) -> [u32; N] {
    std::array::from_fn(|i| u(&v[i]))
}

fn lowcmd(v: &Value) -> LowCmd {
    LowCmd {
        mode_pr: u(&v["mode_pr"]) as u8,
        mode_machine: u(&v["mode_machine"]) as u8,
        motor_cmd: std::array::from_fn(|i| {
            let m = &v["motor_cmd"][i];
            MotorCmd {
                mode: u(&m["mode"]) as u8,
                q: f(&m["q"]),
                dq: f(&m["dq"]),
                tau: f(&m["tau"]),
                kp: f(&m["kp"]),
                kd: f(&m["kd"]),
                reserve: u(&m["reserve"]),
            }
        }),
        reserve: us(&v["reserve"]),
        crc: u(&v["crc"]),
    }
}

fn lowstate(v: &Value) -> LowState {
    let i = &v["imu_state"];
    LowState {
        version: us(&v["version"]),
        mode_pr: u(&v["mode_pr"]) as u8,
        mode_machine: u(&v["mode_machine"]) as u8,
        tick: u(&v["tick"]),
        imu_state: ImuState {
            quaternion: fs(&i["quaternion"]),
            gyroscope: fs(&i["gyroscope"]),
            accelerometer: fs(&i["accelerometer"]),
            rpy: fs(&i["rpy"]),
            temperature: i["temperature"].as_i64().expect("int") as i16,
        },
        motor_state: std::array::from_fn(|k| {
            let m = &v["motor_state"][k];
            MotorState {
                mode: u(&m["mode"]) as u8,
                q: f(&m["q"]),
                dq: f(&m["dq"]),
                ddq: f(&m["ddq"]),
                tau_est: f(&m["tau_est"]),
                temperature: std::array::from_fn(|j| {
                    m["temperature"][j].as_i64().expect("int") as i16
                }),
                vol: f(&m["vol"]),
                sensor: us(&m["sensor"]),
                motorstate: u(&m["motorstate"]),
                reserve: us(&m["reserve"]),
            }
        }),
        wireless_remote: std::array::from_fn(|k| u(&v["wireless_remote"][k]) as u8),
        reserve: us(&v["reserve"]),
        crc: u(&v["crc"]),
    }
}

#[test]
fn lowcmd_bytes_and_crc_match_cyclonedds() {
    let fx = fixture();
    let mut m = lowcmd(&fx["lowcmd"]);
    let crc = u(&fx["lowcmd_crc"]);
    assert_eq!(m.crc, crc);
    assert_eq!(m.compute_crc(), crc);
    let mut c = [0u8; LOWCMD_C_BYTES];
    assert_eq!(wire::encode(&m, &mut c, Layout::C), Ok(LOWCMD_C_BYTES));
    assert_eq!(c.to_vec(), hex(&fx["lowcmd_clayout_hex"]));
    m.crc = 0;
    let mut out = [0u8; 4 + LOWCMD_CDR_BYTES];
    m.seal_cdr(&mut out).unwrap();
    assert_eq!(m.crc, crc);
    assert_eq!(out.to_vec(), hex(&fx["lowcmd_cdr_hex"]));
    let back: LowCmd = wire::decode(&out[4..], Layout::Cdr).unwrap();
    assert_eq!(back, lowcmd(&fx["lowcmd"]));
}

#[test]
fn lowstate_bytes_and_crc_match_cyclonedds() {
    let fx = fixture();
    let want = lowstate(&fx["lowstate"]);
    let cdr = hex(&fx["lowstate_cdr_hex"]);
    assert_eq!(cdr.len(), 4 + LOWSTATE_CDR_BYTES);
    let m = LowState::from_cdr(&cdr).unwrap();
    assert_eq!(m, want);
    assert_eq!(m.compute_crc(), u(&fx["lowstate_crc"]));
    assert_eq!(m.crc, u(&fx["lowstate_crc"]));
    let mut c = [0u8; LOWSTATE_C_BYTES];
    assert_eq!(wire::encode(&m, &mut c, Layout::C), Ok(LOWSTATE_C_BYTES));
    assert_eq!(c.to_vec(), hex(&fx["lowstate_clayout_hex"]));
    let mut body = [0u8; LOWSTATE_CDR_BYTES];
    assert_eq!(
        wire::encode(&m, &mut body, Layout::Cdr),
        Ok(LOWSTATE_CDR_BYTES)
    );
    assert_eq!(body.to_vec(), cdr[4..].to_vec());
}

#[test]
fn bad_payloads_are_typed_errors() {
    let fx = fixture();
    let cdr = hex(&fx["lowstate_cdr_hex"]);
    assert_eq!(
        LowState::from_cdr(&cdr[..100]),
        Err(wire::WireError::Truncated {
            have: 96,
            need: LOWSTATE_CDR_BYTES
        })
    );
    let mut be = cdr.clone();
    be[1] = 0;
    assert_eq!(
        LowState::from_cdr(&be),
        Err(wire::WireError::Encapsulation { found: 0 })
    );
    let mut long = cdr.clone();
    long.extend([0, 0, 0, 0]);
    assert_eq!(
        LowState::from_cdr(&long),
        Err(wire::WireError::Trailing {
            have: LOWSTATE_CDR_BYTES + 4,
            extra: 4
        })
    );
    assert_eq!(
        LowState::from_cdr(&[0, 1]).map(|_| ()),
        Err(wire::WireError::Truncated { have: 2, need: 4 })
    );
    let mut small = [0u8; 10];
    assert!(matches!(
        wire::encode(&LowCmd::default(), &mut small, Layout::Cdr),
        Err(wire::WireError::Overflow { have: 10 })
    ));
}
