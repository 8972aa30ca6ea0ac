//! Safety checks of the tick (no I/O, no allocation): bad sensor input, a broken sequence, joint
//! limits, a fallen robot, a failed controller stage. A fault latches the safe state
//! ([`super::safe::Safe`]): the runtime commands joint damping for a while, then zero torque;
//! the host says why (the daemon from a non-RT thread). The field names of the messages are the
//! sample's as a transport spells them (`gt_quat_base_w`, the wire's; docs/daemon.md "Faults").

use super::sensors::Sensors;
use crate::control::StageError;
use crate::estimate::EstimateError;
use glam::DQuat;

pub use crate::safety::SafetyConfig;

/// Why the tick is not nominal. `code()` goes into `CommandBlock::status`.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Fault {
    #[error("sensor field `{field}` is NaN or infinite")]
    NonFinite { field: &'static str },
    #[error("sensor field `{field}` out of range ({value})")]
    OutOfRange { field: &'static str, value: f64 },
    #[error("sensor field `n_joints` = {got}: the model has {expected} joints")]
    JointCount { got: u32, expected: u32 },
    #[error("sensor seq {got} repeats or goes back (last answered {last})")]
    StaleSeq { got: u64, last: u64 },
    #[error("sensor seq {got} skips ticks (expected {expected})")]
    SeqGap { got: u64, expected: u64 },
    #[error("joint {joint} at {q:.3} rad is beyond its limit [{lower:.3}, {upper:.3}]")]
    JointLimit {
        joint: usize,
        q: f64,
        lower: f64,
        upper: f64,
    },
    #[error("robot fallen: base tilt {tilt_deg:.1} deg")]
    Tilted { tilt_deg: f64 },
    #[error("robot fallen: CoM {drop_m:.3} m below the desired DCM height")]
    ComDropped { drop_m: f64 },
    #[error("controller stage failed: {0}")]
    Controller(StageError),
    #[error("no sensor sample within the timeout: plant missing")]
    PlantMissing,
    #[error("state estimator: {0}")]
    Estimator(EstimateError),
}

impl Fault {
    /// Status code for the command block (0 = nominal).
    pub fn code(&self) -> u32 {
        match self {
            Fault::NonFinite { .. } => 1,
            Fault::OutOfRange { .. } => 2,
            Fault::JointCount { .. } => 3,
            Fault::StaleSeq { .. } => 4,
            Fault::SeqGap { .. } => 5,
            Fault::JointLimit { .. } => 6,
            Fault::Tilted { .. } => 7,
            Fault::ComDropped { .. } => 8,
            Fault::Controller(_) => 9,
            Fault::PlantMissing => 10,
            Fault::Estimator(_) => 11,
        }
    }
}

fn finite(field: &'static str, v: &[f64]) -> Result<(), Fault> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Fault::NonFinite { field })
    }
}

/// Where the base state comes from: which sensor fields [`check_sensors`] checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseSource {
    /// The simulator's `gt_*` fields (checked, and the tilt taken from `gt_quat_base_w`).
    GroundTruth,
    /// The estimator: the IMU rate, accelerometer and foot-wrench fields are checked instead
    /// (`imu_quat_w` may be NaN: no attitude given), no `gt_*` field is read; the tilt check is
    /// [`check_tilt`] on the estimate.
    Measured,
}

/// Fallen: base tilt (angle between base z and world z) beyond `max_tilt_deg`.
pub fn check_tilt(quat_base_w: DQuat, cfg: &SafetyConfig) -> Result<(), Fault> {
    let tilt_deg = crate::geom::tilt(quat_base_w).to_degrees();
    if tilt_deg > cfg.max_tilt_deg {
        Err(Fault::Tilted { tilt_deg })
    } else {
        Ok(())
    }
}

/// Checks a sensor sample before the tick uses it: every field the controller reads is finite,
/// the base quaternion is unit (±1e-3), joint speeds plausible, joint positions within their
/// limits (+ margin), `seq` = `last_seq + 1` (`last_seq = None` before the first tick; with
/// `allow_gaps`, as in free-running mode, only a repeated or older `seq` is a fault), `n_joints`
/// = the model's `NJ`. `base` chooses the base fields checked ([`BaseSource`]).
pub fn check_sensors<const NJ: usize>(
    s: &Sensors<NJ>,
    last_seq: Option<u64>,
    allow_gaps: bool,
    lower: &[f64; NJ],
    upper: &[f64; NJ],
    cfg: &SafetyConfig,
    base: BaseSource,
) -> Result<(), Fault> {
    if let Some(last) = last_seq {
        if s.seq <= last {
            return Err(Fault::StaleSeq { got: s.seq, last });
        }
        if s.seq != last + 1 && !allow_gaps {
            return Err(Fault::SeqGap {
                got: s.seq,
                expected: last + 1,
            });
        }
    }
    if s.n_joints as usize != NJ {
        return Err(Fault::JointCount {
            got: s.n_joints,
            expected: NJ as u32,
        });
    }
    finite("t_sim", &[s.t_sim])?;
    finite("q", &s.q)?;
    finite("qd", &s.qd)?;
    check_base_fields(s, base)?;
    check_joints(s, lower, upper, cfg)?;
    if base == BaseSource::Measured {
        return Ok(());
    }
    // Fallen: base tilt from the quaternion (z axis of the base in world).
    check_tilt(s.gt.quat_base_w, cfg)
}

