//! Simulated copies of data: an experiment preset (with any `--set` overrides, the
//! beetle under test among them) run over replications, as [`DataSet`]s with the
//! trajectories a camera would have seen, or straight as [`Summaries`]. The fit and the
//! posterior predictive check compare these with the observed data's, statistic by
//! statistic, so both sides go through the same functions.

use super::obs::{DataSet, EpisodeObs, PoseSample, TrajectoryObs};
use super::stats::Summaries;
use super::trajectory_stats::trajectory_summaries;
use crate::LabError;
use crate::experiment::Experiment;
use crate::preset::Preset;
use rayon::prelude::*;
use std::path::PathBuf;

/// What a camera would have seen of a simulated episode: the target beetle's pose and
/// the robots' poses and pumps at every control step. The simulator's hidden state
/// (behaviour, fear, adaptation) is not kept.
pub fn trajectory_obs(
    record: &crate::record::EpisodeRecord,
    trajectory: &brids_sim::Trajectory,
) -> TrajectoryObs {
    frames_obs(
        &record.experiment,
        Some(record.beetle.to_string()),
        record.episode,
        trajectory,
    )
}

/// As [`trajectory_obs`], for a trajectory without its record (a trace CSV): the
/// episode of `experiment` numbered `episode`, its insect as given.
pub fn frames_obs(
    experiment: &str,
    insect: Option<String>,
    episode: u32,
    trajectory: &brids_sim::Trajectory,
) -> TrajectoryObs {
    TrajectoryObs {
        experiment: experiment.to_string(),
        insect,
        episode,
        samples: trajectory
            .frames
            .iter()
            .map(|f| PoseSample {
                t_s: f.time_s,
                beetle: f.beetles.first().map(|b| b.pose),
                robots: f.robots.iter().map(|r| Some(r.pose)).collect(),
                pumps_on: f.robots.iter().map(|r| r.pump_on).collect(),
            })
            .collect(),
    }
}

/// One replication's episodes and trajectories.
type Replication = (Vec<EpisodeObs>, Vec<TrajectoryObs>);

/// Replications `first..first + count` of `exp` under `run_seed` as one data set, with
/// trajectories when `trajectories` (slower: every control step is kept). Replications
/// run in parallel on the current rayon pool; the result is the same for any number of
/// threads.
pub fn simulate(
    exp: &Experiment,
    run_seed: u64,
    first: u32,
    count: u32,
    trajectories: bool,
) -> Result<DataSet, LabError> {
    let reps: Vec<Result<Replication, LabError>> = (first..first + count)
        .into_par_iter()
        .map(|r| {
            if trajectories {
                let recs = exp.replicate_recorded(run_seed, r)?;
                Ok((
                    recs.iter()
                        .map(|(r, _)| EpisodeObs::from_record(r))
                        .collect(),
                    recs.iter().map(|(r, t)| trajectory_obs(r, t)).collect(),
                ))
            } else {
                let recs = exp.replicate(run_seed, r)?;
                Ok((
                    recs.iter().map(EpisodeObs::from_record).collect(),
                    Vec::new(),
                ))
            }
        })
        .collect();
    let mut ds = DataSet {
        name: format!("simulated {}", exp.preset.id()),
        source: PathBuf::from(format!("simulated:{}:seed={run_seed}", exp.preset.id())),
        imported: false,
        episodes: Vec::new(),
        trajectories: Vec::new(),
    };
    for r in reps {
        let (e, t) = r?;
        ds.episodes.extend(e);
        ds.trajectories.extend(t);
    }
    Ok(ds)
}

/// Loads `preset` and simulates it ([`simulate`]).
pub fn simulate_preset(
    preset: &Preset,
    run_seed: u64,
    first: u32,
    count: u32,
    trajectories: bool,
) -> Result<DataSet, LabError> {
    simulate(
        &Experiment::new(preset)?,
        run_seed,
        first,
        count,
        trajectories,
    )
}

/// Every statistic of a data set: its outcome statistics and, when it has trajectories,
/// theirs.
pub fn summaries(ds: &DataSet) -> Summaries {
    let mut s = Summaries::outcomes(&ds.episodes);
    s.extend(trajectory_summaries(&ds.trajectories));
    s
}

/// The statistics of one simulated copy: [`simulate`] then [`summaries`].
pub fn simulated_summaries(
    exp: &Experiment,
    run_seed: u64,
    first: u32,
    count: u32,
    trajectories: bool,
) -> Result<Summaries, LabError> {
    Ok(summaries(&simulate(
        exp,
        run_seed,
        first,
        count,
        trajectories,
    )?))
}
