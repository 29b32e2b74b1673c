//! `brids live`: one experiment preset on the live platform (robots, a tracker, a live
//! beetle; brids-live's [`LiveWorld`]) through the very runner a simulated run uses:
//! the same run directory, lock, `episodes.csv`, learner checkpoint after every episode
//! (checkpoint mode `episode`), `summary.json` and `report.md` (crate::run). One
//! replication (seed index 0); `--episodes N` stops after N episodes and `--resume`
//! continues from the last completed one.
//!
//! Beside the usual files the run directory holds `live.json` (the rig file the run
//! uses and its tracker kind), `live.jsonl` (the live log: every command, pose and decision, appended across
//! invocations) and, when any episode was aborted, `aborted.csv` ([`crate::aborted`]).
//! An aborted episode (a safety stop, the operator) is recorded there with its reason
//! and run again from the learner state saved after the last completed episode; a
//! signal (Ctrl-C, SIGTERM) or the operator's stop key ends the invocation after
//! recording it.

use crate::LabError;
use crate::aborted::{self, AbortRecord};
use crate::experiment::{Experiment, Hooks};
use crate::preset::Preset;
use crate::record::{self, EpisodeRecord};
use crate::run::{self, CheckpointMode, ResumeOptions, RunOptions, RunOutput};
use crate::seeds;
use crate::stop::StopSignal;
use brids_live::LiveError;
use brids_live::abort::Aborted;
use brids_live::halt::HaltHandle;
use brids_live::live_log::LiveLog;
use brids_live::operator::Console;
use brids_live::placement::{self, Person, Placement};
use brids_live::rig::{Rig, TrackerKind};
use brids_live::rig_open::CameraOpener;
use brids_live::world::{LiveParts, LiveWorld};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

/// Aborted episodes in a row after which the invocation stops for a person to look.
pub const MAX_ABORTS_IN_A_ROW: usize = 3;

/// The file naming the rig a live run uses, in its run directory.
pub const LIVE_JSON: &str = "live.json";
/// The live log, in the run directory.
pub const LIVE_LOG: &str = "live.jsonl";

/// What `live.json` says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveRecord {
    /// The rig file, absolute.
    pub rig: PathBuf,
    /// Its tracker kind when the run started (absent in runs from before it was
    /// recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracker: Option<TrackerKind>,
}

/// How a live run goes, beyond the preset.
pub struct LiveOptions {
    /// The rig file (`None` on resume: the one `live.json` names).
    pub rig: Option<PathBuf>,
    /// The run seed (new runs; a resume keeps its run's).
    pub run_seed: u64,
    /// Stop after this many completed episodes in this invocation (`None`: all).
    pub episodes: Option<usize>,
    /// The command line, for `run.json` and `report.md`.
    pub command: String,
    /// The operator console (the terminal UI or `--plain` lines), if any.
    pub console: Option<Box<dyn Console + Send>>,
    /// Who places the beetle; `None`: the rig's `table` (a person, who confirms on the
    /// console or, without one, presses Enter; or the fake lab's control socket).
    pub placement: Option<Box<dyn Placement>>,
    /// Raised by a Ctrl-C or SIGTERM handler: stop every robot now.
    pub interrupt: Arc<AtomicBool>,
    /// Raised with it: start no further episode.
    pub stop: StopSignal,
    /// The live world registers its robots' links here: a signal handler holding a
    /// clone halts every robot from its own thread (`HaltHandle::new()` if none does).
    pub halt: HaltHandle,
    /// Resume although inputs or the build changed.
    pub accept_changed_inputs: bool,
    /// Opens a `camera` tracker (brids-vision's, given by the binary built with its
    /// `camera` feature); `None`: a camera rig is refused with a message saying so.
    pub camera: Option<Box<dyn CameraOpener>>,
    /// Run the motion check before this invocation's first episode (each robot driven
    /// a few cm and turned a little, what the tracker saw compared with what was
    /// commanded; docs/LIVE.md, "The motion check"). `true` unless the robots cannot
    /// move freely (`brids live --no-motion-check`).
    pub motion_check: bool,
}

