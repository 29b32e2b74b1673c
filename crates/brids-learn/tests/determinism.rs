//! A fixed seed gives one history; saving and resuming does not change it.

mod common;

use brids_fuzzy::FuzzySystem;
use brids_learn::{FisModels, LearnerConfig, LearnerParams, RewardKind, SharingKind, Team};
use common::{Trace, run_episode};
use std::path::PathBuf;

fn fuzzy_models() -> FisModels {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/fis");
    let load = |n: &str| FuzzySystem::from_fcl_file(&dir.join(n)).unwrap();
    FisModels::none()
        .with_reward(load("reward.fcl"), "reward.fcl")
        .unwrap()
        .with_expertise(load("expertise.fcl"), "expertise.fcl")
        .unwrap()
}

fn configs() -> Vec<LearnerParams> {
    let mut simple = LearnerConfig::default();
    simple.reward.model = RewardKind::Simple;
    simple.sharing.strategy = SharingKind::WssNormal;
    vec![LearnerParams::paper(), simple.validate("<t>").unwrap()]
}

fn episodes(team: &mut Team, range: std::ops::Range<u64>) -> Vec<Trace> {
    range.map(|e| run_episode(team, 500 + e)).collect()
}

#[test]
fn same_seed_same_history_other_seed_other_history() {
    let models = fuzzy_models();
    for params in configs() {
        let mut a = Team::new(params.clone(), &models, 11).unwrap();
        let mut b = Team::new(params.clone(), &models, 11).unwrap();
        let mut c = Team::new(params.clone(), &models, 12).unwrap();
        let (ta, tb, tc) = (
            episodes(&mut a, 0..5),
            episodes(&mut b, 0..5),
            episodes(&mut c, 0..5),
        );
        assert_eq!(ta, tb);
        assert_eq!(a.state(), b.state());
        assert_ne!(ta, tc, "another seed should choose other actions");
    }
}

#[test]
fn resume_continues_identically() {
    let models = fuzzy_models();
    let dir = tempfile::tempdir().unwrap();
    for (i, params) in configs().into_iter().enumerate() {
        let path = dir.path().join(format!("state{i}.json"));
        let mut straight = Team::new(params.clone(), &models, 21).unwrap();
        let all = episodes(&mut straight, 0..6);

        let mut first = Team::new(params.clone(), &models, 21).unwrap();
        let head = episodes(&mut first, 0..3);
        first.save(&path).unwrap();
        drop(first);
        let mut resumed = Team::load(&path, params.clone(), &models).unwrap();
        assert_eq!(resumed.state().episodes_completed(), 3);
        let tail = episodes(&mut resumed, 3..6);

        assert_eq!(head, all[..3]);
        assert_eq!(tail, all[3..], "config {i}: resumed run diverged");
        assert_eq!(resumed.state(), straight.state());
        assert_eq!(resumed.state().to_json(), straight.state().to_json());
        // The learning actually did something in these episodes.
        assert!(straight.q().as_slice().iter().any(|&v| v != 0.0));
        assert!(all.iter().any(|t| t.weights.iter().any(Option::is_some)));
    }
}
