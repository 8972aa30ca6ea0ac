//! Foot damping (`control.gains.foot_damping`, docs/robustness.md "Foot damping") in closed loop
//! with the model plant (`dcmwalk::sim`'s dynamics; not an independent oracle):
//! - HOAP-2 standing with its right sole on a plank tilted 2° about x that the controller does
//!   not know of: a compliant contact (the sole's roll and pitch against a rotational spring
//!   towards the plank, the rest rigid). With foot damping the right sole's measured moment
//!   comes to the commanded one and the sole turns onto the plank; the same stand without it is
//!   the comparison;
//! - the paper's flat walk with the `robust` gains and foot damping on walks to the end with no
//!   allocation in any tick (the counting allocator over every phase change), the measured
//!   wrenches fed each tick as the daemon's runtime does (the model plant on its ground: a swing
//!   sole that comes down onto z = 0 is a contact there, `ModelPlant::qdd_on_ground`);
//! - with foot damping off the measured wrenches change nothing (the `paper` preset's outputs).
use crate::common::*;
use dcmwalk::control::angular::rotation_error;
use dcmwalk::control::Gains;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::geom::mat_to_na;
use dcmwalk::model::{FrameId, Model};
use dcmwalk::plan::Support;
use dcmwalk::rbd::{
    crba, frame_bias_acceleration, frame_jacobian, frame_placement, frame_velocity, kinematics,
    nonlinear_effects, Data, RobotState,
};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SMatrix, SVector, Vector3, Vector6};

const DT: f64 = 1e-3;

/// One contact of [`plank_qdd`]: its frame and the rotation its sole rests against when it
/// is compliant (`None`: rigid in all six directions).
struct Contact {
    frame: FrameId,
    plank_w: Option<Matrix3<f64>>,
}

/// The plank's rotational spring [N·m/rad] and damper [N·m·s/rad].
const K_PLANK: f64 = 50.0;
const D_PLANK: f64 = 0.5;

/// Forward dynamics under `tau` with the contacts of `contacts` (the model plant's KKT with
/// its velocity feedback): a rigid contact holds its frame; a compliant one holds its
/// position and yaw, its roll and pitch (world x, y) pushed by `K_PLANK e + D_PLANK (−ω)`, `e`
/// the rotation vector from the sole to its plank. Returns `q̈` and each contact's wrench on
/// the robot `[f; m]` (world-aligned, about the frame).
fn plank_qdd(
    model: &Model<NJ>,
    d: &mut Data<NJ, NV>,
    state: &RobotState<NJ>,
    tau: &SVector<f64, NJ>,
    contacts: &[Contact],
) -> (SVector<f64, NV>, Vec<Vector6<f64>>) {
    kinematics(model, d, state);
    crba(model, d);
    let h = *nonlinear_effects(model, d);
    let rows: Vec<Vec<usize>> = contacts
        .iter()
        .map(|c| match c.plank_w {
            None => (0..6).collect(),
            Some(_) => vec![0, 1, 2, 5],
        })
        .collect();
    let n = NV + rows.iter().map(Vec::len).sum::<usize>();
    let mut kkt = DMatrix::<f64>::zeros(n, n);
    let mut rhs = DVector::<f64>::zeros(n);
    kkt.view_mut((0, 0), (NV, NV)).copy_from(&d.mass_matrix);
    for i in 0..NV {
        rhs[i] = -h[i] + if i >= 6 { tau[i - 6] } else { 0.0 };
    }
    let mut springs = Vec::new();
    let mut at = NV;
    for (c, rows) in contacts.iter().zip(&rows) {
        let mut j = SMatrix::<f64, 6, NV>::zeros();
        frame_jacobian(model, d, c.frame, &mut j);
        let b = frame_bias_acceleration(model, d, c.frame);
        let v = frame_velocity(model, d, c.frame);
        let mut m = Vector6::zeros();
        if let Some(plank) = c.plank_w {
            let rot = mat_to_na(frame_placement(model, d, c.frame).1);
            let e = rotation_error(&plank, &rot);
            for a in 0..2 {
                m[3 + a] = K_PLANK * e[a] - D_PLANK * v[3 + a];
            }
            let tau_ext = j.transpose() * m;
            for i in 0..NV {
                rhs[i] += tau_ext[i];
            }
        }
        springs.push(m);
        for &r in rows {
            for col in 0..NV {
                kkt[(at, col)] = j[(r, col)];
                kkt[(col, at)] = -j[(r, col)];
            }
            rhs[at] = -b[r] - 50.0 * v[r];
            at += 1;
        }
    }
    let sol = kkt.lu().solve(&rhs).expect("KKT");
    let mut at = NV;
    let mut wrenches = Vec::new();
    for (rows, mut w) in rows.iter().zip(springs) {
        for &r in rows {
            w[r] = sol[at];
            at += 1;
        }
        wrenches.push(w);
    }
    (
        SVector::<f64, NV>::from_iterator((0..NV).map(|i| sol[i])),
        wrenches,
    )
}

