//! What the console shows each control period: [`ConsoleView`], built by the host loop
//! from what it already holds (the pose board, the drivers' health, the tracker's
//! statistics, the safety state, the observer's targets, the actor's rates).

use crate::Pose;
use crate::driver::Health;
use crate::observe::Target;
use crate::safety::{State, StopReason};
use crate::sercom::Battery;
use brids_geom::Vec2;
use std::time::Instant;

/// Everything the operator sees at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct ConsoleView {
    /// Seconds since the host loop started (the live log's `t_s`).
    pub t_s: f64,
    /// The experiment or preset being run (`paper-b`).
    pub experiment: String,
    /// Which episode of how many.
    pub episode: EpisodeProgress,
    /// The target beetle's index (`0..beetles`); every console shows it 1-based, as the
    /// preset's `beetle_order`, episodes.csv and aborted.csv number beetles.
    pub beetle: usize,
    /// The iteration within the episode (0 before the first decision).
    pub iteration: u32,
    /// The iteration cap, if the experiment has one.
    pub max_iterations: Option<u32>,
    /// What the host loop is doing.
    pub phase: Phase,
    /// The platform's width, cm (the arena's).
    pub arena_width_cm: f64,
    /// The platform's height, cm.
    pub arena_height_cm: f64,
    /// Each robot, in rig order.
    pub robots: Vec<RobotStatus>,
    /// The beetle's latest pose, if it was ever seen.
    pub beetle_pose: Option<Seen>,
    /// The beetle's field (area index) and its sub-goal, cm, when known.
    pub subgoal: Option<Subgoal>,
    /// The reward of the last completed iteration (None before the first).
    pub last_reward: Option<f64>,
    /// The exploration rate ε of this episode (learners only).
    pub epsilon: Option<f64>,
    /// The learning rate α of this episode (learners only).
    pub alpha: Option<f64>,
    /// The tracker's health.
    pub tracker: TrackerStatus,
    /// The safety state machine's state (its stop reason when stopped).
    pub safety: State,
}

impl ConsoleView {
    /// Why everything stopped, if it did.
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.safety.stop_reason()
    }
}

/// Episode k of N, 1-based (`index` runs `1..=of`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EpisodeProgress {
    /// This episode, from 1.
    pub index: u32,
    /// How many the experiment has.
    pub of: u32,
}

/// What the host loop is doing within an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Phase {
    /// Nothing started yet.
    #[default]
    Idle,
    /// Robots drive to their action points.
    Travel,
    /// Robots turn in place to face the beetle.
    Aim,
    /// Pumps are on.
    Spray,
    /// Everything still; the beetle's response is watched.
    Observe,
    /// Between episodes: the person at the table places this beetle, then confirms.
    WaitingForPlacement {
        /// The beetle to place (0-based; shown 1-based).
        beetle: usize,
    },
    /// The operator paused: robots stopped, pumps off, the iteration resumes on Resume.
    Paused,
    /// Everything stopped (safety, the operator, a signal); see [`ConsoleView::safety`].
    Stopped,
}

impl Phase {
    /// The word the plain console and the status pane use (`travel`, `waiting`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Travel => "travel",
            Phase::Aim => "aim",
            Phase::Spray => "spray",
            Phase::Observe => "observe",
            Phase::WaitingForPlacement { .. } => "waiting",
            Phase::Paused => "paused",
            Phase::Stopped => "stopped",
        }
    }
}

/// A tracked pose and how old it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// The pose, with its quality flag (arena cm).
    pub pose: Pose,
    /// Seconds since it arrived at the host.
    pub age_s: f64,
    /// Older than the rig's `tracking_stale_ms`: not to be trusted.
    pub stale: bool,
}

impl Seen {
    /// Where, cm.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.pose.x_cm, self.pose.y_cm)
    }
}

/// The beetle's field (area index in the arena file) and that field's sub-goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Subgoal {
    /// The area index.
    pub field: usize,
    /// The sub-goal, cm.
    pub at_cm: Vec2,
}

