//! The one error type of brids-sim.

use std::path::PathBuf;

/// Everything that can go wrong in building or driving the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A config file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A config file is not valid TOML for its schema (the message names line and column).
    #[error("{origin}: {message}")]
    Parse {
        /// The file name, or "<string>".
        origin: String,
        /// The TOML parser's message, with line and column.
        message: String,
    },
    /// A config parsed but failed validation; every problem found is listed.
    #[error("{origin}: invalid {what}:\n  - {}", problems.join("\n  - "))]
    Invalid {
        /// The file name, or "<string>".
        origin: String,
        /// Which kind of config ("arena", "simulator", "beetle").
        what: &'static str,
        /// One line per problem, each naming the field.
        problems: Vec<String>,
    },
    /// The arena (brids-env) rejected its file.
    #[error(transparent)]
    Env(#[from] brids_env::EnvError),
    /// `step` or `reset` was called with arguments that do not fit this environment.
    #[error("bad call: {0}")]
    BadCall(String),
    /// `step` was called after the episode ended; call `reset` first.
    #[error("the episode is over; call reset first")]
    EpisodeOver,
    /// Writing a trajectory failed.
    #[error("cannot write trajectory: {0}")]
    Write(#[from] std::io::Error),
}
