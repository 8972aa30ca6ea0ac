//! Telemetry and log hand-off from the tick thread: fixed-size records into lock-free SPSC rings
//! (rtrb), drained by non-RT threads that write the telemetry file (CSV, `csv.rs`, or MCAP,
//! `mcap_log.rs`) and print rate-limited messages. The tick only does `push` (no allocation, no
//! lock, no I/O); a full ring is counted (`telemetry_dropped`, `events_dropped` in the SUMMARY),
//! never waited on.
//!
//! The record ring is allocated at setup and, with `rt.lock_memory`, locked in RAM with the rest
//! of the process (`mlockall`), so its size is a bound in bytes: [`RECORD_RING_BYTES`] (16 MiB;
//! 2^16 records of HOAP-2 were ≈ 90 MB). That holds [`record_ring_len`] records: 12 122 (12 s
//! of 1 kHz ticks) for HOAP-2's 20 joints, 10 645 for 32 joints; the writer drains it every
//! 5 ms, so only a writer stalled that long (a full or hung disk) drops records.

use crate::csv::{header, row};
use crate::record::Record;
use dcmwalk::runtime::Fault;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the tick thread tells the logger.
#[derive(Clone, Copy, Debug)]
pub enum Event {
    Fault { seq: u64, fault: Fault },
    Overrun { seq: u64, compute_ns: u64 },
}

/// Bytes of the record ring at most (allocated once at setup, locked with the process).
pub const RECORD_RING_BYTES: usize = 16 << 20;
/// Events in the logger's ring.
const EVENT_RING: usize = 1 << 10;

/// Records the ring of an `NJ`-joint robot holds: as many as fit in [`RECORD_RING_BYTES`].
pub const fn record_ring_len<const NJ: usize>() -> usize {
    RECORD_RING_BYTES / std::mem::size_of::<Record<NJ>>()
}

/// A tick-side ring producer that counts what it could not hand over (the ring was full).
pub struct Counted<T> {
    tx: rtrb::Producer<T>,
    pub dropped: u64,
}

impl<T> Counted<T> {
    fn new(tx: rtrb::Producer<T>) -> Self {
        Self { tx, dropped: 0 }
    }

    /// Hands `x` over, or counts it (never blocks, no allocation).
    #[inline]
    pub fn push(&mut self, x: T) {
        if self.tx.push(x).is_err() {
            self.dropped += 1;
        }
    }
}

/// A telemetry sink that cannot start or finish, with the file or the thread named.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    #[error("telemetry dir {path}: {source}")]
    Dir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("telemetry file {path}: {source}")]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot start the telemetry thread: {0}")]
    Spawn(std::io::Error),
    #[error("telemetry writer: {0}")]
    Writer(std::io::Error),
    #[error("telemetry thread panicked")]
    Panicked,
}

/// The non-RT side: a telemetry writer thread (when a file is given) and a logger thread.
pub struct Sinks<const NJ: usize> {
    records: Option<Counted<Record<NJ>>>,
    events: Counted<Event>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<std::io::Result<u64>>>,
}

fn spawn(
    name: &str,
    f: impl FnOnce() -> std::io::Result<u64> + Send + 'static,
) -> Result<JoinHandle<std::io::Result<u64>>, SinkError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(SinkError::Spawn)
}

impl<const NJ: usize> Sinks<NJ> {
    /// Opens the file (setup: fails with the path named) and starts the threads: the MCAP
    /// writer when `mcap` is given, else the CSV writer; and the logger.
    pub fn start<const NV: usize>(
        file: Option<PathBuf>,
        mcap: Option<crate::mcap_log::Setup<NJ>>,
    ) -> Result<Self, SinkError> {
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        let records = match file {
            Some(path) => {
                let f = create_file(&path)?;
                let (tx, rx) = rtrb::RingBuffer::<Record<NJ>>::new(record_ring_len::<NJ>());
                let stop_w = stop.clone();
                threads.push(match mcap {
                    Some(setup) => {
                        let w = std::io::BufWriter::new(f);
                        spawn("dcmwalkd-mcap", move || {
                            crate::mcap_log::run::<_, NJ, NV>(w, setup, rx, stop_w)
                        })?
                    }
                    None => spawn("dcmwalkd-csv", move || write_csv(f, rx, &stop_w))?,
                });
                Some(Counted::new(tx))
            }
            None => None,
        };
        let (events, erx) = rtrb::RingBuffer::<Event>::new(EVENT_RING);
        let stop_l = stop.clone();
        threads.push(spawn("dcmwalkd-log", move || log_events(erx, &stop_l))?);
        Ok(Self {
            records,
            events: Counted::new(events),
            stop,
            threads,
        })
    }

