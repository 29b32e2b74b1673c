//! ABC-SMC: approximate Bayesian computation by sequential Monte Carlo with adaptive
//! tolerances (population Monte Carlo, Beaumont et al. 2009; Del Moral et al. 2012's
//! quantile schedule), written for brids; pyabc (PyPI) is the yardstick it is checked
//! against (docs/MODEL.md, "Fitting").
//!
//! Generation 0 draws the population from the prior. Each later generation t sets its
//! tolerance ε_t to the α-quantile of the previous population's distances, proposes by
//! drawing an ancestor by weight and moving it with a multivariate normal [`Kernel`],
//! simulates, and keeps proposals whose distance is ≤ ε_t until it has a population;
//! importance weights w ∝ prior / Σ_j W_j K(θ | θ_j) correct for the proposal.
//!
//! Determinism: proposal i of generation t draws from its own generator seeded by
//! (seed, t, i); proposals run in batches of the population size whatever the thread
//! count, and are accepted in index order, so the result depends on the seed alone.
//! Each finished generation is saved atomically to the fit's directory; a fit started
//! again there resumes from the last one and ends where an uninterrupted fit would.

use super::kernel::Kernel;
use super::priors::Prior;
use super::stats::{Summaries, wasserstein1};
use crate::LabError;
use crate::record::write_atomic;
use crate::seeds::mix;
use brids_env::draw::{exp, ln};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A model the fit can simulate: the summaries of one simulated copy of the data at
/// `values` (one per prior, in the prior's natural unit), from `seed` alone.
pub trait Simulator: Sync {
    /// Simulates once.
    fn simulate(&self, values: &[f64], seed: u64) -> Result<Summaries, LabError>;
}

/// The distance between the data's statistics and a simulation's: the sum over
/// statistics of each one's discrepancy (absolute difference of a scalar,
/// Wasserstein-1 of a sample) divided by its scale, the median discrepancy over
/// generation 0 (so that every statistic counts about equally a priori).
#[derive(Debug, Clone, PartialEq)]
pub struct Distance {
    observed: Summaries,
}

impl Distance {
    /// The distance to `observed`.
    pub fn new(observed: Summaries) -> Self {
        Distance { observed }
    }

    /// The observed statistics.
    pub fn observed(&self) -> &Summaries {
        &self.observed
    }

    /// The statistics' names, in the order of [`Distance::discrepancies`].
    pub fn names(&self) -> Vec<String> {
        self.observed.names().map(str::to_string).collect()
    }

    /// Each statistic's discrepancy from `sim`; infinite when `sim` lacks it.
    pub fn discrepancies(&self, sim: &Summaries) -> Vec<f64> {
        let scalars = self
            .observed
            .scalars
            .iter()
            .map(|(name, obs)| sim.scalar(name).map_or(f64::INFINITY, |s| (s - obs).abs()));
        let samples = self.observed.samples.iter().map(|(name, obs)| {
            sim.sample(name)
                .and_then(|s| wasserstein1(obs, s))
                .unwrap_or(f64::INFINITY)
        });
        scalars.chain(samples).collect()
    }
}

/// The scale of each statistic: its median discrepancy over `rows` (generation 0), or
/// its mean where the median is 0, or 1 where both are.
pub fn scales(rows: &[Vec<f64>]) -> Vec<f64> {
    let k = rows.first().map_or(0, Vec::len);
    (0..k)
        .map(|s| {
            let mut v: Vec<f64> = rows
                .iter()
                .map(|r| r[s])
                .filter(|x| x.is_finite())
                .collect();
            v.sort_by(f64::total_cmp);
            let median = v.get(v.len() / 2).copied().unwrap_or(0.0);
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            [median, mean].into_iter().find(|x| *x > 0.0).unwrap_or(1.0)
        })
        .collect()
}

fn scaled(disc: &[f64], scales: &[f64]) -> f64 {
    disc.iter().zip(scales).map(|(d, s)| d / s).sum()
}

/// The fit's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Particles per generation.
    pub population: usize,
    /// ε_t is this quantile of the previous generation's distances (0.5: the median).
    pub quantile: f64,
    /// Most simulations in all; a generation that would pass it is not started.
    pub budget: u64,
    /// Most generations, generation 0 included.
    pub max_generations: usize,
    /// Stop after a generation that accepted fewer than this fraction of its proposals.
    pub min_acceptance: f64,
    /// Stop once ε_t is at or below this.
    pub min_epsilon: f64,
    /// The kernel's covariance is this × the population's (2).
    pub kernel_scale: f64,
    /// The fit's seed.
    pub seed: u64,
}

