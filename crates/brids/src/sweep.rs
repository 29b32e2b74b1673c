//! `brids sweep`: plan, run, status, missing, merge, submit (docs/SWEEPS.md).

use crate::{lab, usage};
use brids_lab::sweep::{self, shard, slurm};
use clap::Subcommand;
use std::path::{Path, PathBuf};

/// The `brids sweep` commands.
#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Plan a sweep: every configuration with its stable id and seeds, split into shards.
    Plan {
        /// The sweep file (TOML; docs/SWEEPS.md).
        sweep_file: PathBuf,
        /// The sweep directory to create.
        #[arg(long)]
        out: PathBuf,
        /// Shards (units of scheduling; aim for shards of minutes), 1..=1000000 and at
        /// most the sweep's runs.
        #[arg(long, default_value_t = 1, value_parser = crate::bounds::in_range::<1, { brids_lab::limits::MAX_SHARDS }>)]
        shards: usize,
        /// A `[beetle]` file (as `brids model fit` writes) fixed in every configuration,
        /// before the sweep file's `set`; paths the sweep varies keep their values.
        #[arg(long, value_name = "FILE")]
        beetle: Option<PathBuf>,
    },
    /// Run one shard (`--shard i/N`, or `--shard env` in a Slurm or Kubernetes array
    /// task), or every shard still to run, in parallel here.
    Run {
        /// The sweep directory.
        dir: PathBuf,
        /// `i/N` (N must be the plan's shard count) or `env` (SLURM_ARRAY_TASK_ID, else
        /// JOB_COMPLETION_INDEX).
        #[arg(long)]
        shard: Option<String>,
        /// Added to the index `--shard env` reads (arrays split above MaxArraySize),
        /// 0..=1000000; the sum must be a shard of the plan.
        #[arg(long, default_value_t = 0, value_parser = crate::bounds::in_range::<0, { brids_lab::limits::MAX_SHARDS }>)]
        shard_offset: usize,
        /// Worker threads, 0..=1024 (0: one per core); default SLURM_CPUS_PER_TASK, else one
        /// per core.
        #[arg(long, value_parser = crate::bounds::in_range::<0, { brids_lab::limits::MAX_THREADS }>)]
        threads: Option<usize>,
        /// Run shards that are already done again.
        #[arg(long)]
        force: bool,
        /// Testing aid: abort (as if killed) after this many runs.
        #[arg(long, hide = true)]
        abort_after_runs: Option<usize>,
    },
    /// Done, failed and missing shards, as Slurm array lists (`3,11-14`).
    Status {
        /// The sweep directory.
        dir: PathBuf,
    },
    /// The shards still to run (failed or missing), as a Slurm array list; exits 0.
    Missing {
        /// The sweep directory.
        dir: PathBuf,
    },
    /// Merge every shard into sweep.csv, sweep.json, report.md and sweep.svg.
    Merge {
        /// The sweep directory.
        dir: PathBuf,
    },
    /// Write sbatch scripts (job arrays over the shards still to run) and submit them.
    Submit {
        /// The sweep directory (on a filesystem the compute nodes share).
        dir: PathBuf,
        /// Submit to Slurm (the only scheduler supported).
        #[arg(long, required = true)]
        slurm: bool,
        #[command(flatten)]
        cluster: crate::cluster::SlurmFlags,
        /// Print the scripts; submit nothing.
        #[arg(long)]
        dry_run: bool,
    },
}

/// Runs a `brids sweep` command.
pub fn run(cmd: SweepCommand) -> anyhow::Result<()> {
    match cmd {
        SweepCommand::Plan {
            sweep_file,
            out,
            shards,
            beetle,
        } => plan(&sweep_file, &out, shards, beetle.as_deref()),
        SweepCommand::Run {
            dir,
            shard,
            shard_offset,
            threads,
            force,
            abort_after_runs,
        } => {
            let abort = shard::AbortAfter::new(abort_after_runs);
            let shard = shard.as_deref();
            run_shards(
                &dir,
                shard,
                shard_offset,
                crate::cluster::threads_of(threads),
                force,
                &abort,
            )
        }
        SweepCommand::Status { dir } => {
            let plan = sweep::plan::read(&dir).map_err(lab)?;
            let (states, damaged) = shard::states(&dir, &plan).map_err(lab)?;
            for (k, v) in states {
                println!("{k:8}{:6}  {}", v.len(), shard::array_list(&v));
            }
            report_damaged(&dir, &damaged);
            Ok(())
        }
        SweepCommand::Missing { dir } => {
            println!("{}", shard::array_list(&todo_shards(&dir)?));
            Ok(())
        }
        SweepCommand::Merge { dir } => {
            let res = sweep::merge::merge(&dir).map_err(lab)?;
            print!("{}", sweep::merge::report(&res));
            println!(
                "\nwrote sweep.csv, sweep.json, report.md (and sweep.svg) in {}",
                dir.display()
            );
            Ok(())
        }
        SweepCommand::Submit {
            dir,
            slurm: _,
            cluster,
            dry_run,
        } => {
            let o = cluster.options();
            submit(&dir, &o, dry_run)
        }
    }
}

