//! Summary statistics: what the fit's distance compares between the data and a simulated
//! copy of them. Named scalars (a success rate, the fraction of episodes that ended by
//! exhaustion) are compared by their difference; named samples (the iterations of every
//! episode, each insect's success rate) by the Wasserstein-1 distance between their
//! empirical distributions, so that spread and shape count, not only the mean.
//!
//! Outcome statistics come from [`Summaries::outcomes`]; trajectory statistics are added
//! to the same container by `model::trajectory_stats`.

use super::obs::EpisodeObs;
use brids_env::EndReason;
use std::collections::BTreeMap;

/// Named scalar and sample statistics of one data set (observed or simulated). Names are
/// `kind/experiment[/detail]`, e.g. `success/A`, `end/B/exhausted`, `iterations/A`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summaries {
    /// Scalar statistics, compared by their absolute difference.
    pub scalars: Vec<(String, f64)>,
    /// Sample statistics, compared by the Wasserstein-1 distance.
    pub samples: Vec<(String, Vec<f64>)>,
}

impl Summaries {
    /// Adds a scalar statistic.
    pub fn push_scalar(&mut self, name: impl Into<String>, value: f64) {
        self.scalars.push((name.into(), value));
    }

    /// Adds a sample statistic.
    pub fn push_sample(&mut self, name: impl Into<String>, values: Vec<f64>) {
        self.samples.push((name.into(), values));
    }

    /// Appends every statistic of `other`.
    pub fn extend(&mut self, other: Summaries) {
        self.scalars.extend(other.scalars);
        self.samples.extend(other.samples);
    }

