//! Sweeps: one question asked of many configurations (any `--set` paths × seeds), planned
//! once, run in shards (here, in parallel, or as a Slurm job array), merged into one
//! table. docs/SWEEPS.md is the user's guide.
//!
//! ```text
//! DIR/plan.json        the plan (plan::Plan): configurations, seeds, shards, hashes
//! DIR/sweep.toml       the sweep file as planned
//! DIR/shards/NNNNN.json    shard NNNNN's records, written once, atomically
//! DIR/shards/NNNNN.failed  its error, when it failed
//! DIR/sweep.csv  sweep.json  report.md  sweep.svg  sweep-heatmap.svg   written by merge
//! DIR/slurm/           sbatch scripts and job logs (submit)
//! ```

pub mod figures;
pub mod file;
pub mod merge;
pub mod plan;
pub mod shard;
pub mod slurm;

use crate::LabError;
use crate::record::write_atomic;
use std::path::Path;

/// Plans the sweep file `sweep_file` into `dir` with `shards` shards. `dir` must be new,
/// empty, or hold the very same plan (planning twice is harmless; re-planning another
/// sweep over finished shards is refused).
pub fn plan_into(sweep_file: &Path, dir: &Path, shards: usize) -> Result<plan::Plan, LabError> {
    plan_into_with(sweep_file, dir, shards, &[])
}

/// As [`plan_into`], with `beetle` (a `--beetle FILE`'s overrides) fixed in every
/// configuration before the sweep file's own `set`, except the paths the sweep varies.
pub fn plan_into_with(
    sweep_file: &Path,
    dir: &Path,
    shards: usize,
    beetle: &[crate::overrides::Override],
) -> Result<plan::Plan, LabError> {
    let mut sweep = file::load(sweep_file)?;
    let varied = |k: &str| sweep.grid.iter().chain(&sweep.random).any(|(p, _)| p == k);
    let fixed: Vec<_> = beetle.iter().filter(|o| !varied(&o.key)).cloned().collect();
    sweep.set.splice(0..0, fixed);
    let p = plan::plan(&sweep, sweep_file, shards)?;
    if dir.join("plan.json").exists() {
        let old = plan::read(dir)?;
        if old.plan_hash != p.plan_hash {
            return Err(LabError::Usage(format!(
                "{} holds another plan ({}; this one is {}): choose a new --out",
                dir.display(),
                old.plan_hash,
                p.plan_hash
            )));
        }
        return Ok(p);
    }
    if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
        return Err(LabError::Usage(format!(
            "{} exists and is not empty: choose a new --out",
            dir.display()
        )));
    }
    // a file, or the built-in sweep it names (`brids_env::shipped`)
    let text =
        crate::limits::read_regular(sweep_file, crate::limits::MAX_FILE_BYTES).map_err(|e| {
            LabError::Io {
                path: sweep_file.to_path_buf(),
                source: e,
            }
        })?;
    write_atomic(&dir.join("sweep.toml"), &text)?;
    std::fs::create_dir_all(dir.join("shards")).map_err(|e| LabError::Io {
        path: dir.join("shards"),
        source: e,
    })?;
    let mut json = serde_json::to_string_pretty(&p).expect("a plan serializes");
    json.push('\n');
    // plan.json last: its presence means the directory is complete.
    write_atomic(&dir.join("plan.json"), json.as_bytes())?;
    Ok(p)
}
