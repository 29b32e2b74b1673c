//! The crate's errors: one enum for loading a system, one for evaluating it.

use std::fmt;
use std::path::PathBuf;

/// Where something is in an FCL source: 1-based line and column (columns count chars).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Location {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column number, in characters.
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// One problem found while validating a system; validation collects all of them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Where the offending element starts in the FCL source, if it came from one.
    pub location: Option<Location>,
    /// What is wrong, naming the variable, term or rule.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location {
            Some(loc) => write!(f, "{loc}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

fn file_prefix(file: &Option<PathBuf>) -> String {
    match file {
        Some(p) => format!("{}:", p.display()),
        None => String::new(),
    }
}

fn file_label(file: &Option<PathBuf>) -> String {
    match file {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

fn list_problems(problems: &[Problem]) -> String {
    let mut s = String::new();
    for p in problems {
        s.push_str("\n  ");
        s.push_str(&p.to_string());
    }
    s
}

/// Why a fuzzy system could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum FuzzyError {
    /// The FCL text is not well formed; parsing stops at the first such error.
    #[error("{}{line}:{column}: {message}", file_prefix(file))]
    Parse {
        /// The file, when the text came from one.
        file: Option<PathBuf>,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// What was expected or found.
        message: String,
    },
    /// The system is well formed but inconsistent; every problem is listed.
    #[error("{}{} problem(s) in the fuzzy system:{}", file_label(file), problems.len(), list_problems(problems))]
    Invalid {
        /// The file, when the system came from one.
        file: Option<PathBuf>,
        /// All problems found, in source order where known.
        problems: Vec<Problem>,
    },
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl FuzzyError {
    /// The same error, naming `path` as its file.
    pub(crate) fn in_file(self, path: PathBuf) -> Self {
        match self {
            FuzzyError::Parse {
                line,
                column,
                message,
                ..
            } => FuzzyError::Parse {
                file: Some(path),
                line,
                column,
                message,
            },
            FuzzyError::Invalid { problems, .. } => FuzzyError::Invalid {
                file: Some(path),
                problems,
            },
            other => other,
        }
    }
}

/// Why one evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// The caller passed a different number of inputs than the system has.
    #[error("expected {expected} input value(s), got {got}")]
    InputCount {
        /// Number of input variables of the system.
        expected: usize,
        /// Number of values passed.
        got: usize,
    },
    /// An input was NaN (infinite inputs are clamped to the universe like any other).
    #[error("input `{name}` is NaN")]
    NanInput {
        /// Name of the input variable.
        name: String,
    },
}
