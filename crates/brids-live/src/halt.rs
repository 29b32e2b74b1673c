//! The halt guarantee (docs/LIVE.md, "Halt by construction"): a [`HaltHandle`] reaches
//! every robot's link thread ([`crate::link`]) from any thread, and
//! [`HaltHandle::halt`] sends every robot stop and pump off at once, each on its own
//! link, waiting at most each link's bound. It needs nothing else: not the log, not
//! the console, not the control thread, so a full disk, a closed terminal or a
//! control thread stuck or unwinding cannot keep the robots moving.
//!
//! The live world registers its links with the handle it is given
//! ([`crate::world::LiveParts::halt`]); a signal handler holds a clone.

use crate::link::{HaltOutcome, LinkHandle, Liveness};
use crate::log_writer::Progress;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Every robot's link, reachable from any thread.
#[derive(Clone, Default)]
pub struct HaltHandle {
    links: Arc<Mutex<Vec<LinkHandle>>>,
    /// The live log's writer, once the world has a log.
    log: Arc<Mutex<Option<Progress>>>,
}

/// One robot's part of a halt.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotHalt {
    /// The robot ("robot 2").
    pub name: String,
    /// The stop's and the pump off's outcomes; `None` when the link did not finish
    /// within its wait (a dead or stuck link).
    pub outcome: HaltOutcome,
}

/// What a halt did.
#[derive(Debug, Clone, PartialEq)]
pub struct HaltReport {
    /// Per robot, in rig order.
    pub robots: Vec<RobotHalt>,
    /// From the halt's start until the last link finished or its wait ran out.
    pub took: Duration,
}

impl HaltReport {
    /// Whether every robot acknowledged both the stop and the pump off.
    pub fn all_stopped(&self) -> bool {
        self.robots
            .iter()
            .all(|r| matches!(&r.outcome, Some([Ok(()), Ok(())])))
    }

    /// In words, for a message: which robots did not acknowledge, and why.
    pub fn failures(&self) -> Vec<String> {
        self.robots
            .iter()
            .filter_map(|r| match &r.outcome {
                Some([Ok(()), Ok(())]) => None,
                Some([a, b]) => Some(format!(
                    "{}: {}",
                    r.name,
                    [a, b]
                        .iter()
                        .filter_map(|x| x.as_ref().err().cloned())
                        .collect::<Vec<_>>()
                        .join("; ")
                )),
                None => Some(format!("{}: no answer within its wait", r.name)),
            })
            .collect()
    }
}

/// Makes every panic in the process halt `handle`'s robots (latched) before the panic
/// hook installed until now runs: that hook prints the message and, with
/// `RUST_BACKTRACE` set, resolves a backtrace, which took 150 ms on the first panic
/// measured (the `halt_latency` bench's `panic` fault), and a panic's halt must not wait
/// for it. The control path's own halt (`LiveWorld::guarded`) follows as the panic
/// unwinds. For a process that runs robots (`brids live`); it replaces the process's
/// panic hook.
pub fn halt_on_panic(handle: HaltHandle) {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        handle.halt(true);
        previous(info);
    }));
}

impl HaltHandle {
    /// A handle with no links yet (the world registers its own).
    pub fn new() -> Self {
        Self::default()
    }

    fn links(&self) -> Vec<LinkHandle> {
        self.links.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Makes `links` the robots this handle halts.
    pub(crate) fn register(&self, links: Vec<LinkHandle>) {
        *self.links.lock().unwrap_or_else(|p| p.into_inner()) = links;
    }

    /// Stops every robot's wheels and pump: asks every link at once, then waits for
    /// each (at most its wait, so the whole halt takes at most the longest). With
    /// `latch`, every link refuses motion afterwards until [`HaltHandle::release`] (a
    /// signal: the control thread must not undo the stop before it hears of it).
    pub fn halt(&self, latch: bool) -> HaltReport {
        let start = Instant::now();
        let links = self.links();
        let asked: Vec<u64> = links.iter().map(|l| l.ask_halt(latch)).collect();
        let robots = links
            .iter()
            .zip(asked)
            .map(|(l, n)| RobotHalt {
                name: l.name().to_string(),
                outcome: l.wait_halt(n, start + l.halt_wait()),
            })
            .collect();
        HaltReport {
            robots,
            took: start.elapsed(),
        }
    }

    /// Makes `log` the live log [`HaltHandle::drain_log`] waits for.
    pub(crate) fn register_log(&self, log: Progress) {
        *self.log.lock().unwrap_or_else(|p| p.into_inner()) = Some(log);
    }

    /// Waits (at most `limit`) until the live log's writer thread has written every
    /// record handed to it so far: what a process about to end without unwinding (the
    /// second Ctrl-C) calls after its halt. Whether they all were (true without a log).
    pub fn drain_log(&self, limit: Duration) -> bool {
        let log = self.log.lock().unwrap_or_else(|p| p.into_inner()).clone();
        log.is_none_or(|l| l.drain(limit))
    }

    /// Ends a latched halt on every link.
    pub fn release(&self) {
        for l in self.links() {
            l.release();
        }
    }

    /// Every link whose thread is dead or stuck: (robot index, how).
    pub fn unwell(&self) -> Vec<(usize, Liveness)> {
        self.links()
            .iter()
            .enumerate()
            .map(|(k, l)| (k, l.liveness()))
            .filter(|(_, l)| *l != Liveness::Alive)
            .collect()
    }
}
