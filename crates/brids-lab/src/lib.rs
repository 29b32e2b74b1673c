//! brids-lab: experiment presets, the runner, replications over seeds, statistics,
//! records and plots.
#![forbid(unsafe_code)]

pub mod plot;
pub mod stats;
