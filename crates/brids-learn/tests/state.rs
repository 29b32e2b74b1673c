//! The state file: exact round trip, clear errors, atomic replacement.

mod common;

use brids_learn::{
    FisModels, LearnError, LearnerConfig, LearnerParams, LearnerState, RewardKind, SharingKind,
    StateEncoding, Team,
};
use std::fs;
use std::path::Path;

fn params(edit: impl FnOnce(&mut LearnerConfig)) -> LearnerParams {
    let mut c = LearnerConfig::default();
    c.reward.model = RewardKind::Simple;
    c.sharing.strategy = SharingKind::WssAbsolute;
    edit(&mut c);
    c.validate("<test>").unwrap()
}

/// A team after a few episodes in the fake environment: non-trivial tables, expertise,
/// α, ε and RNG position.
fn trained(seed: u64, episodes: u64) -> Team {
    let mut t = Team::new(params(|_| {}), &FisModels::none(), seed).unwrap();
    for e in 0..episodes {
        common::run_episode(&mut t, 1000 + e);
    }
    t
}

fn tmp_files(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

#[test]
fn save_load_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    let t = trained(7, 4);
    assert!(t.q().as_slice().iter().any(|&v| v != 0.0));
    t.save(&path).unwrap();
    let back = LearnerState::load(&path, t.params()).unwrap();
    assert_eq!(&back, t.state());
    for (a, b) in back.q().as_slice().iter().zip(t.q().as_slice()) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    // Writing the loaded state gives the same bytes.
    assert_eq!(back.to_json(), fs::read_to_string(&path).unwrap());
    assert!(tmp_files(dir.path()).is_empty());
    // The file names its format and version.
    let text = fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("\"format\": \"brids-learner-state\"") && text.contains("\"version\": 1")
    );
}

#[test]
fn truncated_or_corrupted_files_give_clear_errors_and_stay_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("state.json");
    let t = trained(3, 2);
    t.save(&good).unwrap();
    let text = fs::read_to_string(&good).unwrap();

    // Truncated (a crash while someone else wrote it without our atomic write).
    let cut = dir.path().join("cut.json");
    fs::write(&cut, &text[..text.len() / 2]).unwrap();
    let err = LearnerState::load(&cut, t.params()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, LearnError::StateFormat { .. }), "{msg}");
    assert!(
        msg.contains("cut.json") && msg.contains("EOF") && msg.contains("line"),
        "{msg}"
    );
    assert_eq!(fs::read_to_string(&cut).unwrap(), text[..text.len() / 2]);

    // A number replaced by garbage.
    let bad = dir.path().join("bad.json");
    let corrupted = text.replacen("\"alpha\": ", "\"alpha\": x", 1);
    fs::write(&bad, &corrupted).unwrap();
    let msg = LearnerState::load(&bad, t.params())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("bad.json") && msg.contains("line"), "{msg}");

    // An unknown field.
    let extra = text.replacen("\"alpha\": ", "\"alpah\": 0.5, \"alpha\": ", 1);
    fs::write(&bad, &extra).unwrap();
    let msg = LearnerState::load(&bad, t.params())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("alpah"), "{msg}");

    // Another version.
    fs::write(&bad, text.replacen("\"version\": 1", "\"version\": 2", 1)).unwrap();
    let msg = LearnerState::load(&bad, t.params())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("version 2") && msg.contains("version 1"),
        "{msg}"
    );

    // Empty file.
    fs::write(&bad, "").unwrap();
    assert!(matches!(
        LearnerState::load(&bad, t.params()),
        Err(LearnError::StateFormat { .. })
    ));

    // A missing file names itself.
    let msg = LearnerState::load(&dir.path().join("none.json"), t.params())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("none.json"), "{msg}");

    // The good file is untouched by all this and still loads.
    assert_eq!(fs::read_to_string(&good).unwrap(), text);
    assert_eq!(&LearnerState::load(&good, t.params()).unwrap(), t.state());
}

