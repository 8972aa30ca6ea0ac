//! The end of a run: the exit's message, the telemetry flushed, `SUMMARY {json}` on stdout
//! (docs/daemon.md "Deadline accounting, SUMMARY and SNAPSHOT").

use crate::config::LoopMode;
use crate::histogram;
use crate::run_loop::{Daemon, Exit};
use dcmwalk::controller::Controller;
use dcmwalk::runtime::Fault;
use std::process::ExitCode;

/// Figures of the run, printed as the last line `SUMMARY {json}`.
#[derive(serde::Serialize, Default)]
struct Summary {
    exit: &'static str,
    exit_code: u8,
    ticks: u64,
    first_fault: Option<String>,
    first_fault_code: u32,
    first_fault_seq: u64,
    faulted_ticks: u64,
    compute: Option<histogram::Summary>,
    wake: Option<histogram::Summary>,
    overruns: u64,
    misses: u64,
    gap_max_us: f64,
    interrupts: u64,
    period_us: u64,
    mode: &'static str,
    heap_in_loop: u64,
    slab_in_loop: u64,
    /// Kept for the harness readers (walk.py): = `heap_in_loop`.
    allocations_in_ticks: u64,
    telemetry_rows: u64,
    telemetry_dropped: u64,
    events_dropped: u64,
    /// Step commands that waited a tick or more (at most one is taken per tick).
    steer_deferred: u64,
    z_bar_m: f64,
    omega_x: f64,
    plan_duration_s: f64,
    /// Footsteps planned at the end, counted across re-plans (the setup plan's count when no
    /// tick ran).
    plan_steps: usize,
    final_step: usize,
    plan_finished: bool,
}

/// The plan's facts of the setup, for the log and the SUMMARY.
pub struct PlanFacts {
    pub z_bar: f64,
    pub omega_x: f64,
    pub duration_s: f64,
    pub steps: usize,
}

impl PlanFacts {
    pub fn of<const NJ: usize, const NV: usize>(c: &Controller<NJ, NV>) -> Self {
        let (z_bar, omega_x) = c.z_bar();
        let (duration_s, steps) = c.plan().map_or((0.0, 0), |p| (p.duration(), p.n_steps()));
        Self {
            z_bar,
            omega_x,
            duration_s,
            steps,
        }
    }
}

/// What ended the loop, on stderr.
fn say_exit(exit: Exit, seq: u64, sample_timeout_ms: u64) {
    match exit {
        Exit::PlantMissing => eprintln!(
            "dcmwalkd: error: no sensor sample within {sample_timeout_ms} ms after seq {seq}: plant missing (dead or stalled), fault code {}; safe command sent",
            Fault::PlantMissing.code()
        ),
        Exit::Link(e) => eprintln!("dcmwalkd: error: iceoryx2 link failed after seq {seq}: {e}"),
        Exit::Signal => {
            eprintln!("dcmwalkd: terminated by signal after seq {seq}: safe command sent")
        }
        Exit::MaxTicks | Exit::PlantShutdown => {}
    }
}

/// After the loop: the exit's message, the telemetry flushed, `SUMMARY {json}` on stdout.
pub fn finish<const NJ: usize, const NV: usize>(
    d: Daemon<NJ, NV>,
    exit: Exit,
    mode: LoopMode,
    sample_timeout_ms: u64,
    period_us: u64,
    facts: &PlanFacts,
) -> ExitCode {
    let code = exit.code();
    let rt = &d.runtime;
    say_exit(exit, rt.last_seq().unwrap_or(0), sample_timeout_ms);
    let r = rt.controller().report();
    let snap = d.live.snapshot();
    let (telemetry_dropped, events_dropped) = d.sinks.dropped();
    let mut summary = Summary {
        exit: exit.name(),
        exit_code: code,
        ticks: snap.ticks,
        first_fault: rt.fault().map(|f| f.to_string()),
        first_fault_code: rt.fault().map_or(0, |f| f.code()),
        first_fault_seq: rt.first_fault_seq(),
        faulted_ticks: snap.faulted_ticks,
        compute: Some(snap.compute),
        wake: Some(snap.wake),
        overruns: snap.overruns,
        misses: snap.misses,
        gap_max_us: snap.gap_max_us,
        interrupts: snap.interrupts,
        period_us,
        mode: match mode {
            LoopMode::Lockstep => "lockstep",
            LoopMode::FreeRunning => "free-running",
        },
        heap_in_loop: snap.heap_in_loop,
        slab_in_loop: snap.slab_in_loop,
        allocations_in_ticks: snap.heap_in_loop,
        telemetry_dropped,
        events_dropped,
        steer_deferred: rt.record().steer_deferred,
        z_bar_m: facts.z_bar,
        omega_x: facts.omega_x,
        plan_duration_s: facts.duration_s,
        plan_steps: rt.plan_steps(),
        final_step: r.step,
        plan_finished: r.finished,
        ..Summary::default()
    };
    match d.sinks.finish() {
        Ok(n) => summary.telemetry_rows = n,
        Err(e) => eprintln!("dcmwalkd: error: {e}"),
    }
    eprintln!(
        "dcmwalkd: {}: {} ticks, {} missed periods (longest gap {:.1} ms), compute {}",
        exit.name(),
        summary.ticks,
        summary.misses,
        summary.gap_max_us * 1e-3,
        summary.compute.map(|c| c.to_string()).unwrap_or_default()
    );
    println!(
        "SUMMARY {}",
        serde_json::to_string(&summary).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    );
    ExitCode::from(code)
}