/// The base fields `base` reads are finite (the ground truth's quaternion also unit within
/// 1e-3; a measured base's attitude the estimator checks).
fn check_base_fields<const NJ: usize>(s: &Sensors<NJ>, base: BaseSource) -> Result<(), Fault> {
    let gt = &s.gt;
    match base {
        BaseSource::GroundTruth => {
            finite("gt_r_base_w", &gt.r_base_w.to_array())?;
            finite("gt_quat_base_w", &gt.quat_base_w.to_array())?;
            finite("gt_v_base_w", &gt.v_base_w.to_array())?;
            finite("gt_omega_base_w", &gt.omega_base_w.to_array())?;
            let qn = gt
                .quat_base_w
                .to_array()
                .iter()
                .map(|x| x * x)
                .sum::<f64>()
                .sqrt();
            if (qn - 1.0).abs() > 1e-3 {
                return Err(Fault::OutOfRange {
                    field: "gt_quat_base_w (norm)",
                    value: qn,
                });
            }
            Ok(())
        }
        BaseSource::Measured => {
            finite("imu_omega_imu", &s.imu_omega_imu.to_array())?;
            finite("imu_acc_imu", &s.imu_acc_imu.to_array())?;
            finite("wrench_r_sole_w", s.wrench_r_sole_w.as_slice())?;
            finite("wrench_l_sole_w", s.wrench_l_sole_w.as_slice())?;
            Ok(())
        }
    }
}

/// Joint speeds plausible, joint positions within their limits (+ margin), joint by joint.
fn check_joints<const NJ: usize>(
    s: &Sensors<NJ>,
    lower: &[f64; NJ],
    upper: &[f64; NJ],
    cfg: &SafetyConfig,
) -> Result<(), Fault> {
    for j in 0..NJ {
        let qd = s.qd[j];
        if qd.abs() > cfg.max_joint_speed {
            return Err(Fault::OutOfRange {
                field: "qd",
                value: qd,
            });
        }
        let q = s.q[j];
        if q < lower[j] - cfg.joint_limit_margin_rad || q > upper[j] + cfg.joint_limit_margin_rad {
            return Err(Fault::JointLimit {
                joint: j,
                q,
                lower: lower[j],
                upper: upper[j],
            });
        }
    }
    Ok(())
}

