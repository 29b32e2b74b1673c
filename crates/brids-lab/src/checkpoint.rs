//! Checkpoint I/O for `--checkpoint episode`: after every episode a replication's
//! checkpoint directory holds `episodes.csv` (its records so far) and, for a learner,
//! `learner.json` (the team's whole state), so that an interrupted replication continues
//! from its last completed episode.

use crate::LabError;
use crate::record::{self, EpisodeRecord, write_atomic};
use brids_learn::{LearnerParams, LearnerState, Team};
use std::path::Path;

/// An actor whose state a checkpoint saves: a learning team has one, a scripted policy
/// none (it is rebuilt from the preset).
pub trait Checkpointed {
    /// The learning team to save, if any.
    fn learner(&self) -> Option<&Team>;
}

impl Checkpointed for Team {
    fn learner(&self) -> Option<&Team> {
        Some(self)
    }
}

impl Checkpointed for brids_env::Scripted {
    fn learner(&self) -> Option<&Team> {
        None
    }
}

/// Saves the records, then the learner state: a crash between the two leaves the
/// records one episode ahead, and [`load_learner`] trims them to the state's count.
pub fn save(dir: &Path, records: &[EpisodeRecord], learner: Option<&Team>) -> Result<(), LabError> {
    write_atomic(&dir.join("episodes.csv"), &record::episodes_csv(records)?)?;
    if let Some(t) = learner {
        t.save(&dir.join("learner.json"))?;
    }
    Ok(())
}

/// The records of a scripted replication's checkpoint (none without one).
pub fn load_records(dir: &Path) -> Result<Vec<EpisodeRecord>, LabError> {
    let csv = dir.join("episodes.csv");
    if !csv.is_file() {
        return Ok(Vec::new());
    }
    record::read_episodes_csv(&csv)
}

/// A learner's checkpoint: its state and the records of the episodes it has completed,
/// or `None` when there is no complete checkpoint (start the replication afresh).
pub fn load_learner(
    dir: &Path,
    params: &LearnerParams,
) -> Result<Option<(LearnerState, Vec<EpisodeRecord>)>, LabError> {
    let mut records = load_records(dir)?;
    let state_path = dir.join("learner.json");
    if records.is_empty() || !state_path.is_file() {
        return Ok(None);
    }
    let state = LearnerState::load(&state_path, params)?;
    let done = state.episodes_completed() as usize;
    if records.len() < done {
        return Err(LabError::RunDir {
            path: dir.to_path_buf(),
            message: format!(
                "learner state has {done} episodes but episodes.csv only {}",
                records.len()
            ),
        });
    }
    records.truncate(done);
    Ok(Some((state, records)))
}
