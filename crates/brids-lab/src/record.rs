//! Episode records and the files of a run directory, written atomically.

use crate::LabError;
pub use brids_env::EndReason;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Whether an episode succeeded: the `result` column (`success` or `failure`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeResult {
    /// The beetle reached the goal.
    Success,
    /// It did not (the `reason` column says why).
    Failure,
}

impl EpisodeResult {
    /// `Success` when `success`, else `Failure`.
    pub fn of(success: bool) -> Self {
        if success {
            EpisodeResult::Success
        } else {
            EpisodeResult::Failure
        }
    }
}

/// One finished episode: one row of `episodes.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Experiment id (`B`).
    pub experiment: String,
    /// Replication index r, 0-based.
    pub replication: u32,
    /// The replication's seed (derived from the run seed, experiment id and r).
    pub seed: u64,
    /// Episode number within the replication, 1-based as in the paper.
    pub episode: u32,
    /// Beetle used, 1-based (the preset's beetle order).
    pub beetle: u32,
    /// Iterations the episode took.
    pub iterations: u32,
    /// Episode time, s (the paper's "lap time").
    pub lap_time_s: f64,
    /// `success` or `failure`.
    pub result: EpisodeResult,
    /// Why the episode ended: the simulator's end reason (`success`, `restricted_zone`, ...).
    pub reason: EndReason,
    /// Learning rate α used during the episode (empty for scripted actors).
    pub alpha: Option<f64>,
    /// Exploration probability ε used during the episode (empty for scripted actors).
    pub epsilon: Option<f64>,
}

impl EpisodeRecord {
    /// Whether the episode succeeded.
    pub fn success(&self) -> bool {
        self.result == EpisodeResult::Success
    }
}

/// Writes `bytes` to `path` atomically with [`brids_learn::atomic::write_atomic`]
/// (temporary file beside it, fsync, rename, fsync of the directory), creating the
/// parent directory first if needed. A crash at any moment leaves either the old file or
/// the new one, never a torn one; a failure leaves no temporary file and names the path
/// and the step.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LabError> {
    let write_error = |path, action, source| LabError::Write {
        path,
        action,
        source,
    };
    if let Some(d) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(d)
            .map_err(|e| write_error(d.to_path_buf(), "creating directory", e))?;
    }
    brids_learn::atomic::write_atomic(path, bytes, write_error)
}

/// The CSV text of `records`, with a header.
pub fn episodes_csv(records: &[EpisodeRecord]) -> Result<Vec<u8>, LabError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in records {
        w.serialize(r).map_err(|e| LabError::Record {
            path: "episodes.csv".into(),
            message: e.to_string(),
        })?;
    }
    w.into_inner().map_err(|e| LabError::Record {
        path: "episodes.csv".into(),
        message: e.to_string(),
    })
}

/// Reads an `episodes.csv` (a regular file of at most
/// [`MAX_FILE_BYTES`](crate::limits::MAX_FILE_BYTES)); errors name the file and line.
pub fn read_episodes_csv(path: &Path) -> Result<Vec<EpisodeRecord>, LabError> {
    read_episodes_csv_max(path, crate::limits::MAX_FILE_BYTES)
}

/// As [`read_episodes_csv`], with another size limit.
pub fn read_episodes_csv_max(path: &Path, max_bytes: u64) -> Result<Vec<EpisodeRecord>, LabError> {
    let bytes = crate::limits::read_regular(path, max_bytes).map_err(|e| LabError::Record {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse_episodes_csv(&bytes, path)
}

/// Parses the bytes of an `episodes.csv` read from `path` (named in errors, with the
/// line). A file without the header, or with other columns, is an error; a malformed file
/// is a bad run directory ([`LabError::RunDir`]).
pub fn parse_episodes_csv(bytes: &[u8], path: &Path) -> Result<Vec<EpisodeRecord>, LabError> {
    let err = |message: String| LabError::RunDir {
        path: path.to_path_buf(),
        message,
    };
    let mut rd = csv::Reader::from_reader(bytes);
    let header = rd.headers().map_err(|e| err(e.to_string()))?;
    if header.iter().ne(HEADER.split(',')) {
        return Err(err(format!("line 1: expected the header `{HEADER}`")));
    }
    rd.deserialize()
        .map(|r| r.map_err(|e| err(e.to_string())))
        .collect()
}

/// The header line of an `episodes.csv`.
pub const HEADER: &str =
    "experiment,replication,seed,episode,beetle,iterations,lap_time_s,result,reason,alpha,epsilon";

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(ep: u32, ok: bool) -> EpisodeRecord {
        EpisodeRecord {
            experiment: "B".into(),
            replication: 3,
            seed: 12345,
            episode: ep,
            beetle: 2,
            iterations: 17,
            lap_time_s: 171.25,
            result: EpisodeResult::of(ok),
            reason: if ok {
                EndReason::Success
            } else {
                EndReason::IterationCap
            },
            alpha: Some(0.842),
            epsilon: None,
        }
    }

    #[test]
    fn csv_round_trip_and_atomic_write() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/episodes.csv");
        let recs = vec![rec(1, true), rec(2, false)];
        write_atomic(&path, &episodes_csv(&recs).unwrap()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(
            "experiment,replication,seed,episode,beetle,iterations,lap_time_s,result,reason,alpha,epsilon\n"
        ));
        assert!(text.contains("B,3,12345,2,2,17,171.25,failure,iteration_cap,0.842,\n"));
        assert_eq!(read_episodes_csv(&path).unwrap(), recs);
        // No temporary file is left behind.
        assert_eq!(
            std::fs::read_dir(path.parent().unwrap()).unwrap().count(),
            1
        );
    }

    #[test]
    fn failed_write_names_path_and_step_and_leaves_no_temporary_file() {
        // The target is a directory: the rename fails (as root too), after the
        // temporary file was created beside it.
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("replications/B/r00000.csv");
        std::fs::create_dir_all(&target).unwrap();
        let e = write_atomic(&target, b"x\n").unwrap_err();
        assert!(matches!(e, LabError::Write { .. }), "{e:?}");
        let msg = e.to_string();
        assert!(msg.contains("replications/B/r00000.csv: renaming"), "{msg}");
        let left: Vec<_> = std::fs::read_dir(target.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["r00000.csv"]);
        // A parent that cannot be created (a file stands in its place) is named with its
        // own step.
        let file = dir.path().join("plain");
        std::fs::write(&file, "x").unwrap();
        let msg = write_atomic(&file.join("episodes.csv"), b"x\n")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("plain: creating directory"), "{msg}");
    }

    #[test]
    fn malformed_csv_names_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        std::fs::write(&path, "experiment,replication\nB,notanumber\n").unwrap();
        let e = read_episodes_csv(&path).unwrap_err().to_string();
        assert!(e.contains("episodes.csv"), "{e}");
    }
}
