//! The live world and the operator console: a view every control period, commands
//! acted on (pause, resume, stop, abort the episode), the wait for the next beetle.

use super::{LiveWorld, driver_refs};
use crate::LiveError;
use crate::abort::AbortKind;
use crate::host_view::{ViewParts, console_view};
use crate::live_log::Record;
use crate::operator::{AbortReason, ConsoleEvent, OperatorCommand, Phase};
use crate::safety::{Event, State, StopReason};
use std::time::{Duration, Instant};

/// How often the wait for a beetle looks at the console and the signal, wall.
const WAIT_POLL: Duration = Duration::from_millis(50);

fn abort_kind(r: &AbortReason) -> AbortKind {
    match r {
        AbortReason::BeetleExhausted => AbortKind::BeetleExhausted,
        AbortReason::BeetleHid => AbortKind::BeetleHid,
        AbortReason::Other(_) => AbortKind::Other,
    }
}

impl LiveWorld {
    /// Tells the console, if there is one.
    pub(super) fn tell(&mut self, event: ConsoleEvent) -> Result<(), LiveError> {
        let t_s = self.host_s();
        match &mut self.parts.console {
            Some(c) => c.event(t_s, &event),
            None => Ok(()),
        }
    }

    /// Shows the console the loop's state, in phase `phase`.
    pub(super) fn show(&mut self, phase: Phase) -> Result<(), LiveError> {
        if self.parts.console.is_none() {
            return Ok(());
        }
        let fps = self.fps.update(self.parts.source.stats().datagrams);
        let ep = self.ep.as_ref();
        let ids: Vec<u32> = self.markers.iter().map(|m| m.0).collect();
        let rates = (self.progress.index as usize)
            .checked_sub(1)
            .and_then(|e| self.rates.get(e).copied());
        // A poisoned slot (a panicked writer) shows nothing rather than stopping.
        let learner = self.learner.lock().map(|r| r.clone()).unwrap_or_default();
        let parts = ViewParts {
            t_s: self.host_s(),
            epoch: self.started,
            experiment: &self.experiment,
            episode: self.progress,
            beetle: ep.map_or(0, |e| e.beetle),
            iteration: ep.map_or(0, |e| e.iteration),
            max_iterations: self.params.episode.max_iterations,
            phase,
            arena: self.observer.arena(),
            field: ep.map(|e| e.field),
            board: ep.map(|e| e.guard.board()),
            ids: &ids,
            drivers: &self.parts.drivers,
            targets: ep.map_or(&[], |e| &e.targets),
            pumping: ep.is_some_and(|e| e.pumping),
            stats: self.parts.source.stats(),
            fps,
            safety: ep.map_or(State::Idle, |e| e.guard.state()),
            stale_s: self.limits.tracking_stale_s,
            rates,
            learner: &learner,
        };
        let view = console_view(&parts);
        match &mut self.parts.console {
            Some(c) => c.show(&view),
            None => Ok(()),
        }
    }

    fn poll(&mut self, wait: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        match &mut self.parts.console {
            Some(c) => c.poll(wait),
            None => Ok(None),
        }
    }

    /// The operator's stop key: everything stops, the run ends.
    fn operator_stop(&mut self, command: OperatorCommand) -> LiveError {
        if let Some(ep) = &mut self.ep {
            let mut refs = driver_refs(&mut self.parts.drivers);
            ep.guard.event(Event::OperatorStop, &mut refs);
        }
        let t_s = self.host_s();
        let reason = StopReason::Operator;
        let _ = self.log(Record::Stop { t_s, reason });
        let _ = self.tell(ConsoleEvent::Accepted(command.clone()));
        self.abort(AbortKind::OperatorStop, format!("the operator's {command}"))
    }