fn plan(sweep_file: &Path, out: &Path, shards: usize, beetle: Option<&Path>) -> anyhow::Result<()> {
    let sweep_file = crate::configs::find(brids_env::shipped::Kind::Sweep, sweep_file)?;
    let beetle = crate::beetle_overrides(beetle)?;
    let p = sweep::plan_into_with(&sweep_file, out, shards, &beetle).map_err(lab)?;
    println!(
        "{} configurations × {} presets × {} seeds = {} runs in {} shards; plan {}",
        p.configurations.len(),
        p.presets.len(),
        p.seeds,
        p.run_count(),
        p.shards,
        p.plan_hash
    );
    println!("sweep directory: {}", out.display());
    Ok(())
}

/// Says on stderr which shard files are damaged and why (they count as not done).
fn report_damaged(dir: &Path, damaged: &[(usize, String)]) {
    for (i, why) in damaged {
        eprintln!(
            "shard {i} is damaged ({}: {why}); it counts as not done and runs again",
            shard::shard_path(dir, *i).display()
        );
    }
}

/// Damaged, failed and missing shards, sorted.
fn todo_shards(dir: &Path) -> anyhow::Result<Vec<usize>> {
    let plan = sweep::plan::read(dir).map_err(lab)?;
    let (mut s, damaged) = shard::states(dir, &plan).map_err(lab)?;
    report_damaged(dir, &damaged);
    let mut v = s.remove("failed").unwrap_or_default();
    v.extend(s.remove("missing").unwrap_or_default());
    v.extend(s.remove("damaged").unwrap_or_default());
    v.sort_unstable();
    Ok(v)
}

/// The shard `--shard` names: `i/N` or `env`.
fn shard_index(spec: &str, offset: usize, shards: usize) -> anyhow::Result<usize> {
    if spec == "env" {
        let (var, value) = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
            .iter()
            .find_map(|v| std::env::var(v).ok().map(|x| (*v, x)))
            .ok_or_else(|| {
                usage(
                    "--shard env: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set"
                        .into(),
                )
            })?;
        let i: usize = value
            .trim()
            .parse()
            .map_err(|_| usage(format!("--shard env: {var}=`{value}` is not an index")))?;
        return i.checked_add(offset).filter(|s| *s < shards).ok_or_else(|| {
            usage(format!(
                "--shard env: {var}={i} plus --shard-offset {offset} is not a shard of the plan (0..{shards})"
            ))
        });
    }
    let (i, n) = spec
        .split_once('/')
        .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)))
        .ok_or_else(|| usage(format!("--shard `{spec}`: write i/N (e.g. 3/8) or env")))?;
    if n != shards {
        return Err(usage(format!(
            "--shard {spec}: the plan has {shards} shards, not {n}"
        )));
    }
    Ok(i)
}

fn run_shards(
    dir: &Path,
    shard: Option<&str>,
    offset: usize,
    threads: usize,
    force: bool,
    abort: &shard::AbortAfter,
) -> anyhow::Result<()> {
    let plan = sweep::plan::read(dir).map_err(lab)?;
    let one = match shard {
        Some(s) => Some(vec![shard_index(s, offset, plan.shards)?]),
        None => None,
    };
    let s = shard::run(dir, one.as_deref(), threads, force, abort).map_err(lab)?;
    report_damaged(dir, &s.damaged);
    println!(
        "ran {} shards ({}), skipped {} done ({})",
        s.ran.len(),
        shard::array_list(&s.ran),
        s.skipped.len(),
        shard::array_list(&s.skipped)
    );
    if s.failed.is_empty() {
        return Ok(());
    }
    for (i, e) in &s.failed {
        eprintln!("shard {i} failed: {e}");
    }
    let failed: Vec<usize> = s.failed.iter().map(|(i, _)| *i).collect();
    anyhow::bail!("shards {} failed", shard::array_list(&failed))
}

fn submit(dir: &Path, o: &slurm::SlurmOptions, dry_run: bool) -> anyhow::Result<()> {
    let plan = sweep::plan::read(dir).map_err(lab)?;
    let todo = todo_shards(dir)?;
    if todo.is_empty() {
        println!("every shard is done: nothing to submit");
        return Ok(());
    }
    let dir = std::path::absolute(dir)?;
    let exe = std::env::current_exe()?;
    let scripts = slurm::scripts(&dir, &exe, &plan.plan_hash, &todo, o);
    std::fs::create_dir_all(dir.join("slurm"))?;
    for (k, s) in scripts.iter().enumerate() {
        let path = dir.join("slurm").join(format!("submit-{k}.sbatch"));
        brids_lab::record::write_atomic(&path, s.text.as_bytes()).map_err(lab)?;
        if dry_run {
            println!("# {}\n{}", path.display(), s.text);
            continue;
        }
        let id = crate::cluster::sbatch(&path)?;
        println!(
            "submitted job {id} (shards {})",
            shard::array_list(&s.shards)
        );
    }
    Ok(())
}
