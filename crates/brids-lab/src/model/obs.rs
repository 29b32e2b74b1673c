//! In-memory observations of beetles, whatever file they came from: one row per episode
//! (outcome level) and timestamped poses (trajectory level). The fit and the posterior
//! predictive check read only these types; each file format has one reader that makes them.

use brids_env::EndReason;
use brids_geom::Pose;
use std::path::PathBuf;

/// One observed episode (outcome level). Fields a data set does not give are `None`, and
/// the statistics that need them are then left out for that data set.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeObs {
    /// The id of the preset that produced the episode (`A`, `B`, ...): the fit simulates
    /// this preset.
    pub experiment: String,
    /// Which insect it was, as the data name it (`1`, `beetle-3`, ...).
    pub insect: Option<String>,
    /// The replication (one persistent learner), 0-based, where the data say.
    pub replication: Option<u32>,
    /// The episode number within its replication, 1-based.
    pub episode: u32,
    /// Whether the beetle reached the goal.
    pub success: bool,
    /// Why the episode ended, where known.
    pub end_reason: Option<EndReason>,
    /// Iterations the episode took, where known.
    pub iterations: Option<u32>,
    /// Episode time, s, where known (the paper's "lap time").
    pub duration_s: Option<f64>,
}

impl EpisodeObs {
    /// The record of a simulated (or recorded) episode, every field known; the insect is
    /// the record's 1-based beetle number.
    pub fn from_record(r: &crate::record::EpisodeRecord) -> Self {
        EpisodeObs {
            experiment: r.experiment.clone(),
            insect: Some(r.beetle.to_string()),
            replication: Some(r.replication),
            episode: r.episode,
            success: r.success(),
            end_reason: Some(r.reason),
            iterations: Some(r.iterations),
            duration_s: Some(r.lap_time_s),
        }
    }
}

/// The poses at one instant of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSample {
    /// Time since the episode started, s.
    pub t_s: f64,
    /// The beetle's pose, `None` where it was not seen.
    pub beetle: Option<Pose>,
    /// Each robot's pose, `None` where it was not seen.
    pub robots: Vec<Option<Pose>>,
    /// Whether each robot's pump was on.
    pub pumps_on: Vec<bool>,
}

/// The poses of one episode (trajectory level), in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryObs {
    /// The id of the preset that produced the episode.
    pub experiment: String,
    /// Which insect it was, as the data name it.
    pub insect: Option<String>,
    /// The episode number within its replication, 1-based.
    pub episode: u32,
    /// The samples, `t_s` increasing.
    pub samples: Vec<PoseSample>,
}

/// One data set: what one `--data PATH` holds.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSet {
    /// A short name for reports (the file or directory name).
    pub name: String,
    /// Where it was read from.
    pub source: PathBuf,
    /// True when brids did not write it itself (another lab's file, a hand-made
    /// episodes.csv): read by schema and range checks, and reported as imported.
    pub imported: bool,
    /// The episodes, in file order.
    pub episodes: Vec<EpisodeObs>,
    /// The trajectories, where the data have poses.
    pub trajectories: Vec<TrajectoryObs>,
}
