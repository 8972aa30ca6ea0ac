//! `dcmwalk-bench kernels`: our rigid-body kernels on the peers' random states
//! (`out/bench/states.json`, benches/peers/README.md), timed like the Pinocchio binary: each
//! call between two clock reads, `--reps` calls cycling through the states after `--warmup`
//! untimed ones (docs/bench.md "Kernels").

use crate::error::{BenchError, StatesError};
use crate::recording::hoap2_spec;
use crate::{stats, us, write_json, Cli, NJ, NV};
use dcmwalk::model::{FrameId, Model};
use dcmwalk::rbd::{self, Data, RobotState};
use glam::{DQuat, DVec3};
use nalgebra::{SMatrix, SVector};
use serde_json::{json, Value};
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// One state of the states file in the project's coordinates (docs/conventions.md).
struct BenchState {
    state: RobotState<NJ>,
    qdd: SVector<f64, NV>,
}

fn read_states(path: &Path, model: &Model<NJ>) -> Result<Vec<BenchState>, BenchError> {
    let text = std::fs::read_to_string(path).map_err(|source| BenchError::StatesFile {
        path: path.to_path_buf(),
        source,
    })?;
    let doc: Value = serde_json::from_str(&text).map_err(|source| BenchError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    states_of(&doc, model).map_err(|source| BenchError::States {
        path: path.to_path_buf(),
        source,
    })
}

/// The states of a states file's document.
fn states_of(doc: &Value, model: &Model<NJ>) -> Result<Vec<BenchState>, StatesError> {
    if doc["format"] != "dcmwalk-bench-states/1" {
        return Err(StatesError::Format(doc["format"].to_string()));
    }
    check_joint_names(doc, model)?;
    let states = doc["states"].as_array().ok_or(StatesError::NoStates)?;
    let out = states
        .iter()
        .map(bench_state)
        .collect::<Result<Vec<_>, _>>()?;
    if out.is_empty() {
        return Err(StatesError::Empty);
    }
    Ok(out)
}

/// The states file's joint names are the model's, in its order.
fn check_joint_names(doc: &Value, model: &Model<NJ>) -> Result<(), StatesError> {
    let names = doc["joint_names"].as_array().ok_or(StatesError::NoNames)?;
    if names.len() != NJ {
        return Err(StatesError::NameCount(names.len(), NJ));
    }
    for (k, n) in names.iter().enumerate() {
        let n = n.as_str().ok_or(StatesError::NameType)?;
        let j = model.joint_index(n).map_err(StatesError::Joint)?;
        if j != k {
            return Err(StatesError::Order {
                name: n.into(),
                at: k,
                index: j,
            });
        }
    }
    Ok(())
}

/// `s[key]`: `len` numbers.
fn numbers(s: &Value, key: &str, len: usize) -> Result<Vec<f64>, StatesError> {
    let a = s[key]
        .as_array()
        .ok_or_else(|| StatesError::Missing(key.into()))?;
    if a.len() != len {
        return Err(StatesError::Length {
            key: key.into(),
            got: a.len(),
            want: len,
        });
    }
    a.iter()
        .map(|x| x.as_f64().ok_or_else(|| StatesError::NotNumber(key.into())))
        .collect()
}

/// One state of the file.
fn bench_state(s: &Value) -> Result<BenchState, StatesError> {
    let v3 = |x: &[f64]| DVec3::new(x[0], x[1], x[2]);
    let q = numbers(s, "quat_base_w", 4)?;
    let state = RobotState::<NJ> {
        r_base_w: v3(&numbers(s, "r_base_w", 3)?),
        quat_base_w: DQuat::from_xyzw(q[0], q[1], q[2], q[3]),
        theta: SVector::from_column_slice(&numbers(s, "theta", NJ)?),
        v_base_w: v3(&numbers(s, "v_base_w", 3)?),
        omega_base_w: v3(&numbers(s, "omega_base_w", 3)?),
        theta_dot: SVector::from_column_slice(&numbers(s, "theta_dot", NJ)?),
    };
    let mut qdd = SVector::<f64, NV>::zeros();
    for (k, x) in numbers(s, "a_base_w", 3)?
        .into_iter()
        .chain(numbers(s, "alpha_base_w", 3)?)
        .chain(numbers(s, "theta_ddot", NJ)?)
        .enumerate()
    {
        qdd[k] = x;
    }
    Ok(BenchState { state, qdd })
}

/// Times `reps` calls of `f(i)` (i cycling over `n` states) after `warmup` untimed calls, each
/// call between two clock reads (as benches/peers/common.hpp `time_calls`).
fn time_calls(name: &str, n: usize, reps: usize, warmup: usize, mut f: impl FnMut(usize)) -> Value {
    for k in 0..warmup {
        f(k % n);
    }
    let mut ns = Vec::with_capacity(reps);
    for k in 0..reps {
        let t0 = Instant::now();
        f(k % n);
        ns.push(t0.elapsed().as_nanos() as u64);
    }
    stats(name, &mut ns)
}

/// What every kernel row times: the states, the model, the sample counts.
struct KernelRun<'a> {
    model: &'a Model<NJ>,
    st: &'a [BenchState],
    reps: usize,
    warmup: usize,
}

