//! `brids model check`: the posterior predictive check of a beetle against data
//! (docs/OBSERVATIONS.md, "Checking a beetle"; the lab side is
//! `brids_lab::model::check`).

use crate::output::out;
use crate::{lab, parse_overrides, progress};
use anyhow::Context as _;
use brids_lab::model::check::{self, CheckOptions};
use clap::Args;
use std::path::PathBuf;

/// `brids model check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// A data set (repeatable): an observation-format directory or its
    /// observations.toml, a run directory, a live run directory, an episodes.csv, or
    /// EXPERIMENT=FILE for a `brids track` pose file or a `brids episode --trace` CSV
    /// (docs/OBSERVATIONS.md).
    #[arg(long = "data", required = true, value_name = "PATH")]
    data: Vec<String>,
    /// Check only this experiment of the data (repeatable; default: all).
    #[arg(long = "experiment", value_name = "ID")]
    experiment: Vec<String>,
    /// The beetle to check: a [beetle] file (as `brids model fit` writes; default: the
    /// presets' own beetle).
    #[arg(long, value_name = "FILE")]
    beetle: Option<PathBuf>,
    /// Further overrides of every preset, after the beetle's (`--set KEY=VALUE`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Simulated copies of the data.
    #[arg(long, default_value_t = 200)]
    sims: usize,
    /// Run seed of the first copy (copy i runs under SEED + i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (0 = one per core). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Write the report as JSON here.
    #[arg(long, value_name = "OUT")]
    json: Option<PathBuf>,
    /// Write the figure (SVG) here.
    #[arg(long, value_name = "OUT")]
    svg: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Runs `brids model check`.
pub fn run(args: CheckArgs) -> anyhow::Result<()> {
    let data = check::read_all(&args.data).map_err(lab)?;
    let data = brids_lab::model::obs::only_experiments(data, &args.experiment).map_err(lab)?;
    let opts = CheckOptions {
        sims: args.sims,
        seed: args.seed,
        beetle: (args.beetle.as_deref())
            .map(|b| crate::configs::find(brids_env::shipped::Kind::File, b))
            .transpose()?,
        set: parse_overrides(&args.set)?,
        root: brids_lab::preset::repo_root(),
        threads: args.threads,
    };
    let bar = (!args.quiet).then(|| progress::Bar::start(opts.sims));
    let counter = bar.as_ref().map(|b| b.counter());
    let result = check::run_check(&data, &opts, counter.as_deref());
    if let Some(b) = bar {
        b.finish();
    }
    let report = result.map_err(lab)?;
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&report)? + "\n";
        brids_lab::record::write_atomic(p, text.as_bytes()).map_err(lab)?;
    }
    if let Some(p) = &args.svg {
        brids_lab::record::write_atomic(p, check::svg(&report).as_bytes()).map_err(lab)?;
    }
    out!("{}", check::table(&report)).context("printing the check")?;
    Ok(())
}
