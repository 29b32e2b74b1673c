//! Why a live episode was aborted: a safety stop or the operator's decision. An aborted
//! episode is not a learner failure: the lab records it apart (docs/LIVE.md, "Aborted
//! episodes") and the learner keeps the state saved after the last completed episode.

use crate::safety::StopReason;
use serde::{Deserialize, Serialize};

/// The kind of an abort, as records write it (`aborted.csv`'s `reason` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AbortKind {
    /// No good pose of a robot or the beetle for too long.
    StaleTracking,
    /// A robot left the platform.
    OffPlatform,
    /// A robot came closer to the beetle than the rig allows.
    TooCloseToBeetle,
    /// A robot stopped answering.
    SilentLink,
    /// A command to a robot failed.
    LinkFailed,
    /// The operator's stop key.
    OperatorStop,
    /// Ctrl-C or SIGTERM.
    Signal,
    /// The host loop persistently could not hold the rig's time scale and control
    /// rate ([`crate::lateness`]): robots drove on unwatched between periods.
    HostTooSlow,
    /// The operator aborted the episode: the beetle is exhausted.
    BeetleExhausted,
    /// The operator aborted the episode: the beetle hid.
    BeetleHid,
    /// The operator aborted the episode for another reason (see the detail).
    Other,
}

impl AbortKind {
    /// The kind of a safety stop.
    pub fn of_stop(reason: &StopReason) -> Self {
        match reason {
            StopReason::StaleTracking { .. } => AbortKind::StaleTracking,
            StopReason::OffPlatform { .. } => AbortKind::OffPlatform,
            StopReason::TooCloseToBeetle { .. } => AbortKind::TooCloseToBeetle,
            StopReason::SilentLink { .. } => AbortKind::SilentLink,
            StopReason::LinkFailed { .. } => AbortKind::LinkFailed,
            StopReason::Operator => AbortKind::OperatorStop,
            StopReason::Signal => AbortKind::Signal,
        }
    }

    /// Whether the whole run should stop (a signal or the operator's stop key) rather
    /// than go on with the episode again.
    pub fn stops_the_run(self) -> bool {
        matches!(self, AbortKind::Signal | AbortKind::OperatorStop)
    }
}

/// One aborted episode, as the world saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aborted {
    /// Why.
    pub kind: AbortKind,
    /// Details for people (the safety rule's values, the operator's words).
    pub detail: String,
    /// Iterations completed before the abort.
    pub iteration: u32,
    /// Episode time at the abort, s.
    pub time_s: f64,
}

/// A safety stop's details in words.
pub fn describe(reason: &StopReason) -> String {
    match reason {
        StopReason::StaleTracking { who, age_s } => {
            format!("no good pose of {who:?} for {:.0} ms", age_s * 1e3)
        }
        StopReason::OffPlatform { robot, at } => {
            format!(
                "robot {robot} off the platform at ({:.1}, {:.1}) cm",
                at.x, at.y
            )
        }
        StopReason::TooCloseToBeetle { robot, distance_cm } => {
            format!("robot {robot} {distance_cm:.1} cm from the beetle")
        }
        StopReason::SilentLink { robot, silent_s } => {
            format!("robot {robot} silent for {:.0} ms", silent_s * 1e3)
        }
        StopReason::LinkFailed { robot } => format!("a command to robot {robot} failed"),
        StopReason::Operator => "the operator's stop".into(),
        StopReason::Signal => "Ctrl-C or SIGTERM".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::Tracked;

    #[test]
    fn stops_map_to_kinds_and_only_signals_and_the_stop_key_end_the_run() {
        let stale = StopReason::StaleTracking {
            who: Tracked::Beetle,
            age_s: 0.35,
        };
        assert_eq!(AbortKind::of_stop(&stale), AbortKind::StaleTracking);
        assert_eq!(describe(&stale), "no good pose of Beetle for 350 ms");
        assert_eq!(AbortKind::of_stop(&StopReason::Signal), AbortKind::Signal);
        assert!(AbortKind::Signal.stops_the_run() && AbortKind::OperatorStop.stops_the_run());
        assert!(!AbortKind::StaleTracking.stops_the_run());
        assert!(!AbortKind::BeetleHid.stops_the_run());
        assert_eq!(
            serde_json::to_string(&AbortKind::TooCloseToBeetle).unwrap(),
            "\"too_close_to_beetle\""
        );
    }
}
