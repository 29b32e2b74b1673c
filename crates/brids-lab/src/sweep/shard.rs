//! Shards: running one (or all), their files, and their status.
//!
//! Shard i writes `shards/NNNNN.json` once, atomically, when all its runs are done: a
//! killed shard leaves nothing (its temporary file, if any, is ignored), so "done" means
//! "the file is there". A shard that fails writes `shards/NNNNN.failed` with the error.

use super::plan::{Plan, RunKey};
use crate::record::{EpisodeRecord, write_atomic};
use crate::{Experiment, LabError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Format version of a shard file.
pub const SHARD_FORMAT: u32 = 1;

/// The records of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecords {
    /// Configuration id.
    pub config: String,
    /// Experiment id.
    pub experiment: String,
    /// Replication.
    pub replication: u32,
    /// Its episodes.
    pub records: Vec<EpisodeRecord>,
}

/// A shard file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// Format version.
    pub format: u32,
    /// The plan it belongs to.
    pub plan_hash: String,
    /// Its index.
    pub shard: usize,
    /// The plan's shard count.
    pub shards: usize,
    /// Its runs, in plan order.
    pub runs: Vec<RunRecords>,
}

/// The file of shard `i`.
pub fn shard_path(dir: &Path, i: usize) -> PathBuf {
    dir.join("shards").join(format!("{i:05}.json"))
}

fn failed_path(dir: &Path, i: usize) -> PathBuf {
    dir.join("shards").join(format!("{i:05}.failed"))
}

/// A shard's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShardState {
    /// Its file is there.
    Done,
    /// It ran and failed (its `.failed` file says why).
    Failed,
    /// Not run, running, or killed.
    Missing,
}

/// The state of shard `i` (by its files only: cheap, and what Slurm cannot tell us).
pub fn state(dir: &Path, i: usize) -> ShardState {
    if shard_path(dir, i).is_file() {
        ShardState::Done
    } else if failed_path(dir, i).is_file() {
        ShardState::Failed
    } else {
        ShardState::Missing
    }
}

/// Reads and checks shard file `i` against `plan`.
pub fn read(dir: &Path, plan: &Plan, i: usize) -> Result<ShardFile, LabError> {
    let path = shard_path(dir, i);
    let bad = |m: String| LabError::Sweep {
        path: path.clone(),
        problems: vec![m],
    };
    let bytes = crate::limits::read_regular(&path, crate::limits::MAX_LARGE_FILE_BYTES)
        .map_err(|e| bad(e.to_string()))?;
    let f: ShardFile = serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
    if f.plan_hash != plan.plan_hash {
        return Err(bad(format!(
            "belongs to plan {}, not this directory's plan {}",
            f.plan_hash, plan.plan_hash
        )));
    }
    if f.shard != i || f.shards != plan.shards {
        return Err(bad(format!(
            "says shard {}/{}, but its name says {i}/{}",
            f.shard, f.shards, plan.shards
        )));
    }
    Ok(f)
}

/// Testing aid: the process aborts (as if killed) once this many runs have finished.
#[derive(Debug, Default)]
pub struct AbortAfter(Option<std::sync::atomic::AtomicIsize>);

impl AbortAfter {
    /// Abort after `runs` runs (`None`: never).
    pub fn new(runs: Option<usize>) -> Self {
        AbortAfter(runs.map(|n| std::sync::atomic::AtomicIsize::new(n as isize)))
    }

    fn tick(&self) {
        if let Some(n) = &self.0 {
            if n.fetch_sub(1, std::sync::atomic::Ordering::SeqCst) <= 1 {
                std::process::abort();
            }
        }
    }
}

/// Runs the runs of one shard (in parallel on the current rayon pool), in plan order.
fn run_keys(plan: &Plan, keys: &[RunKey], abort: &AbortAfter) -> Result<Vec<RunRecords>, LabError> {
    // One Experiment per (configuration, preset): loading FIS files and the arena once.
    let mut groups: BTreeMap<(usize, usize), Vec<u32>> = BTreeMap::new();
    for k in keys {
        groups
            .entry((k.config, k.preset))
            .or_default()
            .push(k.replication);
    }
    let groups: Vec<_> = groups.into_iter().collect();
    let done: Vec<Vec<RunRecords>> = groups
        .par_iter()
        .map(|((c, p), reps)| {
            let exp = Experiment::new(&plan.load_preset(*c, *p)?)?;
            let conf = &plan.configurations[*c];
            reps.par_iter()
                .map(|r| {
                    let records = exp.replicate(conf.run_seed, *r)?;
                    abort.tick();
                    Ok(RunRecords {
                        config: conf.id.clone(),
                        experiment: exp.preset.id().to_string(),
                        replication: *r,
                        records,
                    })
                })
                .collect::<Result<Vec<_>, LabError>>()
        })
        .collect::<Result<_, _>>()?;
    Ok(done.into_iter().flatten().collect())
}

