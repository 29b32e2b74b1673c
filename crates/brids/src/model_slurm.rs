//! `brids model fit --slurm`: the fit's batches as Slurm job arrays, a driver job after
//! each (docs/MODEL.md, "A fit on Slurm"; `brids_lab::model::fit_slurm`).

use crate::cluster::{SlurmFlags, job_queued, sbatch};
use crate::lab;
use brids_lab::model::abc::{Needed, Progress};
use brids_lab::model::fit::{Fit, FitResult, FitStep};
use brids_lab::model::fit_slurm::{FitCommand, array_script, driver_script, parse_task};
use brids_lab::record::write_atomic;
use brids_lab::sweep::shard::array_list;
use std::path::{Path, PathBuf};

/// The options of `brids model fit` for Slurm.
#[derive(Debug, clap::Args)]
pub struct FitSlurmArgs {
    /// Run the fit on Slurm: each generation's simulations as a job array, then a job
    /// that goes on with the fit and submits the next array, until the fit ends and
    /// writes its files in --out (which must be on a file system the nodes share).
    /// This command submits the first array and returns. The result is that of the
    /// same fit run here; run the command again to resubmit what failed.
    #[arg(long)]
    slurm: bool,
    #[command(flatten)]
    cluster: SlurmFlags,
    /// Most batches (each of --population simulations) in one job array.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    max_batches: u64,
    /// With --slurm: write and print the scripts; submit nothing.
    #[arg(long, requires = "slurm")]
    dry_run: bool,
    /// A task of the fit's job array: simulate batch FIRST + SLURM_ARRAY_TASK_ID of
    /// generation T into --out (written by --slurm's scripts).
    #[arg(long, hide = true, value_name = "T:FIRST")]
    slurm_task: Option<String>,
}

/// What `brids model fit` does with its batches.
pub enum Mode {
    /// Simulate them here.
    Here,
    /// Submit them to Slurm.
    Submit,
    /// Simulate one batch, as an array task.
    Task { t: usize, batch: u64 },
}

impl FitSlurmArgs {
    /// The mode these options ask for.
    pub fn mode(&self) -> anyhow::Result<Mode> {
        if let Some(spec) = &self.slurm_task {
            let id = std::env::var("SLURM_ARRAY_TASK_ID").ok();
            let (t, batch) = parse_task(spec, id.as_deref()).map_err(crate::usage)?;
            return Ok(Mode::Task { t, batch });
        }
        Ok(if self.slurm { Mode::Submit } else { Mode::Here })
    }
}

/// What the fit's directory says is running on Slurm (`DIR/slurm/pending.json`).
#[derive(Debug)]
struct Pending {
    generation: usize,
    batches: String,
    array: String,
    driver: String,
}

impl Pending {
    fn json(&self) -> String {
        let v = serde_json::json!({
            "generation": self.generation,
            "batches": self.batches,
            "array": self.array,
            "driver": self.driver,
        });
        format!(
            "{}\n",
            serde_json::to_string_pretty(&v).expect("JSON serializes")
        )
    }

    fn parse(text: &str) -> anyhow::Result<Pending> {
        let v: serde_json::Value = serde_json::from_str(text)?;
        let field = |k: &str| -> anyhow::Result<String> {
            v[k].as_str()
                .map(str::to_string)
                .ok_or_else(|| anyhow::anyhow!("field `{k}`: expected a string"))
        };
        Ok(Pending {
            generation: v["generation"]
                .as_u64()
                .ok_or_else(|| anyhow::anyhow!("field `generation`: expected a number"))?
                as usize,
            batches: field("batches")?,
            array: field("array")?,
            driver: field("driver")?,
        })
    }
}

fn pending_path(dir: &Path) -> PathBuf {
    dir.join("slurm").join("pending.json")
}

