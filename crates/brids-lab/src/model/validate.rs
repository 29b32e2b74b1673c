//! `brids model validate`: the fit's own test on synthetic data from known parameters.
//!
//! - Recovery: simulate data at the truth, fit, and report per parameter the posterior
//!   median's error relative to the prior's width, whether the 90 % interval covers the
//!   truth, and whether the data identify it (90 % interval ≤ half the prior's width).
//! - Simulation-based calibration (Talts et al. 2018): draw truths from the prior, fit
//!   each one's data, and collect the truth's rank (posterior weight below it); a
//!   calibrated fit gives uniform ranks and 50 % / 90 % intervals that cover the truth
//!   that often.
//! - Shrinkage: the 90 % interval's width with more data against less.

use super::abc::{Abc, Distance, Outcome, Settings, weighted_quantile};
use super::posterior::values;
use super::priors::Prior;
use super::simulate::{BeetleSim, ExperimentPlan};
use super::stats::Summaries;
use crate::LabError;
use crate::preset::Preset;
use crate::seeds::mix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::BTreeSet;

/// A synthetic experiment: `episodes` episodes of `preset` (whole replications, the
/// last one cut short).
pub fn synthetic_plan(preset: &Preset, episodes: usize) -> ExperimentPlan {
    let per = preset.episodes().max(1);
    let reps = episodes.div_ceil(per);
    let plan = (0..reps)
        .map(|r| {
            let n = (episodes - r * per).min(per) as u32;
            (1..=n).collect::<BTreeSet<u32>>()
        })
        .collect();
    ExperimentPlan {
        preset: preset.clone(),
        episodes: plan,
    }
}

/// One parameter's recovery.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recovered {
    /// The --set path.
    pub name: String,
    /// The value the data were simulated at.
    pub truth: f64,
    /// Posterior median.
    pub median: f64,
    /// Posterior 5 % quantile.
    pub q05: f64,
    /// Posterior 95 % quantile.
    pub q95: f64,
    /// |median − truth| / prior width (in the prior's coordinate: [`Prior::fraction`]).
    pub relative_error: f64,
    /// q05 ≤ truth ≤ q95.
    pub covered: bool,
    /// (q95 − q05) / prior width (as the relative error).
    pub width_ratio: f64,
    /// width_ratio ≤ 0.5.
    pub identified: bool,
}

/// The marginal quantile `q` of parameter `k` of a fit's last population.
fn quantile(priors: &[Prior], outcome: &Outcome, k: usize, q: f64) -> f64 {
    let g = outcome.last();
    let col: Vec<f64> = values(priors, g).iter().map(|r| r[k]).collect();
    weighted_quantile(&col, &g.weight_values(), q)
}

/// Simulates the data at `truth` (seed `data_seed`) and fits them.
pub fn fit_synthetic(
    sim: &BeetleSim,
    truth: &[f64],
    data_seed: u64,
    settings: &Settings,
) -> Result<Outcome, LabError> {
    let observed: Summaries = Summaries::outcomes(&sim.episodes(truth, data_seed)?);
    let distance = Distance::new(observed);
    let abc = Abc {
        priors: &sim.priors,
        simulator: sim,
        distance: &distance,
        settings: settings.clone(),
    };
    abc.run(None, &mut |_| {})
}

/// Parameter recovery at `truth`.
pub fn recovery(
    sim: &BeetleSim,
    truth: &[f64],
    data_seed: u64,
    settings: &Settings,
) -> Result<(Vec<Recovered>, Outcome), LabError> {
    let outcome = fit_synthetic(sim, truth, data_seed, settings)?;
    let rows = sim
        .priors
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let (q05, median, q95) = (
                quantile(&sim.priors, &outcome, k, 0.05),
                quantile(&sim.priors, &outcome, k, 0.5),
                quantile(&sim.priors, &outcome, k, 0.95),
            );
            let width_ratio = p.fraction(q05, q95);
            Recovered {
                name: p.name(),
                truth: truth[k],
                median,
                q05,
                q95,
                relative_error: p.fraction(median, truth[k]),
                covered: q05 <= truth[k] && truth[k] <= q95,
                width_ratio,
                identified: width_ratio <= 0.5,
            }
        })
        .collect();
    Ok((rows, outcome))
}

/// Simulation-based calibration of one parameter over the data sets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The --set path.
    pub name: String,
    /// Each data set's rank of the truth: the posterior weight below it, in [0, 1].
    pub ranks: Vec<f64>,
    /// The ranks in ten equal bins.
    pub histogram: [u32; 10],
    /// Fraction of data sets whose 50 % interval (q25..q75) covers the truth.
    pub coverage50: f64,
    /// Fraction whose 90 % interval (q05..q95) covers the truth.
    pub coverage90: f64,
}

/// Simulation-based calibration over `datasets` truths drawn from the priors (seeded
/// by `seed`); `on_fit` hears after each fit (k, of).
pub fn calibration(
    sim: &BeetleSim,
    datasets: usize,
    seed: u64,
    settings: &Settings,
    on_fit: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Calibration>, LabError> {
    let d = sim.priors.len();
    let mut ranks = vec![Vec::new(); d];
    let mut cover = vec![(0u32, 0u32); d];
    for k in 0..datasets {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(mix(seed ^ 0x5bc) ^ k as u64));
        let truth: Vec<f64> = sim
            .priors
            .iter()
            .map(|p| {
                let (lo, hi) = p.internal_range();
                p.from_internal(lo + (hi - lo) * rng.random::<f64>())
            })
            .collect();
        let mut s = settings.clone();
        s.seed = rng.random();
        let outcome = fit_synthetic(sim, &truth, rng.random(), &s)?;
        let g = outcome.last();
        let w = g.weight_values();
        let total: f64 = w.iter().sum();
        let vals = values(&sim.priors, g);
        for i in 0..d {
            let below: f64 = vals
                .iter()
                .zip(&w)
                .filter(|(v, _)| v[i] < truth[i])
                .map(|(_, w)| w)
                .sum();
            ranks[i].push(below / total);
            let q = |x| quantile(&sim.priors, &outcome, i, x);
            cover[i].0 += u32::from(q(0.25) <= truth[i] && truth[i] <= q(0.75));
            cover[i].1 += u32::from(q(0.05) <= truth[i] && truth[i] <= q(0.95));
        }
        on_fit(k + 1, datasets);
    }
    Ok(sim
        .priors
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut histogram = [0u32; 10];
            for r in &ranks[i] {
                histogram[((r * 10.0) as usize).min(9)] += 1;
            }
            Calibration {
                name: p.name(),
                ranks: ranks[i].clone(),
                histogram,
                coverage50: f64::from(cover[i].0) / datasets.max(1) as f64,
                coverage90: f64::from(cover[i].1) / datasets.max(1) as f64,
            }
        })
        .collect())
}
