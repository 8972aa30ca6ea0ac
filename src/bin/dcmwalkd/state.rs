//! The conversions from the plant's sensor block: to the controller's state with the
//! simulator's ground-truth base (`gt_*` fields; config `estimator = "ground_truth"`), and to the
//! estimator's [`Measurements`] (what a robot measures; `estimator = "kinematic_inertial"`).

use dcmwalk::estimate::Measurements;
use dcmwalk::rbd::RobotState;
use dcmwalk_ipc::SensorBlock;
use glam::{DQuat, DVec3};
use nalgebra::{SVector, Vector6};

/// `SensorBlock` → `RobotState` (ground-truth base, measured joints). The quaternion is
/// normalised; validity (finite values, unit norm, `n_joints`) is the supervisor's check, not
/// this one's. The first `NJ` joint values are read.
pub fn robot_state_from_sensor<const NJ: usize>(s: &SensorBlock) -> RobotState<NJ> {
    let q = s.gt_quat_base_w.xyzw;
    RobotState {
        r_base_w: DVec3::from_array(s.gt_r_base_w.v),
        quat_base_w: DQuat::from_xyzw(q[0], q[1], q[2], q[3]).normalize(),
        theta: SVector::from(s.q.head::<NJ>()),
        v_base_w: DVec3::from_array(s.gt_v_base_w.v),
        omega_base_w: DVec3::from_array(s.gt_omega_base_w.v),
        theta_dot: SVector::from(s.qd.head::<NJ>()),
    }
}

/// `SensorBlock` → estimator [`Measurements`]: encoders, IMU, foot wrenches (no `gt_*` field)
/// and the plan's stance feet. An `imu_quat_w` with a NaN/Inf component or all zero means the
/// IMU gives no attitude (`None`); any other value is passed on as is (the estimator checks its
/// norm).
pub fn measurements_from_sensor<const NJ: usize>(
    s: &SensorBlock,
    plan_stance_r: bool,
    plan_stance_l: bool,
) -> Measurements<NJ> {
    let q = s.imu_quat_w.xyzw;
    Measurements {
        t: s.t_sim,
        theta: SVector::from(s.q.head::<NJ>()),
        theta_dot: SVector::from(s.qd.head::<NJ>()),
        gyro_imu: DVec3::from_array(s.imu_omega_imu.v),
        acc_imu: DVec3::from_array(s.imu_acc_imu.v),
        quat_imu_w: if q == [0.0; 4] || !q.iter().all(|x| x.is_finite()) {
            None
        } else {
            Some(DQuat::from_xyzw(q[0], q[1], q[2], q[3]))
        },
        wrench_r_w: Vector6::from(s.wrench_r_sole_w.fm),
        wrench_l_w: Vector6::from(s.wrench_l_sole_w.fm),
        plan_stance_r,
        plan_stance_l,
        plan_sole_z_r_w: None,
        plan_sole_z_l_w: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurement_fields_land_where_the_block_says() {
        let mut s = SensorBlock {
            t_sim: 0.25,
            ..SensorBlock::default()
        };
        s.q.v[1] = 0.3;
        s.qd.v[2] = -0.4;
        s.imu_omega_imu.v = [0.1, 0.2, 0.3];
        s.imu_acc_imu.v = [0.0, 0.5, 9.8];
        s.wrench_r_sole_w.fm[2] = 30.0;
        s.wrench_l_sole_w.fm[5] = -1.0;
        s.gt_v_base_w.v = [7.0, 7.0, 7.0];
        s.imu_quat_w.xyzw = [0.0; 4];
        let m = measurements_from_sensor::<20>(&s, true, false);
        assert_eq!(m.t, 0.25);
        assert_eq!((m.theta[1], m.theta_dot[2]), (0.3, -0.4));
        assert_eq!(m.gyro_imu, DVec3::new(0.1, 0.2, 0.3));
        assert_eq!(m.acc_imu, DVec3::new(0.0, 0.5, 9.8));
        assert_eq!((m.wrench_r_w[2], m.wrench_l_w[5]), (30.0, -1.0));
        assert!(m.plan_stance_r && !m.plan_stance_l);
        assert_eq!(m.quat_imu_w, None);
        s.imu_quat_w.xyzw = [f64::NAN; 4];
        assert_eq!(
            measurements_from_sensor::<20>(&s, true, true).quat_imu_w,
            None
        );
        s.imu_quat_w.xyzw = [0.0, 0.0, 0.0, 1.0];
        let m = measurements_from_sensor::<29>(&s, true, true);
        assert_eq!(m.quat_imu_w, Some(DQuat::IDENTITY));
    }

    #[test]
    fn fields_land_where_the_conventions_say() {
        let mut s = SensorBlock::default();
        s.gt_r_base_w.v = [0.1, 0.2, 0.3];
        s.gt_quat_base_w.xyzw = [0.0, 0.0, 2.0f64.sqrt() / 2.0, 2.0f64.sqrt() / 2.0];
        s.gt_v_base_w.v = [1.0, 2.0, 3.0];
        s.gt_omega_base_w.v = [4.0, 5.0, 6.0];
        s.q.v[3] = 0.7;
        s.qd.v[19] = -0.2;
        s.q.v[28] = 0.9;
        let r = robot_state_from_sensor::<20>(&s);
        assert_eq!(r.r_base_w, DVec3::new(0.1, 0.2, 0.3));
        assert!((r.quat_base_w * DVec3::X - DVec3::Y).length() < 1e-12);
        assert_eq!(r.v_base_w, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(r.omega_base_w, DVec3::new(4.0, 5.0, 6.0));
        assert_eq!(r.theta[3], 0.7);
        assert_eq!(r.theta_dot[19], -0.2);
        // Another joint count reads its own head of the same vectors.
        let r = robot_state_from_sensor::<29>(&s);
        assert_eq!((r.theta[3], r.theta[28], r.theta_dot[19]), (0.7, 0.9, -0.2));
    }
}
