//! Per-experiment summaries (`summary.json`) and comparisons between experiments.

use crate::record::EpisodeRecord;
use crate::stats::{self, Comparison, CurvePoint, Describe};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a summary needs to know about an experiment beyond its records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentMeta {
    /// Experiment id (`B`).
    pub id: String,
    /// Human-readable name.
    pub name: String,
    /// `learner`, `operator` or `random`.
    pub actor: String,
    /// Robots.
    pub robots: usize,
    /// Actions in the action set.
    pub actions: usize,
    /// Sharing strategy name (`none` for scripted actors).
    pub sharing: String,
    /// Reward model name (`fuzzy`, `simple`; `none` for scripted actors).
    pub reward: String,
    /// Episodes per replication.
    pub episodes: usize,
    /// Beetles per replication.
    pub beetles: usize,
    /// The paper's success rate, as a fraction, if it reports one.
    pub paper_success_rate: Option<f64>,
    /// The `--set` overrides this experiment ran with (each experiment of a run records
    /// its own, so that a sweep's configurations tell themselves apart).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<String>,
}

/// Success count and rate of one beetle (1-based) over all replications.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BeetleSummary {
    /// Beetle number, 1-based.
    pub beetle: u32,
    /// Episodes run with this beetle.
    pub episodes: u64,
    /// Successful episodes.
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// Wilson 95 % interval, lower end.
    pub success_ci_low: f64,
    /// Wilson 95 % interval, upper end.
    pub success_ci_high: f64,
}

/// Everything `summary.json` says about one experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentSummary {
    /// Description of the experiment.
    #[serde(flatten)]
    pub meta: ExperimentMeta,
    /// Replications (seeds) summarised.
    pub seeds: usize,
    /// Episodes summarised, over all replications.
    pub total_episodes: u64,
    /// Successful episodes over all replications.
    pub successes: u64,
    /// successes / total_episodes.
    pub success_rate: f64,
    /// Wilson 95 % interval of the success rate over all episodes, lower end.
    pub success_ci_low: f64,
    /// Upper end.
    pub success_ci_high: f64,
    /// Percentile bootstrap 95 % interval of the success rate resampling whole replications
    /// (accounts for episodes of one replication sharing a learner and beetles).
    pub success_ci_seed_low: f64,
    /// Upper end.
    pub success_ci_seed_high: f64,
    /// Success rate of each replication, described (mean, median, spread).
    pub per_seed_success_rate: Option<Describe>,
    /// Per beetle.
    pub per_beetle: Vec<BeetleSummary>,
    /// Iterations of successful episodes.
    pub iterations_success: Option<Describe>,
    /// Iterations of failed episodes.
    pub iterations_failure: Option<Describe>,
    /// Lap time of successful episodes, s.
    pub lap_time_s_success: Option<Describe>,
    /// Lap time of failed episodes, s.
    pub lap_time_s_failure: Option<Describe>,
    /// Per replication: total iterations (Table 1's column), described.
    pub iterations_per_replication: Option<Describe>,
    /// Per replication: total lap time, s (Table 1's column), described.
    pub lap_time_s_per_replication: Option<Describe>,
    /// Success rate by episode index with a Wilson band across replications.
    pub learning_curve: Vec<CurvePoint>,
    /// End reasons of failed episodes, with counts.
    pub failure_reasons: BTreeMap<String, u64>,
}

/// Records grouped by replication, in replication and episode order.
pub fn by_replication(records: &[&EpisodeRecord]) -> Vec<Vec<EpisodeRecord>> {
    let mut map: BTreeMap<u32, Vec<EpisodeRecord>> = BTreeMap::new();
    for r in records {
        map.entry(r.replication).or_default().push((*r).clone());
    }
    map.into_values()
        .map(|mut v| {
            v.sort_by_key(|r| r.episode);
            v
        })
        .collect()
}

/// Per-replication success rates of the records of one experiment.
pub fn per_seed_rates(records: &[&EpisodeRecord]) -> Vec<f64> {
    by_replication(records)
        .iter()
        .map(|v| v.iter().filter(|r| r.success()).count() as f64 / v.len() as f64)
        .collect()
}

/// Seed for the bootstrap of summaries: fixed, so a summary is a function of its records.
const SUMMARY_BOOT_SEED: u64 = 0x5eed_b007;
/// Bootstrap resamples for summaries and comparisons.
pub const RESAMPLES: usize = 2000;
/// Label permutations for comparisons.
pub const PERMUTATIONS: usize = 2000;

