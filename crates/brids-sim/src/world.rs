//! The simulator as an [`Environment`]: a [`SimWorld`] holds what an experiment's
//! replications share and builds, per replication, a [`SimReplication`] with its own
//! beetles (the beetle factory: individual traits drawn from the replication's beetle
//! seed and kept for all its episodes).

use crate::SimError;
use crate::beetle::BeetleTraits;
use crate::config::SimParams;
use crate::env::Env;
use crate::trajectory::Trajectory;
use brids_env::{Arena, Environment, Observation, ParkRules, Step};
use brids_geom::ActionSet;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Everything a simulated experiment's replications share: the arena, the parameters,
/// the robot count and the action set. `Sync`: one value serves every worker thread.
#[derive(Debug, Clone)]
pub struct SimWorld {
    arena: Arena,
    params: SimParams,
    robots: usize,
    actions: ActionSet,
    /// Its environments accept `brids_env::Choice::Hold` (default false).
    hold_allowed: bool,
    /// Where its holders go: `None` stand still, `Some` park (default `None`).
    park: Option<ParkRules>,
}

impl SimWorld {
    /// A world of `robots` robots (at least one) on `arena`, acting on `actions`.
    pub fn new(
        arena: Arena,
        params: SimParams,
        robots: usize,
        actions: ActionSet,
    ) -> Result<Self, SimError> {
        if robots == 0 {
            return Err(SimError::BadCall(
                "an environment needs at least one robot".into(),
            ));
        }
        Ok(SimWorld {
            arena,
            params,
            robots,
            actions,
            hold_allowed: false,
            park: None,
        })
    }

    /// The same world whose environments accept (or refuse) `brids_env::Choice::Hold`.
    pub fn with_hold(self, allowed: bool) -> Self {
        SimWorld {
            hold_allowed: allowed,
            ..self
        }
    }

    /// The same world whose holders park out of the beetle's way (`Some`, at
    /// [`Arena::parking_point`]) or stand where they are (`None`, the default).
    pub fn with_park(self, park: Option<ParkRules>) -> Self {
        SimWorld { park, ..self }
    }

    /// The arena.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// The parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// `beetles` beetles' traits, drawn in order from a ChaCha8 generator seeded with
    /// `beetle_seed`.
    pub fn draw_beetles(&self, beetle_seed: u64, beetles: usize) -> Vec<BeetleTraits> {
        let mut rng = ChaCha8Rng::seed_from_u64(beetle_seed);
        (0..beetles)
            .map(|_| BeetleTraits::draw(self.params.beetle(), &mut rng))
            .collect()
    }

    /// A replication's environment with `beetles` beetles drawn from `beetle_seed`.
    pub fn replication(
        &self,
        beetle_seed: u64,
        beetles: usize,
    ) -> Result<SimReplication, SimError> {
        let mut env = Env::new(
            self.arena.clone(),
            self.params.clone(),
            self.robots,
            self.actions.clone(),
        )?;
        env.set_hold_allowed(self.hold_allowed);
        env.set_park(self.park);
        Ok(SimReplication {
            env,
            beetles: self.draw_beetles(beetle_seed, beetles),
        })
    }
}

/// One replication's simulator: an [`Env`] and the beetles its episodes swap in.
#[derive(Debug, Clone)]
pub struct SimReplication {
    env: Env,
    beetles: Vec<BeetleTraits>,
}

impl SimReplication {
    /// The simulator.
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// The beetles' traits, beetle id b at index b.
    pub fn beetle_traits(&self) -> &[BeetleTraits] {
        &self.beetles
    }

    /// Record a trajectory (every control step) from the next `reset` on.
    pub fn set_recording(&mut self, on: bool) {
        self.env.set_recording(on);
    }

    /// Takes the trajectory of the current episode out of the simulator.
    pub fn take_trajectory(&mut self) -> Option<Trajectory> {
        self.env.take_trajectory()
    }
}

impl Environment for SimReplication {
    type Error = SimError;

    fn robots(&self) -> usize {
        self.env.n_robots()
    }

    fn action_set(&self) -> &ActionSet {
        self.env.action_set()
    }

    fn beetles(&self) -> usize {
        self.beetles.len()
    }

    fn reset(&mut self, seed: u64, beetle: usize) -> Result<Observation, SimError> {
        let traits = self.beetles.get(beetle).ok_or_else(|| {
            SimError::BadCall(format!(
                "beetle {beetle} does not exist (this replication has {})",
                self.beetles.len()
            ))
        })?;
        self.env.reset(seed, std::slice::from_ref(traits))
    }

    fn step(&mut self, actions: &[usize]) -> Result<Step, SimError> {
        self.env.step(actions)
    }
}
