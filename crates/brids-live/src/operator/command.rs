//! What the operator can tell the host loop, and the plain console's command lines.

use std::fmt;

/// One operator command. The host loop decides what each means in its current phase
/// (a Resume while running does nothing) and answers with a
/// [`ConsoleEvent`](super::ConsoleEvent).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OperatorCommand {
    /// Stop the robots and pumps and hold the iteration until Resume.
    Pause,
    /// Carry on after a pause.
    Resume,
    /// Everything stops now (the safety machine's operator stop; latches).
    Stop,
    /// End the episode now, recorded as aborted for this reason.
    AbortEpisode(AbortReason),
    /// The beetle is placed: start the next episode (the table's confirmation).
    NextBeetle,
    /// Leave the host loop after stopping everything; completed episodes stay saved.
    Quit,
}

/// Why the operator ended an episode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AbortReason {
    /// The beetle stopped responding (the paper swaps an exhausted beetle).
    BeetleExhausted,
    /// The beetle hid (under a wall, in a corner) where the robots cannot work.
    BeetleHid,
    /// Anything else, in the operator's words.
    Other(String),
}

impl AbortReason {
    /// The word records and the plain console use: `beetle_exhausted`, `beetle_hid`,
    /// `other`.
    pub fn name(&self) -> &'static str {
        match self {
            AbortReason::BeetleExhausted => "beetle_exhausted",
            AbortReason::BeetleHid => "beetle_hid",
            AbortReason::Other(_) => "other",
        }
    }
}

impl fmt::Display for AbortReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AbortReason::Other(text) => write!(f, "other: {text}"),
            r => f.write_str(r.name()),
        }
    }
}

impl OperatorCommand {
    /// The word the plain console prints (`pause`, `abort`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            OperatorCommand::Pause => "pause",
            OperatorCommand::Resume => "resume",
            OperatorCommand::Stop => "stop",
            OperatorCommand::AbortEpisode(_) => "abort",
            OperatorCommand::NextBeetle => "next",
            OperatorCommand::Quit => "quit",
        }
    }
}

impl fmt::Display for OperatorCommand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OperatorCommand::AbortEpisode(r) => write!(f, "abort ({r})"),
            c => f.write_str(c.name()),
        }
    }
}
