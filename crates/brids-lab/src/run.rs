//! Runs: experiments × replications in parallel, written to a run directory that can be
//! resumed.
//!
//! # The run directory
//!
//! ```text
//! run.json                    manifest: version, commit, command, run seed, seeds, ids, status,
//!                             input hashes, checksum
//! run.lock                    the writer's advisory lock (crate::lock)
//! config.resolved.toml        every preset of the run, all defaults written out, keyed by id
//! seeds.csv                   experiment, replication, seed, beetle_seed
//! checksums.csv               the checksum of every replication file (crate::rundir)
//! replications/<id>/rNNNNN.csv  a finished replication's episodes (written when it ends)
//! checkpoints/<id>/rNNNNN/    an unfinished replication (checkpoint = episode only):
//!     episodes.csv, learner.json   its episodes so far and the learner state after them
//! episodes.csv  summary.json  report.md  *.svg     written when every replication is done
//! index.html  replays/    the run's page and its replays (viewer), after run.json says complete
//! ```
//!
//! # Checkpoints
//!
//! A replication is a pure function of (run seed, experiment id, replication index), so
//! the unit of progress is the replication: each one is saved the moment it finishes, and
//! `resume` runs only the missing ones. With `CheckpointMode::Replication` (the default)
//! an unfinished replication is re-run from its seed (a simulated replication takes
//! milliseconds); with `CheckpointMode::Episode` its learner state and episodes are also
//! saved after every episode, as on hardware where an episode takes minutes, and `resume`
//! continues from the last saved episode. Both give the result of an uninterrupted run.

use crate::LabError;
use crate::episode_loop::ReplicationPlan;
use crate::experiment::{Experiment, Hooks};
use crate::inputs::{self, InputRecord};
use crate::limits::{self, MAX_EPISODES, MAX_FILE_BYTES, MAX_RUN_EPISODES, MAX_SEEDS};
use crate::lock::RunLock;
use crate::preset::{Actor, Preset, PresetFile};
use crate::record::{self, EpisodeRecord, write_atomic};
use crate::report::{self, Figure, ReportHeader};
use crate::rundir::{self, Checksum, ChecksumLog};
use crate::seeds::{self, fnv1a64};
use crate::stop::StopSignal;
use crate::summary::{self, CompareSpec, ExperimentComparison, ExperimentMeta, ExperimentSummary};
use crate::validate::{self, Expected};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

/// The brids version recorded in runs.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The git commit this library was built from (`unknown` outside a git checkout).
pub const GIT_COMMIT: &str = env!("BRIDS_GIT_COMMIT");
/// Format version of `run.json`. Version 2 added the input hashes, the checksums and
/// `accepted_changes`.
pub const RUN_FORMAT: u32 = 2;

/// When progress is saved (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckpointMode {
    /// After each finished replication.
    Replication,
    /// After each finished replication, and the learner state after every episode.
    Episode,
}

/// Options of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Replications per experiment; `None`: each preset's `experiment.seeds`.
    pub seeds: Option<usize>,
    /// The run seed.
    pub run_seed: u64,
    /// Worker threads; 0 = one per core. Results do not depend on it.
    pub threads: usize,
    /// When progress is saved.
    pub checkpoint: CheckpointMode,
    /// Testing aid: stop with [`LabError::Stopped`] after this many episodes.
    pub stop_after_episodes: Option<usize>,
    /// Recorded in `run.json` and `report.md`.
    pub command: String,
    /// Incremented once per finished episode (for a progress bar).
    pub progress: Option<Arc<AtomicUsize>>,
    /// The comparisons to report; `None`: the paper's whose experiments both run
    /// ([`resolve_comparisons`]).
    pub comparisons: Option<Vec<CompareSpec>>,
    /// Raised (by a Ctrl-C handler) to stop at the next episode boundary.
    pub stop: Option<StopSignal>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            seeds: None,
            run_seed: 1,
            threads: 0,
            checkpoint: CheckpointMode::Replication,
            stop_after_episodes: None,
            command: String::new(),
            progress: None,
            comparisons: None,
            stop: None,
        }
    }
}

/// Options of [`open_resume`].
#[derive(Debug, Clone, Default)]
pub struct ResumeOptions {
    /// Worker threads; 0 = one per core.
    pub threads: usize,
    /// Resume although inputs or the build changed (the changes are recorded).
    pub accept_changed_inputs: bool,
    /// The command line, recorded with accepted changes.
    pub command: String,
    /// Raised to stop at the next episode boundary.
    pub stop: Option<StopSignal>,
}

/// `run.json`'s `status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Replications are missing or the reports are not written yet.
    Running,
    /// Every replication is saved and the reports are written.
    Complete,
}

/// One `brids resume --accept-changed-inputs` that found changes, in `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcceptedChange {
    /// Its command line.
    pub command: String,
    /// The build that resumed.
    pub brids_version: String,
    /// Its commit.
    pub git_commit: String,
    /// What had changed, one line per file or build property.
    pub changes: Vec<String>,
}

/// One experiment of a run, as `run.json` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestExperiment {
    /// Experiment id.
    pub id: String,
    /// The preset file it was loaded from.
    pub source: String,
    /// Replications.
    pub seeds: usize,
    /// Episodes per replication.
    pub episodes: usize,
    /// The `--set` overrides this experiment ran with.
    #[serde(default)]
    pub overrides: Vec<String>,
}

