//! The cooperative learner of brids (Son, Choi & Ahn 2014; docs/PAPER.md §3–§8, §10):
//! tabular Q-learning per robot and field, rewards from the beetle's reaction (a fuzzy
//! system or a simple rule), expertise bookkeeping, and knowledge sharing after each
//! episode.
//!
//! It knows nothing of the simulator: a [`Team`] is handed [`brids_env::Snapshot`]s (what an
//! overhead camera sees) and static feasibility masks, and returns actions, so the same
//! learner drives real robots; it implements [`brids_env::Actor`], so the lab drives it
//! like any other agent. docs/LEARNER.md is the user's guide.
//!
//! ```text
//! let params = LearnerConfig::from_toml_file(path)?.validate(origin)?;
//! let models = FisModels::load(&params)?;          // once; share across threads
//! let mut team = Team::new(params, &models, seed)?;
//! loop {                                           // one episode
//!     let actions = team.select(&start, &masks)?;
//!     /* drive, spray */
//!     team.observe(&ts, &te, &actions, terminated)?;
//! }
//! let report = team.end_episode()?;                // share, decay α and ε
//! team.save(state_path)?;
//! ```
#![forbid(unsafe_code)]

pub mod atomic;
pub mod bandit;
mod config;
mod encoding;
mod error;
mod expertise;
mod fis;
mod qtable;
mod reward;
mod schedule;
mod select;
mod sharing;
mod state;
mod team;

pub use bandit::{
    BANDIT_FORMAT, BanditConfig, BanditParams, BanditState, BanditTeam, HoldMode, HoldPlace,
    HoldSignal, ValueModel,
};
pub use config::{
    ActionsConfig, AlphaConfig, EpsilonConfig, ExpertiseConfig, LearnerConfig, LearnerParams,
    MAX_Q_ENTRIES, RewardConfig, RewardKind, SharingConfig, SharingKind,
};
pub use encoding::StateEncoding;
pub use error::{ConfigProblem, LearnError};
pub use expertise::ExpertiseRecord;
pub use fis::{
    EXPERTISE_INPUTS, EXPERTISE_OUTPUT, ExpertiseFis, FisModels, FuzzyExpertise, FuzzyReward,
    REWARD_INPUTS, REWARD_OUTPUT, read_fcl,
};
pub use qtable::{QTable, Shape};
pub use reward::{RewardModel, Rewarded, SimpleReward, goal_progress_cm, robot_approach_cm};
pub use schedule::Schedule;
pub use select::{epsilon_greedy, epsilon_greedy_explained};
pub use sharing::{
    Average, Expertness, FieldSharing, NoSharing, SharingReport, SharingStrategy, Wss,
};
pub use state::{LearnerState, STATE_FORMAT, STATE_VERSION};
pub use team::{EpisodeReport, StepReport, Team};
