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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{EndReason, EpisodeResult, HEADER};

    fn rec(episode: u32, success: bool) -> EpisodeRecord {
        EpisodeRecord {
            experiment: "B".into(),
            replication: 0,
            seed: 9,
            episode,
            beetle: 2,
            iterations: 12,
            lap_time_s: 130.5,
            result: EpisodeResult::of(success),
            reason: if success {
                EndReason::Success
            } else {
                EndReason::Exhausted
            },
            alpha: None,
            epsilon: None,
        }
    }

    fn write(records: &[EpisodeRecord]) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        std::fs::write(&path, crate::record::episodes_csv(records).unwrap()).unwrap();
        (dir, path)
    }

    #[test]
    fn a_bare_episodes_csv_is_imported_data() {
        let (_dir, path) = write(&[rec(1, true), rec(2, false)]);
        let ds = crate::model::data::read_data(&path, None).unwrap();
        assert!(ds.imported);
        assert_eq!(ds.episodes.len(), 2);
        let e = &ds.episodes[1];
        assert_eq!(e.insect.as_deref(), Some("2"));
        assert_eq!(
            (e.success, e.end_reason),
            (false, Some(EndReason::Exhausted))
        );
        assert_eq!((e.iterations, e.duration_s), (Some(12), Some(130.5)));
        // Asking for another experiment than the file holds is an error.
        let err = crate::model::data::read_data(&path, Some("A")).unwrap_err();
        assert!(
            err.to_string()
                .ends_with("experiment: asked for experiment A, but the data hold B")
        );
    }

    #[test]
    fn bad_rows_of_an_episodes_csv_name_line_and_field() {
        let err = |records: &[EpisodeRecord]| {
            let (_dir, path) = write(records);
            read_episodes_file(&path).unwrap_err().to_string()
        };
        let mut bad = rec(2, true);
        bad.reason = EndReason::TimeCap;
        let e = err(&[rec(1, true), bad]);
        assert!(
            e.ends_with("episodes.csv:3: reason: `time_cap` contradicts result `Success`"),
            "{e}"
        );
        let e = err(&[rec(1, true), rec(1, false)]);
        assert!(
            e.ends_with(
                "episodes.csv:3: episode: experiment B replication 0 episode 1 appears twice"
            ),
            "{e}"
        );
        let mut bad = rec(1, true);
        bad.lap_time_s = -1.0;
        assert!(err(&[bad]).ends_with("episodes.csv:2: lap_time_s: -1 is not in 0..=1000000"));
        let mut bad = rec(0, true);
        bad.episode = 0;
        assert!(err(&[bad]).ends_with("episodes.csv:2: episode: 0: episodes count from 1"));
        // A file that is not an episodes.csv at all is refused by its first line.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.csv");
        std::fs::write(&path, format!("{},extra\n", HEADER)).unwrap();
        let e = crate::model::data::read_data(&path, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.csv: --data: line 1"), "{e}");
    }
}
