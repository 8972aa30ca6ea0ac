//! Unitree's `unitree_hg` low-level messages of the G1 (`rt/lowcmd`, `rt/lowstate`), written
//! from Unitree's public IDL (`unitree_hg/msg/{LowCmd,MotorCmd,LowState,MotorState,IMUState}`):
//! the fields, types and order of the IDL, the DDS type names the robot and unitree_mujoco use.
//! Both byte layouts come from one [`Wire`] impl per type (`wire.rs`); the CRC covers the C
//! layout (`crc.rs`). Golden bytes: `tests/fixtures/g1bridge_msgs.json` (PyPI cyclonedds).
use crate::crc;
use crate::wire::{self, Layout, Reader, Wire, WireError, Writer};

/// Motor slots in `LowCmd_` / `LowState_` (a 29-dof G1 uses motors 0..=28).
pub const N_MOTORS: usize = 35;
/// DDS type name of `rt/lowcmd`.
pub const LOWCMD_TYPE: &str = "unitree_hg::msg::dds_::LowCmd_";
/// DDS type name of `rt/lowstate`.
pub const LOWSTATE_TYPE: &str = "unitree_hg::msg::dds_::LowState_";
/// C layout sizes (what the CRC covers, less the final `crc` word).
pub const LOWCMD_C_BYTES: usize = 1004;
pub const LOWSTATE_C_BYTES: usize = 2092;
/// XCDR1 body sizes (after the 4-byte encapsulation header).
pub const LOWCMD_CDR_BYTES: usize = 1000;
#[cfg(test)]
pub const LOWSTATE_CDR_BYTES: usize = 2088;

/// One motor's command: τ = `tau` + `kp`(`q` − q) + `kd`(`dq` − q̇) on the motor.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorCmd {
    /// 1 = enabled (FOC), 0 = off.
    pub mode: u8,
    pub q: f32,
    pub dq: f32,
    pub tau: f32,
    pub kp: f32,
    pub kd: f32,
    pub reserve: u32,
}

/// `rt/lowcmd`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowCmd {
    /// 0 = PR: the ankles and the waist as serial pitch/roll joints (the URDF's).
    pub mode_pr: u8,
    /// Copied from the robot's lowstate.
    pub mode_machine: u8,
    pub motor_cmd: [MotorCmd; N_MOTORS],
    pub reserve: [u32; 4],
    pub crc: u32,
}

/// The IMU of `rt/lowstate` (quaternion w, x, y, z).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuState {
    pub quaternion: [f32; 4],
    pub gyroscope: [f32; 3],
    pub accelerometer: [f32; 3],
    pub rpy: [f32; 3],
    pub temperature: i16,
}

/// One motor's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorState {
    pub mode: u8,
    pub q: f32,
    pub dq: f32,
    pub ddq: f32,
    pub tau_est: f32,
    pub temperature: [i16; 2],
    pub vol: f32,
    pub sensor: [u32; 2],
    pub motorstate: u32,
    pub reserve: [u32; 4],
}

/// `rt/lowstate`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowState {
    pub version: [u32; 2],
    pub mode_pr: u8,
    pub mode_machine: u8,
    pub tick: u32,
    pub imu_state: ImuState,
    pub motor_state: [MotorState; N_MOTORS],
    pub wireless_remote: [u8; 40],
    pub reserve: [u32; 4],
    pub crc: u32,
}

