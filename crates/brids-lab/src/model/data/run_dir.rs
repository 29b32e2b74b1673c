//! brids' own outcome records as data: a finished run directory (its `episodes.csv`,
//! checked against `run.json`) and an `episodes.csv` on its own, whose `experiment`
//! column names the preset of each row. Both go through the one reader of
//! `episodes.csv` ([`crate::record`]); neither reads the beetle the run recorded
//! (`config.resolved.toml`): the beetle is what the fit must find.

use super::short_name;
use crate::LabError;
use crate::model::obs::{DataSet, EpisodeObs};
use crate::record::EpisodeRecord;
use std::path::Path;

/// Reads the episodes of the finished run in `dir` (brids' own: not imported).
pub fn read_run_dir(dir: &Path) -> Result<DataSet, LabError> {
    let (manifest, records) = crate::run::read_finished_episodes(dir)?;
    let path = dir.join("episodes.csv");
    check_records(&records, &path)?;
    if let Some((k, r)) = records
        .iter()
        .enumerate()
        .find(|(_, r)| !manifest.experiments.iter().any(|e| e.id == r.experiment))
    {
        return Err(row_err(
            &path,
            k,
            "experiment",
            format!("`{}` is not in run.json", r.experiment),
        ));
    }
    Ok(data_set(dir, false, &records))
}

/// Reads an `episodes.csv` on its own: imported (nothing vouches for it), so every row
/// is range-checked.
pub fn read_episodes_file(path: &Path) -> Result<DataSet, LabError> {
    let records = crate::record::read_episodes_csv_max(path, crate::limits::MAX_LARGE_FILE_BYTES)?;
    check_records(&records, path)?;
    Ok(data_set(path, true, &records))
}

fn data_set(path: &Path, imported: bool, records: &[EpisodeRecord]) -> DataSet {
    DataSet {
        name: short_name(path),
        source: path.to_path_buf(),
        imported,
        episodes: records.iter().map(EpisodeObs::from_record).collect(),
        trajectories: Vec::new(),
    }
}

/// The error about row `k` (0-based, after the header) of `path`.
fn row_err(path: &Path, k: usize, field: &str, message: String) -> LabError {
    LabError::Data {
        path: path.to_path_buf(),
        line: k + 2,
        field: field.into(),
        message,
    }
}

/// The checks the CSV types do not make: ranges, `result` agreeing with `reason`, and
/// no episode twice.
pub(crate) fn check_records(records: &[EpisodeRecord], path: &Path) -> Result<(), LabError> {
    let mut seen = std::collections::BTreeSet::new();
    for (k, r) in records.iter().enumerate() {
        let err = |field: &str, message: String| row_err(path, k, field, message);
        if r.experiment.trim().is_empty() {
            return Err(err("experiment", "empty".into()));
        }
        if r.episode == 0 {
            return Err(err("episode", "0: episodes count from 1".into()));
        }
        if r.iterations > super::MAX_ITERATIONS {
            return Err(err(
                "iterations",
                format!("{} is above {}", r.iterations, super::MAX_ITERATIONS),
            ));
        }
        if !(r.lap_time_s.is_finite() && (0.0..=super::MAX_DURATION_S).contains(&r.lap_time_s)) {
            return Err(err(
                "lap_time_s",
                format!("{} is not in 0..={}", r.lap_time_s, super::MAX_DURATION_S),
            ));
        }
        if r.success() != r.reason.is_success() {
            return Err(err(
                "reason",
                format!("`{}` contradicts result `{:?}`", r.reason, r.result),
            ));
        }
        if !seen.insert((r.experiment.clone(), r.replication, r.episode)) {
            return Err(err(
                "episode",
                format!(
                    "experiment {} replication {} episode {} appears twice",
                    r.experiment, r.replication, r.episode
                ),
            ));
        }
    }
    Ok(())
}
