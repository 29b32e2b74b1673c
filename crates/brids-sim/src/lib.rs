//! The brids arena simulator: arena (TOML), beetle model v1, e-puck robots with a travel
//! planner, the environment (`reset(seed)`, `step(actions)`), scripted policies and
//! trajectories, and the [`physical`] world alone (wheel speeds and pumps in, poses out)
//! that the fake lab runs behind the real protocols. The model card is `docs/MODEL.md`; [`MODEL_VERSION`] bumps whenever
//! results could change.
//!
//! ```
//! use brids_env::{Actor, Arena, OperatorPolicy, Scripted};
//! use brids_sim::{BeetleTraits, Env, SimParams};
//! use brids_geom::ActionSet;
//! use rand::SeedableRng;
//!
//! let params = SimParams::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let beetle = BeetleTraits::draw(params.beetle(), &mut rng);
//! let mut env = Env::new(Arena::v1(), params, 1, ActionSet::paper24()).unwrap();
//! let mut obs = env.reset(7, &[beetle]).unwrap();
//! let mut operator = Scripted::operator(OperatorPolicy::new(26.0), ActionSet::paper24(), 15.0);
//! operator.start_episode(7).unwrap();
//! let mut actions = [0];
//! loop {
//!     operator.act(&obs, &mut actions).unwrap();
//!     let step = env.step(&actions).unwrap();
//!     obs = step.observation;
//!     if let Some(end) = step.status.end_reason() {
//!         println!("{end} after {} iterations", obs.iteration);
//!         break;
//!     }
//! }
//! ```
#![forbid(unsafe_code)]

pub mod beetle;
pub mod calibration;
pub mod config;
pub mod env;
mod error;
pub mod physical;
mod robot;
pub mod trajectory;
mod world;

/// The wheel controller the simulator drives its robots with, public so that the live
/// platform (brids-live) drives real e-pucks with the same code rather than a copy.
/// Wheel speeds are in cm/s, left then right.
pub mod controller {
    pub use crate::robot::{drive_toward, turn_toward};
}

/// The simulator's travel planner, public so that the live platform (brids-live) steers
/// real e-pucks round walls, restricted zones, the beetle and each other with the same
/// code: [`Nav`](planner::Nav) (free-space tests and a visibility graph round inner
/// walls and restricted zones), [`Disc`](planner::Disc) (a keep-out disc: a beetle's
/// clearance or another robot's body) and [`Route`](planner::Route) (a route being
/// followed, steered each control step exactly as a simulated robot is).
pub mod planner {
    pub use crate::robot::{Disc, Nav, Route, standing_discs};
}

pub use beetle::{BeetleConfig, BeetleParams, BeetleTraits, Behaviour};
pub use config::{EpisodeConfig, RobotConfig, SimConfig, SimParams, TimingConfig};
pub use env::Env;
pub use error::SimError;
pub use trajectory::{Fnv1a, Trajectory};
pub use world::{SimReplication, SimWorld};

/// Version of the simulator model (docs/MODEL.md). Bump it with every change that could
/// change results, and note the change in the model card's change log.
pub const MODEL_VERSION: &str = "1.4.0";

use brids_env::{Actor, EndReason, SPEC_MIN_SEPARATION_CM, Scripted, ScriptedPolicy};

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

/// Runs one whole episode of `env` with a scripted policy: `reset(seed, beetles)`, then
/// steps until it ends. The policy's generator is seeded from `seed` too (a different
/// stream from the environment's), so the episode depends on `seed` alone. Robots after
/// the first keep docs/PAPER.md §4's 15 cm separation.
pub fn run_scripted(
    env: &mut Env,
    policy: &ScriptedPolicy,
    seed: u64,
    beetles: &[BeetleTraits],
) -> Result<EpisodeSummary, SimError> {
    let mut actor = Scripted::new(
        policy.clone(),
        env.action_set().clone(),
        SPEC_MIN_SEPARATION_CM,
    );
    let Ok(()) = actor.start_episode(seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut obs = env.reset(seed, beetles)?;
    let mut actions = vec![0; env.n_robots()];
    let mut travel_s = 0.0;
    loop {
        let Ok(()) = actor.act(&obs, &mut actions);
        let step = env.step(&actions)?;
        travel_s += step.travel_s;
        obs = step.observation;
        if let Some(end) = step.status.end_reason() {
            return Ok(EpisodeSummary {
                end,
                iterations: obs.iteration,
                time_s: obs.now.time_s,
                travel_s,
                shocks: env.shocks(),
            });
        }
    }
}
