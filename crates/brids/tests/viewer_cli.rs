//! `brids episode --svg/--html/--iterations`, `brids replay`, `brids policy`, `brids open`
//! end to end, with their errors.

use std::path::Path;
use std::process::{Command, Output};

fn brids(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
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

fn ok(out: &Output) -> String {
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    text(&out.stdout)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn episode_writes_every_view_and_replay_reads_them_back() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = brids(
        &[
            "episode",
            "B",
            "--seed",
            "3",
            "--episode",
            "2",
            "--trace",
            "t.csv",
            "--iterations",
            "it.csv",
            "--svg",
            "e.svg",
            "--frames",
            "4",
            "--html",
            "e.html",
        ],
        d,
    );
    let stdout = ok(&out);
    assert!(
        stdout.contains("episode 2 of B") && stdout.contains("e.html"),
        "{stdout}"
    );
    let iterations = read(&d.join("it.csv")).lines().count() - 1;
    let svg = read(&d.join("e.svg"));
    assert_eq!(
        svg.matches(r#"<g class="frame">"#).count(),
        4.min(iterations)
    );
    assert_eq!(svg.matches(r#"class="heading""#).count(), iterations);
    assert!(read(&d.join("e.html")).contains(r#"id="data""#));
    // The same episode from its files: the same picture (the title names the file).
    let out = brids(
        &[
            "replay",
            "t.csv",
            "--iterations",
            "it.csv",
            "--html",
            "r.html",
            "--svg",
            "r.svg",
            "--frames",
            "4",
        ],
        d,
    );
    ok(&out);
    let again = read(&d.join("r.svg"));
    // Equal but for rounding (the trace keeps 3 decimals): the same elements.
    for class in ["heading", "point", "reward", "frame", "end", "outcome"] {
        let n = |s: &str| s.matches(&format!("class=\"{class}\"")).count();
        assert_eq!(n(&again), n(&svg), "{class}");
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
    ok(&brids(&["replay", "t.csv", "--svg", "alone.svg"], d));
    assert!(read(&d.join("alone.svg")).contains("From a trace alone"));
}

#[test]
fn malformed_inputs_exit_2_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(&brids(
        &[
            "episode",
            "operator",
            "--trace",
            "t.csv",
            "--iterations",
            "it.csv",
        ],
        d,
    ));
    let trace = read(&d.join("t.csv"));
    let mut lines: Vec<String> = trace.lines().map(String::from).collect();
    lines[2] = lines[2].replacen(",travel,", ",walking,", 1);
    std::fs::write(d.join("bad.csv"), lines.join("\n")).unwrap();
    let out = brids(&["replay", "bad.csv", "--html", "x.html"], d);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.csv:3") && err.contains("`walking` is not a phase"),
        "{err}"
    );
    assert!(!d.join("x.html").exists());
    let its = read(&d.join("it.csv")).replacen(",0,", ",zero,", 1);
    std::fs::write(d.join("bad_it.csv"), its).unwrap();
    let out = brids(
        &[
            "replay",
            "t.csv",
            "--iterations",
            "bad_it.csv",
            "--html",
            "x.html",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("bad_it.csv:2: column"),
        "{}",
        text(&out.stderr)
    );
    std::fs::write(d.join("learner.json"), "{\"format\": 1}").unwrap();
    let out = brids(&["policy", "learner.json", "--svg", "p.svg"], d);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("learner.json:1"),
        "{}",
        text(&out.stderr)
    );
    // No output asked for; --frames without --svg.
    assert_eq!(brids(&["episode", "B"], d).status.code(), Some(2));
    assert_eq!(
        brids(&["episode", "B", "--frames", "3", "--html", "h.html"], d)
            .status
            .code(),
        Some(2)
    );
    assert_eq!(brids(&["replay", "t.csv"], d).status.code(), Some(2));
    let out = brids(&["replay", "nosuch.csv", "--html", "x.html"], d);
    assert!(
        text(&out.stderr).contains("nosuch.csv"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_run_directory_gets_an_index_replays_and_policies() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(&brids(
        &[
            "run", "B", "random", "--seeds", "2", "--out", "run", "--quiet",
        ],
        d,
    ));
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
    assert_eq!(index.matches(r#"class="policy-panel""#).count(), 4);
    // brids open prints the path (no desktop here: nothing is started).
    let out = ok(&brids(&["open", "run"], d));
    assert_eq!(out.trim(), "run/index.html");
    // A replay of a run's episode, faithful to what the run recorded (no warning).
    let out = brids(
        &[
            "replay",
            "run",
            "--experiment",
            "B",
            "--replication",
            "1",
            "--episode",
            "3",
            "--html",
            "b.html",
        ],
        d,
    );
    assert!(ok(&out).contains("episode 3 of B (replication 1"));
    assert!(
        !text(&out.stderr).contains("warning"),
        "{}",
        text(&out.stderr)
    );
    assert!(read(&d.join("b.html")).contains("B · replication 1 · episode 3"));
    // The run's only learner, by default; a scripted one learns nothing.
    ok(&brids(&["policy", "run", "--svg", "p.svg"], d));
    assert!(read(&d.join("p.svg")).contains("B, replication 0, after episode 30"));
    let out = brids(
        &["policy", "run", "--experiment", "random", "--svg", "p.svg"],
        d,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("learns nothing"));
    let out = brids(&["replay", "run", "--html", "x.html"], d);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--episode"));
    let out = brids(
        &[
            "replay",
            "run",
            "--experiment",
            "B",
            "--replication",
            "5",
            "--episode",
            "1",
            "--html",
            "x.html",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--replication 5"),
        "{}",
        text(&out.stderr)
    );
    // An older run without index.html: brids open writes it.
    std::fs::remove_file(run.join("index.html")).unwrap();
    ok(&brids(&["open", "run", "--no-browser"], d));
    assert_eq!(read(&run.join("index.html")), index);
}

#[test]
fn policy_of_a_checkpointed_learner_state() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = brids(
        &[
            "run",
            "A",
            "--seeds",
            "1",
            "--out",
            "run",
            "--quiet",
            "--checkpoint",
            "episode",
            "--threads",
            "1",
            "--stop-after-episodes",
            "4",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let state = d.join("run/checkpoints/A/r00000/learner.json");
    assert!(state.is_file());
    let arena = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/arena_v1.toml");
    ok(&brids(
        &[
            "policy",
            state.to_str().unwrap(),
            "--arena",
            arena,
            "--svg",
            "p.svg",
        ],
        d,
    ));
    let svg = read(&d.join("p.svg"));
    // A does not share: two robots, four fields each, named after the arena's areas.
    assert_eq!(svg.matches(r#"class="policy-panel""#).count(), 8);
    assert!(
        svg.contains("robot 1 · area4") && svg.contains("(4 episodes)"),
        "policy"
    );
}
