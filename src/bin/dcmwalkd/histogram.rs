//! Preallocated latency histogram: 100 ns buckets up to 10 ms plus an overflow count.
//!
//! `record` is O(1), allocation-free and lock-free (a plain array; each histogram has one writer,
//! the tick thread). Percentiles are read on exit or on demand from a non-RT thread after the run,
//! or from a copy.

/// Bucket width in nanoseconds.
pub const BUCKET_NS: u64 = 100;
/// Number of buckets (100 ns × 100 000 = 10 ms range).
pub const BUCKETS: usize = 100_000;

/// A histogram of durations in nanoseconds.
pub struct Histogram {
    counts: Box<[u64; BUCKETS]>,
    overflow: u64,
    total: u64,
    max_ns: u64,
    sum_ns: u128,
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
        let counts: Box<[u64; BUCKETS]> = vec![0u64; BUCKETS]
            .into_boxed_slice()
            .try_into()
            .unwrap_or_else(|_| unreachable!("length is BUCKETS"));
        Self {
            counts,
            overflow: 0,
            total: 0,
            max_ns: 0,
            sum_ns: 0,
        }
    }

    /// Records one duration (tick-safe: no allocation, no panic).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let i = (ns / BUCKET_NS) as usize;
        match self.counts.get_mut(i) {
            Some(c) => *c += 1,
            None => self.overflow += 1,
        }
        self.total += 1;
        self.sum_ns += ns as u128;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Upper edge (µs) of the bucket holding quantile `q` ∈ [0, 1]; the max when in overflow.
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let rank = ((q * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0u64;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let edge = ((i as u64 + 1) * BUCKET_NS).min(self.max_ns);
                return edge as f64 / 1e3;
            }
        }
        self.max_ns as f64 / 1e3
    }

    /// p50, p99, p99.9, p99.99, max.
    pub fn summary(&self) -> Summary {
        Summary {
            count: self.total,
            mean_us: if self.total == 0 {
                0.0
            } else {
                self.sum_ns as f64 / self.total as f64 / 1e3
            },
            p50_us: self.quantile_us(0.5),
            p99_us: self.quantile_us(0.99),
            p999_us: self.quantile_us(0.999),
            p9999_us: self.quantile_us(0.9999),
            max_us: self.max_ns as f64 / 1e3,
        }
    }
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
        let mut h = Histogram::new();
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
        let mut h = Histogram::new();
        h.record(5_000);
        h.record(50_000_000); // 50 ms: beyond the range
        assert_eq!(h.summary().count, 2);
        assert_eq!(h.quantile_us(1.0), 50_000.0);
        assert!((h.quantile_us(0.5) - 5.1).abs() < 1e-9, "bucket upper edge");
        assert_eq!(Histogram::new().summary().p99_us, 0.0);
    }
}
