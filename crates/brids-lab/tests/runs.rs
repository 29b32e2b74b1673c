//! End-to-end runs: every preset, resume equals uninterrupted, thread-count independence,
//! preset errors.

use brids_lab::LabError;
use brids_lab::overrides::Override;
use brids_lab::preset::{self, DEFAULT_RUN, Preset};
use brids_lab::run::{self, CheckpointMode, RunOptions};
use std::path::Path;

mod common;
use common::load;

fn opts(seeds: usize, threads: usize) -> RunOptions {
    RunOptions {
        seeds: Some(seeds),
        run_seed: 7,
        threads,
        command: "test".into(),
        ..RunOptions::default()
    }
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap()
}

#[test]
fn every_preset_runs_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let presets: Vec<Preset> = DEFAULT_RUN.iter().map(|n| load(n, &[])).collect();
    let out = run::run(&presets, &tmp.path().join("run"), &opts(2, 2)).unwrap();
    let dir = &out.dir;
    for f in [
        "run.json",
        "config.resolved.toml",
        "seeds.csv",
        "episodes.csv",
        "summary.json",
        "report.md",
        "fig11_A.svg",
        "fig12_B.svg",
        "learning_curves.svg",
        "table2.svg",
        "index.html",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // One row per episode, plus the header.
    let rows = read(dir, "episodes.csv").lines().count() - 1;
    let expected: usize = presets.iter().map(|p| 2 * p.episodes()).sum();
    assert_eq!(rows, expected);
    // summary.json has the required fields for every experiment.
    let summary: serde_json::Value = serde_json::from_str(&read(dir, "summary.json")).unwrap();
    for p in &presets {
        let e = &summary["experiments"][p.id()];
        for k in ["success_rate", "success_ci_low", "success_ci_high"] {
            let v = e[k].as_f64().unwrap_or_else(|| panic!("{} {k}", p.id()));
            assert!((0.0..=1.0).contains(&v));
        }
        assert_eq!(e["seeds"].as_u64(), Some(2));
        assert_eq!(e["episodes"].as_u64(), Some(p.episodes() as u64));
        assert!(e["success_ci_low"].as_f64() <= e["success_rate"].as_f64());
    }
    // A vs B and III vs II are compared.
    assert_eq!(out.comparisons.len(), 2);
    let report = read(dir, "report.md");
    assert!(report.contains("## Table 2") && report.contains("## Table 1"));
    assert!(report.contains("| B | ") && report.contains("53.3 %"));
    let manifest: serde_json::Value = serde_json::from_str(&read(dir, "run.json")).unwrap();
    assert_eq!(manifest["status"], "complete");
    // The resolved config reloads and names every default.
    let resolved = read(dir, "config.resolved.toml");
    assert!(resolved.contains("[B.learner.alpha]") && resolved.contains("spray_s"));
    // Scripted actors record no α and ε; learners do.
    let csv = read(dir, "episodes.csv");
    assert!(
        csv.lines()
            .any(|l| l.starts_with("operator,") && l.ends_with(",,"))
    );
    assert!(
        csv.lines()
            .any(|l| l.starts_with("B,") && l.contains(",0.85,0.3"))
    );
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let presets = vec![load("A", &[]), load("random", &[])];
    let one = run::run(&presets, &tmp.path().join("t1"), &opts(4, 1)).unwrap();
    let three = run::run(&presets, &tmp.path().join("t3"), &opts(4, 3)).unwrap();
    assert_eq!(
        read(&one.dir, "episodes.csv"),
        read(&three.dir, "episodes.csv")
    );
    assert_eq!(
        read(&one.dir, "summary.json"),
        read(&three.dir, "summary.json")
    );
}

/// Stops a one-thread run after `stop_after` episodes (the job order is then fixed: B's
/// replications 0, 1, 2 of 6 episodes, then the operator's of 30), resumes it on two
/// threads and compares with an uninterrupted run.
fn interrupted_then_resumed(mode: CheckpointMode, stop_after: usize, pending_expected: usize) {
    let tmp = tempfile::tempdir().unwrap();
    let presets = vec![load("B", &["experiment.episodes=6"]), load("operator", &[])];
    let full = run::run(&presets, &tmp.path().join("full"), &opts(3, 2)).unwrap();
    let part_dir = tmp.path().join("part");
    let o = RunOptions {
        checkpoint: mode,
        stop_after_episodes: Some(stop_after),
        ..opts(3, 1)
    };
    let err = run::run(&presets, &part_dir, &o).unwrap_err();
    assert!(matches!(err, LabError::Stopped { .. }), "{err}");
    assert!(!part_dir.join("episodes.csv").exists());
    let m: serde_json::Value = serde_json::from_str(&read(&part_dir, "run.json")).unwrap();
    assert_eq!(m["status"], "running");
    let pending = run::pending_episodes(&part_dir).unwrap();
    assert_eq!(pending, pending_expected);
    if mode == CheckpointMode::Episode {
        // Some replication stopped between episodes left its learner state behind.
        let cps = part_dir.join("checkpoints/B");
        assert!(cps.is_dir(), "no checkpoint written");
    }
    let resumed = run::resume(&part_dir, 2, None).unwrap();
    assert_eq!(
        read(&full.dir, "episodes.csv"),
        read(&resumed.dir, "episodes.csv")
    );
    assert_eq!(
        read(&full.dir, "summary.json"),
        read(&resumed.dir, "summary.json")
    );
    let m: serde_json::Value = serde_json::from_str(&read(&part_dir, "run.json")).unwrap();
    assert_eq!(m["status"], "complete");
}

