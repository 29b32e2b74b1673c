//! Runs: experiments × replications in parallel, written to a run directory that can be
//! resumed.
//!
//! # The run directory
//!
//! ```text
//! run.json                    manifest: version, commit, command, run seed, seeds, ids, status
//! config.resolved.toml        every preset of the run, all defaults written out, keyed by id
//! seeds.csv                   experiment, replication, seed, beetle_seed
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
use crate::glue::{Experiment, Hooks};
use crate::preset::{Preset, PresetFile};
use crate::record::{self, EpisodeRecord, write_atomic};
use crate::report::{self, Figure, ReportHeader};
use crate::seeds;
use crate::summary::{self, ExperimentComparison, ExperimentSummary};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicIsize, AtomicUsize};
use std::time::Instant;

/// The brids version recorded in runs.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The git commit this library was built from (`unknown` outside a git checkout).
pub const GIT_COMMIT: &str = env!("BRIDS_GIT_COMMIT");
/// Format version of `run.json`.
pub const RUN_FORMAT: u32 = 1;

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
        }
    }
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
    /// `running` until every replication is saved and the reports are written, then
    /// `complete`.
    pub status: String,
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
pub const COMPARISONS: [(&str, &str); 2] = [("A", "B"), ("III", "II")];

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

fn rep_file(dir: &Path, id: &str, r: u32) -> PathBuf {
    dir.join("replications")
        .join(id)
        .join(format!("r{r:05}.csv"))
}

/// The checkpoint directory of an unfinished replication.
pub fn checkpoint_dir(dir: &Path, id: &str, r: u32) -> PathBuf {
    dir.join("checkpoints").join(id).join(format!("r{r:05}"))
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), LabError> {
    let text = serde_json::to_string_pretty(v).map_err(|e| LabError::Record {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, format!("{text}\n").as_bytes())
}

fn read_manifest(dir: &Path) -> Result<Manifest, LabError> {
    let path = dir.join("run.json");
    let text = std::fs::read_to_string(&path).map_err(|e| LabError::RunDir {
        path: path.clone(),
        message: format!("cannot read run.json ({e}); is this a brids run directory?"),
    })?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| LabError::RunDir {
        path: path.clone(),
        message: e.to_string(),
    })?;
    if m.format != RUN_FORMAT {
        return Err(LabError::RunDir {
            path,
            message: format!("format {} is not the supported {RUN_FORMAT}", m.format),
        });
    }
    Ok(m)
}

/// Loads the presets of a run directory from `config.resolved.toml`.
fn read_presets(dir: &Path, m: &Manifest) -> Result<Vec<Preset>, LabError> {
    let path = dir.join("config.resolved.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| LabError::io(&path, e))?;
    let mut table: toml::Table = text.parse().map_err(|e| LabError::PresetParse {
        path: path.clone(),
        message: format!("{e}"),
    })?;
    m.experiments
        .iter()
        .map(|e| {
            let v = table.remove(&e.id).ok_or_else(|| LabError::RunDir {
                path: path.clone(),
                message: format!("no section for experiment `{}`", e.id),
            })?;
            let file = PresetFile::deserialize(v).map_err(|err| LabError::PresetParse {
                path: path.join(&e.id),
                message: err.to_string(),
            })?;
            let text = toml::to_string(&file).expect("a preset always serializes");
            // Paths are already absolute; the root only matters for relative ones.
            crate::preset::load_str(&text, &path.join(&e.id), &[], dir)
        })
        .collect()
}

/// Runs `presets` into a new run directory `out`.
pub fn run(presets: &[Preset], out: &Path, opts: &RunOptions) -> Result<RunOutput, LabError> {
    let mut ids: Vec<&str> = presets.iter().map(Preset::id).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(LabError::Usage(format!(
            "experiment id `{}` appears twice in one run",
            w[0]
        )));
    }
    if let Some(0) = opts.seeds {
        return Err(LabError::Usage("--seeds must be at least 1".into()));
    }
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
    std::fs::create_dir_all(out).map_err(|e| LabError::io(out, e))?;
    let manifest = Manifest {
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
            })
            .collect(),
        status: "running".into(),
    };
    let mut resolved = String::from(
        "# Every preset of this run with every default written out and overrides applied.\n\
         # Each top-level table is one experiment's preset (see docs/EXPERIMENTS.md).\n\n",
    );
    let mut table = toml::Table::new();
    for (p, e) in presets.iter().zip(&manifest.experiments) {
        // The seeds actually run, so that the file alone describes the run.
        let mut file = p.file.clone();
        file.experiment.seeds = e.seeds;
        table.insert(
            p.id().to_string(),
            toml::Value::try_from(&file).expect("a preset always serializes"),
        );
    }
    resolved.push_str(&toml::to_string(&table).expect("a table always serializes"));
    write_atomic(&out.join("config.resolved.toml"), resolved.as_bytes())?;
    let mut seeds_csv = String::from("experiment,replication,seed,beetle_seed\n");
    for e in &manifest.experiments {
        for r in 0..e.seeds as u32 {
            seeds_csv.push_str(&format!(
                "{},{r},{},{}\n",
                e.id,
                seeds::replication_seed(opts.run_seed, &e.id, r),
                seeds::beetle_seed(opts.run_seed, r)
            ));
        }
    }
    write_atomic(&out.join("seeds.csv"), seeds_csv.as_bytes())?;
    write_json(&out.join("run.json"), &manifest)?;
    execute(out, manifest, presets, opts)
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
            let saved = if cp.is_file() {
                record::read_episodes_csv(&cp)?.len()
            } else {
                0
            };
            n += e.episodes.saturating_sub(saved);
        }
    }
    Ok(n)
}

