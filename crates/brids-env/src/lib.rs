//! What every brids world shares, below the simulator, the live platform and the lab:
//!
//! - the [`Environment`] trait a world implements and the [`Actor`] trait an agent
//!   implements; the lab's episode loop is written against these two only;
//! - the observation types ([`Snapshot`], [`Observation`], [`Step`]) and how an episode
//!   ends ([`Status`], [`EndReason`]), one type per concept;
//! - the [`Arena`] and its rules (areas and fields, sub-goals of Algorithm 3, goal,
//!   restricted zones, leaving the platform, static action masks: [`ActionRules`]) and
//!   the separation rule between robots' points ([`Separation`]), which a camera-driven
//!   world needs as much as the simulator;
//! - what a robot is told each iteration ([`Choice`]: an action point, or the opt-in
//!   Hold, and how it is written as an action index);
//! - the scripted reference agents ([`Scripted`]: the operator, random points).
#![forbid(unsafe_code)]

pub mod arena;
mod choice;
pub mod draw;
mod environment;
mod error;
mod observation;
mod park;
mod rules;
pub mod scripted;
mod separation;
pub mod shipped;

pub use arena::{Arena, ArenaConfig};
pub use choice::Choice;
pub use environment::{Actor, ActorEpisode, Environment};
pub use error::EnvError;
pub use observation::{
    BeetleObs, EndReason, Observation, Snapshot, Status, Step, Termination, Truncation,
};
pub use park::ParkRules;
pub use rules::ActionRules;
pub use scripted::{OperatorPolicy, Scripted, ScriptedPolicy};
pub use separation::{Fallback, SPEC_MIN_SEPARATION_CM, Separation};