/// How an invocation ended.
#[derive(Debug)]
pub enum LiveOutcome {
    /// Every episode is done and the reports are written.
    Complete(RunOutput),
    /// Stopped on purpose after `--episodes N`; `brids live --resume DIR` goes on.
    Paused {
        /// The run directory.
        dir: PathBuf,
    },
}

/// Starts a live run of `preset` in a new run directory `out`.
pub fn start(preset: &Preset, out: &Path, mut opts: LiveOptions) -> Result<LiveOutcome, LabError> {
    let rig_path = opts
        .rig
        .clone()
        .ok_or_else(|| LabError::Usage("brids live needs --rig RIG.toml".into()))?;
    // Recorded absolute, or as the built-in rig it is (`brids_env::shipped`).
    let rig_path = match brids_env::shipped::built_in(&rig_path) {
        Some(_) => rig_path,
        None => std::fs::canonicalize(&rig_path).map_err(|source| LabError::Io {
            path: rig_path.clone(),
            source,
        })?,
    };
    let rig = Rig::from_file(&rig_path)?;
    let exp = Experiment::new(preset)?;
    let tracker = rig.file.tracker.source;
    let world = open_world(&rig, &exp, &mut opts)?;
    let run_opts = RunOptions {
        seeds: Some(1),
        run_seed: opts.run_seed,
        threads: 1,
        checkpoint: CheckpointMode::Episode,
        stop_after_episodes: opts.episodes,
        command: opts.command,
        progress: None,
        comparisons: Some(Vec::new()),
        stop: Some(opts.stop),
    };
    let live = serde_json::to_vec_pretty(&LiveRecord {
        rig: rig_path,
        tracker: Some(tracker),
    })
    .map_err(|e| LabError::Record {
        path: LIVE_JSON.into(),
        message: e.to_string(),
    })?;
    let replicate = LiveReplicate::new(out, world, opts.motion_check);
    let result = run::run_with(
        std::slice::from_ref(preset),
        out,
        &run_opts,
        &|e: &Experiment, s: u64, r: u32, h: &Hooks| replicate.run(e, s, r, h),
        &[(LIVE_JSON, &live)],
    );
    outcome(result, out)
}

/// Continues the live run in `dir` from its last completed episode.
pub fn resume(dir: &Path, mut opts: LiveOptions) -> Result<LiveOutcome, LabError> {
    let ro = ResumeOptions {
        threads: 1,
        accept_changed_inputs: opts.accept_changed_inputs,
        command: opts.command.clone(),
        stop: Some(opts.stop.clone()),
    };
    let rig_path = match &opts.rig {
        Some(p) => p.clone(),
        None => read_live_json(dir)?.rig,
    };
    let mut pending = run::open_resume(dir, &ro)?;
    let presets = pending.presets();
    let [preset] = presets.as_slice() else {
        return Err(LabError::Usage(format!(
            "{} holds {} experiments; a live run holds one",
            dir.display(),
            presets.len()
        )));
    };
    let exp = Experiment::new(preset)?;
    let rig = Rig::from_file(&rig_path)?;
    let world = open_world(&rig, &exp, &mut opts)?;
    pending.stop_after(opts.episodes);
    let replicate = LiveReplicate::new(dir, world, opts.motion_check);
    let result = pending.run_with(None, &|e: &Experiment, s: u64, r: u32, h: &Hooks| {
        replicate.run(e, s, r, h)
    });
    outcome(result, dir)
}

pub(crate) fn read_live_json(dir: &Path) -> Result<LiveRecord, LabError> {
    let path = dir.join(LIVE_JSON);
    let text = crate::limits::read_text(&path, crate::limits::MAX_FILE_BYTES).map_err(|e| {
        LabError::RunDir {
            path: path.clone(),
            message: format!("cannot read it ({e}); is this a live run? (--rig names the rig)"),
        }
    })?;
    serde_json::from_str(&text).map_err(|e| LabError::RunDir {
        path,
        message: e.to_string(),
    })
}

fn outcome(result: Result<RunOutput, LabError>, dir: &Path) -> Result<LiveOutcome, LabError> {
    match result {
        Ok(out) => Ok(LiveOutcome::Complete(out)),
        Err(LabError::Stopped { .. }) => Ok(LiveOutcome::Paused {
            dir: dir.to_path_buf(),
        }),
        Err(e) => Err(e),
    }
}

