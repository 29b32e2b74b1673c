//! `brids fis ...`: check, evaluate and plot FCL fuzzy systems (the work is done by
//! brids-lab's `fis_eval`, `fis_report` and `fis_surface`).

use crate::output::{out, outln};
use crate::{UsageError, lab};
use anyhow::Context as _;
use brids_env::shipped::Kind;
use brids_fuzzy::FuzzySystem;
use brids_lab::fis_surface::SurfaceOptions;
use brids_lab::{fis_eval, fis_report, fis_surface};
use clap::Subcommand;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Subcommand)]
pub enum FisCommand {
    /// Validate an FCL file and summarise it (or list every problem).
    Check {
        /// The FCL file: a path, or a name of the built-in ones (`reward`, `expertise`).
        file: PathBuf,
    },
    /// Evaluate a system: once with `--input NAME=VALUE ...`, or, without `--input`,
    /// for every row of a CSV on stdin (header: the input names, in any order), writing
    /// the rows with one column per output appended (empty where no rule fired).
    Eval {
        /// The FCL file (a path or a name: `reward`).
        file: PathBuf,
        /// An input value, `NAME=VALUE`; give every input once.
        #[arg(long = "input", value_name = "NAME=VALUE")]
        inputs: Vec<String>,
        /// Also print how long the evaluation took, to stderr (the output itself never
        /// depends on time).
        #[arg(long)]
        timing: bool,
    },
    /// Plot one output over a grid of two inputs as an SVG heat map.
    Surface {
        /// The FCL file (a path or a name: `reward`).
        file: PathBuf,
        /// Where to write the SVG.
        #[arg(long)]
        out: PathBuf,
        /// Input on the horizontal axis (default: the first input).
        #[arg(long)]
        x: Option<String>,
        /// Input on the vertical axis (default: the second input).
        #[arg(long)]
        y: Option<String>,
        /// Output to plot (default: the first output).
        #[arg(long)]
        output: Option<String>,
        /// Value of another input, `NAME=VALUE` (default: the middle of its universe).
        #[arg(long = "fix", value_name = "NAME=VALUE")]
        fixed: Vec<String>,
        /// Grid cells per axis, 2..=1000.
        #[arg(long, default_value_t = 100, value_parser = crate::bounds::in_range::<2, 1000>)]
        cells: usize,
    },
    /// Evaluate a system (default: the shipped reward system of docs/PAPER.md §6,
    /// configs/fis/reward.fcl) over a grid of its first two inputs and print a readable
    /// table.
    Summary {
        /// The FCL file (a path or a name; default: configs/fis/reward.fcl, found as any
        /// config file is: ./configs, the user's config directory, built in).
        file: Option<PathBuf>,
        /// Also time evaluations on a dense 201 × 201 grid and print the cost of one to
        /// stderr.
        #[arg(long)]
        timing: bool,
    },
}

pub fn run(cmd: FisCommand) -> anyhow::Result<()> {
    match cmd {
        FisCommand::Check { file } => {
            let file = crate::configs::find(Kind::Fis, &file)?;
            let system = load(&file)?;
            out!("{}", fis_report::check_text(&file, &system))?;
        }
        FisCommand::Eval {
            file,
            inputs,
            timing,
        } => eval(
            &load(&crate::configs::find(Kind::Fis, &file)?)?,
            &inputs,
            timing,
        )?,
        FisCommand::Surface {
            file,
            out,
            x,
            y,
            output,
            fixed,
            cells,
        } => {
            let system = load(&crate::configs::find(Kind::Fis, &file)?)?;
            let opts = SurfaceOptions {
                x,
                y,
                output,
                fixed,
                cells,
            };
            let svg = fis_surface::surface_svg(&system, &opts).map_err(lab)?;
            let w = brids_lab::out_file::write_output(&out, svg.as_bytes()).map_err(lab)?;
            if w == brids_lab::out_file::Written::Stdout {
                crate::output::to_stderr("wrote standard output");
            } else {
                outln!("wrote {}", out.display())?;
            }
        }
        FisCommand::Summary { file, timing } => summary(file.as_deref(), timing)?,
    }
    Ok(())
}

/// `brids fis eval`: once at `inputs`, or the CSV on stdin when there are none.
fn eval(system: &FuzzySystem, inputs: &[String], timing: bool) -> anyhow::Result<()> {
    let start = Instant::now();
    if inputs.is_empty() {
        let (stdin, stdout) = (std::io::stdin().lock(), std::io::stdout().lock());
        let rows = fis_eval::eval_csv(system, stdin, stdout).map_err(lab)?;
        if timing {
            let s = start.elapsed().as_secs_f64();
            let per_row = if rows > 0 { s * 1e9 / rows as f64 } else { 0.0 };
            note(format_args!(
                "{rows} rows in {s:.3} s ({per_row:.0} ns per row)"
            ));
        }
    } else {
        out!("{}", fis_eval::eval_once(system, inputs).map_err(lab)?)?;
        if timing {
            let us = start.elapsed().as_secs_f64() * 1e6;
            note(format_args!("evaluated in {us:.1} µs"));
        }
    }
    Ok(())
}

/// `brids fis summary`: the grid table of `file`, or of the shipped reward system.
fn summary(file: Option<&Path>, timing: bool) -> anyhow::Result<()> {
    let system = match file {
        Some(f) => load(&crate::configs::find(Kind::Fis, f)?)?,
        None => {
            let path = crate::configs::find(Kind::Fis, Path::new(fis_report::SHIPPED_REWARD_FCL))?;
            let system = load(&path).context("the shipped reward system")?;
            let name = fis_report::SHIPPED_REWARD_FCL;
            outln!("Reward FIS of docs/PAPER.md §6 ({name}), exact centroid.")?;
            system
        }
    };
    out!("{}", fis_report::summary_text(&system).map_err(lab)?)?;
    if timing {
        let t = fis_eval::time_grid(&system, 201).map_err(lab)?;
        note(format_args!(
            "{} evaluations on a 201x201 grid: {:.0} ns each (mean output {})",
            t.evaluations,
            t.ns_per_evaluation,
            fis_report::table_number(t.mean_output, 4)
        ));
    }
    Ok(())
}

/// A line on stderr (timings: they vary, so they stay out of the output).
fn note(args: std::fmt::Arguments<'_>) {
    let _ = writeln!(std::io::stderr().lock(), "{args}");
}

fn load(file: &Path) -> anyhow::Result<FuzzySystem> {
    brids_learn::read_fcl(file).map_err(|e| anyhow::Error::new(UsageError(e.into())))
}
