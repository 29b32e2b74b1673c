//! `brids`: the command line, thin over the libraries.
//!
//! Errors print their whole chain, each cause once, and exit non-zero: 1 for a runtime
//! failure, 2 for bad usage or a bad configuration file. Output goes through
//! [`output`]: a closed pipe ends a command quietly (exit 0), a failed write is exit 1.
#![forbid(unsafe_code)]

mod bounds;
mod cluster;
mod configs;
mod fake_lab;
mod fis;
mod interrupt;
mod live;
mod model;
mod model_check;
mod model_slurm;
mod output;
mod picture;
mod progress;
mod sweep;
#[cfg(feature = "camera")]
mod track;
mod view;

use anyhow::Context as _;
use brids_lab::LabError;
use brids_lab::overrides::Override;
use brids_lab::preset::{self, DEFAULT_RUN};
use brids_lab::run::{self, CheckpointMode, ResumeOptions, RunOptions};
use clap::{Parser, Subcommand};
use output::{out, outln};
use std::path::PathBuf;
use std::process::ExitCode;

/// Cooperative robots that learn, together, to guide a living insect.
///
/// With no command, brids reproduces the paper's Table 2 on the simulator: every
/// experiment (I, II, III, IV, A, B) plus the random and operator references, each
/// repeated over 200 seeds, and prints the table with 95 % intervals beside the paper's
/// numbers. Records, figures and report.md go to a new directory under runs/.
#[derive(Debug, Parser)]
#[command(
    name = "brids",
    version,
    about,
    long_about,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Options of the default run (when no command is given).
    #[command(flatten)]
    default: CommonRunArgs,
}

