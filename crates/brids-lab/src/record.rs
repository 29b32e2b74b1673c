//! Episode records and the files of a run directory, written atomically.

use crate::LabError;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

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
    pub result: String,
    /// Why the episode ended: the simulator's end reason (`success`, `restricted_zone`, ...).
    pub reason: String,
    /// Learning rate α used during the episode (empty for scripted actors).
    pub alpha: Option<f64>,
    /// Exploration probability ε used during the episode (empty for scripted actors).
    pub epsilon: Option<f64>,
}

impl EpisodeRecord {
    /// Whether the episode succeeded.
    pub fn success(&self) -> bool {
        self.result == "success"
    }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename. A crash
/// at any moment leaves either the old file or the new one, never a torn one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LabError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(d) = dir {
        std::fs::create_dir_all(d).map_err(|e| LabError::io(d, e))?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let mut f = std::fs::File::create(&tmp).map_err(|e| LabError::io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| LabError::io(&tmp, e))?;
    f.sync_all().map_err(|e| LabError::io(&tmp, e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| LabError::io(path, e))?;
    Ok(())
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

/// Reads an `episodes.csv`; errors name the file and line.
pub fn read_episodes_csv(path: &Path) -> Result<Vec<EpisodeRecord>, LabError> {
    let mut rd = csv::Reader::from_path(path).map_err(|e| LabError::Record {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    rd.deserialize()
        .map(|r| {
            r.map_err(|e| LabError::Record {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
        })
        .collect()
}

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
            result: if ok { "success" } else { "failure" }.into(),
            reason: if ok { "success" } else { "iteration_cap" }.into(),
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
    fn malformed_csv_names_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        std::fs::write(&path, "experiment,replication\nB,notanumber\n").unwrap();
        let e = read_episodes_csv(&path).unwrap_err().to_string();
        assert!(e.contains("episodes.csv"), "{e}");
    }
}
