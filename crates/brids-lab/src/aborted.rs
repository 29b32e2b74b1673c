//! Aborted live episodes (docs/LIVE.md, "Aborted episodes"). A live episode stopped by a
//! safety rule, the operator or a signal is not a learner failure: it is written to
//! `aborted.csv` in the run directory, not to `episodes.csv`, so every statistic is
//! over completed episodes only, and `report.md` lists the aborts. The learner keeps
//! the state saved after the last completed episode and the episode is run again.

use crate::LabError;
use crate::record::write_atomic;
use brids_live::abort::AbortKind;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The file, in the run directory.
pub const FILE: &str = "aborted.csv";

/// One aborted episode: one row of `aborted.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbortRecord {
    /// Experiment id.
    pub experiment: String,
    /// Replication index r.
    pub replication: u32,
    /// The replication's seed.
    pub seed: u64,
    /// The episode (1-based) that was under way; it is run again.
    pub episode: u32,
    /// The beetle (1-based).
    pub beetle: u32,
    /// Iterations completed before the abort.
    pub iterations: u32,
    /// Episode time at the abort, s.
    pub time_s: f64,
    /// Why, typed (`stale_tracking`, `operator_stop`, `signal`, `beetle_exhausted`, ...).
    pub reason: AbortKind,
    /// Why, in words.
    pub detail: String,
}

/// The aborted episodes recorded in `dir` (none without the file).
pub fn read(dir: &Path) -> Result<Vec<AbortRecord>, LabError> {
    let path = dir.join(FILE);
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let bytes = crate::limits::read_regular(&path, crate::limits::MAX_FILE_BYTES).map_err(|e| {
        LabError::RunDir {
            path: path.clone(),
            message: e.to_string(),
        }
    })?;
    csv::Reader::from_reader(&bytes[..])
        .deserialize()
        .map(|r| {
            r.map_err(|e| LabError::RunDir {
                path: path.clone(),
                message: e.to_string(),
            })
        })
        .collect()
}

/// Adds one aborted episode to `dir`'s `aborted.csv` (rewritten atomically).
pub fn append(dir: &Path, record: AbortRecord) -> Result<(), LabError> {
    let mut all = read(dir)?;
    all.push(record);
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| LabError::Record {
        path: dir.join(FILE),
        message: e.to_string(),
    };
    for r in &all {
        w.serialize(r).map_err(err)?;
    }
    let bytes = w.into_inner().map_err(|e| err(e.into_error().into()))?;
    write_atomic(&dir.join(FILE), &bytes)
}

/// The report's section on aborted episodes (empty when there were none).
pub fn markdown(records: &[AbortRecord]) -> String {
    if records.is_empty() {
        return String::new();
    }
    let mut s = format!(
        "\n## Aborted live episodes\n\n{} episode(s) aborted and run again; they are not in \
         `episodes.csv` and no statistic above counts them.\n\n\
         | experiment | replication | episode | beetle | iterations | time (s) | reason | detail |\n\
         |---|---|---|---|---|---|---|---|\n",
        records.len()
    );
    for r in records {
        let reason = serde_json::to_value(r.reason)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default();
        s += &format!(
            "| {} | {} | {} | {} | {} | {:.1} | {reason} | {} |\n",
            r.experiment,
            r.replication,
            r.episode,
            r.beetle,
            r.iterations,
            r.time_s,
            r.detail.replace('|', "/")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(episode: u32, reason: AbortKind) -> AbortRecord {
        AbortRecord {
            experiment: "B".into(),
            replication: 0,
            seed: 42,
            episode,
            beetle: 2,
            iterations: 3,
            time_s: 41.25,
            reason,
            detail: "no good pose of Beetle for 350 ms".into(),
        }
    }

    #[test]
    fn aborts_append_round_trip_and_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(read(dir.path()).unwrap(), []);
        assert_eq!(markdown(&[]), "");
        append(dir.path(), rec(3, AbortKind::StaleTracking)).unwrap();
        append(dir.path(), rec(3, AbortKind::BeetleHid)).unwrap();
        let text = std::fs::read_to_string(dir.path().join(FILE)).unwrap();
        assert_eq!(
            text.lines().next().unwrap(),
            "experiment,replication,seed,episode,beetle,iterations,time_s,reason,detail"
        );
        assert!(text.contains("B,0,42,3,2,3,41.25,stale_tracking,no good pose"));
        assert!(text.contains(",beetle_hid,"));
        let back = read(dir.path()).unwrap();
        assert_eq!(
            back,
            [
                rec(3, AbortKind::StaleTracking),
                rec(3, AbortKind::BeetleHid)
            ]
        );
        let md = markdown(&back);
        assert!(md.contains("2 episode(s) aborted"), "{md}");
        assert!(
            md.contains("| B | 0 | 3 | 2 | 3 | 41.2 | stale_tracking |"),
            "{md}"
        );
    }

    #[test]
    fn a_malformed_file_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(FILE), "experiment,replication\nB,x\n").unwrap();
        let e = read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("aborted.csv"), "{e}");
    }
}
