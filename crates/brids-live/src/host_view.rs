//! What the live world shows the operator console each control period: a
//! [`ConsoleView`] built from what the host loop already holds (the pose board, the
//! drivers' health, the tracker's counts, the safety state, the targets).

use crate::driver::RobotDriver;
use crate::observe::Target;
use crate::operator::LearnerReport;
use crate::operator::{
    ConsoleView, EpisodeProgress, LinkStatus, Phase, RobotStatus, Seen, Subgoal, TrackerStatus,
};
use crate::pose_board::PoseBoard;
use crate::pose_source::SourceStats;
use crate::safety::State;
use brids_env::Arena;
use std::time::Instant;

/// Poses per second measured over windows of about a second.
#[derive(Debug, Clone)]
pub struct Rate {
    since: Instant,
    count_then: u64,
    per_s: f64,
}

impl Default for Rate {
    fn default() -> Self {
        Self {
            since: Instant::now(),
            count_then: 0,
            per_s: 0.0,
        }
    }
}

impl Rate {
    /// The rate given the running count `count` now.
    pub fn update(&mut self, count: u64) -> f64 {
        let dt = self.since.elapsed().as_secs_f64();
        if dt >= 1.0 {
            self.per_s = count.saturating_sub(self.count_then) as f64 / dt;
            self.count_then = count;
            self.since = Instant::now();
        }
        self.per_s
    }
}

/// Everything a view is made of, borrowed from the world.
pub struct ViewParts<'a> {
    /// Seconds since the host loop started.
    pub t_s: f64,
    /// The host loop's epoch (for pose ages).
    pub epoch: Instant,
    /// The experiment's id.
    pub experiment: &'a str,
    /// Episode k of N.
    pub episode: EpisodeProgress,
    /// The target beetle (0-based).
    pub beetle: usize,
    /// Iterations completed.
    pub iteration: u32,
    /// The iteration cap.
    pub max_iterations: u32,
    /// What the loop does.
    pub phase: Phase,
    /// The arena.
    pub arena: &'a Arena,
    /// The beetle's field, when an episode runs.
    pub field: Option<usize>,
    /// The board, when an episode runs.
    pub board: Option<&'a PoseBoard>,
    /// Robot ids, rig order.
    pub ids: &'a [u32],
    /// The drivers.
    pub drivers: &'a [Box<dyn RobotDriver + Send>],
    /// This iteration's targets (empty between iterations).
    pub targets: &'a [Target],
    /// Pumps on.
    pub pumping: bool,
    /// The tracker's counts.
    pub stats: &'a SourceStats,
    /// Poses per second.
    pub fps: f64,
    /// The safety state.
    pub safety: State,
    /// No good pose for longer than this is stale, s.
    pub stale_s: f64,
    /// This episode's (α, ε), for learners.
    pub rates: Option<(f64, f64)>,
    /// What the actor last reported.
    pub learner: &'a LearnerReport,
}

/// The view.
pub fn console_view(p: &ViewParts) -> ConsoleView {
    let now = Instant::now();
    let age = |at: Option<f64>| at.map(|a| (p.t_s - a).max(0.0));
    let (robot_views, beetle_view) = match p.board {
        Some(b) => {
            let replies: Vec<_> = p.drivers.iter().map(|d| d.health().last_reply).collect();
            let (r, b) = b.views(p.epoch, &replies);
            (Some(r), Some(b))
        }
        None => (None, None),
    };
    let seen = |pose: Option<crate::Pose>, at: Option<f64>| {
        let age_s = age(at)?;
        Some(Seen {
            pose: pose?,
            age_s,
            stale: age_s > p.stale_s,
        })
    };
    let robots: Vec<RobotStatus> = (0..p.ids.len())
        .map(|k| RobotStatus {
            id: p.ids[k],
            pose: seen(
                p.board.and_then(|b| b.robot(k)),
                robot_views.as_ref().and_then(|v| v[k].last_pose_s),
            ),
            learner: p.learner.robots.get(k).copied().flatten(),
            target: p.targets.get(k).copied(),
            pumping: p.pumping,
            link: LinkStatus::from_health(&p.drivers[k].health(), now, None),
        })
        .collect();
    let beetle_pose = seen(
        p.board.and_then(|b| b.beetle()),
        beetle_view.and_then(|v| v.last_pose_s),
    );
    let stale = robots
        .iter()
        .map(|r| r.pose)
        .chain([beetle_pose])
        .any(|s| s.is_none_or(|s| s.stale));
    ConsoleView {
        t_s: p.t_s,
        experiment: p.experiment.to_string(),
        episode: p.episode,
        beetle: p.beetle,
        iteration: p.iteration,
        max_iterations: Some(p.max_iterations),
        phase: p.phase,
        arena_width_cm: p.arena.width_cm(),
        arena_height_cm: p.arena.height_cm(),
        robots,
        beetle_pose,
        subgoal: p.field.map(|field| Subgoal {
            field,
            at_cm: p.arena.subgoal(field),
        }),
        last_reward: p.learner.last_reward,
        epsilon: p.rates.map(|r| r.1),
        alpha: p.rates.map(|r| r.0),
        tracker: TrackerStatus {
            fps: p.fps,
            malformed: p.stats.malformed,
            dropped: p.stats.out_of_order,
            untrusted: p.board.map_or(0, |b| b.untrusted),
            unknown_markers: p.board.map_or(0, |b| b.unknown_markers),
            stale: p.board.is_some() && stale,
            last_error: p.stats.last_error.clone(),
        },
        safety: p.safety,
    }
}
