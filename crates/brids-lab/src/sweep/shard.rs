//! Shards: running one (or all), their files, and their status.
//!
//! Shard i writes `shards/NNNNN.json` once, atomically, when all its runs are done: a
//! killed shard leaves nothing (its temporary file, if any, is ignored). A shard that
//! fails writes `shards/NNNNN.failed` with the error.
//!
//! "Done" means "the file is there and checks": its checksum (FNV-1a 64 of the file's
//! JSON with `checksum` empty), its plan hash and index, and every run against the plan
//! (the runs of the shard in plan order, each with the replication's seed, episode
//! numbers, beetles and results: [`crate::validate::records_problem`]). A file that
//! fails is *damaged*: reported as such, run again by `run`, `missing` and `submit`,
//! never merged (docs/INTEGRITY.md).

use super::plan::{Plan, RunKey};
use crate::episode_loop::ReplicationPlan;
use crate::record::{EpisodeRecord, write_atomic};
use crate::seeds::{self, fnv1a64};
use crate::validate::{self, Expected};
use crate::{Experiment, LabError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Format version of a shard file. Version 2 added `checksum`.
pub const SHARD_FORMAT: u32 = 2;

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
    /// FNV-1a 64 (16 hex digits) of this file's compact JSON with `checksum` empty.
    #[serde(default)]
    pub checksum: String,
}

impl ShardFile {
    /// The checksum this file's content calls for.
    pub fn computed_checksum(&self) -> String {
        let mut f = self.clone();
        f.checksum.clear();
        let json = serde_json::to_vec(&f).expect("a shard serializes");
        crate::inputs::hex(fnv1a64(&json))
    }
}

/// The file of shard `i`.
pub fn shard_path(dir: &Path, i: usize) -> PathBuf {
    dir.join("shards").join(format!("{i:05}.json"))
}

fn failed_path(dir: &Path, i: usize) -> PathBuf {
    dir.join("shards").join(format!("{i:05}.failed"))
}

/// A shard's state.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShardState {
    /// Its file is there and checks against the plan.
    Done,
    /// Its file is there but fails a check (the message says which): run it again.
    Damaged(String),
    /// It ran and failed (its `.failed` file says why).
    Failed,
    /// Not run, running, or killed.
    Missing,
}

impl ShardState {
    /// Its name in `brids sweep status`.
    pub fn name(&self) -> &'static str {
        match self {
            ShardState::Done => "done",
            ShardState::Damaged(_) => "damaged",
            ShardState::Failed => "failed",
            ShardState::Missing => "missing",
        }
    }
}

/// What the runs of a plan must hold, per (configuration, preset): the beetle of each
/// episode and whether a learner acts. Loaded lazily (a preset load per pair).
#[derive(Debug, Default)]
pub struct PlanChecks {
    loaded: BTreeMap<(usize, usize), (Vec<usize>, bool)>,
}

impl PlanChecks {
    fn of(&mut self, plan: &Plan, c: usize, p: usize) -> Result<&(Vec<usize>, bool), LabError> {
        Ok(match self.loaded.entry((c, p)) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                let preset = plan.load_preset(c, p)?;
                let learner = preset.file.experiment.actor == crate::preset::Actor::Learner;
                e.insert((preset.beetle_of_episode.clone(), learner))
            }
        })
    }

    /// Checks shard file `f` (named shard `i`) against `plan`: `Ok(Err(problem))` when
    /// it is damaged; `Err` when a preset of the plan cannot be loaded.
    pub fn check(
        &mut self,
        plan: &Plan,
        i: usize,
        f: &ShardFile,
    ) -> Result<Result<(), String>, LabError> {
        if f.format != SHARD_FORMAT {
            return Ok(Err(format!(
                "format {} is not the supported {SHARD_FORMAT} (an older brids wrote it)",
                f.format
            )));
        }
        if f.checksum != f.computed_checksum() {
            return Ok(Err(
                "its checksum does not match its content: it was changed after brids wrote it"
                    .into(),
            ));
        }
        if f.plan_hash != plan.plan_hash {
            return Ok(Err(format!(
                "belongs to plan {}, not this directory's plan {}",
                f.plan_hash, plan.plan_hash
            )));
        }
        if f.shard != i || f.shards != plan.shards {
            return Ok(Err(format!(
                "says shard {}/{}, but its name says {i}/{}",
                f.shard, f.shards, plan.shards
            )));
        }
        let keys = plan.shard_runs(i);
        if f.runs.len() != keys.len() {
            return Ok(Err(format!(
                "{} runs, the plan gives shard {i} {}",
                f.runs.len(),
                keys.len()
            )));
        }
        for (run, k) in f.runs.iter().zip(&keys) {
            if let Err(m) = self.check_run(plan, run, k)? {
                return Ok(Err(format!(
                    "run {}/{}/r{}: {m}",
                    run.config, run.experiment, run.replication
                )));
            }
        }
        Ok(Ok(()))
    }

    fn check_run(
        &mut self,
        plan: &Plan,
        run: &RunRecords,
        k: &RunKey,
    ) -> Result<Result<(), String>, LabError> {
        let conf = &plan.configurations[k.config];
        let id = &plan.presets[k.preset].id;
        if (
            run.config.as_str(),
            run.experiment.as_str(),
            run.replication,
        ) != (conf.id.as_str(), id.as_str(), k.replication)
        {
            return Ok(Err(format!(
                "the plan has run {}/{id}/r{} here",
                conf.id, k.replication
            )));
        }
        let (beetles, learner) = self.of(plan, k.config, k.preset)?;
        let exp = Expected {
            plan: ReplicationPlan {
                experiment: id,
                replication: k.replication,
                seed: seeds::replication_seed(conf.run_seed, id, k.replication),
                beetle_of_episode: beetles,
            },
            learner: *learner,
        };
        Ok(
            validate::records_problem(&run.records, &exp, true).map_err(|(row, m)| match row {
                Some(i) => format!("episode row {}: {m}", i + 1),
                None => m,
            }),
        )
    }
}

