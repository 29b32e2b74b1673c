//! `brids`: the command line, thin over the libraries.
//!
//! Errors print their whole chain and exit non-zero: 1 for a runtime failure, 2 for bad
//! usage or a bad configuration file.
#![forbid(unsafe_code)]

mod fis;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Cooperative robots that learn, together, to guide a living insect.
#[derive(Debug, Parser)]
#[command(name = "brids", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fuzzy inference systems: check, evaluate and plot FCL files.
    #[command(subcommand)]
    Fis(fis::FisCommand),
}

/// An error that knows which exit code it deserves.
#[derive(Debug)]
pub struct UsageError(pub anyhow::Error);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}
impl std::error::Error for UsageError {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => fis::default_summary(),
        Some(Command::Fis(cmd)) => fis::run(cmd),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            if err.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
