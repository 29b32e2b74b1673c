//! A custom reward model and sharing strategy, as docs/LEARNER.md shows them.

mod common;

use brids_learn::{
    ExpertiseRecord, FisModels, LearnError, LearnerParams, LearnerState, RewardModel, Rewarded,
    SharingStrategy, Team,
};

struct Progress; // ρ = d / 10, clamped
impl RewardModel for Progress {
    fn name(&self) -> &str {
        "progress"
    }
    fn reward(&mut self, d_cm: f64, _e_cm: f64) -> Result<Rewarded, LearnError> {
        Ok(Rewarded {
            reward: (d_cm / 10.0).clamp(-1.0, 1.0),
            fired: true,
        })
    }
}

struct MostIterations; // weight by time spent in the field
impl SharingStrategy for MostIterations {
    fn name(&self) -> &str {
        "most_iterations"
    }
    fn score(
        &mut self,
        _field: usize,
        records: &[ExpertiseRecord],
        scores: &mut [f64],
    ) -> Result<(), LearnError> {
        for (s, r) in scores.iter_mut().zip(records) {
            *s = r.iterations as f64;
        }
        Ok(())
    }
}

struct Broken;
impl RewardModel for Broken {
    fn name(&self) -> &str {
        "broken"
    }
    fn reward(&mut self, _: f64, _: f64) -> Result<Rewarded, LearnError> {
        Ok(Rewarded {
            reward: f64::NAN,
            fired: true,
        })
    }
}

#[test]
fn custom_models_plug_in_and_resume() {
    let params = LearnerParams::paper();
    let mut team = Team::with_models(
        params.clone(),
        Box::new(Progress),
        Box::new(MostIterations),
        5,
    );
    assert_eq!(
        (team.reward_name(), team.sharing_name()),
        ("progress", "most_iterations")
    );
    for e in 0..3 {
        let t = common::run_episode(&mut team, e);
        // Progress is d/10 clamped: every reward lies in [−1, 1] and both robots share it.
        for r in &t.rewards {
            assert_eq!(r[0], r[1]);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    team.save(&path).unwrap();
    let state = LearnerState::load(&path, &params).unwrap();
    let mut resumed = Team::resume_with_models(
        params.clone(),
        Box::new(Progress),
        Box::new(MostIterations),
        state,
    )
    .unwrap();
    assert_eq!(
        common::run_episode(&mut resumed, 3),
        common::run_episode(&mut team, 3)
    );
}

#[test]
fn non_finite_custom_reward_is_refused() {
    let mut team = Team::with_models(
        LearnerParams::paper(),
        Box::new(Broken),
        Box::new(MostIterations),
        5,
    );
    let env = common::FakeEnv::new(2, 4, 1);
    let s = env.snapshot();
    let err = team.learn(&s, &s, &s, &[0, 1], false).unwrap_err();
    assert!(err.to_string().contains("broken"), "{err}");
    assert_eq!(team.state().expertise(0, 0).iterations, 0);
}

#[test]
fn teams_and_models_cross_threads() {
    fn send<T: Send>() {}
    fn send_sync_clone<T: Send + Sync + Clone>() {}
    send::<Team>();
    send_sync_clone::<FisModels>();
    send_sync_clone::<LearnerParams>();
    send_sync_clone::<LearnerState>();
}