/// Checks the tick's own outcome: the CoM has not dropped below the desired DCM height.
pub fn check_outcome(com_z: f64, dcm_des_z: f64, cfg: &SafetyConfig) -> Result<(), Fault> {
    let drop_m = dcm_des_z - com_z;
    if drop_m > cfg.max_com_drop_m {
        Err(Fault::ComDropped { drop_m })
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NJ: usize = 20;

    fn good() -> Sensors<NJ> {
        Sensors {
            seq: 8,
            ..Sensors::default()
        }
    }

    /// [`check_sensors`] for the ground-truth base.
    fn check_sensor<const N: usize>(
        s: &Sensors<N>,
        last_seq: Option<u64>,
        allow_gaps: bool,
        lower: &[f64; N],
        upper: &[f64; N],
        cfg: &SafetyConfig,
    ) -> Result<(), Fault> {
        check_sensors(
            s,
            last_seq,
            allow_gaps,
            lower,
            upper,
            cfg,
            BaseSource::GroundTruth,
        )
    }

    const LO: [f64; NJ] = [-1.0; NJ];
    const HI: [f64; NJ] = [1.0; NJ];

    /// HOAP-2's bounds (its description's `[safety]`; there are no defaults).
    fn hoap2_safety() -> SafetyConfig {
        crate::robot::RobotDescription::hoap2()
            .expect("models/hoap2.toml")
            .safety_config()
    }

    fn check(s: &Sensors<NJ>) -> Result<(), Fault> {
        check_sensor(s, Some(7), false, &LO, &HI, &hoap2_safety())
    }

    /// `good()` edited by `edit`, with what `check` gives for it.
    type Case = (fn(&mut Sensors<NJ>), Result<(), Fault>);

    #[test]
    fn every_bad_input_is_named() {
        assert_eq!(check(&good()), Ok(()));
        let cases: [Case; 5] = [
            (
                |s| s.qd[4] = f64::NAN,
                Err(Fault::NonFinite { field: "qd" }),
            ),
            (
                |s| s.gt.r_base_w.z = f64::INFINITY,
                Err(Fault::NonFinite {
                    field: "gt_r_base_w",
                }),
            ),
            (|s| s.seq = 7, Err(Fault::StaleSeq { got: 7, last: 7 })),
            (
                |s| s.seq = 10,
                Err(Fault::SeqGap {
                    got: 10,
                    expected: 8,
                }),
            ),
            (
                |s| s.n_joints = 25,
                Err(Fault::JointCount {
                    got: 25,
                    expected: 20,
                }),
            ),
        ];
        for (k, (edit, want)) in cases.into_iter().enumerate() {
            let mut s = good();
            edit(&mut s);
            assert_eq!(check(&s), want, "case {k}");
        }
        // A gap is no fault where gaps are allowed.
        let mut s = good();
        s.seq = 10;
        let cfg = hoap2_safety();
        assert_eq!(check_sensor(&s, Some(7), true, &LO, &HI, &cfg), Ok(()));
    }

    #[test]
    fn joint_limits_quaternions_and_tilt_are_named() {
        let mut s = good();
        s.q[2] = 1.2;
        assert!(matches!(check(&s), Err(Fault::JointLimit { joint: 2, .. })));
        let mut s = good();
        s.gt.quat_base_w = DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0);
        assert!(matches!(check(&s), Err(Fault::OutOfRange { .. })));
        let mut s = good();
        let a = 40f64.to_radians() / 2.0;
        s.gt.quat_base_w = DQuat::from_xyzw(a.sin(), 0.0, 0.0, a.cos());
        match check(&s) {
            Err(Fault::Tilted { tilt_deg }) => assert!((tilt_deg - 40.0).abs() < 1e-9),
            r => panic!("{r:?}"),
        }
        let cfg = hoap2_safety();
        match check_tilt(DQuat::from_rotation_y(40f64.to_radians()), &cfg) {
            Err(Fault::Tilted { tilt_deg }) => assert!((tilt_deg - 40.0).abs() < 1e-9),
            r => panic!("{r:?}"),
        }
        assert_eq!(check_tilt(DQuat::from_rotation_z(2.0), &cfg), Ok(()));
        assert!(check_outcome(0.10, 0.24, &cfg).is_err());
        assert!(check_outcome(0.23, 0.24, &cfg).is_ok());
    }

    #[test]
    fn the_joint_count_is_the_models() {
        let mut s = good();
        s.n_joints = 25;
        let e = check(&s).unwrap_err();
        assert_eq!(
            e.to_string(),
            "sensor field `n_joints` = 25: the model has 20 joints"
        );
        assert_eq!(e.code(), 3);
        // A 25-joint model takes the 25-joint sample.
        let (lo, hi) = ([-1.0; 25], [1.0; 25]);
        let cfg = hoap2_safety();
        let mut s25 = Sensors::<25> {
            seq: 8,
            ..Sensors::default()
        };
        assert_eq!(check_sensor(&s25, Some(7), false, &lo, &hi, &cfg), Ok(()));
        s25.n_joints = 20;
        assert_eq!(
            check_sensor(&s25, Some(7), false, &lo, &hi, &cfg),
            Err(Fault::JointCount {
                got: 20,
                expected: 25
            })
        );
    }

    /// Measured base: the gt fields are not read, the IMU and wrench fields are.
    #[test]
    fn a_measured_base_reads_the_imu_and_wrenches_not_the_ground_truth() {
        let cfg = hoap2_safety();
        let measured = |s: &Sensors<NJ>| {
            check_sensors(s, Some(7), false, &LO, &HI, &cfg, BaseSource::Measured)
        };
        let mut s = good();
        s.gt.r_base_w.x = f64::NAN;
        s.gt.quat_base_w = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        assert_eq!(measured(&s), Ok(()));
        s.imu_acc_imu.y = f64::NAN;
        assert_eq!(
            measured(&s),
            Err(Fault::NonFinite {
                field: "imu_acc_imu"
            })
        );
        let mut s = good();
        s.wrench_l_sole_w[3] = f64::INFINITY;
        assert_eq!(
            measured(&s),
            Err(Fault::NonFinite {
                field: "wrench_l_sole_w"
            })
        );
    }

    #[test]
    fn fault_codes_are_distinct_and_non_zero() {
        let codes = [
            Fault::NonFinite { field: "" }.code(),
            Fault::StaleSeq { got: 0, last: 0 }.code(),
            Fault::PlantMissing.code(),
            Fault::Estimator(EstimateError::NonFinite { field: "" }).code(),
        ];
        assert!(codes.iter().all(|&c| c > 0), "{codes:?}");
        for (k, c) in codes.iter().enumerate() {
            assert!(!codes[k + 1..].contains(c), "{codes:?}");
        }
        assert_eq!(codes[3], 11);
    }
}
