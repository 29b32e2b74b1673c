//! `brids fis ...` (owned by the fuzzy-engine work).

use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum FisCommand {
    /// Validate an FCL file and summarise it.
    Check {
        /// The FCL file.
        file: std::path::PathBuf,
    },
}

pub fn run(cmd: FisCommand) -> anyhow::Result<()> {
    match cmd {
        FisCommand::Check { file } => anyhow::bail!("not yet: {}", file.display()),
    }
}

pub fn default_summary() -> anyhow::Result<()> {
    anyhow::bail!("nothing to run yet")
}
