//! The files a run reads besides its own directory (presets, FIS files, arena, simulator
//! parameters), checked before anything is created and recorded with their content hash
//! in `run.json`, so that `resume` can refuse to mix results of changed inputs.
//!
//! `resume` rebuilds the presets from `config.resolved.toml` (every value inline), so of
//! these it reads again only the FIS files and the arena: those are verified. The preset
//! and parameter files are recorded for provenance.

use crate::LabError;
use crate::limits::{self, MAX_FILE_BYTES};
use crate::preset::{Actor, Preset};
use crate::seeds::fnv1a64;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// One input file as `run.json` records it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputRecord {
    /// Absolute path.
    pub path: String,
    /// FNV-1a 64 of the content, 16 hexadecimal digits.
    pub fnv1a64: String,
    /// Length of the content.
    pub bytes: u64,
    /// Who uses it: `preset B`, `B sim.arena`, `B learner.reward.fis`, ...
    pub used_as: Vec<String>,
    /// Whether `resume` reads it again (and so verifies it).
    pub read_on_resume: bool,
}

/// The files `presets` name, as (use, path, read on resume). With `sources` false only
/// those a resume reads (FIS files actually loaded, arenas).
fn named_files(presets: &[Preset], sources: bool) -> Vec<(String, PathBuf, bool)> {
    let mut v = Vec::new();
    for p in presets {
        let id = p.id();
        if sources {
            v.push((format!("preset {id}"), p.path.clone(), false));
            if let Some(params) = &p.params_file {
                v.push((format!("{id} sim.params"), params.clone(), false));
            }
        }
        if p.file.experiment.actor == Actor::Learner {
            let lp = &p.learner;
            if lp.reward_kind() == brids_learn::RewardKind::Fuzzy {
                let f = lp.reward_fis().to_path_buf();
                v.push((format!("{id} learner.reward.fis"), f, true));
            }
            if lp.sharing() == brids_learn::SharingKind::FuzzyExpertise {
                let f = lp.expertise_fis().to_path_buf();
                v.push((format!("{id} learner.expertise.fis"), f, true));
            }
        }
        v.push((format!("{id} sim.arena"), p.file.sim.arena.clone(), true));
    }
    v
}

/// Reads every file `presets` name (regular files of at most [`MAX_FILE_BYTES`]) and
/// returns their records, one per path in first-use order. A file that cannot be used is
/// a usage error naming the preset field and the path. With `sources` false, only the
/// files a resume reads.
pub fn collect(presets: &[Preset], sources: bool) -> Result<Vec<InputRecord>, LabError> {
    let mut out: Vec<InputRecord> = Vec::new();
    for (what, path, on_resume) in named_files(presets, sources) {
        let shown = path.display().to_string();
        if let Some(r) = out.iter_mut().find(|r| r.path == shown) {
            r.used_as.push(what);
            r.read_on_resume |= on_resume;
            continue;
        }
        let bytes = limits::read_regular(&path, MAX_FILE_BYTES).map_err(|e| LabError::Input {
            what: if what.starts_with("preset ") {
                what.clone()
            } else {
                format!("preset {}", what.replacen(' ', ": ", 1))
            },
            path: path.clone(),
            message: e.to_string(),
        })?;
        out.push(InputRecord {
            path: shown,
            fnv1a64: hex(fnv1a64(&bytes)),
            bytes: bytes.len() as u64,
            used_as: vec![what],
            read_on_resume: on_resume,
        });
    }
    Ok(out)
}

/// 16 lower-case hexadecimal digits.
pub fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// The differences between the recorded inputs a resume reads and `current` (from
/// [`collect`] on the resumed presets), one line per file.
pub fn changes(recorded: &[InputRecord], current: &[InputRecord]) -> Vec<String> {
    let mut out = Vec::new();
    for r in recorded.iter().filter(|r| r.read_on_resume) {
        let uses = r.used_as.join(", ");
        match current.iter().find(|c| c.path == r.path) {
            None => out.push(format!("{} ({uses}): no longer used", r.path)),
            Some(c) if (c.fnv1a64.as_str(), c.bytes) != (r.fnv1a64.as_str(), r.bytes) => {
                out.push(format!(
                    "{} ({uses}): content changed (fnv1a64 {}, {} bytes at the start; now {}, {} bytes)",
                    r.path, r.fnv1a64, r.bytes, c.fnv1a64, c.bytes
                ))
            }
            Some(_) => {}
        }
    }
    for c in current {
        if !recorded
            .iter()
            .any(|r| r.path == c.path && r.read_on_resume)
        {
            out.push(format!(
                "{} ({}): not among the run's recorded inputs",
                c.path,
                c.used_as.join(", ")
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(path: &str, h: u64, on_resume: bool) -> InputRecord {
        InputRecord {
            path: path.into(),
            fnv1a64: hex(h),
            bytes: 3,
            used_as: vec!["B sim.arena".into()],
            read_on_resume: on_resume,
        }
    }

    #[test]
    fn changes_name_each_file() {
        let recorded = vec![rec("/a", 1, true), rec("/p", 2, false), rec("/b", 3, true)];
        // /a changed, /b no longer read, /c new; /p is provenance only.
        let current = vec![rec("/a", 9, true), rec("/c", 4, true)];
        let c = changes(&recorded, &current);
        assert_eq!(c.len(), 3, "{c:?}");
        assert!(c[0].starts_with("/a (B sim.arena): content changed (fnv1a64 0000000000000001"));
        assert!(c[1].starts_with("/b") && c[2].starts_with("/c"), "{c:?}");
        assert!(changes(&recorded[..1], &recorded[..1]).is_empty());
    }
}