impl Settings {
    /// Defaults for `population` particles and `budget` simulations.
    pub fn new(population: usize, budget: u64, seed: u64) -> Self {
        Settings {
            population,
            quantile: 0.5,
            budget,
            max_generations: 30,
            min_acceptance: 0.01,
            min_epsilon: 0.0,
            kernel_scale: 2.0,
            seed,
        }
    }

    fn check(&self) -> Result<(), LabError> {
        let mut p = Vec::new();
        if self.population < 2 {
            p.push(format!("population {} must be at least 2", self.population));
        }
        if !(self.quantile > 0.0 && self.quantile < 1.0) {
            p.push(format!("quantile {} must be in (0, 1)", self.quantile));
        }
        if self.budget < self.population as u64 {
            p.push(format!(
                "budget {} must be at least the population {} (generation 0)",
                self.budget, self.population
            ));
        }
        if self.max_generations == 0 {
            p.push("at least one generation".into());
        }
        match p.is_empty() {
            true => Ok(()),
            false => Err(LabError::Usage(format!("fit settings: {}", p.join("; ")))),
        }
    }
}

/// One generation's population, as saved after it finished.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Generation {
    /// 0, 1, ...
    pub t: usize,
    /// Its tolerance (`None` in generation 0: every prior draw is kept).
    pub epsilon: Option<Exact>,
    /// Particles in the internal coordinates of the priors.
    pub particles: Vec<Vec<Exact>>,
    /// Normalised importance weights.
    pub weights: Vec<Exact>,
    /// Each particle's distance.
    pub distances: Vec<Exact>,
    /// Each statistic's scale (the same in every generation; set by generation 0).
    pub scales: Vec<Exact>,
    /// Proposals simulated in this generation.
    pub proposed: u64,
    /// Simulations since the fit began, this generation's included.
    pub simulations: u64,
}

/// An f64 written to JSON exactly (its shortest round-trip text, as a string).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact(pub f64);

impl Serialize for Exact {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{:?}", self.0))
    }
}

impl<'de> Deserialize<'de> for Exact {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map(Exact).map_err(serde::de::Error::custom)
    }
}

fn exact(v: &[f64]) -> Vec<Exact> {
    v.iter().copied().map(Exact).collect()
}

fn plain(v: &[Exact]) -> Vec<f64> {
    v.iter().map(|e| e.0).collect()
}

impl Generation {
    /// The particles as plain numbers (internal coordinates).
    pub fn points(&self) -> Vec<Vec<f64>> {
        self.particles.iter().map(|p| plain(p)).collect()
    }
    /// The weights as plain numbers.
    pub fn weight_values(&self) -> Vec<f64> {
        plain(&self.weights)
    }
    /// The distances as plain numbers.
    pub fn distance_values(&self) -> Vec<f64> {
        plain(&self.distances)
    }
    /// Kish's effective sample size (Σw)² / Σw².
    pub fn ess(&self) -> f64 {
        ess(&self.weight_values())
    }
    /// Accepted / proposed.
    pub fn acceptance(&self) -> f64 {
        self.particles.len() as f64 / self.proposed.max(1) as f64
    }
}

/// Kish's effective sample size (Σw)² / Σw².
pub fn ess(w: &[f64]) -> f64 {
    let s: f64 = w.iter().sum();
    let s2: f64 = w.iter().map(|x| x * x).sum();
    if s2 > 0.0 { s * s / s2 } else { 0.0 }
}

/// The `q`-quantile of `values` under `weights`: the least value whose cumulative
/// weight reaches q of the total.
pub fn weighted_quantile(values: &[f64], weights: &[f64], q: f64) -> f64 {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|a, b| values[*a].total_cmp(&values[*b]));
    let total: f64 = weights.iter().sum();
    let mut cum = 0.0;
    for i in &order {
        cum += weights[*i];
        if cum >= q * total {
            return values[*i];
        }
    }
    order.last().map_or(f64::NAN, |i| values[*i])
}