/// Summarises the records of one experiment.
pub fn summarise(meta: ExperimentMeta, records: &[&EpisodeRecord]) -> ExperimentSummary {
    let reps = by_replication(records);
    let total = records.len() as u64;
    let successes = records.iter().filter(|r| r.success()).count() as u64;
    let ci = stats::wilson(successes, total).unwrap_or(stats::Interval {
        low: 0.0,
        high: 1.0,
    });
    let rates = per_seed_rates(records);
    // Bootstrap of the mean per-seed rate against a constant zero group: the interval of
    // mean(rates) − 0.
    let seed_ci = stats::bootstrap_diff(&[0.0], &rates, RESAMPLES, SUMMARY_BOOT_SEED).unwrap_or(
        stats::Interval {
            low: 0.0,
            high: 1.0,
        },
    );
    let mut beetles: BTreeMap<u32, (u64, u64)> = BTreeMap::new();
    for r in records {
        let e = beetles.entry(r.beetle).or_default();
        e.0 += 1;
        e.1 += u64::from(r.success());
    }
    let per_beetle = beetles
        .into_iter()
        .map(|(beetle, (n, k))| {
            let ci = stats::wilson(k, n).unwrap_or(stats::Interval {
                low: 0.0,
                high: 1.0,
            });
            BeetleSummary {
                beetle,
                episodes: n,
                successes: k,
                success_rate: k as f64 / n as f64,
                success_ci_low: ci.low,
                success_ci_high: ci.high,
            }
        })
        .collect();
    let pick = |ok: bool, f: fn(&EpisodeRecord) -> f64| -> Option<Describe> {
        let v: Vec<f64> = records
            .iter()
            .filter(|r| r.success() == ok)
            .map(|r| f(r))
            .collect();
        stats::describe(&v)
    };
    let outcomes: Vec<Vec<bool>> = reps
        .iter()
        .map(|v| v.iter().map(EpisodeRecord::success).collect())
        .collect();
    let rep_iter: Vec<f64> = reps
        .iter()
        .map(|v| v.iter().map(|r| f64::from(r.iterations)).sum())
        .collect();
    let rep_lap: Vec<f64> = reps
        .iter()
        .map(|v| v.iter().map(|r| r.lap_time_s).sum())
        .collect();
    ExperimentSummary {
        meta,
        seeds: reps.len(),
        total_episodes: total,
        successes,
        success_rate: if total > 0 {
            successes as f64 / total as f64
        } else {
            0.0
        },
        success_ci_low: ci.low,
        success_ci_high: ci.high,
        success_ci_seed_low: seed_ci.low,
        success_ci_seed_high: seed_ci.high,
        per_seed_success_rate: stats::describe(&rates),
        per_beetle,
        iterations_success: pick(true, |r| f64::from(r.iterations)),
        iterations_failure: pick(false, |r| f64::from(r.iterations)),
        lap_time_s_success: pick(true, |r| r.lap_time_s),
        lap_time_s_failure: pick(false, |r| r.lap_time_s),
        iterations_per_replication: stats::describe(&rep_iter),
        lap_time_s_per_replication: stats::describe(&rep_lap),
        learning_curve: stats::learning_curve(&outcomes),
        failure_reasons: stats::tally(
            records
                .iter()
                .filter(|r| !r.success())
                .map(|r| r.reason.name()),
        ),
    }
}

/// A comparison of two experiments' per-seed success rates (`b − a`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentComparison {
    /// The baseline experiment.
    pub a: String,
    /// The experiment compared against it.
    pub b: String,
    /// Success rate of a (mean of per-seed rates).
    pub rate_a: f64,
    /// Success rate of b.
    pub rate_b: f64,
    /// Seeds of a.
    pub seeds_a: usize,
    /// Seeds of b.
    pub seeds_b: usize,
    /// Difference, interval and p-value, replications of a and b taken as independent.
    #[serde(flatten)]
    pub test: Comparison,
    /// The same, pairing replication r of a with replication r of b, when both faced the
    /// same beetles (one run seed) and have the same replications; `None` otherwise.
    pub paired: Option<Comparison>,
}

/// A comparison a run reports: `b` against the baseline `a`, paired by replication or
/// not. Written in `run.json` (`comparisons`); `brids run --compare A:B[:unpaired]`
/// configures it, and the default run uses the paper's list
/// ([`crate::paper::comparisons`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSpec {
    /// The baseline experiment id.
    pub a: String,
    /// The experiment compared against it.
    pub b: String,
    /// Also report the paired test (replication r of a against replication r of b, which
    /// faced the same beetles). Default true.
    #[serde(default = "yes")]
    pub paired: bool,
}

fn yes() -> bool {
    true
}

impl std::str::FromStr for CompareSpec {
    type Err = String;

