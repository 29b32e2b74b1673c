//! Statistics for experiments repeated over seeds.
//!
//! Pure functions, no I/O. Randomised procedures (bootstrap, permutation) take their seed
//! explicitly so that a report can be reproduced exactly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The standard normal quantile for a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// A closed interval `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

/// Wilson score interval at 95 % for `successes` out of `n` trials.
///
/// Chosen over the normal (Wald) interval because it stays inside [0, 1] and keeps its
/// coverage for small n and rates near 0 or 1 (the paper's 0/6 per-beetle rates).
/// Returns `None` when `n == 0` or `successes > n`.
pub fn wilson(successes: u64, n: u64) -> Option<Interval> {
    wilson_z(successes, n, Z95)
}

/// Wilson score interval with a caller-given normal quantile `z`.
pub fn wilson_z(successes: u64, n: u64, z: f64) -> Option<Interval> {
    if n == 0 || successes > n {
        return None;
    }
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    // At k = 0 (k = n) the lower (upper) end is exactly 0 (1); computing it would leave
    // rounding dust of order 1e-17.
    Some(Interval {
        low: if successes == 0 {
            0.0
        } else {
            (centre - half).max(0.0)
        },
        high: if successes == n {
            1.0
        } else {
            (centre + half).min(1.0)
        },
    })
}

/// Location and spread of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Describe {
    /// Sample size.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Median (quantile 0.5, linear interpolation).
    pub median: f64,
    /// Sample standard deviation (n − 1 denominator; 0 when n = 1).
    pub sd: f64,
    /// First quartile (linear interpolation between order statistics).
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// Quantile `q ∈ [0, 1]` of an ascending-sorted, non-empty slice, interpolating linearly
/// between order statistics at position `q (n − 1)` (R's type 7, NumPy's default).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&q) {
        return None;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let frac = pos - lo as f64;
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * frac)
}

/// Mean, median, spread of `values`; `None` for an empty sample or a non-finite value.
pub fn describe(values: &[f64]) -> Option<Describe> {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let mean = sorted.iter().sum::<f64>() / n as f64;
    let var = if n > 1 {
        sorted.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    Some(Describe {
        n,
        mean,
        median: quantile_sorted(&sorted, 0.5)?,
        sd: var.sqrt(),
        q1: quantile_sorted(&sorted, 0.25)?,
        q3: quantile_sorted(&sorted, 0.75)?,
        min: sorted[0],
        max: sorted[n - 1],
    })
}

/// Success rate at one episode index across replications.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Episode index, 1-based as in the paper.
    pub episode: usize,
    /// Replications whose episode at this index succeeded.
    pub successes: u64,
    /// Replications that reached this index.
    pub n: u64,
    /// successes / n.
    pub rate: f64,
    /// Wilson 95 % band, lower end.
    pub low: f64,
    /// Wilson 95 % band, upper end.
    pub high: f64,
}