/// Refuses a second submission while the jobs of the first are queued, unless this is
/// the driver those jobs lead to.
fn refuse_if_running(dir: &Path) -> anyhow::Result<()> {
    let Ok(text) = std::fs::read_to_string(pending_path(dir)) else {
        return Ok(());
    };
    let p = Pending::parse(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", pending_path(dir).display()))?;
    if std::env::var("SLURM_JOB_ID").is_ok_and(|id| id == p.driver) {
        return Ok(());
    }
    if job_queued(&p.array) || job_queued(&p.driver) {
        anyhow::bail!(
            "the fit in {} is running on Slurm already (generation {}: job array {}, then \
             driver {}); wait for it, or scancel both and run this again",
            dir.display(),
            p.generation,
            p.array,
            p.driver
        );
    }
    Ok(())
}

/// Runs the fit as far as its saved batches take it; submits what it needs next, or,
/// when it is done, returns its result.
pub fn submit(
    f: &Fit,
    o: &FitSlurmArgs,
    progress: &mut dyn FnMut(Progress),
) -> anyhow::Result<Option<FitResult>> {
    let dir = std::path::absolute(f.store().dir())?;
    refuse_if_running(&dir)?;
    let n = match f
        .run(brids_lab::model::abc::Batches::Elsewhere, progress)
        .map_err(lab)?
    {
        FitStep::Finished(result) => {
            let _ = std::fs::remove_file(pending_path(&dir));
            return Ok(Some(result));
        }
        FitStep::Needs(n) => n,
    };
    let cluster = o.cluster.options();
    let k = n
        .likely
        .min(n.allowed)
        .min(o.max_batches)
        .min(cluster.max_array_size.max(1) as u64);
    let batches = f.store().missing_batches(n.t, n.first..n.first + k);
    // The scripts run the command as given, less --dry-run: what a submission would run.
    let args = std::env::args_os()
        .skip(1)
        .filter(|a| a != "--dry-run")
        .map(|a| {
            a.into_string().map_err(|a| {
                anyhow::anyhow!("argument {a:?} is not UTF-8: Slurm scripts need text")
            })
        })
        .collect::<anyhow::Result<Vec<String>>>()?;
    let (exe, cwd) = (std::env::current_exe()?, std::env::current_dir()?);
    let cmd = FitCommand {
        exe: &exe,
        cwd: &cwd,
        args: &args,
    };
    std::fs::create_dir_all(dir.join("slurm"))?;
    let array_path = dir.join("slurm").join(format!("gen-{:03}.sbatch", n.t));
    let array = array_script(&dir, &cmd, n.t, &batches, &cluster);
    write_atomic(&array_path, array.as_bytes()).map_err(lab)?;
    let driver_path = dir
        .join("slurm")
        .join(format!("driver-gen-{:03}.sbatch", n.t));
    if o.dry_run {
        let driver = driver_script(&dir, &cmd, "ARRAY_JOB_ID", &cluster);
        println!(
            "# {}\n{array}\n# {}\n{driver}",
            array_path.display(),
            driver_path.display()
        );
        return Ok(None);
    }
    let array_id = sbatch(&array_path)?;
    let driver = driver_script(&dir, &cmd, &array_id, &cluster);
    write_atomic(&driver_path, driver.as_bytes()).map_err(lab)?;
    let driver_id = sbatch(&driver_path)?;
    let pending = Pending {
        generation: n.t,
        batches: array_list(&batches.iter().map(|b| *b as usize).collect::<Vec<_>>()),
        array: array_id,
        driver: driver_id,
    };
    write_atomic(&pending_path(&dir), pending.json().as_bytes()).map_err(lab)?;
    say_submitted(&n, &pending, f, &dir);
    Ok(None)
}

fn say_submitted(n: &Needed, p: &Pending, f: &Fit, dir: &Path) {
    println!(
        "generation {}: batches {} ({} simulations each) submitted as job array {}; the fit \
         goes on in job {} once they succeed (log: {})",
        n.t,
        p.batches,
        f.population(),
        p.array,
        p.driver,
        dir.join("slurm")
            .join(format!("driver-{}.log", p.driver))
            .display()
    );
}
