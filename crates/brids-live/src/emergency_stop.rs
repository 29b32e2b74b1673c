//! Stopping everything: every robot's wheels and every pump, whatever fails on the
//! way. One robot's dead link must not keep the others moving, so every command is
//! tried and every failure reported.

use crate::LiveError;
use crate::driver::RobotDriver;

/// What went wrong stopping one robot (its index in rig order and the error).
#[derive(Debug)]
pub struct StopFailure {
    /// The robot's index.
    pub index: usize,
    /// Which command failed: "stop" or "pump off".
    pub command: &'static str,
    /// Why.
    pub error: LiveError,
}

/// Sends stop, then pump off, to every robot; returns the failures (empty when all
/// robots acknowledged both).
pub fn stop_all(drivers: &mut [&mut dyn RobotDriver]) -> Vec<StopFailure> {
    let mut failures = Vec::new();
    for (index, d) in drivers.iter_mut().enumerate() {
        if let Err(error) = d.stop() {
            failures.push(StopFailure {
                index,
                command: "stop",
                error,
            });
        }
        if let Err(error) = d.pump(false) {
            failures.push(StopFailure {
                index,
                command: "pump off",
                error,
            });
        }
    }
    failures
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::Health;
    use crate::sercom::Battery;

    /// Records commands; a dead one fails every command.
    #[derive(Default)]
    struct Recorder {
        dead: bool,
        log: Vec<String>,
    }

    impl Recorder {
        fn record(&mut self, what: &str) -> Result<(), LiveError> {
            self.log.push(what.to_string());
            if self.dead {
                Err(LiveError::Timeout {
                    what: what.into(),
                    timeout_ms: 1,
                })
            } else {
                Ok(())
            }
        }
    }

    impl RobotDriver for Recorder {
        fn set_speeds(&mut self, l: f64, r: f64) -> Result<(), LiveError> {
            self.record(&format!("D {l} {r}"))
        }
        fn pump(&mut self, on: bool) -> Result<(), LiveError> {
            self.record(if on { "pump on" } else { "pump off" })
        }
        fn stop(&mut self) -> Result<(), LiveError> {
            self.record("stop")
        }
        fn version(&mut self) -> Result<String, LiveError> {
            Ok(String::new())
        }
        fn battery(&mut self) -> Result<Battery, LiveError> {
            Ok(Battery {
                raw: 0,
                percent: None,
            })
        }
        fn health(&self) -> Health {
            Health::default()
        }
    }

    #[test]
    fn every_robot_gets_stop_and_pump_off_even_after_a_dead_one() {
        let (mut a, mut dead, mut c) = (
            Recorder::default(),
            Recorder {
                dead: true,
                ..Default::default()
            },
            Recorder::default(),
        );
        let failures = stop_all(&mut [&mut a, &mut dead, &mut c]);
        for r in [&a, &dead, &c] {
            assert_eq!(r.log, ["stop", "pump off"]);
        }
        let failed: Vec<_> = failures.iter().map(|f| (f.index, f.command)).collect();
        assert_eq!(failed, [(1, "stop"), (1, "pump off")]);
    }
}
