//! The two traits an experiment is written against: an [`Environment`] (a world: the
//! simulator, or robots, a camera and a live beetle) and an [`Actor`] (whoever chooses
//! the action points: a learning team, the scripted operator, random placement).
//!
//! The lab's episode loop is generic over both; a new world or agent plugs in by
//! implementing one trait, and nothing else changes.

use crate::observation::{Observation, Step};
use brids_geom::ActionSet;

/// A world the lab can run episodes in, Gymnasium-style. Randomness enters only through
/// the seed given to [`Environment::reset`]: two episodes with one seed (and one beetle)
/// are identical in a simulated world.
pub trait Environment {
    /// What can go wrong driving this world.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of robots; every step takes one action per robot.
    fn robots(&self) -> usize;

    /// The action set actions index into (points around the target beetle).
    fn action_set(&self) -> &ActionSet;

    /// Number of beetles an experiment can swap in (beetle ids are `0..beetles()`).
    fn beetles(&self) -> usize;

    /// Starts an episode with beetle `beetle` as the target; `seed` seeds everything
    /// random in the episode.
    fn reset(&mut self, seed: u64, beetle: usize) -> Result<Observation, Self::Error>;

    /// Runs one iteration with `actions[k]` for robot k. After a step whose status is
    /// not running, call `reset` before stepping again.
    fn step(&mut self, actions: &[usize]) -> Result<Step, Self::Error>;
}

/// What an actor reports at the end of an episode, for records.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActorEpisode {
    /// The learning rate α the episode ran with (learners only).
    pub alpha: Option<f64>,
    /// The exploration rate ε the episode ran with (learners only).
    pub epsilon: Option<f64>,
}

/// An agent choosing one action per robot each iteration.
pub trait Actor {
    /// What can go wrong.
    type Error: std::error::Error + Send + Sync + 'static;

    /// An episode begins. `seed` seeds any per-episode randomness of the actor (a
    /// scripted policy's); a learner keeps its generator in its saved state and
    /// ignores it.
    fn start_episode(&mut self, seed: u64) -> Result<(), Self::Error>;

    /// Chooses `actions[k]` for every robot k from the observation.
    fn act(&mut self, observation: &Observation, actions: &mut [usize]) -> Result<(), Self::Error>;

    /// Sees the outcome of the iteration it chose `actions` for.
    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), Self::Error>;

    /// The episode is over (learners share knowledge and decay their rates here).
    fn end_episode(&mut self) -> Result<ActorEpisode, Self::Error>;
}