/// Continues an interrupted run in `dir`.
pub fn resume(
    dir: &Path,
    threads: usize,
    progress: Option<Arc<AtomicUsize>>,
) -> Result<RunOutput, LabError> {
    let m = read_manifest(dir)?;
    let presets = read_presets(dir, &m)?;
    let opts = RunOptions {
        seeds: None,
        run_seed: m.run_seed,
        threads,
        checkpoint: m.checkpoint,
        stop_after_episodes: None,
        command: m.command.clone(),
        progress,
    };
    execute(dir, m, &presets, &opts)
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, LabError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| LabError::Usage(format!("cannot start {threads} threads: {e}")))
}

fn execute(
    dir: &Path,
    mut manifest: Manifest,
    presets: &[Preset],
    opts: &RunOptions,
) -> Result<RunOutput, LabError> {
    let started = Instant::now();
    let contexts = presets
        .iter()
        .map(Experiment::new)
        .collect::<Result<Vec<_>, _>>()?;
    let budget = opts
        .stop_after_episodes
        .map(|n| AtomicIsize::new(n as isize));
    let mut jobs = Vec::new();
    for (i, e) in manifest.experiments.iter().enumerate() {
        for r in 0..e.seeds as u32 {
            jobs.push((i, r));
        }
    }
    let run_job = |&(i, r): &(usize, u32)| -> Result<Vec<EpisodeRecord>, LabError> {
        let id = &manifest.experiments[i].id;
        let done = rep_file(dir, id, r);
        if done.is_file() {
            return record::read_episodes_csv(&done);
        }
        let hooks = Hooks {
            checkpoint_dir: (opts.checkpoint == CheckpointMode::Episode)
                .then(|| checkpoint_dir(dir, id, r)),
            progress: opts.progress.as_deref(),
            budget: budget.as_ref(),
        };
        let recs = contexts[i].run_replication(opts.run_seed, r, &hooks)?;
        write_atomic(&done, &record::episodes_csv(&recs)?)?;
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
    let mut all = Vec::new();
    let mut stopped = None;
    for r in results {
        match r {
            Ok(v) => all.extend(v),
            Err(LabError::Stopped { .. }) => stopped = Some(()),
            Err(e) => return Err(e),
        }
    }
    if stopped.is_some() {
        return Err(LabError::Stopped {
            episodes: opts.stop_after_episodes.unwrap_or(0),
        });
    }
    let _ = std::fs::remove_dir(dir.join("checkpoints"));
    let out = finalize(dir, &manifest, &contexts, &all, started)?;
    manifest.status = "complete".into();
    write_json(&dir.join("run.json"), &manifest)?;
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
) -> Result<RunOutput, LabError> {
    write_atomic(&dir.join("episodes.csv"), &record::episodes_csv(all)?)?;
    let mut by_exp: BTreeMap<&str, Vec<&EpisodeRecord>> = BTreeMap::new();
    for r in all {
        by_exp.entry(r.experiment.as_str()).or_default().push(r);
    }
    let summaries: Vec<ExperimentSummary> = contexts
        .iter()
        .map(|c| {
            let recs = by_exp.get(c.preset.id()).cloned().unwrap_or_default();
            summary::summarise(c.meta(), &recs)
        })
        .collect();
    let comparisons: Vec<ExperimentComparison> = COMPARISONS
        .iter()
        .filter_map(|(a, b)| summary::compare_records(a, by_exp.get(a)?, b, by_exp.get(b)?, true))
        .collect();
    #[derive(Serialize)]
    struct SummaryFile<'a> {
        brids_version: &'a str,
        git_commit: &'a str,
        run_seed: u64,
        experiments: BTreeMap<&'a str, &'a ExperimentSummary>,
        order: Vec<&'a str>,
        comparisons: &'a [ExperimentComparison],
    }
    write_json(
        &dir.join("summary.json"),
        &SummaryFile {
            brids_version: VERSION,
            git_commit: GIT_COMMIT,
            run_seed: manifest.run_seed,
            experiments: summaries.iter().map(|s| (s.meta.id.as_str(), s)).collect(),
            order: summaries.iter().map(|s| s.meta.id.as_str()).collect(),
            comparisons: &comparisons,
        },
    )?;
    let mut figures: Vec<Figure> = Vec::new();
    for id in ["A", "B"] {
        if let Some(recs) = by_exp.get(id) {
            let first: Vec<EpisodeRecord> = recs
                .iter()
                .filter(|r| r.replication == 0)
                .map(|r| (*r).clone())
                .collect();
            let paper = if id == "A" {
                &crate::paper::TABLE1_A
            } else {
                &crate::paper::TABLE1_B
            };
            figures.push(report::episode_figure(id, 0, &first, Some(paper)));
        }
    }
    figures.push(report::learning_curves_figure(&summaries));
    figures.push(report::table2_figure(&summaries));
    for f in &figures {
        write_atomic(&dir.join(&f.file), f.svg.as_bytes())?;
    }
    let header = ReportHeader {
        command: manifest.command.clone(),
        version: VERSION.into(),
        commit: GIT_COMMIT.into(),
        run_seed: manifest.run_seed,
        overrides: manifest.overrides.clone(),
    };
    write_atomic(
        &dir.join("report.md"),
        report::report_markdown(&header, &summaries, &comparisons, &figures).as_bytes(),
    )?;
    Ok(RunOutput {
        dir: dir.to_path_buf(),
        summaries,
        comparisons,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Compares two finished runs (see `brids compare --help`).
pub fn compare_dirs(
    a: &Path,
    b: &Path,
    a_id: Option<&str>,
    b_id: Option<&str>,
) -> Result<Vec<ExperimentComparison>, LabError> {
    let load = |dir: &Path| -> Result<(u64, BTreeMap<String, Vec<EpisodeRecord>>), LabError> {
        let m = read_manifest(dir)?;
        if m.status != "complete" {
            return Err(LabError::RunDir {
                path: dir.to_path_buf(),
                message: "the run is not finished; `brids resume` it first".into(),
            });
        }
        let mut map: BTreeMap<String, Vec<EpisodeRecord>> = BTreeMap::new();
        for r in record::read_episodes_csv(&dir.join("episodes.csv"))? {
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
            summary::compare_records(x, &va, y, &vb, same_beetles)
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

/// The manifest and presets of the run directory `dir` (as `resume` reads them).
pub fn load_run(dir: &Path) -> Result<(Manifest, Vec<Preset>), LabError> {
    let m = read_manifest(dir)?;
    let presets = read_presets(dir, &m)?;
    Ok((m, presets))
}
