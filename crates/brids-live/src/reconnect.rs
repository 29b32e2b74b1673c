//! Reopening a robot's link: [`Reconnecting`] wraps a driver with the way to open it
//! again (the rig's serial port path or TCP address), so that a link that failed (a
//! write error, the port or socket closed, replies that stopped) can be brought back
//! at the next episode instead of ending the invocation. A link is resynchronised
//! ([`RobotDriver::resync`]: input dropped, `S`, the version or a sensor packet, pump
//! off) when it is first opened and whenever it is reopened, before anything else is
//! sent to it: a robot left moving or spraying by an earlier host is stopped first.
//!
//! The world decides when: at every reset, and at the operator's resume after a pause,
//! each robot whose last command failed (or whose link went down while paused) gets
//! [`RECONNECT_ATTEMPTS`] attempts, [`backoff`] apart, each one logged and shown on the
//! console (`world::LiveWorld`). While an episode runs, a failed link still aborts it.

use crate::LiveError;
use crate::driver::{Health, RobotDriver};
use crate::sercom::Battery;
use std::time::Duration;

/// Attempts to bring a failed link back (at a reset, before the invocation gives up;
/// at a resume, before the episode is aborted).
pub const RECONNECT_ATTEMPTS: u32 = 5;

/// The wait before attempt `attempt` (1-based) after the first: 0.25 s, doubling, at
/// most 4 s (attempts 2..=5 wait 0.25, 0.5, 1 and 2 s: 3.75 s in all).
pub fn backoff(attempt: u32) -> Duration {
    let doublings = attempt.saturating_sub(2).min(4);
    Duration::from_millis(250 << doublings)
}

/// Opens a robot's link afresh (a new serial port handle, a new TCP connection).
pub type Opener = Box<dyn FnMut() -> Result<Box<dyn RobotDriver + Send>, LiveError> + Send>;

/// A driver that knows how to reopen its link.
pub struct Reconnecting {
    name: String,
    open: Opener,
    link: Option<Box<dyn RobotDriver + Send>>,
    /// The health of the link last in use (kept while the link is down).
    last_health: Health,
}

impl Reconnecting {
    /// Opens the link once with `open` and resynchronises it (either error is the
    /// caller's); `name` names the robot in errors ("robot 2").
    pub fn open(name: impl Into<String>, mut open: Opener) -> Result<Self, LiveError> {
        let link = open_synced(&mut open)?;
        Ok(Self::holding(name.into(), open, link))
    }

    /// A wrapper around the link `open` just opened.
    fn holding(name: String, open: Opener, link: Box<dyn RobotDriver + Send>) -> Self {
        Self {
            name,
            open,
            last_health: link.health(),
            link: Some(link),
        }
    }

    /// Opens and resynchronises the link with up to `attempts` tries (at least one),
    /// [`backoff`] apart; `on_failure(attempt, error)` hears each failed one (the
    /// open's error or the resync's). After the last,
    /// [`LiveError::OpenFailed`] with the last error as its source.
    pub fn open_with_retries(
        name: impl Into<String>,
        mut open: Opener,
        attempts: u32,
        mut on_failure: impl FnMut(u32, &LiveError),
    ) -> Result<Self, LiveError> {
        let name = name.into();
        let attempts = attempts.max(1);
        let mut last = None;
        for attempt in 1..=attempts {
            if attempt > 1 {
                std::thread::sleep(backoff(attempt));
            }
            match open_synced(&mut open) {
                Ok(link) => return Ok(Self::holding(name, open, link)),
                Err(e) => {
                    on_failure(attempt, &e);
                    last = Some(e);
                }
            }
        }
        Err(LiveError::OpenFailed {
            robot: name,
            attempts,
            last: Box::new(last.expect("at least one attempt")),
        })
    }

    /// Whether a link is open (it is closed from a failed reopen until the next one).
    pub fn is_open(&self) -> bool {
        self.link.is_some()
    }

    fn link(&mut self) -> Result<&mut (dyn RobotDriver + Send), LiveError> {
        match self.link.as_deref_mut() {
            Some(link) => Ok(link),
            None => Err(LiveError::io(
                self.name.clone(),
                std::io::Error::new(
                    std::io::ErrorKind::NotConnected,
                    "the link is closed until it is reopened",
                ),
            )),
        }
    }

    /// Runs `f` on the open link and keeps its health.
    fn with<T>(
        &mut self,
        f: impl FnOnce(&mut (dyn RobotDriver + Send)) -> Result<T, LiveError>,
    ) -> Result<T, LiveError> {
        let link = self.link()?;
        let result = f(link);
        self.last_health = link.health();
        result
    }
}

/// A link just opened with `open`, resynchronised before anything else is sent.
fn open_synced(open: &mut Opener) -> Result<Box<dyn RobotDriver + Send>, LiveError> {
    let mut link = open()?;
    link.resync()?;
    Ok(link)
}

impl RobotDriver for Reconnecting {
    fn set_speeds(&mut self, left_steps_s: f64, right_steps_s: f64) -> Result<(), LiveError> {
        self.with(|d| d.set_speeds(left_steps_s, right_steps_s))
    }

    fn pump(&mut self, on: bool) -> Result<(), LiveError> {
        self.with(|d| d.pump(on))
    }

    fn stop(&mut self) -> Result<(), LiveError> {
        self.with(|d| d.stop())
    }

    fn halt(&mut self) -> [Result<(), LiveError>; 2] {
        match self.link.as_deref_mut() {
            Some(link) => {
                let results = link.halt();
                self.last_health = link.health();
                results
            }
            None => [self.stop(), self.pump(false)],
        }
    }

    fn version(&mut self) -> Result<String, LiveError> {
        self.with(|d| d.version())
    }

    fn battery(&mut self) -> Result<Battery, LiveError> {
        self.with(|d| d.battery())
    }

    /// The open link's health; while closed, the last link's with one more failure.
    fn health(&self) -> Health {
        match &self.link {
            Some(link) => link.health(),
            None => self.last_health,
        }
    }

    fn drop_input(&mut self) {
        if let Some(link) = self.link.as_deref_mut() {
            link.drop_input();
        }
    }

    /// Closes the old link first (a serial port has one user at a time), opens a new
    /// one and resynchronises it; only then is it used again.
    fn reconnect(&mut self) -> Result<String, LiveError> {
        self.link = None;
        self.last_health.failed();
        let mut link = (self.open)()?;
        let version = link.resync();
        self.last_health = link.health();
        let version = version?;
        self.link = Some(link);
        Ok(version)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_from_a_quarter_second_up_to_four() {
        let waits: Vec<u64> = (2..=8).map(|a| backoff(a).as_millis() as u64).collect();
        // 250 · 2^(a-2), capped at 2^4 = 16 × 250 = 4000.
        assert_eq!(waits, [250, 500, 1000, 2000, 4000, 4000, 4000]);
    }
}