/// `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format version of this file.
    pub format: u32,
    /// brids version.
    pub brids_version: String,
    /// Git commit of the build.
    pub git_commit: String,
    /// The command line.
    pub command: String,
    /// The run seed.
    pub run_seed: u64,
    /// `--set` overrides applied to every preset.
    pub overrides: Vec<String>,
    /// Checkpoint mode.
    pub checkpoint: CheckpointMode,
    /// Experiments in report order.
    pub experiments: Vec<ManifestExperiment>,
    /// The comparisons the reports show, baseline first (a run directory without the
    /// list, from before it was recorded, reports the paper's).
    #[serde(default = "crate::paper::comparisons")]
    pub comparisons: Vec<CompareSpec>,
    /// `running` until every replication is saved and the reports are written, then
    /// `complete`.
    pub status: RunStatus,
    /// The files the presets name, with their content hashes.
    pub inputs: Vec<InputRecord>,
    /// FNV-1a 64 of `config.resolved.toml`.
    pub resolved_config_fnv1a64: String,
    /// Resumes that accepted changed inputs or another build.
    #[serde(default)]
    pub accepted_changes: Vec<AcceptedChange>,
    /// FNV-1a 64 of `episodes.csv`, once the run is complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes_csv_fnv1a64: Option<String>,
    /// FNV-1a 64 of each report the run wrote when it completed (`summary.json`,
    /// `report.md`, `seeds.csv`, the figures), by file name: `brids open` and the viewer
    /// rebuild nothing from a report that does not match (docs/INTEGRITY.md).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub reports_fnv1a64: BTreeMap<String, String>,
    /// FNV-1a 64 of this manifest's compact JSON with `checksum` empty: a file changed by
    /// anything but brids is refused.
    pub checksum: String,
}

impl Manifest {
    /// The checksum this manifest's content calls for.
    pub fn computed_checksum(&self) -> String {
        let mut m = self.clone();
        m.checksum.clear();
        let text = serde_json::to_string(&m).expect("a manifest always serializes");
        inputs::hex(fnv1a64(text.as_bytes()))
    }

    /// Sets `checksum` (after any change, before writing).
    pub fn seal(&mut self) {
        self.checksum = self.computed_checksum();
    }

    /// The build the run last ran under: the one that created it, or the last that
    /// accepted changes.
    fn build(&self) -> (&str, &str) {
        match self.accepted_changes.last() {
            Some(a) => (&a.brids_version, &a.git_commit),
            None => (&self.brids_version, &self.git_commit),
        }
    }

    /// Episodes of the whole run.
    fn total_episodes(&self) -> u64 {
        self.experiments
            .iter()
            .map(|e| e.seeds as u64 * e.episodes as u64)
            .sum()
    }
}

/// What a finished run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The run directory.
    pub dir: PathBuf,
    /// One summary per experiment, in run order.
    pub summaries: Vec<ExperimentSummary>,
    /// A vs B and II vs III where both are in the run.
    pub comparisons: Vec<ExperimentComparison>,
    /// Wall time of this process's part of the run, s.
    pub wall_s: f64,
}

impl RunOutput {
    /// Wall time rounded to 0.1 s, for printing.
    pub fn wall_s_rounded(&self) -> f64 {
        (self.wall_s * 10.0).round() / 10.0
    }
}

/// The pairs compared when both are present: (baseline, treatment).
/// The comparisons of a run: those asked for (each experiment must be in the run), or
/// by default the paper's ([`crate::paper::comparisons`]) whose experiments both ran.
pub fn resolve_comparisons(
    asked: Option<&[CompareSpec]>,
    presets: &[Preset],
) -> Result<Vec<CompareSpec>, LabError> {
    let has = |id: &str| presets.iter().any(|p| p.id() == id);
    match asked {
        None => Ok(crate::paper::comparisons()
            .into_iter()
            .filter(|c| has(&c.a) && has(&c.b))
            .collect()),
        Some(list) => {
            let missing: Vec<String> = list
                .iter()
                .flat_map(|c| [&c.a, &c.b])
                .filter(|id| !has(id))
                .map(|id| format!("`{id}`"))
                .collect();
            if missing.is_empty() {
                Ok(list.to_vec())
            } else {
                Err(LabError::Usage(format!(
                    "--compare names {} which this run does not hold",
                    missing.join(", ")
                )))
            }
        }
    }
}

/// A fresh directory `parent/<UTC yyyymmdd-hhmmss>[-n]`.
pub fn new_run_dir(parent: &Path) -> Result<PathBuf, LabError> {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    let stamp = format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    );
    for n in 1.. {
        let name = if n == 1 {
            stamp.clone()
        } else {
            format!("{stamp}-{n}")
        };
        let p = parent.join(name);
        if !p.exists() {
            return Ok(p);
        }
    }
    unreachable!("some suffix is free")
}

fn rep_rel(id: &str, r: u32) -> String {
    format!("replications/{id}/r{r:05}.csv")
}

fn rep_file(dir: &Path, id: &str, r: u32) -> PathBuf {
    dir.join(rep_rel(id, r))
}

/// The checkpoint directory of an unfinished replication.
pub fn checkpoint_dir(dir: &Path, id: &str, r: u32) -> PathBuf {
    dir.join("checkpoints").join(id).join(format!("r{r:05}"))
}

