//! Telemetry and log hand-off from the tick thread: fixed-size records into lock-free SPSC rings
//! (rtrb), drained by non-RT threads that write the CSV file and print rate-limited messages.
//! The tick only does `push` (no allocation, no lock, no I/O); a full ring is counted, never
//! waited on, and the count is reported at exit.

use crate::supervisor::Fault;
use dcmwalk::controller::TickReport;
use dcmwalk::plan::Support;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One tick of an `NJ`-joint robot as recorded.
#[derive(Clone, Copy, Debug)]
pub struct Record<const NJ: usize> {
    pub seq: u64,
    /// Plant time of the sample (s).
    pub t_sim: f64,
    /// 0 nominal, else [`Fault::code`].
    pub status: u32,
    /// `MODE_*` sent.
    pub mode: u32,
    pub compute_ns: u64,
    /// Free-running: wake-up minus deadline; lockstep: time spent waiting for the sample.
    pub wake_ns: u64,
    /// Periods missed between samples so far, and the longest gap so far (ns).
    pub misses: u64,
    pub gap_max_ns: u64,
    pub report: TickReport<NJ>,
    /// Base state used by the tick vs ground truth (`state_source`).
    pub base: BaseRecord,
    /// Base pose of the sample (world; quaternion x, y, z, w, base → world) and joint positions
    /// (rad): the MCAP writer's forward kinematics.
    pub r_base_w: [f64; 3],
    pub quat_base_w: [f64; 4],
    pub q: [f64; NJ],
    /// Steering status (columns `steer_*`, `step_*`, `landing_*`; docs/walking.md "Steering").
    pub steer: dcmwalk::plan::replan::SteerStatus,
}

/// The tick's base state and the simulator's ground truth, each `[r; quat xyzw; v; ω]`
/// (world), and the feet the estimator used as contacts (the plant's contact flags with the
/// ground-truth source). CSV columns `est_*`, `gt_*`, `est_contact_r/l`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaseRecord {
    pub est: [f64; 13],
    pub gt: [f64; 13],
    pub contact_r: bool,
    pub contact_l: bool,
}

const BASE_COLUMNS: [&str; 13] = [
    "r_x", "r_y", "r_z", "q_x", "q_y", "q_z", "q_w", "v_x", "v_y", "v_z", "w_x", "w_y", "w_z",
];

/// What the tick thread tells the logger.
#[derive(Clone, Copy, Debug)]
pub enum Event {
    Fault { seq: u64, fault: Fault },
    Overrun { seq: u64, compute_ns: u64 },
}

fn support_code(s: Support) -> u8 {
    match s {
        Support::Both => 0,
        Support::Left => 1,
        Support::Right => 2,
    }
}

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
    for c in [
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
    ] {
        h.push(c.into());
    }
    h.join(",")
}

/// One CSV row (empty fields for undefined CoP/margin/friction), in the columns of
/// [`header`]: the controller's report, then the base state, then steering and the stabilizer.
pub fn row<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    out.clear();
    row_report(r, out);
    row_base(r, out);
    row_steer(r, out);
}

/// `seq` … `tau_{NJ-1}`, `misses`, `gap_max_us`: the tick and the controller's report.
fn row_report<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    let p = &r.report;
    let _ = write!(
        out,
        "{},{:.6},{},{},{},{},{},{:.3},{:.3}",
        r.seq,
        r.t_sim,
        r.status,
        r.mode,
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
    for x in r.base.est.iter().chain(r.base.gt.iter()) {
        let _ = write!(out, ",{x:.9e}");
    }
    let _ = write!(
        out,
        ",{},{}",
        r.base.contact_r as u8, r.base.contact_l as u8
    );
}

/// `steer_seq` … `dcm_int_z`: steering status, the landing point, the stabilizer's flags and
/// the DCM integral.
fn row_steer<const NJ: usize>(r: &Record<NJ>, out: &mut String) {
    use std::fmt::Write as _;
    let p = &r.report;
    let b = crate::runtime::steer_fields(&r.steer);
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
    // The step adjustment: reason code, adjusted footstep, its touch-down, the capture's gap
    // (empty when none).
    let _ = write!(out, ",{}", p.adjust_reason.code());
    for x in p.adjust_footstep_w.iter().chain([&p.adjust_t_touch]) {
        if x.is_finite() {
            let _ = write!(out, ",{x:.6e}");
        } else {
            out.push(',');
        }
    }
    let _ = write!(out, ",{:.6e}", p.adjust_gap_m);
}

