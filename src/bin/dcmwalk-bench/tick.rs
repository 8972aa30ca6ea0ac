//! `dcmwalk-bench tick`: the tick latency over the recorded walks (plain, per stage, with the
//! estimator), the paired comparisons (`pairs.rs`) and the steer ticks (`steer.rs`), one JSON
//! document and a printed table (docs/bench.md "How each figure is taken").

use crate::error::BenchError;
use crate::recording::{estimator, measurements, new_controller, record, Recording};
use crate::{clock_overhead, pairs, print_row, stats, steer, write_json, Cli, NJ, STAGES};
use dcmwalk::controller::{Scenario, StageClock, TickStage};
use dcmwalk::estimate::{update as estimate_update, Measurements};
use dcmwalk::model::Model;
use dcmwalk::plan::Support;
use serde_json::{json, Value};
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Monotonic clock of the per-stage breakdown: the time since the previous mark, per stage.
struct MonoClock {
    last: Instant,
    stage_ns: [u64; 6],
}

impl StageClock for MonoClock {
    #[inline(always)]
    fn mark(&mut self, stage: TickStage) {
        let now = Instant::now();
        if let Some(x) = self.stage_ns.get_mut(stage as usize) {
            *x = (now - self.last).as_nanos() as u64;
        }
        self.last = now;
    }
}

/// Per-tick samples of one replay variant, split by support and scenario.
#[derive(Default)]
struct Samples {
    total: Vec<u64>,
    support: Vec<Support>,
    scenario: Vec<usize>,
    stage: [Vec<u64>; 6],
}

impl Samples {
    /// Empty sample vectors with room for `n_ticks` (the stage vectors stay empty).
    fn with_capacity(n_ticks: usize) -> Self {
        Samples {
            total: Vec::with_capacity(n_ticks),
            support: Vec::with_capacity(n_ticks),
            scenario: Vec::with_capacity(n_ticks),
            ..Default::default()
        }
    }
}

