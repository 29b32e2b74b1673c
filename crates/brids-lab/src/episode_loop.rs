//! The episode loop, generic over any world ([`Environment`]) and any agent ([`Actor`]):
//! the simulator and the live platform, a learning team and the scripted policies all
//! run through this one loop. It knows nothing of presets, files or threads.

use crate::LabError;
use crate::record::EpisodeRecord;
use crate::seeds;
use brids_env::{Actor, EndReason, Environment};

/// Salt separating scripted agents' per-episode generator from the world's stream.
pub const ACTOR_SALT: u64 = 0x5c21_9700;

/// What one episode gave, before it is labelled as a record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeOutcome {
    /// Iterations run.
    pub iterations: u32,
    /// Episode time, s (rounded to the millisecond, so records survive a CSV round trip).
    pub lap_time_s: f64,
    /// How it ended.
    pub reason: EndReason,
    /// α the episode ran with (learners), rounded to 1e-9.
    pub alpha: Option<f64>,
    /// ε the episode ran with (learners), rounded to 1e-9.
    pub epsilon: Option<f64>,
}

/// Which replication a run of episodes belongs to, and how its episodes are seeded.
#[derive(Debug, Clone, Copy)]
pub struct ReplicationPlan<'a> {
    /// The experiment id records carry.
    pub experiment: &'a str,
    /// Replication index r.
    pub replication: u32,
    /// The replication's seed ([`seeds::replication_seed`]); episode e's world seed is
    /// [`seeds::episode_seed`] of it.
    pub seed: u64,
    /// The beetle (0-based) of every episode; its length is the episode count.
    pub beetle_of_episode: &'a [usize],
}

impl ReplicationPlan<'_> {
    /// Episodes in the replication.
    pub fn episodes(&self) -> usize {
        self.beetle_of_episode.len()
    }

    /// Labels the outcome of episode `e` (0-based) as its `episodes.csv` row.
    pub fn record(&self, e: usize, out: &EpisodeOutcome) -> EpisodeRecord {
        EpisodeRecord {
            experiment: self.experiment.to_string(),
            replication: self.replication,
            seed: self.seed,
            episode: (e + 1) as u32,
            beetle: (self.beetle_of_episode[e] + 1) as u32,
            iterations: out.iterations,
            lap_time_s: out.lap_time_s,
            result: crate::record::EpisodeResult::of(out.reason.is_success()),
            reason: out.reason,
            alpha: out.alpha,
            epsilon: out.epsilon,
        }
    }
}

fn world_error<E: std::error::Error + Send + Sync + 'static>(e: E) -> LabError {
    LabError::World(Box::new(e))
}

fn actor_error<E: std::error::Error + Send + Sync + 'static>(e: E) -> LabError {
    LabError::Actor(Box::new(e))
}

/// Runs one episode: `reset(seed, beetle)`, then act → step → observe until the status
/// is no longer running, then the actor's episode end. The actor's own generator (a
/// scripted policy's) is seeded with `seed ^ ACTOR_SALT`.
pub fn run_episode<E: Environment, A: Actor>(
    env: &mut E,
    actor: &mut A,
    beetle: usize,
    seed: u64,
    actions: &mut Vec<usize>,
) -> Result<EpisodeOutcome, LabError> {
    let mut obs = env.reset(seed, beetle).map_err(world_error)?;
    actor
        .start_episode(seed ^ ACTOR_SALT)
        .map_err(actor_error)?;
    actions.clear();
    actions.resize(env.robots(), 0);
    let (reason, last) = loop {
        actor.act(&obs, actions).map_err(actor_error)?;
        let step = env.step(actions).map_err(world_error)?;
        actor.observe(&step, actions).map_err(actor_error)?;
        let end = step.status.end_reason();
        obs = step.observation;
        if let Some(reason) = end {
            break (reason, obs);
        }
    };
    let rates = actor.end_episode().map_err(actor_error)?;
    Ok(EpisodeOutcome {
        iterations: last.iteration,
        lap_time_s: round(last.now.time_s, 1e3),
        reason,
        alpha: rates.alpha.map(|a| round(a, 1e9)),
        epsilon: rates.epsilon.map(|e| round(e, 1e9)),
    })
}

/// What the caller of [`run_episodes`] does between episodes: save a checkpoint, count
/// progress, wait for a person to swap the beetle, stop on purpose. An error ends the
/// loop and is returned.
pub trait Between<A> {
    /// Before episode `e` (0-based) starts.
    fn before_episode(&mut self, _e: usize) -> Result<(), LabError> {
        Ok(())
    }

    /// After an episode, with the actor and every record so far.
    fn after_episode(&mut self, _actor: &A, _records: &[EpisodeRecord]) -> Result<(), LabError> {
        Ok(())
    }
}

/// Nothing between episodes.
pub struct NothingBetween;

impl<A> Between<A> for NothingBetween {}

/// Runs the episodes of `plan` from `done.len()` on (`done`: the records of episodes
/// already completed, from a checkpoint), with `between` called around each.
pub fn run_episodes<E, A, B>(
    env: &mut E,
    actor: &mut A,
    plan: &ReplicationPlan,
    mut done: Vec<EpisodeRecord>,
    between: &mut B,
) -> Result<Vec<EpisodeRecord>, LabError>
where
    E: Environment,
    A: Actor,
    B: Between<A>,
{
    let mut actions = Vec::with_capacity(env.robots());
    for e in done.len()..plan.episodes() {
        between.before_episode(e)?;
        let ep_seed = seeds::episode_seed(plan.seed, e);
        let beetle = plan.beetle_of_episode[e];
        let out = run_episode(env, actor, beetle, ep_seed, &mut actions)?;
        done.push(plan.record(e, &out));
        between.after_episode(actor, &done)?;
    }
    Ok(done)
}

/// Rounds so that records survive a CSV round trip exactly (resume compares them).
fn round(x: f64, per_unit: f64) -> f64 {
    (x * per_unit).round() / per_unit
}
