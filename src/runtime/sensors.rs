//! What the runtime reads and answers, in library types (not a transport's blocks): the
//! [`Sensors`] of one sample and the [`Command`] of one tick. A transport converts its own
//! blocks to and from these (the iceoryx2 blocks: `crate::bin_support::wire`). Also the conversions from
//! a sample to the controller's state with the simulator's ground-truth base (config
//! `estimator = "ground_truth"`), and to the estimator's [`Measurements`] (what a robot
//! measures; `estimator = "kinematic_inertial"`).

use crate::estimate::Measurements;
use crate::rbd::RobotState;
use glam::{DQuat, DVec3};
use nalgebra::{SVector, Vector6};

/// One sensor sample of an `NJ`-joint robot. Values are as the sender gave them: their
/// validity (finite, in range, the joint count) is the supervisor's check
/// ([`super::supervisor::check_sensors`]), not the type's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors<const NJ: usize> {
    /// Sample number: one more than the last answered (lockstep), or larger (free-running).
    pub seq: u64,
    /// Plant time of the sample (s).
    pub t_sim: f64,
    /// The joint count the sender reports (its robot): another than `NJ` is a fault.
    pub n_joints: u32,
    /// Joint positions (rad) and velocities (rad/s), the model's joint order.
    pub q: [f64; NJ],
    pub qd: [f64; NJ],
    /// IMU orientation, rotation IMU → world (`None`: the IMU gives no attitude). The IMU
    /// sits at the base-link origin, base axes.
    pub imu_quat_w: Option<DQuat>,
    /// IMU angular velocity (rad/s) and specific force `Rᵀ(a − g)` (m/s²), IMU axes.
    pub imu_omega_imu: DVec3,
    pub imu_acc_imu: DVec3,
    /// Contact wrenches `[f; m]`, world-aligned, about the right and left sole origins.
    pub wrench_r_sole_w: Vector6<f64>,
    pub wrench_l_sole_w: Vector6<f64>,
    /// The sender's contact flags: the foot touches with a positive normal force.
    pub contact_r: bool,
    pub contact_l: bool,
    /// Simulator ground truth of the base (read only with the ground-truth state source).
    pub gt: BaseTruth,
}

/// The simulator's base state: origin (m), orientation base → world (as sent, not
/// normalised), origin velocity (m/s) and angular velocity (rad/s), world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseTruth {
    pub r_base_w: DVec3,
    pub quat_base_w: DQuat,
    pub v_base_w: DVec3,
    pub omega_base_w: DVec3,
}

impl Default for BaseTruth {
    fn default() -> Self {
        Self {
            r_base_w: DVec3::ZERO,
            quat_base_w: DQuat::IDENTITY,
            v_base_w: DVec3::ZERO,
            omega_base_w: DVec3::ZERO,
        }
    }
}

impl<const NJ: usize> Default for Sensors<NJ> {
    /// Sample 0 at rest: zero joints, no attitude, unit base orientation, no contact.
    fn default() -> Self {
        Self {
            seq: 0,
            t_sim: 0.0,
            n_joints: NJ as u32,
            q: [0.0; NJ],
            qd: [0.0; NJ],
            imu_quat_w: None,
            imu_omega_imu: DVec3::ZERO,
            imu_acc_imu: DVec3::ZERO,
            wrench_r_sole_w: Vector6::zeros(),
            wrench_l_sole_w: Vector6::zeros(),
            contact_r: false,
            contact_l: false,
            gt: BaseTruth::default(),
        }
    }
}

/// What a command asks of the robot's joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandMode {
    /// Apply [`Command::tau`].
    Torque,
    /// The safe state: joint damping `−kd q̇` with [`Command::kd`] (zero: no torque).
    Damping,
}

/// The answer to one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command<const NJ: usize> {
    /// The sample's `seq` this answers.
    pub seq: u64,
    pub mode: CommandMode,
    /// 0 nominal, else the latched fault's code ([`super::Fault::code`]).
    pub status: u32,
    /// Joint torques (N·m; `Torque`).
    pub tau: [f64; NJ],
    /// Joint damping (N·m·s/rad; `Damping`).
    pub kd: [f64; NJ],
}