    /// `A:B` (paired) or `A:B:unpaired`.
    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(':').collect();
        let paired = match parts.get(2).copied() {
            None | Some("paired") => true,
            Some("unpaired") => false,
            Some(other) => {
                return Err(format!(
                    "`{s}`: the third part must be `paired` or `unpaired`, not `{other}`"
                ));
            }
        };
        match parts[..] {
            [a, b] | [a, b, _] if !a.is_empty() && !b.is_empty() => Ok(CompareSpec {
                a: a.to_string(),
                b: b.to_string(),
                paired,
            }),
            _ => Err(format!(
                "`{s}`: write BASELINE:OTHER, e.g. A:B (or A:B:unpaired)"
            )),
        }
    }
}

impl std::fmt::Display for CompareSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.a, self.b)?;
        if !self.paired {
            f.write_str(":unpaired")?;
        }
        Ok(())
    }
}

/// Compares the records of experiments `a` and `b` (replication = unit). `same_beetles`:
/// replication r of a and of b faced the same beetles (they come from one run seed), which
/// allows the paired test.
pub fn compare_records(
    a_id: &str,
    a: &[&EpisodeRecord],
    b_id: &str,
    b: &[&EpisodeRecord],
    same_beetles: bool,
) -> Option<ExperimentComparison> {
    let ra = per_seed_rates(a);
    let rb = per_seed_rates(b);
    let test = stats::compare(&ra, &rb, RESAMPLES, PERMUTATIONS, 0x00c0_ffee)?;
    let reps = |v: &[&EpisodeRecord]| {
        let mut r: Vec<u32> = v.iter().map(|x| x.replication).collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    let paired = (same_beetles && reps(a) == reps(b))
        .then(|| stats::paired_compare(&ra, &rb, RESAMPLES, PERMUTATIONS, 0x0bad_5eed))
        .flatten();
    Some(ExperimentComparison {
        a: a_id.to_string(),
        b: b_id.to_string(),
        rate_a: ra.iter().sum::<f64>() / ra.len() as f64,
        rate_b: rb.iter().sum::<f64>() / rb.len() as f64,
        seeds_a: ra.len(),
        seeds_b: rb.len(),
        test,
        paired,
    })
}

/// Which interval a report prints for a success rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateInterval {
    /// Percentile bootstrap over replications (seeds): the replication is the unit,
    /// since episodes of one replication share a learner and beetles.
    SeedBootstrap,
    /// Wilson over episodes, for a single replication (a live run), where no seed-level
    /// interval exists; it treats episodes as independent and is too narrow for a learner.
    WilsonSingleSeed,
}

impl ExperimentSummary {
    /// The 95 % interval of the success rate that reports print: seed-level with two or
    /// more replications, Wilson over episodes with one (say which with `kind`).
    pub fn reported_interval(&self) -> (stats::Interval, RateInterval) {
        if self.seeds >= 2 {
            let ci = stats::Interval {
                low: self.success_ci_seed_low,
                high: self.success_ci_seed_high,
            };
            (ci, RateInterval::SeedBootstrap)
        } else {
            let ci = stats::Interval {
                low: self.success_ci_low,
                high: self.success_ci_high,
            };
            (ci, RateInterval::WilsonSingleSeed)
        }
    }
}

#[cfg(test)]
mod compare_spec_tests {
    use super::CompareSpec;

