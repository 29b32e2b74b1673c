//! What happens, once: the events the host loop tells the console about (the plain
//! console prints one line each; the terminal console keeps the latest in its log pane).

use super::command::{AbortReason, OperatorCommand};
use crate::safety::StopReason;
use brids_env::EndReason;

/// Something that happened, told once (not every period).
#[derive(Debug, Clone, PartialEq)]
pub enum ConsoleEvent {
    /// An episode began.
    EpisodeStarted {
        /// Which (1-based).
        episode: u32,
        /// Of how many.
        of: u32,
        /// With which beetle (0-based; consoles show it 1-based, as the records do).
        beetle: usize,
    },
    /// An episode ended and was recorded.
    EpisodeEnded {
        /// Which (1-based).
        episode: u32,
        /// How.
        outcome: EpisodeOutcome,
        /// Iterations it ran.
        iterations: u32,
    },
    /// The person at the table must place this beetle and confirm (`n`).
    PlaceBeetle {
        /// The beetle (0-based; shown 1-based).
        beetle: usize,
    },
    /// Everything stopped.
    Stopped(StopReason),
    /// The safety machine was re-armed (between episodes).
    Rearmed,
    /// The host loop acted on an operator command.
    Accepted(OperatorCommand),
    /// The host loop cannot act on a command now, and why ("nothing to resume").
    Refused {
        /// The command.
        command: OperatorCommand,
        /// Why not.
        why: String,
    },
    /// Anything worth a line.
    Note {
        /// How loud.
        level: Level,
        /// The text.
        text: String,
    },
}

/// How an episode ended.
#[derive(Debug, Clone, PartialEq)]
pub enum EpisodeOutcome {
    /// By the experiment's rules (success, restricted zone, a cap...).
    Ended(EndReason),
    /// By the operator.
    Aborted(AbortReason),
    /// By a safety stop or a signal.
    Stopped(StopReason),
}

/// A note's importance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// For information.
    Info,
    /// Worth a look (a reconnect, a dropped frame burst).
    Warning,
    /// Needs the operator now.
    Alarm,
}

impl Level {
    /// `info`, `warning`, `alarm`.
    pub fn name(self) -> &'static str {
        match self {
            Level::Info => "info",
            Level::Warning => "warning",
            Level::Alarm => "alarm",
        }
    }
}
