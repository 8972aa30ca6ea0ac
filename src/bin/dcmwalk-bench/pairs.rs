//! The paired, interleaved comparisons of `dcmwalk-bench tick` (docs/bench.md "Paired
//! comparisons"): the estimator's share of the tick, the cost of the step adjustment and of the
//! joint limits in the tick, and two kernels before/after.

use crate::error::BenchError;
use crate::recording::{estimator, new_controller_with, sole_frame_ids, Recording};
use crate::{NJ, NV};
use dcmwalk::bin_support::bench_stats::interleave;
use dcmwalk::control::Gains;
use dcmwalk::controller::{Controller, Scenario};
use dcmwalk::estimate::{update as estimate_update, EstimatorState, Measurements};
use dcmwalk::model::Model;
use dcmwalk::rbd::{self, Data, RobotState};
use nalgebra::{SMatrix, SVector};
use serde_json::Value;
use std::hint::black_box;
use std::time::Instant;

/// A replay position of one variant of an interleaved comparison: its own controller (and
/// estimator) walking through the recordings in order, cycling; the controller is rebuilt
/// (untimed) at the start of each recording.
struct Cursor<'a> {
    model: &'a Model<NJ>,
    recs: &'a [Recording],
    meas: &'a [Vec<Measurements<NJ>>],
    ri: usize,
    k: usize,
    ctrl: Controller<NJ, NV>,
    /// `Some`: each tick is preceded by an estimator update and ticks on its estimate.
    est: Option<EstimatorState<NJ>>,
    /// The controller's gains (`None`: the library's default).
    gains: Option<Gains>,
}

impl<'a> Cursor<'a> {
    fn new(
        model: &'a Model<NJ>,
        recs: &'a [Recording],
        meas: &'a [Vec<Measurements<NJ>>],
        estimated: bool,
        gains: Option<Gains>,
    ) -> Result<Self, BenchError> {
        let est = if estimated {
            let mut e = estimator(model)?;
            e.reset(recs[0].state0.r_base_w, recs[0].state0.quat_base_w);
            Some(e)
        } else {
            None
        };
        Ok(Self {
            model,
            recs,
            meas,
            ri: 0,
            k: 0,
            ctrl: new_controller_with(model, recs[0].scenario, &recs[0].state0, gains.as_ref())?,
            est,
            gains,
        })
    }

    /// Times the next tick (ns), both clock reads around the (update +) tick only.
    fn step(&mut self) -> Result<u64, BenchError> {
        if self.k >= self.recs[self.ri].ticks.len() {
            self.ri = (self.ri + 1) % self.recs.len();
            self.k = 0;
            let r = &self.recs[self.ri];
            self.ctrl =
                new_controller_with(self.model, r.scenario, &r.state0, self.gains.as_ref())?;
            if let Some(e) = &mut self.est {
                e.reset(r.state0.r_base_w, r.state0.quat_base_w);
            }
        }
        let rec = &self.recs[self.ri];
        let (t, s, _) = &rec.ticks[self.k];
        let t0 = Instant::now();
        let tick = |source| BenchError::Tick {
            what: format!("replay {}", rec.name),
            t: *t,
            source,
        };
        let res = match &mut self.est {
            None => self.ctrl.tick(*t, black_box(s)).map_err(tick),
            Some(est) => {
                match estimate_update(self.model, est, black_box(&self.meas[self.ri][self.k])) {
                    Ok(e) => self.ctrl.tick(*t, &e.state).map_err(tick),
                    Err(source) => Err(BenchError::Estimate {
                        what: format!("replay {}", rec.name),
                        t: *t,
                        source,
                    }),
                }
            }
        };
        let dt = t0.elapsed().as_nanos() as u64;
        res?;
        black_box(&self.ctrl.report().tau);
        self.k += 1;
        Ok(dt)
    }
}

/// Sets one option of a gain set.
type GainOption = fn(&mut Gains);

/// The tick's optional stages paired on the `robust` gains: without → with each one.
const GAIN_PAIRS: [(&str, GainOption); 3] = [
    (
        "step adjustment: robust without → with `step_adjust` (flat walk)",
        |g| g.step_adjust = true,
    ),
    (
        "limit avoidance: robust without → with `limit_avoidance` (flat walk)",
        |g| g.limit_avoidance = true,
    ),
    (
        "joint limits in the tick: robust without → with `joint_limits` (flat walk)",
        |g| g.joint_limits = true,
    ),
];

