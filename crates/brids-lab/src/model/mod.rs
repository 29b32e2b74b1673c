//! Fitting the beetle model to data (`brids model`, docs/MODEL.md "Fitting").
//!
//! Data flow one way: observations ([`obs`], read from files by the `read_*` modules)
//! → summary statistics ([`stats`]) → the fit, which compares the data's statistics with
//! those of simulated copies of the data and returns a posterior over `[beetle]`
//! parameters.
//!
//! The fit's half: [`priors`] (the plausible ranges), [`simulate`] (the beetle model as
//! the fit's simulator), [`abc`] and [`kernel`] (ABC-SMC), [`posterior`] and
//! [`pairplot`] (what a fit writes), [`fit`] (`brids model fit`), [`validate`]
//! (`brids model validate`), [`beetle_file`] (`--beetle FILE`), [`batches`] (a
//! generation's batches of proposals as files) and [`fit_slurm`] (a fit as Slurm job
//! arrays).
//!
//! The data half: [`data`] (readers of observation files, run directories, live runs and
//! pose files, checked by schema and range), [`trajectory_stats`] and [`sim_data`]
//! (trajectory statistics of data and of simulated copies), [`check`] (`brids model
//! check`, the posterior predictive check).

pub mod abc;
pub mod batches;
pub mod beetle_file;
pub mod check;
pub mod data;
pub mod fit;
pub mod fit_slurm;
pub mod kernel;
pub mod obs;
pub mod pairplot;
pub mod posterior;
pub mod priors;
pub mod sim_data;
pub mod simulate;
pub mod stats;
pub mod trajectory_stats;
pub mod validate;

pub use obs::{DataSet, EpisodeObs, PoseSample, TrajectoryObs};
pub use stats::Summaries;

/// Runs `f` on a rayon pool of `threads` workers (0: one per core), so that every
/// parallel loop inside it (the fit's proposals) uses that many. Results never depend on
/// the count.
pub fn in_pool<T: Send>(
    threads: usize,
    f: impl FnOnce() -> T + Send,
) -> Result<T, crate::LabError> {
    Ok(crate::run::pool(threads)?.install(f))
}
