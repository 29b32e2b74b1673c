//! [`PresetActor`]: the actor a preset names (the paper's learning team, the bandit, or
//! a scripted policy) as one type, so that the runner, the live run and the viewer drive
//! any of them through one code path.

use crate::checkpoint::Checkpointed;
use brids_env::{Actor, ActorEpisode, Observation, Scripted, Step};
use brids_learn::{BanditTeam, LearnError, Team};

/// One of the actors a preset can name.
#[allow(clippy::large_enum_variant)] // one per replication, never in a collection
pub enum PresetActor {
    /// The paper's cooperative Q-learners (`actor = "learner"`).
    Team(Team),
    /// The contextual bandit beyond the paper (`actor = "bandit"`).
    Bandit(BanditTeam),
    /// The operator or random placement.
    Scripted(Scripted),
}

impl Actor for PresetActor {
    type Error = LearnError;

    fn start_episode(&mut self, seed: u64) -> Result<(), LearnError> {
        match self {
            PresetActor::Team(a) => Actor::start_episode(a, seed),
            PresetActor::Bandit(a) => Actor::start_episode(a, seed),
            PresetActor::Scripted(a) => Actor::start_episode(a, seed).map_err(|e| match e {}),
        }
    }

    fn act(&mut self, observation: &Observation, actions: &mut [usize]) -> Result<(), LearnError> {
        match self {
            PresetActor::Team(a) => Actor::act(a, observation, actions),
            PresetActor::Bandit(a) => Actor::act(a, observation, actions),
            PresetActor::Scripted(a) => Actor::act(a, observation, actions).map_err(|e| match e {}),
        }
    }

    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), LearnError> {
        match self {
            PresetActor::Team(a) => Actor::observe(a, step, actions),
            PresetActor::Bandit(a) => Actor::observe(a, step, actions),
            PresetActor::Scripted(a) => Actor::observe(a, step, actions).map_err(|e| match e {}),
        }
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, LearnError> {
        match self {
            PresetActor::Team(a) => Actor::end_episode(a),
            PresetActor::Bandit(a) => Actor::end_episode(a),
            PresetActor::Scripted(a) => Actor::end_episode(a).map_err(|e| match e {}),
        }
    }
}

impl Checkpointed for PresetActor {
    fn learner(&self) -> Option<&Team> {
        match self {
            PresetActor::Team(a) => Some(a),
            _ => None,
        }
    }

    fn bandit(&self) -> Option<&BanditTeam> {
        match self {
            PresetActor::Bandit(a) => Some(a),
            _ => None,
        }
    }
}