/// Why a fit stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The next generation did not fit in the budget.
    Budget,
    /// The last generation was the `max_generations`th.
    Generations,
    /// The last generation accepted fewer than `min_acceptance` of its proposals.
    Acceptance,
    /// ε reached `min_epsilon`.
    Epsilon,
}

/// What a finished fit saved besides its generations (`finished.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finished {
    /// Why it stopped.
    pub reason: StopReason,
    /// Every simulation run, those of a generation the budget cut short included.
    pub simulations: u64,
}

/// A fit's result: every generation and why it stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Generations 0.. in order; the last is the posterior sample.
    pub generations: Vec<Generation>,
    /// Why it stopped and how many simulations it ran.
    pub finished: Finished,
}

impl Outcome {
    /// The final population.
    pub fn last(&self) -> &Generation {
        self.generations.last().expect("a fit has generation 0")
    }
}

/// Where a fit keeps its generations: `DIR/generations/gen-NNN.json`, `DIR/fit.json`
/// (what was fitted, to refuse resuming a different fit) and `DIR/finished.json`.
#[derive(Debug, Clone)]
pub struct Store {
    dir: PathBuf,
}

impl Store {
    /// Opens (creating) `dir` for a fit described by `fingerprint` (any JSON naming the
    /// data, priors and settings). A directory holding another fit is refused.
    pub fn open(dir: &Path, fingerprint: &serde_json::Value) -> Result<Store, LabError> {
        let path = dir.join("fit.json");
        let text = serde_json::to_string_pretty(fingerprint).expect("JSON serializes");
        match std::fs::read_to_string(&path) {
            Ok(old) => {
                let old: serde_json::Value =
                    serde_json::from_str(&old).map_err(|e| LabError::Malformed {
                        path: path.clone(),
                        line: e.line(),
                        message: e.to_string(),
                    })?;
                if &old != fingerprint {
                    return Err(LabError::Usage(format!(
                        "{} holds another fit (its data, priors or settings differ from \
                         these); give a new --out, or the same arguments to resume it",
                        dir.display()
                    )));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                write_atomic(&path, format!("{text}\n").as_bytes())?;
            }
            Err(e) => return Err(LabError::io(&path, e)),
        }
        Ok(Store {
            dir: dir.to_path_buf(),
        })
    }

    /// The fit's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn gen_path(&self, t: usize) -> PathBuf {
        self.dir
            .join("generations")
            .join(format!("gen-{t:03}.json"))
    }

    fn save(&self, g: &Generation) -> Result<(), LabError> {
        let text = serde_json::to_string(g).expect("JSON serializes");
        write_atomic(&self.gen_path(g.t), format!("{text}\n").as_bytes())
    }

    pub(super) fn read_json<T: serde::de::DeserializeOwned>(
        path: &Path,
    ) -> Result<Option<T>, LabError> {
        match std::fs::read_to_string(path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| LabError::Malformed {
                    path: path.to_path_buf(),
                    line: e.line(),
                    message: e.to_string(),
                }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(LabError::io(path, e)),
        }
    }

    /// Every saved generation, 0.. in order (stops at the first missing one).
    pub fn load(&self) -> Result<Vec<Generation>, LabError> {
        let mut out = Vec::new();
        while let Some(g) = Self::read_json::<Generation>(&self.gen_path(out.len()))? {
            out.push(g);
        }
        Ok(out)
    }

    fn finished(&self) -> Result<Option<Finished>, LabError> {
        Self::read_json(&self.dir.join("finished.json"))
    }

    fn finish(&self, f: &Finished) -> Result<(), LabError> {
        let text = serde_json::to_string_pretty(f).expect("JSON serializes");
        write_atomic(
            &self.dir.join("finished.json"),
            format!("{text}\n").as_bytes(),
        )
    }
}

/// What the fit reports after each generation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// The generation.
    pub t: usize,
    /// Its tolerance (∞ for generation 0).
    pub epsilon: f64,
    /// Accepted / proposed.
    pub acceptance: f64,
    /// Effective sample size.
    pub ess: f64,
    /// Simulations so far.
    pub simulations: u64,
    /// Whether it was read back from the store rather than computed.
    pub resumed: bool,
}