/// Options shared by `brids` (no command) and `brids run`.
#[derive(Debug, clap::Args)]
struct CommonRunArgs {
    /// Replications (seeds) per experiment, 1..=100000; default: each preset's
    /// `experiment.seeds` (200 in the shipped presets).
    #[arg(long)]
    seeds: Option<usize>,
    /// Run seed: every replication's seed derives from it, the experiment id and the
    /// replication index only.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads, 0..=1024 (0 = one per core). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Run directory to create (must not exist or be empty); default
    /// runs/<UTC time> of the working directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override any preset field: `--set learner.epsilon.start=0.2` (repeatable; TOML
    /// values, bare words are strings). Recorded in the run.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// A `[beetle]` file (as `brids model fit` writes it, or configs/beetle.toml): its
    /// fields become `--set sim.beetle.FIELD=VALUE` overrides, before any --set.
    #[arg(long, value_name = "FILE")]
    beetle: Option<PathBuf>,
    /// When to save progress: `replication` (after each finished replication; an
    /// interrupted one is re-run from its seed on resume, giving the same result) or
    /// `episode` (also the learner state after every episode, as on hardware).
    #[arg(long, value_enum, default_value_t = CheckpointArg::Replication)]
    checkpoint: CheckpointArg,
    /// Report the comparison BASELINE:OTHER (paired by replication; `A:B:unpaired` for
    /// the unpaired test only). Repeatable. Default: the paper's B vs A and II vs III,
    /// where both experiments run.
    #[arg(long = "compare", value_name = "A:B")]
    compare: Vec<brids_lab::summary::CompareSpec>,
    /// No progress bar on stderr.
    #[arg(long)]
    quiet: bool,
    /// Testing aid: stop (exit 1) after this many episodes, leaving a resumable run.
    #[arg(long, hide = true)]
    stop_after_episodes: Option<usize>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum CheckpointArg {
    Replication,
    Episode,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one or more experiment presets over many seeds and write a run directory.
    ///
    /// PRESET is a preset's name (I, II, III, IV, A, B, random, operator, an ablation
    /// such as B+-fields) or a path to a preset file; names are found in ./configs, the
    /// user's config directory, then the built-in copy (`brids init` writes it out). Several presets run side by side; A and B, and II and
    /// III, are compared when both are present, or the comparisons given with --compare.
    Run {
        /// Preset names or files.
        #[arg(required = true, value_name = "PRESET_OR_FILE")]
        presets: Vec<String>,
        #[command(flatten)]
        args: CommonRunArgs,
    },
    /// Compare the success rates of two runs (difference, bootstrap interval,
    /// permutation p-value; the replication is the unit).
    ///
    /// By default compares every experiment id present in both runs; with --a and --b,
    /// experiment A of the first run against experiment B of the second (the two run
    /// directories may be the same).
    Compare {
        /// The baseline run directory.
        run_a: PathBuf,
        /// The run directory compared against it.
        run_b: PathBuf,
        /// Experiment id in the first run.
        #[arg(long)]
        a: Option<String>,
        /// Experiment id in the second run.
        #[arg(long)]
        b: Option<String>,
    },
    /// Run one episode with everything recorded, for inspection.
    ///
    /// Replays replication R (default 0) of PRESET under run seed S through episodes
    /// 1..E−1 (so the learner has learned what it would have by then) and records episode
    /// E: its trajectory (--trace, every control step), its iterations (--iterations), a
    /// picture (--svg, with --frames N small frames as the paper's Figs. 13 and 14) and a
    /// replay in the browser (--html). Give at least one output.
    Episode(view::EpisodeArgs),
    /// Play an episode in the browser: one self-contained HTML file.
    ///
    /// SOURCE is a trace CSV (`brids episode --trace`, optionally with its --iterations
    /// CSV) or a run directory (with --experiment, --replication, --episode; the episode
    /// is re-simulated from the run's configuration and seed).
    Replay(view::ReplayArgs),
    /// Draw what the robots learned: each state's best action point per robot and field.
    ///
    /// SOURCE is a run directory (replication R of a learner experiment, re-simulated to
    /// its last episode or --episode) or a learner state file (learner.json).
    Policy(view::PolicyArgs),
    /// Print the path of a run directory's index.html (writing it if missing) and open it
    /// in a browser when a desktop is present.
    Open(view::OpenArgs),
    /// Continue an interrupted run to the result an uninterrupted run would have given.
    Resume {
        /// The run directory.
        run_dir: PathBuf,
        /// Worker threads (0 = one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// No progress bar on stderr.
        #[arg(long)]
        quiet: bool,
        /// Resume although an input file (FIS, arena) or the brids build differs from
        /// the run's record; the differences are recorded in run.json.
        #[arg(long)]
        accept_changed_inputs: bool,
    },
    /// Fuzzy inference systems: check, evaluate and plot FCL files.
    #[command(subcommand)]
    Fis(fis::FisCommand),
    /// Sweeps: many configurations (any --set paths) × seeds, planned once, run in
    /// shards here or as a Slurm job array, merged into one table (docs/SWEEPS.md).
    #[command(subcommand)]
    Sweep(sweep::SweepCommand),
    /// Track robots (AprilTags) and the beetle (no marker) in recorded frames; one CSV
    /// row per frame and object, optionally annotated frames (docs/VISION.md).
    #[cfg(feature = "camera")]
    Track(track::TrackArgs),
    /// The overhead camera: calibrate it into a rig file, or write synthetic frames
    /// with exact ground truth (docs/VISION.md).
    #[cfg(feature = "camera")]
    #[command(subcommand)]
    Camera(track::CameraCommand),
    /// The simulator behind the real robot and tracker protocols (pseudo-terminals,
    /// loopback sockets), so that `brids live` runs with no hardware (docs/LIVE.md).
    FakeLab(fake_lab::FakeLabArgs),
    /// Write the built-in presets, FIS files, arenas, rigs, sweeps and default configs
    /// into a directory for editing (default ./configs, which brids reads first).
    Init(configs::InitArgs),
    /// Run an experiment preset on the live platform (real e-pucks and a tracker, or
    /// the fake lab), with the records, checkpoints and reports of a simulated run;
    /// `--resume DIR` continues from the last completed episode (docs/LIVE.md).
    Live(live::LiveArgs),
    /// The beetle model against data: `fit` (Bayesian, likelihood-free inference of
    /// `[beetle]` parameters), `priors`, `validate`, `check` (posterior predictive check);
    /// docs/MODEL.md "Fitting", docs/OBSERVATIONS.md.
    #[command(subcommand)]
    Model(model::ModelCommand),
}

/// Marks an error as the user's (exit code 2). It is transparent: its message is the
/// wrapped error's, and its source the wrapped error's source, so that the chain printed
/// by `main` holds each cause once.
#[derive(Debug)]
pub struct UsageError(pub anyhow::Error);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}
impl std::error::Error for UsageError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.chain().nth(1)
    }
}