/// The rig's drivers and tracker opened, and the live world on them (the console and
/// placement taken out of `opts`).
fn open_world(rig: &Rig, exp: &Experiment, opts: &mut LiveOptions) -> Result<LiveWorld, LabError> {
    if rig.file.tracker.source == TrackerKind::Camera && opts.camera.is_none() {
        // Before any robot's link is opened: nothing to do without the camera.
        return Err(LabError::Usage(
            brids_live::rig_open::NO_CAMERA_SUPPORT.to_string(),
        ));
    }
    let (console, placement) = (opts.console.take(), opts.placement.take());
    if rig.file.robot.len() != exp.robots() {
        return Err(LabError::Usage(format!(
            "the rig has {} robots, experiment {} needs {}",
            rig.file.robot.len(),
            exp.preset.id(),
            exp.robots()
        )));
    }
    let placement = match placement {
        Some(p) => Some(p),
        None => placement::from_rig(&rig.file.table)?,
    };
    // A person without a console presses Enter at a prompt.
    let placement = match (placement, &console) {
        (None, None) => Some(Box::new(Person::new(
            std::io::BufReader::new(std::io::stdin()),
            std::io::stderr(),
        )) as Box<dyn Placement>),
        (p, _) => p,
    };
    let parts = LiveParts {
        drivers: brids_live::rig_open::open_drivers_telling(rig, &mut |a| {
            // Before the console exists: the terminal is the only place to say it.
            eprintln!(
                "brids live: {}: opening its link, attempt {} of {} failed: {}",
                a.robot, a.attempt, a.of, a.error
            )
        })?,
        source: brids_live::rig_open::open_pose_source_with(rig, opts.camera.as_deref())?,
        placement,
        console,
        log: None,
        interrupt: opts.interrupt.clone(),
        halt: opts.halt.clone(),
    };
    let beetles = exp.preset.file.experiment.beetles;
    let mut world = LiveWorld::new(
        rig,
        exp.sim_params().clone(),
        exp.actions().clone(),
        beetles,
        parts,
    )?;
    // Where holders wait, as in the simulator (`[bandit] hold_place`).
    world.set_park(
        exp.preset
            .bandit
            .as_ref()
            .and_then(|b| b.hold_place.park_rules()),
    );
    if exp.preset.file.experiment.actor == crate::preset::Actor::Learner {
        // Episode e runs with the schedules' values after e episodes (as the learner
        // state saved after them holds: validate::check_learner_state).
        let (alpha, epsilon) = (exp.preset.learner.alpha(), exp.preset.learner.epsilon());
        let rates = (0..exp.preset.episodes() as u64)
            .map(|e| (alpha.after(e), epsilon.after(e)))
            .collect();
        world.set_rates(rates);
    }
    Ok(world)
}

/// The live world's replications: run, and on an abort recorded and run again.
struct LiveReplicate {
    dir: PathBuf,
    world: Mutex<LiveWorld>,
    motion_check: bool,
}

impl LiveReplicate {
    fn new(dir: &Path, world: LiveWorld, motion_check: bool) -> Self {
        Self {
            dir: dir.to_path_buf(),
            world: Mutex::new(world),
            motion_check,
        }
    }

    fn run(
        &self,
        exp: &Experiment,
        run_seed: u64,
        r: u32,
        hooks: &Hooks,
    ) -> Result<Vec<EpisodeRecord>, LabError> {
        let mut world = match self.world.lock() {
            Ok(w) => w,
            Err(poisoned) => {
                // A panic on another thread left the lock poisoned: halt every robot
                // (the world is whole: its guard halted before the panic went on).
                poisoned
                    .into_inner()
                    .halt("the live world's lock was poisoned");
                return Err(LabError::Usage(
                    "the live world failed in another thread; every robot was halted".into(),
                ));
            }
        };
        let log = LiveLog::append_to(&self.dir.join(LIVE_LOG), LIVE_LOG).map_err(|e| {
            world.halt(&format!("the live log could not be opened: {e}"));
            LabError::World(Box::new(e))
        })?;
        world.set_log(log);
        let result = self
            .check_motion(&mut world)
            .and_then(|()| self.episodes(&mut world, exp, run_seed, r, hooks));
        if let Err(e) = &result
            && !matches!(
                e,
                LabError::Interrupted { .. } | LabError::TooManyAborts { .. }
            )
        {
            // Not an abort (those stopped every robot already): whatever failed,
            // the lab's side too (a checkpoint that could not be written), the
            // robots stop before the error goes up.
            world.halt(&format!("the live run failed: {e}"));
        }
        result
    }

