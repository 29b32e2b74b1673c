//! What a run directory promises (docs/EXPERIMENTS.md, "Guarantees"): one writer at a
//! time, inputs verified on resume, every file read on resume validated, nothing made
//! before everything is checked, limits on what a run may ask for.

use brids_lab::LabError;
use brids_lab::lock::RunLock;
use brids_lab::preset::{self, Preset};
use brids_lab::run::{self, CheckpointMode, Manifest, ResumeOptions, RunOptions};
use std::path::{Path, PathBuf};

mod common;
use common::load;

fn opts(mode: CheckpointMode, stop_after: Option<usize>) -> RunOptions {
    RunOptions {
        seeds: Some(3),
        run_seed: 5,
        threads: 1,
        checkpoint: mode,
        stop_after_episodes: stop_after,
        command: "test".into(),
        ..RunOptions::default()
    }
}

/// B with 6 episodes and the operator, 3 seeds each, on one thread (so the job order is
/// B r0, r1, r2, then the operator's), stopped after `stop_after` episodes.
fn stopped(parent: &Path, name: &str, mode: CheckpointMode, stop_after: usize) -> PathBuf {
    let dir = parent.join(name);
    let presets = vec![load("B", &["experiment.episodes=6"]), load("operator", &[])];
    let e = run::run(&presets, &dir, &opts(mode, Some(stop_after))).unwrap_err();
    assert!(matches!(e, LabError::Stopped { .. }), "{e}");
    dir
}

fn edit(path: &Path, f: impl FnOnce(String) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    let new = f(text.clone());
    assert_ne!(text, new, "the edit changed nothing in {}", path.display());
    std::fs::write(path, new).unwrap();
}

/// Resume must refuse with a usage error whose message contains every `needles`.
fn refused(dir: &Path, needles: &[&str]) {
    let e = run::resume(dir, 1, None).unwrap_err();
    let msg = e.to_string();
    assert!(e.is_usage(), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "`{n}` not in: {msg}");
    }
}

#[test]
fn checkpoint_files_of_another_replication_or_edited_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    // B r0 stopped after 4 of 6 episodes; in `other`, r0 finished and r1 stopped after 4.
    let base = stopped(tmp.path(), "base", CheckpointMode::Episode, 4);
    let other = stopped(tmp.path(), "other", CheckpointMode::Episode, 10);
    let cp = |d: &Path, r: u32| run::checkpoint_dir(d, "B", r);
    let fresh = |name: &str| {
        let d = tmp.path().join(name);
        copy_dir(&base, &d);
        d
    };
    // Rows labelled with another replication: the checksum tells; resealed (as if brids
    // had written them), the rows do.
    let d = fresh("relabelled");
    edit(&cp(&d, 0).join("episodes.csv"), |t| {
        t.replace("\nB,0,", "\nB,1,")
    });
    refused(&d, &["episodes.csv", "does not match its checksum"]);
    reseal(&cp(&d, 0), "episodes.csv");
    refused(
        &d,
        &["episodes.csv", "line 2: replication is 1, expected 0"],
    );
    // A duplicated row.
    let d = fresh("duplicated");
    edit(&cp(&d, 0).join("episodes.csv"), |t| {
        let lines: Vec<&str> = t.lines().collect();
        format!(
            "{}\n{}\n{}\n",
            lines[..3].join("\n"),
            lines[2],
            lines[3..].join("\n")
        )
    });
    reseal(&cp(&d, 0), "episodes.csv");
    refused(&d, &["episodes.csv", "line 4: episode is 2, expected 3"]);
    // A result word that is not `success` or `failure`.
    let d = fresh("result");
    edit(&cp(&d, 0).join("episodes.csv"), |t| {
        t.replacen(",failure,", ",maybe,", 1)
            .replacen(",success,success,", ",maybe,success,", 1)
    });
    reseal(&cp(&d, 0), "episodes.csv");
    refused(&d, &["episodes.csv", "maybe"]);
    // learner.json of replication 1 copied into replication 0's folder (same episode
    // count, so only its RNG seed tells).
    let d = fresh("copied");
    std::fs::copy(
        cp(&other, 1).join("learner.json"),
        cp(&d, 0).join("learner.json"),
    )
    .unwrap();
    refused(&d, &["learner.json", "does not match its checksum"]);
    reseal(&cp(&d, 0), "learner.json");
    refused(&d, &["learner.json", "another replication"]);
    // `episodes_completed` lowered by hand.
    let d = fresh("lowered");
    edit(&cp(&d, 0).join("learner.json"), |t| {
        t.replace("\"episodes_completed\": 4,", "\"episodes_completed\": 3,")
    });
    reseal(&cp(&d, 0), "learner.json");
    refused(&d, &["learner.json", "episodes_completed = 3"]);
    // A checkpoint without its checksum log (removed, or from an older brids).
    let d = fresh("unsealed");
    std::fs::remove_file(cp(&d, 0).join("checksums.csv")).unwrap();
    refused(&d, &["episodes.csv", "has no checksum", "remove"]);
    // The untouched directory resumes.
    run::resume(&base, 1, None).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::create_dir_all(to).unwrap();
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

