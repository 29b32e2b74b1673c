//! The `brids` binary: exit codes, error messages, and the commands end to end.

use std::path::Path;
use std::process::{Command, Output};

fn brids(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
        .current_dir(cwd)
        .env("BRIDS_ROOT", concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn malformed_preset_exits_2_naming_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[experiment]\nid = \"X\"\nepisodes = 3\n[learner.sharing]\nstrategy = \"fuzzy\"\n",
    )
    .unwrap();
    let out = brids(&["run", bad.to_str().unwrap(), "--seeds", "1"], tmp.path());
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("strategy"),
        "{err}"
    );
    assert!(err.contains("line 5"), "{err}");
    // Invalid values: every problem named.
    std::fs::write(
        &bad,
        "[experiment]\nid = \"X\"\nepisodes = 0\n[learner.alpha]\nfloor = 2.0\n",
    )
    .unwrap();
    let out = brids(&["run", bad.to_str().unwrap()], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("experiment.episodes") && err.contains("learner.alpha.floor"),
        "{err}"
    );
}

#[test]
fn usage_errors_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = brids(&["run", "nosuchpreset"], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("no preset `nosuchpreset`; looked in:"),
        "{err}"
    );
    assert!(
        err.contains("built-in:configs/experiments/nosuchpreset.toml"),
        "{err}"
    );
    let out = brids(&["run", "B", "--set", "novalue"], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    let out = brids(
        &["run", "B", "--set", "learner.alpah.start=0.1"],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("alpah"), "{}", text(&out.stderr));
    let out = brids(&["--frobnicate"], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    let out = brids(&["resume", tmp.path().to_str().unwrap()], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("run.json"));
}

#[test]
fn every_command_explains_itself() {
    let tmp = tempfile::tempdir().unwrap();
    for cmd in [
        vec!["--help"],
        vec!["run", "--help"],
        vec!["compare", "--help"],
        vec!["episode", "--help"],
        vec!["resume", "--help"],
        vec!["replay", "--help"],
        vec!["policy", "--help"],
        vec!["open", "--help"],
    ] {
        let out = brids(&cmd, tmp.path());
        assert_eq!(out.status.code(), Some(0), "{cmd:?}");
        assert!(
            text(&out.stdout).len() > 200,
            "{cmd:?}: {}",
            text(&out.stdout)
        );
    }
}

#[test]
fn run_compare_episode_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    let out = brids(
        &[
            "run",
            "random",
            "--seeds",
            "3",
            "--out",
            a.to_str().unwrap(),
            "--quiet",
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("| random |") && stdout.contains(a.to_str().unwrap()),
        "{stdout}"
    );
    // A changed parameter, compared.
    let out = brids(
        &[
            "run",
            "random",
            "--seeds",
            "3",
            "--out",
            b.to_str().unwrap(),
            "--quiet",
            "--set",
            "sim.timing.spray_s=12",
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = brids(
        &["compare", a.to_str().unwrap(), b.to_str().unwrap()],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let table = text(&out.stdout);
    // Two runs of one preset: each side named by its run too.
    let names = format!("random ({}) vs random ({})", b.display(), a.display());
    assert!(table.contains(&names), "{table}");
    // 3 seeds: p ≥ 2/2³ = 0.25 for the sign-flip test, and the table says so.
    assert!(table.contains("cannot go below 0.250"), "{table}");
    // One run seed: replication r faced the same beetles in both runs, so the paired test
    // is reported too.
    assert!(!table.contains("| – | – |"), "{table}");
    // One episode with its trajectory.
    let trace = tmp.path().join("trace.csv");
    let out = brids(
        &[
            "episode",
            "B",
            "--seed",
            "3",
            "--episode",
            "2",
            "--trace",
            trace.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(&trace).unwrap();
    assert!(
        csv.starts_with("time_s,iteration,phase"),
        "{}",
        &csv[..80.min(csv.len())]
    );
    assert!(csv.lines().count() > 10);
    // Interrupted with exit 1, resumed to the uninterrupted result.
    let c = tmp.path().join("c");
    let out = brids(
        &[
            "run",
            "random",
            "--seeds",
            "3",
            "--out",
            c.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
            "--stop-after-episodes",
            "40",
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let out = brids(&["resume", c.to_str().unwrap(), "--quiet"], tmp.path());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let read = |d: &Path| std::fs::read_to_string(d.join("episodes.csv")).unwrap();
    assert_eq!(read(&a), read(&c));
}

// `brids run` as a sweep will use it: configured comparisons, per-experiment overrides,
// and load-time errors that name every file and field at fault.

#[test]
fn comparisons_are_configured_and_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("run");
    let out = brids(
        &[
            "run",
            "A",
            "B",
            "--seeds",
            "2",
            "--quiet",
            "--set",
            "experiment.episodes=3",
            "--compare",
            "B:A:unpaired",
            "--out",
            out_dir.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("run.json")).unwrap()).unwrap();
    // Only the comparison asked for, not the paper's default B vs A.
    assert_eq!(
        run["comparisons"],
        serde_json::json!([{"a": "B", "b": "A", "paired": false}])
    );
    for e in run["experiments"].as_array().unwrap() {
        assert_eq!(e["overrides"], serde_json::json!(["experiment.episodes=3"]));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    let cmp = summary["comparisons"].as_array().unwrap();
    assert_eq!(cmp.len(), 1);
    assert_eq!(
        (cmp[0]["a"].as_str(), cmp[0]["b"].as_str()),
        (Some("B"), Some("A"))
    );
    assert!(cmp[0]["paired"].is_null(), "unpaired asked for: {}", cmp[0]);
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(report.contains("## Overrides per experiment"), "{report}");
    assert!(
        report.contains("| A | `experiment.episodes=3` |"),
        "{report}"
    );
}

#[test]
fn a_comparison_of_an_experiment_not_in_the_run_is_refused_before_anything_is_made() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("run");
    let out = brids(
        &[
            "run",
            "A",
            "--seeds",
            "1",
            "--compare",
            "A:Z",
            "--out",
            out_dir.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("`Z`"), "{}", text(&out.stderr));
    assert!(!out_dir.exists());
    let out = brids(&["run", "A", "--compare", "A"], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("BASELINE:OTHER"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn learner_fields_must_match_the_arena_areas() {
    let tmp = tempfile::tempdir().unwrap();
    let out = brids(
        &[
            "run",
            "B",
            "--seeds",
            "1",
            "--quiet",
            "--set",
            "learner.fields=3",
            "--out",
            "r",
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    // Both files are named, and both numbers.
    assert!(
        err.contains("B.toml") && err.contains("arena_v1.toml"),
        "{err}"
    );
    assert!(
        err.contains("learner.fields = 3") && err.contains("4 areas"),
        "{err}"
    );
}

#[test]
fn every_learner_problem_is_listed_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    // Two mistyped fields and one unknown one in [learner], written in the file.
    std::fs::write(
        &bad,
        "[experiment]\nid = \"X\"\nepisodes = 3\n[learner]\ngamma = \"high\"\nrobots = \"two\"\ncolour = 1\n",
    )
    .unwrap();
    let out = brids(&["run", bad.to_str().unwrap(), "--seeds", "1"], tmp.path());
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    for field in ["learner.gamma", "learner.robots", "learner.colour"] {
        assert!(err.contains(field), "{field} missing from:\n{err}");
    }
    // The same through --set, with an invalid value beside the mistyped ones.
    let out = brids(
        &[
            "run",
            "B",
            "--seeds",
            "1",
            "--set",
            "learner.gamma=\"x\"",
            "--set",
            "learner.robots=\"y\"",
            "--set",
            "learner.epsilon.start=3",
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    for field in ["learner.gamma", "learner.robots", "learner.epsilon.start"] {
        assert!(err.contains(field), "{field} missing from:\n{err}");
    }
}
