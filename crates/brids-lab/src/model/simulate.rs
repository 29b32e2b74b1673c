//! The beetle model as the fit's [`Simulator`]: one simulated copy of the data = for
//! each experiment in the data, as many replications of its preset as the data hold,
//! with the fitted `[beetle]` values set, masked to the episodes the data observed.

use super::abc::Simulator;
use super::obs::{DataSet, EpisodeObs, TrajectoryObs};
use super::priors::{Prior, with_values};
use super::stats::Summaries;
use super::trajectory_stats::trajectory_summaries;
use crate::LabError;
use crate::experiment::Experiment;
use crate::preset::Preset;
use std::collections::{BTreeMap, BTreeSet};

/// One experiment of the data: its preset and the episodes observed per replication.
#[derive(Debug, Clone)]
pub struct ExperimentPlan {
    /// The preset the data name (its `[beetle]` is the base the fit writes into).
    pub preset: Preset,
    /// For each replication the data hold (in their order), its observed episode
    /// numbers (1-based).
    pub episodes: Vec<BTreeSet<u32>>,
}

/// The observed episode numbers of each (data set, replication) of one experiment.
type Replications = BTreeMap<(usize, Option<u32>), BTreeSet<u32>>;

/// Every experiment of the data, each with its preset (`preset_of(id)`), and the
/// episodes to keep (those of its episode rows, or of its trajectories where a data set
/// has no rows for the experiment). Episodes without a replication count as one replication; an
/// episode number twice in one replication, or beyond the preset's episodes, is an
/// error naming the data set.
pub fn plan(
    data: &[DataSet],
    preset_of: &mut dyn FnMut(&str) -> Result<Preset, LabError>,
) -> Result<Vec<ExperimentPlan>, LabError> {
    let mut groups: BTreeMap<String, Replications> = BTreeMap::new();
    for (k, d) in data.iter().enumerate() {
        for e in &d.episodes {
            let set = groups
                .entry(e.experiment.clone())
                .or_default()
                .entry((k, e.replication))
                .or_default();
            if !set.insert(e.episode) {
                return Err(LabError::Usage(format!(
                    "{}: experiment {} has episode {} twice in one replication (give each \
                     replication its own `replication` value)",
                    d.source.display(),
                    e.experiment,
                    e.episode
                )));
            }
        }
        // Poses without episode rows (a pose file, a trace): their episodes are
        // simulated too, one replication per data set and experiment.
        for t in &d.trajectories {
            if !d.episodes.iter().any(|e| e.experiment == t.experiment) {
                (groups.entry(t.experiment.clone()).or_default())
                    .entry((k, None))
                    .or_default()
                    .insert(t.episode);
            }
        }
    }
    let mut out = Vec::new();
    for (id, reps) in groups {
        let preset = preset_of(&id)?;
        let n = preset.episodes() as u32;
        if let Some(bad) = reps.values().flatten().find(|e| **e == 0 || **e > n) {
            return Err(LabError::Usage(format!(
                "experiment {id}: the data hold episode {bad}, the preset {} has episodes 1..={n}",
                preset.path.display()
            )));
        }
        out.push(ExperimentPlan {
            preset,
            episodes: reps.into_values().collect(),
        });
    }
    Ok(out)
}

/// The beetle model fitted to data through `[beetle]` parameters.
#[derive(Debug, Clone)]
pub struct BeetleSim {
    /// The experiments to simulate.
    pub plans: Vec<ExperimentPlan>,
    /// The fitted parameters, in the order of the values the fit passes.
    pub priors: Vec<Prior>,
    /// Whether the copies record what a camera would see, for the trajectory statistics
    /// (true when the data hold trajectories; slower: every control step is kept).
    pub trajectories: bool,
}

impl BeetleSim {
    /// The simulated episodes of one copy of the data at `values`, run seed `seed`
    /// (every experiment under the same seed: A's and B's replication r face the same
    /// beetles, as the paper's A and B faced the same insects).
    pub fn episodes(&self, values: &[f64], seed: u64) -> Result<Vec<EpisodeObs>, LabError> {
        Ok(self.copy(values, seed, false)?.0)
    }

    /// One copy of the data at `values`: its episodes and, when `trajectories`, the
    /// trajectories of the same (observed) episodes.
    pub fn copy(
        &self,
        values: &[f64],
        seed: u64,
        trajectories: bool,
    ) -> Result<(Vec<EpisodeObs>, Vec<TrajectoryObs>), LabError> {
        let fields: Vec<(&str, f64)> = self
            .priors
            .iter()
            .zip(values)
            .map(|(p, v)| (p.field.as_str(), *v))
            .collect();
        let (mut episodes, mut paths) = (Vec::new(), Vec::new());
        for plan in &self.plans {
            let mut preset = plan.preset.clone();
            preset.sim.beetle = with_values(&preset.sim.beetle, &fields)
                .map_err(|m| LabError::Usage(format!("setting the fitted [beetle] values: {m}")))?;
            let experiment = Experiment::new(&preset)?;
            for (r, keep) in plan.episodes.iter().enumerate() {
                let ds = super::sim_data::simulate(&experiment, seed, r as u32, 1, trajectories)?;
                let kept = |n: &u32| keep.contains(n);
                episodes.extend(ds.episodes.into_iter().filter(|e| kept(&e.episode)));
                paths.extend(ds.trajectories.into_iter().filter(|t| kept(&t.episode)));
            }
        }
        Ok((episodes, paths))
    }
}

impl Simulator for BeetleSim {
    fn simulate(&self, values: &[f64], seed: u64) -> Result<Summaries, LabError> {
        let (episodes, paths) = self.copy(values, seed, self.trajectories)?;
        let mut s = Summaries::outcomes(&episodes);
        s.extend(trajectory_summaries(&paths));
        Ok(s)
    }
}