    /// The motion check, when asked for: a rig that fails it ends the invocation
    /// before any episode (the findings name what to fix); a signal during it ends
    /// the invocation as interrupted. Every robot is stopped either way.
    fn check_motion(&self, world: &mut LiveWorld) -> Result<(), LabError> {
        if !self.motion_check {
            return Ok(());
        }
        match world.check_motion() {
            Ok(_) => Ok(()),
            Err(LiveError::Aborted(_)) => Err(LabError::Interrupted {
                dir: self.dir.clone(),
            }),
            Err(e) => Err(LabError::World(Box::new(e))),
        }
    }

    /// The replication's episodes, an aborted one recorded and run again.
    fn episodes(
        &self,
        world: &mut LiveWorld,
        exp: &Experiment,
        run_seed: u64,
        r: u32,
        hooks: &Hooks,
    ) -> Result<Vec<EpisodeRecord>, LabError> {
        let slot = world.learner_slot();
        let mut in_a_row = 0;
        loop {
            let done = completed(hooks)?;
            world.set_progress(
                exp.preset.id(),
                done as u32 + 1,
                exp.preset.episodes() as u32,
            );
            let err = match exp.run_replication_in(&mut *world, run_seed, r, hooks, Some(&slot)) {
                Ok(records) => return Ok(records),
                Err(LabError::World(e)) => e,
                Err(e) => return Err(e),
            };
            let Some(LiveError::Aborted(a)) = err.downcast_ref::<LiveError>() else {
                return Err(LabError::World(err));
            };
            self.record(exp, run_seed, r, hooks, a)?;
            if a.kind.stops_the_run() {
                return Err(LabError::Interrupted {
                    dir: self.dir.clone(),
                });
            }
            // In a row: an episode completed between two aborts starts the count again
            // (before, every abort of the replication counted, so three aborts among
            // 30 completed episodes ended the run as "in a row").
            if completed(hooks)? > done {
                in_a_row = 0;
            }
            in_a_row += 1;
            if in_a_row >= MAX_ABORTS_IN_A_ROW {
                return Err(LabError::TooManyAborts {
                    dir: self.dir.clone(),
                    aborts: in_a_row,
                    last: a.detail.clone(),
                });
            }
        }
    }

    /// Writes the abort of the episode after the checkpoint's last one.
    fn record(
        &self,
        exp: &Experiment,
        run_seed: u64,
        r: u32,
        hooks: &Hooks,
        a: &Aborted,
    ) -> Result<(), LabError> {
        let done = completed(hooks)?;
        let beetle = exp.preset.beetle_of_episode.get(done).copied().unwrap_or(0);
        aborted::append(
            &self.dir,
            AbortRecord {
                experiment: exp.preset.id().to_string(),
                replication: r,
                seed: seeds::replication_seed(run_seed, exp.preset.id(), r),
                episode: done as u32 + 1,
                beetle: beetle as u32 + 1,
                iterations: a.iteration,
                time_s: (a.time_s * 1e3).round() / 1e3,
                reason: a.kind,
                detail: a.detail.clone(),
            },
        )
    }
}

/// Episodes the replication's checkpoint holds.
fn completed(hooks: &Hooks) -> Result<usize, LabError> {
    let csv = hooks
        .checkpoint_dir
        .as_ref()
        .map(|d| d.join("episodes.csv"))
        .filter(|p| p.is_file());
    Ok(match csv {
        Some(p) => record::read_episodes_csv(&p)?.len(),
        None => 0,
    })
}