impl Default for LowCmd {
    fn default() -> Self {
        Self {
            mode_pr: 0,
            mode_machine: 0,
            motor_cmd: [MotorCmd::default(); N_MOTORS],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

impl Default for LowState {
    fn default() -> Self {
        Self {
            version: [0; 2],
            mode_pr: 0,
            mode_machine: 0,
            tick: 0,
            imu_state: ImuState::default(),
            motor_state: [MotorState::default(); N_MOTORS],
            wireless_remote: [0; 40],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

fn put_u32s(w: &mut Writer<'_>, v: &[u32]) {
    v.iter().for_each(|&x| w.u32(x));
}
fn put_f32s(w: &mut Writer<'_>, v: &[f32]) {
    v.iter().for_each(|&x| w.f32(x));
}
fn get_u32s<const N: usize>(r: &mut Reader<'_>) -> [u32; N] {
    std::array::from_fn(|_| r.u32())
}
fn get_f32s<const N: usize>(r: &mut Reader<'_>) -> [f32; N] {
    std::array::from_fn(|_| r.f32())
}

impl Wire for MotorCmd {
    const ALIGN: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        w.begin(Self::ALIGN);
        w.u8(self.mode);
        put_f32s(w, &[self.q, self.dq, self.tau, self.kp, self.kd]);
        w.u32(self.reserve);
        w.end(Self::ALIGN);
    }
    fn get(r: &mut Reader<'_>) -> Self {
        r.begin(Self::ALIGN);
        let mode = r.u8();
        let [q, dq, tau, kp, kd] = get_f32s(r);
        let reserve = r.u32();
        r.end(Self::ALIGN);
        Self {
            mode,
            q,
            dq,
            tau,
            kp,
            kd,
            reserve,
        }
    }
}

impl Wire for LowCmd {
    const ALIGN: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        w.begin(Self::ALIGN);
        w.u8(self.mode_pr);
        w.u8(self.mode_machine);
        self.motor_cmd.iter().for_each(|m| m.put(w));
        put_u32s(w, &self.reserve);
        w.u32(self.crc);
        w.end(Self::ALIGN);
    }
    fn get(r: &mut Reader<'_>) -> Self {
        r.begin(Self::ALIGN);
        let mode_pr = r.u8();
        let mode_machine = r.u8();
        let motor_cmd = std::array::from_fn(|_| MotorCmd::get(r));
        let reserve = get_u32s(r);
        let crc = r.u32();
        r.end(Self::ALIGN);
        Self {
            mode_pr,
            mode_machine,
            motor_cmd,
            reserve,
            crc,
        }
    }
}

impl Wire for ImuState {
    const ALIGN: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        w.begin(Self::ALIGN);
        put_f32s(w, &self.quaternion);
        put_f32s(w, &self.gyroscope);
        put_f32s(w, &self.accelerometer);
        put_f32s(w, &self.rpy);
        w.i16(self.temperature);
        w.end(Self::ALIGN);
    }
    fn get(r: &mut Reader<'_>) -> Self {
        r.begin(Self::ALIGN);
        let m = Self {
            quaternion: get_f32s(r),
            gyroscope: get_f32s(r),
            accelerometer: get_f32s(r),
            rpy: get_f32s(r),
            temperature: r.i16(),
        };
        r.end(Self::ALIGN);
        m
    }
}

impl Wire for MotorState {
    const ALIGN: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        w.begin(Self::ALIGN);
        w.u8(self.mode);
        put_f32s(w, &[self.q, self.dq, self.ddq, self.tau_est]);
        self.temperature.iter().for_each(|&t| w.i16(t));
        w.f32(self.vol);
        put_u32s(w, &self.sensor);
        w.u32(self.motorstate);
        put_u32s(w, &self.reserve);
        w.end(Self::ALIGN);
    }
    fn get(r: &mut Reader<'_>) -> Self {
        r.begin(Self::ALIGN);
        let mode = r.u8();
        let [q, dq, ddq, tau_est] = get_f32s(r);
        let m = Self {
            mode,
            q,
            dq,
            ddq,
            tau_est,
            temperature: [r.i16(), r.i16()],
            vol: r.f32(),
            sensor: get_u32s(r),
            motorstate: r.u32(),
            reserve: get_u32s(r),
        };
        r.end(Self::ALIGN);
        m
    }
}

impl Wire for LowState {
    const ALIGN: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        w.begin(Self::ALIGN);
        put_u32s(w, &self.version);
        w.u8(self.mode_pr);
        w.u8(self.mode_machine);
        w.u32(self.tick);
        self.imu_state.put(w);
        self.motor_state.iter().for_each(|m| m.put(w));
        self.wireless_remote.iter().for_each(|&b| w.u8(b));
        put_u32s(w, &self.reserve);
        w.u32(self.crc);
        w.end(Self::ALIGN);
    }
    fn get(r: &mut Reader<'_>) -> Self {
        r.begin(Self::ALIGN);
        let version = get_u32s(r);
        let mode_pr = r.u8();
        let mode_machine = r.u8();
        let tick = r.u32();
        let imu_state = ImuState::get(r);
        let motor_state = std::array::from_fn(|_| MotorState::get(r));
        let wireless_remote = std::array::from_fn(|_| r.u8());
        let reserve = get_u32s(r);
        let crc = r.u32();
        r.end(Self::ALIGN);
        Self {
            version,
            mode_pr,
            mode_machine,
            tick,
            imu_state,
            motor_state,
            wireless_remote,
            reserve,
            crc,
        }
    }
}

impl LowCmd {
    /// The CRC of this command (its own `crc` field not covered).
    pub fn compute_crc(&self) -> u32 {
        let mut c = [0u8; LOWCMD_C_BYTES];
        // The C layout fits its fixed buffer by construction (tested).
        let _ = wire::encode(self, &mut c, Layout::C);
        crc::crc32_le_words(&c[..LOWCMD_C_BYTES - 4])
    }

    /// Sets `crc` and writes the DDS payload (header + XCDR1 body) into `out`.
    pub fn seal_cdr(&mut self, out: &mut [u8; 4 + LOWCMD_CDR_BYTES]) -> Result<(), WireError> {
        self.crc = self.compute_crc();
        out[..4].copy_from_slice(&wire::CDR_LE_HEADER);
        wire::encode(self, &mut out[4..], Layout::Cdr).map(|_| ())
    }
}

impl LowState {
    /// The CRC this state must carry.
    pub fn compute_crc(&self) -> u32 {
        let mut c = [0u8; LOWSTATE_C_BYTES];
        let _ = wire::encode(self, &mut c, Layout::C);
        crc::crc32_le_words(&c[..LOWSTATE_C_BYTES - 4])
    }

    /// Parses a DDS payload (header + XCDR1 body); the CRC is checked by the caller.
    pub fn from_cdr(payload: &[u8]) -> Result<Self, WireError> {
        wire::decode(wire::cdr_body(payload)?, Layout::Cdr)
    }
}

#[cfg(test)]
impl LowState {
    /// Sets `crc` and returns the DDS payload (a robot's side, for the tests).
    pub fn sealed_cdr(&mut self) -> Vec<u8> {
        self.crc = self.compute_crc();
        let mut out = vec![0u8; 4 + LOWSTATE_CDR_BYTES];
        out[..4].copy_from_slice(&wire::CDR_LE_HEADER);
        wire::encode(self, &mut out[4..], Layout::Cdr).expect("fits");
        out
    }
}
