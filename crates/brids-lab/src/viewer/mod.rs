//! Seeing what happened: one episode as an SVG picture with a strip of frames
//! ([`episode_svg`]), a self-contained HTML replay ([`replay_html`]), what a learner
//! learned ([`policy_svg`]) and a run directory's `index.html` ([`index_html`]).
//! docs/VIEWER.md is the user's guide.
//!
//! An episode to look at comes from a run directory or a preset, re-simulated
//! deterministically from its seed ([`record_episode`], [`run_dir_episode`]), or from a
//! trace CSV with an optional iterations CSV ([`EpisodeView::from_files`]).

mod draw;
pub mod episode_svg;
pub mod index_html;
mod iteration;
pub mod policy_svg;
mod recorder;
pub mod replay_html;
pub mod snapshot_svg;
pub mod trace;

pub use iteration::{
    IterationRecord, LearnerView, RobotIteration, end_reason_named, iterations_csv,
    iterations_header, parse_iterations_csv, read_iterations_csv,
};
pub use recorder::Recorder;

use crate::Experiment;
use crate::preset::Preset;
use crate::record::EpisodeRecord;
use crate::{LabError, run};
use brids_env::{Arena, EndReason};
use brids_geom::ActionSet;
use brids_learn::{BanditState, LearnerState, StateEncoding};
use brids_sim::Trajectory;
use brids_sim::trajectory::TrajPhase;
use std::path::Path;

/// One episode re-simulated with everything recorded.
#[derive(Debug, Clone)]
pub struct RecordedEpisode {
    /// Its `episodes.csv` row.
    pub record: EpisodeRecord,
    /// The arena it ran in.
    pub arena: Arena,
    /// The action set of its actors.
    pub actions: ActionSet,
    /// Every control step.
    pub trajectory: Trajectory,
    /// Every iteration.
    pub iterations: Vec<IterationRecord>,
    /// The learner state after the episode (after sharing and the decay of α and ε);
    /// `None` for scripted actors.
    pub learner: Option<LearnerState>,
    /// The bandit's state after the episode, for a bandit actor.
    pub bandit: Option<BanditState>,
    /// The learner's state encoding (to name states).
    pub encoding: StateEncoding,
}

/// Re-runs episodes 1..=`episode` of replication `replication` of `preset` under
/// `run_seed` and returns the last one recorded.
pub fn record_episode(
    preset: &Preset,
    run_seed: u64,
    replication: u32,
    episode: usize,
) -> Result<RecordedEpisode, LabError> {
    if episode == 0 || episode > preset.episodes() {
        return Err(LabError::Usage(format!(
            "--episode {episode} is not in 1..={} (the preset's episodes)",
            preset.episodes()
        )));
    }
    Experiment::new(preset)?.record_episode(run_seed, replication, episode)
}

/// [`record_episode`] for each of `episodes` (numbers from 1), in one pass over the
/// replication: `each` gets every wanted episode's number and recording (ascending,
/// once each) as it is recorded.
pub fn record_episodes(
    preset: &Preset,
    run_seed: u64,
    replication: u32,
    episodes: &[usize],
    each: impl FnMut(usize, RecordedEpisode) -> Result<(), LabError>,
) -> Result<(), LabError> {
    Experiment::new(preset)?.record_episodes(run_seed, replication, episodes, each)
}

/// The preset of experiment `id` in a run (the only one when `id` is `None`).
pub fn run_preset<'p>(
    dir: &Path,
    presets: &'p [Preset],
    id: Option<&str>,
) -> Result<&'p Preset, LabError> {
    let ids = || {
        presets
            .iter()
            .map(Preset::id)
            .collect::<Vec<_>>()
            .join(", ")
    };
    match id {
        Some(id) => presets
            .iter()
            .find(|p| p.id() == id)
            .ok_or_else(|| LabError::RunDir {
                path: dir.to_path_buf(),
                message: format!("no experiment `{id}` (has: {})", ids()),
            }),
        None if presets.len() == 1 => Ok(&presets[0]),
        None => Err(LabError::Usage(format!(
            "{} holds several experiments ({}); name one with --experiment",
            dir.display(),
            ids()
        ))),
    }
}

