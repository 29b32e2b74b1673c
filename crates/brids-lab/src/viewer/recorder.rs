//! [`Recorder`]: an [`Actor`] wrapping the real one that writes an [`IterationRecord`]
//! for every iteration it sees, so the viewer records an episode through the ordinary
//! episode loop, which has no viewer hook of its own.

use super::iteration::{IterationRecord, LearnerView};
use crate::checkpoint::Checkpointed;
use brids_env::{Actor, ActorEpisode, Observation, Snapshot, Step};

/// Records every iteration of the episodes `inner` acts in.
pub struct Recorder<'a, A> {
    inner: &'a mut A,
    start: Option<Snapshot>,
    /// The records so far, one per iteration.
    pub iterations: Vec<IterationRecord>,
}

impl<'a, A> Recorder<'a, A> {
    /// Wraps `inner`.
    pub fn new(inner: &'a mut A) -> Self {
        Recorder {
            inner,
            start: None,
            iterations: Vec::new(),
        }
    }
}

impl<A: Actor + Checkpointed> Actor for Recorder<'_, A> {
    type Error = A::Error;

    fn start_episode(&mut self, seed: u64) -> Result<(), A::Error> {
        self.inner.start_episode(seed)
    }

    fn act(&mut self, observation: &Observation, actions: &mut [usize]) -> Result<(), A::Error> {
        self.start = Some(observation.now.clone());
        self.inner.act(observation, actions)
    }

    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), A::Error> {
        self.inner.observe(step, actions)?;
        if let Some(start) = &self.start {
            let learner = self
                .inner
                .learner()
                .map(|t| LearnerView::new(t.last_report(), t.state()));
            self.iterations
                .push(IterationRecord::new(start, actions, step, learner));
        }
        Ok(())
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, A::Error> {
        self.inner.end_episode()
    }
}

impl<A: Checkpointed> Checkpointed for Recorder<'_, A> {
    fn learner(&self) -> Option<&brids_learn::Team> {
        self.inner.learner()
    }
    fn bandit(&self) -> Option<&brids_learn::BanditTeam> {
        self.inner.bandit()
    }
}
