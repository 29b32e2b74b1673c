//! What `brids sweep submit` and `brids model fit --slurm` both ask of Slurm: the
//! cluster options, the cluster's `MaxArraySize`, a task's threads, and `sbatch`.

use brids_lab::slurm::SlurmOptions;
use std::path::Path;

/// The Slurm options of a command that submits job arrays.
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmFlags {
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task (Slurm syntax, e.g. 1:00:00).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task (its threads).
    #[arg(long)]
    cpus_per_task: Option<usize>,
    /// At most this many tasks of an array at once.
    #[arg(long)]
    array_limit: Option<usize>,
    /// The cluster's MaxArraySize; default: asked of `scontrol show config`, else 1001.
    #[arg(long)]
    max_array_size: Option<usize>,
    /// A line to run before brids in each task (`module load ...`); repeatable.
    #[arg(long = "setup", value_name = "LINE")]
    setup: Vec<String>,
}

impl SlurmFlags {
    /// The options, `MaxArraySize` asked of the cluster unless given.
    pub fn options(&self) -> SlurmOptions {
        SlurmOptions {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task,
            array_limit: self.array_limit,
            max_array_size: self.max_array_size.unwrap_or_else(cluster_max_array_size),
            setup: self.setup.clone(),
        }
    }
}

/// `MaxArraySize` from `scontrol show config`, else Slurm's default 1001.
fn cluster_max_array_size() -> usize {
    std::process::Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .ok()
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout).lines().find_map(|l| {
                let (k, v) = l.split_once('=')?;
                (k.trim() == "MaxArraySize").then(|| v.trim().parse().ok())?
            })
        })
        .unwrap_or(1001)
}

/// Threads: `threads`, else SLURM_CPUS_PER_TASK, else 0 (one per core).
pub fn threads_of(threads: Option<usize>) -> usize {
    threads
        .or_else(|| {
            std::env::var("SLURM_CPUS_PER_TASK")
                .ok()?
                .trim()
                .parse()
                .ok()
        })
        .unwrap_or(0)
}

/// Submits the script at `path`; its job id.
pub fn sbatch(path: &Path) -> anyhow::Result<String> {
    let out = std::process::Command::new("sbatch")
        .arg("--parsable")
        .arg(path)
        .output()
        .map_err(|e| anyhow::anyhow!("running sbatch: {e} (is Slurm installed here?)"))?;
    if !out.status.success() {
        anyhow::bail!(
            "sbatch {} failed: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    anyhow::ensure!(
        !id.is_empty() && id.chars().all(|c| c.is_ascii_digit()),
        "sbatch {} printed no job id: {:?}",
        path.display(),
        text.trim()
    );
    Ok(id)
}

/// Whether job `id` is still pending or running (`squeue` lists it).
pub fn job_queued(id: &str) -> bool {
    std::process::Command::new("squeue")
        .args(["-h", "-j", id])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.trim_ascii().is_empty())
}
