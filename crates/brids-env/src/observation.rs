//! What a world tells the agents: poses at an instant, the observation at the start of an
//! iteration, the outcome of an iteration, and how an episode ended (docs/PAPER.md §5, §9).
//!
//! One type per concept, for every world: the simulator fills them from its state, the
//! live platform from the camera.

use brids_geom::{Pose, Vec2};
use serde::{Deserialize, Serialize};

/// What the camera and host computer know of one beetle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeetleObs {
    /// Position (cm) and heading (rad).
    pub pose: Pose,
    /// The area (field) holding it, 0-based, as of the last iteration boundary; when it
    /// stood in no area then (on a gap of a user arena), the last area it was seen in
    /// ([`crate::Arena::field_after`]).
    pub field: usize,
    /// The sub-goal of that field (Algorithm 3), cm.
    pub subgoal: Vec2,
}

/// Everything's pose at one instant. Beetle 0 is the target the robots entice and the
/// actions refer to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Episode time, s.
    pub time_s: f64,
    /// Every beetle; at least one (the target).
    pub beetles: Vec<BeetleObs>,
    /// Every robot's pose, robot k at index k.
    pub robots: Vec<Pose>,
}

impl Snapshot {
    /// The target beetle (beetle 0), or `None` in a snapshot without beetles (which a
    /// world never produces; a hand-built one may be wrong).
    pub fn target(&self) -> Option<&BeetleObs> {
        self.beetles.first()
    }
}

/// The observation at the start of an iteration (after `reset`, or at t_e of the
/// previous iteration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Poses now.
    pub now: Snapshot,
    /// Static feasibility per robot and action ([`crate::ActionRules`]): the action
    /// point around the target is on the platform, clear of walls, outside restricted
    /// zones and in the beetle's line of sight. The rows are equal for all robots; the
    /// separation between robots' points ([`crate::Separation`]) is left to whoever
    /// chooses, in robot order.
    pub feasible: Vec<Vec<bool>>,
    /// Iterations completed in this episode.
    pub iteration: u32,
}

/// Why the task itself ended (Gymnasium's `terminated`): a learner's last target is the
/// reward alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The target beetle reached the final goal zone.
    Success,
    /// The target beetle entered a restricted zone.
    RestrictedZone,
    /// The target beetle left the platform (only without outer walls).
    LeftPlatform,
}

/// Which limit cut the episode short (Gymnasium's `truncated`): a learner still
/// bootstraps from the last state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Truncation {
    /// The iteration cap was reached.
    IterationCap,
    /// The episode time cap was reached.
    TimeCap,
    /// The beetle moved too little for too many iterations.
    Exhausted,
}

/// Where an episode stands after a step: one value, so that "terminated and truncated"
/// or "ended without a reason" cannot be said.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The episode goes on.
    Running,
    /// The task ended.
    Terminated(Termination),
    /// A limit ended the episode.
    Truncated(Truncation),
}

impl Status {
    /// True while the episode goes on.
    pub fn is_running(self) -> bool {
        self == Status::Running
    }

    /// True when the task ended (the learner's terminal step).
    pub fn is_terminated(self) -> bool {
        matches!(self, Status::Terminated(_))
    }

    /// True when a limit ended the episode.
    pub fn is_truncated(self) -> bool {
        matches!(self, Status::Truncated(_))
    }

    /// How the episode ended, or `None` while it runs.
    pub fn end_reason(self) -> Option<EndReason> {
        match self {
            Status::Running => None,
            Status::Terminated(t) => Some(t.into()),
            Status::Truncated(t) => Some(t.into()),
        }
    }
}

/// How an episode ended, flat, as records write it (`episodes.csv`'s `reason` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The target beetle reached the final goal zone (terminated).
    Success,
    /// The target beetle entered a restricted zone (terminated).
    RestrictedZone,
    /// The target beetle left the platform (terminated).
    LeftPlatform,
    /// The iteration cap was reached (truncated).
    IterationCap,
    /// The episode time cap was reached (truncated).
    TimeCap,
    /// The beetle moved too little for too many iterations (truncated).
    Exhausted,
}

impl From<Termination> for EndReason {
    fn from(t: Termination) -> Self {
        match t {
            Termination::Success => EndReason::Success,
            Termination::RestrictedZone => EndReason::RestrictedZone,
            Termination::LeftPlatform => EndReason::LeftPlatform,
        }
    }
}

