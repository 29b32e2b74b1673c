//! `brids model fit`: data → observed statistics → ABC-SMC over the chosen `[beetle]`
//! parameters → the fit's directory (posterior.csv, summary.json, pairplot.svg,
//! beetle.toml; generations/ and fit.json to resume from).

use super::abc::{Abc, Batches, Distance, Needed, Outcome, Progress, Run, Settings, Store};
use super::obs::{DataSet, EpisodeObs, TrajectoryObs};
use super::pairplot::pair_plot;
use super::posterior::{beetle_toml, hpd_index, posterior_csv, summary_json};
use super::priors::Prior;
use super::simulate::{BeetleSim, ExperimentPlan};
use super::stats::Summaries;
use super::trajectory_stats::trajectory_summaries;
use crate::LabError;
use crate::record::write_atomic;
use std::path::{Path, PathBuf};

/// The data's statistics: outcome statistics of every episode of every data set and,
/// where the data hold poses, the trajectory statistics of `model::trajectory_stats`
/// (the simulated copies then record trajectories too). `untracked/` is left out: how
/// often a camera lost the beetle says nothing about the beetle, and a simulator never
/// loses it.
pub fn observed_statistics(data: &[DataSet]) -> Summaries {
    let all: Vec<EpisodeObs> = data
        .iter()
        .flat_map(|d| d.episodes.iter().cloned())
        .collect();
    let paths: Vec<TrajectoryObs> = data
        .iter()
        .flat_map(|d| d.trajectories.iter().cloned())
        .collect();
    let mut s = Summaries::outcomes(&all);
    let mut t = trajectory_summaries(&paths);
    t.scalars.retain(|(n, _)| Summaries::kind(n) != "untracked");
    s.extend(t);
    s
}

/// What the fit writes, and where.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// The ABC-SMC outcome.
    pub outcome: Outcome,
    /// The fit's directory.
    pub dir: PathBuf,
    /// The highest-density draw, natural units, in the priors' order.
    pub best: Vec<f64>,
    /// `summary.json`'s content.
    pub summary: serde_json::Value,
}

