//! `brids episode`, `brids replay`, `brids policy`, `brids open`: seeing what happened
//! (docs/VIEWER.md). Parsing and printing only; the work is in `brids_lab::viewer`.

use crate::lab;
use crate::output::{outln, to_stderr};
use brids_env::Arena;
use brids_lab::out_file;
use brids_lab::preset;
use brids_lab::record::EpisodeRecord;
use brids_lab::viewer::{self, EpisodeView, RecordedEpisode, episode_svg, policy_svg, replay_html};
use std::path::{Path, PathBuf};

/// Options of `brids episode`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("outputs").required(true).multiple(true)
    .args(["trace", "iterations", "svg", "html"])))]
pub struct EpisodeArgs {
    /// Preset name or file.
    preset: String,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Episode number, 1-based.
    #[arg(long, default_value_t = 1)]
    episode: usize,
    /// Replication index (0 is the one Figs. 11 and 12 show).
    #[arg(long, default_value_t = 0)]
    replication: u32,
    /// Trajectory CSV to write (every control step).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Iterations CSV to write (each iteration's state, actions, points, rewards, α, ε).
    #[arg(long)]
    iterations: Option<PathBuf>,
    /// SVG picture to write (arena, beetle path, action points, rewards, end).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Small frames in the SVG's strip, as the paper's Figs. 13 and 14 (0: none), at most
    /// 1000 (and at most one per iteration are drawn).
    #[arg(long, default_value_t = 0, requires = "svg",
          value_parser = crate::bounds::in_range::<0, { brids_lab::limits::MAX_STRIP_FRAMES }>)]
    frames: usize,
    /// Self-contained HTML replay to write.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Override any preset field (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Options of `brids replay`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("outputs").required(true).multiple(true)
    .args(["html", "svg"])))]
pub struct ReplayArgs {
    /// A trace CSV (`brids episode --trace`) or a run directory.
    source: PathBuf,
    /// HTML replay to write.
    #[arg(long)]
    html: Option<PathBuf>,
    /// SVG picture to write as well.
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Small frames in the SVG's strip (0: none), at most 1000.
    #[arg(long, default_value_t = 0, requires = "svg",
          value_parser = crate::bounds::in_range::<0, { brids_lab::limits::MAX_STRIP_FRAMES }>)]
    frames: usize,
    /// Trace source: its iterations CSV (`brids episode --iterations`); without it the
    /// iterations are estimated from the trace (no actions, rewards, α, ε).
    #[arg(long)]
    iterations: Option<PathBuf>,
    /// Trace source: the arena TOML it ran in (default: arena_v1).
    #[arg(long)]
    arena: Option<PathBuf>,
    #[command(flatten)]
    pick: RunDirPick,
}

/// Which episode of a run directory.
#[derive(Debug, clap::Args)]
pub struct RunDirPick {
    /// Run directory: the experiment id (needed when the run holds several candidates).
    #[arg(long)]
    experiment: Option<String>,
    /// Run directory: the replication index.
    #[arg(long, default_value_t = 0)]
    replication: u32,
    /// Run directory: the episode number, 1-based (`replay`: required; `policy`: after
    /// this episode, default the last).
    #[arg(long)]
    episode: Option<usize>,
}

/// Options of `brids policy`.
#[derive(Debug, clap::Args)]
pub struct PolicyArgs {
    /// A run directory, or a learner state file (learner.json).
    source: PathBuf,
    /// SVG to write.
    #[arg(long)]
    svg: PathBuf,
    #[command(flatten)]
    pick: RunDirPick,
    /// State file: the arena whose area names label the fields.
    #[arg(long)]
    arena: Option<PathBuf>,
}

/// Options of `brids open`.
#[derive(Debug, clap::Args)]
pub struct OpenArgs {
    /// The run directory.
    run_dir: PathBuf,
    /// Only print the path; do not start a browser.
    #[arg(long)]
    no_browser: bool,
}

/// Writes a user-named output (`-`, a FIFO or device, a regular file: out_file).
fn write(path: &Path, text: &str, written: &mut Vec<String>) -> anyhow::Result<()> {
    let w = out_file::write_output(path, text.as_bytes()).map_err(lab)?;
    written.push(w.name(path));
    Ok(())
}

/// The closing line: on stdout, or on stderr when an output went to stdout.
fn say(line: &str, written: &[String]) -> anyhow::Result<()> {
    if written.iter().any(|w| w == STDOUT) {
        to_stderr(line);
        Ok(())
    } else {
        Ok(outln!("{line}")?)
    }
}

const STDOUT: &str = "standard output";

/// Writes the picture and the replay of `view` where asked.
fn write_view(
    view: &EpisodeView,
    svg: Option<&Path>,
    frames: usize,
    html: Option<&Path>,
    written: &mut Vec<String>,
) -> anyhow::Result<()> {
    if let Some(p) = svg {
        write(p, &episode_svg::episode_svg(view, frames), written)?;
    }
    if let Some(p) = html {
        write(p, &replay_html::replay_html(view), written)?;
    }
    Ok(())
}

fn describe(rec: &EpisodeRecord) -> String {
    format!(
        "episode {} of {} (replication {}, seed {}): beetle {}, {} after {} iterations, {:.0} s",
        rec.episode,
        rec.experiment,
        rec.replication,
        rec.seed,
        rec.beetle,
        rec.reason,
        rec.iterations,
        rec.lap_time_s
    )
}