/// One robot as the operator sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotStatus {
    /// The rig's robot id.
    pub id: u32,
    /// Its latest good pose, if it was ever seen.
    pub pose: Option<Seen>,
    /// What its learner sees and chose this iteration (None for non-learning actors
    /// or before the first decision).
    pub learner: Option<LearnerStatus>,
    /// Where it is sent this iteration (the chosen action's point, or its replacement).
    pub target: Option<Target>,
    /// Its pump is on.
    pub pumping: bool,
    /// Its link.
    pub link: LinkStatus,
}

/// One robot's learner at this iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnerStatus {
    /// The state index the learner encoded the beetle's situation as.
    pub state: usize,
    /// The action (point index in the action set) it chose.
    pub action: usize,
    /// The chosen action was a random (exploring) one, not the greedy one, if known.
    pub explored: Option<bool>,
    /// Q of the chosen action before the update, if the learner reports it.
    pub q: Option<f64>,
}

/// What the actor last reported, for the console: written by the lab's actor wrapper
/// (`brids_lab::live_run`) after each choice and each learning step, read by the live
/// world whenever it builds a [`ConsoleView`]. The world never sees the actor itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LearnerReport {
    /// Per robot (rig order): its state, chosen action and Q; `None` for actors that
    /// do not learn, or before the first choice.
    pub robots: Vec<Option<LearnerStatus>>,
    /// The last iteration's reward (the mean of the robots' ρ), once there is one.
    pub last_reward: Option<f64>,
}

/// The shared, thread-safe slot a [`LearnerReport`] is passed through.
pub type LearnerSlot = std::sync::Arc<std::sync::Mutex<LearnerReport>>;

/// A robot link's health, as ages rather than instants so a view can be printed and
/// compared.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkStatus {
    /// Seconds since the robot last answered (None: never answered).
    pub last_reply_age_s: Option<f64>,
    /// Failed commands since the last acknowledged one.
    pub failures_in_a_row: u32,
    /// Commands written so far.
    pub commands: u64,
    /// Commands acknowledged so far.
    pub acknowledged: u64,
    /// The last battery reading, if one was taken.
    pub battery: Option<Battery>,
}

impl LinkStatus {
    /// The status of a driver's [`Health`] at `now`, with its last battery reading.
    pub fn from_health(health: &Health, now: Instant, battery: Option<Battery>) -> Self {
        Self {
            last_reply_age_s: health
                .last_reply
                .map(|t| now.saturating_duration_since(t).as_secs_f64()),
            failures_in_a_row: health.failures_in_a_row,
            commands: health.commands,
            acknowledged: health.acknowledged,
            battery,
        }
    }
}

/// The tracker's health.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrackerStatus {
    /// Poses (or frames) received per second over the last second or so.
    pub fps: f64,
    /// Datagrams or lines that did not decode, so far (`SourceStats::malformed`).
    pub malformed: u64,
    /// Frames dropped as out of order, so far.
    pub dropped: u64,
    /// Poses not good enough to use, so far (`PoseBoard::untrusted`).
    pub untrusted: u64,
    /// Poses of markers the rig does not know, so far.
    pub unknown_markers: u64,
    /// Some robot's or the beetle's pose is older than the rig's limit.
    pub stale: bool,
    /// The last decoding error, if any.
    pub last_error: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn link_status_turns_the_last_reply_into_an_age() {
        let t0 = Instant::now();
        let mut h = Health::default();
        assert_eq!(LinkStatus::from_health(&h, t0, None).last_reply_age_s, None);
        h.ok(t0);
        h.failed();
        let now = t0 + Duration::from_millis(250);
        let battery = Battery {
            raw: 3800,
            percent: Some(80),
        };
        let s = LinkStatus::from_health(&h, now, Some(battery));
        assert!((s.last_reply_age_s.unwrap() - 0.25).abs() < 1e-9);
        // One ok then one failure: 2 commands, 1 acknowledged, 1 failure in a row.
        assert_eq!((s.commands, s.acknowledged, s.failures_in_a_row), (2, 1, 1));
        assert_eq!(s.battery, Some(battery));
    }
}
