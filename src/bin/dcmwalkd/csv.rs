//! The telemetry CSV (docs/telemetry.md): one header, one row per [`Record`]; the MCAP `/tick`
//! channel takes the same columns and text values.

use crate::record::Record;
use dcmwalk::bin_support::wire::{mode_code, steer_fields, support_code, worst_limit};
use dcmwalk::controller::TickReport;

const BASE_COLUMNS: [&str; 13] = [
    "r_x", "r_y", "r_z", "q_x", "q_y", "q_z", "q_w", "v_x", "v_y", "v_z", "w_x", "w_y", "w_z",
];

/// The columns after the base state: steering, the stabilizer, the step adjustment, foot
/// damping, the step commands' queue, the joint limits (`docs/limits.md` "Report").
const TAIL_COLUMNS: [&str; 38] = [
    "steer_seq",
    "steer_state",
    "steer_reason",
    "steer_index",
    "step_started",
    "step_completed",
    "steps_planned",
    "landing_x",
    "landing_y",
    "landing_z",
    "vrp_held",
    "dcm_int_saturated",
    "early_touchdown",
    "dcm_int_x",
    "dcm_int_y",
    "dcm_int_z",
    "adjust_reason",
    "adjust_x",
    "adjust_y",
    "adjust_z",
    "adjust_t_touch",
    "adjust_gap",
    "fd_roll_r",
    "fd_pitch_r",
    "fd_roll_l",
    "fd_pitch_l",
    "touchdown",
    "plan_lag_s",
    "foothold_dz",
    "steer_queued",
    "steer_deferred",
    "swing_scale",
    "swing_scale_joint",
    "limit_ratio",
    "limit_joint",
    "limit_kind",
    "accel_unmet_mask",
    "torque_clamped_mask",
];

/// CSV header of an `NJ`-joint robot (one line, no newline; `tau_0` … `tau_{NJ-1}`).
pub fn header<const NJ: usize>() -> String {
    let mut h = vec![
        "seq",
        "t",
        "status",
        "mode",
        "support",
        "step",
        "finished",
        "compute_us",
        "wake_us",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for v in [
        "com", "vcom", "dcm", "dcm_des", "vdcm_des", "vrp_des", "vrp_ref", "pdot_ref", "ldot_ref",
        "e_ob", "sole_r", "sole_l",
    ] {
        for a in ["x", "y", "z"] {
            h.push(format!("{v}_{a}"));
        }
    }
    for foot in ["r", "l"] {
        for c in ["fx", "fy", "fz", "mx", "my", "mz"] {
            h.push(format!("f{foot}_{c}"));
        }
    }
    for foot in ["r", "l"] {
        for c in ["share", "fn", "cop_x", "cop_y", "cop_margin", "friction"] {
            h.push(format!("{c}_{foot}"));
        }
    }
    h.push("swing_err".into());
    h.push("base_residual".into());
    for j in 0..NJ {
        h.push(format!("tau_{j}"));
    }
    h.push("misses".into());
    h.push("gap_max_us".into());
    for src in ["est", "gt"] {
        for c in BASE_COLUMNS {
            h.push(format!("{src}_{c}"));
        }
    }
    h.push("est_contact_r".into());
    h.push("est_contact_l".into());
    for c in TAIL_COLUMNS {
        h.push(c.into());
    }
    h.join(",")
}

/// One CSV row (empty fields for undefined CoP/margin/friction), in the columns of
/// [`header`]: the controller's report, then the base state, then steering and the stabilizer.
/// Codes (`mode`, `support`, steering) are the wire's (`dcmwalk::bin_support::wire`).
pub fn row<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    out.clear();
    row_report(r, out);
    row_base(r, out);
    row_steer(r, out);
    row_limits(&r.tick.report, out);
}

/// `swing_scale` … `torque_clamped_mask`: the tick's limit handling (the telemetry block's
/// codes: `limit_kind` 1 position, 2 speed, 3 torque; a joint field is empty when none).
fn row_limits<const NJ: usize>(p: &TickReport<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    let l = &p.limits;
    let (ratio, joint, kind) = worst_limit(l);
    let _ = write!(out, ",{:.6e},", l.swing_scale);
    if let Some(j) = l.swing_scale_joint {
        let _ = write!(out, "{j}");
    }
    let _ = write!(out, ",{ratio:.6e},");
    if joint != dcmwalk_ipc::NO_JOINT {
        let _ = write!(out, "{joint}");
    }
    let _ = write!(out, ",{kind},{},{}", l.accel_unmet, l.torque_clamped);
}

/// `seq` … `tau_{NJ-1}`, `misses`, `gap_max_us`: the tick and the controller's report.
fn row_report<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    let (t, p) = (&r.tick, &r.tick.report);
    let _ = write!(
        out,
        "{},{:.6},{},{},{},{},{},{:.3},{:.3}",
        t.seq,
        t.t_sim,
        t.status,
        mode_code(t.mode),
        support_code(p.support),
        p.step,
        p.finished as u8,
        r.compute_ns as f64 / 1e3,
        r.wake_ns as f64 / 1e3
    );
    for v in [
        p.r_com_w,
        p.v_com_w,
        p.r_dcm_w,
        p.r_dcm_des_w,
        p.v_dcm_des_w,
        p.r_vrp_des_w,
        p.r_vrp_ref_w,
        p.p_dot_ref_w,
        p.l_dot_ref_w,
        p.e_ob,
        p.r_sole_right_w,
        p.r_sole_left_w,
    ] {
        let _ = write!(out, ",{:.9e},{:.9e},{:.9e}", v.x, v.y, v.z);
    }
    for f in [p.f_right_w, p.f_left_w] {
        for x in f.iter() {
            let _ = write!(out, ",{x:.6e}");
        }
    }
    row_feet(p, out);
    let _ = write!(
        out,
        ",{:.6e},{:.6e}",
        p.swing_error_m,
        p.base_residual.norm()
    );
    for t in p.tau.iter() {
        let _ = write!(out, ",{t:.6e}");
    }
    let _ = write!(out, ",{},{:.3}", r.misses, r.gap_max_ns as f64 / 1e3);
}