/// `v` as pretty JSON with a final newline (`path` names it in an error).
fn json_bytes<T: Serialize>(path: &Path, v: &T) -> Result<Vec<u8>, LabError> {
    let text = serde_json::to_string_pretty(v).map_err(|e| LabError::Record {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(format!("{text}\n").into_bytes())
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), LabError> {
    write_atomic(path, &json_bytes(path, v)?)
}

/// Seals and writes `run.json`.
fn write_manifest(dir: &Path, m: &mut Manifest) -> Result<(), LabError> {
    m.seal();
    write_json(&dir.join("run.json"), m)
}

fn refuse(path: PathBuf, message: impl Into<String>) -> LabError {
    LabError::RunDir {
        path,
        message: message.into(),
    }
}

/// Reads `run.json` and checks it: format, checksum, and experiments within the limits.
pub(crate) fn read_manifest(dir: &Path) -> Result<Manifest, LabError> {
    let path = dir.join("run.json");
    let text = limits::read_text(&path, MAX_FILE_BYTES).map_err(|e| {
        refuse(
            path.clone(),
            format!("cannot read run.json ({e}); is this a brids run directory?"),
        )
    })?;
    #[derive(Deserialize)]
    struct Format {
        format: u32,
    }
    let f: Format = serde_json::from_str(&text).map_err(|e| refuse(path.clone(), e.to_string()))?;
    if f.format != RUN_FORMAT {
        return Err(refuse(
            path,
            format!("format {} is not the supported {RUN_FORMAT}", f.format),
        ));
    }
    let m: Manifest =
        serde_json::from_str(&text).map_err(|e| refuse(path.clone(), e.to_string()))?;
    if m.checksum != m.computed_checksum() {
        return Err(refuse(
            path,
            "its checksum does not match its content: the file was changed after brids wrote it",
        ));
    }
    let mut problems = Vec::new();
    let mut ids: Vec<&str> = m.experiments.iter().map(|e| e.id.as_str()).collect();
    ids.sort_unstable();
    if ids.is_empty() || ids.windows(2).any(|w| w[0] == w[1]) {
        problems.push("experiments: empty, or an id appears twice".to_string());
    }
    for e in &m.experiments {
        for (what, v, max) in [
            ("seeds", e.seeds, MAX_SEEDS),
            ("episodes", e.episodes, MAX_EPISODES),
        ] {
            if v == 0 {
                problems.push(format!("experiment {}: {what} is 0", e.id));
            }
            problems.extend(
                limits::check(
                    &format!("experiment {}: {what}", e.id),
                    v as u64,
                    max as u64,
                )
                .err(),
            );
        }
    }
    problems
        .extend(limits::check("episodes of the run", m.total_episodes(), MAX_RUN_EPISODES).err());
    match problems.is_empty() {
        true => Ok(m),
        false => Err(refuse(path, problems.join("; "))),
    }
}

/// Loads the presets of a run directory from `config.resolved.toml`, checked against
/// its hash in `run.json` and against the manifest's experiments.
fn read_presets(dir: &Path, m: &Manifest) -> Result<Vec<Preset>, LabError> {
    let path = dir.join("config.resolved.toml");
    let text = limits::read_text(&path, MAX_FILE_BYTES).map_err(|e| LabError::io(&path, e))?;
    if inputs::hex(fnv1a64(text.as_bytes())) != m.resolved_config_fnv1a64 {
        return Err(refuse(
            path,
            "it does not match its hash in run.json: the file was changed after the run started",
        ));
    }
    let mut table: toml::Table = text.parse().map_err(|e| LabError::PresetParse {
        path: path.clone(),
        message: format!("{e}"),
    })?;
    let presets = m
        .experiments
        .iter()
        .map(|e| {
            let v = table
                .remove(&e.id)
                .ok_or_else(|| refuse(path.clone(), format!("no section for experiment `{}`", e.id)))?;
            let file = PresetFile::deserialize(v).map_err(|err| LabError::PresetParse {
                path: path.join(&e.id),
                message: err.to_string(),
            })?;
            let text = toml::to_string(&file).expect("a preset always serializes");
            // Paths are already absolute; the root only matters for relative ones.
            let p = crate::preset::load_str(&text, &path.join(&e.id), &[], dir)?;
            let x = &p.file.experiment;
            if (x.id.as_str(), x.seeds, x.episodes) != (e.id.as_str(), e.seeds, e.episodes) {
                return Err(refuse(
                    path.clone(),
                    format!(
                        "section `{}` says id `{}`, {} seeds, {} episodes; run.json says {} seeds, {} episodes",
                        e.id, x.id, x.seeds, x.episodes, e.seeds, e.episodes
                    ),
                ));
            }
            Ok(p)
        })
        .collect::<Result<Vec<_>, LabError>>()?;
    if let Some(extra) = table.keys().next() {
        return Err(refuse(
            path,
            format!("section `{extra}` is not an experiment of run.json"),
        ));
    }
    Ok(presets)
}

fn check_threads(threads: usize) -> Result<(), LabError> {
    limits::check("--threads", threads as u64, limits::MAX_THREADS as u64).map_err(LabError::Usage)
}

/// `config.resolved.toml`: every preset, with the seeds actually run.
fn resolved_config(presets: &[Preset], experiments: &[ManifestExperiment]) -> String {
    let mut resolved = String::from(
        "# Every preset of this run with every default written out and overrides applied.\n\
         # Each top-level table is one experiment's preset (see docs/EXPERIMENTS.md).\n\n",
    );
    let mut table = toml::Table::new();
    for (p, e) in presets.iter().zip(experiments) {
        // The seeds actually run, so that the file alone describes the run.
        let mut file = p.file.clone();
        file.experiment.seeds = e.seeds;
        table.insert(
            p.id().to_string(),
            toml::Value::try_from(&file).expect("a preset always serializes"),
        );
    }
    resolved.push_str(&toml::to_string(&table).expect("a table always serializes"));
    resolved
}

fn seeds_csv(m: &Manifest) -> String {
    let mut seeds_csv = String::from("experiment,replication,seed,beetle_seed\n");
    for e in &m.experiments {
        for r in 0..e.seeds as u32 {
            seeds_csv.push_str(&format!(
                "{},{r},{},{}\n",
                e.id,
                seeds::replication_seed(m.run_seed, &e.id, r),
                seeds::beetle_seed(m.run_seed, r)
            ));
        }
    }
    seeds_csv
}

/// The manifest of a new run, before its inputs are read.
fn new_manifest(presets: &[Preset], opts: &RunOptions) -> Manifest {
    Manifest {
        format: RUN_FORMAT,
        brids_version: VERSION.into(),
        git_commit: GIT_COMMIT.into(),
        command: opts.command.clone(),
        run_seed: opts.run_seed,
        overrides: presets
            .first()
            .map(|p| p.overrides.iter().map(|o| o.to_string()).collect())
            .unwrap_or_default(),
        checkpoint: opts.checkpoint,
        experiments: presets
            .iter()
            .map(|p| ManifestExperiment {
                id: p.id().to_string(),
                source: p.path.display().to_string(),
                seeds: opts.seeds.unwrap_or(p.file.experiment.seeds),
                episodes: p.episodes(),
                overrides: p.overrides.iter().map(|o| o.to_string()).collect(),
            })
            .collect(),
        comparisons: Vec::new(),
        status: RunStatus::Running,
        inputs: Vec::new(),
        resolved_config_fnv1a64: String::new(),
        accepted_changes: Vec::new(),
        episodes_csv_fnv1a64: None,
        reports_fnv1a64: BTreeMap::new(),
        checksum: String::new(),
    }
}

/// Checks what `run` is asked before anything is read or made.
fn check_run_request(presets: &[Preset], out: &Path, opts: &RunOptions) -> Result<(), LabError> {
    let mut ids: Vec<&str> = presets.iter().map(Preset::id).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(LabError::Usage(format!(
            "experiment id `{}` appears twice in one run",
            w[0]
        )));
    }
    if let Some(n) = opts.seeds {
        if n == 0 {
            return Err(LabError::Usage("--seeds must be at least 1".into()));
        }
        limits::check("--seeds", n as u64, MAX_SEEDS as u64).map_err(LabError::Usage)?;
    }
    check_threads(opts.threads)?;
    let total: u64 = presets
        .iter()
        .map(|p| {
            (opts.seeds.unwrap_or(p.file.experiment.seeds) as u64)
                .saturating_mul(p.episodes() as u64)
        })
        .fold(0, u64::saturating_add);
    limits::check(
        "episodes of the run (seeds × episodes, summed over its experiments)",
        total,
        MAX_RUN_EPISODES,
    )
    .map_err(LabError::Usage)?;
    // A friendly early refusal; `rundir::create` makes the real check, atomically.
    if out.exists()
        && std::fs::read_dir(out)
            .map_err(|e| LabError::io(out, e))?
            .next()
            .is_some()
    {
        return Err(LabError::Usage(format!(
            "run directory {} exists and is not empty (use `brids resume` to continue a run)",
            out.display()
        )));
    }
    Ok(())
}

/// Runs `presets` into a new run directory `out`. Everything is checked and loaded
/// before the directory is made, and it is made whole in one step (see [`rundir`]).
pub fn run(presets: &[Preset], out: &Path, opts: &RunOptions) -> Result<RunOutput, LabError> {
    run_with(presets, out, opts, &simulate, &[])
}

/// Runs one replication (or its remainder, from an episode checkpoint) of an
/// experiment, with a run seed, a replication index and the runner's hooks: the
/// simulator's ([`simulate`]) or a live world's (`crate::live_run`).
pub(crate) type Replicate<'a> =
    dyn Fn(&Experiment, u64, u32, &Hooks) -> Result<Vec<EpisodeRecord>, LabError> + Sync + 'a;

/// A replication in the simulator.
fn simulate(
    exp: &Experiment,
    run_seed: u64,
    r: u32,
    hooks: &Hooks,
) -> Result<Vec<EpisodeRecord>, LabError> {
    exp.run_replication(run_seed, r, hooks)
}

/// [`run`] with another world's replications, and `extra` files (name, bytes) written
/// into the new run directory with the others.
pub(crate) fn run_with(
    presets: &[Preset],
    out: &Path,
    opts: &RunOptions,
    replicate: &Replicate,
    extra: &[(&str, &[u8])],
) -> Result<RunOutput, LabError> {
    check_run_request(presets, out, opts)?;
    let mut manifest = new_manifest(presets, opts);
    manifest.comparisons = resolve_comparisons(opts.comparisons.as_deref(), presets)?;
    manifest.inputs = inputs::collect(presets, true)?;
    let contexts = presets
        .iter()
        .map(Experiment::new)
        .collect::<Result<Vec<_>, _>>()?;
    let resolved = resolved_config(presets, &manifest.experiments);
    manifest.resolved_config_fnv1a64 = inputs::hex(fnv1a64(resolved.as_bytes()));
    let lock = rundir::create(out, |tmp| {
        write_atomic(&tmp.join("config.resolved.toml"), resolved.as_bytes())?;
        write_atomic(&tmp.join("seeds.csv"), seeds_csv(&manifest).as_bytes())?;
        write_atomic(&tmp.join(rundir::CHECKSUMS), rundir::checksums_header())?;
        for (name, bytes) in extra {
            write_atomic(&tmp.join(name), bytes)?;
        }
        write_manifest(tmp, &mut manifest.clone())
    })?;
    manifest.seal();
    execute(&lock, manifest, &contexts, BTreeMap::new(), opts, replicate)
}

/// Episodes still to run in a run directory (for a progress bar): those of unfinished
/// replications, less the episodes their checkpoints hold.
pub fn pending_episodes(dir: &Path) -> Result<usize, LabError> {
    let m = read_manifest(dir)?;
    let mut n = 0;
    for e in &m.experiments {
        for r in 0..e.seeds as u32 {
            if rep_file(dir, &e.id, r).is_file() {
                continue;
            }
            let cp = checkpoint_dir(dir, &e.id, r).join("episodes.csv");
            let saved = if m.checkpoint == CheckpointMode::Episode && cp.is_file() {
                record::read_episodes_csv(&cp)?.len()
            } else {
                0
            };
            n += e.episodes.saturating_sub(saved);
        }
    }
    Ok(n)
}

/// A run directory opened for resuming: locked, every file checked, the finished
/// replications read. [`PendingRun::run`] continues it.
pub struct PendingRun {
    lock: RunLock,
    manifest: Manifest,
    contexts: Vec<Experiment>,
    done: BTreeMap<(usize, u32), Vec<EpisodeRecord>>,
    opts: RunOptions,
    pending: usize,
}

impl PendingRun {
    /// Episodes still to run.
    pub fn pending_episodes(&self) -> usize {
        self.pending
    }

    /// Runs what is missing and writes the reports; `progress` counts finished episodes.
    pub fn run(self, progress: Option<Arc<AtomicUsize>>) -> Result<RunOutput, LabError> {
        self.run_with(progress, &simulate)
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        self.lock.dir()
    }

    /// Stop on purpose after `episodes` more episodes (`None`: run to the end).
    pub fn stop_after(&mut self, episodes: Option<usize>) {
        self.opts.stop_after_episodes = episodes;
    }

    /// The experiments' presets, as the run recorded them.
    pub fn presets(&self) -> Vec<&Preset> {
        self.contexts.iter().map(|c| &c.preset).collect()
    }

    /// [`PendingRun::run`] with another world's replications.
    pub(crate) fn run_with(
        mut self,
        progress: Option<Arc<AtomicUsize>>,
        replicate: &Replicate,
    ) -> Result<RunOutput, LabError> {
        self.opts.progress = progress;
        execute(
            &self.lock,
            self.manifest,
            &self.contexts,
            self.done,
            &self.opts,
            replicate,
        )
    }
}

/// Continues an interrupted run in `dir` (see [`open_resume`]).
pub fn resume(
    dir: &Path,
    threads: usize,
    progress: Option<Arc<AtomicUsize>>,
) -> Result<RunOutput, LabError> {
    let opts = ResumeOptions {
        threads,
        ..ResumeOptions::default()
    };
    open_resume(dir, &opts)?.run(progress)
}

/// Opens `dir` to continue it: takes its lock, removes what killed writers left, checks
/// `run.json`, `config.resolved.toml`, the inputs and the build, and every replication
/// and checkpoint file. Nothing is run or changed (but `run.json`, to record accepted
/// changes) until [`PendingRun::run`].
pub fn open_resume(dir: &Path, ro: &ResumeOptions) -> Result<PendingRun, LabError> {
    check_threads(ro.threads)?;
    if !dir.join("run.json").is_file() {
        return Err(refuse(
            dir.join("run.json"),
            "cannot read run.json; is this a brids run directory?",
        ));
    }
    let lock = RunLock::acquire(dir)?;
    rundir::sweep_temporary_files(dir)?;
    let mut m = read_manifest(dir)?;
    let presets = read_presets(dir, &m)?;
    let current = inputs::collect(&presets, false)?;
    verify_inputs(dir, &mut m, &current, ro)?;
    let contexts = presets
        .iter()
        .map(Experiment::new)
        .collect::<Result<Vec<_>, _>>()?;
    let done = read_finished(dir, &m, &presets)?;
    let saved = check_checkpoints(dir, &m, &presets, &done)?;
    let pending = m
        .experiments
        .iter()
        .enumerate()
        .flat_map(|(i, e)| (0..e.seeds as u32).map(move |r| (i, r, e.episodes)))
        .filter(|(i, r, _)| !done.contains_key(&(*i, *r)))
        .map(|(i, r, n)| n - saved.get(&(i, r)).copied().unwrap_or(0))
        .sum();
    let opts = RunOptions {
        seeds: None,
        run_seed: m.run_seed,
        threads: ro.threads,
        checkpoint: m.checkpoint,
        stop_after_episodes: None,
        command: m.command.clone(),
        progress: None,
        comparisons: Some(m.comparisons.clone()),
        stop: ro.stop.clone(),
    };
    Ok(PendingRun {
        lock,
        manifest: m,
        contexts,
        done,
        opts,
        pending,
    })
}

/// Compares the inputs and the build with the run's record; refuses on a difference
/// unless told to accept it, and then records it.
fn verify_inputs(
    dir: &Path,
    m: &mut Manifest,
    current: &[InputRecord],
    ro: &ResumeOptions,
) -> Result<(), LabError> {
    let mut changes = inputs::changes(&m.inputs, current);
    let (version, commit) = m.build();
    if (version, commit) != (VERSION, GIT_COMMIT) {
        changes.push(format!(
            "the brids build: the run so far ran under {version} at commit {commit}, this is {VERSION} at commit {GIT_COMMIT}"
        ));
    }
    if changes.is_empty() {
        return Ok(());
    }
    if !ro.accept_changed_inputs {
        return Err(LabError::InputsChanged {
            dir: dir.to_path_buf(),
            changes,
        });
    }
    m.accepted_changes.push(AcceptedChange {
        command: ro.command.clone(),
        brids_version: VERSION.into(),
        git_commit: GIT_COMMIT.into(),
        changes,
    });
    // From now on the run expects the inputs as they are.
    m.inputs.retain(|r| !r.read_on_resume);
    m.inputs.extend(current.iter().cloned());
    write_manifest(dir, m)
}

fn expected<'a>(m: &'a Manifest, presets: &'a [Preset], i: usize, r: u32) -> Expected<'a> {
    let p = &presets[i];
    Expected {
        plan: ReplicationPlan {
            experiment: p.id(),
            replication: r,
            seed: seeds::replication_seed(m.run_seed, p.id(), r),
            beetle_of_episode: &p.beetle_of_episode,
        },
        learner: p.file.experiment.actor == Actor::Learner,
    }
}

/// `checksums.csv` of `dir`, empty when there is none (a run from before it existed).
fn checksums(dir: &Path) -> Result<BTreeMap<String, Checksum>, LabError> {
    if dir.join(rundir::CHECKSUMS).exists() {
        rundir::read_checksums(dir)
    } else {
        Ok(BTreeMap::new())
    }
}

/// Reads and checks every replication file present: its checksum in `checksums.csv`,
/// then its rows.
fn read_finished(
    dir: &Path,
    m: &Manifest,
    presets: &[Preset],
) -> Result<BTreeMap<(usize, u32), Vec<EpisodeRecord>>, LabError> {
    let sums = checksums(dir)?;
    let mut done = BTreeMap::new();
    for (i, e) in m.experiments.iter().enumerate() {
        for r in 0..e.seeds as u32 {
            if let Some(recs) = read_replication(dir, &sums, m, presets, i, r)? {
                done.insert((i, r), recs);
            }
        }
    }
    Ok(done)
}

/// The rows of replication `r` of experiment `i` when its file is there, checked against
/// its line in `checksums.csv` (`sums`) and against the replication; `None` when absent.
fn read_replication(
    dir: &Path,
    sums: &BTreeMap<String, Checksum>,
    m: &Manifest,
    presets: &[Preset],
    i: usize,
    r: u32,
) -> Result<Option<Vec<EpisodeRecord>>, LabError> {
    let id = &m.experiments[i].id;
    let path = rep_file(dir, id, r);
    if !path.exists() {
        return Ok(None);
    }
    let bytes = limits::read_regular(&path, MAX_FILE_BYTES)
        .map_err(|err| refuse(path.clone(), format!("cannot read it ({err})")))?;
    let again = "remove it to run that replication again";
    match sums.get(&rep_rel(id, r)) {
        None => {
            return Err(refuse(
                path,
                format!(
                    "it has no checksum in {}: brids did not write it in this run; {again}",
                    rundir::CHECKSUMS
                ),
            ));
        }
        Some(c) if *c != Checksum::of(&bytes) => {
            return Err(refuse(
                path,
                format!(
                    "it does not match its checksum in {}: it was changed after brids wrote it; {again}",
                    rundir::CHECKSUMS
                ),
            ));
        }
        Some(_) => {}
    }
    let recs = record::parse_episodes_csv(&bytes, &path)?;
    validate::check_records(&path, &recs, &expected(m, presets, i, r), true)?;
    Ok(Some(recs))
}

/// The checked rows of replication `r` of experiment `id` of the run in `dir` (loaded
/// with [`load_run`]), `None` while it is unfinished: what the viewer compares its
/// replay with.
pub fn replication_records(
    dir: &Path,
    m: &Manifest,
    presets: &[Preset],
    id: &str,
    r: u32,
) -> Result<Option<Vec<EpisodeRecord>>, LabError> {
    let Some(i) = m.experiments.iter().position(|e| e.id == id) else {
        return Ok(None);
    };
    if r as usize >= m.experiments[i].seeds {
        return Ok(None);
    }
    read_replication(dir, &checksums(dir)?, m, presets, i, r)
}

/// Checks the episode checkpoints of the unfinished replications (checkpoint mode
/// `episode`): their rows, and the learner state against its replication and rows.
/// Returns the episodes each holds.
fn check_checkpoints(
    dir: &Path,
    m: &Manifest,
    presets: &[Preset],
    done: &BTreeMap<(usize, u32), Vec<EpisodeRecord>>,
) -> Result<BTreeMap<(usize, u32), usize>, LabError> {
    let mut saved = BTreeMap::new();
    if m.checkpoint != CheckpointMode::Episode {
        return Ok(saved);
    }
    for (i, e) in m.experiments.iter().enumerate() {
        for r in (0..e.seeds as u32).filter(|r| !done.contains_key(&(i, *r))) {
            let cp = checkpoint_dir(dir, &e.id, r);
            let csv = cp.join("episodes.csv");
            if !csv.exists() {
                continue;
            }
            let exp = expected(m, presets, i, r);
            let recs = crate::checkpoint::load_records(&cp, &exp)?;
            if !exp.learner {
                saved.insert((i, r), recs.len());
                continue;
            }
            let state_path = cp.join("learner.json");
            if !state_path.exists() {
                continue; // the replication starts again, as glue.rs does
            }
            let bytes = crate::checkpoint::read_checked(
                &cp,
                crate::checkpoint::LEARNER_FILE,
                limits::MAX_LARGE_FILE_BYTES,
            )?;
            let text = String::from_utf8(bytes)
                .map_err(|_| refuse(state_path.clone(), "it is not UTF-8 text"))?;
            let p = &presets[i].learner;
            let state = brids_learn::LearnerState::from_json(&text, p, &state_path)
                .map_err(|err| refuse(state_path.clone(), err.to_string()))?;
            let seed = seeds::learner_seed(exp.plan.seed);
            validate::check_learner_state(&state_path, &state, p, seed, recs.len())?;
            saved.insert((i, r), state.episodes_completed() as usize);
        }
    }
    Ok(saved)
}

pub(crate) fn pool(threads: usize) -> Result<rayon::ThreadPool, LabError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| LabError::Usage(format!("cannot start {threads} threads: {e}")))
}