/// The state of shard `i`: by its files, its file checked against `plan` (`checks`
/// caches what the plan's presets say). `Err` only when a preset cannot be loaded.
pub fn state(
    dir: &Path,
    plan: &Plan,
    i: usize,
    checks: &mut PlanChecks,
) -> Result<ShardState, LabError> {
    let path = shard_path(dir, i);
    if std::fs::symlink_metadata(&path).is_ok() {
        return Ok(match parse(&path) {
            Err(m) => ShardState::Damaged(m),
            Ok(f) => match checks.check(plan, i, &f)? {
                Ok(()) => ShardState::Done,
                Err(m) => ShardState::Damaged(m),
            },
        });
    }
    Ok(if failed_path(dir, i).is_file() {
        ShardState::Failed
    } else {
        ShardState::Missing
    })
}

fn parse(path: &Path) -> Result<ShardFile, String> {
    let bytes = crate::limits::read_regular(path, crate::limits::MAX_LARGE_FILE_BYTES)
        .map_err(|e| e.to_string())?;
    serde_json::from_slice(&bytes).map_err(|e| format!("not a shard file ({e})"))
}

/// Reads and checks shard file `i` against `plan`; a damaged file is a
/// [`LabError::Sweep`] naming it and the check.
pub fn read(
    dir: &Path,
    plan: &Plan,
    i: usize,
    checks: &mut PlanChecks,
) -> Result<ShardFile, LabError> {
    let path = shard_path(dir, i);
    let what = match std::fs::symlink_metadata(&path) {
        Ok(_) => "damaged",
        Err(_) => "not run yet",
    };
    let bad = |m: String| LabError::Sweep {
        path: path.clone(),
        problems: vec![format!(
            "{m} ({what}: `brids sweep run {}` runs it)",
            dir.display()
        )],
    };
    let f = parse(&path).map_err(bad)?;
    checks.check(plan, i, &f)?.map_err(bad)?;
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
        let mut f = ShardFile {
            format: SHARD_FORMAT,
            plan_hash: plan.plan_hash.clone(),
            shard: i,
            shards: plan.shards,
            runs,
            checksum: String::new(),
        };
        f.checksum = f.computed_checksum();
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
    /// Shards whose file was damaged (run again, among `ran` or `failed`), with why.
    pub damaged: Vec<(usize, String)>,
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
    let mut checks = PlanChecks::default();
    let mut damaged = Vec::new();
    let mut skip = Vec::new();
    let mut todo = Vec::new();
    for &i in wanted {
        match state(dir, &plan, i, &mut checks)? {
            ShardState::Done if !force => skip.push(i),
            ShardState::Damaged(m) => {
                damaged.push((i, m));
                todo.push(i);
            }
            _ => todo.push(i),
        }
    }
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
        damaged,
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

/// The shards of `plan` in `dir` in each state (`done`, `damaged`, `failed`,
/// `missing`), and why each damaged one is.
pub type States = (BTreeMap<&'static str, Vec<usize>>, Vec<(usize, String)>);

/// The shards of `plan` in `dir` by state, each shard file checked ([`state`]).
pub fn states(dir: &Path, plan: &Plan) -> Result<States, LabError> {
    let mut m: BTreeMap<&'static str, Vec<usize>> = BTreeMap::new();
    for k in ["done", "damaged", "failed", "missing"] {
        m.insert(k, Vec::new());
    }
    let mut why = Vec::new();
    let mut checks = PlanChecks::default();
    for i in 0..plan.shards {
        let s = state(dir, plan, i, &mut checks)?;
        m.get_mut(s.name()).expect("inserted above").push(i);
        if let ShardState::Damaged(reason) = s {
            why.push((i, reason));
        }
    }
    Ok((m, why))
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
