//! brids-lab: experiment presets, the runner, replications over seeds, statistics,
//! records and plots.
#![forbid(unsafe_code)]

mod error;
pub mod overrides;
pub mod paper;
pub mod plot;
pub mod record;
pub mod report;
pub mod stats;
pub mod summary;

pub use error::LabError;