/// Runs shard `i` and writes its file; on failure writes its `.failed` file and returns
/// the error.
pub fn run_shard(dir: &Path, plan: &Plan, i: usize, abort: &AbortAfter) -> Result<(), LabError> {
    let result = run_keys(plan, &plan.shard_runs(i), abort).and_then(|runs| {
        let f = ShardFile {
            format: SHARD_FORMAT,
            plan_hash: plan.plan_hash.clone(),
            shard: i,
            shards: plan.shards,
            runs,
        };
        let json = serde_json::to_vec(&f).map_err(|e| LabError::Usage(e.to_string()))?;
        write_atomic(&shard_path(dir, i), &json)
    });
    match result {
        Ok(()) => {
            let _ = std::fs::remove_file(failed_path(dir, i));
            Ok(())
        }
        Err(e) => {
            // Best effort: the error itself is what the caller reports.
            let _ = write_atomic(&failed_path(dir, i), format!("{e}\n").as_bytes());
            Err(e)
        }
    }
}

/// What [`run`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunSummary {
    /// Shards run now.
    pub ran: Vec<usize>,
    /// Shards skipped because they were done.
    pub skipped: Vec<usize>,
    /// Shards that failed, with their error.
    pub failed: Vec<(usize, String)>,
}

/// Runs `shards` (all, when `None`) of the plan in `dir` on `threads` threads (0 = one
/// per core), skipping finished ones unless `force`. Shards run in parallel, each
/// writing its file when it ends.
pub fn run(
    dir: &Path,
    shards: Option<&[usize]>,
    threads: usize,
    force: bool,
    abort: &AbortAfter,
) -> Result<RunSummary, LabError> {
    let plan = super::plan::read(dir)?;
    plan.check_presets(dir)?;
    let all: Vec<usize> = (0..plan.shards).collect();
    let wanted = shards.unwrap_or(&all);
    if let Some(bad) = wanted.iter().find(|i| **i >= plan.shards) {
        return Err(LabError::Usage(format!(
            "shard {bad} is not in 0..{} (the plan's shards)",
            plan.shards
        )));
    }
    let (skip, todo): (Vec<usize>, Vec<usize>) = wanted
        .iter()
        .partition(|i| !force && state(dir, **i) == ShardState::Done);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| LabError::Usage(format!("--threads {threads}: {e}")))?;
    let results: Vec<(usize, Result<(), LabError>)> = pool.install(|| {
        todo.par_iter()
            .map(|i| (*i, run_shard(dir, &plan, *i, abort)))
            .collect()
    });
    let mut out = RunSummary {
        skipped: skip,
        ..RunSummary::default()
    };
    for (i, r) in results {
        match r {
            Ok(()) => out.ran.push(i),
            Err(e) if e.is_usage() => return Err(e),
            Err(e) => out.failed.push((i, e.to_string())),
        }
    }
    Ok(out)
}

/// Shard indices as a Slurm array list: `3,11-14`.
pub fn array_list(shards: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < shards.len() {
        let mut j = i;
        while j + 1 < shards.len() && shards[j + 1] == shards[j] + 1 {
            j += 1;
        }
        parts.push(if j == i {
            shards[i].to_string()
        } else {
            format!("{}-{}", shards[i], shards[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

/// The shards of `plan` in `dir` in each state.
pub fn states(dir: &Path, plan: &Plan) -> BTreeMap<&'static str, Vec<usize>> {
    let mut m: BTreeMap<&'static str, Vec<usize>> = BTreeMap::new();
    for k in ["done", "failed", "missing"] {
        m.insert(k, Vec::new());
    }
    for i in 0..plan.shards {
        let k = match state(dir, i) {
            ShardState::Done => "done",
            ShardState::Failed => "failed",
            ShardState::Missing => "missing",
        };
        m.get_mut(k).expect("inserted above").push(i);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::array_list;

    #[test]
    fn array_lists_collapse_runs() {
        assert_eq!(array_list(&[3, 11, 12, 13, 14]), "3,11-14");
        assert_eq!(array_list(&[0, 1, 2]), "0-2");
        assert_eq!(array_list(&[5]), "5");
        assert_eq!(array_list(&[]), "");
        assert_eq!(array_list(&[1, 3, 5, 6]), "1,3,5-6");
    }
}