    /// The scalar statistic named `name`.
    pub fn scalar(&self, name: &str) -> Option<f64> {
        self.scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    /// The sample statistic named `name`.
    pub fn sample(&self, name: &str) -> Option<&[f64]> {
        self.samples
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// The kind of a statistic's name: what comes before its first `/` (`success` of
    /// `success/A`, `end` of `end/B/exhausted`).
    pub fn kind(name: &str) -> &str {
        name.split('/').next().unwrap_or(name)
    }

    /// Only the statistics of the given kinds (`--statistics success --statistics
    /// insect_success`: fit success without lap times, say); none given: all. A kind
    /// the data have no statistic of is an error listing the kinds there are.
    pub fn only_kinds(self, kinds: &[String]) -> Result<Summaries, crate::LabError> {
        if kinds.is_empty() {
            return Ok(self);
        }
        let present: std::collections::BTreeSet<&str> = self.names().map(Self::kind).collect();
        super::obs::all_present("--statistics", kinds, present)?;
        let keep = |n: &String| kinds.iter().any(|k| k == Self::kind(n));
        Ok(Summaries {
            scalars: self.scalars.into_iter().filter(|(n, _)| keep(n)).collect(),
            samples: self.samples.into_iter().filter(|(n, _)| keep(n)).collect(),
        })
    }

    /// Every statistic's name, scalars first.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.scalars
            .iter()
            .map(|(n, _)| n.as_str())
            .chain(self.samples.iter().map(|(n, _)| n.as_str()))
    }

    /// Outcome statistics of `episodes`, per experiment (in name order):
    /// - `success/E`: the fraction of E's episodes that succeeded;
    /// - `insect_success/E` (sample): each insect's success rate, one value per insect
    ///   and replication, when every episode of E names its insect;
    /// - `end/E/REASON`: the fraction that ended for each reason, when every episode of
    ///   E gives its end reason;
    /// - `iterations/E`, `duration_s/E` (samples): per episode, when every episode of E
    ///   gives them.
    pub fn outcomes(episodes: &[EpisodeObs]) -> Summaries {
        let mut by_experiment: BTreeMap<&str, Vec<&EpisodeObs>> = BTreeMap::new();
        for e in episodes {
            by_experiment.entry(&e.experiment).or_default().push(e);
        }
        let mut out = Summaries::default();
        for (exp, eps) in by_experiment {
            let n = eps.len() as f64;
            let successes = eps.iter().filter(|e| e.success).count() as f64;
            out.push_scalar(format!("success/{exp}"), successes / n);
            if let Some(rates) = insect_success(&eps) {
                out.push_sample(format!("insect_success/{exp}"), rates);
            }
            let reasons: Option<Vec<EndReason>> = eps.iter().map(|e| e.end_reason).collect();
            if let Some(reasons) = reasons {
                for r in EndReason::ALL {
                    let k = reasons.iter().filter(|x| **x == r).count() as f64;
                    out.push_scalar(format!("end/{exp}/{}", r.name()), k / n);
                }
            }
            let iterations: Option<Vec<f64>> =
                eps.iter().map(|e| e.iterations.map(f64::from)).collect();
            if let Some(v) = iterations {
                out.push_sample(format!("iterations/{exp}"), v);
            }
            let durations: Option<Vec<f64>> = eps.iter().map(|e| e.duration_s).collect();
            if let Some(v) = durations {
                out.push_sample(format!("duration_s/{exp}"), v);
            }
        }
        out
    }
}

/// Each insect's success rate (one value per (replication, insect), in key order), or
/// `None` when some episode does not name its insect.
fn insect_success(eps: &[&EpisodeObs]) -> Option<Vec<f64>> {
    let mut counts: BTreeMap<(Option<u32>, &str), (u32, u32)> = BTreeMap::new();
    for e in eps {
        let insect = e.insect.as_deref()?;
        let c = counts.entry((e.replication, insect)).or_default();
        c.0 += u32::from(e.success);
        c.1 += 1;
    }
    Some(
        counts
            .values()
            .map(|(k, n)| f64::from(*k) / f64::from(*n))
            .collect(),
    )
}

/// The Wasserstein-1 (earth mover's) distance between the empirical distributions of `a`
/// and `b`: ∫ |F_a(x) − F_b(x)| dx. `None` when either is empty or holds a NaN. The
/// samples may differ in size.
pub fn wasserstein1(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.is_empty() || b.is_empty() || a.iter().chain(b).any(|x| x.is_nan()) {
        return None;
    }
    let mut a = a.to_vec();
    let mut b = b.to_vec();
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (mut i, mut j) = (0, 0);
    let mut total = 0.0;
    let mut x = a[0].min(b[0]);
    // Walk the merged sorted points; between consecutive points both CDFs are constant.
    while i < a.len() || j < b.len() {
        let next = match (a.get(i), b.get(j)) {
            (Some(p), Some(q)) => p.min(*q),
            (Some(p), None) => *p,
            (None, Some(q)) => *q,
            (None, None) => unreachable!("the loop condition"),
        };
        total += (i as f64 / na - j as f64 / nb).abs() * (next - x);
        x = next;
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(exp: &str, insect: &str, success: bool, iterations: u32) -> EpisodeObs {
        EpisodeObs {
            experiment: exp.into(),
            insect: Some(insect.into()),
            replication: Some(0),
            episode: 1,
            success,
            end_reason: Some(if success {
                EndReason::Success
            } else {
                EndReason::Exhausted
            }),
            iterations: Some(iterations),
            duration_s: None,
        }
    }

    #[test]
    fn wasserstein_by_hand() {
        // Equal-size samples: the mean absolute difference of the sorted values,
        // (|1 − 2| + |3 − 5|) / 2 = 1.5.
        assert_eq!(wasserstein1(&[3.0, 1.0], &[2.0, 5.0]), Some(1.5));
        // A shift by c moves every point by c: W1 = 2.
        assert_eq!(wasserstein1(&[0.0, 1.0, 4.0], &[2.0, 3.0, 6.0]), Some(2.0));
        // Sizes 1 and 2: F_a jumps at 0, F_b is 1/2 on [0, 2): ∫ = 0.5 · 2 = 1.
        assert_eq!(wasserstein1(&[0.0], &[0.0, 2.0]), Some(1.0));
        assert_eq!(wasserstein1(&[1.0, 2.0], &[2.0, 1.0]), Some(0.0));
        assert_eq!(wasserstein1(&[], &[1.0]), None);
        assert_eq!(wasserstein1(&[f64::NAN], &[1.0]), None);
    }

    #[test]
    fn only_kinds_keeps_named_kinds_and_lists_what_there_is() {
        let eps = vec![ep("A", "1", true, 10), ep("A", "2", false, 30)];
        let all = Summaries::outcomes(&eps);
        let kinds: Vec<&str> = all.names().map(Summaries::kind).collect();
        assert!(
            kinds.contains(&"end") && kinds.contains(&"iterations"),
            "{kinds:?}"
        );
        let kept = all
            .clone()
            .only_kinds(&["success".into(), "iterations".into()])
            .unwrap();
        let names: Vec<&str> = kept.names().collect();
        // success/A = 1/2 is the only scalar left (end/A/... go); iterations/A the only sample.
        assert_eq!(names, ["success/A", "iterations/A"]);
        assert_eq!(kept.scalar("success/A"), Some(0.5));
        assert_eq!(all.clone().only_kinds(&[]).unwrap(), all);
        let err = all
            .only_kinds(&["duration_s".into()])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("--statistics duration_s: not in the data, which hold end, insect_success, iterations, success"),
            "{err}"
        );
    }

    #[test]
    fn outcome_statistics_by_hand() {
        let eps = vec![
            ep("B", "1", true, 10),
            ep("B", "1", false, 70),
            ep("B", "2", true, 20),
            ep("A", "1", false, 5),
        ];
        let s = Summaries::outcomes(&eps);
        // A before B (name order); B: 2 of 3 succeeded.
        assert_eq!(s.scalars[0], ("success/A".to_string(), 0.0));
        assert_eq!(s.scalar("success/B"), Some(2.0 / 3.0));
        assert_eq!(s.scalar("end/B/exhausted"), Some(1.0 / 3.0));
        assert_eq!(s.scalar("end/B/time_cap"), Some(0.0));
        // Insect 1 of B: 1 of 2; insect 2: 1 of 1.
        assert_eq!(s.sample("insect_success/B"), Some(&[0.5, 1.0][..]));
        assert_eq!(s.sample("iterations/B"), Some(&[10.0, 70.0, 20.0][..]));
        // No durations given: no duration statistic.
        assert_eq!(s.sample("duration_s/B"), None);
    }

    #[test]
    fn missing_fields_drop_their_statistics() {
        let mut e = ep("A", "1", true, 3);
        e.insect = None;
        e.end_reason = None;
        e.iterations = None;
        let s = Summaries::outcomes(&[e]);
        assert_eq!(s.names().collect::<Vec<_>>(), vec!["success/A"]);
    }
}
