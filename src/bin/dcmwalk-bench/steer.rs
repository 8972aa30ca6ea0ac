//! The steer ticks of `dcmwalk-bench tick` (docs/bench.md "Steer ticks"): the library runtime
//! (`dcmwalk::runtime::Runtime::step`: supervisor, ground-truth state, at most one step command,
//! controller — the daemon's tick without its IPC) in closed loop with the model plant over the
//! paper's flat walk, with step commands on three schedules, every step timed:
//! - `override`: every 250 ms an override with the plan's own footsteps still to come (each
//!   receipt validates and re-plans the rest of the walk, the walk itself unchanged);
//! - `append`: 50 ms before the last touch-down, four footsteps after the planned ones (its
//!   safe point is that touch-down, where the DCM comes to rest: the longest first blend);
//! - `velocity`: the velocity mode from 0.5 s, a stop at 5 s (re-planned at each touch-down,
//!   inside the tick that swaps the plan in).
//!
//! A tick is a *receipt* when it takes a command, a *swap* when the plan it samples changed
//! (a pending plan swapped in, the velocity mode's next footsteps planned), else *plain*. Each
//! schedule runs `repeats` times (the closed loop is deterministic) and each tick keeps its
//! fastest run, so a preemption of one run does not pass for a slow tick; the worst receipt
//! or swap is the steer tick's worst case, beside the plain step's figures.

use crate::error::BenchError;
use crate::recording::{contacts, hoap2_spec, initial_state, sole_frame_ids};
use crate::{print_row, stats, NJ, NV};
use dcmwalk::controller::{ControllerConfig, Scenario};
use dcmwalk::estimate::EstimatorConfig;
use dcmwalk::model::Model;
use dcmwalk::plan::replan::{SteerState, StepCommand, StepMode, MAX_COMMAND_STEPS};
use dcmwalk::plan::Footstep;
use dcmwalk::rbd::RobotState;
use dcmwalk::runtime::{BaseTruth, EstimatorKind, Runtime, RuntimeConfig, Sensors, StepInput};
use dcmwalk::sim::{integrate, ModelPlant};
use nalgebra::SVector;
use serde_json::{json, Value};
use std::time::Instant;

/// The command offered before tick `k` (plan time `t`) of a schedule, if any.
type Schedule = fn(&Runtime<NJ, NV>, u64, f64) -> Option<StepCommand>;

const SCHEDULES: [(&str, Schedule); 3] = [
    ("override", override_every_250_ms),
    ("append", append_before_last_touchdown),
    ("velocity", velocity_then_stop),
];

/// Ticks at most per run (20 s).
const MAX_TICKS: u64 = 20_000;
const DT: f64 = 1e-3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Plain,
    Receipt,
    Swap,
}

/// One run of a schedule.
struct Run {
    ns: Vec<u64>,
    kind: Vec<Kind>,
    commands: usize,
    refused: usize,
    steps: usize,
    finished: bool,
}

/// Override with the footsteps of the running plan after its next safe point.
fn override_every_250_ms(rt: &Runtime<NJ, NV>, k: u64, t: f64) -> Option<StepCommand> {
    let plan = rt.controller().current_plan();
    if k < 300 || !(k - 300).is_multiple_of(250) || t > plan.duration() - 0.8 {
        return None;
    }
    let rest = plan.footsteps().get(plan.next_safe_point(t).committed..)?;
    let mut cmd = StepCommand::new(k, StepMode::Override);
    for f in rest.iter().take(MAX_COMMAND_STEPS) {
        cmd.push(*f);
    }
    (cmd.n > 0).then_some(cmd)
}