/// One proposal's outcome.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Proposal {
    /// The proposal in the priors' internal coordinates.
    pub(super) internal: Vec<f64>,
    /// Its discrepancy to the data, one per statistic.
    pub(super) discrepancies: Vec<f64>,
}

/// Where the batches of proposals of a generation are simulated (each batch is the
/// population's size; a batch saved in the fit's directory is read, wherever it ran).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Batches {
    /// Here, on the current rayon pool (and saved, when the fit has a directory, so a
    /// killed fit loses at most the batch it was running).
    Here,
    /// Elsewhere (a Slurm job array, `brids model fit --slurm`): the run stops at the
    /// first batch not saved yet and says which it needs.
    Elsewhere,
}

/// How [`Abc::run_with`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Run {
    /// The fit finished.
    Finished(Outcome),
    /// The fit needs batches simulated elsewhere ([`Abc::simulate_batch`]) before it
    /// can go on.
    Needs(Needed),
}

/// The batches a fit waits for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Needed {
    /// The generation.
    pub t: usize,
    /// Its first batch not saved yet: the fit cannot go on without it.
    pub first: u64,
    /// How many batches from `first` on the generation likely needs (from the last
    /// generation's acceptance, with a margin), at least 1.
    pub likely: u64,
    /// How many batches from `first` on the budget allows, at least 1.
    pub allowed: u64,
}

/// How one generation's run ended.
enum Step {
    /// It has its population.
    Done(Generation),
    /// The budget ran out first, after this many simulations.
    Budget(u64),
    /// Batch `batch` is not saved and runs elsewhere; `accepted` proposals so far.
    Missing { batch: u64, accepted: usize },
}

/// An ABC-SMC fit of `priors` by `simulator` against `distance`.
pub struct Abc<'a, S: Simulator> {
    /// The parameters, in order.
    pub priors: &'a [Prior],
    /// The model.
    pub simulator: &'a S,
    /// The data's statistics.
    pub distance: &'a Distance,
    /// Population, budget, seed, ...
    pub settings: Settings,
}

