//! The statistics of a study (docs/studies.md §Statistics): means, sample
//! standard deviations and percentile-bootstrap confidence intervals of
//! means, seeded so that the same results give the same intervals.
//!
//! The bootstrap of `n` values with `B` resamples at level `c`: draw `B`
//! resamples of `n` indices uniformly with replacement (index
//! `floor(u n)` of `u` uniform in `[0, 1)`, from a
//! `Xoshiro256PlusPlus` generator seeded with the group's seed), take each
//! resample's mean, sort the `B` means, and report the order statistics
//! `lo = means[floor(B (1 - c) / 2)]` and
//! `hi = means[ceil(B (1 + c) / 2) - 1]` (0-based). The paired bootstrap
//! is the same applied to the per-scenario differences.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Mean, spread and confidence interval of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Number of values.
    pub n: usize,
    /// Their mean (NaN when `n = 0`).
    pub mean: f64,
    /// Sample standard deviation (`n - 1` in the denominator; NaN when
    /// `n < 2`).
    pub std: f64,
    /// The bootstrap confidence interval of the mean (NaN when `n = 0`;
    /// both equal to the value when `n = 1`).
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
}

/// How intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    /// Resamples `B` (>= 1).
    pub resamples: usize,
    /// Confidence level `c` in (0, 1), e.g. 0.95.
    pub confidence: f64,
}

impl Bootstrap {
    /// 2,000 resamples at 95 %.
    pub const DEFAULT: Bootstrap = Bootstrap { resamples: 2000, confidence: 0.95 };
}

/// The mean of `values` (NaN when empty), summed in order.
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The sample standard deviation (`n - 1`), NaN for fewer than 2 values.
pub fn std(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return f64::NAN;
    }
    let m = mean(values);
    (values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (values.len() - 1) as f64).sqrt()
}

/// [`Estimate`] of `values`, the interval from the seeded bootstrap
/// described in the module documentation.
pub fn estimate(values: &[f64], bootstrap: Bootstrap, seed: u64) -> Estimate {
    let n = values.len();
    let (ci_low, ci_high) = bootstrap_interval(values, bootstrap, seed);
    Estimate { n, mean: mean(values), std: std(values), ci_low, ci_high }
}

/// The percentile-bootstrap interval of the mean of `values`.
pub fn bootstrap_interval(values: &[f64], bootstrap: Bootstrap, seed: u64) -> (f64, f64) {
    let n = values.len();
    match n {
        0 => return (f64::NAN, f64::NAN),
        1 => return (values[0], values[0]),
        _ => {}
    }
    let b = bootstrap.resamples.max(1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..b)
        .map(|_| {
            let sum: f64 = (0..n).map(|_| values[index(&mut rng, n)]).sum();
            sum / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let c = bootstrap.confidence;
    let lo = ((b as f64) * (1.0 - c) / 2.0).floor() as usize;
    let hi = (((b as f64) * (1.0 + c) / 2.0).ceil() as usize).clamp(1, b) - 1;
    (means[lo.min(b - 1)], means[hi])
}

/// `floor(u n)` for `u` uniform in `[0, 1)` (53 random bits).
fn index(rng: &mut Xoshiro256PlusPlus, n: usize) -> usize {
    let u = (rng.random::<u64>() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    ((u * n as f64) as usize).min(n - 1)
}

/// The seed of one group's bootstrap: FNV-1a of its `label` mixed with the
/// study's `seed`, so that a group's interval depends on what it is, not
/// on the order groups are computed in.
pub fn group_seed(seed: u64, label: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in label.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    crate::train::mix(seed ^ h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_std_by_hand() {
        let v = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&v), 5.0);
        // Sum of squares 32 over n - 1 = 7.
        assert_eq!(std(&v), (32.0f64 / 7.0).sqrt());
        assert!(std(&[1.0]).is_nan() && mean(&[]).is_nan());
    }

    #[test]
    fn bootstrap_order_statistics() {
        // Constant values: every resample's mean is the value.
        assert_eq!(bootstrap_interval(&[3.0; 5], Bootstrap::DEFAULT, 1), (3.0, 3.0));
        assert_eq!(bootstrap_interval(&[4.0], Bootstrap::DEFAULT, 1), (4.0, 4.0));
        // Two values, B = 1: the interval is that one resample's mean.
        let one = Bootstrap { resamples: 1, confidence: 0.95 };
        let (lo, hi) = bootstrap_interval(&[0.0, 1.0], one, 7);
        assert_eq!(lo, hi);
        assert!([0.0, 0.5, 1.0].contains(&lo));
    }

    #[test]
    fn bootstrap_covers_the_mean_and_shrinks_with_n() {
        let draw = |n: usize| -> Vec<f64> { (0..n).map(|i| ((i * 7919) % 101) as f64 / 100.0).collect() };
        let (small, large) = (draw(20), draw(2000));
        let a = estimate(&small, Bootstrap::DEFAULT, 3);
        let b = estimate(&large, Bootstrap::DEFAULT, 3);
        assert!(a.ci_low < a.mean && a.mean < a.ci_high);
        assert!(b.ci_low < b.mean && b.mean < b.ci_high);
        assert!(b.ci_high - b.ci_low < (a.ci_high - a.ci_low) / 3.0);
        // About 1.96 standard errors either side for the large sample.
        let se = b.std / (2000f64).sqrt();
        let half = (b.ci_high - b.ci_low) / 2.0;
        assert!((half / se - 1.96).abs() < 0.2, "{half} vs {se}");
        // Seeded: the same seed, the same interval.
        assert_eq!(estimate(&small, Bootstrap::DEFAULT, 3), a);
        assert_ne!(estimate(&small, Bootstrap::DEFAULT, 4).ci_low, f64::NAN);
    }

    #[test]
    fn group_seeds_differ_by_label() {
        assert_ne!(group_seed(1, "potential|connected_fraction"), group_seed(1, "mec|connected_fraction"));
        assert_eq!(group_seed(1, "a"), group_seed(1, "a"));
    }
}