/// `share_r` … `friction_l`: each foot's share, normal force, CoP, CoP margin and friction
/// usage (empty when undefined).
fn row_feet<const NJ: usize>(p: &TickReport<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    for (share, fc) in [
        (p.shares.right, &p.foot_right),
        (p.shares.left, &p.foot_left),
    ] {
        let _ = write!(out, ",{share:.6},{:.6e}", fc.f_normal_n);
        match fc.cop_sole_m {
            Some(c) => {
                let _ = write!(out, ",{:.6e},{:.6e}", c.x, c.y);
            }
            None => out.push_str(",,"),
        }
        for o in [fc.cop_margin_m, fc.friction_usage] {
            match o {
                Some(x) => {
                    let _ = write!(out, ",{x:.6e}");
                }
                None => out.push(','),
            }
        }
    }
}

/// `est_*`, `gt_*`, `est_contact_r/l`: the tick's base state and the ground truth.
fn row_base<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    let b = &r.tick.base;
    for x in b.est.iter().chain(b.gt.iter()) {
        let _ = write!(out, ",{x:.9e}");
    }
    let _ = write!(out, ",{},{}", b.contact_r as u8, b.contact_l as u8);
}

/// `steer_seq` … `steer_deferred`: steering status, the landing point, the stabilizer's flags,
/// the DCM integral, the step commands waiting and deferred.
fn row_steer<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    let p = &r.tick.report;
    let b = steer_fields(&r.tick.steer);
    let _ = write!(
        out,
        ",{},{},{},{},{},{},{}",
        b.steer_seq,
        b.steer_state,
        b.steer_reason,
        b.steer_index,
        b.step_started,
        b.step_completed,
        b.steps_planned
    );
    for x in b.landing_w.v {
        if x.is_finite() {
            let _ = write!(out, ",{x:.6e}");
        } else {
            out.push(',');
        }
    }
    let _ = write!(
        out,
        ",{},{},{}",
        p.vrp_held as u8, p.dcm_integral_saturated as u8, p.early_touchdown as u8
    );
    for x in p.dcm_integral_w.iter() {
        let _ = write!(out, ",{x:.9e}");
    }
    // The step adjustment: reason code, adjusted footstep, its touch-down (empty when none),
    // the capture's gap.
    let _ = write!(out, ",{}", p.adjust_reason.code());
    for x in p.adjust_footstep_w.iter().chain([&p.adjust_t_touch]) {
        if x.is_finite() {
            let _ = write!(out, ",{x:.6e}");
        } else {
            out.push(',');
        }
    }
    let _ = write!(out, ",{:.6e}", p.adjust_gap_m);
    // Foot damping's offsets [rad] (right roll, pitch; left roll, pitch).
    for x in p.foot_damping.iter().flat_map(|f| f.theta) {
        let _ = write!(out, ",{x:.6e}");
    }
    // Blind terrain: the swing's touch-down state, the plan's accumulated wait [s], the last
    // foothold's height off its tread [m].
    let _ = write!(
        out,
        ",{},{:.6e},{:.6e}",
        p.touchdown.code(),
        p.plan_lag_s,
        p.foothold_dz_m
    );
    let _ = write!(out, ",{},{}", r.tick.steer_queued, r.tick.steer_deferred);
}

#[cfg(test)]
mod tests {
    use super::*;

    const NJ: usize = 20;

    #[test]
    fn header_and_row_have_the_same_columns() {
        let mut r = Record::<NJ> {
            compute_ns: 12_345,
            ..Record::default()
        };
        r.tick.seq = 3;
        r.tick.t_sim = 0.002;
        r.tick.steer_queued = 2;
        r.tick.steer_deferred = 5;
        let mut line = String::new();
        row(&r, &mut line);
        let h = header::<NJ>();
        assert_eq!(h.split(',').count(), line.split(',').count());
        assert!(line.starts_with("3,0.002000,0,1,0,0,0,12.345,0.000"));
        assert!(
            h.contains(",steer_queued,steer_deferred,swing_scale,") && line.contains(",2,5,1.0")
        );
        assert!(
            line.ends_with(",1.000000e0,,0.000000e0,,0,0,0"),
            "no scale, every ratio 0 (no joint): {line}"
        );
        assert!(
            h.contains(",fd_pitch_l,touchdown,plan_lag_s,foothold_dz,"),
            "{h}"
        );
        r.tick.report.touchdown = dcmwalk::plan::touchdown::Touchdown::Late { t_over: 0.01 };
        r.tick.report.plan_lag_s = 0.01;
        line.clear();
        row(&r, &mut line);
        assert!(line.contains(",3,1.000000e-2,0.000000e0,2,5,"), "{line}");
        let l = &mut r.tick.report.limits;
        (l.swing_scale, l.swing_scale_joint) = (0.5, Some(4));
        (l.torque_ratio[2], l.torque_clamped) = (1.25, 0b100);
        line.clear();
        row(&r, &mut line);
        assert!(
            line.ends_with(",5.000000e-1,4,1.250000e0,2,3,0,4"),
            "{line}"
        );
    }
}