/// Appends a checksum line for `rel` as it now is, as if brids had written it: the
/// content checks must then catch what the checksum cannot.
fn reseal(dir: &Path, rel: &str) {
    let bytes = std::fs::read(dir.join(rel)).unwrap();
    let c = brids_lab::rundir::Checksum::of(&bytes);
    let mut log = std::fs::read_to_string(dir.join("checksums.csv")).unwrap();
    log.push_str(&format!("{rel},{:016x},{}\n", c.fnv1a64, c.bytes));
    std::fs::write(dir.join("checksums.csv"), log).unwrap();
}

#[test]
fn replication_files_are_checked_by_checksum_and_by_content() {
    let tmp = tempfile::tempdir().unwrap();
    // B r0 and r1 finished, r2 stopped after 1 episode.
    let base = stopped(tmp.path(), "base", CheckpointMode::Replication, 13);
    let rel = "replications/B/r00001.csv";
    let fresh = |name: &str| {
        let d = tmp.path().join(name);
        copy_dir(&base, &d);
        d
    };
    // Header only: the checksum does not match.
    let d = fresh("header");
    edit(&d.join(rel), |t| format!("{}\n", t.lines().next().unwrap()));
    refused(&d, &["r00001.csv", "does not match its checksum"]);
    // Header only, with a matching checksum: 0 rows for 6 episodes.
    reseal(&d, rel);
    refused(&d, &["r00001.csv", "0 episode rows, expected 6"]);
    // Empty.
    let d = fresh("empty");
    std::fs::write(d.join(rel), "").unwrap();
    reseal(&d, rel);
    refused(&d, &["r00001.csv", "header"]);
    // Every row twice (12 rows), with a matching checksum.
    let d = fresh("doubled");
    edit(&d.join(rel), |t| {
        let (head, rows) = t.split_once('\n').unwrap();
        format!("{head}\n{rows}{rows}")
    });
    reseal(&d, rel);
    refused(&d, &["r00001.csv", "12 episode rows, expected 6"]);
    // Rows of another replication under this name.
    let d = fresh("swapped");
    std::fs::copy(d.join("replications/B/r00000.csv"), d.join(rel)).unwrap();
    reseal(&d, rel);
    refused(&d, &["r00001.csv", "line 2: replication is 0, expected 1"]);
    // A file brids never wrote.
    let d = fresh("foreign");
    std::fs::copy(d.join(rel), d.join("replications/B/r00002.csv")).unwrap();
    refused(&d, &["r00002.csv", "no checksum"]);
    // The untouched directory resumes to the uninterrupted result.
    let full = tmp.path().join("full");
    let presets = vec![load("B", &["experiment.episodes=6"]), load("operator", &[])];
    run::run(&presets, &full, &opts(CheckpointMode::Replication, None)).unwrap();
    run::resume(&base, 2, None).unwrap();
    let read = |d: &Path| std::fs::read(d.join("episodes.csv")).unwrap();
    assert_eq!(read(&full), read(&base));
}

#[test]
fn run_json_and_config_resolved_are_checked_against_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let base = stopped(tmp.path(), "base", CheckpointMode::Replication, 8);
    let d = tmp.path().join("config");
    copy_dir(&base, &d);
    edit(&d.join("config.resolved.toml"), |t| {
        t.replacen("seeds = 3", "seeds = 4", 1)
    });
    refused(
        &d,
        &[
            "config.resolved.toml",
            "does not match its hash in run.json",
        ],
    );
    let d = tmp.path().join("manifest");
    copy_dir(&base, &d);
    edit(&d.join("run.json"), |t| {
        t.replacen("\"seeds\": 3", "\"seeds\": 2", 1)
    });
    refused(&d, &["run.json", "checksum"]);
    // Both edited consistently, run.json resealed: the sections still disagree.
    let d = tmp.path().join("both");
    copy_dir(&base, &d);
    rewrite_manifest(&d, |m| m.experiments[0].seeds = 2);
    refused(&d, &["config.resolved.toml", "run.json says 2 seeds"]);
}