/// Learning curve: for every episode index, the share of replications that succeeded there,
/// with a Wilson 95 % band across replications (replications are independent, so the
/// episodes at one index are independent Bernoulli trials).
///
/// `outcomes[r][e]` is the result of episode `e` of replication `r`; replications may have
/// different lengths (an index counts only the replications that reached it).
pub fn learning_curve(outcomes: &[Vec<bool>]) -> Vec<CurvePoint> {
    let len = outcomes.iter().map(Vec::len).max().unwrap_or(0);
    (0..len)
        .filter_map(|e| {
            let (k, n) = outcomes
                .iter()
                .filter_map(|o| o.get(e))
                .fold((0u64, 0u64), |(k, n), &s| (k + u64::from(s), n + 1));
            let ci = wilson(k, n)?;
            Some(CurvePoint {
                episode: e + 1,
                successes: k,
                n,
                rate: k as f64 / n as f64,
                low: ci.low,
                high: ci.high,
            })
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Result of comparing two groups of per-replication success rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// mean(b) − mean(a): positive when b does better.
    pub difference: f64,
    /// Percentile bootstrap 95 % interval of the difference.
    pub ci_low: f64,
    /// Upper end of that interval.
    pub ci_high: f64,
    /// Two-sided permutation p-value for "a and b have the same distribution".
    pub p_value: f64,
    /// Bootstrap resamples used.
    pub resamples: usize,
    /// Label permutations used.
    pub permutations: usize,
}

/// Percentile bootstrap 95 % interval for mean(b) − mean(a), resampling each group's
/// replications with replacement. The replication is the unit, not the episode: episodes
/// of one replication share one learner and one set of beetles, so they are not
/// independent. `None` if either group is empty or `resamples == 0`.
pub fn bootstrap_diff(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> Option<Interval> {
    if a.is_empty() || b.is_empty() || resamples == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut diffs = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let ma = (0..a.len())
            .map(|_| a[rng.random_range(0..a.len())])
            .sum::<f64>()
            / a.len() as f64;
        let mb = (0..b.len())
            .map(|_| b[rng.random_range(0..b.len())])
            .sum::<f64>()
            / b.len() as f64;
        diffs.push(mb - ma);
    }
    diffs.sort_by(f64::total_cmp);
    Some(Interval {
        low: quantile_sorted(&diffs, 0.025)?,
        high: quantile_sorted(&diffs, 0.975)?,
    })
}

/// Two-sided permutation p-value for the difference in means between `a` and `b`:
/// `(1 + #{|d*| ≥ |d_obs|}) / (1 + permutations)`, with labels shuffled over the pooled
/// replications (Fisher–Yates). The `+1` makes the estimate a valid p-value (never 0).
/// A tolerance of 1e-12 counts ties caused by float rounding as extreme.
pub fn permutation_p(a: &[f64], b: &[f64], permutations: usize, seed: u64) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let observed = (mean(b) - mean(a)).abs();
    let mut pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let na = a.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut extreme = 0usize;
    for _ in 0..permutations {
        for i in (1..pooled.len()).rev() {
            let j = rng.random_range(0..=i);
            pooled.swap(i, j);
        }
        let d = (mean(&pooled[na..]) - mean(&pooled[..na])).abs();
        if d >= observed - 1e-12 {
            extreme += 1;
        }
    }
    Some((1 + extreme) as f64 / (1 + permutations) as f64)
}

/// Difference, bootstrap interval and permutation p-value in one call.
pub fn compare(
    a: &[f64],
    b: &[f64],
    resamples: usize,
    permutations: usize,
    seed: u64,
) -> Option<Comparison> {
    let ci = bootstrap_diff(a, b, resamples, seed)?;
    let p_value = permutation_p(a, b, permutations, seed ^ 0x9e37_79b9_7f4a_7c15)?;
    Some(Comparison {
        difference: mean(b) - mean(a),
        ci_low: ci.low,
        ci_high: ci.high,
        p_value,
        resamples,
        permutations,
    })
}

/// Paired comparison of `b[i]` against `a[i]` (the same replication index, hence the same
/// beetles, in both): difference = mean(b − a); percentile bootstrap 95 % interval
/// resampling the pairs; two-sided sign-flip permutation p-value
/// `(1 + #{|mean(±dᵢ)| ≥ |mean(d)|}) / (1 + permutations)`. `None` if the slices are empty
/// or of different lengths.
pub fn paired_compare(
    a: &[f64],
    b: &[f64],
    resamples: usize,
    permutations: usize,
    seed: u64,
) -> Option<Comparison> {
    if a.is_empty() || a.len() != b.len() || resamples == 0 {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
    let n = d.len();
    let observed = mean(&d);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut boot: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| d[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    boot.sort_by(f64::total_cmp);
    let mut extreme = 0usize;
    for _ in 0..permutations {
        let m = d
            .iter()
            .map(|x| if rng.random::<bool>() { *x } else { -*x })
            .sum::<f64>()
            / n as f64;
        if m.abs() >= observed.abs() - 1e-12 {
            extreme += 1;
        }
    }
    Some(Comparison {
        difference: observed,
        ci_low: quantile_sorted(&boot, 0.025)?,
        ci_high: quantile_sorted(&boot, 0.975)?,
        p_value: (1 + extreme) as f64 / (1 + permutations) as f64,
        resamples,
        permutations,
    })
}

/// Counts of each label, in label order (deterministic, unlike a hash map).
pub fn tally<'a, I: IntoIterator<Item = &'a str>>(labels: I) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    for l in labels {
        *out.entry(l.to_string()).or_insert(0) += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wilson_9_of_30() {
        // p = 0.3, n = 30, z² = 3.841459
        // denom  = 1 + 3.841459/30            = 1.128049
        // centre = (0.3 + 3.841459/60)/denom  = 0.364024/1.128049 = 0.322703
        // half   = 1.959964·sqrt(0.3·0.7/30 + 3.841459/3600)/denom
        //        = 1.959964·sqrt(0.00806707)/1.128049 = 0.156055
        // → [0.166648, 0.478758], the issue's [0.167, 0.479]
        let ci = wilson(9, 30).unwrap();
        assert!((ci.low - 0.166_648).abs() < 1e-5, "{ci:?}");
        assert!((ci.high - 0.478_758).abs() < 1e-5, "{ci:?}");
    }

    #[test]
    fn wilson_edges() {
        // 0/6: centre = (z²/12)/(1+z²/6) = 0.320122/1.640243 = 0.195167 = half → [0, 0.390334]
        let ci = wilson(0, 6).unwrap();
        assert_eq!(ci.low, 0.0);
        assert!((ci.high - 0.390_334).abs() < 1e-5, "{ci:?}");
        // Symmetry: n/n mirrors 0/n.
        let full = wilson(6, 6).unwrap();
        assert!((full.low - (1.0 - ci.high)).abs() < 1e-12);
        assert!(wilson(0, 0).is_none());
        assert!(wilson(4, 3).is_none());
    }

    #[test]
    fn describe_by_hand() {
        // 1,2,3,4,10: mean 4, median 3; squared deviations 9+4+1+0+36 = 50, /4 = 12.5
        // q1 at position 1 → 2, q3 at position 3 → 4
        let d = describe(&[10.0, 2.0, 1.0, 4.0, 3.0]).unwrap();
        assert_eq!(d.n, 5);
        assert_eq!(d.mean, 4.0);
        assert_eq!(d.median, 3.0);
        assert!((d.sd - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!((d.q1, d.q3, d.min, d.max), (2.0, 4.0, 1.0, 10.0));
        // Even n: median of 1,2,3,4 at position 1.5 → 2.5
        assert_eq!(describe(&[4.0, 1.0, 3.0, 2.0]).unwrap().median, 2.5);
        assert!(describe(&[]).is_none());
        assert!(describe(&[1.0, f64::NAN]).is_none());
        assert_eq!(describe(&[7.0]).unwrap().sd, 0.0);
    }

    #[test]
    fn curve_by_hand() {
        // Three replications; index 1: 2 of 3 succeed; index 2: 0 of 3; index 3 only in two: 1/2.
        let o = vec![
            vec![true, false, true],
            vec![true, false],
            vec![false, false, false],
        ];
        let c = learning_curve(&o);
        assert_eq!(c.len(), 3);
        assert_eq!((c[0].successes, c[0].n), (2, 3));
        assert_eq!((c[1].successes, c[1].n), (0, 3));
        assert_eq!((c[2].successes, c[2].n, c[2].episode), (1, 2, 3));
        assert!((c[0].rate - 2.0 / 3.0).abs() < 1e-12);
        assert!(c.iter().all(|p| p.low <= p.rate && p.rate <= p.high));
    }

    #[test]
    fn bootstrap_constant_groups_is_exact() {
        // Every resample of constant groups has the same difference: 0.5 − 0.2 = 0.3.
        let ci = bootstrap_diff(&[0.2; 5], &[0.5; 7], 200, 1).unwrap();
        assert!((ci.low - 0.3).abs() < 1e-12 && (ci.high - 0.3).abs() < 1e-12);
    }

    #[test]
    fn permutation_detects_and_accepts() {
        // Fully separated groups of 10: only the identity split and its mirror reach
        // |d_obs| = 1, probability 2/C(20,10) ≈ 1.1e-5, so p ≈ 1/(1+2000).
        let p = permutation_p(&[0.0; 10], &[1.0; 10], 2000, 3).unwrap();
        assert!(p < 0.01, "{p}");
        // Identical groups: every permutation is as extreme → p = 1.
        let q = permutation_p(&[0.3, 0.5], &[0.5, 0.3], 500, 3).unwrap();
        assert_eq!(q, 1.0);
    }

    #[test]
    fn comparison_is_seeded() {
        let a = [0.1, 0.3, 0.2, 0.4, 0.3];
        let b = [0.5, 0.6, 0.7, 0.5, 0.6];
        let x = compare(&a, &b, 1000, 1000, 42).unwrap();
        let y = compare(&a, &b, 1000, 1000, 42).unwrap();
        assert_eq!(x, y);
        // mean(b) − mean(a) = 0.58 − 0.26 = 0.32; the groups are fully separated, so the
        // exact two-sided permutation p is 2/C(10,5) = 2/252 ≈ 0.008.
        assert!((x.difference - 0.32).abs() < 1e-12);
        assert!(x.ci_low > 0.0 && x.ci_low < 0.32 && x.ci_high > 0.32);
        assert!((x.p_value - 2.0 / 252.0).abs() < 0.01, "{}", x.p_value);
    }

    #[test]
    fn paired_by_hand() {
        // d = b − a = (0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1): every bootstrap mean is 0.1;
        // only the all-plus and all-minus sign patterns reach |0.1|: p ≈ 2/2⁸ = 0.0078.
        let a = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
        let b: Vec<f64> = a.iter().map(|x| x + 0.1).collect();
        let c = paired_compare(&a, &b, 500, 4000, 5).unwrap();
        assert!((c.difference - 0.1).abs() < 1e-12);
        assert!((c.ci_low - 0.1).abs() < 1e-9 && (c.ci_high - 0.1).abs() < 1e-9);
        assert!((c.p_value - 2.0 / 256.0).abs() < 0.006, "{}", c.p_value);
        // Unpaired, the same data overlap heavily: no evidence.
        assert!(permutation_p(&a, &b, 2000, 5).unwrap() > 0.3);
        assert!(paired_compare(&a, &b[..3], 10, 10, 1).is_none());
    }

    #[test]
    fn tally_counts_in_order() {
        let t = tally(["time_cap", "restricted", "time_cap"]);
        let v: Vec<_> = t.iter().collect();
        assert_eq!(
            v,
            vec![
                (&"restricted".to_string(), &1),
                (&"time_cap".to_string(), &2)
            ]
        );
    }

    proptest! {
        #[test]
        fn wilson_contains_rate(n in 1u64..500, k_frac in 0.0f64..=1.0) {
            let k = ((n as f64) * k_frac).round() as u64;
            let ci = wilson(k, n).unwrap();
            let p = k as f64 / n as f64;
            prop_assert!(0.0 <= ci.low && ci.low <= p + 1e-12);
            prop_assert!(p - 1e-12 <= ci.high && ci.high <= 1.0);
        }

        #[test]
        fn describe_orders(v in proptest::collection::vec(-1e6f64..1e6, 1..50)) {
            let d = describe(&v).unwrap();
            prop_assert!(d.min <= d.q1 && d.q1 <= d.median && d.median <= d.q3 && d.q3 <= d.max);
            prop_assert!(d.min <= d.mean + 1e-6 && d.mean <= d.max + 1e-6);
            prop_assert!(d.sd >= 0.0);
        }

        #[test]
        fn p_value_in_range(a in proptest::collection::vec(0.0f64..1.0, 1..10),
                            b in proptest::collection::vec(0.0f64..1.0, 1..10)) {
            let p = permutation_p(&a, &b, 50, 9).unwrap();
            prop_assert!(p > 0.0 && p <= 1.0);
            let ci = bootstrap_diff(&a, &b, 50, 9).unwrap();
            prop_assert!(ci.low <= ci.high);
        }
    }
}