impl<const NJ: usize> Default for Command<NJ> {
    /// Zero torque.
    fn default() -> Self {
        Self {
            seq: 0,
            mode: CommandMode::Torque,
            status: 0,
            tau: [0.0; NJ],
            kd: [0.0; NJ],
        }
    }
}

impl<const NJ: usize> Sensors<NJ> {
    /// The controller's state with the ground-truth base and the measured joints. The
    /// quaternion is normalised.
    pub fn ground_truth_state(&self) -> RobotState<NJ> {
        RobotState {
            r_base_w: self.gt.r_base_w,
            quat_base_w: self.gt.quat_base_w.normalize(),
            theta: SVector::from(self.q),
            v_base_w: self.gt.v_base_w,
            omega_base_w: self.gt.omega_base_w,
            theta_dot: SVector::from(self.qd),
        }
    }

    /// The estimator's measurements: encoders, IMU, foot wrenches (no ground truth) and the
    /// plan's stance feet.
    pub fn measurements(&self, plan_stance_r: bool, plan_stance_l: bool) -> Measurements<NJ> {
        Measurements {
            t: self.t_sim,
            theta: SVector::from(self.q),
            theta_dot: SVector::from(self.qd),
            gyro_imu: self.imu_omega_imu,
            acc_imu: self.imu_acc_imu,
            quat_imu_w: self.imu_quat_w,
            wrench_r_w: self.wrench_r_sole_w,
            wrench_l_w: self.wrench_l_sole_w,
            plan_stance_r,
            plan_stance_l,
            plan_sole_z_r_w: None,
            plan_sole_z_l_w: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurement_fields_land_where_the_sample_says() {
        let mut s = Sensors::<20> {
            t_sim: 0.25,
            ..Sensors::default()
        };
        s.q[1] = 0.3;
        s.qd[2] = -0.4;
        s.imu_omega_imu = DVec3::new(0.1, 0.2, 0.3);
        s.imu_acc_imu = DVec3::new(0.0, 0.5, 9.8);
        s.wrench_r_sole_w[2] = 30.0;
        s.wrench_l_sole_w[5] = -1.0;
        s.gt.v_base_w = DVec3::splat(7.0);
        let m = s.measurements(true, false);
        assert_eq!(m.t, 0.25);
        assert_eq!((m.theta[1], m.theta_dot[2]), (0.3, -0.4));
        assert_eq!(m.gyro_imu, DVec3::new(0.1, 0.2, 0.3));
        assert_eq!(m.acc_imu, DVec3::new(0.0, 0.5, 9.8));
        assert_eq!((m.wrench_r_w[2], m.wrench_l_w[5]), (30.0, -1.0));
        assert!(m.plan_stance_r && !m.plan_stance_l);
        assert_eq!(m.quat_imu_w, None);
        s.imu_quat_w = Some(DQuat::IDENTITY);
        assert_eq!(s.measurements(true, true).quat_imu_w, Some(DQuat::IDENTITY));
    }

    #[test]
    fn ground_truth_fields_land_where_the_conventions_say() {
        let mut s = Sensors::<20>::default();
        s.gt.r_base_w = DVec3::new(0.1, 0.2, 0.3);
        // Twice a unit quaternion: the state's is normalised.
        s.gt.quat_base_w = DQuat::from_xyzw(0.0, 0.0, 2.0f64.sqrt(), 2.0f64.sqrt());
        s.gt.v_base_w = DVec3::new(1.0, 2.0, 3.0);
        s.gt.omega_base_w = DVec3::new(4.0, 5.0, 6.0);
        s.q[3] = 0.7;
        s.qd[19] = -0.2;
        let r = s.ground_truth_state();
        assert_eq!(r.r_base_w, DVec3::new(0.1, 0.2, 0.3));
        assert!((r.quat_base_w * DVec3::X - DVec3::Y).length() < 1e-12);
        assert!((r.quat_base_w.length() - 1.0).abs() < 1e-15);
        assert_eq!(r.v_base_w, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(r.omega_base_w, DVec3::new(4.0, 5.0, 6.0));
        assert_eq!((r.theta[3], r.theta_dot[19]), (0.7, -0.2));
    }
}