/// Runs the replications not in `done` and, when none is left, writes the reports.
fn execute(
    lock: &RunLock,
    mut manifest: Manifest,
    contexts: &[Experiment],
    mut done: BTreeMap<(usize, u32), Vec<EpisodeRecord>>,
    opts: &RunOptions,
    replicate: &Replicate,
) -> Result<RunOutput, LabError> {
    let dir = lock.dir();
    let started = Instant::now();
    let stop = opts.stop.clone().unwrap_or_default();
    let budget = stop.arm(opts.stop_after_episodes);
    let log = ChecksumLog::open(dir)?;
    let mut jobs = Vec::new();
    for (i, e) in manifest.experiments.iter().enumerate() {
        jobs.extend(
            (0..e.seeds as u32)
                .map(|r| (i, r))
                .filter(|j| !done.contains_key(j)),
        );
    }
    let run_job = |&(i, r): &(usize, u32)| -> Result<Vec<EpisodeRecord>, LabError> {
        let id = &manifest.experiments[i].id;
        let hooks = Hooks {
            checkpoint_dir: (opts.checkpoint == CheckpointMode::Episode)
                .then(|| checkpoint_dir(dir, id, r)),
            progress: opts.progress.as_deref(),
            budget: Some(budget),
        };
        let recs = replicate(&contexts[i], opts.run_seed, r, &hooks)?;
        let bytes = record::episodes_csv(&recs)?;
        // The checksum first: every replication file on disk has its line.
        log.record(&rep_rel(id, r), &bytes)?;
        write_atomic(&rep_file(dir, id, r), &bytes)?;
        if let Some(cp) = &hooks.checkpoint_dir {
            // The finished file supersedes the checkpoint; a leftover is harmless.
            let _ = std::fs::remove_dir_all(cp);
        }
        Ok(recs)
    };
    let threads = if opts.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.threads
    };
    let results: Vec<Result<Vec<EpisodeRecord>, LabError>> =
        pool(threads)?.install(|| jobs.par_iter().map(run_job).collect());
    let mut stopped = false;
    for (job, r) in jobs.iter().zip(results) {
        match r {
            Ok(v) => {
                done.insert(*job, v);
            }
            Err(LabError::Stopped { .. }) => stopped = true,
            Err(e) => return Err(e),
        }
    }
    if stopped && stop.requested() {
        return Err(LabError::Interrupted {
            dir: dir.to_path_buf(),
        });
    }
    if stopped {
        return Err(LabError::Stopped {
            episodes: opts.stop_after_episodes.unwrap_or(0),
        });
    }
    let _ = std::fs::remove_dir(dir.join("checkpoints"));
    let all: Vec<EpisodeRecord> = done.into_values().flatten().collect();
    let (out, episodes_hash, reports) = finalize(dir, &manifest, contexts, &all, started)?;
    manifest.status = RunStatus::Complete;
    manifest.episodes_csv_fnv1a64 = Some(episodes_hash);
    manifest.reports_fnv1a64 = reports;
    write_manifest(dir, &mut manifest)?;
    // The run's index.html and the replays it links to (docs/VIEWER.md).
    crate::viewer::index_html::write_index(dir)?;
    Ok(out)
}

