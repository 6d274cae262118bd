//! C2M statistics and histogram, computed deterministically (fixed-chunk compensated sums,
//! sorted percentiles).

use rayon::prelude::*;

/// Chunk length of the fixed-order parallel sums.
const CHUNK: usize = 1 << 14;

/// Summary statistics of a set of distances `d`.
///
/// `mean`, `std`, `min`, `max` are of `d` itself (signed distances for [`super::C2mResult::stats`],
/// as CloudCompare reports them); `rms`, `mean_abs`, the percentiles and `within` are of |d|.
/// `std` is the population standard deviation (divides by `count`, like CloudCompare).
/// Percentiles use the nearest-rank method on the sorted |d|: `pX = sorted[ceil(X/100·n) − 1]`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct C2mStats {
    /// Number of distances.
    pub count: usize,
    /// Mean of d.
    pub mean: f64,
    /// Population standard deviation of d.
    pub std: f64,
    /// Smallest d.
    pub min: f64,
    /// Largest d.
    pub max: f64,
    /// Root mean square of d.
    pub rms: f64,
    /// Mean of |d|.
    pub mean_abs: f64,
    /// Median of |d| (nearest rank).
    pub p50: f64,
    /// 90th percentile of |d|.
    pub p90: f64,
    /// 95th percentile of |d|.
    pub p95: f64,
    /// 99th percentile of |d|.
    pub p99: f64,
    /// `(threshold, share of points with |d| ≤ threshold)`.
    pub within: Vec<(f64, f64)>,
}

/// Neumaier-compensated sum of `f(x)` over `v`, in fixed chunks reduced in order.
fn sum_by(v: &[f64], f: impl Fn(f64) -> f64 + Sync) -> f64 {
    let partial: Vec<(f64, f64)> = v
        .par_chunks(CHUNK)
        .map(|c| {
            let (mut s, mut comp) = (0.0f64, 0.0f64);
            for &x in c {
                let y = f(x);
                let t = s + y;
                if s.abs() >= y.abs() {
                    comp += (s - t) + y;
                } else {
                    comp += (y - t) + s;
                }
                s = t;
            }
            (s, comp)
        })
        .collect();
    let (mut s, mut comp) = (0.0f64, 0.0f64);
    for (ps, pc) in partial {
        for y in [ps, pc] {
            let t = s + y;
            if s.abs() >= y.abs() {
                comp += (s - t) + y;
            } else {
                comp += (y - t) + s;
            }
            s = t;
        }
    }
    s + comp
}

impl C2mStats {
    /// Statistics of `d` (see the type's documentation); all zero for an empty slice.
    pub fn compute(d: &[f64], thresholds: &[f64]) -> Self {
        let n = d.len();
        if n == 0 {
            return Self {
                within: thresholds.iter().map(|&t| (t, 0.0)).collect(),
                ..Default::default()
            };
        }
        let nf = n as f64;
        let mean = sum_by(d, |x| x) / nf;
        let var = sum_by(d, |x| (x - mean) * (x - mean)) / nf;
        let rms = (sum_by(d, |x| x * x) / nf).sqrt();
        let mean_abs = sum_by(d, f64::abs) / nf;
        let min = d.iter().copied().fold(f64::INFINITY, f64::min);
        let max = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut abs: Vec<f64> = d.par_iter().map(|x| x.abs()).collect();
        abs.par_sort_unstable_by(f64::total_cmp);
        let pct = |p: f64| {
            let rank = ((p / 100.0) * nf).ceil() as usize;
            abs[rank.clamp(1, n) - 1]
        };
        let within = thresholds
            .iter()
            .map(|&t| (t, abs.partition_point(|&x| x <= t) as f64 / nf))
            .collect();
        Self {
            count: n,
            mean,
            std: var.max(0.0).sqrt(),
            min,
            max,
            rms,
            mean_abs,
            p50: pct(50.0),
            p90: pct(90.0),
            p95: pct(95.0),
            p99: pct(99.0),
            within,
        }
    }
}

/// Equal-width histogram over `[lo, hi]` (the data's range); the last bin is closed.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct C2mHistogram {
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Upper edge of the last bin.
    pub hi: f64,
    /// Count per bin.
    pub counts: Vec<u64>,
}

impl C2mHistogram {
    /// Histogram of `d` with `bins` bins (at least one) over its range.
    pub fn compute(d: &[f64], bins: usize) -> Self {
        let bins = bins.max(1);
        let mut counts = vec![0u64; bins];
        let lo = d.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if d.is_empty() || !lo.is_finite() || !hi.is_finite() {
            return Self {
                lo: 0.0,
                hi: 0.0,
                counts,
            };
        }
        let w = (hi - lo) / bins as f64;
        for &x in d {
            let b = if w > 0.0 {
                (((x - lo) / w) as usize).min(bins - 1)
            } else {
                0
            };
            counts[b] += 1;
        }
        Self { lo, hi, counts }
    }
    /// `bins + 1` bin edges.
    pub fn edges(&self) -> Vec<f64> {
        let n = self.counts.len();
        (0..=n)
            .map(|i| self.lo + (self.hi - self.lo) * i as f64 / n.max(1) as f64)
            .collect()
    }
    /// Width of one bin.
    pub fn bin_width(&self) -> f64 {
        (self.hi - self.lo) / self.counts.len().max(1) as f64
    }
}