/// The non-RT side: a CSV writer thread (when a file is given) and a logger thread.
pub struct Sinks<const NJ: usize> {
    pub records: Option<rtrb::Producer<Record<NJ>>>,
    pub events: rtrb::Producer<Event>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<std::io::Result<u64>>>,
    pub dropped_records: u64,
    pub dropped_events: u64,
}

/// Ring capacities: 2^16 records (65 s at 1 kHz) so a slow disk never blocks the tick.
const RECORD_RING: usize = 1 << 16;
const EVENT_RING: usize = 1 << 10;

impl<const NJ: usize> Sinks<NJ> {
    /// Opens the file (setup: fails with the path named) and starts the threads: the MCAP
    /// writer when `mcap` is given, else the CSV writer; and the logger.
    pub fn start<const NV: usize>(
        file: Option<PathBuf>,
        mcap: Option<crate::mcap_log::Setup<NJ>>,
    ) -> Result<Self, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        let records = match file {
            Some(path) => {
                let f = create_file(&path)?;
                let (tx, rx) = rtrb::RingBuffer::<Record<NJ>>::new(RECORD_RING);
                let stop_w = stop.clone();
                threads.push(match mcap {
                    Some(setup) => {
                        let w = std::io::BufWriter::new(f);
                        std::thread::spawn(move || {
                            crate::mcap_log::run::<_, NJ, NV>(w, setup, rx, stop_w)
                        })
                    }
                    None => std::thread::spawn(move || write_csv(f, rx, &stop_w)),
                });
                Some(tx)
            }
            None => None,
        };
        let (events, erx) = rtrb::RingBuffer::<Event>::new(EVENT_RING);
        let stop_l = stop.clone();
        threads.push(std::thread::spawn(move || log_events(erx, &stop_l)));
        Ok(Self {
            records,
            events,
            stop,
            threads,
            dropped_records: 0,
            dropped_events: 0,
        })
    }

    /// Tick side: hands a record over (never blocks).
    #[inline]
    pub fn record(&mut self, r: Record<NJ>) {
        if let Some(tx) = self.records.as_mut() {
            if tx.push(r).is_err() {
                self.dropped_records += 1;
            }
        }
    }

    /// Tick side: hands an event over (never blocks).
    #[inline]
    pub fn event(&mut self, e: Event) {
        if self.events.push(e).is_err() {
            self.dropped_events += 1;
        }
    }

    /// Flushes and joins (after the last tick). Returns the number of records written.
    pub fn finish(self) -> Result<u64, String> {
        self.stop.store(true, Ordering::Release);
        let mut written = 0;
        for (i, t) in self.threads.into_iter().enumerate() {
            match t.join() {
                Ok(Ok(n)) if i == 0 && self.records.is_some() => written = n,
                Ok(Ok(_)) => {}
                Ok(Err(e)) => return Err(format!("telemetry writer: {e}")),
                Err(_) => return Err("telemetry thread panicked".into()),
            }
        }
        Ok(written)
    }
}

/// Creates the telemetry file and its directory (setup: fails with the path named).
fn create_file(path: &Path) -> Result<std::fs::File, String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("telemetry dir {}: {e}", dir.display()))?;
    }
    std::fs::File::create(path).map_err(|e| format!("telemetry file {}: {e}", path.display()))
}