/// `brids episode`.
pub fn episode(a: EpisodeArgs) -> anyhow::Result<()> {
    let root = preset::repo_root();
    let overrides = crate::parse_overrides(&a.set)?;
    let path = preset::find_preset(&a.preset, &root).map_err(lab)?;
    let p = preset::load(&path, &overrides, &root).map_err(lab)?;
    let rec = viewer::record_episode(&p, a.seed, a.replication, a.episode).map_err(lab)?;
    let mut written = Vec::new();
    if let Some(t) = &a.trace {
        let w = viewer::trace::write_trace_csv(t, &rec.trajectory).map_err(lab)?;
        written.push(w.name(t));
    }
    if let Some(t) = &a.iterations {
        write(t, &viewer::iterations_csv(&rec.iterations), &mut written)?;
    }
    write_view(
        &rec.view(),
        a.svg.as_deref(),
        a.frames,
        a.html.as_deref(),
        &mut written,
    )?;
    say(
        &format!("{}; wrote {}", describe(&rec.record), written.join(", ")),
        &written,
    )
}

/// Warns when this build replays a run's episode differently from what the run recorded.
fn check_faithful(rec: &RecordedEpisode, saved: Option<&EpisodeRecord>, dir: &Path) {
    if let Some(s) = saved {
        let r = &rec.record;
        if (s.iterations, &s.reason, s.lap_time_s) != (r.iterations, &r.reason, r.lap_time_s) {
            to_stderr(&format!(
                "warning: the run in {} recorded this episode as {} after {} iterations, {:.0} s, but this build replays it as {} after {} iterations, {:.0} s (another brids version or model; see run.json)",
                dir.display(),
                s.reason,
                s.iterations,
                s.lap_time_s,
                r.reason,
                r.iterations,
                r.lap_time_s
            ));
        }
    }
}

/// A usage error (exit 2) when an input file named on the command line is missing.
fn must_exist<'p>(paths: impl IntoIterator<Item = &'p PathBuf>) -> anyhow::Result<()> {
    match paths.into_iter().find(|p| !p.exists()) {
        Some(p) => Err(crate::usage(format!(
            "{}: no such file or directory",
            p.display()
        ))),
        None => Ok(()),
    }
}

/// An arena named on the command line (a path or a name: `arena_v1`), by the file lookup.
fn find_arena(p: &Path) -> anyhow::Result<PathBuf> {
    crate::configs::find(brids_env::shipped::Kind::Arena, p)
}

/// `brids replay`.
pub fn replay(mut a: ReplayArgs) -> anyhow::Result<()> {
    must_exist([&a.source].into_iter().chain(&a.iterations))?;
    a.arena = a.arena.map(|p| find_arena(&p)).transpose()?;
    let mut written = Vec::new();
    let (view, what) = if a.source.is_dir() {
        let episode = a.pick.episode.ok_or_else(|| {
            crate::usage(format!(
                "{} is a run directory: name the episode with --episode (and --experiment, --replication)",
                a.source.display()
            ))
        })?;
        let (rec, saved) = viewer::run_dir_episode(
            &a.source,
            a.pick.experiment.as_deref(),
            a.pick.replication,
            episode,
        )
        .map_err(lab)?;
        check_faithful(&rec, saved.as_ref(), &a.source);
        (rec.view(), describe(&rec.record))
    } else {
        let arena = match &a.arena {
            Some(p) => Arena::from_toml_file(p).map_err(|e| lab(e.into()))?,
            None => Arena::v1(),
        };
        let view =
            EpisodeView::from_files(&a.source, a.iterations.as_deref(), arena).map_err(lab)?;
        let what = format!("{}: {}", a.source.display(), view.outcome());
        (view, what)
    };
    write_view(
        &view,
        a.svg.as_deref(),
        a.frames,
        a.html.as_deref(),
        &mut written,
    )?;
    say(&format!("{what}; wrote {}", written.join(", ")), &written)
}

/// `brids policy`.
pub fn policy(mut a: PolicyArgs) -> anyhow::Result<()> {
    must_exist([&a.source])?;
    a.arena = a.arena.map(|p| find_arena(&p)).transpose()?;
    let policy = if a.source.is_dir() {
        let p = &a.pick;
        viewer::run_dir_policy(&a.source, p.experiment.as_deref(), p.replication, p.episode)
            .map_err(lab)?
    } else {
        let mut p = policy_svg::Policy::from_state_file(&a.source).map_err(lab)?;
        if let Some(arena) = &a.arena {
            let arena = Arena::from_toml_file(arena).map_err(|e| lab(e.into()))?;
            for (name, area) in p.field_names.iter_mut().zip(arena.areas()) {
                *name = area.name.clone();
            }
        }
        p
    };
    let mut written = Vec::new();
    write(&a.svg, &policy_svg::policy_svg(&policy), &mut written)?;
    say(
        &format!("policy of {}; wrote {}", policy.title, written.join(", ")),
        &written,
    )
}

/// `brids open`: prints the path of the run's index.html (writing it first if missing)
/// and opens it in a browser where a desktop is present.
pub fn open(a: OpenArgs) -> anyhow::Result<()> {
    let (path, written) = viewer::index_html::ensure_index(&a.run_dir).map_err(lab)?;
    if written {
        to_stderr(&format!(
            "wrote {} from the run's files (checked against run.json)",
            path.display()
        ));
    }
    outln!("{}", path.display())?;
    let desktop = std::env::var_os("DISPLAY").is_some()
        || std::env::var_os("WAYLAND_DISPLAY").is_some()
        || cfg!(target_os = "macos");
    if desktop && !a.no_browser {
        let opener = if cfg!(target_os = "macos") {
            "open"
        } else {
            "xdg-open"
        };
        if let Err(e) = std::process::Command::new(opener)
            .arg(&path)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
        {
            to_stderr(&format!(
                "note: could not start {opener} ({e}); open the file above yourself"
            ));
        }
    }
    Ok(())
}
