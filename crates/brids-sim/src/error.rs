//! The one error type of brids-sim.

/// Everything that can go wrong in building or driving the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A config file (the arena, the simulator's or the beetle's parameters) could not be
    /// read, parsed or validated: brids-env's config error, which names the file, the line
    /// and every field at fault.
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