impl<S: Simulator> Abc<'_, S> {
    /// Runs (or resumes from `store`) the fit; `progress` hears of every generation.
    pub fn run(
        &self,
        store: Option<&Store>,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Outcome, LabError> {
        match self.run_with(store, Batches::Here, progress)? {
            Run::Finished(outcome) => Ok(outcome),
            Run::Needs(n) => unreachable!("a fit run here needs no batch elsewhere: {n:?}"),
        }
    }

    /// As [`Abc::run`], with the batches of proposals simulated where `batches` says:
    /// with [`Batches::Elsewhere`] the run stops at the first batch not yet saved in
    /// `store` and says which it needs ([`Run::Needs`]); run again once they are saved,
    /// it goes on where it stopped and ends where a fit run here would.
    pub fn run_with(
        &self,
        store: Option<&Store>,
        batches: Batches,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Run, LabError> {
        self.settings.check()?;
        if batches == Batches::Elsewhere && store.is_none() {
            return Err(LabError::Usage(
                "a fit whose batches run elsewhere needs a directory to meet them in".into(),
            ));
        }
        let mut gens = match store {
            Some(s) => s.load()?,
            None => Vec::new(),
        };
        for g in &gens {
            progress(report(g, true));
        }
        if let Some(finished) = store.map(Store::finished).transpose()?.flatten() {
            if !gens.is_empty() {
                return Ok(Run::Finished(Outcome {
                    generations: gens,
                    finished,
                }));
            }
        }
        let mut simulations = gens.last().map_or(0, |g| g.simulations);
        let reason = loop {
            if let Some(reason) = gens.last().and_then(|g| self.stop_after(g, gens.len())) {
                break reason;
            }
            let next = match self.generation(gens.last(), simulations, store, batches)? {
                Step::Done(next) => next,
                Step::Budget(used) => {
                    simulations += used;
                    break StopReason::Budget;
                }
                Step::Missing { batch, accepted } => {
                    return Ok(Run::Needs(self.needed(
                        gens.last(),
                        simulations,
                        batch,
                        accepted,
                    )));
                }
            };
            simulations = next.simulations;
            if let Some(s) = store {
                s.save(&next)?;
                s.forget_batches(next.t)?;
            }
            progress(report(&next, false));
            gens.push(next);
        };
        let finished = Finished {
            reason,
            simulations,
        };
        if let Some(s) = store {
            s.finish(&finished)?;
            // A generation the budget cut short leaves batches nothing will read.
            s.forget_batches(gens.len())?;
        }
        Ok(Run::Finished(Outcome {
            generations: gens,
            finished,
        }))
    }

    fn stop_after(&self, g: &Generation, count: usize) -> Option<StopReason> {
        let s = &self.settings;
        if count >= s.max_generations {
            Some(StopReason::Generations)
        } else if g.t > 0 && g.acceptance() < s.min_acceptance {
            Some(StopReason::Acceptance)
        } else if g.epsilon.is_some_and(|e| e.0 <= s.min_epsilon) {
            Some(StopReason::Epsilon)
        } else {
            None
        }
    }

    /// Runs the generation after `prev` (generation 0 with none), `done` simulations
    /// into the fit, its batches from `store` where saved there, else as `batches` says.
    fn generation(
        &self,
        prev: Option<&Generation>,
        done: u64,
        store: Option<&Store>,
        batches: Batches,
    ) -> Result<Step, LabError> {
        let n = self.settings.population;
        let t = prev.map_or(0, |g| g.t + 1);
        let proposer = Proposer::new(self, prev);
        let epsilon = prev.map(|g| {
            weighted_quantile(
                &g.distance_values(),
                &g.weight_values(),
                self.settings.quantile,
            )
        });
        let scales = prev.map(|g| plain(&g.scales));
        let mut accepted: Vec<Proposal> = Vec::new();
        let mut used = 0u64;
        let mut batch = 0u64;
        while accepted.len() < n {
            if done + used + n as u64 > self.settings.budget {
                return Ok(Step::Budget(used));
            }
            let saved = match store {
                Some(s) => s.load_batch(t, batch, n, self.priors.len())?,
                None => None,
            };
            let props = match (saved, batches) {
                (Some(props), _) => props,
                (None, Batches::Here) => {
                    let props = proposer.batch(t, batch)?;
                    if let Some(s) = store {
                        s.save_batch(t, batch, &props)?;
                    }
                    props
                }
                (None, Batches::Elsewhere) => {
                    return Ok(Step::Missing {
                        batch,
                        accepted: accepted.len(),
                    });
                }
            };
            used += n as u64;
            batch += 1;
            for p in props {
                let keep = match (&scales, epsilon) {
                    (Some(sc), Some(eps)) => scaled(&p.discrepancies, sc) <= eps,
                    _ => p.discrepancies.iter().all(|d| d.is_finite()),
                };
                if keep && accepted.len() < n {
                    accepted.push(p);
                }
            }
        }
        Ok(Step::Done(self.population(
            t,
            prev,
            &proposer,
            accepted,
            epsilon,
            done + used,
        )))
    }

    /// Generation `t` from its `accepted` proposals (scales set by generation 0).
    fn population(
        &self,
        t: usize,
        prev: Option<&Generation>,
        proposer: &Proposer<'_, S>,
        accepted: Vec<Proposal>,
        epsilon: Option<f64>,
        simulations: u64,
    ) -> Generation {
        let n = accepted.len();
        let scales = prev.map(|g| plain(&g.scales)).unwrap_or_else(|| {
            self::scales(
                &accepted
                    .iter()
                    .map(|p| p.discrepancies.clone())
                    .collect::<Vec<_>>(),
            )
        });
        let points: Vec<Vec<f64>> = accepted.iter().map(|p| p.internal.clone()).collect();
        let weights = match prev {
            None => vec![1.0 / n as f64; n],
            Some(g) => importance_weights(&points, g, &proposer.kernel),
        };
        let distances: Vec<f64> = accepted
            .iter()
            .map(|p| scaled(&p.discrepancies, &scales))
            .collect();
        let before = prev.map_or(0, |g| g.simulations);
        Generation {
            t,
            epsilon: epsilon.map(Exact),
            particles: points.iter().map(|p| exact(p)).collect(),
            weights: exact(&weights),
            distances: exact(&distances),
            scales: exact(&scales),
            proposed: simulations - before,
            simulations,
        }
    }
}

fn report(g: &Generation, resumed: bool) -> Progress {
    Progress {
        t: g.t,
        epsilon: g.epsilon.map_or(f64::INFINITY, |e| e.0),
        acceptance: g.acceptance(),
        ess: g.ess(),
        simulations: g.simulations,
        resumed,
    }
}

/// w_i ∝ 1 / Σ_j W_j K(θ_i | θ_j) (the prior is uniform on its support, where every
/// accepted particle lies), computed with log-sum-exp; normalised.
fn importance_weights(points: &[Vec<f64>], prev: &Generation, kernel: &Kernel) -> Vec<f64> {
    let anc = prev.points();
    let log_w: Vec<f64> = prev.weight_values().iter().map(|w| ln(*w)).collect();
    let log_q: Vec<f64> = points
        .par_iter()
        .map(|x| {
            let terms: Vec<f64> = anc
                .iter()
                .zip(&log_w)
                .map(|(c, lw)| lw + kernel.log_density(x, c))
                .collect();
            let m = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            m + ln(terms.iter().map(|v| exp(v - m)).sum::<f64>())
        })
        .collect();
    let raw: Vec<f64> = log_q.iter().map(|q| -q).collect();
    let m = raw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = raw.iter().map(|r| exp(r - m)).collect();
    let total: f64 = w.iter().sum();
    w.iter().map(|x| x / total).collect()
}

/// Draws proposals for one generation.
pub(super) struct Proposer<'a, S: Simulator> {
    abc: &'a Abc<'a, S>,
    ancestors: Vec<Vec<f64>>,
    cumulative: Vec<f64>,
    kernel: Kernel,
    ranges: Vec<(f64, f64)>,
}

