//! Checkpoint I/O for `--checkpoint episode`: after every episode a replication's
//! checkpoint directory holds `episodes.csv` (its records so far) and, for a learner,
//! `learner.json` (the team's whole state), so that an interrupted replication continues
//! from its last completed episode.

use crate::LabError;
use crate::record::{self, EpisodeRecord, write_atomic};
use crate::validate::{self, Expected};
use brids_learn::{BanditParams, BanditState, BanditTeam, LearnerParams, LearnerState, Team};
use std::path::Path;

/// An actor whose state a checkpoint saves: a learning team has one, a scripted policy
/// none (it is rebuilt from the preset).
pub trait Checkpointed {
    /// The learning team to save, if any.
    fn learner(&self) -> Option<&Team>;

    /// The bandit learner to save (as `bandit.json`), if any.
    fn bandit(&self) -> Option<&BanditTeam> {
        None
    }
}

impl Checkpointed for BanditTeam {
    fn learner(&self) -> Option<&Team> {
        None
    }
    fn bandit(&self) -> Option<&BanditTeam> {
        Some(self)
    }
}

/// The bandit state file of a checkpoint directory.
pub const BANDIT_FILE: &str = "bandit.json";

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
pub fn save<A: Checkpointed + ?Sized>(
    dir: &Path,
    records: &[EpisodeRecord],
    actor: &A,
) -> Result<(), LabError> {
    write_atomic(&dir.join("episodes.csv"), &record::episodes_csv(records)?)?;
    if let Some(t) = actor.learner() {
        t.save(&dir.join("learner.json"))?;
    }
    if let Some(b) = actor.bandit() {
        b.save(&dir.join(BANDIT_FILE))?;
    }
    Ok(())
}

/// A bandit's checkpoint: its state and the records of the episodes it has completed,
/// or `None` when there is no complete checkpoint (start afresh). The records are
/// trimmed to the state's episode count (a crash between the two writes leaves the
/// records one episode ahead); a state ahead of its records is refused.
pub fn load_bandit(
    dir: &Path,
    learner: &LearnerParams,
    params: &BanditParams,
    exp: &Expected,
) -> Result<Option<(BanditState, Vec<EpisodeRecord>)>, LabError> {
    let mut records = load_records(dir, exp)?;
    let state_path = dir.join(BANDIT_FILE);
    if records.is_empty() || !state_path.is_file() {
        return Ok(None);
    }
    let state = BanditState::load(&state_path, learner, params).map_err(|e| LabError::RunDir {
        path: state_path.clone(),
        message: e.to_string(),
    })?;
    let done = state.episodes_completed() as usize;
    if done > records.len() || done + 1 < records.len() {
        return Err(LabError::RunDir {
            path: state_path,
            message: format!(
                "the bandit state has {done} episodes, its records {}",
                records.len()
            ),
        });
    }
    records.truncate(done);
    Ok(Some((state, records)))
}

/// The records of a replication's checkpoint (none without one), checked against what
/// the replication's rows must say (ids, seed, episode numbers, beetles, enums).
pub fn load_records(dir: &Path, exp: &Expected) -> Result<Vec<EpisodeRecord>, LabError> {
    let csv = dir.join("episodes.csv");
    if !csv.is_file() {
        return Ok(Vec::new());
    }
    let records = record::read_episodes_csv(&csv)?;
    validate::check_records(&csv, &records, exp, false)?;
    Ok(records)
}

/// A learner's checkpoint: its state and the records of the episodes it has completed,
/// or `None` when there is no complete checkpoint (start the replication afresh). The
/// state must be this replication's (its generator seeded with `learner_seed`), with α
/// and ε where the schedules put them, and as many episodes as the rows or one fewer.
pub fn load_learner(
    dir: &Path,
    params: &LearnerParams,
    exp: &Expected,
    learner_seed: u64,
) -> Result<Option<(LearnerState, Vec<EpisodeRecord>)>, LabError> {
    let mut records = load_records(dir, exp)?;
    let state_path = dir.join("learner.json");
    if records.is_empty() || !state_path.is_file() {
        return Ok(None);
    }
    let state = LearnerState::load(&state_path, params).map_err(|e| LabError::RunDir {
        path: state_path.clone(),
        message: e.to_string(),
    })?;
    validate::check_learner_state(&state_path, &state, params, learner_seed, records.len())?;
    records.truncate(state.episodes_completed() as usize);
    Ok(Some((state, records)))
}