    /// Acts on the operator's command of this period, if any.
    pub(super) fn operator(&mut self) -> Result<(), LiveError> {
        match self.poll(Duration::ZERO)? {
            None => Ok(()),
            Some(c @ (OperatorCommand::Stop | OperatorCommand::Quit)) => Err(self.operator_stop(c)),
            Some(OperatorCommand::AbortEpisode(r)) => {
                self.tell(ConsoleEvent::Accepted(OperatorCommand::AbortEpisode(
                    r.clone(),
                )))?;
                Err(self.abort(abort_kind(&r), r.to_string()))
            }
            Some(OperatorCommand::Pause) => self.pause(),
            Some(command) => self.tell(ConsoleEvent::Refused {
                command,
                why: "an episode is running".into(),
            }),
        }
    }

    /// Paused: wheels and pumps off, the safety rules still checked every period, until
    /// Resume (the episode clock does not count the pause) or a stop or abort. A link
    /// that fails meanwhile (a command or a silence) is marked down, not an abort, and
    /// reconnected at Resume before anything moves (`relink`).
    fn pause(&mut self) -> Result<(), LiveError> {
        let started = Instant::now();
        self.halt("the operator's pause");
        let ep = self.episode()?;
        ep.moving.fill(false);
        ep.paused = true;
        self.tell(ConsoleEvent::Accepted(OperatorCommand::Pause))?;
        loop {
            self.wait_tick()?;
            self.guard_tick()?;
            // A link down gets nothing more until it is reconnected.
            for k in 0..self.markers.len() {
                if !self.is_down(k) {
                    self.drive(k, None)?;
                }
            }
            self.show(Phase::Paused)?;
            match self.poll(Duration::ZERO)? {
                Some(OperatorCommand::Resume) => break,
                Some(c @ (OperatorCommand::Stop | OperatorCommand::Quit)) => {
                    return Err(self.operator_stop(c));
                }
                Some(OperatorCommand::AbortEpisode(r)) => {
                    return Err(self.abort(abort_kind(&r), r.to_string()));
                }
                Some(command) => self.tell(ConsoleEvent::Refused {
                    command,
                    why: "paused: resume first".into(),
                })?,
                None => {}
            }
        }
        self.relink_at_resume()?;
        let paused = started.elapsed();
        // The heartbeats were counted on the running clock: the limiter forgets the
        // pause as the clock does (else no wheel command went for as long as it lasted).
        self.limiter.rewind(paused.as_secs_f64() * self.time_scale);
        let ep = self.episode()?;
        ep.clock.pause(paused);
        if ep.pumping {
            let holding = ep.holding.clone();
            (0..self.markers.len())
                .filter(|&k| !holding[k])
                .try_for_each(|k| self.pump(k, true))?;
        }
        self.tick_now()?;
        self.tell(ConsoleEvent::Accepted(OperatorCommand::Resume))
    }

    /// Waits for beetle `beetle` to be on the table: the placement's answer, or the
    /// person's confirmation on the console.
    pub(super) fn place(&mut self, beetle: usize, seed: u64) -> Result<(), LiveError> {
        self.tell(ConsoleEvent::PlaceBeetle { beetle })?;
        self.show(Phase::WaitingForPlacement { beetle })?;
        // Whatever the source remembers of the last beetle is not this one's.
        self.parts.source.new_beetle();
        if let Some(p) = &mut self.parts.placement {
            return p.place(beetle, seed);
        }
        if self.parts.console.is_none() {
            return Err(LiveError::BadCall(
                "no placement and no console to confirm one".into(),
            ));
        }
        loop {
            if self
                .parts
                .interrupt
                .load(std::sync::atomic::Ordering::SeqCst)
            {
                return Err(self.abort(AbortKind::Signal, "Ctrl-C or SIGTERM".into()));
            }
            match self.poll(WAIT_POLL)? {
                Some(OperatorCommand::NextBeetle) => {
                    return self.tell(ConsoleEvent::Accepted(OperatorCommand::NextBeetle));
                }
                Some(c @ (OperatorCommand::Stop | OperatorCommand::Quit)) => {
                    return Err(self.operator_stop(c));
                }
                Some(command) => self.tell(ConsoleEvent::Refused {
                    command,
                    why: format!("waiting for beetle {} to be placed", beetle + 1),
                })?,
                None => self.show(Phase::WaitingForPlacement { beetle })?,
            }
        }
    }
}