impl KernelRun<'_> {
    /// One row: `f(i, d)` *alone* (after an untimed `kinematics` of state `i`) and *from (q, v)*
    /// (`kinematics` + `f`, both timed).
    fn row(
        &self,
        d: &mut Data<NJ, NV>,
        (name, peer, note): (&str, &str, &str),
        mut f: impl FnMut(usize, &mut Data<NJ, NV>),
    ) -> Value {
        let (model, st, n) = (self.model, self.st, self.st.len());
        let mut ns = Vec::with_capacity(self.reps);
        for k in 0..(self.warmup + self.reps) {
            let i = k % n;
            rbd::kinematics(model, d, &st[i].state);
            let t0 = Instant::now();
            f(i, d);
            let dt = t0.elapsed().as_nanos() as u64;
            if k >= self.warmup {
                ns.push(dt);
            }
        }
        let alone = stats(&format!("{name} (after kinematics)"), &mut ns);
        let full = time_calls(
            &format!("kinematics + {name}"),
            n,
            self.reps,
            self.warmup,
            |i| {
                rbd::kinematics(model, d, black_box(&st[i].state));
                f(i, d);
            },
        );
        json!({"name": name, "peer": peer, "note": note, "alone": alone, "from_state": full})
    }

    /// A row timed from the state only (no *alone* figure).
    fn row_from_state(
        &self,
        (name, peer, note): (&str, &str, &str),
        f: impl FnMut(usize),
    ) -> Value {
        let t = time_calls(name, self.st.len(), self.reps, self.warmup, f);
        json!({"name": name, "peer": peer, "note": note, "alone": Value::Null, "from_state": t})
    }
}

