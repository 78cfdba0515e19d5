//! Nearest-rank percentiles of a sample (replan times, round trips): one definition for the
//! plant, the controller's summaries and the launcher.

use serde::{Deserialize, Serialize};

/// p50, p90, p99, p99.9 and the maximum of a sample, nearest rank; zeros when empty.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Maximum.
    pub max: f64,
    /// Sample size.
    pub count: usize,
}

impl Percentiles {
    /// The percentiles of `sample` (sorted in place).
    #[must_use]
    pub fn of(sample: &mut [f64]) -> Self {
        if sample.is_empty() {
            return Self::default();
        }
        sample.sort_by(f64::total_cmp);
        let n = sample.len();
        let rank = |p: f64| sample[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Self {
            p50: rank(0.5),
            p90: rank(0.9),
            p99: rank(0.99),
            p999: rank(0.999),
            max: sample[n - 1],
            count: n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_on_a_known_sample() {
        let mut v: Vec<f64> = (1..=1000).rev().map(f64::from).collect();
        let p = Percentiles::of(&mut v);
        assert_eq!(
            (p.p50, p.p90, p.p99, p.p999, p.max, p.count),
            (500.0, 900.0, 990.0, 999.0, 1000.0, 1000)
        );
        assert_eq!(Percentiles::of(&mut []), Percentiles::default());
        assert_eq!(Percentiles::of(&mut [7.0]).p50, 7.0);
    }
}