fn finalize(
    dir: &Path,
    manifest: &Manifest,
    contexts: &[Experiment],
    all: &[EpisodeRecord],
    started: Instant,
) -> Result<(RunOutput, String, BTreeMap<String, String>), LabError> {
    let episodes = record::episodes_csv(all)?;
    write_atomic(&dir.join("episodes.csv"), &episodes)?;
    // Each report is written and its hash kept for run.json.
    let mut reports = BTreeMap::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), LabError> {
        write_atomic(&dir.join(name), bytes)?;
        reports.insert(name.to_string(), inputs::hex(fnv1a64(bytes)));
        Ok(())
    };
    put("seeds.csv", seeds_csv(manifest).as_bytes())?;
    let mut by_exp: BTreeMap<&str, Vec<&EpisodeRecord>> = BTreeMap::new();
    for r in all {
        by_exp.entry(r.experiment.as_str()).or_default().push(r);
    }
    let summaries: Vec<ExperimentSummary> = contexts
        .iter()
        .zip(&manifest.experiments)
        .map(|(c, e)| {
            let recs = by_exp.get(c.preset.id()).cloned().unwrap_or_default();
            // The overrides as recorded at the start (a resumed run reloads its presets
            // with them already applied).
            let meta = ExperimentMeta {
                overrides: e.overrides.clone(),
                ..c.meta()
            };
            summary::summarise(meta, &recs)
        })
        .collect();
    let comparisons: Vec<ExperimentComparison> = manifest
        .comparisons
        .iter()
        .filter_map(|c| {
            let (a, b) = (by_exp.get(c.a.as_str())?, by_exp.get(c.b.as_str())?);
            summary::compare_records(&c.a, a, &c.b, b, c.paired)
        })
        .collect();
    #[derive(Serialize)]
    struct SummaryFile<'a> {
        brids_version: &'a str,
        git_commit: &'a str,
        run_seed: u64,
        experiments: BTreeMap<&'a str, &'a ExperimentSummary>,
        order: Vec<&'a str>,
        comparisons: &'a [ExperimentComparison],
        /// Aborted live episodes (`aborted.csv`), absent when there were none.
        #[serde(skip_serializing_if = "<[_]>::is_empty")]
        aborted: &'a [crate::aborted::AbortRecord],
    }
    let aborted = crate::aborted::read(dir)?;
    put(
        "summary.json",
        &json_bytes(
            &dir.join("summary.json"),
            &SummaryFile {
                brids_version: VERSION,
                git_commit: GIT_COMMIT,
                run_seed: manifest.run_seed,
                experiments: summaries.iter().map(|s| (s.meta.id.as_str(), s)).collect(),
                order: summaries.iter().map(|s| s.meta.id.as_str()).collect(),
                comparisons: &comparisons,
                aborted: &aborted,
            },
        )?,
    )?;
    let mut figures: Vec<Figure> = Vec::new();
    // The paper's Figs. 11 and 12 for the experiments it has per-episode detail of.
    for s in &summaries {
        let id = s.meta.id.as_str();
        if let (Some(paper), Some(recs)) = (crate::paper::table1(id), by_exp.get(id)) {
            let first: Vec<EpisodeRecord> = recs
                .iter()
                .filter(|r| r.replication == 0)
                .map(|r| (*r).clone())
                .collect();
            figures.push(report::episode_figure(id, 0, &first, Some(paper)));
        }
    }
    figures.push(report::learning_curves_figure(&summaries));
    figures.push(report::table2_figure(&summaries));
    for f in &figures {
        put(&f.file, f.svg.as_bytes())?;
    }
    let header = ReportHeader {
        command: manifest.command.clone(),
        version: VERSION.into(),
        commit: GIT_COMMIT.into(),
        run_seed: manifest.run_seed,
        overrides: manifest.overrides.clone(),
    };
    let mut report = report::report_markdown(&header, &summaries, &comparisons, &figures);
    // Aborted live episodes (none in a simulated run): listed, never counted above.
    report += &crate::aborted::markdown(&aborted);
    put("report.md", report.as_bytes())?;
    let out = RunOutput {
        dir: dir.to_path_buf(),
        summaries,
        comparisons,
        wall_s: started.elapsed().as_secs_f64(),
    };
    Ok((out, inputs::hex(fnv1a64(&episodes)), reports))
}