    /// Tick side: hands a record over (never blocks; counted when the ring is full).
    #[inline]
    pub fn record(&mut self, r: Record<NJ>) {
        if let Some(tx) = self.records.as_mut() {
            tx.push(r);
        }
    }

    /// Tick side: hands an event over (never blocks; counted when the ring is full).
    #[inline]
    pub fn event(&mut self, e: Event) {
        self.events.push(e);
    }

    /// Records and events the rings could not take so far.
    pub fn dropped(&self) -> (u64, u64) {
        let records = self.records.as_ref().map_or(0, |r| r.dropped);
        (records, self.events.dropped)
    }

    /// Flushes and joins (after the last tick). Returns the number of records written.
    pub fn finish(self) -> Result<u64, SinkError> {
        self.stop.store(true, Ordering::Release);
        let mut written = 0;
        for (i, t) in self.threads.into_iter().enumerate() {
            match t.join() {
                Ok(Ok(n)) if i == 0 && self.records.is_some() => written = n,
                Ok(Ok(_)) => {}
                Ok(Err(e)) => return Err(SinkError::Writer(e)),
                Err(_) => return Err(SinkError::Panicked),
            }
        }
        Ok(written)
    }
}

/// Creates the telemetry file and its directory (setup: fails with the path named).
fn create_file(path: &Path) -> Result<std::fs::File, SinkError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| SinkError::Dir {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::File::create(path).map_err(|source| SinkError::File {
        path: path.to_path_buf(),
        source,
    })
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
    fn records_reach_the_file_in_order() {
        let dir = std::env::temp_dir().join(format!("dcmwalkd-tel-{}", std::process::id()));
        let path = dir.join("t.csv");
        let mut s = Sinks::<NJ>::start::<26>(Some(path.clone()), None).unwrap();
        for k in 0..1000u64 {
            let mut r = Record::<NJ>::default();
            r.tick.seq = k + 1;
            r.tick.t_sim = k as f64 * 1e-3;
            s.record(r);
        }
        assert_eq!(s.dropped(), (0, 0));
        assert_eq!(s.finish().unwrap(), 1000);
        let text = std::fs::read_to_string(&path).unwrap();
        let rows: Vec<_> = text.lines().collect();
        assert_eq!(rows.len(), 1001);
        assert!(rows[1000].starts_with("1000,"));
        let _ = std::fs::remove_dir_all(dir);
    }

    /// The ring's bytes stay within the bound for every compiled joint count, and hold
    /// seconds of 1 kHz ticks; what a full ring cannot take is counted, not waited for.
    #[test]
    fn the_record_ring_is_bounded_in_bytes_and_counts_its_drops() {
        let bytes = |len: usize, size: usize| len * size;
        for (len, size) in [
            (record_ring_len::<20>(), std::mem::size_of::<Record<20>>()),
            (record_ring_len::<25>(), std::mem::size_of::<Record<25>>()),
            (record_ring_len::<29>(), std::mem::size_of::<Record<29>>()),
            (record_ring_len::<32>(), std::mem::size_of::<Record<32>>()),
        ] {
            println!("ring: {len} records of {size} B = {} B", bytes(len, size));
            assert!(bytes(len, size) <= RECORD_RING_BYTES, "{len} × {size} B");
            assert!(len >= 5000, "{len} records of {size} B: under 5 s at 1 kHz");
        }
        let n = record_ring_len::<NJ>();
        let (tx, rx) = rtrb::RingBuffer::<Record<NJ>>::new(n);
        assert_eq!(rx.buffer().capacity(), n);
        let mut c = Counted::new(tx);
        for _ in 0..n + 3 {
            c.push(Record::default());
        }
        assert_eq!((c.dropped, rx.slots()), (3, n));
    }
}
