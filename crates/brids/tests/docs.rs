//! The docs are tested: every fenced `sh` block of README.md and of each guide in docs/
//! (every `docs/*.md`, so a guide added later is tested without touching this file) runs,
//! in order, in one fresh empty directory per document, with the `brids` under test first
//! on PATH, so files a doc uses must be shipped or made by an earlier step of that doc.
//!
//! - A block whose first line is `# not run by the docs test: REASON` (hardware, root, a
//!   cluster, a long run) is skipped, visibly so in the doc; `# needs --features camera`
//!   runs only in a build with that feature.
//! - A block without `$ ` lines runs as one `bash -e -o pipefail` script and must succeed.
//! - A block with `$ COMMAND` lines is a transcript: each command runs alone, and the
//!   lines after it up to the next `$ ` are its output (stdout, then stderr), compared
//!   line by line with trailing spaces ignored; `...` on a line of its own stands for any
//!   lines, `[..]` within a line for any text. A command shown printing `error: ...`
//!   must fail; any other must succeed.
//!
//! Processes a doc starts in the background (`brids fake-lab ... &`) are ended when the
//! doc is done. `BRIDS_DOCS=NAME.md[,NAME.md]` tests only the documents of those file names.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
const SKIP: &str = "# not run by the docs test:";
const CAMERA: &str = "# needs --features camera";

/// One fenced `sh` block: the line it starts on and its lines.
struct Block {
    line: usize,
    lines: Vec<String>,
}

/// The fenced `sh` blocks of a Markdown text (a fence of another language opens and
/// closes a block that is not kept).
fn sh_blocks(text: &str) -> Vec<Block> {
    let mut blocks = Vec::new();
    let mut current: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        let fence = line.trim_start().starts_with("```");
        match (&mut current, fence) {
            (Some(_), true) => blocks.extend(current.take()),
            (Some(b), false) => b.lines.push(line.to_string()),
            (None, true) if line.trim_start().trim_start_matches('`').trim() == "sh" => {
                current = Some(Block {
                    line: i + 1,
                    lines: Vec::new(),
                })
            }
            (None, true) => current = None,
            (None, false) => {}
        }
    }
    blocks
}

/// How a line that is a shell command starts (outside `sh` blocks such a line is a
/// command the test would not run).
const COMMAND_STARTS: &[&str] = &[
    "$ ", "brids ", "cargo ", "tools/", "BRIDS_", "sudo ", "apt-get ", "python3 ",
];

/// Shell commands outside `sh` blocks: an indented (4 spaces) line, or a line of a
/// fence in another language or none, that starts as a command does (`$ ` only in a
/// fence, where `brids live · ...` may be a picture of the console). Each as `line: text`.
fn commands_outside_sh(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut fence: Option<String> = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("```") {
            fence = match fence {
                Some(_) => None,
                None => Some(t.trim_start_matches('`').trim().to_string()),
            };
            continue;
        }
        let command = match &fence {
            Some(lang) if lang == "sh" => false,
            Some(lang) => {
                ["", "text", "console", "bash", "shell"].contains(&lang.as_str())
                    && t.starts_with("$ ")
            }
            // `brids   the command line` in a diagram is not a command.
            None => {
                line.starts_with("    ")
                    && COMMAND_STARTS
                        .iter()
                        .any(|c| t.strip_prefix(c).is_some_and(|r| !r.starts_with(' ')))
            }
        };
        if command {
            found.push(format!("{}: {t}", i + 1));
        }
    }
    found
}

/// A transcript step: a command and the output the doc shows for it.
struct Step {
    command: String,
    expected: Vec<String>,
}

fn transcript(lines: &[String]) -> Vec<Step> {
    let mut steps: Vec<Step> = Vec::new();
    let mut continued = false;
    for l in lines {
        if let Some(cmd) = l.strip_prefix("$ ") {
            steps.push(Step {
                command: cmd.to_string(),
                expected: Vec::new(),
            });
            continued = cmd.ends_with('\\');
        } else if let Some(s) = steps.last_mut() {
            if continued {
                s.command.push('\n');
                s.command.push_str(l);
                continued = l.ends_with('\\');
            } else {
                s.expected.push(l.trim_end().to_string());
            }
        }
    }
    steps
}

