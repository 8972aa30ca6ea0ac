//! Statistics shared by the benchmark binaries (`dcmwalk-bench`, `dcmwalk-bench-robots`):
//! order statistics of nanosecond samples and the paired, interleaved comparison of two
//! variants in one process (docs/bench.md "How each figure is taken").
use serde_json::{json, Value};
use std::time::Instant;

/// The `ceil(p n) − 1` order statistic of sorted samples (the peers' convention).
pub fn pick(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    sorted[((p * n as f64).ceil() as usize)
        .saturating_sub(1)
        .min(n - 1)]
}

/// Nanosecond samples → median, p99, p99.9, p99.99, mean, min, max (`ceil(p n) − 1` order
/// statistics); `name` added when given.
pub fn stats(name: Option<&str>, ns: &[u64]) -> Value {
    if ns.is_empty() {
        return match name {
            Some(n) => json!({ "name": n, "samples": 0 }),
            None => json!({ "samples": 0 }),
        };
    }
    let mut v: Vec<f64> = ns.iter().map(|&x| x as f64).collect();
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    let mut o = json!({
        "samples": n,
        "median_ns": pick(&v, 0.5),
        "p99_ns": pick(&v, 0.99),
        "p999_ns": pick(&v, 0.999),
        "p9999_ns": pick(&v, 0.9999),
        "mean_ns": v.iter().sum::<f64>() / n as f64,
        "min_ns": v[0],
        "max_ns": v[n - 1],
    });
    if let (Some(name), Some(m)) = (name, o.as_object_mut()) {
        m.insert("name".into(), name.into());
    }
    o
}

/// Distribution-free confidence interval of the median of `sorted` (n ≥ 1): the order
/// statistics `[x_(j), x_(n+1−j)]` (1-based) with `j` the largest rank such that
/// `P(Bin(n, ½) ≤ j − 1) ≤ (1 − conf) / 2`; the sample range when n is too small for `conf`.
pub fn median_ci(sorted: &[f64], conf: f64) -> (f64, f64) {
    let n = sorted.len();
    let tail = 0.5 * (1.0 - conf);
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    // cdf(k) = P(B ≤ k), by the pmf recursion in logs (no overflow for any n).
    let (mut ln_c, mut cdf, mut j) = (0.0f64, 0.0f64, 1usize);
    for k in 0..n {
        cdf += (ln_c + ln_half_n).exp();
        if cdf > tail {
            break;
        }
        j = k + 1; // P(B ≤ j − 1) ≤ tail
        ln_c += ((n - k) as f64).ln() - ((k + 1) as f64).ln();
    }
    let j = j.min(n.div_ceil(2)).max(1);
    (sorted[j - 1], sorted[n - j])
}

/// Median of unsorted values (sorts a copy).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_unstable_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// One side of an interleaved comparison: `call()` runs and times one sample (ns), or fails
/// with the caller's error `E`.
pub type Variant<'a, E> = &'a mut dyn FnMut() -> Result<u64, E>;

/// Paired comparison of variants A and B in one process: `blocks` blocks of `len` calls each,
/// A then B in even blocks, B then A in odd ones (drift cancels), each block reduced to its
/// median; the figure is the median of the per-block differences `med_B − med_A` with its
/// distribution-free 95 % interval ([`median_ci`]), beside the medians of the block medians.
pub fn interleave<E>(
    name: &str,
    blocks: usize,
    len: usize,
    a: Variant<'_, E>,
    b: Variant<'_, E>,
) -> Result<Value, E> {
    let (mut med_a, mut med_b, mut diff) = (Vec::new(), Vec::new(), Vec::new());
    let mut buf = Vec::with_capacity(len);
    let t0 = Instant::now();
    let mut block_median = |f: &mut dyn FnMut() -> Result<u64, E>| -> Result<f64, E> {
        buf.clear();
        for _ in 0..len {
            buf.push(f()? as f64);
        }
        buf.sort_unstable_by(f64::total_cmp);
        Ok(pick(&buf, 0.5))
    };
    for i in 0..blocks {
        let (ma, mb) = if i % 2 == 0 {
            let ma = block_median(a)?;
            (ma, block_median(b)?)
        } else {
            let mb = block_median(b)?;
            (block_median(a)?, mb)
        };
        med_a.push(ma);
        med_b.push(mb);
        diff.push(mb - ma);
    }
    let mut sorted = diff.clone();
    sorted.sort_unstable_by(f64::total_cmp);
    let (lo, hi) = median_ci(&sorted, 0.95);
    let (a50, b50) = (median(&med_a), median(&med_b));
    Ok(json!({
        "name": name,
        "blocks": blocks,
        "block_len": len,
        "seconds": t0.elapsed().as_secs_f64(),
        "a_median_ns": a50,
        "b_median_ns": b50,
        "diff_median_ns": median(&diff),
        "diff_ci95_ns": [lo, hi],
        "ratio_a_over_b": a50 / b50,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_ci_ranks() {
        // n = 10, 95 %: P(B ≤ 1) = 11/1024 ≤ 0.025 < P(B ≤ 2) = 56/1024 → ranks 2 and 9.
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(median_ci(&v, 0.95), (2.0, 9.0));
        // n = 5: P(B ≤ 0) = 1/32 > 0.025: the range.
        assert_eq!(median_ci(&v[..5], 0.95), (1.0, 5.0));
        // Large n: about n/2 ∓ 0.98 √n.
        let w: Vec<f64> = (1..=400).map(f64::from).collect();
        assert_eq!(median_ci(&w, 0.95), (180.0, 221.0));
    }
}
