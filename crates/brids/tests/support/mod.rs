//! Shared by the tests that run `brids fake-lab` as a process.

use std::io::{BufRead, BufReader};
use std::process::{ChildStdout, Command, Stdio};

/// Spawns `fake_lab` (a `brids fake-lab ... --write-rig R --until-stdin-closes`
/// command) with piped stdin and stdout, and reads its output until it says the rig is
/// written; returns the child, what it said so far, and the reader for the rest.
pub fn start_fake_lab(
    mut fake_lab: Command,
) -> (std::process::Child, String, BufReader<ChildStdout>) {
    let mut child = fake_lab
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut reader = BufReader::new(child.stdout.take().unwrap());
    let mut seen = String::new();
    while !seen.contains("rig written") {
        let mut line = String::new();
        assert!(reader.read_line(&mut line).unwrap() > 0, "fake lab: {seen}");
        seen += &line;
    }
    (child, seen, reader)
}