/// The manifest and every episode of the finished run in `dir`: `run.json` checked,
/// `episodes.csv` checked against its hash there. An unfinished run is refused.
pub fn read_finished_episodes(dir: &Path) -> Result<(Manifest, Vec<EpisodeRecord>), LabError> {
    let m = read_manifest(dir)?;
    if m.status != RunStatus::Complete {
        return Err(LabError::RunDir {
            path: dir.to_path_buf(),
            message: "the run is not finished; `brids resume` it first".into(),
        });
    }
    let path = dir.join("episodes.csv");
    let want = m.episodes_csv_fnv1a64.as_deref().unwrap_or("none");
    let bytes = rundir::read_hashed(dir, "episodes.csv", want, limits::MAX_LARGE_FILE_BYTES)?;
    let records = record::parse_episodes_csv(&bytes, &path)?;
    Ok((m, records))
}

/// Compares two finished runs (see `brids compare --help`).
pub fn compare_dirs(
    a: &Path,
    b: &Path,
    a_id: Option<&str>,
    b_id: Option<&str>,
) -> Result<Vec<ExperimentComparison>, LabError> {
    let load = |dir: &Path| -> Result<(u64, BTreeMap<String, Vec<EpisodeRecord>>), LabError> {
        let (m, records) = read_finished_episodes(dir)?;
        let mut map: BTreeMap<String, Vec<EpisodeRecord>> = BTreeMap::new();
        for r in records {
            map.entry(r.experiment.clone()).or_default().push(r);
        }
        Ok((m.run_seed, map))
    };
    let (seed_a, ra) = load(a)?;
    let (seed_b, rb) = load(b)?;
    // One run seed: replication r faced the same beetles in both runs.
    let same_beetles = seed_a == seed_b;
    let pairs: Vec<(String, String)> = match (a_id, b_id) {
        (Some(x), Some(y)) => vec![(x.to_string(), y.to_string())],
        (Some(x), None) | (None, Some(x)) => vec![(x.to_string(), x.to_string())],
        (None, None) if ra.len() == 1 && rb.len() == 1 => vec![(
            ra.keys().next().cloned().unwrap_or_default(),
            rb.keys().next().cloned().unwrap_or_default(),
        )],
        (None, None) => ra
            .keys()
            .filter(|k| rb.contains_key(*k))
            .map(|k| (k.clone(), k.clone()))
            .collect(),
    };
    if pairs.is_empty() {
        return Err(LabError::Usage(
            "the runs share no experiment id; name them with --a and --b".into(),
        ));
    }
    pairs
        .iter()
        .map(|(x, y)| {
            fn get<'m>(
                m: &'m BTreeMap<String, Vec<EpisodeRecord>>,
                id: &str,
                dir: &Path,
            ) -> Result<&'m Vec<EpisodeRecord>, LabError> {
                m.get(id).ok_or_else(|| LabError::RunDir {
                    path: dir.to_path_buf(),
                    message: format!(
                        "no experiment `{id}` (has: {})",
                        m.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                })
            }
            let va: Vec<&EpisodeRecord> = get(&ra, x, a)?.iter().collect();
            let vb: Vec<&EpisodeRecord> = get(&rb, y, b)?.iter().collect();
            // Two runs: each side named by its run too (`B (runs/B-avg) vs B (runs/B)`).
            let (na, nb) = if a == b {
                (x.clone(), y.clone())
            } else {
                (
                    format!("{x} ({})", a.display()),
                    format!("{y} ({})", b.display()),
                )
            };
            summary::compare_records(&na, &va, &nb, &vb, same_beetles)
                .ok_or_else(|| LabError::Usage(format!("experiments {x} and {y} have no episodes")))
        })
        .collect()
}

