//! A console with no person behind it, for tests and unattended runs: it gives its
//! commands when the views it is shown meet their conditions, and keeps every event
//! it is told, so a test of the host loop can press keys at the right moments and check
//! what the operator would have read.

use super::event::ConsoleEvent;
use super::view::{ConsoleView, Phase};
use super::{Console, OperatorCommand};
use crate::LiveError;
use std::collections::VecDeque;
use std::time::Duration;

/// When a scripted command is given, judged on the latest view shown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum When {
    /// At the first poll.
    Now,
    /// Once the host waits for a beetle to be placed.
    Waiting,
    /// Once the view is in this phase.
    InPhase(Phase),
    /// Once episode `episode` (1-based) reaches iteration `iteration`.
    AtIteration {
        /// The episode.
        episode: u32,
        /// The iteration.
        iteration: u32,
    },
    /// Once the host loop's clock (`ConsoleView::t_s`) reaches this, s.
    AfterS(f64),
}

impl When {
    fn holds(self, view: Option<&ConsoleView>) -> bool {
        let Some(v) = view else {
            return self == When::Now;
        };
        match self {
            When::Now => true,
            When::Waiting => matches!(v.phase, Phase::WaitingForPlacement { .. }),
            When::InPhase(p) => v.phase == p,
            When::AtIteration { episode, iteration } => {
                v.episode.index == episode && v.iteration >= iteration
            }
            When::AfterS(t) => v.t_s >= t,
        }
    }
}

/// The scripted console.
#[derive(Debug, Clone, Default)]
pub struct ScriptedConsole {
    script: VecDeque<(When, OperatorCommand)>,
    confirm_placement: bool,
    confirmed_this_wait: bool,
    last: Option<ConsoleView>,
    /// Every event told, with its time.
    pub events: Vec<(f64, ConsoleEvent)>,
    /// How many views were shown.
    pub views_shown: u64,
}

impl ScriptedConsole {
    /// A console giving `script`'s commands in order, each once its condition holds.
    pub fn new(script: impl IntoIterator<Item = (When, OperatorCommand)>) -> Self {
        Self {
            script: script.into_iter().collect(),
            ..Self::default()
        }
    }

    /// Also answer every wait for placement with [`OperatorCommand::NextBeetle`] once
    /// the script has nothing due (an unattended run whose table places beetles).
    pub fn confirming_placement(mut self) -> Self {
        self.confirm_placement = true;
        self
    }

    /// The commands not given yet.
    pub fn remaining(&self) -> usize {
        self.script.len()
    }

    /// The latest view shown.
    pub fn last_view(&self) -> Option<&ConsoleView> {
        self.last.as_ref()
    }

    fn due(&mut self) -> Option<OperatorCommand> {
        let view = self.last.as_ref();
        if let Some((when, _)) = self.script.front() {
            if when.holds(view) {
                return self.script.pop_front().map(|(_, c)| c);
            }
        }
        let waiting = When::Waiting.holds(view);
        if self.confirm_placement && waiting && !self.confirmed_this_wait {
            self.confirmed_this_wait = true;
            return Some(OperatorCommand::NextBeetle);
        }
        None
    }
}

impl Console for ScriptedConsole {
    fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError> {
        if !matches!(view.phase, Phase::WaitingForPlacement { .. }) {
            self.confirmed_this_wait = false;
        }
        self.views_shown += 1;
        self.last = Some(view.clone());
        Ok(())
    }

    fn event(&mut self, t_s: f64, event: &ConsoleEvent) -> Result<(), LiveError> {
        self.events.push((t_s, event.clone()));
        Ok(())
    }

    /// A due command at once; otherwise nothing, after the timeout (the host loop's
    /// pace stays that of a real console).
    fn poll(&mut self, timeout: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        match self.due() {
            Some(c) => Ok(Some(c)),
            None => {
                std::thread::sleep(timeout);
                Ok(None)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::AbortReason;
    use super::super::sample::{started, view};
    use super::*;

    #[test]
    fn commands_come_in_order_when_their_views_arrive() {
        let hid = OperatorCommand::AbortEpisode(AbortReason::BeetleHid);
        let mut c = ScriptedConsole::new([
            (When::Now, OperatorCommand::Pause),
            (
                When::AtIteration {
                    episode: 3,
                    iteration: 9,
                },
                hid.clone(),
            ),
            (When::AfterS(20.0), OperatorCommand::Quit),
        ]);
        let z = Duration::ZERO;
        assert_eq!(c.poll(z).unwrap(), Some(OperatorCommand::Pause));
        let mut v = view(); // episode 3, iteration 7, t 12.5 s
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), None);
        v.iteration = 9;
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), Some(hid));
        // Quit is due at 20 s only.
        assert_eq!(c.poll(z).unwrap(), None);
        v.t_s = 20.0;
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), Some(OperatorCommand::Quit));
        assert_eq!((c.remaining(), c.views_shown), (0, 3));
        c.event(1.0, &started()).unwrap();
        assert_eq!(c.events, [(1.0, started())]);
    }

    #[test]
    fn placement_is_confirmed_once_per_wait() {
        let mut c = ScriptedConsole::new([]).confirming_placement();
        let z = Duration::ZERO;
        let mut v = view();
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), None);
        v.phase = Phase::WaitingForPlacement { beetle: 2 };
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), Some(OperatorCommand::NextBeetle));
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), None, "still the same wait");
        v.phase = Phase::Travel;
        c.show(&v).unwrap();
        v.phase = Phase::WaitingForPlacement { beetle: 3 };
        c.show(&v).unwrap();
        assert_eq!(c.poll(z).unwrap(), Some(OperatorCommand::NextBeetle));
    }
}