/// Four 5 cm steps after the planned ones, 50 ms before the last touch-down.
fn append_before_last_touchdown(rt: &Runtime<NJ, NV>, k: u64, t: f64) -> Option<StepCommand> {
    let plan = rt.controller().current_plan();
    let last = plan.swings().last()?;
    let due = t + DT > last.t_touch - 0.05 && t <= last.t_touch - 0.05;
    let steps = plan.footsteps();
    let (a, b) = match steps {
        [.., a, b] if due && rt.controller().steering().seq == 0 => (*a, *b),
        _ => return None,
    };
    let mut cmd = StepCommand::new(k, StepMode::Append);
    for i in 1..=4 {
        let like = if i % 2 == 1 { a } else { b };
        let side = if i % 2 == 1 { b.side.other() } else { b.side };
        let mut r = like.r_sole_w;
        r.x = b.r_sole_w.x + 0.05 * i as f64;
        cmd.push(Footstep {
            side,
            r_sole_w: r,
            yaw: like.yaw,
        });
    }
    Some(cmd)
}

/// The velocity mode at 0.5 s (8 cm/s, turning 0.15 rad/s), a stop at 5 s.
fn velocity_then_stop(_: &Runtime<NJ, NV>, k: u64, _: f64) -> Option<StepCommand> {
    match k {
        500 => Some(StepCommand::new(
            1,
            StepMode::Velocity {
                v_x: 0.08,
                v_y: 0.0,
                yaw_rate: 0.15,
            },
        )),
        5000 => Some(StepCommand::new(2, StepMode::Stop)),
        _ => None,
    }
}

/// The sample of plant state `s` at tick `seq` (exact base, measured joints, soles in contact).
fn sensors(seq: u64, t: f64, s: &RobotState<NJ>) -> Sensors<NJ> {
    Sensors {
        seq,
        t_sim: t,
        q: s.theta.into(),
        qd: s.theta_dot.into(),
        gt: BaseTruth {
            r_base_w: s.r_base_w,
            quat_base_w: s.quat_base_w,
            v_base_w: s.v_base_w,
            omega_base_w: s.omega_base_w,
        },
        contact_r: true,
        contact_l: true,
        ..Sensors::default()
    }
}

/// The runtime of the flat walk on ground truth, set up on `s0` (the daemon's defaults: the
/// robust gains, HOAP-2's safety).
fn runtime(model: &Model<NJ>, s0: &RobotState<NJ>) -> Result<Runtime<NJ, NV>, BenchError> {
    let spec = hoap2_spec(model)?;
    let cfg = RuntimeConfig {
        safety: spec.safety(),
        period_s: DT,
        allow_seq_gaps: false,
        estimator: EstimatorKind::GroundTruth,
        estimator_config: EstimatorConfig::default(),
    };
    let ctrl = ControllerConfig {
        scenario: Scenario::Flat,
        ..ControllerConfig::default()
    };
    Ok(Runtime::new(&spec, ctrl, cfg, &sensors(0, 0.0, s0))?)
}

/// What identifies the plan a tick samples (a swap changes it).
fn plan_key(rt: &Runtime<NJ, NV>) -> (u64, usize) {
    let p = rt.controller().current_plan();
    (p.duration().to_bits(), p.n_steps())
}

/// One closed-loop run of `schedule`, every step timed, until the walk has rested 0.5 s after
/// its last command (or [`MAX_TICKS`]).
fn run_schedule(
    model: &Model<NJ>,
    name: &'static str,
    schedule: Schedule,
) -> Result<Run, BenchError> {
    let s0 = initial_state(model, Scenario::Flat)?;
    let mut rt = runtime(model, &s0)?;
    let soles = sole_frame_ids(model)?;
    let mut plant = ModelPlant::<NJ, NV>::new(model);
    let (mut s, mut key, mut last_cmd) = (s0, plan_key(&rt), 0.0);
    let mut run = Run {
        ns: Vec::new(),
        kind: Vec::new(),
        commands: 0,
        refused: 0,
        steps: 0,
        finished: false,
    };
    for k in 0..MAX_TICKS {
        let t = k as f64 * DT;
        let cmd = schedule(&rt, k, t);
        let sample = sensors(k + 1, t, &s);
        let t0 = Instant::now();
        if let Some(c) = &cmd {
            rt.offer_step(&StepInput::Command(*c));
        }
        let tau = rt.step(&sample).tau;
        run.ns.push(t0.elapsed().as_nanos() as u64);
        if let Some(fault) = rt.tick_fault() {
            return Err(BenchError::Fault {
                what: name,
                t,
                fault,
            });
        }
        let now = plan_key(&rt);
        run.kind.push(match (cmd.is_some(), now != key) {
            (true, _) => Kind::Receipt,
            (false, true) => Kind::Swap,
            _ => Kind::Plain,
        });
        key = now;
        if cmd.is_some() {
            run.commands += 1;
            last_cmd = t;
            let refused = matches!(rt.record().steer.state, SteerState::Refused { .. });
            run.refused += refused as usize;
        }
        let r = rt.controller().report();
        (run.steps, run.finished) = (r.step, r.finished);
        if r.finished && t > last_cmd + 0.5 {
            break;
        }
        let qdd = plant
            .qdd(model, &s, &SVector::from(tau), contacts(r.support, &soles))
            .ok_or(BenchError::Singular { what: name, t })?;
        integrate(&mut s, &qdd, DT);
    }
    Ok(run)
}