/// Runs episodes 1..`episode` of replication 0 of `preset` under `run_seed` and writes
/// the trajectory of the last one to `trace` (CSV).
pub fn episode_trace(
    preset: &Preset,
    run_seed: u64,
    episode: usize,
    trace: &Path,
) -> Result<EpisodeRecord, LabError> {
    let rec = crate::viewer::record_episode(preset, run_seed, 0, episode)?;
    crate::viewer::trace::write_trace_csv(trace, &rec.trajectory)?;
    Ok(rec.record)
}

/// A finished run's files as brids wrote them, each checked against its hash in
/// `run.json`: what `brids open` rebuilds `index.html` from.
#[derive(Debug)]
pub struct FinishedRun {
    /// `run.json`, checked.
    pub manifest: Manifest,
    /// The experiments, from `config.resolved.toml` (checked).
    pub presets: Vec<Preset>,
    /// `episodes.csv`, parsed.
    pub records: Vec<EpisodeRecord>,
    /// Every report `run.json` lists, by file name, as bytes.
    pub reports: BTreeMap<String, Vec<u8>>,
}

/// Loads the finished run in `dir`: `run.json` (its own checksum, complete), the presets,
/// `episodes.csv` and every report against their hashes in `run.json`. A run written by a
/// brids that recorded no report hashes is refused (`resume` writes them again).
pub fn load_finished(dir: &Path) -> Result<FinishedRun, LabError> {
    let (manifest, presets) = load_run(dir)?;
    let path = dir.join("run.json");
    let again = format!("`brids resume {}` writes its reports again", dir.display());
    if manifest.status != RunStatus::Complete {
        return Err(refuse(
            path,
            format!("the run is not finished (status running); {again}"),
        ));
    }
    let (Some(want), false) = (
        &manifest.episodes_csv_fnv1a64,
        manifest.reports_fnv1a64.is_empty(),
    ) else {
        return Err(refuse(
            path,
            format!(
                "it records no hashes of episodes.csv and the reports (an older brids wrote it), so they cannot be checked; {again}"
            ),
        ));
    };
    let bytes = rundir::read_hashed(dir, "episodes.csv", want, limits::MAX_LARGE_FILE_BYTES)?;
    let records = record::parse_episodes_csv(&bytes, &dir.join("episodes.csv"))?;
    let mut reports = BTreeMap::new();
    for (name, want) in &manifest.reports_fnv1a64 {
        if name.contains(['/', '\\']) || name.starts_with('.') {
            return Err(refuse(
                path,
                format!("report name `{name}` is not a file name"),
            ));
        }
        let bytes = rundir::read_hashed(dir, name, want, MAX_FILE_BYTES)?;
        reports.insert(name.clone(), bytes);
    }
    Ok(FinishedRun {
        manifest,
        presets,
        records,
        reports,
    })
}

/// The manifest and presets of the run directory `dir` (as `resume` reads them).
pub fn load_run(dir: &Path) -> Result<(Manifest, Vec<Preset>), LabError> {
    let m = read_manifest(dir)?;
    let presets = read_presets(dir, &m)?;
    Ok((m, presets))
}
