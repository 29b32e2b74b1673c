//! [`Watched`]: an [`Actor`] wrapping the real one that, after each choice and each
//! learning step, writes what the console shows of the learner (each robot's state,
//! chosen action and Q of that action; the last reward) into the live world's
//! [`LearnerSlot`], so that the world shows them without depending on the learner.
//!
//! Only the paper's [`brids_learn::Team`] reports states, rewards and Q values; for
//! other actors the slot stays empty (the console shows `-`, and the targets).

use crate::checkpoint::Checkpointed;
use brids_env::{Actor, ActorEpisode, Observation, Step};
use brids_live::operator::{LearnerReport, LearnerSlot, LearnerStatus};

/// Passes `inner`'s reports to `slot`.
pub struct Watched<'a, A> {
    inner: &'a mut A,
    slot: LearnerSlot,
}

impl<'a, A> Watched<'a, A> {
    /// Wraps `inner`, writing into `slot`.
    pub fn new(inner: &'a mut A, slot: LearnerSlot) -> Self {
        Watched { inner, slot }
    }

    fn write(&self, report: LearnerReport) {
        // A poisoned slot only costs the console its learner fields.
        if let Ok(mut slot) = self.slot.lock() {
            *slot = report;
        }
    }
}

impl<A: Actor + Checkpointed> Actor for Watched<'_, A> {
    type Error = A::Error;

    fn start_episode(&mut self, seed: u64) -> Result<(), A::Error> {
        self.write(LearnerReport::default());
        self.inner.start_episode(seed)
    }

    /// After the choice: each robot's state (encoded now) and action; Q comes with
    /// the learning step.
    fn act(&mut self, observation: &Observation, actions: &mut [usize]) -> Result<(), A::Error> {
        self.inner.act(observation, actions)?;
        let Some(team) = self.inner.learner() else {
            return Ok(());
        };
        let Some(beetle) = observation.now.beetles.first() else {
            return Ok(());
        };
        let state = team.encode(beetle);
        let last_reward = self.slot.lock().ok().and_then(|s| s.last_reward);
        self.write(LearnerReport {
            robots: actions
                .iter()
                .map(|&action| {
                    Some(LearnerStatus {
                        state,
                        action,
                        explored: None,
                        q: None,
                    })
                })
                .collect(),
            last_reward,
        });
        Ok(())
    }

    /// After the learning step: the iteration's state, the updated Q of each chosen
    /// action, and the mean of the robots' rewards ρ.
    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), A::Error> {
        self.inner.observe(step, actions)?;
        let Some(team) = self.inner.learner() else {
            return Ok(());
        };
        let r = team.last_report();
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        self.write(LearnerReport {
            robots: actions
                .iter()
                .enumerate()
                .map(|(k, &action)| {
                    Some(LearnerStatus {
                        state: r.state,
                        action,
                        explored: None,
                        q: r.q_updated.get(k).copied(),
                    })
                })
                .collect(),
            last_reward: mean(&r.rewards),
        });
        Ok(())
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, A::Error> {
        self.inner.end_episode()
    }
}

impl<A: Checkpointed> Checkpointed for Watched<'_, A> {
    fn learner(&self) -> Option<&brids_learn::Team> {
        self.inner.learner()
    }
    fn bandit(&self) -> Option<&brids_learn::BanditTeam> {
        self.inner.bandit()
    }
}