/// Whether `line` matches `pattern` (`[..]` stands for any text).
fn line_matches(pattern: &str, line: &str) -> bool {
    let parts: Vec<&str> = pattern.split("[..]").collect();
    if parts.len() == 1 {
        return pattern == line;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !line.starts_with(first) || !line[first.len()..].ends_with(last) {
        return false;
    }
    let mut rest = &line[first.len()..line.len() - last.len()];
    for p in &parts[1..parts.len() - 1] {
        match rest.find(p) {
            Some(k) => rest = &rest[k + p.len()..],
            None => return false,
        }
    }
    true
}

/// Whether `actual` matches `expected` (`...` lines stand for any lines).
fn output_matches(expected: &[String], actual: &[&str]) -> bool {
    match expected.split_first() {
        None => actual.is_empty(),
        Some((e, rest)) if e == "..." => {
            (0..=actual.len()).any(|k| output_matches(rest, &actual[k..]))
        }
        Some((e, rest)) => actual
            .split_first()
            .is_some_and(|(a, more)| line_matches(e, a) && output_matches(rest, more)),
    }
}

/// Runs documents in a fresh directory each, ending what they left running.
struct Runner {
    path_var: String,
    groups: Vec<u32>,
}

impl Runner {
    fn new() -> Runner {
        let bin = Path::new(env!("CARGO_BIN_EXE_brids")).parent().unwrap();
        let path = std::env::var("PATH").unwrap_or_default();
        Runner {
            path_var: format!("{}:{path}", bin.display()),
            groups: Vec::new(),
        }
    }

    /// `bash` running `script` in `dir`, in its own process group (ended afterwards).
    /// Output goes to files, not pipes, so that a process the script leaves running in
    /// the background (`brids fake-lab ... &`) does not hold the step open.
    fn bash(&mut self, dir: &Path, script: &str) -> std::process::Output {
        use std::os::unix::process::CommandExt as _;
        let out = tempfile::tempfile().expect("a temporary file");
        let err = tempfile::tempfile().expect("a temporary file");
        let mut child = Command::new("bash")
            .args(["-e", "-o", "pipefail", "-c", script])
            .current_dir(dir)
            .env("PATH", &self.path_var)
            .env("HOME", dir)
            .env_remove("BRIDS_ROOT")
            .env_remove("XDG_CONFIG_HOME")
            .env_remove("DISPLAY") // `brids open` prints the page's path, opens nothing
            .env_remove("WAYLAND_DISPLAY")
            .stdin(Stdio::null())
            .stdout(out.try_clone().unwrap())
            .stderr(err.try_clone().unwrap())
            .process_group(0)
            .spawn()
            .expect("bash runs");
        self.groups.push(child.id());
        let status = child.wait().expect("bash ends");
        let read = |mut f: std::fs::File| {
            use std::io::{Read as _, Seek as _};
            let mut v = Vec::new();
            f.seek(std::io::SeekFrom::Start(0)).unwrap();
            f.read_to_end(&mut v).unwrap();
            v
        };
        std::process::Output {
            status,
            stdout: read(out),
            stderr: read(err),
        }
    }

    fn end_background(&mut self) {
        for g in self.groups.drain(..) {
            let _ = Command::new("kill")
                .args(["-TERM", "--", &format!("-{g}")])
                .stderr(Stdio::null())
                .status();
        }
    }

    /// Runs every block of `doc`; the problems found, each naming the doc and line.
    fn doc(&mut self, doc: &Path) -> Vec<String> {
        let text = std::fs::read_to_string(doc).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let name = doc.file_name().unwrap().to_string_lossy().into_owned();
        let mut problems: Vec<String> = commands_outside_sh(&text)
            .into_iter()
            .map(|c| format!("{name}:{c}\n  a shell command outside a ```sh block (run it, or mark the block `{SKIP} REASON`)"))
            .collect();
        for b in sh_blocks(&text) {
            let first = b.lines.first().map(|l| l.trim()).unwrap_or("");
            if first.starts_with(SKIP) || (first == CAMERA && !cfg!(feature = "camera")) {
                eprintln!("{name}:{}: skipped ({first})", b.line);
                continue;
            }
            let started = Instant::now();
            let p = if b.lines.iter().any(|l| l.starts_with("$ ")) {
                self.transcript_block(dir.path(), &b)
            } else {
                self.script_block(dir.path(), &b)
            };
            eprintln!(
                "{name}:{}: {} in {:.1} s",
                b.line,
                if p.is_empty() { "ok" } else { "FAILED" },
                started.elapsed().as_secs_f64()
            );
            problems.extend(p.into_iter().map(|p| format!("{name}:{}: {p}", b.line)));
        }
        self.end_background();
        // Let ended background processes release the directory before it is removed.
        std::thread::sleep(Duration::from_millis(200));
        problems
    }

    fn script_block(&mut self, dir: &Path, b: &Block) -> Vec<String> {
        let o = self.bash(dir, &b.lines.join("\n"));
        if o.status.success() {
            return Vec::new();
        }
        vec![format!(
            "the block failed ({}):\n{}\n--- stdout\n{}--- stderr\n{}",
            o.status,
            b.lines.join("\n"),
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )]
    }

    fn transcript_block(&mut self, dir: &Path, b: &Block) -> Vec<String> {
        let mut problems = Vec::new();
        for s in transcript(&b.lines) {
            let o = self.bash(dir, &s.command);
            let text = format!(
                "{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
            let actual: Vec<&str> = text.lines().map(str::trim_end).collect();
            let mut expected = s.expected.clone();
            while expected.last().is_some_and(|l| l.is_empty()) {
                expected.pop();
            }
            let should_fail = expected.first().is_some_and(|l| l.starts_with("error: "));
            if o.status.success() == should_fail {
                problems.push(format!(
                    "`{}` {} ({}):\n{text}",
                    s.command,
                    if should_fail {
                        "succeeded, the doc shows an error"
                    } else {
                        "failed"
                    },
                    o.status
                ));
            } else if !output_matches(&expected, &actual) {
                problems.push(format!(
                    "`{}` printed\n{text}--- the doc shows\n{}",
                    s.command,
                    expected.join("\n")
                ));
            }
        }
        problems
    }
}

/// README.md and every `docs/*.md`, sorted; `BRIDS_DOCS` picks some by file name.
fn documents() -> Vec<PathBuf> {
    let root = Path::new(ROOT);
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    docs.insert(0, root.join("README.md"));
    if let Ok(only) = std::env::var("BRIDS_DOCS") {
        let only: Vec<&str> = only.split(',').collect();
        docs.retain(|d| {
            d.file_name()
                .is_some_and(|n| only.contains(&&*n.to_string_lossy()))
        });
    }
    docs
}

#[test]
fn every_shell_block_of_the_docs_runs_as_written() {
    let mut runner = Runner::new();
    let mut problems = Vec::new();
    for doc in documents() {
        problems.extend(runner.doc(&doc));
    }
    assert!(
        problems.is_empty(),
        "{} doc block(s) do not run as written:\n\n{}",
        problems.len(),
        problems.join("\n\n")
    );
}

#[test]
fn the_runner_reads_blocks_and_matches_output() {
    let md =
        "text\n```sh\n$ echo a\na\n$ false \\\n  x\n```\n```toml\nx = 1\n```\n```sh\nls\n```\n";
    let blocks = sh_blocks(md);
    assert_eq!(blocks.len(), 2);
    assert_eq!((blocks[0].line, blocks[1].line), (2, 11));
    let steps = transcript(&blocks[0].lines);
    assert_eq!(steps.len(), 2);
    assert_eq!(steps[0].expected, ["a"]);
    assert_eq!(steps[1].command, "false \\\n  x");
    let exp = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert!(output_matches(
        &exp(&["a", "...", "d"]),
        &["a", "b", "c", "d"]
    ));
    assert!(output_matches(&exp(&["a", "..."]), &["a"]));
    assert!(!output_matches(&exp(&["a", "d"]), &["a", "b", "d"]));
    assert!(line_matches("took [..] s, [..] ok", "took 3.2 s, all ok"));
    assert!(!line_matches("took [..] s", "took 3.2 ms!"));
}
