//! The bandit learner of presets `B+`, `II+`, `B+model`, `B+park` and `II+model` in the lab (issue 14): the presets load
//! with every bandit default written out, runs are deterministic, an interrupted run
//! with episode checkpoints (`bandit.json` after every episode) resumes to the records of
//! an uninterrupted one, and a corrupted bandit state is refused by name.

use brids_lab::Experiment;
use brids_lab::LabError;
use brids_lab::preset::Actor;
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
fn presets_load_and_the_paper_presets_have_no_bandit_section() {
    let b = load("B+", &[]);
    assert_eq!(b.file.experiment.actor, Actor::Bandit);
    assert!(
        b.bandit
            .as_ref()
            .is_some_and(|p| p.pool_robots && p.share_fields)
    );
    assert!(b.to_toml().contains("[bandit]"));
    let ii = load("II+", &["bandit.mirror=false"]);
    assert!(ii.bandit.as_ref().is_some_and(|p| !p.mirror));
    assert_eq!(ii.learner.robots(), 1);
    let paper = load("B", &[]);
    assert!(paper.bandit.is_none() && !paper.to_toml().contains("[bandit]"));
}

#[test]
fn b_plus_hold_holds_by_episode_and_b_plus_is_unchanged() {
    let h = load("B+hold", &[]);
    assert!(
        h.bandit
            .as_ref()
            .is_some_and(|p| p.hold == brids_learn::HoldMode::Episode)
    );
    assert!(h.to_toml().contains("hold = \"episode\""));
    // B+ leaves Hold off, and off is not written (its resolved files are unchanged).
    let b = load("B+", &[]);
    assert!(b.bandit.as_ref().is_some_and(|p| p.hold.is_off()));
    assert!(!b.to_toml().contains("\nhold ="));
    // Nor are the response model's fields at their defaults.
    for field in ["model = \"table\"", "\nhold_signal =", "\nact_margin_cm ="] {
        assert!(!b.to_toml().contains(field), "{field}");
    }
}

#[test]
fn b_plus_model_loads_and_resumes_from_episode_checkpoints() {
    let m = load("B+model", &[]);
    let p = m.bandit.as_ref().unwrap();
    assert_eq!(p.model, brids_learn::ValueModel::Response);
    assert_eq!(p.hold, brids_learn::HoldMode::Episode);
    assert_eq!(p.act_margin_cm, 10.0);
    assert_eq!(load("II+model", &[]).learner.robots(), 1);
    // An interrupted run resumes to the records of an uninterrupted one.
    let tmp = tempfile::tempdir().unwrap();
    let presets = vec![load("B+model", &["experiment.episodes=6"])];
    let full = run::run(&presets, &tmp.path().join("full"), &opts(3, 2)).unwrap();
    let part = tmp.path().join("part");
    let o = RunOptions {
        checkpoint: CheckpointMode::Episode,
        stop_after_episodes: Some(4),
        ..opts(3, 1)
    };
    run::run(&presets, &part, &o).unwrap_err();
    let state = read(&run::checkpoint_dir(&part, "B+model", 0), "bandit.json");
    assert!(state.contains("\"response\"") && state.contains("\"episode_progress\""));
    let resumed = run::resume(&part, 2, None).unwrap();
    assert_eq!(
        read(&full.dir, "episodes.csv"),
        read(&resumed.dir, "episodes.csv")
    );
}

#[test]
fn a_bad_bandit_value_is_named() {
    let root = brids_lab::preset::repo_root();
    let path = brids_lab::preset::find_preset("B+", &root).unwrap();
    let ov = [brids_lab::overrides::Override::parse("bandit.noise_cm=-1").unwrap()];
    let e = brids_lab::preset::load(&path, &ov, &root).unwrap_err();
    assert!(e.to_string().contains("bandit.noise_cm"), "{e}");
}

#[test]
fn replications_are_deterministic_and_learn_something() {
    let p = load("B+", &["experiment.episodes=8"]);
    let e = Experiment::new(&p).unwrap();
    let a = e.replicate(3, 0).unwrap();
    assert_eq!(a, e.replicate(3, 0).unwrap());
    assert_ne!(a, e.replicate(3, 1).unwrap());
    // A bandit reports no α or ε.
    assert!(a.iter().all(|r| r.alpha.is_none() && r.epsilon.is_none()));
}

#[test]
fn resume_with_episode_checkpoints_equals_uninterrupted() {
    let tmp = tempfile::tempdir().unwrap();
    let presets = vec![load("B+", &["experiment.episodes=6"])];
    let full = run::run(&presets, &tmp.path().join("full"), &opts(3, 2)).unwrap();
    let part = tmp.path().join("part");
    let o = RunOptions {
        checkpoint: CheckpointMode::Episode,
        stop_after_episodes: Some(4),
        ..opts(3, 1)
    };
    let err = run::run(&presets, &part, &o).unwrap_err();
    assert!(matches!(err, LabError::Stopped { .. }), "{err}");
    let cp = run::checkpoint_dir(&part, "B+", 0);
    let state = read(&cp, "bandit.json");
    assert!(state.contains("\"episodes_completed\": 4"), "{state}");
    // B+ r0 stopped after 4 of its 6 episodes, saved: 3 · 6 − 4 = 14 to go.
    assert_eq!(run::pending_episodes(&part).unwrap(), 14);
    let resumed = run::resume(&part, 2, None).unwrap();
    assert_eq!(
        read(&full.dir, "episodes.csv"),
        read(&resumed.dir, "episodes.csv")
    );
}

