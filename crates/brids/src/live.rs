//! `brids live`: an experiment preset on real robots (or the fake lab), through the
//! lab's runner (docs/LIVE.md). Thin: arguments, the console, the signal handlers, the
//! library's `live_run`, and what to print.

use crate::output::outln;
use crate::{beetle_and_set, command_line, lab, print_result, usage};
use anyhow::Context as _;
use brids_lab::live_run::{self, LiveOptions, LiveOutcome};
use brids_lab::preset;
use brids_lab::stop::StopSignal;
use brids_live::halt::HaltHandle;
use brids_live::operator::{Console, PlainConsole, ThreadedConsole, TuiConsole, restore_terminal};
use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// `brids live` arguments.
#[derive(Debug, clap::Args)]
pub struct LiveArgs {
    /// The preset (a name from configs/experiments/ or a file); not with --resume.
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    preset: Option<String>,
    /// The rig file (configs/rig/*.toml, or the one `brids fake-lab --write-rig`
    /// wrote). With --resume, replaces the one the run recorded.
    #[arg(long)]
    rig: Option<PathBuf>,
    /// The run directory (default: a new one under runs/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the live run in this directory from its last completed episode.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Stop after this many completed episodes (continue with --resume); default all.
    #[arg(long)]
    episodes: Option<usize>,
    /// Plain line-by-line console (for logs and ssh; also when not on a terminal).
    #[arg(long)]
    plain: bool,
    /// Run seed (new runs).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Override a preset field, e.g. --set experiment.episodes=5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// A `[beetle]` file (as `brids model fit` writes): its fields become `--set
    /// sim.beetle.FIELD=VALUE` overrides, before any --set (new runs).
    #[arg(long, value_name = "FILE", conflicts_with = "resume")]
    beetle: Option<PathBuf>,
    /// Resume although an input file or the brids build changed.
    #[arg(long)]
    accept_changed_inputs: bool,
    /// Skip the motion check before the first episode (each robot driven 5 cm and
    /// turned 30°, the tracker's view compared with the command, so that a mirrored
    /// tracker frame, swapped wheels or marker ids, or a robot that does not move are
    /// refused naming what to fix). Only for robots that cannot move freely.
    #[arg(long)]
    no_motion_check: bool,
}

/// Exit code of the second Ctrl-C (128 + SIGINT, as shells report a process it killed).
const SECOND_SIGNAL_EXIT: i32 = 130;

/// Ctrl-C, SIGTERM and SIGHUP (ctrlc's `termination` feature). The first halts every
/// robot at once from the handler's own thread (stop and pump off on every link,
/// latched until the next episode: the control loop cannot undo it), then the loop
/// records the episode as aborted and the run ends. A second one halts again, gives
/// the terminal back and ends the process (exit 130) without waiting for the loop.
fn install_signals() -> (Arc<AtomicBool>, StopSignal, HaltHandle) {
    let interrupt = Arc::new(AtomicBool::new(false));
    let stop = StopSignal::new();
    let halt = HaltHandle::new();
    let (flag, signal, robots) = (interrupt.clone(), stop.clone(), halt.clone());
    let presses = AtomicUsize::new(0);
    let installed = ctrlc::set_handler(move || {
        let first = presses.fetch_add(1, Ordering::SeqCst) == 0;
        flag.store(true, Ordering::SeqCst);
        signal.request();
        let report = robots.halt(true);
        if first {
            crate::output::to_stderr(
                "\ninterrupt: every robot halted; the episode is recorded as aborted \
                 (press Ctrl-C again to quit at once)",
            );
            return;
        }
        // What the log's writer thread holds reaches the file before the process ends.
        robots.drain_log(std::time::Duration::from_millis(500));
        restore_terminal();
        let failures = report.failures();
        let not = if failures.is_empty() {
            String::new()
        } else {
            format!(" (not acknowledged: {})", failures.join(", "))
        };
        crate::output::to_stderr(&format!(
            "\nsecond interrupt: every robot halted{not}; quitting now; \
             `brids live --resume DIR` continues from the last completed episode"
        ));
        std::process::exit(SECOND_SIGNAL_EXIT);
    });
    if let Err(e) = installed {
        crate::output::to_stderr(&format!("warning: Ctrl-C will stop brids at once ({e})"));
    }
    (interrupt, stop, halt)
}

