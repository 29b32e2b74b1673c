//! `brids episode --svg/--html/--iterations`, `brids replay`, `brids policy`, `brids open`
//! end to end, with their errors.

use std::path::Path;
use std::process::{Command, Output};

/// Runs `brids` with the space-separated arguments of `cmd` in `cwd` (no desktop, so
/// `brids open` starts nothing).
fn brids(cmd: &str, cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(cmd.split_whitespace())
        .current_dir(cwd)
        .env("BRIDS_ROOT", concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Standard output of a command that must succeed.
fn ok(cmd: &str, cwd: &Path) -> String {
    let out = brids(cmd, cwd);
    assert_eq!(out.status.code(), Some(0), "{cmd}: {}", text(&out.stderr));
    text(&out.stdout)
}

/// Standard error of a command that must fail with `code`, checked to contain `needle`.
fn fails(cmd: &str, cwd: &Path, code: i32, needle: &str) -> String {
    let out = brids(cmd, cwd);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{cmd}: {err}");
    assert!(err.contains(needle), "{cmd}: `{needle}` not in {err}");
    err
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn count(s: &str, class: &str) -> usize {
    s.matches(&format!("class=\"{class}\"")).count()
}

#[test]
fn episode_writes_every_view_and_replay_reads_them_back() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let stdout = ok(
        "episode B --seed 3 --episode 2 --trace t.csv --iterations it.csv --svg e.svg --frames 4 --html e.html",
        d,
    );
    assert!(
        stdout.contains("episode 2 of B") && stdout.contains("e.html"),
        "{stdout}"
    );
    let iterations = read(&d.join("it.csv")).lines().count() - 1;
    let svg = read(&d.join("e.svg"));
    assert_eq!(count(&svg, "frame"), 4.min(iterations));
    assert_eq!(count(&svg, "heading"), iterations);
    assert!(read(&d.join("e.html")).contains(r#"id="data""#));
    // The same episode from its files: equal but for rounding (the trace keeps 3
    // decimals), so the same elements and the same outcome.
    ok(
        "replay t.csv --iterations it.csv --html r.html --svg r.svg --frames 4",
        d,
    );
    let again = read(&d.join("r.svg"));
    for class in ["heading", "point", "reward", "frame", "end", "outcome"] {
        assert_eq!(count(&again, class), count(&svg, class), "{class}");
    }
    let outcome = |s: &str| {
        s.split("class=\"outcome\">")
            .nth(1)
            .unwrap()
            .split('<')
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(outcome(&again), outcome(&svg));
    // A trace alone: estimated iterations, said so in the picture.
    ok("replay t.csv --svg alone.svg", d);
    assert!(read(&d.join("alone.svg")).contains("From a trace alone"));
}

#[test]
fn malformed_inputs_exit_2_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok("episode operator --trace t.csv --iterations it.csv", d);
    let trace = read(&d.join("t.csv"));
    let mut lines: Vec<String> = trace.lines().map(String::from).collect();
    lines[2] = lines[2].replacen(",travel,", ",walking,", 1);
    std::fs::write(d.join("bad.csv"), lines.join("\n")).unwrap();
    fails(
        "replay bad.csv --html x.html",
        d,
        2,
        "bad.csv:3: column `phase`: `walking` is not a phase",
    );
    assert!(!d.join("x.html").exists());
    let its = read(&d.join("it.csv")).replacen(",0,", ",zero,", 1);
    std::fs::write(d.join("bad_it.csv"), its).unwrap();
    fails(
        "replay t.csv --iterations bad_it.csv --html x.html",
        d,
        2,
        "bad_it.csv:2: column `start_s`",
    );
    std::fs::write(d.join("learner.json"), "{\"format\": 1}").unwrap();
    fails("policy learner.json --svg p.svg", d, 2, "learner.json:1");
    // No output asked for; --frames without --svg; a file that is not there.
    fails("episode B", d, 2, "--trace");
    fails("episode B --frames 3 --html h.html", d, 2, "--svg");
    fails("replay t.csv", d, 2, "--html");
    fails(
        "replay nosuch.csv --html x.html",
        d,
        2,
        "nosuch.csv: no such file",
    );
    fails(
        "policy nosuch.json --svg p.svg",
        d,
        2,
        "nosuch.json: no such file",
    );
}

#[test]
fn a_run_directory_gets_an_index_replays_and_policies() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok("run B random --seeds 2 --out run --quiet", d);
    let run = d.join("run");
    let index = read(&run.join("index.html"));
    assert!(
        index.contains("<h2>Table 2") && index.contains("<td>B</td>"),
        "index"
    );
    assert!(index.contains("Learning curves") && index.contains("Fig. 12"));
    // Links to replays that exist, and B's policy inline.
    let links: Vec<&str> = index
        .split("href=\"replays/")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    assert!(links.len() >= 3, "{links:?}");
    for l in &links {
        assert!(run.join("replays").join(l).is_file(), "{l}");
    }
    assert_eq!(count(&index, "policy-panel"), 4);
    // brids open prints the path (no desktop here: nothing is started).
    assert_eq!(ok("open run", d).trim(), "run/index.html");
    // A replay of a run's episode, faithful to what the run recorded (no warning).
    let out = brids(
        "replay run --experiment B --replication 1 --episode 3 --html b.html",
        d,
    );
    assert!(text(&out.stdout).contains("episode 3 of B (replication 1"));
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "{}",
        text(&out.stderr)
    );
    assert!(read(&d.join("b.html")).contains("B · replication 1 · episode 3"));
    // The run's only learner, by default; a scripted one learns nothing.
    ok("policy run --svg p.svg", d);
    assert!(read(&d.join("p.svg")).contains("B, replication 0, after episode 30"));
    fails(
        "policy run --experiment random --svg p.svg",
        d,
        2,
        "learns nothing",
    );
    fails("replay run --html x.html", d, 2, "--episode");
    fails(
        "replay run --experiment B --replication 5 --episode 1 --html x.html",
        d,
        2,
        "--replication 5",
    );
    // An older run without index.html: brids open writes it.
    std::fs::remove_file(run.join("index.html")).unwrap();
    ok("open run --no-browser", d);
    assert_eq!(read(&run.join("index.html")), index);
}

#[test]
fn policy_of_a_checkpointed_learner_state() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    fails(
        "run A --seeds 1 --out run --quiet --checkpoint episode --threads 1 --stop-after-episodes 4",
        d,
        1,
        "stopped",
    );
    let state = d.join("run/checkpoints/A/r00000/learner.json");
    let arena = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/arena_v1.toml");
    ok(
        &format!("policy {} --arena {arena} --svg p.svg", state.display()),
        d,
    );
    let svg = read(&d.join("p.svg"));
    // A does not share: two robots, four fields each, named after the arena's areas.
    assert_eq!(count(&svg, "policy-panel"), 8);
    assert!(
        svg.contains("robot 1 · area4") && svg.contains("(4 episodes)"),
        "policy"
    );
}

#[test]
fn a_bandit_runs_policy_in_its_index_and_from_brids_policy() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(
        "run B+ --seeds 1 --set experiment.episodes=3 --out run --quiet",
        d,
    );
    // The run's only learning experiment is a bandit: brids policy finds it.
    ok("policy run --svg p.svg", d);
    let svg = read(&d.join("p.svg"));
    assert!(svg.contains("B+, replication 0, after episode 3"), "{svg}");
    assert!(svg.contains("posterior mean progress (cm)"));
    assert_eq!(count(&svg, "policy-panel"), 1);
    assert_eq!(count(&read(&d.join("run/index.html")), "policy-panel"), 1);
}