/// Lifts a library error into anyhow, marking the user's mistakes for exit code 2.
fn lab(e: LabError) -> anyhow::Error {
    if e.is_usage() {
        anyhow::Error::new(UsageError(anyhow::Error::new(e)))
    } else {
        anyhow::Error::new(e)
    }
}

/// A usage error (exit code 2) with `message`.
fn usage(message: String) -> anyhow::Error {
    anyhow::Error::new(UsageError(anyhow::anyhow!(message)))
}

/// The command line as run.json records it (an argument that is not UTF-8, such as a
/// path, is written with U+FFFD in place of its bad bytes; the path itself is used as given).
fn command_line() -> String {
    std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The overrides of a `--beetle FILE` (none without one); a file that cannot be read is
/// the user's mistake too (exit code 2).
fn beetle_overrides(beetle: Option<&std::path::Path>) -> anyhow::Result<Vec<Override>> {
    beetle.map_or(Ok(Vec::new()), |f| {
        let f = configs::find(brids_env::shipped::Kind::File, f)?;
        brids_lab::model::beetle_file::beetle_overrides(&f)
            .map_err(|e| anyhow::Error::new(UsageError(anyhow::Error::new(e))))
    })
}

/// `--beetle FILE`'s overrides, then the `--set KEY=VALUE` arguments.
fn beetle_and_set(
    beetle: Option<&std::path::Path>,
    set: &[String],
) -> anyhow::Result<Vec<Override>> {
    let mut o = beetle_overrides(beetle)?;
    o.extend(parse_overrides(set)?);
    Ok(o)
}

/// The `--set KEY=VALUE` arguments, parsed.
fn parse_overrides(set: &[String]) -> anyhow::Result<Vec<Override>> {
    set.iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(lab)
}

fn run_presets(names: &[String], args: CommonRunArgs, default_run: bool) -> anyhow::Result<()> {
    let root = preset::repo_root();
    let overrides = beetle_and_set(args.beetle.as_deref(), &args.set)?;
    let mut presets = Vec::new();
    for name in names {
        let path = preset::find_preset(name, &root).map_err(lab)?;
        presets.push(preset::load(&path, &overrides, &root).map_err(lab)?);
    }
    configs::note_inputs(&presets)?;
    let out = match args.out {
        Some(o) => o,
        None => configs::new_run_dir()?,
    };
    let total: usize = presets
        .iter()
        .map(|p| p.episodes() * args.seeds.unwrap_or(p.file.experiment.seeds))
        .sum();
    let bar = (!args.quiet).then(|| progress::Bar::start(total));
    let opts = RunOptions {
        seeds: args.seeds,
        run_seed: args.seed,
        threads: args.threads,
        checkpoint: match args.checkpoint {
            CheckpointArg::Replication => CheckpointMode::Replication,
            CheckpointArg::Episode => CheckpointMode::Episode,
        },
        stop_after_episodes: args.stop_after_episodes,
        command: command_line(),
        progress: bar.as_ref().map(|b| b.counter()),
        comparisons: (!args.compare.is_empty()).then(|| args.compare.clone()),
        stop: Some(interrupt::install()),
    };
    let result = run::run(&presets, &out, &opts);
    if let Some(b) = bar {
        b.finish();
    }
    let output = result.map_err(lab)?;
    print_result(&output, default_run)
}

fn print_result(output: &run::RunOutput, default_run: bool) -> anyhow::Result<()> {
    let print = || -> anyhow::Result<()> {
        if default_run {
            outln!(
                "Table 2 reproduced on the simulator ({} s):\n",
                output.wall_s_rounded()
            )?;
        }
        out!("{}", brids_lab::report::table2_markdown(&output.summaries))?;
        if !output.comparisons.is_empty() {
            outln!()?;
            out!(
                "{}",
                brids_lab::report::comparisons_markdown(&output.comparisons)
            )?;
        }
        outln!("\nrun directory: {}", output.dir.display())?;
        Ok(output::flush()?)
    };
    // the records are saved by now: say so, as the table did not get through
    print().with_context(|| {
        format!(
            "printing the results of the finished run (saved in {})",
            output.dir.display()
        )
    })
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => {
            let names: Vec<String> = DEFAULT_RUN.iter().map(|s| s.to_string()).collect();
            run_presets(&names, cli.default, true)
        }
        Some(Command::Run { presets, args }) => run_presets(&presets, args, false),
        Some(Command::Compare { run_a, run_b, a, b }) => {
            let cmps =
                run::compare_dirs(&run_a, &run_b, a.as_deref(), b.as_deref()).map_err(lab)?;
            out!("{}", brids_lab::report::comparisons_markdown(&cmps))?;
            Ok(())
        }
        Some(Command::Episode(args)) => view::episode(args),
        Some(Command::Replay(args)) => view::replay(args),
        Some(Command::Policy(args)) => view::policy(args),
        Some(Command::Open(args)) => view::open(args),
        Some(Command::Resume {
            run_dir,
            threads,
            quiet,
            accept_changed_inputs,
        }) => {
            let opts = ResumeOptions {
                threads,
                accept_changed_inputs,
                command: command_line(),
                stop: Some(interrupt::install()),
            };
            let pending = run::open_resume(&run_dir, &opts)
                .map_err(lab)
                .with_context(|| format!("resuming {}", run_dir.display()))?;
            let done = pending.pending_episodes() == 0;
            if done {
                output::to_stderr(&format!(
                    "{} is already complete: nothing to resume (its results follow)",
                    run_dir.display()
                ));
            }
            let bar = (!quiet && !done).then(|| progress::Bar::start(pending.pending_episodes()));
            let result = pending.run(bar.as_ref().map(|b| b.counter()));
            if let Some(b) = bar {
                b.finish();
            }
            let output = result
                .map_err(lab)
                .with_context(|| format!("resuming {}", run_dir.display()))?;
            print_result(&output, false)
        }
        Some(Command::Fis(cmd)) => fis::run(cmd),
        Some(Command::Sweep(cmd)) => sweep::run(cmd),
        #[cfg(feature = "camera")]
        Some(Command::Track(args)) => track::track(args),
        #[cfg(feature = "camera")]
        Some(Command::Camera(cmd)) => track::camera(cmd),
        Some(Command::FakeLab(args)) => fake_lab::run(args),
        Some(Command::Live(args)) => live::run(args),
        Some(Command::Model(cmd)) => model::run(cmd),
        Some(Command::Init(args)) => configs::init(args),
    }
}

/// The error and its causes, separated by `: `, each said once. Several error types
/// write their source into their own message as well as returning it as the source (a
/// file error that names the I/O error, a library's wrapper of another crate's error), so
/// a cause whose text the message already holds is skipped: nothing is lost, as its text
/// is there.
fn error_text(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

fn exit_code(err: &anyhow::Error) -> ExitCode {
    if err
        .chain()
        .any(|e| e.downcast_ref::<UsageError>().is_some())
    {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // help and version go to stdout, mistakes to stderr; a closed pipe is fine
            let code = u8::try_from(e.exit_code()).unwrap_or(2);
            return match e.print() {
                Err(io) if !e.use_stderr() && io.kind() != std::io::ErrorKind::BrokenPipe => {
                    output::report_error(&format!("writing to standard output: {io}"));
                    ExitCode::from(1)
                }
                _ => ExitCode::from(code),
            };
        }
    };
    let result = dispatch(cli).and_then(|()| Ok(output::flush()?));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) if output::is_closed_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            output::report_error(&error_text(&err));
            exit_code(&err)
        }
    }
}
