//! Checkpoint I/O for `--checkpoint episode`: after every episode a replication's
//! checkpoint directory holds `episodes.csv` (its records so far) and, for a learner,
//! `learner.json` (the team's whole state), so that an interrupted replication continues
//! from its last completed episode.
//!
//! Each file's checksum is appended to the directory's own `checksums.csv` (the run
//! directory's format, [`crate::rundir`]) before the file is written, so a reader accepts a
//! file only as brids wrote it: as its last recorded checksum says, or as the one before
//! (a crash between the append and the rename leaves the previous file). A checkpoint
//! file that does not match, or has no line, is refused with an error naming it.

use crate::LabError;
use crate::limits;
use crate::record::{self, EpisodeRecord, write_atomic};
use crate::rundir::{self, Checksum, ChecksumLog};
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
    std::fs::create_dir_all(dir).map_err(|source| LabError::Write {
        path: dir.to_path_buf(),
        action: "creating directory",
        source,
    })?;
    let log = ChecksumLog::open(dir)?;
    let put = |name: &str, bytes: &[u8]| {
        log.record(name, bytes)?;
        write_atomic(&dir.join(name), bytes)
    };
    put("episodes.csv", &record::episodes_csv(records)?)?;
    if let Some(t) = actor.learner() {
        put(LEARNER_FILE, t.state().to_json().as_bytes())?;
    }
    if let Some(b) = actor.bandit() {
        put(BANDIT_FILE, b.state().to_json().as_bytes())?;
    }
    Ok(())
}

/// The learner state file of a checkpoint directory.
pub const LEARNER_FILE: &str = "learner.json";

/// Reads the checkpoint file `name` of `dir` (at most `max_bytes`) when its bytes are
/// as brids wrote them: its last checksum in the directory's `checksums.csv`, or the
/// one before (the previous file, left by a crash between the append and the rename).
pub fn read_checked(dir: &Path, name: &str, max_bytes: u64) -> Result<Vec<u8>, LabError> {
    let path = dir.join(name);
    let refuse = |message: String| LabError::RunDir {
        path: path.clone(),
        message: format!(
            "{message}; remove {} to run that replication from its start",
            dir.display()
        ),
    };
    let bytes = limits::read_regular(&path, max_bytes)
        .map_err(|e| refuse(format!("cannot read it ({e})")))?;
    let history = if dir.join(rundir::CHECKSUMS).exists() {
        rundir::read_checksum_history(dir)?
    } else {
        Default::default()
    };
    let recorded = history.get(name).map_or(&[][..], |v| v.as_slice());
    let c = Checksum::of(&bytes);
    match recorded {
        [] => Err(refuse(format!(
            "it has no checksum in {}: brids did not write it",
            rundir::CHECKSUMS
        ))),
        [.., prev, last] if c == *last || c == *prev => Ok(bytes),
        [last] if c == *last => Ok(bytes),
        _ => Err(refuse(format!(
            "it does not match its checksum in {}: it was changed after brids wrote it",
            rundir::CHECKSUMS
        ))),
    }
}

/// The text of a checksum-checked checkpoint file ([`read_checked`]).
fn read_checked_text(dir: &Path, name: &str) -> Result<String, LabError> {
    let bytes = read_checked(dir, name, limits::MAX_LARGE_FILE_BYTES)?;
    String::from_utf8(bytes).map_err(|_| LabError::RunDir {
        path: dir.join(name),
        message: "it is not UTF-8 text".into(),
    })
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
    let text = read_checked_text(dir, BANDIT_FILE)?;
    let state = BanditState::from_json(&text, learner, params, &state_path).map_err(|e| {
        LabError::RunDir {
            path: state_path.clone(),
            message: e.to_string(),
        }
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
    let bytes = read_checked(dir, "episodes.csv", limits::MAX_FILE_BYTES)?;
    let records = record::parse_episodes_csv(&bytes, &csv)?;
    validate::check_records(&csv, &records, exp, false)?;
    Ok(records)
}

/// A learner's checkpoint: its state and the records of the episodes it has completed,
/// or `None` when there is no complete checkpoint (start the replication afresh). The
/// state must be this replication's (its generator seeded with `learner_seed`), with α
/// and ε where the schedules put them, as many episodes as the rows or one fewer, and
/// every Q value within r_max / (1 − γ) for the reward model's largest |ρ| `r_max`.
pub fn load_learner(
    dir: &Path,
    params: &LearnerParams,
    exp: &Expected,
    learner_seed: u64,
    r_max: f64,
) -> Result<Option<(LearnerState, Vec<EpisodeRecord>)>, LabError> {
    let mut records = load_records(dir, exp)?;
    let state_path = dir.join(LEARNER_FILE);
    if records.is_empty() || !state_path.is_file() {
        return Ok(None);
    }
    let text = read_checked_text(dir, LEARNER_FILE)?;
    let state =
        LearnerState::from_json(&text, params, &state_path).map_err(|e| LabError::RunDir {
            path: state_path.clone(),
            message: e.to_string(),
        })?;
    validate::check_learner_state(&state_path, &state, params, learner_seed, records.len())?;
    validate::check_q_bound(&state_path, &state, params, r_max)?;
    records.truncate(state.episodes_completed() as usize);
    Ok(Some((state, records)))
}