/// Episode `episode` of replication `replication` of experiment `experiment` of the run in
/// `dir`, re-simulated from the run's resolved configuration and seed, with the row the
/// run recorded for it (when that replication has finished), so that a caller can check
/// that this build replays the run faithfully.
pub fn run_dir_episode(
    dir: &Path,
    experiment: Option<&str>,
    replication: u32,
    episode: usize,
) -> Result<(RecordedEpisode, Option<EpisodeRecord>), LabError> {
    let (manifest, presets) = run::load_run(dir)?;
    let preset = run_preset(dir, &presets, experiment)?;
    let seeds = manifest
        .experiments
        .iter()
        .find(|e| e.id == preset.id())
        .map_or(0, |e| e.seeds);
    if replication as usize >= seeds {
        return Err(LabError::Usage(format!(
            "--replication {replication} is not in 0..{seeds} (experiment {} ran {seeds} replications)",
            preset.id()
        )));
    }
    // The saved rows first: a damaged file is refused before anything is simulated.
    let saved = run::replication_records(dir, &manifest, &presets, preset.id(), replication)?
        .and_then(|rows| rows.into_iter().find(|r| r.episode as usize == episode));
    let rec = record_episode(preset, manifest.run_seed, replication, episode)?;
    Ok((rec, saved))
}

