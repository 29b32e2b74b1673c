//! The brids arena simulator: arena (TOML), beetle model v1, e-puck robots with a travel
//! planner, the environment (`reset(seed)`, `step(actions)`), scripted policies and
//! trajectories. The model card is `docs/MODEL.md`; [`MODEL_VERSION`] bumps whenever
//! results could change.
//!
//! ```
//! use brids_sim::{Arena, BeetleTraits, Env, OperatorPolicy, SimParams};
//! use brids_geom::ActionSet;
//! use rand::SeedableRng;
//!
//! let params = SimParams::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let beetle = BeetleTraits::draw(params.beetle(), &mut rng);
//! let mut env = Env::new(Arena::v1(), params, 1, ActionSet::paper24()).unwrap();
//! let mut obs = env.reset(7, &[beetle]).unwrap();
//! let operator = OperatorPolicy::new(26.0);
//! loop {
//!     let actions = operator.act(&obs, env.action_set(), &mut rng);
//!     let step = env.step(&actions).unwrap();
//!     obs = step.observation;
//!     if step.terminated || step.truncated {
//!         println!("{:?} after {} iterations", step.end, obs.iteration);
//!         break;
//!     }
//! }
//! ```
#![forbid(unsafe_code)]

pub mod arena;
pub mod beetle;
pub mod calibration;
pub mod config;
pub mod env;
mod error;
mod fast;
pub mod policy;
mod robot;
pub mod trajectory;

pub use arena::{Arena, ArenaConfig};
pub use beetle::{BeetleConfig, BeetleParams, BeetleTraits, Behaviour};
pub use config::{EpisodeConfig, RobotConfig, SimConfig, SimParams, TimingConfig};
pub use env::{BeetleObs, EndReason, Env, Observation, Snapshot, Step};
pub use error::SimError;
pub use policy::{OperatorPolicy, RandomPolicy};
pub use trajectory::{Fnv1a, Trajectory};

/// Version of the simulator model (docs/MODEL.md). Bump it with every change that could
/// change results, and note the change in the model card's change log.
pub const MODEL_VERSION: &str = "1.3.0";

/// Summary of one scripted episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Why it ended.
    pub end: EndReason,
    /// Iterations run.
    pub iterations: u32,
    /// Episode time, s.
    pub time_s: f64,
    /// Total travel time, s.
    pub travel_s: f64,
    /// Robot–beetle contacts.
    pub shocks: u32,
}

/// Which scripted policy drives an episode.
#[derive(Debug, Clone, PartialEq)]
pub enum Scripted {
    /// The operator.
    Operator(OperatorPolicy),
    /// Random action points.
    Random(RandomPolicy),
}

/// Runs one whole episode of `env` with a scripted policy: `reset(seed, beetles)`, then
/// steps until it ends. The policy's generator is seeded from `seed` too (a different
/// stream from the environment's), so the episode depends on `seed` alone.
pub fn run_scripted(
    env: &mut Env,
    policy: &Scripted,
    seed: u64,
    beetles: &[BeetleTraits],
) -> Result<EpisodeSummary, SimError> {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut obs = env.reset(seed, beetles)?;
    let mut travel_s = 0.0;
    loop {
        let actions = match policy {
            Scripted::Operator(p) => p.act(&obs, env.action_set(), &mut rng),
            Scripted::Random(p) => p.act(&obs, env.action_set(), &mut rng),
        };
        let step = env.step(&actions)?;
        travel_s += step.travel_s;
        obs = step.observation;
        if let Some(end) = step.end {
            return Ok(EpisodeSummary {
                end,
                iterations: obs.iteration,
                time_s: obs.time_s,
                travel_s,
                shocks: env.shocks(),
            });
        }
    }
}
