//! The one error type of brids-env.

use std::path::PathBuf;

/// Everything that can go wrong reading a world's configuration: the arena here, the
/// simulator's parameters in brids-sim (which wraps this type), a rig file later.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file is not valid TOML for its schema (the message names line and column).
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
    /// A config file was not found by the lookup (`shipped::find`); every place looked
    /// is listed, and the built-in names of its kind.
    #[error(
        "no {what} `{name}`; looked in:\n  - {}{}",
        looked.join("\n  - "),
        if known.is_empty() { String::new() } else { format!("\nbuilt in: {}", known.join(", ")) }
    )]
    NotFound {
        /// What was looked for ("preset", "FIS file").
        what: &'static str,
        /// The name or path asked for.
        name: String,
        /// Every place looked, in order.
        looked: Vec<String>,
        /// The built-in names of that kind.
        known: Vec<String>,
    },
}
