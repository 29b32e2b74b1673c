//! The safety guard of the host loop: each control period it reads the tracker,
//! updates the pose board, checks the safety rules and, the first time they say stop,
//! stops every robot and pump. It sends nothing else: moving the robots is the host
//! loop's job, and only while [`Guard::may_move`].

use crate::LiveError;
use crate::driver::RobotDriver;
use crate::emergency_stop::{StopFailure, stop_all};
use crate::pose_board::PoseBoard;
use crate::pose_source::PoseSource;
use crate::safety::{BeetleView, Event, Limits, RobotView, Safety, State};
use std::time::{Duration, Instant};

/// What one guard tick did.
#[derive(Debug)]
pub struct Tick {
    /// The safety state after it.
    pub state: State,
    /// Set on the tick that stopped everything: the robots that failed to acknowledge.
    pub stop_failures: Option<Vec<StopFailure>>,
}

/// The guard: the safety machine, the pose board and a clock epoch.
pub struct Guard {
    safety: Safety,
    board: PoseBoard,
    epoch: Instant,
    stop_sent: bool,
}

impl Guard {
    /// A guard for a board's robots; the episode starts now.
    pub fn start(limits: Limits, board: PoseBoard) -> Self {
        let mut safety = Safety::new(limits);
        safety.start(0.0);
        Self {
            safety,
            board,
            epoch: Instant::now(),
            stop_sent: false,
        }
    }

    /// The pose board (the latest good poses).
    pub fn board(&self) -> &PoseBoard {
        &self.board
    }

    /// The safety state.
    pub fn state(&self) -> State {
        self.safety.state()
    }

    /// Whether robots may move.
    pub fn may_move(&self) -> bool {
        self.safety.may_move()
    }

    /// Seconds since the guard started.
    pub fn now_s(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    /// Reads poses (waiting up to `wait`), checks the rules, stops everything once.
    pub fn tick(
        &mut self,
        source: &mut dyn PoseSource,
        drivers: &mut [&mut dyn RobotDriver],
        wait: Duration,
    ) -> Result<Tick, LiveError> {
        let (robots, beetle) = self.read(source, drivers, wait)?;
        let state = self.safety.check(self.now_s(), &robots, &beetle);
        Ok(self.stop_if_needed(state, drivers))
    }

    /// As [`Guard::tick`] while the episode is paused (every robot already stopped): a
    /// link silent too long stops nothing and is returned instead, `(robot index,
    /// silent_s)` ([`Safety::check_paused`]); every other rule stops as in `tick`.
    pub fn tick_paused(
        &mut self,
        source: &mut dyn PoseSource,
        drivers: &mut [&mut dyn RobotDriver],
        wait: Duration,
    ) -> Result<(Tick, Vec<(usize, f64)>), LiveError> {
        let (robots, beetle) = self.read(source, drivers, wait)?;
        let (state, silent) = self.safety.check_paused(self.now_s(), &robots, &beetle);
        Ok((self.stop_if_needed(state, drivers), silent))
    }

    /// Reads poses into the board; what the rules look at: every robot and the beetle.
    fn read(
        &mut self,
        source: &mut dyn PoseSource,
        drivers: &[&mut dyn RobotDriver],
        wait: Duration,
    ) -> Result<(Vec<RobotView>, BeetleView), LiveError> {
        let received = source.poll(wait)?;
        self.board.update(&received);
        let last_reply: Vec<_> = drivers.iter().map(|d| d.health().last_reply).collect();
        Ok(self.board.views(self.epoch, &last_reply))
    }

    /// An operator stop, a signal or a failed command: stops everything at once.
    pub fn event(&mut self, event: Event, drivers: &mut [&mut dyn RobotDriver]) -> Tick {
        let state = self.safety.event(self.now_s(), event);
        self.stop_if_needed(state, drivers)
    }

    fn stop_if_needed(&mut self, state: State, drivers: &mut [&mut dyn RobotDriver]) -> Tick {
        let stop_failures = match state {
            State::Stopped { .. } if !self.stop_sent => {
                self.stop_sent = true;
                Some(stop_all(drivers))
            }
            _ => None,
        };
        Tick {
            state,
            stop_failures,
        }
    }
}