#[test]
fn a_corrupted_bandit_state_is_refused_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let presets = vec![load("B+", &["experiment.episodes=6"])];
    let part = tmp.path().join("part");
    let o = RunOptions {
        checkpoint: CheckpointMode::Episode,
        stop_after_episodes: Some(4),
        ..opts(3, 1)
    };
    run::run(&presets, &part, &o).unwrap_err();
    let cp = run::checkpoint_dir(&part, "B+", 0);
    let text = read(&cp, "bandit.json").replace("\"states\": 8", "\"states\": 9");
    std::fs::write(cp.join("bandit.json"), &text).unwrap();
    let e = run::resume(&part, 1, None).unwrap_err().to_string();
    assert!(
        e.contains("bandit.json") && e.contains("does not match its checksum"),
        "{e}"
    );
    // Resealed, as if brids had written it: the content check tells.
    let c = brids_lab::rundir::Checksum::of(text.as_bytes());
    let mut log = std::fs::read_to_string(cp.join("checksums.csv")).unwrap();
    log.push_str(&format!("bandit.json,{:016x},{}\n", c.fnv1a64, c.bytes));
    std::fs::write(cp.join("checksums.csv"), log).unwrap();
    let e = run::resume(&part, 1, None).unwrap_err();
    let msg = format!("{e}");
    assert!(
        msg.contains("bandit.json") && msg.contains("states is 9"),
        "{msg}"
    );
}

#[test]
fn every_ablation_preset_differs_from_its_base_in_its_bandit_fields() {
    let root = brids_lab::preset::repo_root();
    let mut seen = 0;
    let repo = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    for entry in std::fs::read_dir(repo.join("configs/ablations")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        // B+model-X removes one ingredient of B+model: one field, or two where the
        // second only goes with the first (the margin needs the progress signal; the
        // table keeps B+'s noise).
        let (base, allowed) = match name.strip_prefix("B+model-") {
            Some("progress" | "response") => (load("B+model", &[]), 2),
            Some(_) => (load("B+model", &[]), 1),
            None => (load("B+", &[]), 1),
        };
        let base_bandit = toml::Value::try_from(base.file.bandit.clone().unwrap()).unwrap();
        let p = brids_lab::preset::load(&path, &[], &root).unwrap();
        assert_eq!(p.file.experiment.actor, Actor::Bandit);
        assert_eq!(p.file.learner, base.file.learner, "{}", path.display());
        let b = toml::Value::try_from(p.file.bandit.clone().unwrap()).unwrap();
        let (x, y) = (b.as_table().unwrap(), base_bandit.as_table().unwrap());
        // Fields at their default are not written: count those only one side has too.
        let differing = x.iter().filter(|(k, v)| y.get(*k) != Some(v)).count()
            + y.keys().filter(|k| !x.contains_key(*k)).count();
        assert_eq!(differing, allowed, "{}", path.display());
        seen += 1;
    }
    assert_eq!(seen, 17);
}

#[test]
fn b_park_is_b_model_with_the_holder_parked() {
    let park = load("B+park", &[]);
    let model = load("B+model", &[]);
    assert_eq!(
        park.bandit.as_ref().unwrap().hold_place,
        brids_learn::HoldPlace::Park
    );
    assert!(park.to_toml().contains("hold_place = \"park\""));
    // B+model stands, and standing is not written (its resolved files are unchanged).
    assert!(!model.to_toml().contains("hold_place"));
    // The two [bandit] tables differ in hold_place alone; [learner] is the same.
    let (p, m) = (
        toml::Value::try_from(park.file.bandit.clone().unwrap()).unwrap(),
        toml::Value::try_from(model.file.bandit.clone().unwrap()).unwrap(),
    );
    let (p, m) = (p.as_table().unwrap(), m.as_table().unwrap());
    let differing: Vec<&String> = p.keys().filter(|k| m.get(*k) != p.get(*k)).collect();
    assert_eq!(differing, ["hold_place"]);
    assert_eq!(park.file.learner, model.file.learner);
    // It runs (2 seeds × 3 episodes), and a run stopped after 2 episodes keeps a saved
    // state that says where holders wait.
    let tmp = tempfile::tempdir().unwrap();
    let presets = vec![load("B+park", &["experiment.episodes=3"])];
    let done = run::run(&presets, &tmp.path().join("r"), &opts(2, 1)).unwrap();
    assert_eq!(read(&done.dir, "episodes.csv").lines().count(), 1 + 2 * 3);
    let part = tmp.path().join("part");
    let o = RunOptions {
        checkpoint: CheckpointMode::Episode,
        stop_after_episodes: Some(2),
        ..opts(2, 1)
    };
    run::run(&presets, &part, &o).unwrap_err();
    let state = read(&run::checkpoint_dir(&part, "B+park", 0), "bandit.json");
    assert!(state.contains("\"hold_place\": \"park\""), "{state}");
    // Parking without Hold is refused by name.
    let root = brids_lab::preset::repo_root();
    let path = brids_lab::preset::find_preset("B+", &root).unwrap();
    let ov = [brids_lab::overrides::Override::parse("bandit.hold_place=park").unwrap()];
    let e = brids_lab::preset::load(&path, &ov, &root).unwrap_err();
    assert!(e.to_string().contains("bandit.hold_place"), "{e}");
}
