//! brids-lab: experiment presets, the runner, replications over seeds, statistics,
//! records and plots.
//!
//! A preset (TOML, [`preset`]) says who acts, on which beetles, for how many episodes,
//! with which learner and simulator parameters. [`run::run`] repeats each preset over
//! many seeds in parallel and writes a run directory (records, `summary.json`,
//! `report.md`, SVG figures) that [`run::resume`] can continue after an interruption.
//! docs/EXPERIMENTS.md is the user's guide. [`fis_eval`], [`fis_report`] and
//! [`fis_surface`] are what `brids fis` does with a fuzzy system (docs/FUZZY.md).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod adapter;
mod error;
pub mod fis_eval;
pub mod fis_report;
pub mod fis_surface;
mod glue;
pub mod overrides;
pub mod paper;
pub mod plot;
pub mod preset;
pub mod record;
pub mod report;
pub mod run;
pub mod seeds;
pub mod stats;
pub mod summary;

pub use error::LabError;
pub use glue::Experiment;