/// The policy a learner experiment of the run in `dir` had learned after episode
/// `episode` (default: its last) of replication `replication`, re-simulated. Without
/// `experiment`, the run's only learner experiment.
pub fn run_dir_policy(
    dir: &Path,
    experiment: Option<&str>,
    replication: u32,
    episode: Option<usize>,
) -> Result<policy_svg::Policy, LabError> {
    let (_, presets) = run::load_run(dir)?;
    let learners: Vec<&Preset> = presets
        .iter()
        .filter(|p| p.file.experiment.actor.learns())
        .collect();
    let id = match (experiment, learners.as_slice()) {
        (Some(id), _) => id,
        (None, [one]) => one.id(),
        (None, _) => {
            return Err(LabError::Usage(format!(
                "{} holds {} learner experiments ({}); name one with --experiment",
                dir.display(),
                learners.len(),
                learners
                    .iter()
                    .map(|p| p.id())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    };
    let preset = run_preset(dir, &presets, Some(id))?;
    let e = episode.unwrap_or(preset.episodes());
    let (rec, _) = run_dir_episode(dir, Some(id), replication, e)?;
    rec.policy(format!(
        "{id}, replication {replication}, after episode {e}"
    ))
    .ok_or_else(|| {
        LabError::Usage(format!(
            "experiment {id} is a scripted {}, which learns nothing",
            preset.file.experiment.actor.name()
        ))
    })
}

/// What the pictures and the replay draw: an episode with its arena and iterations.
#[derive(Debug, Clone)]
pub struct EpisodeView {
    /// A title naming the episode.
    pub title: String,
    /// The arena.
    pub arena: Arena,
    /// The action set, when known (to name actions).
    pub actions: Option<ActionSet>,
    /// The learner's state encoding, when a learner acted (to name states).
    pub encoding: Option<StateEncoding>,
    /// Every control step.
    pub trajectory: Trajectory,
    /// Every iteration.
    pub iterations: Vec<IterationRecord>,
    /// The iterations were estimated from the trace alone (no actions, rewards, α, ε).
    pub derived: bool,
}

impl RecordedEpisode {
    /// The policy the learner held after this episode, titled `title`; `None` for a
    /// scripted actor.
    pub fn policy(&self, title: String) -> Option<policy_svg::Policy> {
        let names = || self.arena.areas().iter().map(|a| a.name.clone()).collect();
        if let Some(b) = &self.bandit {
            return Some(policy_svg::Policy::of_bandit(title, b, names()));
        }
        let state = self.learner.as_ref()?;
        Some(policy_svg::Policy {
            title,
            encoding: self.encoding,
            actions: self.actions.clone(),
            q: state.q().clone(),
            field_names: self.arena.areas().iter().map(|a| a.name.clone()).collect(),
            episodes_completed: state.episodes_completed(),
            values: policy_svg::PolicyValues::Q,
            robot_names: Vec::new(),
            note: None,
        })
    }

    /// The view of this episode.
    pub fn view(&self) -> EpisodeView {
        let r = &self.record;
        EpisodeView {
            title: format!(
                "{} · replication {} · episode {} · beetle {}",
                r.experiment, r.replication, r.episode, r.beetle
            ),
            arena: self.arena.clone(),
            actions: Some(self.actions.clone()),
            encoding: self.learner.as_ref().map(|_| self.encoding),
            trajectory: self.trajectory.clone(),
            iterations: self.iterations.clone(),
            derived: false,
        }
    }
}

impl EpisodeView {
    /// A view of a trace CSV, with its iterations CSV when given (else estimated from the
    /// trace), drawn on `arena`.
    pub fn from_files(
        trace: &Path,
        iterations: Option<&Path>,
        arena: Arena,
    ) -> Result<EpisodeView, LabError> {
        let trajectory = trace::read_trace_csv(trace)?;
        let n_iter = trajectory.frames.last().map_or(0, |f| f.iteration) as usize;
        let (iters, derived) = match iterations {
            Some(p) => {
                let it = read_iterations_csv(p)?;
                let robots = it.first().map_or(trajectory.n_robots, |i| i.robots.len());
                if it.len() != n_iter || robots != trajectory.n_robots {
                    return Err(LabError::Malformed {
                        path: p.to_path_buf(),
                        line: 0,
                        message: format!(
                            "{} iterations of {robots} robots, but the trace {} has {n_iter} iterations of {} robots",
                            it.len(),
                            trace.display(),
                            trajectory.n_robots
                        ),
                    });
                }
                (it, false)
            }
            None => (derive_iterations(&trajectory, &arena), true),
        };
        let name = trace
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(EpisodeView {
            title: name,
            arena,
            actions: None,
            encoding: None,
            trajectory,
            iterations: iters,
            derived,
        })
    }

    /// Why the episode ended, when known.
    pub fn end(&self) -> Option<EndReason> {
        self.iterations.last().and_then(|i| i.end)
    }

    /// The episode's length, s.
    pub fn duration_s(&self) -> f64 {
        self.trajectory.frames.last().map_or(0.0, |f| f.time_s)
    }

    /// "success after 31 iterations, 412 s", or the like.
    pub fn outcome(&self) -> String {
        let what = match self.end() {
            Some(EndReason::Success) => "success".to_string(),
            Some(r) => format!("failure ({})", r.name().replace('_', " ")),
            None => "ended (reason not in the trace)".to_string(),
        };
        format!(
            "{what} after {} iterations, {:.0} s",
            self.iterations.len(),
            self.duration_s()
        )
    }
}

/// Iterations estimated from a trace alone: start, travel and spray times from the
/// phases, each robot's point where its travel ended, field and sub-goal from the
/// arena, and the end from the beetle's last pose (success, restricted zone, left the
/// platform; a limit cannot be told from a trace). No actions, rewards, α or ε.
pub fn derive_iterations(traj: &Trajectory, arena: &Arena) -> Vec<IterationRecord> {
    let frames = &traj.frames;
    let mut out = Vec::new();
    let mut field = 0;
    for (s, e) in iteration_spans(traj) {
        let start = &frames[s];
        let travel_end = (s + 1..e)
            .take_while(|&i| frames[i].phase == TrajPhase::Travel)
            .last()
            .unwrap_or(s);
        let beetle = start.beetles[0].pose;
        field = arena.area_of(beetle.pos).unwrap_or(field);
        let robots = frames[travel_end]
            .robots
            .iter()
            .map(|r| RobotIteration {
                action: None,
                point: r.pose.pos,
                clamped: false,
                arrived: true,
                reward: None,
                e_cm: None,
            })
            .collect();
        let t_s = frames[travel_end].time_s;
        out.push(IterationRecord {
            iteration: out.len() as u32,
            start_s: start.time_s,
            travel_s: t_s - start.time_s,
            spray_s: frames[e].time_s - t_s,
            field,
            subgoal: arena.subgoal(field),
            beetle,
            state: None,
            alpha: None,
            epsilon: None,
            d_cm: None,
            shocks: 0,
            end: None,
            robots,
        });
    }
    if let (Some(last), Some(f)) = (out.last_mut(), frames.last()) {
        let p = f.beetles[0].pose.pos;
        last.end = if arena.in_goal(p) {
            Some(EndReason::Success)
        } else if arena.in_restricted(p) {
            Some(EndReason::RestrictedZone)
        } else if !arena.on_platform(p) {
            Some(EndReason::LeftPlatform)
        } else {
            None
        };
    }
    out
}

/// Each iteration's frames as (first, last) indices, both inclusive: from the frame the
/// iteration starts at (the `start` frame or the previous iteration's `end`) to its own
/// `end` frame.
pub fn iteration_spans(traj: &Trajectory) -> Vec<(usize, usize)> {
    let starts: Vec<usize> = (0..traj.frames.len())
        .filter(|&i| matches!(traj.frames[i].phase, TrajPhase::Start | TrajPhase::End))
        .collect();
    starts.windows(2).map(|w| (w[0], w[1])).collect()
}
