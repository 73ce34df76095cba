//! Mean and 95 % percentile-bootstrap confidence interval over seeds, as
//! the paper reports its results.
//!
//! The percentile bootstrap: draw `resamples` samples of size n with
//! replacement from the n values, take each one's mean, and report the
//! 2.5 % and 97.5 % quantiles of those means (nearest rank: the
//! `⌈q·B⌉`-th smallest of B). The resampling stream is seeded from a label
//! (e.g. the cell and env step), so a report is the same every time.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Resamples for every interval in a report.
pub const RESAMPLES: usize = 10_000;

/// A mean with its confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Number of values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Lower end of the 95 % interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Estimate {
    /// `mean [lo, hi]` with one decimal, or `—` when there are no values.
    pub fn show(&self) -> String {
        if self.n == 0 {
            "—".into()
        } else {
            format!("{:.1} [{:.1}, {:.1}]", self.mean, self.lo, self.hi)
        }
    }

    /// Whether this interval lies entirely above `other`'s.
    pub fn above(&self, other: &Estimate) -> bool {
        self.n > 0 && other.n > 0 && self.lo > other.hi
    }

    /// Whether the two intervals overlap.
    pub fn overlaps(&self, other: &Estimate) -> bool {
        self.n > 0 && other.n > 0 && self.lo <= other.hi && other.lo <= self.hi
    }
}

/// A stable 64-bit hash of a label (FNV-1a), to seed a resampling stream.
pub fn label_seed(label: &str) -> u64 {
    label.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The mean of `values` with a 95 % percentile-bootstrap interval from
/// `resamples` resamples drawn from the stream `seed`. No values: n = 0 and
/// NaN everywhere; one value: the interval is that value.
pub fn bootstrap(values: &[f64], resamples: usize, seed: u64) -> Estimate {
    let n = values.len();
    if n == 0 {
        return Estimate {
            n,
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples.max(1))
        .map(|_| (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let rank = |q: f64| {
        let k = (q * means.len() as f64).ceil() as usize;
        means[k.clamp(1, means.len()) - 1]
    };
    Estimate {
        n,
        mean,
        lo: rank(0.025),
        hi: rank(0.975),
    }
}

/// A statistic of several groups of values (e.g. the difference of two
/// means) with a 95 % percentile-bootstrap interval: each resample draws
/// every group anew, with replacement and at its own size, from the stream
/// `seed`. The point value is the statistic of the groups as they are. An
/// empty group gives n = 0 and NaN everywhere; `n` is the smallest group's
/// size.
pub fn bootstrap_groups(
    groups: &[&[f64]],
    resamples: usize,
    seed: u64,
    stat: impl Fn(&[Vec<f64>]) -> f64,
) -> Estimate {
    let n = groups.iter().map(|g| g.len()).min().unwrap_or(0);
    if n == 0 {
        return Estimate {
            n,
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let owned: Vec<Vec<f64>> = groups.iter().map(|g| g.to_vec()).collect();
    let point = stat(&owned);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw: Vec<Vec<f64>> = owned.iter().map(|g| vec![0.0; g.len()]).collect();
    let mut values: Vec<f64> = (0..resamples.max(1))
        .map(|_| {
            for (d, g) in draw.iter_mut().zip(&owned) {
                for x in d.iter_mut() {
                    *x = g[rng.random_range(0..g.len())];
                }
            }
            stat(&draw)
        })
        .collect();
    values.sort_by(f64::total_cmp);
    let rank = |q: f64| {
        let k = (q * values.len() as f64).ceil() as usize;
        values[k.clamp(1, values.len()) - 1]
    };
    Estimate {
        n,
        mean: point,
        lo: rank(0.025),
        hi: rank(0.975),
    }
}

/// The mean of `v`.
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The sample standard deviation of `v` (n − 1 in the denominator; 0 for
/// one value).
pub fn std_dev(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three values 1, 2, 3: a resample's mean is 1 only when all three
    /// draws are 1 (probability 1/27 ≈ 3.7 % > 2.5 %), and 3 likewise, so
    /// the 2.5 % and 97.5 % quantiles are exactly 1 and 3; the next values
    /// up, 4/3 and 8/3, have cumulative probability 4/27 ≈ 14.8 %.
    #[test]
    fn hand_computed_case() {
        let e = bootstrap(&[1.0, 2.0, 3.0], RESAMPLES, 7);
        assert_eq!(e.mean, 2.0);
        assert_eq!(e.lo, 1.0);
        assert_eq!(e.hi, 3.0);
        // Two values 0 and 10: means 0, 5, 10 with probabilities 1/4, 1/2, 1/4.
        let e = bootstrap(&[0.0, 10.0], RESAMPLES, 1);
        assert_eq!((e.lo, e.hi), (0.0, 10.0));
        // One value: no spread.
        let e = bootstrap(&[4.5], RESAMPLES, 1);
        assert_eq!((e.mean, e.lo, e.hi), (4.5, 4.5, 4.5));
        assert_eq!(bootstrap(&[], RESAMPLES, 1).n, 0);
        // Deterministic for a seed.
        let v = [3.1, 2.7, 9.4, 5.5, 6.0];
        assert_eq!(bootstrap(&v, 500, 9), bootstrap(&v, 500, 9));
    }

    /// The difference of two means: the point is the difference, and with
    /// one value in each group the interval is that point; two groups far
    /// apart give an interval far from 0, overlapping ones one around it.
    #[test]
    fn difference_of_means() {
        let diff = |g: &[Vec<f64>]| mean(&g[0]) - mean(&g[1]);
        let e = bootstrap_groups(&[&[5.0], &[2.0]], 100, 1, diff);
        assert_eq!((e.n, e.mean, e.lo, e.hi), (1, 3.0, 3.0, 3.0));
        let a = [10.0, 11.0, 9.0, 10.5, 9.5];
        let b = [1.0, 2.0, 0.0, 1.5, 0.5];
        let e = bootstrap_groups(&[&a, &b], 2000, 2, diff);
        assert_eq!(e.mean, 9.0);
        assert!(e.lo > 8.0 && e.hi < 10.0, "{e:?}");
        let e = bootstrap_groups(&[&a, &a], 2000, 3, diff);
        assert!(e.lo < 0.0 && e.hi > 0.0, "{e:?}");
        assert_eq!(bootstrap_groups(&[&a, &[]], 10, 1, diff).n, 0);
        assert_eq!(std_dev(&[1.0, 3.0]), 2f64.sqrt());
    }

    /// Known coverage: for samples of 10 from a normal distribution, the
    /// percentile bootstrap's 95 % interval holds the true mean in about
    /// 91–93 % of trials (it is known to undercover slightly at n = 10).
    #[test]
    fn coverage_of_a_normal_mean() {
        let mut rng = ChaCha8Rng::seed_from_u64(2026);
        let trials = 600;
        let mut covered = 0;
        for t in 0..trials {
            let sample: Vec<f64> = (0..10)
                .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal) * 3.0 + 5.0)
                .collect();
            let e = bootstrap(&sample, 2000, t);
            covered += usize::from(e.lo <= 5.0 && 5.0 <= e.hi);
        }
        let coverage = covered as f64 / trials as f64;
        assert!((0.86..=0.97).contains(&coverage), "coverage {coverage}");
    }
}
