//! Bringing failed links back (docs/LIVE.md, "Reconnection"), at a reset and at the
//! operator's resume after a pause: every robot whose last command failed, or whose
//! link went down while paused, gets [`RECONNECT_ATTEMPTS`] attempts to reopen and
//! resynchronise its link ([`RobotDriver::reconnect`]), [`backoff`] apart, each logged
//! (`reconnect` records) and shown on the console. Only a link that answered the
//! resync is used again. A robot still unreachable after the last attempt ends the
//! invocation at a reset (every completed episode saved), and aborts the episode
//! (`LinkFailed`) at a resume.
//!
//! While paused every robot is stopped already, so a failed command or a silent link
//! does not abort: the link is marked down ([`LiveWorld::link_down`]: an alarm note, a
//! `link_down` record), gets no more heartbeats, and is reconnected at resume.
//!
//! [`RobotDriver::reconnect`]: crate::driver::RobotDriver::reconnect

use super::LiveWorld;
use crate::LiveError;
use crate::abort::{AbortKind, describe};
use crate::live_log::Record;
use crate::operator::{ConsoleEvent, Level};
use crate::reconnect::{RECONNECT_ATTEMPTS, backoff};
use crate::safety::StopReason;

impl LiveWorld {
    /// Reconnects every robot whose last command failed or whose link went down while
    /// paused; the error of the first that stays down.
    pub(super) fn reconnect_failed_links(&mut self) -> Result<(), LiveError> {
        for k in 0..self.parts.drivers.len() {
            if self.down[k] || self.parts.drivers[k].health().failures_in_a_row > 0 {
                self.reconnect(k)?;
                self.down[k] = false;
            }
        }
        Ok(())
    }

    /// While paused: robot `k`'s link failed (`detail`: the command's error or the
    /// silence). Nothing stops (everything is stopped already); the first time, the
    /// console gets an alarm and the log a `link_down` record.
    pub(super) fn link_down(&mut self, k: usize, detail: String) -> Result<(), LiveError> {
        if std::mem::replace(&mut self.down[k], true) {
            return Ok(());
        }
        let t_s = self.host_s();
        let id = self.markers[k].0;
        self.log(Record::LinkDown {
            t_s,
            robot: k,
            detail: detail.clone(),
        })?;
        self.tell(ConsoleEvent::Note {
            level: Level::Alarm,
            text: format!(
                "robot {id}: link down while paused ({detail}); it is reconnected at resume"
            ),
        })
    }

    /// While paused: the robots (index, silent s) the guard found silent too long.
    pub(super) fn silent_while_paused(&mut self, silent: &[(usize, f64)]) -> Result<(), LiveError> {
        for &(k, silent_s) in silent {
            let robot = self.markers[k].0;
            self.link_down(k, describe(&StopReason::SilentLink { robot, silent_s }))?;
        }
        Ok(())
    }

    /// Whether robot `k`'s link is down (marked while paused, not reconnected yet).
    pub(super) fn is_down(&self, k: usize) -> bool {
        self.down[k]
    }

    /// At the operator's resume, before any robot moves or a pump turns back on: every
    /// link down is reconnected; one that stays down aborts the episode (`LinkFailed`,
    /// naming the robot and the attempts). Then every robot quiet for a third of
    /// `link_silent_ms` (the reconnect's waits) gets a stop, so that no link looks
    /// silent to the guard once it checks links again, and the guard checks every rule
    /// on fresh poses before anything moves (the reconnect may have taken seconds).
    pub(super) fn relink_at_resume(&mut self) -> Result<(), LiveError> {
        let result = self.reconnect_failed_links();
        self.episode()?.paused = false;
        match result {
            Ok(()) => {
                (0..self.markers.len()).try_for_each(|k| self.drive(k, None))?;
                self.guard_tick()
            }
            Err(e) => {
                let LiveError::LinkLost { robot, last, .. } = &e else {
                    return Err(e); // the live log failed: not the link's doing
                };
                let (t_s, reason) = (self.host_s(), StopReason::LinkFailed { robot: *robot });
                let detail = format!("{e} at the resume (last: {last})");
                self.log(Record::Stop { t_s, reason })?;
                Err(self.abort(AbortKind::LinkFailed, detail))
            }
        }
    }

    fn reconnect(&mut self, k: usize) -> Result<(), LiveError> {
        let id = self.markers[k].0;
        let mut last = LiveError::BadCall("no reconnect attempt".into());
        for attempt in 1..=RECONNECT_ATTEMPTS {
            if attempt > 1 {
                std::thread::sleep(backoff(attempt));
            }
            let result = self.parts.drivers[k].reconnect();
            let (ok, detail) = match &result {
                Ok(version) => (true, version.clone()),
                Err(e) => (false, e.to_string()),
            };
            let t_s = self.host_s();
            self.log(Record::Reconnect {
                t_s,
                robot: k,
                attempt,
                ok,
                detail: detail.clone(),
            })?;
            let (level, text) = if ok {
                let text = format!("robot {id} reconnected (attempt {attempt}); resynchronised");
                (Level::Warning, text)
            } else {
                let text = format!(
                    "robot {id}: reconnect attempt {attempt} of {RECONNECT_ATTEMPTS} failed: {detail}"
                );
                (Level::Alarm, text)
            };
            let _ = self.tell(ConsoleEvent::Note { level, text });
            match result {
                Ok(_) => return Ok(()),
                Err(e) => last = e,
            }
        }
        Err(LiveError::LinkLost {
            robot: id,
            attempts: RECONNECT_ATTEMPTS,
            last: Box::new(last),
        })
    }
}