impl<'a, S: Simulator> Proposer<'a, S> {
    pub(super) fn new(abc: &'a Abc<'a, S>, prev: Option<&Generation>) -> Self {
        let ranges: Vec<(f64, f64)> = abc.priors.iter().map(Prior::internal_range).collect();
        let floor: Vec<f64> = ranges.iter().map(|(lo, hi)| (hi - lo) * 1e-6).collect();
        let (ancestors, weights) = prev.map_or((Vec::new(), Vec::new()), |g| {
            (g.points(), g.weight_values())
        });
        let kernel =
            Kernel::for_population(&ancestors, &weights, abc.settings.kernel_scale, &floor);
        let mut cum = 0.0;
        let cumulative = weights
            .iter()
            .map(|w| {
                cum += w;
                cum
            })
            .collect();
        Proposer {
            abc,
            ancestors,
            cumulative,
            kernel,
            ranges,
        }
    }

    fn inside(&self, x: &[f64]) -> bool {
        x.iter()
            .zip(&self.ranges)
            .all(|(v, (lo, hi))| lo <= v && v <= hi)
    }

    /// Batch `b` of generation `t`: proposals b·n .. (b + 1)·n, simulated in parallel.
    pub(super) fn batch(&self, t: usize, b: u64) -> Result<Vec<Proposal>, LabError> {
        let n = self.abc.settings.population as u64;
        (0..n)
            .into_par_iter()
            .map(|k| self.propose(t, b * n + k))
            .collect()
    }