/// Fits `priors` to `data` (whose experiments `plans` simulate) and writes `out`, on
/// the statistics of the given kinds (`success`, `iterations`, ...; empty: all, see
/// [`Summaries::only_kinds`]). Resumes from `out` when it holds the same fit.
pub fn fit(
    data: &[DataSet],
    plans: Vec<ExperimentPlan>,
    priors: Vec<Prior>,
    statistics: &[String],
    settings: Settings,
    out: &Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<FitResult, LabError> {
    let f = Fit::open(data, plans, priors, statistics, settings, out)?;
    match f.run(Batches::Here, progress)? {
        FitStep::Finished(result) => Ok(result),
        FitStep::Needs(n) => unreachable!("a fit run here needs no batch elsewhere: {n:?}"),
    }
}

/// A fit opened in its directory: run it here, or step by step with its batches
/// simulated elsewhere (`brids model fit --slurm`; [`super::batches`]).
pub struct Fit {
    sim: BeetleSim,
    distance: Distance,
    store: Store,
    settings: Settings,
    statistics: serde_json::Value,
    data: serde_json::Value,
    base: brids_sim::beetle::BeetleConfig,
}

/// How [`Fit::run`] ended.
#[derive(Debug)]
pub enum FitStep {
    /// The fit finished and wrote its files.
    Finished(FitResult),
    /// The fit waits for these batches.
    Needs(Needed),
}

impl Fit {
    /// Opens (or resumes) the fit of `priors` to `data` in `out`; see [`fit`].
    pub fn open(
        data: &[DataSet],
        plans: Vec<ExperimentPlan>,
        priors: Vec<Prior>,
        statistics: &[String],
        settings: Settings,
        out: &Path,
    ) -> Result<Fit, LabError> {
        super::priors::check_set(&priors)?;
        let observed = observed_statistics(data).only_kinds(statistics)?;
        let fingerprint = fingerprint(data, &plans, &priors, &settings, &observed);
        let base = plans
            .first()
            .map(|p| p.preset.sim.beetle.clone())
            .ok_or_else(|| LabError::Usage("the data hold no episodes".into()))?;
        let store = Store::open(out, &fingerprint)?;
        Ok(Fit {
            sim: BeetleSim {
                plans,
                priors,
                trajectories: data.iter().any(|d| !d.trajectories.is_empty()),
            },
            statistics: statistics_json(&observed),
            distance: Distance::new(observed),
            store,
            settings,
            data: fingerprint["data"].clone(),
            base,
        })
    }

    /// Particles per generation, also the simulations in one batch.
    pub fn population(&self) -> usize {
        self.settings.population
    }

    /// The fit's directory.
    pub fn store(&self) -> &Store {
        &self.store
    }

    fn abc(&self) -> Abc<'_, BeetleSim> {
        Abc {
            priors: &self.sim.priors,
            simulator: &self.sim,
            distance: &self.distance,
            settings: self.settings.clone(),
        }
    }

    /// Simulates batch `b` of generation `t` into the fit's directory
    /// ([`Abc::simulate_batch`]).
    pub fn simulate_batch(&self, t: usize, b: u64) -> Result<bool, LabError> {
        self.abc().simulate_batch(&self.store, t, b)
    }

    /// Runs the fit as far as it can with its batches simulated where `batches` says;
    /// when it finishes, writes its files.
    pub fn run(
        &self,
        batches: Batches,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<FitStep, LabError> {
        match self.abc().run_with(Some(&self.store), batches, progress)? {
            Run::Needs(n) => Ok(FitStep::Needs(n)),
            Run::Finished(outcome) => self.write(outcome).map(FitStep::Finished),
        }
    }

    fn write(&self, outcome: Outcome) -> Result<FitResult, LabError> {
        let out = self.store.dir();
        let g = outcome.last();
        let priors = &self.sim.priors;
        let best_i = hpd_index(priors, g);
        let best: Vec<f64> = super::posterior::values(priors, g)[best_i].clone();
        let mut extra = serde_json::Map::new();
        extra.insert("data".into(), self.data.clone());
        extra.insert("statistics".into(), self.statistics.clone());
        let summary = summary_json(priors, &outcome, self.settings.seed, extra);
        write_atomic(
            &out.join("posterior.csv"),
            posterior_csv(priors, g).as_bytes(),
        )?;
        let text = serde_json::to_string_pretty(&summary).expect("JSON serializes");
        write_atomic(&out.join("summary.json"), format!("{text}\n").as_bytes())?;
        write_atomic(
            &out.join("pairplot.svg"),
            pair_plot(priors, g, best_i, None).as_bytes(),
        )?;
        let header = format!(
            "Beetle fitted by `brids model fit` (seed {}, {} simulations, generation {}):\n\
             the joint posterior draw of highest density for {}; every other field is the\n\
             data's preset's. Use with --beetle FILE.",
            self.settings.seed,
            outcome.finished.simulations,
            g.t,
            priors
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        );
        write_atomic(
            &out.join("beetle.toml"),
            beetle_toml(priors, g, &self.base, &header)?.as_bytes(),
        )?;
        Ok(FitResult {
            outcome,
            dir: out.to_path_buf(),
            best,
            summary,
        })
    }
}

fn statistics_json(s: &Summaries) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for (n, v) in &s.scalars {
        m.insert(n.clone(), serde_json::json!(v));
    }
    for (n, v) in &s.samples {
        m.insert(n.clone(), serde_json::json!({ "n": v.len(), "mean": v.iter().sum::<f64>() / v.len().max(1) as f64 }));
    }
    serde_json::Value::Object(m)
}

/// What identifies a fit: its data (sources and statistics, exactly), presets,
/// priors and settings. A directory holding another fingerprint is not resumed.
fn fingerprint(
    data: &[DataSet],
    plans: &[ExperimentPlan],
    priors: &[Prior],
    settings: &Settings,
    observed: &Summaries,
) -> serde_json::Value {
    let exact = |v: f64| format!("{v:?}");
    serde_json::json!({
        "format": "brids model fit 1",
        "data": data.iter().map(|d| serde_json::json!({
            "name": d.name,
            "source": d.source.display().to_string(),
            "imported": d.imported,
            "episodes": d.episodes.len(),
            "trajectories": d.trajectories.len(),
        })).collect::<Vec<_>>(),
        "presets": plans.iter().map(|p| serde_json::json!({
            "id": p.preset.id(),
            "path": p.preset.path.display().to_string(),
            "fnv1a64": format!("{:016x}", crate::seeds::fnv1a64(p.preset.to_toml().as_bytes())),
            "replications": p.episodes.len(),
        })).collect::<Vec<_>>(),
        "priors": priors.iter().map(|p| serde_json::json!({
            "name": p.name(), "low": exact(p.low), "high": exact(p.high), "scale": p.scale.name(),
        })).collect::<Vec<_>>(),
        "settings": {
            "population": settings.population,
            "quantile": exact(settings.quantile),
            "budget": settings.budget,
            "max_generations": settings.max_generations,
            "min_acceptance": exact(settings.min_acceptance),
            "min_epsilon": exact(settings.min_epsilon),
            "kernel_scale": exact(settings.kernel_scale),
            "seed": settings.seed,
        },
        "statistics": observed.scalars.iter().map(|(n, v)| (n.clone(), serde_json::json!(exact(*v))))
            .chain(observed.samples.iter().map(|(n, v)| (n.clone(), serde_json::json!(v.iter().map(|x| exact(*x)).collect::<Vec<_>>()))))
            .collect::<serde_json::Map<_, _>>(),
    })
}