/// The CSV writer thread: the header, then one row per record until `stop` and the ring is
/// empty. Returns the number of rows.
fn write_csv<const NJ: usize>(
    f: std::fs::File,
    mut rx: rtrb::Consumer<Record<NJ>>,
    stop: &AtomicBool,
) -> std::io::Result<u64> {
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "{}", header::<NJ>())?;
    let mut line = String::with_capacity(4096);
    let mut n = 0u64;
    loop {
        let done = stop.load(Ordering::Acquire);
        while let Ok(r) = rx.pop() {
            row(&r, &mut line);
            writeln!(w, "{line}")?;
            n += 1;
        }
        if done {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    w.flush()?;
    Ok(n)
}

/// Slot of the overrun messages in the logger's rate limit (fault codes below it).
const OVERRUN_SLOT: usize = 15;

/// An event's rate-limit slot (its fault code, or [`OVERRUN_SLOT`]) and its message.
fn event_text(e: Event) -> (usize, String) {
    match e {
        Event::Fault { seq, fault } => (
            (fault.code() as usize).min(OVERRUN_SLOT),
            format!("seq {seq}: {fault}; safe state"),
        ),
        Event::Overrun { seq, compute_ns } => (
            OVERRUN_SLOT,
            format!(
                "seq {seq}: tick took {:.1} us, over the period",
                compute_ns as f64 / 1e3
            ),
        ),
    }
}

/// The logger thread: prints the events until `stop`, rate-limited to one line per fault code
/// per second with the count of the others; at the end, the counts still suppressed. Returns
/// the number of events.
fn log_events(mut erx: rtrb::Consumer<Event>, stop: &AtomicBool) -> std::io::Result<u64> {
    let mut last: [Option<Instant>; OVERRUN_SLOT + 1] = [None; OVERRUN_SLOT + 1];
    let mut suppressed = [0u64; OVERRUN_SLOT + 1];
    let mut n = 0u64;
    loop {
        let done = stop.load(Ordering::Acquire);
        while let Ok(e) = erx.pop() {
            n += 1;
            let (k, text) = event_text(e);
            let now = Instant::now();
            if last[k].is_none_or(|t| now - t >= Duration::from_secs(1)) {
                let more = std::mem::take(&mut suppressed[k]);
                if more > 0 {
                    eprintln!("dcmwalkd: error: {text} (+{more} similar suppressed)");
                } else {
                    eprintln!("dcmwalkd: error: {text}");
                }
                last[k] = Some(now);
            } else {
                suppressed[k] += 1;
            }
        }
        if done {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    for (k, more) in suppressed.iter().enumerate().filter(|(_, m)| **m > 0) {
        let what = if k == OVERRUN_SLOT {
            "overrun".to_string()
        } else {
            format!("fault code {k}")
        };
        eprintln!("dcmwalkd: error: {more} more {what} messages suppressed (rate limit 1/s)");
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    const NJ: usize = 20;

    #[test]
    fn header_and_row_have_the_same_columns() {
        let r = Record {
            seq: 3,
            t_sim: 0.002,
            status: 0,
            mode: 1,
            compute_ns: 12_345,
            wake_ns: 0,
            misses: 0,
            gap_max_ns: 0,
            report: TickReport::default(),
            base: BaseRecord::default(),
            r_base_w: [0.0; 3],
            quat_base_w: [0.0, 0.0, 0.0, 1.0],
            q: [0.0; NJ],
            steer: Default::default(),
        };
        let mut line = String::new();
        row(&r, &mut line);
        assert_eq!(header::<NJ>().split(',').count(), line.split(',').count());
        assert!(line.starts_with("3,0.002000,0,1,0,0,0,12.345,0.000"));
    }

    #[test]
    fn records_reach_the_file_in_order() {
        let dir = std::env::temp_dir().join(format!("dcmwalkd-tel-{}", std::process::id()));
        let path = dir.join("t.csv");
        let mut s = Sinks::<NJ>::start::<26>(Some(path.clone()), None).unwrap();
        for k in 0..1000u64 {
            s.record(Record {
                seq: k + 1,
                t_sim: k as f64 * 1e-3,
                status: 0,
                mode: 1,
                compute_ns: 0,
                wake_ns: 0,
                misses: 0,
                gap_max_ns: 0,
                report: TickReport::default(),
                base: BaseRecord::default(),
                r_base_w: [0.0; 3],
                quat_base_w: [0.0, 0.0, 0.0, 1.0],
                q: [0.0; NJ],
                steer: Default::default(),
            });
        }
        assert_eq!(s.finish().unwrap(), 1000);
        let text = std::fs::read_to_string(&path).unwrap();
        let rows: Vec<_> = text.lines().collect();
        assert_eq!(rows.len(), 1001);
        assert!(rows[1000].starts_with("1000,"));
        let _ = std::fs::remove_dir_all(dir);
    }
}
