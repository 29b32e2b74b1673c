//! The binary when its output stream fails, and how it prints errors (issue 10 items 4
//! and 9): a closed pipe ends a command quietly with exit 0; a full stdout is exit 1
//! with a message, never a panic (exit 101); every cause of an error is printed once.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn reward() -> String {
    root().join("configs/fis/reward.fcl").display().to_string()
}

fn command(args: &[&str], cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    // presets and FIS files named by the repository's paths; the working directory has
    // no configs/, so none of them is a local copy shadowing a built-in one (a note)
    c.args(args)
        .current_dir(cwd)
        .env("HOME", cwd)
        .env_remove("XDG_CONFIG_HOME")
        .env_remove("BRIDS_ROOT");
    c
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs the command with its stdout on a pipe that is closed after `read` bytes (0:
/// at once), feeding `stdin`; returns the exit code and stderr.
fn closed_pipe(args: &[&str], stdin: &str, read: usize) -> (Option<i32>, String) {
    let tmp = tempfile::tempdir().unwrap();
    let mut child = command(args, tmp.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // feed stdin from another thread: the child may write nothing before it has read
    // its input (the CSV stream buffers), and may stop reading once its output is gone
    let mut input = child.stdin.take().unwrap();
    let stdin = stdin.to_owned();
    let feeder = std::thread::spawn(move || {
        let _ = input.write_all(stdin.as_bytes());
    });
    let mut out = child.stdout.take().unwrap();
    if read > 0 {
        let mut buf = vec![0; read];
        out.read_exact(&mut buf).unwrap();
    }
    drop(out);
    let done = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    (done.status.code(), text(&done.stderr))
}

/// A valid FCL file with `n` terms per variable: `brids fis check` lists each, so its
/// output (about 40 bytes a term) is far larger than a pipe's buffer (64 KiB), and a
/// write after the reader is gone is certain.
fn many_terms_fcl(dir: &Path, n: usize) -> PathBuf {
    let mut s = String::from(
        "FUNCTION_BLOCK t\nVAR_INPUT x : REAL; END_VAR\nVAR_OUTPUT y : REAL; END_VAR\n",
    );
    s.push_str(&format!("FUZZIFY x\n RANGE := (0 .. {n});\n"));
    for k in 0..n {
        s.push_str(&format!(" TERM t{k} := trian {k} {k}.5 {};\n", k + 1));
    }
    s.push_str("END_FUZZIFY\nDEFUZZIFY y\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1;\n");
    s.push_str("END_DEFUZZIFY\nRULEBLOCK r\n RULE 1 : IF x IS t0 THEN y IS a;\n");
    s.push_str("END_RULEBLOCK\nEND_FUNCTION_BLOCK\n");
    let path = dir.join("many.fcl");
    std::fs::write(&path, s).unwrap();
    path
}

#[test]
fn a_closed_pipe_ends_quietly_with_exit_0() {
    let tmp = tempfile::tempdir().unwrap();
    let big = many_terms_fcl(tmp.path(), 5000);
    // line-by-line output (every command but the CSV stream); panicked with exit 101
    let (code, err) = closed_pipe(&["fis", "check", big.to_str().unwrap()], "", 1);
    assert_eq!((code, err.as_str()), (Some(0), ""));
    // the CSV stream: 100 000 rows, about 2 MB; was exit 1 with "Broken pipe"
    let mut rows = String::from("d,e\n");
    for k in 0..100_000 {
        rows.push_str(&format!("{},{}\n", k % 21 - 10, k % 17 - 8));
    }
    let (code, err) = closed_pipe(&["fis", "eval", &reward()], &rows, 1);
    assert_eq!((code, err.as_str()), (Some(0), ""));
    // the issue's `brids fis summary | head -c1`, and a pipe closed before anything
    for read in [1, 0] {
        let (code, err) = closed_pipe(&["fis", "summary"], "", read);
        assert_eq!((code, err.as_str()), (Some(0), ""), "after {read} byte(s)");
    }
}

/// Runs the command with stdout on /dev/full (every write fails with ENOSPC).
fn full(args: &[&str], cwd: &Path) -> Output {
    command(args, cwd)
        .stdin(Stdio::null())
        .stdout(
            std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .unwrap(),
        )
        .output()
        .unwrap()
}

#[test]
fn a_full_stdout_is_exit_1_with_a_message_for_every_command() {
    if !Path::new("/dev/full").exists() {
        eprintln!("no /dev/full on this system: skipped");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let run = dir.join("run");
    let svg = dir.join("s.svg");
    let trace = dir.join("trace.csv");
    let (run_s, svg_s, trace_s) = (
        run.to_str().unwrap(),
        svg.to_str().unwrap(),
        trace.to_str().unwrap(),
    );
    let r = reward();
    let cases: Vec<Vec<&str>> = vec![
        vec!["fis", "check", &r],
        vec!["fis", "summary"],
        vec!["fis", "eval", &r, "--input", "d=1", "--input", "e=2"],
        vec!["fis", "surface", &r, "--out", svg_s, "--cells", "10"],
        vec!["run", "random", "--seeds", "1", "--quiet", "--out", run_s],
        vec!["compare", run_s, run_s],
        vec!["episode", "random", "--trace", trace_s],
        vec!["--help"],
    ];
    for args in &cases {
        let out = full(args, dir);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains("No space left on device"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // the run finished and saved its records before the table failed to print
    let out = full(
        &[
            "run",
            "random",
            "--seeds",
            "1",
            "--quiet",
            "--out",
            &format!("{run_s}2"),
        ],
        dir,
    );
    let err = text(&out.stderr);
    assert!(
        err.contains("printing the results of the finished run (saved in"),
        "{err}"
    );
    assert!(dir.join("run2/summary.json").is_file());
    // the CSV stream
    let out = command(&["fis", "eval", &r], dir)
        .stdin(Stdio::piped())
        .stdout(
            std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .unwrap(),
        )
        .stderr(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            c.stdin.take().unwrap().write_all(b"d,e\n1,2\n")?;
            c.wait_with_output()
        })
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        text(&out.stderr),
        "error: writing the output: No space left on device (os error 28)\n"
    );
}

/// Exit code and stderr of a command that is meant to fail.
fn failure(args: &[&str], dir: &Path) -> (Option<i32>, String) {
    let out = command(args, dir).output().unwrap();
    (out.status.code(), text(&out.stderr))
}

#[test]
fn each_cause_of_an_error_is_printed_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // a missing FCL file: was "cannot read F: No such file or directory (os error 2):
    // No such file or directory (os error 2)"
    let missing = dir.join("missing.fcl");
    let m = missing.display();
    assert_eq!(
        failure(&["fis", "check", &m.to_string()], dir),
        (
            Some(2),
            format!("error: no FIS file `{m}`; looked in:\n  - {m}\nbuilt in: expertise, reward\n")
        )
    );
    // a malformed FCL file: one message, with its line and column
    let bad = dir.join("bad.fcl");
    std::fs::write(&bad, "FUNCTION_BLOCK x\nVAR_INPUT\n").unwrap();
    let b = bad.display();
    assert_eq!(
        failure(&["fis", "eval", &b.to_string(), "--input", "x=1"], dir),
        (
            Some(2),
            format!("error: {b}:3:1: expected a variable name or `END_VAR`, found end of file\n")
        )
    );
    // a preset whose arena file is missing: the I/O error was printed three times
    // (the simulator's message, its source, and the source's source)
    let preset = std::fs::read_to_string(root().join("configs/experiments/random.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("arena"))
        .collect::<Vec<_>>()
        .join("\n");
    let preset = preset.replacen("[sim]", "[sim]\narena = \"no_arena.toml\"", 1);
    assert!(
        preset.contains("arena = \"no_arena.toml\""),
        "the preset has a [sim] table"
    );
    let file = dir.join("p.toml");
    std::fs::write(&file, preset).unwrap();
    let (code, err) = failure(
        &["run", file.to_str().unwrap(), "--seeds", "1", "--quiet"],
        dir,
    );
    // a missing input file is the user's mistake: exit 2 (issue 10, item 9)
    assert_eq!(code, Some(2), "{err}");
    // once, with every place the lookup tried
    assert_eq!(
        err.matches("no config file `no_arena.toml`").count(),
        1,
        "{err}"
    );
    assert!(err.contains("built-in:configs/no_arena.toml"), "{err}");
}