/// Replays the recordings (cycling, a fresh controller per pass) until `n_ticks` ticks are
/// timed, plain or through `tick_timed` (`staged`).
fn replay(
    model: &Model<NJ>,
    recs: &[Recording],
    n_ticks: usize,
    staged: bool,
) -> Result<Samples, BenchError> {
    let mut out = Samples::with_capacity(n_ticks);
    if staged {
        for v in out.stage.iter_mut() {
            v.reserve(n_ticks);
        }
    }
    let mut clock = MonoClock {
        last: Instant::now(),
        stage_ns: [0; 6],
    };
    'passes: loop {
        for (ri, rec) in recs.iter().enumerate() {
            let mut c = new_controller(model, rec.scenario, &rec.state0)?;
            for (t, s, sup) in &rec.ticks {
                if out.total.len() >= n_ticks {
                    break 'passes;
                }
                let t0 = Instant::now();
                let res = if staged {
                    clock.last = t0;
                    c.tick_timed(*t, black_box(s), &mut clock)
                } else {
                    c.tick(*t, black_box(s))
                };
                let dt = t0.elapsed().as_nanos() as u64;
                res.map_err(|source| BenchError::Tick {
                    what: format!("replay {}", rec.name),
                    t: *t,
                    source,
                })?;
                black_box(&c.report().tau);
                out.total.push(dt);
                out.support.push(*sup);
                out.scenario.push(ri);
                if staged {
                    for (v, &x) in out.stage.iter_mut().zip(clock.stage_ns.iter()) {
                        v.push(x);
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Like `replay` (plain ticks), each tick preceded by one estimator `update` (default config)
/// whose state the tick takes; both inside the timed interval.
fn replay_estimated(
    model: &Model<NJ>,
    recs: &[Recording],
    meas: &[Vec<Measurements<NJ>>],
    n_ticks: usize,
) -> Result<Samples, BenchError> {
    let mut out = Samples::with_capacity(n_ticks);
    let mut est = estimator(model)?;
    'passes: loop {
        for (ri, rec) in recs.iter().enumerate() {
            let mut c = new_controller(model, rec.scenario, &rec.state0)?;
            est.reset(rec.state0.r_base_w, rec.state0.quat_base_w);
            for ((t, _, sup), m) in rec.ticks.iter().zip(&meas[ri]) {
                if out.total.len() >= n_ticks {
                    break 'passes;
                }
                let t0 = Instant::now();
                let what = || format!("replay {} (estimated)", rec.name);
                let res = match estimate_update(model, &mut est, black_box(m)) {
                    Ok(e) => c.tick(*t, &e.state).map_err(|source| BenchError::Tick {
                        what: what(),
                        t: *t,
                        source,
                    }),
                    Err(source) => Err(BenchError::Estimate {
                        what: what(),
                        t: *t,
                        source,
                    }),
                };
                let dt = t0.elapsed().as_nanos() as u64;
                res?;
                black_box(&c.report().tau);
                out.total.push(dt);
                out.support.push(*sup);
                out.scenario.push(ri);
            }
        }
    }
    Ok(out)
}

fn select(v: &[u64], keep: impl Fn(usize) -> bool) -> Vec<u64> {
    v.iter()
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .map(|(_, &x)| x)
        .collect()
}

/// Stats of `v` for all ticks, double support, single support and per scenario.
fn split_stats(name: &str, v: &[u64], s: &Samples, recs: &[Recording]) -> Value {
    let mut o = serde_json::Map::new();
    o.insert("all".into(), stats(name, &mut v.to_vec()));
    o.insert(
        "double_support".into(),
        stats(name, &mut select(v, |i| s.support[i] == Support::Both)),
    );
    o.insert(
        "single_support".into(),
        stats(name, &mut select(v, |i| s.support[i] != Support::Both)),
    );
    for (ri, r) in recs.iter().enumerate() {
        o.insert(
            r.name.into(),
            stats(name, &mut select(v, |i| s.scenario[i] == ri)),
        );
    }
    Value::Object(o)
}

/// The recorded walks as the JSON document names them.
fn recorded_rows(recs: &[Recording]) -> Vec<Value> {
    recs.iter()
        .map(|r| {
            let ds = r.ticks.iter().filter(|x| x.2 == Support::Both).count();
            json!({"name": r.name, "ticks": r.ticks.len(), "double_support": ds,
                "single_support": r.ticks.len() - ds, "steps": r.steps,
                "plan_finished": r.finished, "dcm_error_max_m": r.dcm_error_max_m})
        })
        .collect()
}

/// `dcmwalk-bench tick`: records the walks, replays them (plain, staged, estimated), the
/// paired comparisons and the steer ticks; writes `out` and prints the table.
pub fn run_tick(
    cli: &Cli,
    ticks: Option<usize>,
    out: &Path,
    model: &Model<NJ>,
    pin: &Value,
) -> Result<(), BenchError> {
    let n_ticks = ticks.unwrap_or(if cli.quick { 20_000 } else { 200_000 });
    let t_rec = Instant::now();
    let recs = vec![
        record(model, "flat", Scenario::Flat)?,
        record(model, "stairs", Scenario::Stairs)?,
    ];
    println!(
        "recorded {} in {:.1} s",
        recs.iter()
            .map(|r| format!("{} {} ticks", r.name, r.ticks.len()))
            .collect::<Vec<_>>()
            .join(", "),
        t_rec.elapsed().as_secs_f64()
    );
    let (clk_med, clk_mean) = clock_overhead(if cli.quick { 100_000 } else { 1_000_000 });
    // Warm-up: one short untimed pass.
    replay(model, &recs, 2000, false)?;
    let plain = replay(model, &recs, n_ticks, false)?;
    let staged = replay(model, &recs, n_ticks, true)?;
    let meas: Vec<_> = recs.iter().map(|r| measurements(model, r)).collect();
    let estimated = replay_estimated(model, &recs, &meas, n_ticks)?;
    let pairs = pairs::run_pairs(model, &recs, &meas, cli.quick)?;
    let steer = steer::run(model, cli.quick)?;
    let mut stages = serde_json::Map::new();
    for (k, (_, name)) in STAGES.iter().enumerate() {
        let s = split_stats(name, &staged.stage[k], &staged, &recs);
        stages.insert((*name).into(), s);
    }
    let doc = json!({
        "format": "dcmwalk-bench-tick/1",
        "pinning": pin,
        "clock": {"source": "std::time::Instant (CLOCK_MONOTONIC)",
            "read_overhead_median_ns": clk_med, "read_overhead_mean_ns": clk_mean},
        "recorded": recorded_rows(&recs),
        "ticks": n_ticks,
        "tick": split_stats("tick", &plain.total, &plain, &recs),
        "tick_timed_total": split_stats("tick_timed (with 7 clock reads)", &staged.total,
            &staged, &recs),
        "tick_estimated": split_stats("tick_estimated (estimator update + tick)",
            &estimated.total, &estimated, &recs),
        "stages": Value::Object(stages),
        "pairs": pairs,
        "steer": steer,
    });
    write_json(out, &doc)?;
    println!("clock read (Instant::now): median {clk_med:.0} ns, mean {clk_mean:.1} ns");
    print_tick(&doc);
    pairs::print_pairs(&doc["pairs"]);
    steer::print(&doc["steer"]);
    println!("wrote {}", out.display());
    Ok(())
}

/// The tick table: by support and walk, timed, estimated, per stage.
fn print_tick(doc: &Value) {
    println!(
        "{:<34} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "tick (µs)", "n", "p50", "p99", "p99.9", "p99.99", "max"
    );
    for key in ["all", "double_support", "single_support", "flat", "stairs"] {
        print_row(&format!("tick {key}"), &doc["tick"][key]);
    }
    print_row("tick_timed all", &doc["tick_timed_total"]["all"]);
    print_row("tick_estimated all", &doc["tick_estimated"]["all"]);
    for (_, name) in STAGES {
        print_row(&format!("  stage {name}"), &doc["stages"][name]["all"]);
    }
}
