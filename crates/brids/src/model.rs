//! `brids model`: the beetle model against data (docs/MODEL.md "Fitting",
//! docs/OBSERVATIONS.md). Each command's arguments and run function are in its own
//! module (`model_check`).

use crate::model_check::{self, CheckArgs};
use clap::Subcommand;

/// The `brids model` commands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Posterior predictive check: each summary statistic of the data against its
    /// distribution over simulated copies of the data under one beetle (observed value,
    /// simulated median and 90 % band, quantile, verdict).
    Check(CheckArgs),
}

/// Runs a `brids model` command.
pub fn run(cmd: ModelCommand) -> anyhow::Result<()> {
    match cmd {
        ModelCommand::Check(args) => model_check::run(args),
    }
}