/// The per-kernel rows with an *alone* figure (after kinematics) and their from-(q, v) figure.
fn kernel_rows(k: &KernelRun<'_>, fid: &[FrameId], d: &mut Data<NJ, NV>) -> Vec<Value> {
    let model = k.model;
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    let mut bias = [SVector::<f64, 6>::zeros(); 4];
    let none: [(FrameId, SVector<f64, 6>); 0] = [];
    let mut rows = vec![k.row(d, ("frame_jacobian x4", "frame_jacobians_4",
        "Pinocchio: computeJointJacobians(q) (a placement pass) + 4 getFrameJacobian; ours reads the poses of kinematics, which also does velocities and biases"),
        |_, dd| {
            for (f, j) in fid.iter().zip(js.iter_mut()) {
                rbd::frame_jacobian(model, dd, *f, j);
            }
            black_box(&js);
        })];
    rows.push(k.row(
        d,
        (
            "frame_bias_acceleration x4",
            "fk_qva_classical_acc_4",
            "same work: FK with velocities at a = 0 + 4 classical frame accelerations",
        ),
        |_, dd| {
            for (f, b) in fid.iter().zip(bias.iter_mut()) {
                *b = rbd::frame_bias_acceleration(model, dd, *f);
            }
            black_box(&bias);
        },
    ));
    rows.push(k.row(d, ("crba", "crba",
        "Pinocchio crba(q) does its own placement pass (no velocities) and fills the upper triangle; ours the full symmetric M after kinematics"),
        |_, dd| {
            rbd::crba(model, dd);
            black_box(&dd.mass_matrix);
        }));
    rows.push(k.row(
        d,
        (
            "rnea",
            "rnea",
            "same work: τ(q, v, a); ours in usual (world) coordinates, no external wrench",
        ),
        |i, dd| {
            black_box(*rbd::rnea(model, dd, &k.st[i].qdd, &none));
        },
    ));
    rows.push(k.row(
        d,
        (
            "nonlinear_effects",
            "nle",
            "same work: c + g (ours = RNEA at qdd = 0)",
        ),
        |_, dd| {
            black_box(*rbd::nonlinear_effects(model, dd));
        },
    ));
    rows.push(k.row(d, ("centroidal", "dccrba",
        "different quantities: ours A_M (quasi-velocities, method.md (8)), c_m, İ_C, J_Cθ and the CoM; Pinocchio dccrba A_G and Ȧ_G (usual coordinates)"),
        |_, dd| {
            rbd::centroidal(model, dd);
            black_box(&dd.centroidal);
        }));
    rows.push(k.row(
        d,
        (
            "com",
            "com_qv",
            "ours also gives the CoM bias acceleration and the subtree sums of the CoM Jacobian",
        ),
        |_, dd| {
            rbd::com(model, dd);
            black_box(dd.r_com_w);
        },
    ));
    rows
}

/// Like for like with Pinocchio's position-only calls: our placement pass (`placements`,
/// kinematics at zero velocity) + the kernel, from q.
fn from_q_rows(k: &KernelRun<'_>, fid: &[FrameId], d: &mut Data<NJ, NV>) -> Vec<Value> {
    let (model, st) = (k.model, k.st);
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    let placements = k.row_from_state(("placements", "fk_q",
        "from q: poses, axes, CoM positions and world inertias (velocities zero); Pinocchio forwardKinematics(q): joint placements"),
        |i| rbd::placements(model, d, black_box(&st[i].state)));
    let fj4 = k.row_from_state(
        (
            "frame_jacobian x4 from q",
            "frame_jacobians_4",
            "from q, the same inputs and work as Pinocchio's: placements + 4 frame Jacobians",
        ),
        |i| {
            rbd::placements(model, d, black_box(&st[i].state));
            for (f, j) in fid.iter().zip(js.iter_mut()) {
                rbd::frame_jacobian(model, d, *f, j);
            }
            black_box(&js);
        },
    );
    let crba_q = k.row_from_state(("crba from q", "crba",
        "from q, the same inputs as Pinocchio's crba(q): placements + crba (ours fills the full symmetric M)"), |i| {
        rbd::placements(model, d, black_box(&st[i].state));
        rbd::crba(model, d);
        black_box(&d.mass_matrix);
    });
    vec![placements, fj4, crba_q]
}

