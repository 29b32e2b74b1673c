//! Everything the commands print to standard output goes through here, so that a failed
//! write is an error that `main` handles, never a panic (`println!` panics): a closed
//! pipe (`brids fis summary | head -c1`) ends the command quietly with exit 0, as
//! command-line tools do; any other failure (a full disk) is exit 1 with a message.
//!
//! Errors go to standard error through [`report_error`], which ignores a failure there
//! (there is nowhere left to say it).

use std::fmt;
use std::io::{self, Write};

/// Writing to standard output failed.
#[derive(Debug)]
pub struct StdoutError(pub io::Error);

impl fmt::Display for StdoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("writing to standard output")
    }
}

impl std::error::Error for StdoutError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.0)
    }
}

/// Writes formatted text to standard output.
pub fn print(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    io::stdout().lock().write_fmt(args).map_err(StdoutError)
}

/// Flushes standard output (at the end of every command: text still buffered would
/// otherwise be lost without a word when the process exits).
pub fn flush() -> Result<(), StdoutError> {
    io::stdout().lock().flush().map_err(StdoutError)
}

/// Whether the error, or any cause of it, is a closed pipe on our output.
pub fn is_closed_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.downcast_ref::<io::Error>()
            .is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// Writes `error: ...` and a newline to standard error, ignoring a failure to do so.
pub fn report_error(text: &str) {
    let _ = writeln!(io::stderr().lock(), "error: {text}");
}

/// Writes a line (a warning, a note, an interrupt message) to standard error, ignoring a
/// failure to do so (`eprintln!` panics when stderr is gone).
pub fn to_stderr(text: &str) {
    let _ = writeln!(io::stderr().lock(), "{text}");
}

/// `print!` that returns a [`StdoutError`] instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::output::print(format_args!($($arg)*))
    };
}

/// `println!` that returns a [`StdoutError`] instead of panicking.
macro_rules! outln {
    () => {
        $crate::output::print(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::print(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, outln};
