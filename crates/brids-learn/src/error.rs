//! The crate's one error type.

use std::fmt;
use std::path::PathBuf;

/// One problem found while validating a [`crate::LearnerConfig`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigProblem {
    /// The offending field, as written in the TOML file (`alpha.floor`, `actions.distances_cm[1]`).
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl fmt::Display for ConfigProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

fn list<T: fmt::Display>(items: &[T]) -> String {
    items
        .iter()
        .map(|p| format!("\n  - {p}"))
        .collect::<String>()
}

/// Everything that can go wrong in brids-learn. Every variant names the file, field or
/// argument at fault.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A configuration file could not be read.
    #[error("cannot read learner config {path}: {source}")]
    ConfigRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A configuration file is not valid TOML or has unknown or mistyped fields.
    #[error("learner config {origin}: {message}")]
    ConfigParse {
        /// The file (or `<string>`).
        origin: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The configuration parsed but some values are invalid; every problem is listed.
    #[error("learner config {origin} is invalid:{}", list(.problems))]
    ConfigInvalid {
        /// The file (or `<string>`).
        origin: String,
        /// Every problem found.
        problems: Vec<ConfigProblem>,
    },
    /// A fuzzy system could not be loaded.
    #[error("fuzzy system {origin}: {message}")]
    Fis {
        /// Where the system came from (its path, or a label given by the caller).
        origin: String,
        /// The engine's message.
        message: String,
    },
    /// A fuzzy system lacks a variable the learner needs.
    #[error("fuzzy system {origin} has no {kind} variable named `{name}` (the {role} needs it)")]
    FisVariable {
        /// Where the system came from.
        origin: String,
        /// `input` or `output`.
        kind: &'static str,
        /// The variable's expected name.
        name: String,
        /// What uses it (`reward model`, `expertise score`).
        role: &'static str,
    },
    /// The fuzzy engine refused to evaluate (should not happen with finite inputs).
    #[error("fuzzy system {origin} failed to evaluate: {message}")]
    FisEval {
        /// Where the system came from.
        origin: String,
        /// The engine's message.
        message: String,
    },
    /// An argument handed to the learner does not fit its configuration.
    #[error("bad input to {call}: {message}")]
    Input {
        /// The call (`Team::select`, `Team::observe`, ...).
        call: &'static str,
        /// What does not fit.
        message: String,
    },
    /// `observe` was called without a `select` for this iteration.
    #[error(
        "Team::observe needs a preceding Team::select in this iteration (use Team::learn to learn from actions chosen elsewhere)"
    )]
    NoPendingSelection,
    /// A sharing strategy produced unusable scores.
    #[error("sharing strategy `{strategy}`, field {field}: {message}")]
    Sharing {
        /// The strategy's name.
        strategy: String,
        /// The field (0-based).
        field: usize,
        /// What is wrong.
        message: String,
    },
    /// A state file could not be read or written.
    #[error("learner state {path}: {action}: {source}")]
    StateIo {
        /// The file.
        path: PathBuf,
        /// What was being done (`writing temporary file`, `renaming`, ...).
        action: &'static str,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A state file is not valid JSON of the expected form (truncated, corrupted).
    #[error("learner state {path} is unreadable: {message}")]
    StateFormat {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A state file parsed but does not fit the configuration; every mismatch is listed.
    #[error("learner state {path} does not fit the configuration:{}", list(.problems))]
    StateMismatch {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// Every mismatch found.
        problems: Vec<String>,
    },
}