/// What a stand on the plank measured over its last 0.5 s: the right sole's largest moment
/// error |m_meas − m_des| (sole x, y) [N·m] and its largest angle to the plank [rad]; the
/// largest offset of the report and its last roll; the DCM error.
#[derive(Debug)]
struct OnPlank {
    moment_error_nm: f64,
    plank_angle_rad: f64,
    offset_max_rad: f64,
    roll_final_rad: f64,
    dcm_error_m: f64,
}

fn stand_on_plank(gains: Gains, seconds: f64) -> OnPlank {
    let model = hoap2();
    let mut s = crouch_state(&model, (-30.0, 60.0, -30.0));
    let mut cfg = ControllerConfig {
        scenario: Scenario::Stand,
        ..Default::default()
    };
    cfg.control.gains = gains;
    let mut c = Controller::<NJ, NV>::new(hoap2_spec(), cfg, &s).expect("setup");
    let (r, l) = (
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    );
    let plank = *Rotation3::from_axis_angle(&Vector3::x_axis(), 2f64.to_radians()).matrix();
    let contacts = [
        Contact {
            frame: r,
            plank_w: Some(plank),
        },
        Contact {
            frame: l,
            plank_w: None,
        },
    ];
    let mut d = Data::<NJ, NV>::new(&model);
    let mut out = OnPlank {
        moment_error_nm: 0.0,
        plank_angle_rad: 0.0,
        offset_max_rad: 0.0,
        roll_final_rad: 0.0,
        dcm_error_m: 0.0,
    };
    let mut measured = [Vector6::zeros(); 2];
    let n = (seconds / DT) as usize;
    for k in 0..n {
        c.set_foot_wrenches(&measured[0], &measured[1]);
        c.tick(k as f64 * DT, &s).expect("tick");
        let rep = *c.report();
        let (qdd, w) = plank_qdd(&model, &mut d, &s, &rep.tau, &contacts);
        measured = [w[0], w[1]];
        let rot = mat_to_na(frame_placement(&model, &d, r).1);
        let err = rot.transpose() * (w[0].fixed_rows::<3>(3) - rep.f_right_w.fixed_rows::<3>(3));
        if k * 2 >= n {
            out.moment_error_nm = out.moment_error_nm.max(err.x.hypot(err.y));
            let angle = rotation_error(&plank, &rot);
            out.plank_angle_rad = out.plank_angle_rad.max(angle.x.hypot(angle.y));
            out.dcm_error_m = out.dcm_error_m.max((rep.r_dcm_w - rep.r_dcm_des_w).norm());
        }
        let th = rep.foot_damping[0].theta;
        out.offset_max_rad = out.offset_max_rad.max(th[0].hypot(th[1]));
        out.roll_final_rad = th[0];
        integrate(&mut s, &qdd, DT);
    }
    out
}

fn damping_on() -> Gains {
    Gains {
        foot_damping: true,
        ..Gains::robust()
    }
}

#[test]
fn a_sole_on_a_tilted_plank_conforms_with_foot_damping() {
    let on = stand_on_plank(damping_on(), 2.0);
    let off = stand_on_plank(Gains::robust(), 2.0);
    eprintln!("plank, foot damping on:  {on:?}\nplank, foot damping off: {off:?}");
    // The plank pushes K_PLANK · 2° ≈ 1.75 N·m at first; the measured moment comes to the
    // commanded one (≤ 0.02 N·m: ≤ 0.7 mm of CoP on the right sole's ≈ 30 N), the sole on the
    // plank, the contact task's target rolled towards it (+x; with the law's sign turned round
    // it rolls away, −1.5°, and the moment error is 2.6 × this one's). The offset stays where the
    // leak balances the remaining error (A T Δτ), short of the plank's 2°.
    let plank = 2f64.to_radians();
    assert!(on.moment_error_nm < 0.02, "{on:?}");
    assert!(on.roll_final_rad > 0.1 * plank, "{on:?}");
    assert!(on.plank_angle_rad < 0.15 * plank, "{on:?}");
    assert!(on.dcm_error_m < 1e-3, "{on:?}");
    // Off, the contact task asks for zero sole acceleration and holds no orientation: the
    // torque-controlled ankle lets the sole settle on the plank by itself (docs/robustness.md
    // "Foot damping"), and no offset is computed.
    assert!(off.plank_angle_rad < 0.15 * plank, "{off:?}");
    assert_eq!(off.offset_max_rad, 0.0);
}