#[test]
fn resume_equals_uninterrupted_with_episode_checkpoints() {
    // B r0 stops after 4 of its 6 episodes, saved: 3·6 + 3·30 − 4 = 104 to go.
    interrupted_then_resumed(CheckpointMode::Episode, 4, 104);
}

#[test]
fn resume_equals_uninterrupted_with_replication_checkpoints() {
    // B r0 finishes, r1 stops after 3 episodes (lost): 108 − 6 = 102 to go.
    interrupted_then_resumed(CheckpointMode::Replication, 9, 102);
}

#[test]
fn overrides_change_the_run_and_are_recorded() {
    let p = load(
        "B",
        &[
            "learner.epsilon.start=0.25",
            "experiment.episodes=4",
            "sim.timing.spray_s=6.5",
        ],
    );
    assert_eq!(p.episodes(), 4);
    assert_eq!(p.learner.epsilon().start(), 0.25);
    assert_eq!(p.sim.timing.spray_s, 6.5);
    let toml = p.to_toml();
    assert!(toml.contains("spray_s = 6.5"), "{toml}");
    let tmp = tempfile::tempdir().unwrap();
    let out = run::run(&[p], &tmp.path().join("o"), &opts(1, 1)).unwrap();
    let m: serde_json::Value = serde_json::from_str(&read(&out.dir, "run.json")).unwrap();
    assert_eq!(m["overrides"][0], "learner.epsilon.start=0.25");
    assert!(read(&out.dir, "episodes.csv").contains(",0.85,0.25\n"));
}

fn load_text(text: &str, overrides: &[&str]) -> Result<Preset, LabError> {
    let ov: Vec<Override> = overrides
        .iter()
        .map(|s| Override::parse(s).unwrap())
        .collect();
    preset::load_str(text, Path::new("my.toml"), &ov, &preset::repo_root())
}

#[test]
fn preset_errors_name_file_and_field() {
    let base = "[experiment]\nid = \"X\"\nepisodes = 3\n";
    // Unknown field, with its line.
    let e = load_text(&format!("{base}episodez = 4\n"), &[]).unwrap_err();
    let msg = e.to_string();
    assert!(e.is_usage());
    assert!(
        msg.contains("my.toml") && msg.contains("episodez") && msg.contains("line 4"),
        "{msg}"
    );
    // Unknown field in a nested learner section.
    let e = load_text(&format!("{base}[learner.alpha]\nstrat = 0.5\n"), &[]).unwrap_err();
    assert!(e.to_string().contains("strat"), "{e}");
    // Unknown simulator parameter.
    let e = load_text(&format!("{base}[sim.beetle]\nspeed = 2\n"), &[]).unwrap_err();
    assert!(
        e.to_string().contains("speed") && e.to_string().contains("my.toml"),
        "{e}"
    );
    // Every invalid value reported at once, named by its path.
    let e = load_text(
        "[experiment]\nid = \"X\"\nepisodes = 0\nbeetle_order = [1, 5]\n[learner]\ngamma = 2.0\n",
        &[],
    )
    .unwrap_err();
    let msg = e.to_string();
    for field in [
        "experiment.episodes",
        "experiment.beetle_order[1]",
        "learner.gamma",
    ] {
        assert!(msg.contains(field), "{field} not in {msg}");
    }
    // A bad override is named.
    let e = load_text(base, &["experiment.episodes=many"]).unwrap_err();
    assert!(
        e.to_string().contains("--set experiment.episodes=many"),
        "{e}"
    );
    // A missing required field.
    let e = load_text("[experiment]\nid = \"X\"\n", &[]).unwrap_err();
    assert!(e.to_string().contains("episodes"), "{e}");
}

#[test]
fn seeds_are_the_documented_function_of_run_seed_id_and_replication() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run::run(
        &[load("A", &["experiment.episodes=1"])],
        &tmp.path().join("s"),
        &opts(3, 1),
    )
    .unwrap();
    let seeds = read(&out.dir, "seeds.csv");
    let line = seeds.lines().nth(2).unwrap();
    let expected = format!(
        "A,1,{},{}",
        brids_lab::seeds::replication_seed(7, "A", 1),
        brids_lab::seeds::beetle_seed(7, 1)
    );
    assert_eq!(line, expected);
}