    #[test]
    fn compare_specs_parse_and_print_back() {
        let s: CompareSpec = "A:B".parse().unwrap();
        assert_eq!((s.a.as_str(), s.b.as_str(), s.paired), ("A", "B", true));
        assert_eq!(s.to_string(), "A:B");
        let u: CompareSpec = "III:II:unpaired".parse().unwrap();
        assert!(!u.paired);
        assert_eq!(u.to_string(), "III:II:unpaired");
        for bad in ["A", "A:", ":B", "A:B:sideways", "A:B:paired:x"] {
            assert!(bad.parse::<CompareSpec>().is_err(), "{bad}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(rep: u32, ep: u32, beetle: u32, ok: bool, it: u32) -> EpisodeRecord {
        EpisodeRecord {
            experiment: "X".into(),
            replication: rep,
            seed: u64::from(rep),
            episode: ep,
            beetle,
            iterations: it,
            lap_time_s: f64::from(it) * 10.0,
            result: crate::record::EpisodeResult::of(ok),
            // Two failure reasons, by the parity of the iterations.
            reason: match (ok, it % 2) {
                (true, _) => brids_env::EndReason::Success,
                (false, 0) => brids_env::EndReason::TimeCap,
                _ => brids_env::EndReason::RestrictedZone,
            },
            alpha: None,
            epsilon: None,
        }
    }

    fn meta() -> ExperimentMeta {
        ExperimentMeta {
            id: "X".into(),
            name: "x".into(),
            actor: "random".into(),
            robots: 1,
            actions: 8,
            sharing: "none".into(),
            reward: "none".into(),
            episodes: 3,
            beetles: 2,
            paper_success_rate: None,
            overrides: Vec::new(),
        }
    }

    /// rep 0: S F S (beetles 1 1 2); rep 1: F F S. 3/6 successes.
    fn two_seeds() -> [EpisodeRecord; 6] {
        [
            rec(0, 1, 1, true, 10),
            rec(0, 2, 1, false, 70),
            rec(0, 3, 2, true, 20),
            rec(1, 1, 1, false, 31),
            rec(1, 2, 1, false, 40),
            rec(1, 3, 2, true, 30),
        ]
    }

    #[test]
    fn summary_by_hand() {
        let recs = two_seeds();
        let refs: Vec<&EpisodeRecord> = recs.iter().collect();
        let s = summarise(meta(), &refs);
        assert_eq!((s.seeds, s.total_episodes, s.successes), (2, 6, 3));
        assert_eq!(s.success_rate, 0.5);
        // beetle 1: 1/4; beetle 2: 2/2
        assert_eq!(
            (s.per_beetle[0].successes, s.per_beetle[0].episodes),
            (1, 4)
        );
        assert_eq!(
            (s.per_beetle[1].successes, s.per_beetle[1].episodes),
            (2, 2)
        );
        // iterations of successes 10, 20, 30 → mean 20; failures 70, 31, 40 → median 40
        assert_eq!(s.iterations_success.unwrap().mean, 20.0);
        assert_eq!(s.iterations_failure.unwrap().median, 40.0);
        // per replication totals: 100 and 101 iterations
        assert_eq!(s.iterations_per_replication.unwrap().mean, 100.5);
        // learning curve: index 1 1/2, index 2 0/2, index 3 2/2
        let c: Vec<u64> = s.learning_curve.iter().map(|p| p.successes).collect();
        assert_eq!(c, vec![1, 0, 2]);
        // failure reasons: 70 → time_cap, 31 → restricted_zone, 40 → time_cap
        assert_eq!(s.failure_reasons.get("time_cap"), Some(&2));
        assert_eq!(s.failure_reasons.get("restricted_zone"), Some(&1));
        // per-seed rates 2/3 and 1/3: the bootstrap interval lies within them
        assert!(s.success_ci_seed_low >= 1.0 / 3.0 - 1e-12);
        assert!(s.success_ci_seed_high <= 2.0 / 3.0 + 1e-12);
        let cmp = compare_records("X", &refs, "X", &refs, true).unwrap();
        assert_eq!(cmp.test.difference, 0.0);
        assert_eq!(cmp.test.p_value, 1.0);
        // Paired with itself: every difference is 0, every sign flip as extreme.
        let p = cmp.paired.unwrap();
        assert_eq!((p.difference, p.p_value), (0.0, 1.0));
        assert!(
            compare_records("X", &refs, "X", &refs, false)
                .unwrap()
                .paired
                .is_none()
        );
    }

    #[test]
    fn reports_print_the_seed_interval_and_wilson_only_for_one_seed() {
        // Two seeds: 2/3 and 1/3. The seed bootstrap is reported, within [1/3, 2/3].
        let two = two_seeds();
        let s = summarise(meta(), &two.iter().collect::<Vec<_>>());
        let (ci, kind) = s.reported_interval();
        assert_eq!(kind, RateInterval::SeedBootstrap);
        assert_eq!(
            (ci.low, ci.high),
            (s.success_ci_seed_low, s.success_ci_seed_high)
        );
        // One seed: no seed-level interval exists; Wilson over its episodes is printed.
        let one = &two[..3];
        let s1 = summarise(meta(), &one.iter().collect::<Vec<_>>());
        let (ci1, kind1) = s1.reported_interval();
        assert_eq!(kind1, RateInterval::WilsonSingleSeed);
        assert_eq!((ci1.low, ci1.high), (s1.success_ci_low, s1.success_ci_high));
        // Wilson 95 % for 2/3: centre (2 + 1.96²/2)/(3 + 1.96²) = 3.9208/6.8416 = 0.5731,
        // half-width 1.96·sqrt(3·(2/3)·(1/3) + 1.96²/4)/6.8416 = 1.96·1.2756/6.8416 = 0.3654.
        assert!((ci1.low - 0.2077).abs() < 1e-3 && (ci1.high - 0.9385).abs() < 1e-3);
    }
}