/// The counting allocator over the paper's flat walk (double support, both single supports,
/// every touch-down and lift-off) with foot damping on and the measured wrenches fed.
#[test]
fn the_flat_walk_with_foot_damping_allocates_nothing() {
    let model = hoap2();
    let mut s = crouch_state(&model, (-30.0, 60.0, -30.0));
    let mut cfg = ControllerConfig::default();
    cfg.control.gains = damping_on();
    let mut c = Controller::<NJ, NV>::new(hoap2_spec(), cfg, &s).expect("setup");
    let soles = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let mut plant = ModelPlant::new(&model);
    let duration_s = c.plan().unwrap().duration();
    let (mut allocations, mut steps, mut offset_max, mut dcm_max) = (0, 0, 0.0f64, 0.0f64);
    let mut measured = [Vector6::zeros(); 2];
    for k in 0..((duration_s + 0.5) / DT) as usize {
        let t = k as f64 * DT;
        let (res, a) = dcmwalk::alloc_count::count_in(|| {
            c.set_foot_wrenches(&measured[0], &measured[1]);
            c.tick(t, &s)
        });
        allocations += a;
        res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        let r = *c.report();
        steps = steps.max(r.step);
        dcm_max = dcm_max.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        for f in &r.foot_damping {
            offset_max = offset_max.max(f.theta[0].abs().max(f.theta[1].abs()));
        }
        let contacts: &[_] = match r.support {
            Support::Both => &soles,
            Support::Right => &soles[..1],
            Support::Left => &soles[1..],
        };
        let qdd = plant
            .qdd_on_ground(&model, &s, &r.tau, contacts, &soles)
            .expect("KKT");
        measured = [Vector6::zeros(); 2];
        for (f, w) in &plant.last_wrenches {
            measured[usize::from(*f == soles[1])] = *w;
        }
        integrate(&mut s, &qdd, DT);
    }
    eprintln!("flat walk, foot damping on: {steps} steps, offset ≤ {offset_max:.2e} rad, DCM error ≤ {dcm_max:.2e} m, {allocations} allocations");
    assert!(dcmwalk::alloc_count::installed());
    assert_eq!(allocations, 0);
    assert_eq!(steps, 8);
    assert!(dcm_max < 5e-3, "{dcm_max}");
    // The law ran (the plant's wrenches are the commanded ones up to the tick's lag).
    assert!(offset_max > 0.0);
}

/// With foot damping off (the `paper` preset) the measured wrenches are not read: the torques
/// are bit-identical to a run that never sets them.
#[test]
fn foot_damping_off_ignores_the_measured_moments() {
    let model = hoap2();
    let s = crouch_state(&model, (-30.0, 60.0, -30.0));
    let mut a = Controller::<NJ, NV>::new(hoap2_spec(), ControllerConfig::default(), &s).unwrap();
    let mut b = Controller::<NJ, NV>::new(hoap2_spec(), ControllerConfig::default(), &s).unwrap();
    let w = Vector6::new(1.0, -2.0, 30.0, 0.4, -0.3, 0.1);
    for k in 0..50 {
        let t = k as f64 * DT;
        b.set_foot_wrenches(&w, &(-w));
        a.tick(t, &s).unwrap();
        b.tick(t, &s).unwrap();
        assert_eq!(a.report().tau, b.report().tau);
    }
    // On, the same moments move the offsets and the torques.
    let mut cfg = ControllerConfig::default();
    cfg.control.gains.foot_damping = true;
    let mut on = Controller::<NJ, NV>::new(hoap2_spec(), cfg, &s).unwrap();
    let mut a = Controller::<NJ, NV>::new(hoap2_spec(), ControllerConfig::default(), &s).unwrap();
    for k in 0..50 {
        let t = k as f64 * DT;
        on.set_foot_wrenches(&w, &(-w));
        a.tick(t, &s).unwrap();
        on.tick(t, &s).unwrap();
    }
    assert!(on.report().foot_damping[0].theta[0] > 0.0);
    assert_ne!(a.report().tau, on.report().tau);
}
