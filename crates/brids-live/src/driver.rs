//! What the host needs of a robot, whatever its link: the [`RobotDriver`] trait, the
//! wheel calibration every driver applies, and the link's health.

use crate::LiveError;
use crate::pump::PumpCommand;
use crate::sercom::Battery;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// One robot as the host loop drives it. Every command either succeeds with the
/// robot's acknowledgement or fails with a [`LiveError`]; a failed command counts
/// against [`Health`].
pub trait RobotDriver {
    /// Sets both wheels, in motor steps per second before calibration. The driver
    /// applies its [`WheelCalibration`] and clamps to its speed limit.
    fn set_speeds(&mut self, left_steps_s: f64, right_steps_s: f64) -> Result<(), LiveError>;
    /// Turns the odor pump on or off.
    fn pump(&mut self, on: bool) -> Result<(), LiveError>;
    /// Stops both wheels.
    fn stop(&mut self) -> Result<(), LiveError>;
    /// The firmware's version text.
    fn version(&mut self) -> Result<String, LiveError>;
    /// The battery level.
    fn battery(&mut self) -> Result<Battery, LiveError>;
    /// How the link is doing.
    fn health(&self) -> Health;
    /// Drops whatever the link has received and not yet read (partial lines, late
    /// answers). Default: nothing to drop.
    fn drop_input(&mut self) {}
    /// Resynchronises the link before any motion command: drops pending input, sends
    /// a stop, reads the version (the e-puck2 over Wi-Fi: a sensor packet), turns the
    /// pump off. Returns the version text.
    fn resync(&mut self) -> Result<String, LiveError> {
        self.drop_input();
        self.stop()?;
        let version = self.version()?;
        self.pump(false)?;
        Ok(version)
    }
    /// Stops both wheels and turns the pump off, both commands sent before any reply is
    /// awaited where the protocol allows, so that on a link that stopped answering the
    /// pump off is not held up behind the stop's reply timeout. The outcomes of
    /// [stop, pump off]. Default: [`RobotDriver::stop`], then [`RobotDriver::pump`].
    fn halt(&mut self) -> [Result<(), LiveError>; 2] {
        [self.stop(), self.pump(false)]
    }
    /// Starts a [`RobotDriver::halt`] without waiting for it, where the driver can (a
    /// link on its own thread, [`crate::link::LinkDriver`]); the next `halt` then waits
    /// for that one. [`crate::emergency_stop::stop_all`] starts every robot's halt
    /// before it waits for any, so that one slow link delays no other robot's stop.
    /// Default: nothing (the halt happens in `halt`).
    fn begin_halt(&mut self) {}
    /// One attempt to bring a failed link back: reopen it where the driver knows how
    /// ([`crate::reconnect::Reconnecting`]), then [`RobotDriver::resync`]. Default: a
    /// driver that cannot reopen its link resynchronises it as it is.
    fn reconnect(&mut self) -> Result<String, LiveError> {
        self.resync()
    }
}

/// The settings every driver takes from the rig.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverSettings {
    /// A name for messages: the port path or the robot id.
    pub name: String,
    /// How long to wait for each reply.
    pub reply_timeout: Duration,
    /// The wheel gains.
    pub calibration: WheelCalibration,
    /// Speed limit, steps/s.
    pub max_speed_steps_s: u16,
    /// How the pump is switched.
    pub pump: PumpCommand,
}

/// Per-wheel gains measured on the table (a robot that veers left gets
/// `left_gain > 1`) and the speed limit, steps/s, that the rig allows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelCalibration {
    /// Multiplies the left wheel's speed.
    pub left_gain: f64,
    /// Multiplies the right wheel's speed.
    pub right_gain: f64,
}

impl Default for WheelCalibration {
    fn default() -> Self {
        Self {
            left_gain: 1.0,
            right_gain: 1.0,
        }
    }
}

impl WheelCalibration {
    /// The integer speeds sent for requested speeds: gain, then clamp to
    /// ±`max_steps_s`, then round. Non-finite requests become 0 (stop).
    pub fn apply(&self, left: f64, right: f64, max_steps_s: u16) -> (i16, i16) {
        let one = |v: f64, gain: f64| {
            let v = v * gain;
            if !v.is_finite() {
                return 0;
            }
            let max = f64::from(max_steps_s.min(i16::MAX as u16));
            v.clamp(-max, max).round() as i16
        };
        (one(left, self.left_gain), one(right, self.right_gain))
    }
}

/// The link's state as seen from the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Health {
    /// Commands written.
    pub commands: u64,
    /// Commands acknowledged.
    pub acknowledged: u64,
    /// Failures (timeouts, rejections, I/O) since the last acknowledgement.
    pub failures_in_a_row: u32,
    /// When the robot last answered.
    pub last_reply: Option<Instant>,
}

impl Health {
    /// Records an acknowledged command.
    pub fn ok(&mut self, at: Instant) {
        self.commands += 1;
        self.acknowledged += 1;
        self.failures_in_a_row = 0;
        self.last_reply = Some(at);
    }

    /// Records a failed command.
    pub fn failed(&mut self) {
        self.commands += 1;
        self.failures_in_a_row = self.failures_in_a_row.saturating_add(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_scales_then_clamps_then_rounds() {
        let c = WheelCalibration {
            left_gain: 1.1,
            right_gain: 0.9,
        };
        // 500 * 1.1 = 550; -500 * 0.9 = -450.
        assert_eq!(c.apply(500.0, -500.0, 1000), (550, -450));
        // 1000 * 1.1 = 1100 → clamped to 800; -1000 * 0.9 = -900 → -800.
        assert_eq!(c.apply(1000.0, -1000.0, 800), (800, -800));
        // 10.4 * 1.1 = 11.44 → 11; NaN → 0.
        assert_eq!(c.apply(10.4, f64::NAN, 1000), (11, 0));
        assert_eq!(c.apply(f64::INFINITY, 0.0, 1000), (0, 0));
    }
}
