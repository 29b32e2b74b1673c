//! Many simulations in memory: a list of jobs (a preset with `--set`-style overrides, a
//! run seed, the replications to run) across all cores, per-episode records back,
//! without a run directory. For callers that run thousands of simulated experiments
//! (the model fit, sweeps, benchmarks).
//!
//! Each replication is [`Experiment::replicate`], a pure function of (preset, run seed,
//! replication), so the records are the same for any thread count and identical to those
//! a run directory of the same preset, seed and replications holds.
//!
//! ```no_run
//! use brids_lab::batch::{self, BatchJob};
//! use brids_lab::preset;
//!
//! let root = preset::repo_root();
//! let jobs = vec![
//!     BatchJob::load("B", &["experiment.episodes=10"], 1, 0..20, &root).unwrap(),
//!     BatchJob::load("operator", &[], 1, 0..20, &root).unwrap(),
//! ];
//! for out in batch::run(&jobs, 0).unwrap() {
//!     let ok = out.records.iter().filter(|r| r.success()).count();
//!     println!("job {}: {ok} of {} episodes succeeded", out.job, out.records.len());
//! }
//! ```

use crate::LabError;
use crate::experiment::Experiment;
use crate::limits;
use crate::overrides::Override;
use crate::preset::{self, Preset};
use crate::record::EpisodeRecord;
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One job: a loaded preset (overrides applied), a run seed and the replications to run.
#[derive(Debug, Clone)]
pub struct BatchJob {
    /// The preset, with its overrides applied and validated.
    pub preset: Preset,
    /// The run seed (as `brids run --seed`): replication r's seeds derive from it, the
    /// experiment id and r (docs/EXPERIMENTS.md "Seeds").
    pub run_seed: u64,
    /// Replication indices to run (as `0..seeds` for `brids run --seeds`).
    pub replications: Range<u32>,
}

impl BatchJob {
    /// A job for preset `name_or_file` (a shipped name such as `B`, or a file) with
    /// `overrides` (`KEY=VALUE`, as `--set` takes them), found and resolved against
    /// `root` (see [`preset::repo_root`]).
    pub fn load(
        name_or_file: &str,
        overrides: &[&str],
        run_seed: u64,
        replications: Range<u32>,
        root: &Path,
    ) -> Result<Self, LabError> {
        let overrides = overrides
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        let path = preset::find_preset(name_or_file, root)?;
        Ok(BatchJob {
            preset: preset::load(&path, &overrides, root)?,
            run_seed,
            replications,
        })
    }
}

/// What one job gave.
#[derive(Debug, Clone, PartialEq)]
pub struct JobOutput {
    /// The job's index in the list passed to [`run`].
    pub job: usize,
    /// Every episode of every replication, by replication then episode (the order of
    /// `episodes.csv`).
    pub records: Vec<EpisodeRecord>,
}

/// Options of [`run_with`].
#[derive(Debug, Default)]
pub struct BatchOptions<'a> {
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Incremented after every finished replication (for a progress bar).
    pub progress: Option<&'a AtomicUsize>,
}

/// Runs every job's replications on `threads` threads (0: one per core) and returns one
/// [`JobOutput`] per job, in job order. The first error (in job, then replication order)
/// is returned instead.
pub fn run(jobs: &[BatchJob], threads: usize) -> Result<Vec<JobOutput>, LabError> {
    run_with(
        jobs,
        &BatchOptions {
            threads,
            progress: None,
        },
    )
}

/// [`run`] with options.
pub fn run_with(jobs: &[BatchJob], opts: &BatchOptions) -> Result<Vec<JobOutput>, LabError> {
    limits::check("threads", opts.threads as u64, limits::MAX_THREADS as u64)
        .map_err(LabError::Usage)?;
    let threads = match opts.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| LabError::Usage(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| {
        // The experiments load their files (fuzzy systems, arena) once per job.
        let experiments = jobs
            .par_iter()
            .map(|j| Experiment::new(&j.preset))
            .collect::<Result<Vec<_>, _>>()?;
        let tasks: Vec<(usize, u32)> = jobs
            .iter()
            .enumerate()
            .flat_map(|(i, j)| j.replications.clone().map(move |r| (i, r)))
            .collect();
        // `collect` keeps the tasks' order whatever thread ran each.
        let reps = tasks
            .par_iter()
            .map(|&(i, r)| {
                let recs = experiments[i].replicate(jobs[i].run_seed, r);
                if let Some(p) = opts.progress {
                    p.fetch_add(1, Ordering::Relaxed);
                }
                recs
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut out: Vec<JobOutput> = (0..jobs.len())
            .map(|job| JobOutput {
                job,
                records: Vec::new(),
            })
            .collect();
        for (&(i, _), recs) in tasks.iter().zip(reps) {
            out[i].records.extend(recs);
        }
        Ok(out)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jobs() -> Vec<BatchJob> {
        let root = preset::repo_root();
        vec![
            BatchJob::load("B", &["experiment.episodes=4"], 3, 0..5, &root).unwrap(),
            BatchJob::load("operator", &["experiment.episodes=6"], 9, 2..4, &root).unwrap(),
            BatchJob::load("random", &["experiment.episodes=3"], 3, 0..0, &root).unwrap(),
        ]
    }

    #[test]
    fn records_are_the_same_for_any_thread_count_and_equal_to_replicate() {
        let jobs = jobs();
        let progress = AtomicUsize::new(0);
        let one = run_with(
            &jobs,
            &BatchOptions {
                threads: 1,
                progress: Some(&progress),
            },
        )
        .unwrap();
        // 5 + 2 + 0 replications.
        assert_eq!(progress.load(Ordering::Relaxed), 7);
        for threads in [2, 3, 0] {
            assert_eq!(run(&jobs, threads).unwrap(), one, "{threads} threads");
        }
        assert_eq!(one.len(), 3);
        assert_eq!(one[0].records.len(), 5 * 4);
        assert_eq!(one[1].records.len(), 2 * 6);
        assert!(one[2].records.is_empty());
        // In replication, then episode order, each one what `replicate` gives.
        let b = Experiment::new(&jobs[0].preset).unwrap();
        let direct: Vec<EpisodeRecord> = (0..5).flat_map(|r| b.replicate(3, r).unwrap()).collect();
        assert_eq!(one[0].records, direct);
        let op = &one[1].records;
        assert_eq!((op[0].replication, op[0].episode), (2, 1));
        assert_eq!((op[11].replication, op[11].episode), (3, 6));
        assert!(op.iter().all(|r| r.experiment == "operator"));
    }

    #[test]
    fn bad_jobs_are_refused_with_what_is_wrong() {
        let root = preset::repo_root();
        let e = BatchJob::load("B", &["experiment.episodes"], 1, 0..1, &root).unwrap_err();
        assert!(e.to_string().contains("KEY=VALUE"), "{e}");
        let e = BatchJob::load("no_such_preset", &[], 1, 0..1, &root).unwrap_err();
        assert!(e.to_string().contains("no_such_preset"), "{e}");
        let e = BatchJob::load("B", &["experiment.episodes=0"], 1, 0..1, &root).unwrap_err();
        assert!(e.to_string().contains("episodes"), "{e}");
        let e = run(&jobs(), limits::MAX_THREADS + 1).unwrap_err();
        assert!(e.to_string().contains("threads"), "{e}");
    }
}