impl From<Truncation> for EndReason {
    fn from(t: Truncation) -> Self {
        match t {
            Truncation::IterationCap => EndReason::IterationCap,
            Truncation::TimeCap => EndReason::TimeCap,
            Truncation::Exhausted => EndReason::Exhausted,
        }
    }
}

impl EndReason {
    /// Every reason, in declaration order.
    pub const ALL: [EndReason; 6] = [
        EndReason::Success,
        EndReason::RestrictedZone,
        EndReason::LeftPlatform,
        EndReason::IterationCap,
        EndReason::TimeCap,
        EndReason::Exhausted,
    ];

    /// True for success.
    pub fn is_success(self) -> bool {
        self == EndReason::Success
    }

    /// True for the reasons that end the task itself (success, restricted zone, left
    /// platform); the others are limits.
    pub fn is_terminal(self) -> bool {
        matches!(self.status(), Status::Terminated(_))
    }

    /// The status this reason ends an episode with.
    pub fn status(self) -> Status {
        match self {
            EndReason::Success => Status::Terminated(Termination::Success),
            EndReason::RestrictedZone => Status::Terminated(Termination::RestrictedZone),
            EndReason::LeftPlatform => Status::Terminated(Termination::LeftPlatform),
            EndReason::IterationCap => Status::Truncated(Truncation::IterationCap),
            EndReason::TimeCap => Status::Truncated(Truncation::TimeCap),
            EndReason::Exhausted => Status::Truncated(Truncation::Exhausted),
        }
    }

    /// The word records use (`success`, `restricted_zone`, ...).
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Success => "success",
            EndReason::RestrictedZone => "restricted_zone",
            EndReason::LeftPlatform => "left_platform",
            EndReason::IterationCap => "iteration_cap",
            EndReason::TimeCap => "time_cap",
            EndReason::Exhausted => "exhausted",
        }
    }
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of one iteration: robots travel to their action points (start to t_s),
/// then the pumps blow (t_s to t_e).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// At t_s: travel over, pumps on (if the episode ended during travel, t_s = t_e).
    /// Fields and sub-goals are those the iteration started with.
    pub t_s: Snapshot,
    /// The observation at t_e (pumps off, or the moment the episode ended), with the
    /// fields updated for the next iteration: `observation.now` is the t_e snapshot.
    pub observation: Observation,
    /// Running, terminated or truncated, with the reason.
    pub status: Status,
    /// Travel time, s (t_s minus the iteration's start).
    pub travel_s: f64,
    /// Spray time, s (t_e − t_s; shorter than planned when the episode ended).
    pub spray_s: f64,
    /// The action point each robot drove to, cm.
    pub targets: Vec<Vec2>,
    /// Per robot: its action was infeasible and was replaced (the world's own rule).
    pub clamped: Vec<bool>,
    /// Per robot: it reached its point before the travel time limit.
    pub arrived: Vec<bool>,
    /// Robot–beetle contacts (shocks) during the iteration.
    pub shocks: u32,
}

impl Step {
    /// The snapshot at t_e.
    pub fn t_e(&self) -> &Snapshot {
        &self.observation.now
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_reasons_round_trip_through_status_and_keep_their_record_words() {
        for r in EndReason::ALL {
            assert_eq!(r.status().end_reason(), Some(r));
            // serde and `name` agree, so records read back what they wrote.
            let json = serde_json_like(r);
            assert_eq!(json, r.name());
        }
        assert_eq!(Status::Running.end_reason(), None);
        assert!(EndReason::Success.is_terminal() && EndReason::LeftPlatform.is_terminal());
        assert!(!EndReason::Exhausted.is_terminal() && !EndReason::TimeCap.is_terminal());
    }

    /// The serde word of a unit variant, through the toml serializer (a dependency we
    /// already have): `v = "word"`.
    fn serde_json_like(r: EndReason) -> String {
        #[derive(Serialize)]
        struct W {
            v: EndReason,
        }
        let t = toml::to_string(&W { v: r }).unwrap();
        t.trim()
            .trim_start_matches("v = ")
            .trim_matches('"')
            .to_string()
    }
}
