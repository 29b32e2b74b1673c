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

/// Keeps only the episodes and trajectories of the experiments `ids` (`--experiment`:
/// fit A and B of the paper's data without I–IV, say). Data sets left with nothing are
/// dropped. Every id must name an experiment of the data; the error lists the unknown
/// ids and the experiments there are.
pub fn only_experiments(
    data: Vec<DataSet>,
    ids: &[String],
) -> Result<Vec<DataSet>, crate::LabError> {
    if ids.is_empty() {
        return Ok(data);
    }
    let present: std::collections::BTreeSet<&str> = data
        .iter()
        .flat_map(|d| d.episodes.iter().map(|e| e.experiment.as_str()))
        .chain(
            data.iter()
                .flat_map(|d| d.trajectories.iter().map(|t| t.experiment.as_str())),
        )
        .collect();
    all_present("--experiment", ids, present)?;
    let keep = |e: &str| ids.iter().any(|id| id == e);
    Ok(data
        .into_iter()
        .map(|mut d| {
            d.episodes.retain(|e| keep(&e.experiment));
            d.trajectories.retain(|t| keep(&t.experiment));
            d
        })
        .filter(|d| !d.episodes.is_empty() || !d.trajectories.is_empty())
        .collect())
}

/// Fails, naming `flag`, the asked names not `present` and those that are, unless every
/// one of `asked` is present (`--experiment`, `--statistics`).
pub(crate) fn all_present(
    flag: &str,
    asked: &[String],
    present: std::collections::BTreeSet<&str>,
) -> Result<(), crate::LabError> {
    let unknown: Vec<&str> = asked
        .iter()
        .map(String::as_str)
        .filter(|a| !present.contains(a))
        .collect();
    if unknown.is_empty() {
        return Ok(());
    }
    Err(crate::LabError::Usage(format!(
        "{flag} {}: not in the data, which hold {}",
        unknown.join(", "),
        present.into_iter().collect::<Vec<_>>().join(", ")
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(experiment: &str, n: u32) -> EpisodeObs {
        EpisodeObs {
            experiment: experiment.into(),
            insect: None,
            replication: None,
            episode: n,
            success: n % 2 == 0,
            end_reason: None,
            iterations: None,
            duration_s: None,
        }
    }

    fn set(name: &str, eps: Vec<EpisodeObs>) -> DataSet {
        DataSet {
            name: name.into(),
            source: PathBuf::from(name),
            imported: true,
            episodes: eps,
            trajectories: vec![],
        }
    }

    #[test]
    fn only_experiments_keeps_the_named_ones_and_drops_emptied_sets() {
        let data = vec![
            set(
                "paper",
                vec![
                    episode("I", 1),
                    episode("A", 1),
                    episode("B", 1),
                    episode("A", 2),
                ],
            ),
            set("other", vec![episode("IV", 1)]),
        ];
        let kept = only_experiments(data.clone(), &["A".into(), "B".into()]).unwrap();
        assert_eq!(kept.len(), 1, "the set holding only IV is dropped");
        let ids: Vec<(&str, u32)> = kept[0]
            .episodes
            .iter()
            .map(|e| (e.experiment.as_str(), e.episode))
            .collect();
        assert_eq!(ids, [("A", 1), ("B", 1), ("A", 2)], "file order kept");
        assert_eq!(
            only_experiments(data.clone(), &[]).unwrap(),
            data,
            "no ids: all"
        );
    }

    #[test]
    fn only_experiments_names_unknown_ids_and_what_there_is() {
        let data = vec![set("paper", vec![episode("A", 1), episode("B", 1)])];
        let err = only_experiments(data, &["B".into(), "C".into(), "V".into()])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--experiment C, V: not in the data, which hold A, B"),
            "{err}"
        );
    }
}