/// Each tick's fastest time over `runs` of one schedule (the same ticks each run).
fn fastest(runs: &[Run]) -> Vec<u64> {
    let n = runs.iter().map(|r| r.ns.len()).min().unwrap_or(0);
    (0..n)
        .map(|i| runs.iter().map(|r| r.ns[i]).min().unwrap_or(0))
        .collect()
}

/// The steer rows: every schedule `repeats` times (2 with `quick`, else 3).
pub fn run(model: &Model<NJ>, quick: bool) -> Result<Value, BenchError> {
    let repeats = if quick { 2 } else { 3 };
    let mut by_kind: [Vec<u64>; 3] = Default::default();
    let mut schedules = Vec::new();
    let mut worst = json!(null);
    let mut worst_ns = 0;
    for (name, schedule) in SCHEDULES {
        let runs = (0..repeats)
            .map(|_| run_schedule(model, name, schedule))
            .collect::<Result<Vec<_>, _>>()?;
        let ns = fastest(&runs);
        let r0 = &runs[0];
        for (i, (&x, &kind)) in ns.iter().zip(&r0.kind).enumerate() {
            by_kind[kind as usize].push(x);
            if kind != Kind::Plain && x > worst_ns {
                worst_ns = x;
                let k = if kind == Kind::Receipt {
                    "receipt"
                } else {
                    "swap"
                };
                worst = json!({"kind": k, "schedule": name, "t": i as f64 * DT, "ns": x});
            }
        }
        let swaps = r0.kind.iter().filter(|&&k| k == Kind::Swap).count();
        schedules.push(
            json!({"name": name, "ticks": ns.len(), "commands": r0.commands,
            "refused": r0.refused, "swaps": swaps, "steps": r0.steps, "finished": r0.finished}),
        );
    }
    let [plain, receipt, swap] = by_kind;
    Ok(json!({
        "repeats": repeats,
        "schedules": schedules,
        "plain": stats("runtime step, no command", &mut plain.clone()),
        "receipt": stats("steer tick: a command taken", &mut receipt.clone()),
        "swap": stats("steer tick: a plan swapped in", &mut swap.clone()),
        "worst": worst,
    }))
}

/// The printed steer rows.
pub fn print(doc: &Value) {
    print_row("runtime step, no command", &doc["plain"]);
    print_row("steer tick: a command taken", &doc["receipt"]);
    print_row("steer tick: a plan swapped in", &doc["swap"]);
    let w = &doc["worst"];
    let text = |v: &Value| v.as_str().unwrap_or("?").to_string();
    println!(
        "worst steer tick: {:.2} µs (a {} of the {} schedule at t = {:.3} s)",
        w["ns"].as_f64().unwrap_or(f64::NAN) / 1e3,
        text(&w["kind"]),
        text(&w["schedule"]),
        w["t"].as_f64().unwrap_or(f64::NAN)
    );
    for s in doc["schedules"].as_array().into_iter().flatten() {
        println!(
            "  {}: {} ticks, {} commands ({} refused), {} swaps, {} steps, finished {}",
            text(&s["name"]),
            s["ticks"],
            s["commands"],
            s["refused"],
            s["swaps"],
            s["steps"],
            s["finished"]
        );
    }
}