#[test]
fn failed_save_leaves_the_previous_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    let old = trained(3, 1);
    old.save(&path).unwrap();
    let before = fs::read(&path).unwrap();
    let new = trained(4, 3);
    // Renaming over a non-empty directory fails: the target there is left as it was and
    // the temporary file is cleaned up.
    let blocker = dir.path().join("blocked");
    fs::create_dir(&blocker).unwrap();
    fs::write(blocker.join("keep"), "x").unwrap();
    let err = new.save(&blocker).unwrap_err();
    assert!(err.to_string().contains("blocked"), "{err}");
    assert!(blocker.join("keep").exists());
    // A directory that does not exist.
    assert!(
        new.save(&dir.path().join("no/such/dir/state.json"))
            .is_err()
    );
    assert!(tmp_files(dir.path()).is_empty());
    assert_eq!(fs::read(&path).unwrap(), before);
    // A stale temporary file from a crash mid-write changes nothing either.
    fs::write(
        dir.path().join(".state.json.tmp-1-0"),
        "{\"format\": \"brids-lea",
    )
    .unwrap();
    assert_eq!(
        &LearnerState::load(&path, old.params()).unwrap(),
        old.state()
    );
    // And a successful save replaces the file whole.
    new.save(&path).unwrap();
    assert_eq!(
        &LearnerState::load(&path, new.params()).unwrap(),
        new.state()
    );
}

#[test]
fn mismatches_with_the_config_are_all_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    trained(1, 1).save(&path).unwrap();
    let other = params(|c| {
        c.robots = 3;
        c.state_encoding = StateEncoding::Relative;
        c.actions.distances_cm = vec![26.0];
    });
    let err = LearnerState::load(&path, &other).unwrap_err();
    let LearnError::StateMismatch { path: p, problems } = &err else {
        panic!("{err}")
    };
    assert_eq!(p, &path);
    let all = problems.join("\n");
    for needle in [
        "robots is 2",
        "states is 64",
        "actions is 24",
        "state_encoding is `paper`",
        "action set",
        "q has 2 robots",
    ] {
        assert!(all.contains(needle), "missing `{needle}` in:\n{all}");
    }
    // Team::load reports the same.
    assert!(Team::load(&path, other, &FisModels::none()).is_err());
}

#[test]
fn inner_shape_errors_name_their_position() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    let t = trained(1, 1);
    let mut v: serde_json::Value = serde_json::from_str(&t.state().to_json()).unwrap();
    v["q"][1][2][5].as_array_mut().unwrap().pop();
    v["expertise"][0][3]["sum_cnt"] = serde_json::json!(1_000_000);
    fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let msg = LearnerState::load(&path, t.params())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("q[1][2][5] has 23 actions, expected 24"),
        "{msg}"
    );
    assert!(msg.contains("expertise[0][3] is inconsistent"), "{msg}");
}

/// The team of docs/LEARNER.md's example: 1 robot, 1 field, relative encoding,
/// 2 directions × [23, 26] cm, one rewarded iteration, one episode.
fn doc_example() -> Team {
    use brids_env::{BeetleObs, Snapshot};
    use brids_geom::{Pose, Vec2};
    let mut c = LearnerConfig {
        robots: 1,
        fields: 1,
        state_encoding: StateEncoding::Relative,
        ..Default::default()
    };
    c.actions.directions = 2;
    c.actions.distances_cm = vec![23.0, 26.0];
    c.reward.model = RewardKind::Simple;
    c.sharing.strategy = SharingKind::None;
    let mut t = Team::new(c.validate("x").unwrap(), &FisModels::none(), 7).unwrap();
    let at = |x: f64| Snapshot {
        time_s: 0.0,
        beetles: vec![BeetleObs {
            pose: Pose::new(x, 40.0, 0.0),
            field: 0,
            subgoal: Vec2::new(100.0, 40.0),
        }],
        robots: vec![Pose::default()],
    };
    let a = t.select(&at(50.0), &[vec![true; 4]]).unwrap();
    t.observe(&at(50.0), &at(55.0), &a, false).unwrap();
    t.end_episode().unwrap();
    t
}

#[test]
fn version_1_layout_matches_the_golden_file() {
    // If this fails the file layout changed: bump STATE_VERSION and update
    // docs/LEARNER.md and tests/golden/state_v1.json together.
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/state_v1.json");
    let text = fs::read_to_string(&golden).unwrap();
    let t = doc_example();
    assert_eq!(t.state().to_json(), text);
    assert_eq!(&LearnerState::load(&golden, t.params()).unwrap(), t.state());
}

#[test]
fn resume_checks_an_in_memory_state() {
    let t = trained(2, 1);
    let state = t.state().clone();
    let other = params(|c| c.fields = 3);
    let err = Team::resume(other, &FisModels::none(), state.clone()).unwrap_err();
    assert!(err.to_string().contains("fields: 3"), "{err}");
    let mut same = Team::resume(t.params().clone(), &FisModels::none(), state).unwrap();
    assert_eq!(same.state(), t.state());
    common::run_episode(&mut same, 9);
    assert_eq!(same.state().episodes_completed(), 2);
}