/// The plain console when asked or off a terminal, the terminal one otherwise; either
/// drawn on its own thread, off the control path (`ThreadedConsole`: a slow terminal
/// never delays a control period or a stop).
fn console(plain: bool, rig: Option<&PathBuf>) -> anyhow::Result<Box<dyn Console + Send>> {
    let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let inner: Box<dyn Console + Send> = if plain || !terminal {
        let input = std::io::BufReader::new(std::io::stdin());
        Box::new(PlainConsole::new(input, std::io::stdout())?)
    } else {
        let arena = rig
            .and_then(|r| brids_live::rig::Rig::from_file(r).ok())
            .map(|r| r.arena);
        Box::new(TuiConsole::open(arena)?)
    };
    Ok(Box::new(ThreadedConsole::spawn(inner)?))
}

/// brids-vision's camera tracker, in a build with the `camera` feature.
#[cfg(feature = "camera")]
fn camera_opener() -> Option<Box<dyn brids_live::rig_open::CameraOpener>> {
    Some(Box::new(brids_vision::RigCamera))
}

/// No camera tracker in this build: a camera rig is refused, saying how to get one.
#[cfg(not(feature = "camera"))]
fn camera_opener() -> Option<Box<dyn brids_live::rig_open::CameraOpener>> {
    None
}

/// `brids live`.
pub fn run(mut args: LiveArgs) -> anyhow::Result<()> {
    args.rig = (args.rig.as_deref())
        .map(|r| crate::configs::find(brids_env::shipped::Kind::Rig, r))
        .transpose()?;
    let (interrupt, stop, halt) = install_signals();
    // A panic anywhere halts every robot before its message and backtrace are printed.
    brids_live::halt::halt_on_panic(halt.clone());
    let console = console(args.plain, args.rig.as_ref())?;
    let opts = LiveOptions {
        rig: args.rig.clone(),
        run_seed: args.seed,
        episodes: args.episodes,
        command: command_line(),
        console: Some(console),
        placement: None,
        interrupt,
        stop,
        halt,
        accept_changed_inputs: args.accept_changed_inputs,
        camera: camera_opener(),
        motion_check: !args.no_motion_check,
    };
    let (dir, result) = match (&args.resume, &args.preset) {
        (Some(dir), _) => (dir.clone(), live_run::resume(dir, opts)),
        (None, Some(name)) => {
            if args.rig.is_none() {
                return Err(usage("brids live PRESET needs --rig RIG.toml".into()));
            }
            let root = preset::repo_root();
            let overrides = beetle_and_set(args.beetle.as_deref(), &args.set)?;
            let path = preset::find_preset(name, &root).map_err(lab)?;
            let p = preset::load(&path, &overrides, &root).map_err(lab)?;
            crate::configs::note_inputs(std::slice::from_ref(&p))?;
            let out = match args.out {
                Some(o) => o,
                None => crate::configs::new_run_dir()?,
            };
            let r = live_run::start(&p, &out, opts);
            (out, r)
        }
        (None, None) => return Err(usage("give a PRESET or --resume DIR".into())),
    };
    if let Err(brids_lab::LabError::Interrupted { dir }) = &result {
        // The runner's message names `brids resume`; a live run goes on with its own.
        anyhow::bail!(
            "interrupted: every robot stopped, the episode recorded as aborted, every \
             completed episode saved; continue with `brids live --resume {}`",
            dir.display()
        );
    }
    match result
        .map_err(lab)
        .with_context(|| format!("live run in {}", dir.display()))?
    {
        LiveOutcome::Complete(output) => print_result(&output, false),
        LiveOutcome::Paused { dir } => {
            outln!(
                "stopped as asked; continue with: brids live --resume {}",
                dir.display()
            )?;
            Ok(())
        }
    }
}
