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

/// Sends stop and pump off to every robot ([`RobotDriver::halt`]: both leave before
/// any reply is awaited; every robot's halt is begun, [`RobotDriver::begin_halt`],
/// before any is waited for); returns the failures (empty when all robots acknowledged
/// both).
pub fn stop_all(drivers: &mut [&mut dyn RobotDriver]) -> Vec<StopFailure> {
    let mut failures = Vec::new();
    // Robots whose link answers first: a failing link's timeouts (`reply_ms` per
    // command) must not hold up the others' stop.
    let mut order: Vec<usize> = (0..drivers.len()).collect();
    order.sort_by_key(|&k| drivers[k].health().failures_in_a_row > 0);
    for &k in &order {
        drivers[k].begin_halt();
    }
    for index in order {
        let [stop, pump] = drivers[index].halt();
        for (command, result) in [("stop", stop), ("pump off", pump)] {
            if let Err(error) = result {
                failures.push(StopFailure {
                    index,
                    command,
                    error,
                });
            }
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
        /// Its health's failures in a row.
        failing: u32,
        /// Its name, and the log every recorder shares: the order of all commands.
        name: &'static str,
        all: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    }

    impl Recorder {
        fn record(&mut self, what: &str) -> Result<(), LiveError> {
            self.log.push(what.to_string());
            self.all
                .lock()
                .unwrap()
                .push(format!("{} {what}", self.name));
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
            Health {
                failures_in_a_row: self.failing,
                ..Health::default()
            }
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

    #[test]
    fn a_failing_link_is_stopped_after_the_answering_ones() {
        let all = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let rec = |name, failing| Recorder {
            name,
            failing,
            all: all.clone(),
            ..Default::default()
        };
        let (mut a, mut b, mut c) = (rec("a", 2), rec("b", 0), rec("c", 0));
        stop_all(&mut [&mut a, &mut b, &mut c]);
        // a's timeouts come last; b and c keep their order.
        assert_eq!(
            *all.lock().unwrap(),
            [
                "b stop",
                "b pump off",
                "c stop",
                "c pump off",
                "a stop",
                "a pump off"
            ]
        );
    }
}
