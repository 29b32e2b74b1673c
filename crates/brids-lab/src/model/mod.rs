//! Fitting the beetle model to data (`brids model`, docs/MODEL.md "Fitting").
//!
//! Data flow one way: observations ([`obs`], read from files by the `read_*` modules)
//! → summary statistics ([`stats`]) → the fit, which compares the data's statistics with
//! those of simulated copies of the data and returns a posterior over `[beetle]`
//! parameters.

pub mod beetle_file;
pub mod check;
pub mod data;
pub mod obs;
pub mod sim_data;
pub mod stats;
pub mod trajectory_stats;

pub use obs::{DataSet, EpisodeObs, PoseSample, TrajectoryObs};
pub use stats::Summaries;
