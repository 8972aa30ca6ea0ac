//! Preallocated latency histogram: 100 ns buckets up to 10 ms plus an overflow count.
//!
//! `record` is O(1), allocation-free and lock-free: one writer (the tick thread) updates relaxed
//! atomics with plain load + store (no read-modify-write, no lock prefix), so any other thread
//! can take a snapshot at any time (SIGUSR1) without disturbing the tick. A snapshot taken while
//! the tick runs may miss the record in flight: it is a consistent-enough picture, its count is
//! the sum of the buckets it read.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Bucket width in nanoseconds.
pub const BUCKET_NS: u64 = 100;
/// Number of buckets (100 ns × 100 000 = 10 ms range).
pub const BUCKETS: usize = 100_000;

/// A histogram of durations in nanoseconds (single writer, any number of readers).
pub struct Histogram {
    counts: Box<[AtomicU64]>,
    overflow: AtomicU64,
    max_ns: AtomicU64,
    sum_ns: AtomicU64,
}

/// Single-writer increment: load + store (the writer is the only one changing `a`).
#[inline]
pub fn bump(a: &AtomicU64, by: u64) {
    a.store(a.load(Relaxed).wrapping_add(by), Relaxed);
}

/// The figures a run reports.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Summary {
    pub count: u64,
    pub mean_us: f64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub p9999_us: f64,
    pub max_us: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// Allocates the buckets (setup only).
    pub fn new() -> Self {
        Self {
            counts: (0..BUCKETS).map(|_| AtomicU64::new(0)).collect(),
            overflow: AtomicU64::new(0),
            max_ns: AtomicU64::new(0),
            sum_ns: AtomicU64::new(0),
        }
    }

    /// Records one duration (tick-safe: no allocation, no panic, no lock). One writer only.
    #[inline]
    pub fn record(&self, ns: u64) {
        let i = (ns / BUCKET_NS) as usize;
        match self.counts.get(i) {
            Some(c) => bump(c, 1),
            None => bump(&self.overflow, 1),
        }
        bump(&self.sum_ns, ns);
        if ns > self.max_ns.load(Relaxed) {
            self.max_ns.store(ns, Relaxed);
        }
    }

    /// p50, p99, p99.9, p99.99, max of a snapshot of the counts (non-RT: walks every bucket).
    pub fn summary(&self) -> Summary {
        let counts: Vec<u64> = self.counts.iter().map(|c| c.load(Relaxed)).collect();
        let overflow = self.overflow.load(Relaxed);
        let max_ns = self.max_ns.load(Relaxed);
        let total = counts.iter().sum::<u64>() + overflow;
        let q = |q: f64| quantile_us(&counts, total, max_ns, q);
        Summary {
            count: total,
            mean_us: if total == 0 {
                0.0
            } else {
                self.sum_ns.load(Relaxed) as f64 / total as f64 / 1e3
            },
            p50_us: q(0.5),
            p99_us: q(0.99),
            p999_us: q(0.999),
            p9999_us: q(0.9999),
            max_us: max_ns as f64 / 1e3,
        }
    }

    /// Upper edge (µs) of the bucket holding quantile `q` ∈ [0, 1]; the max when in overflow.
    #[cfg(test)]
    pub fn quantile_us(&self, q: f64) -> f64 {
        let counts: Vec<u64> = self.counts.iter().map(|c| c.load(Relaxed)).collect();
        let total = counts.iter().sum::<u64>() + self.overflow.load(Relaxed);
        quantile_us(&counts, total, self.max_ns.load(Relaxed), q)
    }
}

fn quantile_us(counts: &[u64], total: u64, max_ns: u64, q: f64) -> f64 {
    if total == 0 {
        return 0.0;
    }
    let rank = ((q * total as f64).ceil() as u64).clamp(1, total);
    let mut seen = 0u64;
    for (i, c) in counts.iter().enumerate() {
        seen += c;
        if seen >= rank {
            let edge = ((i as u64 + 1) * BUCKET_NS).min(max_ns);
            return edge as f64 / 1e3;
        }
    }
    max_ns as f64 / 1e3
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "n={} mean={:.2}us p50={:.1}us p99={:.1}us p99.9={:.1}us p99.99={:.1}us max={:.1}us",
            self.count,
            self.mean_us,
            self.p50_us,
            self.p99_us,
            self.p999_us,
            self.p9999_us,
            self.max_us
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let h = Histogram::new();
        // 1..=10_000 µs-tenths: value k·100 ns for k = 1..=10000 (0.1 µs … 1000 µs).
        for k in 1..=10_000u64 {
            h.record(k * 100);
        }
        let s = h.summary();
        assert_eq!(s.count, 10_000);
        assert!((s.p50_us - 500.1).abs() < 0.2, "{s}");
        assert!((s.p99_us - 990.1).abs() < 0.2, "{s}");
        assert!((s.max_us - 1000.0).abs() < 1e-9);
        assert!((s.mean_us - 500.05).abs() < 1e-6);
    }

    #[test]
    fn overflow_is_counted_and_reported_as_max() {
        let h = Histogram::new();
        h.record(5_000);
        h.record(50_000_000); // 50 ms: beyond the range
        assert_eq!(h.summary().count, 2);
        assert_eq!(h.quantile_us(1.0), 50_000.0);
        assert!((h.quantile_us(0.5) - 5.1).abs() < 1e-9, "bucket upper edge");
        assert_eq!(Histogram::new().summary().p99_us, 0.0);
    }
}