    /// Proposal `i` of generation `t`: a prior draw in generation 0, else an ancestor
    /// drawn by weight and moved by the kernel until it lands inside the prior; then
    /// simulated.
    fn propose(&self, t: usize, i: u64) -> Result<Proposal, LabError> {
        let seed = self.abc.settings.seed;
        let mut rng = ChaCha8Rng::seed_from_u64(mix(mix(mix(seed) ^ t as u64) ^ i));
        let internal = if self.ancestors.is_empty() {
            self.ranges
                .iter()
                .map(|(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
                .collect()
        } else {
            self.move_ancestor(&mut rng)?
        };
        let values: Vec<f64> = self
            .abc
            .priors
            .iter()
            .zip(&internal)
            .map(|(p, x)| p.from_internal(*x))
            .collect();
        let sim = self.abc.simulator.simulate(&values, rng.random::<u64>())?;
        Ok(Proposal {
            discrepancies: self.abc.distance.discrepancies(&sim),
            internal,
        })
    }

    fn move_ancestor(&self, rng: &mut ChaCha8Rng) -> Result<Vec<f64>, LabError> {
        let total = *self.cumulative.last().expect("a population");
        for _ in 0..100_000 {
            let u = rng.random::<f64>() * total;
            let j = self
                .cumulative
                .partition_point(|c| *c < u)
                .min(self.ancestors.len() - 1);
            let x = self.kernel.perturb(&self.ancestors[j], rng);
            if self.inside(&x) {
                return Ok(x);
            }
        }
        Err(LabError::Usage(
            "the kernel's proposals keep leaving the prior's range (100000 tries)".into(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_quantiles_and_ess_by_hand() {
        // Values 3, 1, 2 with weights 1, 1, 2: sorted 1 (¼), 2 (½), 3 (¼); cumulative
        // ¼, ¾, 1. The median is the first value whose cumulative weight reaches ½: 2.
        let (v, w) = ([3.0, 1.0, 2.0], [1.0, 1.0, 2.0]);
        assert_eq!(weighted_quantile(&v, &w, 0.5), 2.0);
        assert_eq!(weighted_quantile(&v, &w, 0.25), 1.0);
        assert_eq!(weighted_quantile(&v, &w, 0.9), 3.0);
        // (1 + 1 + 2)² / (1 + 1 + 4) = 16 / 6.
        assert!((ess(&w) - 16.0 / 6.0).abs() < 1e-15);
        assert_eq!(ess(&[0.25; 4]), 4.0);
    }

    #[test]
    fn distance_by_hand() {
        let mut obs = Summaries::default();
        obs.push_scalar("success/A", 0.5);
        obs.push_sample("iterations/A", vec![10.0, 20.0]);
        let d = Distance::new(obs);
        let mut sim = Summaries::default();
        sim.push_scalar("success/A", 0.75);
        sim.push_sample("iterations/A", vec![12.0, 24.0]);
        // |0.75 − 0.5| = 0.25; W1 of equal-size samples: (2 + 4) / 2 = 3.
        assert_eq!(d.discrepancies(&sim), vec![0.25, 3.0]);
        assert_eq!(d.names(), vec!["success/A", "iterations/A"]);
        // Scales 0.5 and 6: 0.25/0.5 + 3/6 = 1.
        assert_eq!(scaled(&[0.25, 3.0], &[0.5, 6.0]), 1.0);
        // A statistic the simulation lacks is infinitely far.
        assert_eq!(d.discrepancies(&Summaries::default())[0], f64::INFINITY);
    }

    #[test]
    fn scales_by_hand() {
        // Column 0: 1, 3, 2 → median (index 1 of sorted 1, 2, 3) 2. Column 1: 0, 0, 3 →
        // median 0, so the mean 1. Column 2: all 0 → 1.
        let rows = vec![
            vec![1.0, 0.0, 0.0],
            vec![3.0, 0.0, 0.0],
            vec![2.0, 3.0, 0.0],
        ];
        assert_eq!(scales(&rows), vec![2.0, 1.0, 1.0]);
    }

    #[test]
    fn importance_weights_by_hand() {
        // Two ancestors at 0 and 1 with weights ¾ and ¼, kernel variance 1 (identity
        // Cholesky factor). A new particle at 0 has q = ¾ + ¼ e^−½, one at 1 has
        // q = ¾ e^−½ + ¼; w ∝ 1/q.
        let prev = Generation {
            t: 0,
            epsilon: None,
            particles: vec![vec![Exact(0.0)], vec![Exact(1.0)]],
            weights: vec![Exact(0.75), Exact(0.25)],
            distances: vec![Exact(0.0); 2],
            scales: vec![Exact(1.0)],
            proposed: 2,
            simulations: 2,
        };
        let k = Kernel::for_population(&[vec![0.0]], &[1.0], 1.0, &[1.0]);
        let w = importance_weights(&[vec![0.0], vec![1.0]], &prev, &k);
        let e = (-0.5f64).exp();
        let (a, b) = (1.0 / (0.75 + 0.25 * e), 1.0 / (0.75 * e + 0.25));
        assert!((w[0] - a / (a + b)).abs() < 1e-12, "{w:?}");
        assert!((w[1] - b / (a + b)).abs() < 1e-12, "{w:?}");
    }

    #[test]
    fn settings_report_every_problem() {
        let mut s = Settings::new(1, 0, 1);
        s.quantile = 1.0;
        s.max_generations = 0;
        let e = s.check().unwrap_err().to_string();
        for part in ["population 1", "quantile 1", "budget 0", "one generation"] {
            assert!(e.contains(part), "{e}");
        }
    }
}
