//! The one error type of brids-live.

use std::path::PathBuf;

/// Everything that can go wrong talking to robots and trackers or reading a rig file.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// Bytes from a robot or tracker do not follow the protocol; `what` names the
    /// protocol and the message says where the input went wrong.
    #[error("{what}: {message}")]
    Malformed {
        /// The protocol ("sercom reply", "e-puck2 sensor packet", "TUIO", "pose JSON").
        what: &'static str,
        /// What was wrong, with the offending bytes or field.
        message: String,
    },
    /// A reply did not arrive before its deadline.
    #[error("{what}: no reply within {timeout_ms} ms")]
    Timeout {
        /// What was awaited.
        what: String,
        /// The deadline in milliseconds.
        timeout_ms: u64,
    },
    /// A robot refused or did not understand a command.
    #[error("robot rejected {command:?}: replied {reply:?}")]
    Rejected {
        /// The command line sent.
        command: String,
        /// The reply received.
        reply: String,
    },
    /// The world needs a pose it does not have (at a snapshot).
    #[error("{what} has no good pose")]
    NotTracked {
        /// "the beetle", "robot 1".
        what: String,
    },
    /// An actor chose an action outside the action set.
    #[error("robot {robot} chose action {action} of {actions}")]
    BadAction {
        /// The robot's index.
        robot: usize,
        /// The action.
        action: usize,
        /// How many there are.
        actions: usize,
    },
    /// The episode was aborted (a safety stop or the operator); the lab records it
    /// apart and the learner keeps its last saved state.
    #[error("episode aborted after {} iterations ({:?}): {}", .0.iteration, .0.kind, .0.detail)]
    Aborted(Box<crate::abort::Aborted>),
    /// A command that would move a robot or blow odor, refused after a latched halt (a
    /// signal, the world dropped): only stops go out until the next episode.
    #[error("{robot}: {what} refused: every robot is halted")]
    Halted {
        /// The robot ("robot 2").
        robot: String,
        /// The command refused.
        what: String,
    },
    /// The live world was used out of order (a step before a reset, say).
    #[error("live world: {0}")]
    BadCall(String),
    /// A serial port, socket or file failed.
    #[error("{what}: {source}")]
    Io {
        /// Which port, address or file.
        what: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A robot's link could not be opened when the host started, in every attempt.
    #[error("{robot}: its link could not be opened in {attempts} attempts")]
    OpenFailed {
        /// The robot ("robot 2").
        robot: String,
        /// How many attempts were made.
        attempts: u32,
        /// The last attempt's error.
        #[source]
        last: Box<LiveError>,
    },
    /// A robot's failed link could not be reopened and resynchronised at a reset.
    #[error("robot {robot}: the link is still down after {attempts} reconnect attempts")]
    LinkLost {
        /// The robot's id.
        robot: u32,
        /// How many attempts were made.
        attempts: u32,
        /// The last attempt's error.
        #[source]
        last: Box<LiveError>,
    },
    /// A serial port could not be opened or configured.
    #[error("serial port {port}: {message}")]
    Serial {
        /// The port path.
        port: String,
        /// The serialport crate's message.
        message: String,
    },
    /// The in-process camera tracker could not be opened (brids-vision's message: the
    /// device, frame source, stream or background it names).
    #[error("camera: {0}")]
    Camera(String),
    /// A rig file could not be read.
    #[error("cannot read {path}: {source}")]
    ReadRig {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A rig file is not valid TOML for its schema (the message names line and field).
    #[error("{origin}: {message}")]
    ParseRig {
        /// The file name.
        origin: String,
        /// The TOML parser's message.
        message: String,
    },
    /// The motion check before the first episode found the rig unable to work
    /// (docs/LIVE.md, "The motion check"): each finding names what to fix.
    #[error("the motion check refused the rig:\n  - {}", findings.join("\n  - "))]
    MotionCheck {
        /// What is wrong, every finding, each naming the rig field or part to fix.
        findings: Vec<String>,
    },
    /// After a placement, no pose captured after it was confirmed came for everything
    /// tracked within the reset's wait (docs/LIVE.md, "Pose freshness").
    #[error(
        "no pose captured after the placement was confirmed came within {waited_s} s for {}; \
         {before} poses captured before it were set aside (is the tracker running and \
         does it see every marker?)",
        missing.join(", ")
    )]
    NoFreshPoses {
        /// What had none ("robot 2 (marker 2)", "the beetle (marker 0)").
        missing: Vec<String>,
        /// How long the reset waited, s.
        waited_s: f64,
        /// Good poses from before the confirmation, set aside.
        before: u64,
    },
    /// A rig file parsed but failed validation; every problem is listed, each naming its field.
    #[error("{origin}: invalid rig:\n  - {}", problems.join("\n  - "))]
    InvalidRig {
        /// The file name.
        origin: String,
        /// One line per problem.
        problems: Vec<String>,
    },
}

impl LiveError {
    /// A protocol error.
    pub(crate) fn malformed(what: &'static str, message: impl Into<String>) -> Self {
        LiveError::Malformed {
            what,
            message: message.into(),
        }
    }

    /// An I/O error on a named port, socket or file.
    pub(crate) fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        LiveError::Io {
            what: what.into(),
            source,
        }
    }
}