/// The `robust` gains without (A) and with (B) the option `on` sets, the walk's timing as
/// recorded (`fit_timing` off in both: the replayed states follow the paper's plan).
fn gain_pair(on: GainOption) -> (Gains, Gains) {
    let mut a = Gains::robust();
    a.fit_timing = false;
    a.step_adjust = false;
    a.joint_limits = false;
    a.limit_avoidance = false;
    let mut b = a;
    on(&mut b);
    (a, b)
}

/// The interleaved comparisons of the tick run (docs/bench.md "Paired comparisons").
pub fn run_pairs(
    model: &Model<NJ>,
    recs: &[Recording],
    meas: &[Vec<Measurements<NJ>>],
    quick: bool,
) -> Result<Vec<Value>, BenchError> {
    let (blocks, len) = if quick { (80, 250) } else { (400, 500) };
    let mut out = Vec::new();
    let mut gt = Cursor::new(model, recs, meas, false, None)?;
    let mut est = Cursor::new(model, recs, meas, true, None)?;
    out.push(interleave(
        "estimator: tick (ground truth) → estimator update + tick",
        blocks,
        len,
        &mut || gt.step(),
        &mut || est.step(),
    )?);
    // The flat walk only: a walk over planned boxes (the stairs) has no step adjuster.
    let flat = recs
        .iter()
        .position(|r| r.scenario == Scenario::Flat)
        .ok_or(BenchError::NoRecording("flat"))?;
    for (name, on) in GAIN_PAIRS {
        let (a, b) = gain_pair(on);
        let (r, m) = (&recs[flat..=flat], &meas[flat..=flat]);
        let mut ca = Cursor::new(model, r, m, false, Some(a))?;
        let mut cb = Cursor::new(model, r, m, false, Some(b))?;
        out.push(interleave(
            name,
            blocks,
            len,
            &mut || ca.step(),
            &mut || cb.step(),
        )?);
    }
    // A kernel before/after: the general RNEA against the tick's, which reuses the bias
    // wrenches of `centroidal`; each call on the next recorded state after an untimed
    // kinematics + centroidal.
    let states: Vec<&RobotState<NJ>> = recs
        .iter()
        .flat_map(|r| r.ticks.iter().map(|x| &x.1))
        .collect();
    let qdd = SVector::<f64, NV>::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
    let [r_sole, l_sole] = sole_frame_ids(model)?;
    let f_ext = [
        (r_sole, SVector::<f64, 6>::from_fn(|i, _| 5.0 + i as f64)),
        (l_sole, SVector::<f64, 6>::from_fn(|i, _| 7.0 - i as f64)),
    ];
    let mut kernel =
        |i: &mut usize, d: &mut Data<NJ, NV>, reuse: bool| -> Result<u64, BenchError> {
            *i = (*i + 1) % states.len();
            rbd::kinematics(model, d, states[*i]);
            rbd::centroidal(model, d);
            let t0 = Instant::now();
            let tau = if reuse {
                rbd::rnea_after_centroidal(model, d, black_box(&qdd), &f_ext)
            } else {
                rbd::rnea(model, d, black_box(&qdd), &f_ext)
            };
            black_box(tau);
            Ok(t0.elapsed().as_nanos() as u64)
        };
    let (mut da, mut db) = (Data::<NJ, NV>::new(model), Data::<NJ, NV>::new(model));
    let (mut ia, mut ib) = (0, 0);
    let kernel = std::cell::RefCell::new(&mut kernel);
    out.push(interleave(
        "kernel: rnea → rnea_after_centroidal (the tick's torque pass)",
        blocks,
        len,
        &mut || (kernel.borrow_mut())(&mut ia, &mut da, false),
        &mut || (kernel.borrow_mut())(&mut ib, &mut db, true),
    )?);
    out.push(ik_pair(model, &states, blocks, len)?);
    Ok(out)
}