fn rewrite_manifest(dir: &Path, f: impl FnOnce(&mut Manifest)) {
    let path = dir.join("run.json");
    let mut m: Manifest = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    f(&mut m);
    m.seal();
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

#[test]
fn changed_inputs_and_builds_are_refused_unless_accepted() {
    let tmp = tempfile::tempdir().unwrap();
    let fis = tmp.path().join("reward.fcl");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/fis/reward.fcl"),
        &fis,
    )
    .unwrap();
    let set = format!("learner.reward.fis=\"{}\"", fis.display());
    let presets = vec![load("B", &["experiment.episodes=6", &set])];
    let dir = tmp.path().join("run");
    run::run(&presets, &dir, &opts(CheckpointMode::Replication, Some(7))).unwrap_err();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    let fis_path = fis.display().to_string();
    let rec = m["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["path"] == fis_path.as_str())
        .expect("the FIS file is a recorded input");
    assert_eq!(rec["read_on_resume"], true);
    assert_eq!(rec["used_as"][0], "B learner.reward.fis");
    // Edit the FIS file between the stop and the resume.
    edit(&fis, |t| format!("{t}\n"));
    refused(
        &dir,
        &[&fis_path, "content changed", "--accept-changed-inputs"],
    );
    // Another build ran the run so far.
    rewrite_manifest(&dir, |m| m.git_commit = "0123abc".into());
    refused(&dir, &["the brids build", "0123abc"]);
    let accept = ResumeOptions {
        threads: 1,
        accept_changed_inputs: true,
        command: "brids resume --accept-changed-inputs".into(),
        stop: None,
    };
    run::open_resume(&dir, &accept).unwrap().run(None).unwrap();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    let acc = &m["accepted_changes"][0];
    assert_eq!(acc["command"], "brids resume --accept-changed-inputs");
    let changes = acc["changes"].as_array().unwrap();
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert_eq!(m["status"], "complete");
    // The accepted state is the new reference: a plain resume now passes.
    run::resume(&dir, 1, None).unwrap();
}

#[test]
fn one_writer_at_a_time() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = stopped(tmp.path(), "run", CheckpointMode::Replication, 4);
    let held = RunLock::acquire(&dir).unwrap();
    let e = run::resume(&dir, 1, None).unwrap_err();
    assert!(matches!(e, LabError::Locked { .. }), "{e}");
    assert!(
        e.to_string()
            .contains(&format!("pid {}", std::process::id())),
        "{e}"
    );
    // And `run` into it is refused whoever holds it.
    let e = run::run(
        &[load("random", &[])],
        &dir,
        &opts(CheckpointMode::Replication, None),
    )
    .unwrap_err();
    assert!(e.to_string().contains("exists and is not empty"), "{e}");
    drop(held);
    run::resume(&dir, 1, None).unwrap();
}

#[test]
fn temporary_files_of_killed_writers_are_removed_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = stopped(tmp.path(), "run", CheckpointMode::Episode, 8);
    let orphans = [
        dir.join("replications/B/.r00001.csv.tmp-99999-0"),
        dir.join("checkpoints/B/r00001/.learner.json.tmp-99999-1"),
        dir.join(".run.json.tmp-99999-2"),
    ];
    for o in &orphans {
        std::fs::create_dir_all(o.parent().unwrap()).unwrap();
        std::fs::write(o, "partial").unwrap();
    }
    run::resume(&dir, 1, None).unwrap();
    for o in &orphans {
        assert!(!o.exists(), "{} left", o.display());
    }
}

#[test]
fn nothing_is_made_before_everything_is_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    for (set, needle) in [
        ("sim.arena=/nonexistent/arena.toml", "No such file"),
        ("sim.arena=/dev/zero", "not a regular file"),
        (
            "learner.reward.fis=/nonexistent/r.fcl",
            "learner.reward.fis",
        ),
    ] {
        let e = run::run(
            &[load("B", &[set])],
            &out,
            &opts(CheckpointMode::Replication, None),
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            e.is_usage() && msg.contains(needle) && msg.contains("preset B"),
            "{msg}"
        );
        assert!(!out.exists(), "{set} left {}", out.display());
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0, "{set}");
    }
}

fn load_text(text: &str) -> Result<Preset, LabError> {
    preset::load_str(text, Path::new("big.toml"), &[], &preset::repo_root())
}

#[test]
fn limits_are_checked_at_load_naming_the_field_and_the_limit() {
    for (field, line) in [
        ("experiment.episodes", "episodes = 4294967296"),
        ("experiment.beetles", "episodes = 3\nbeetles = 100000000"),
        ("experiment.seeds", "episodes = 3\nseeds = 1000000000000"),
    ] {
        let e = load_text(&format!("[experiment]\nid = \"X\"\n{line}\n")).unwrap_err();
        let msg = e.to_string();
        assert!(
            e.is_usage() && msg.contains(field) && msg.contains("exceeds the limit"),
            "{msg}"
        );
    }
    let tmp = tempfile::tempdir().unwrap();
    let p = vec![load("random", &[])];
    for (o, needle) in [
        (
            RunOptions {
                seeds: Some(1_000_000_000_000),
                ..opts(CheckpointMode::Replication, None)
            },
            "--seeds",
        ),
        (
            RunOptions {
                threads: 5000,
                ..opts(CheckpointMode::Replication, None)
            },
            "--threads",
        ),
    ] {
        let e = run::run(&p, &tmp.path().join("x"), &o).unwrap_err();
        assert!(e.is_usage() && e.to_string().contains(needle), "{e}");
    }
    // 30 episodes × 100,000 seeds × 7 experiments = 21,000,000 > 20,000,000.
    let many: Vec<Preset> = (0..7)
        .map(|i| load("random", &[&format!("experiment.id=r{i}")]))
        .collect();
    let o = RunOptions {
        seeds: Some(100_000),
        ..opts(CheckpointMode::Replication, None)
    };
    let e = run::run(&many, &tmp.path().join("x"), &o).unwrap_err();
    assert!(
        e.to_string()
            .contains("21000000 exceeds the limit of 20000000"),
        "{e}"
    );
    assert!(!tmp.path().join("x").exists());
}
