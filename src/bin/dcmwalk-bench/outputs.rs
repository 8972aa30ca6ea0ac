//! `dcmwalk-bench outputs`: every recorded tick's outputs on ground truth and on the estimator,
//! written as f64, and the largest difference to an earlier file (`--compare`, exit 1 above
//! `--tol`): the equality check of a speed change or a refactor (docs/bench.md).

use crate::error::BenchError;
use crate::recording::{estimator, measurements, new_controller, recordings, Recording};
use crate::{NJ, NV};
use dcmwalk::controller::Controller;
use dcmwalk::estimate::{update as estimate_update, Measurements};
use dcmwalk::model::Model;
use dcmwalk::rbd::RobotState;
use std::path::Path;

/// Names of the groups of [`tick_outputs`] (number of values each), per tick.
const OUTPUT_GROUPS: [(&str, usize); 12] = [
    ("tau", NJ),
    ("base_residual", 6),
    ("f_right_w", 6),
    ("f_left_w", 6),
    ("r_com_w", 3),
    ("v_com_w", 3),
    ("p_dot_ref_w", 3),
    ("l_dot_ref_w", 3),
    ("r_sole_right_w", 3),
    ("r_sole_left_w", 3),
    ("swing_error_m", 1),
    ("estimate (r, q, v, ω)", 13),
];

/// One tick's outputs in [`OUTPUT_GROUPS`] order (`x` = the estimate, zeros on ground truth).
fn push_outputs(c: &Controller<NJ, NV>, x: Option<&RobotState<NJ>>, v: &mut Vec<f64>) {
    let r = c.report();
    v.extend(r.tau.iter());
    v.extend(r.base_residual.iter());
    v.extend(r.f_right_w.iter().chain(r.f_left_w.iter()));
    for w in [
        r.r_com_w,
        r.v_com_w,
        r.p_dot_ref_w,
        r.l_dot_ref_w,
        r.r_sole_right_w,
        r.r_sole_left_w,
    ] {
        v.extend(w.iter());
    }
    v.push(r.swing_error_m);
    match x {
        Some(x) => {
            let q = x.quat_base_w;
            v.extend(x.r_base_w.to_array());
            v.extend([q.x, q.y, q.z, q.w]);
            v.extend(
                x.v_base_w
                    .to_array()
                    .iter()
                    .chain(&x.omega_base_w.to_array()),
            );
        }
        None => v.extend([0.0; 13]),
    }
}

/// Every recorded tick once on ground truth, then once on the estimator: the outputs.
fn tick_outputs(
    model: &Model<NJ>,
    recs: &[Recording],
    meas: &[Vec<Measurements<NJ>>],
) -> Result<Vec<f64>, BenchError> {
    let mut v = Vec::new();
    for rec in recs {
        let mut c = new_controller(model, rec.scenario, &rec.state0)?;
        for (t, s, _) in &rec.ticks {
            c.tick(*t, s).map_err(|source| BenchError::Tick {
                what: rec.name.into(),
                t: *t,
                source,
            })?;
            push_outputs(&c, None, &mut v);
        }
    }
    let mut est = estimator(model)?;
    for (rec, ms) in recs.iter().zip(meas) {
        let mut c = new_controller(model, rec.scenario, &rec.state0)?;
        est.reset(rec.state0.r_base_w, rec.state0.quat_base_w);
        let what = || format!("{} (estimated)", rec.name);
        for ((t, _, _), m) in rec.ticks.iter().zip(ms) {
            let x = estimate_update(model, &mut est, m)
                .map_err(|source| BenchError::Estimate {
                    what: what(),
                    t: *t,
                    source,
                })?
                .state;
            c.tick(*t, &x).map_err(|source| BenchError::Tick {
                what: what(),
                t: *t,
                source,
            })?;
            push_outputs(&c, Some(&x), &mut v);
        }
    }
    Ok(v)
}

/// `dcmwalk-bench outputs`: writes the outputs; compares them with `compare` when given.
pub fn run_outputs(
    model: &Model<NJ>,
    out: &Path,
    compare: Option<&Path>,
    tol: f64,
    recording: Option<&Path>,
) -> Result<bool, BenchError> {
    let recs = recordings(model, recording)?;
    let meas: Vec<_> = recs.iter().map(|r| measurements(model, r)).collect();
    let v = tick_outputs(model, &recs, &meas)?;
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(BenchError::io(dir))?;
    }
    std::fs::write(out, &bytes).map_err(BenchError::io(out))?;
    let per_tick: usize = OUTPUT_GROUPS.iter().map(|g| g.1).sum();
    println!(
        "wrote {} ({} ticks × {per_tick} values)",
        out.display(),
        v.len() / per_tick
    );
    let Some(other) = compare else {
        return Ok(true);
    };
    let b = std::fs::read(other).map_err(BenchError::io(other))?;
    let w: Vec<f64> = b
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    if w.len() != v.len() {
        let why = format!("{} values, this run {}", w.len(), v.len());
        return Err(BenchError::content(other, why));
    }
    let mut worst = 0.0f64;
    let mut off = 0;
    for (name, n) in OUTPUT_GROUPS {
        let mut m = 0.0f64;
        for (tick_v, tick_w) in v.chunks_exact(per_tick).zip(w.chunks_exact(per_tick)) {
            for i in off..off + n {
                m = m.max((tick_v[i] - tick_w[i]).abs());
            }
        }
        println!("max |Δ| {name:<24} {m:.3e}");
        worst = worst.max(m);
        off += n;
    }
    println!("max |Δ| over every tick and output: {worst:.3e} (tolerance {tol:e})");
    Ok(worst <= tol)
}
