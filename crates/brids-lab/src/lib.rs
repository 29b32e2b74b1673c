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

pub mod aborted;
pub mod batch;
pub mod checkpoint;
pub mod episode_loop;
mod error;
mod experiment;
pub mod fis_eval;
pub mod fis_report;
pub mod fis_surface;
pub mod inputs;
pub mod limits;
pub mod live_learner;
pub mod live_run;
pub mod lock;
pub mod model;
pub mod out_file;
pub mod overrides;
pub mod paper;
pub mod plot;
pub mod preset;
pub mod preset_actor;
pub mod record;
pub mod report;
pub mod run;
pub mod rundir;
pub mod sections;
pub mod seeds;
pub mod slurm;
pub mod stats;
pub mod stop;
pub mod summary;
pub mod sweep;
pub mod validate;
pub mod viewer;

pub use error::LabError;
pub use experiment::Experiment;
