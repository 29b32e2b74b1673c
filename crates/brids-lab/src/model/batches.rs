//! A fit's batches of proposals as files, so that they can be simulated elsewhere (a
//! Slurm job array: `brids model fit --slurm`) and met in the fit's directory:
//!
//! ```text
//! DIR/batches/gen-TTT/batch-BBBBB.json   batch B of generation T, written once, atomically
//! ```
//!
//! Batch b of generation t holds proposals b·n .. (b + 1)·n (n the population), each
//! drawn from its own seed (seed, t, i) and simulated from the saved generation t − 1
//! alone, so a batch is the same wherever and whenever it runs. The fit reads batches
//! in order and accepts in index order, as it does with batches simulated here; a
//! generation's files are removed once the generation is saved.

use super::abc::{Abc, Exact, Generation, Needed, Proposal, Proposer, Simulator, Store};
use crate::LabError;
use crate::record::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// One batch's file.
#[derive(Debug, Serialize, Deserialize)]
struct BatchFile {
    /// The generation.
    t: usize,
    /// The batch.
    batch: u64,
    /// Each proposal in the priors' internal coordinates.
    internal: Vec<Vec<Exact>>,
    /// Each proposal's discrepancies, one per statistic.
    discrepancies: Vec<Vec<Exact>>,
}

impl Store {
    fn batch_dir(&self, t: usize) -> PathBuf {
        self.dir().join("batches").join(format!("gen-{t:03}"))
    }

    fn batch_path(&self, t: usize, b: u64) -> PathBuf {
        self.batch_dir(t).join(format!("batch-{b:05}.json"))
    }

    /// Whether batch `b` of generation `t` is saved.
    pub fn has_batch(&self, t: usize, b: u64) -> bool {
        self.batch_path(t, b).is_file()
    }

    /// The batches among `range` of generation `t` not saved yet, in order.
    pub fn missing_batches(&self, t: usize, range: std::ops::Range<u64>) -> Vec<u64> {
        range.filter(|b| !self.has_batch(t, *b)).collect()
    }

    /// Batch `b` of generation `t` if saved, checked against the fit: `n` proposals of
    /// `dims` parameters each.
    pub(super) fn load_batch(
        &self,
        t: usize,
        b: u64,
        n: usize,
        dims: usize,
    ) -> Result<Option<Vec<Proposal>>, LabError> {
        let path = self.batch_path(t, b);
        let Some(file) = Self::read_json::<BatchFile>(&path)? else {
            return Ok(None);
        };
        let bad = |message: String| LabError::Malformed {
            path: path.clone(),
            line: 1,
            message,
        };
        if (file.t, file.batch) != (t, b) {
            return Err(bad(format!(
                "holds batch {} of generation {}, not batch {b} of generation {t}",
                file.batch, file.t
            )));
        }
        if file.internal.len() != n || file.discrepancies.len() != n {
            return Err(bad(format!(
                "holds {} proposals and {} discrepancy rows; the fit's population is {n}",
                file.internal.len(),
                file.discrepancies.len()
            )));
        }
        if let Some(p) = file.internal.iter().position(|x| x.len() != dims) {
            return Err(bad(format!(
                "proposal {p} has {} parameters; the fit has {dims}",
                file.internal[p].len()
            )));
        }
        let plain = |v: &[Exact]| v.iter().map(|e| e.0).collect::<Vec<f64>>();
        Ok(Some(
            file.internal
                .iter()
                .zip(&file.discrepancies)
                .map(|(x, d)| Proposal {
                    internal: plain(x),
                    discrepancies: plain(d),
                })
                .collect(),
        ))
    }

    /// Saves batch `b` of generation `t` atomically.
    pub(super) fn save_batch(&self, t: usize, b: u64, props: &[Proposal]) -> Result<(), LabError> {
        let exact = |v: &[f64]| v.iter().copied().map(Exact).collect::<Vec<_>>();
        let file = BatchFile {
            t,
            batch: b,
            internal: props.iter().map(|p| exact(&p.internal)).collect(),
            discrepancies: props.iter().map(|p| exact(&p.discrepancies)).collect(),
        };
        let dir = self.batch_dir(t);
        std::fs::create_dir_all(&dir).map_err(|e| LabError::io(&dir, e))?;
        let text = serde_json::to_string(&file).expect("JSON serializes");
        write_atomic(&self.batch_path(t, b), format!("{text}\n").as_bytes())
    }

    /// Removes generation `t`'s batches once the generation is saved.
    pub(super) fn forget_batches(&self, t: usize) -> Result<(), LabError> {
        let dir = self.batch_dir(t);
        match std::fs::remove_dir_all(&dir) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(LabError::io(&dir, e)),
        }
    }
}

impl<S: Simulator> Abc<'_, S> {
    /// Simulates batch `b` of generation `t` and saves it in `store`, from the
    /// generations saved there. `Ok(false)` when there was nothing to do: the batch is
    /// saved already, or generation `t` is finished (a task run late, or twice).
    pub fn simulate_batch(&self, store: &Store, t: usize, b: u64) -> Result<bool, LabError> {
        let gens = store.load()?;
        if gens.len() > t || store.has_batch(t, b) {
            return Ok(false);
        }
        if gens.len() < t {
            return Err(LabError::Usage(format!(
                "batch {b} of generation {t}: {} holds generations up to {} only; \
                 generation {t} cannot start yet",
                store.dir().display(),
                gens.len() as i64 - 1
            )));
        }
        let n = self.settings.population as u64;
        let before = gens.last().map_or(0, |g| g.simulations);
        if before + (b + 1) * n > self.settings.budget {
            return Err(LabError::Usage(format!(
                "batch {b} of generation {t} would pass the budget of {} simulations",
                self.settings.budget
            )));
        }
        let props = Proposer::new(self, gens.last()).batch(t, b)?;
        store.save_batch(t, b, &props)?;
        Ok(true)
    }

    /// What the fit needs when batch `first` of the generation after `prev` is missing,
    /// `done` simulations into the fit, with `accepted` proposals kept so far.
    pub(super) fn needed(
        &self,
        prev: Option<&Generation>,
        done: u64,
        first: u64,
        accepted: usize,
    ) -> Needed {
        let n = self.settings.population as u64;
        let t = prev.map_or(0, |g| g.t + 1);
        // Generation 0 keeps every finite draw. Later tolerances fall from one
        // generation to the next, and so does acceptance: ask for half as many again
        // as the last generation's rate says.
        let (rate, margin) = prev.map_or((1.0, 1.0), |g| (g.acceptance().max(1e-3), 1.5));
        let short = (n - accepted as u64) as f64;
        let likely = (margin * short / (rate * n as f64)).ceil().max(1.0) as u64;
        let allowed = (self.settings.budget - done) / n - first;
        Needed {
            t,
            first,
            likely,
            allowed: allowed.max(1),
        }
    }
}
