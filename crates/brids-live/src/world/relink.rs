//! Bringing failed links back at a reset (docs/LIVE.md, "Reconnection"): every robot
//! whose last command failed gets [`RECONNECT_ATTEMPTS`] attempts to reopen and
//! resynchronise its link ([`RobotDriver::reconnect`]), [`backoff`] apart, each logged
//! (`reconnect` records) and shown on the console. Only a link that answered the
//! resync is used again; a robot still unreachable after the last attempt ends the
//! invocation with every completed episode saved.

use super::LiveWorld;
use crate::LiveError;
use crate::live_log::Record;
use crate::operator::{ConsoleEvent, Level};
use crate::reconnect::{RECONNECT_ATTEMPTS, backoff};

impl LiveWorld {
    /// Reconnects every robot whose last command failed; the error of the first that
    /// stays down.
    pub(super) fn reconnect_failed_links(&mut self) -> Result<(), LiveError> {
        for k in 0..self.parts.drivers.len() {
            if self.parts.drivers[k].health().failures_in_a_row > 0 {
                self.reconnect(k)?;
            }
        }
        Ok(())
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