/// Kernel before/after: the single-support IK (tasks 1–3, right stance, left swing, the
/// tick's leg-chain extents) in the textbook order (`J̄_m` formed: `solve_explicit`) against
/// the tick's one stacked factorization (`solve`), on the recorded states' kinematics.
fn ik_pair(
    model: &Model<NJ>,
    states: &[&RobotState<NJ>],
    blocks: usize,
    len: usize,
) -> Result<Value, BenchError> {
    use dcmwalk::control::ik::{IkSingleSupport, Task1, Task2};
    let [r, l] = sole_frame_ids(model)?;
    // The inputs of every recorded state, computed once (untimed).
    type Inputs = (
        SMatrix<f64, 6, NV>,
        nalgebra::Vector3<f64>,
        [SMatrix<f64, 6, NV>; 2],
        [SVector<f64, 6>; 2],
    );
    let mut d = Data::<NJ, NV>::new(model);
    let inputs: Vec<Inputs> = states
        .iter()
        .map(|s| {
            rbd::kinematics(model, &mut d, s);
            rbd::centroidal(model, &mut d);
            let mut j = [SMatrix::<f64, 6, NV>::zeros(); 2];
            let mut b = [SVector::<f64, 6>::zeros(); 2];
            for (k, f) in [r, l].into_iter().enumerate() {
                rbd::frame_jacobian_centroidal(model, &d, f, &mut j[k]);
                b[k] = rbd::frame_bias_centroidal(&d, &rbd::frame_bias_acceleration(model, &d, f));
            }
            (d.centroidal.a_m, d.centroidal.c_m, j, b)
        })
        .collect();
    let l_dot_ref = SVector::<f64, 6>::new(0.1, -0.2, 68.0, 0.01, 0.02, -0.01);
    let v_dot_ref = SVector::<f64, 6>::new(0.5, 0.1, -0.3, 0.2, -0.1, 0.05);
    let qdd_dh = SVector::<f64, NV>::from_fn(|i, _| if i >= 18 { 0.3 } else { 0.0 });
    let mut run =
        |ik: &mut IkSingleSupport<NV>, i: &mut usize, stacked: bool| -> Result<u64, BenchError> {
            let ends = (12, 18);
            *i = (*i + 1) % inputs.len();
            let (a_m, c_m, j, b) = &inputs[*i];
            let t1 = Task1::<1, NV> {
                a_m,
                c_m,
                l_dot_ref: &l_dot_ref,
                j_contact_hat: [&j[0]],
                jdot_qd_contact_hat: core::array::from_ref(&b[0]),
                contact_angular_end: &[ends.0],
            };
            let t2 = Task2 {
                j_hat: &j[1],
                jdot_qd_hat: &b[1],
                v_dot_ref: &v_dot_ref,
                angular_end: ends.1,
            };
            let t0 = Instant::now();
            let q = if stacked {
                ik.solve(&t1, Some(&t2), black_box(&qdd_dh), 1e-8)
            } else {
                ik.solve_explicit(&t1, Some(&t2), black_box(&qdd_dh), 1e-8)
                    .map(|[a, b, c]| a + b + c)
            };
            let dt = t0.elapsed().as_nanos() as u64;
            black_box(q.map_err(BenchError::Ik)?);
            Ok(dt)
        };
    let (mut ia, mut ib) = (0, 0);
    let mut explicit = IkSingleSupport::<NV>::new();
    let mut stacked = IkSingleSupport::<NV>::new();
    explicit.set_damped_columns(18, NV);
    stacked.set_damped_columns(18, NV);
    let run = std::cell::RefCell::new(&mut run);
    interleave(
        "kernel: IK single support, J̄_m formed → one stacked factorization",
        blocks,
        len,
        &mut || (run.borrow_mut())(&mut explicit, &mut ia, false),
        &mut || (run.borrow_mut())(&mut stacked, &mut ib, true),
    )
}

/// The paired rows: B − A, its 95 % interval, the medians of the block medians.
pub fn print_pairs(pairs: &Value) {
    println!(
        "{:<58} {:>8} {:>17} {:>8} {:>8}",
        "paired, interleaved (µs)", "B − A", "95 % interval", "A", "B"
    );
    for p in pairs.as_array().into_iter().flatten() {
        let ci = &p["diff_ci95_ns"];
        let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN) / 1e3;
        println!(
            "{:<58} {:>+8.3} [{:>+7.3}, {:>+7.3}] {:>8.3} {:>8.3}",
            p["name"].as_str().unwrap_or("?"),
            f(&p["diff_median_ns"]),
            f(&ci[0]),
            f(&ci[1]),
            f(&p["a_median_ns"]),
            f(&p["b_median_ns"]),
        );
    }
}