/// The full per-tick sequence (kinematics, 4 × (Jacobian + bias), CRBA, NLE, centroidal), as
/// the rows of both Pinocchio sequences.
fn tick_sequence_rows(k: &KernelRun<'_>, fid: &[FrameId], d: &mut Data<NJ, NV>) -> Vec<Value> {
    let (model, st) = (k.model, k.st);
    let mut js = [SMatrix::<f64, 6, NV>::zeros(); 4];
    let mut bias = [SVector::<f64, 6>::zeros(); 4];
    let seq = time_calls("per-tick sequence", st.len(), k.reps, k.warmup, |i| {
        rbd::kinematics(model, d, black_box(&st[i].state));
        for ((f, j), b) in fid.iter().zip(js.iter_mut()).zip(bias.iter_mut()) {
            rbd::frame_jacobian(model, d, *f, j);
            *b = rbd::frame_bias_acceleration(model, d, *f);
        }
        rbd::crba(model, d);
        black_box(*rbd::nonlinear_effects(model, d));
        rbd::centroidal(model, d); // includes com
        black_box((&js, &bias, &d.mass_matrix, &d.centroidal));
    });
    vec![
        json!({"name": "per-tick sequence", "peer": "tick",
            "note": "kinematics, 4 × (Jacobian + bias), CRBA, NLE, centroidal (reuses CRBA's subtree inertias, includes the CoM); Pinocchio: each call as a user writes it",
            "alone": Value::Null, "from_state": seq.clone()}),
        json!({"name": "per-tick sequence", "peer": "tick_reuse",
            "note": "the same against Pinocchio without redundant work (one dccrba for A_G, Ȧ_G and the CoM)",
            "alone": Value::Null, "from_state": seq}),
    ]
}

fn print_kernels(doc: &Value) {
    println!(
        "{:<32} {:>12} {:>12} {:>12} {:>12}",
        "kernel (µs)", "alone p50", "from q,v p50", "p99", "Pinocchio row"
    );
    for r in doc["kernels"].as_array().into_iter().flatten() {
        println!(
            "{:<32} {:>12.3} {:>12.3} {:>12.3} {:>12}",
            r["name"].as_str().unwrap_or("?"),
            us(&r["alone"], "median_ns"),
            us(&r["from_state"], "median_ns"),
            us(&r["from_state"], "p99_ns"),
            r["peer"].as_str().unwrap_or("?")
        );
    }
    println!(
        "timer overhead: median {:.0} ns (included in every figure)",
        doc["timer_overhead"]["median_ns"]
            .as_f64()
            .unwrap_or(f64::NAN)
    );
}

pub fn run_kernels(
    cli: &Cli,
    states: &Path,
    reps: Option<usize>,
    warmup: usize,
    out: &Path,
    model: &Model<NJ>,
    pin: &Value,
) -> Result<(), BenchError> {
    let reps = reps.unwrap_or(if cli.quick { 5_000 } else { 50_000 });
    let st = read_states(states, model)?;
    // The peers' four frames: the soles and HOAP-2's hand frames (benches/peers).
    let spec = hoap2_spec(model)?;
    let [r_sole, l_sole] = &spec.feet().names;
    let fid = [r_sole.as_str(), l_sole.as_str(), "r_hand_ee", "l_hand_ee"]
        .iter()
        .map(|f| model.frame_id(f))
        .collect::<Result<Vec<FrameId>, _>>()?;
    let mut d = Data::<NJ, NV>::new(model);
    let k = KernelRun {
        model,
        st: &st,
        reps,
        warmup,
    };
    let timer = time_calls("timer_overhead", st.len(), reps, warmup, |_| {});
    // Row order of the report: kinematics, the per-kernel rows, from q, the tick sequence.
    let mut rows = vec![k.row_from_state(("kinematics", "fk_qva",
        "ours also gives every body's classical acceleration at qdd = 0 (bias), world inertias and CoM positions; Pinocchio's forwardKinematics(q, v, a) propagates the given a"),
        |i| rbd::kinematics(model, &mut d, black_box(&st[i].state)))];
    let per_kernel = kernel_rows(&k, &fid, &mut d);
    let (crba_at, rest) = per_kernel.split_at(3);
    rows.extend_from_slice(crba_at);
    rows.extend(from_q_rows(&k, &fid, &mut d));
    rows.extend_from_slice(rest);
    rows.extend(tick_sequence_rows(&k, &fid, &mut d));
    let doc = json!({
        "format": "dcmwalk-bench-kernels/1",
        "pinning": pin,
        "states": st.len(),
        "states_file": states.display().to_string(),
        "reps": reps,
        "warmup": warmup,
        "timer_overhead": timer,
        "kernels": rows,
    });
    write_json(out, &doc)?;
    print_kernels(&doc);
    println!("wrote {}", out.display());
    Ok(())
}
