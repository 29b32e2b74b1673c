//! The sercom driver against a fake e-puck on the other end of a pseudo-terminal pair.

use brids_live::LiveError;
use brids_live::driver::{DriverSettings, RobotDriver, WheelCalibration};
use brids_live::pump::PumpCommand;
use brids_live::sercom::Battery;
use brids_live::sercom_driver::SercomDriver;
use serialport::TTYPort;
use std::time::Duration;

mod support;
use support::{FakeRobot, Firmware, next, pty_robot};

fn settings(pump: PumpCommand) -> DriverSettings {
    DriverSettings {
        name: "robot 1".into(),
        reply_timeout: Duration::from_millis(500),
        calibration: WheelCalibration {
            left_gain: 1.0,
            right_gain: 0.5,
        },
        max_speed_steps_s: 1000,
        pump,
    }
}

fn rig(firmware: Firmware, pump: PumpCommand) -> (SercomDriver<TTYPort>, FakeRobot) {
    let (host, robot) = pty_robot(firmware);
    (SercomDriver::new(host, settings(pump)), robot)
}

#[test]
fn speeds_are_calibrated_clamped_and_acknowledged() {
    let (mut driver, robot) = rig(Firmware::Normal, PumpCommand::default());
    // left 2000 → clamped to 1000; right -300 * 0.5 = -150.
    driver.set_speeds(2000.0, -300.0).unwrap();
    assert_eq!(next(&robot), "D,1000,-150");
    driver.stop().unwrap();
    assert_eq!(next(&robot), "S");
    let h = driver.health();
    assert_eq!((h.commands, h.acknowledged, h.failures_in_a_row), (2, 2, 0));
    assert!(h.last_reply.is_some());
}

#[test]
fn version_and_battery_replies_are_read_and_the_second_version_line_skipped() {
    let (mut driver, robot) = rig(Firmware::Normal, PumpCommand::default());
    assert_eq!(
        driver.version().unwrap(),
        "Version 1.2.2 August 2008 GCtronic"
    );
    assert_eq!(
        driver.battery().unwrap(),
        Battery {
            raw: 3802,
            percent: Some(87)
        }
    );
    assert_eq!(
        (next(&robot), next(&robot)),
        ("V".to_string(), "b".to_string())
    );
    // The "HW version: 3" line arrived before the battery reply and was skipped.
    assert_eq!(driver.stray_lines, 1);
    assert_eq!(
        driver.resync().unwrap(),
        "Version 1.2.2 August 2008 GCtronic"
    );
}

#[test]
fn pump_default_form_writes_the_i2c_register() {
    let (mut driver, robot) = rig(Firmware::Normal, PumpCommand::default());
    driver.pump(true).unwrap();
    driver.pump(false).unwrap();
    assert_eq!(
        (next(&robot), next(&robot)),
        ("W,160,0,1".into(), "W,160,0,0".into())
    );
}

#[test]
fn pump_led_form_switches_the_led() {
    let (mut driver, robot) = rig(Firmware::Normal, PumpCommand::Led { led: 8 });
    driver.pump(true).unwrap();
    assert_eq!(next(&robot), "L,8,1");
}

#[test]
fn pump_line_form_sends_the_configured_line() {
    let pump = PumpCommand::Line {
        on: "T,1".into(),
        off: "T,0".into(),
        reply: 't',
    };
    let (mut driver, robot) = rig(Firmware::Normal, pump);
    driver.pump(false).unwrap();
    assert_eq!(next(&robot), "T,0");
}

#[test]
fn a_silent_robot_times_out_and_counts_as_failing() {
    let (mut driver, robot) = rig(Firmware::Silent, PumpCommand::default());
    let err = driver.stop().unwrap_err();
    assert!(
        matches!(
            err,
            LiveError::Timeout {
                timeout_ms: 500,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("robot 1: reply to \"S\""), "{err}");
    assert_eq!(next(&robot), "S");
    assert_eq!(driver.health().failures_in_a_row, 1);
    assert_eq!(driver.health().acknowledged, 0);
}

#[test]
fn halt_sends_stop_and_pump_off_before_waiting_even_to_a_silent_robot() {
    let (mut driver, robot) = rig(Firmware::Normal, PumpCommand::default());
    let [stop, pump] = driver.halt();
    assert!(stop.is_ok() && pump.is_ok(), "{stop:?} {pump:?}");
    assert_eq!(
        (next(&robot), next(&robot)),
        ("S".into(), "W,160,0,0".into())
    );
    assert_eq!(driver.health().failures_in_a_row, 0);
    // A robot that answers nothing gets both lines at once: the pump-off line is not
    // held back by the stop's 500 ms reply timeout.
    let (mut driver, robot) = rig(Firmware::Silent, PumpCommand::default());
    let started = std::time::Instant::now();
    let [stop, pump] = driver.halt();
    assert!(matches!(stop, Err(LiveError::Timeout { .. })), "{stop:?}");
    assert!(matches!(pump, Err(LiveError::Timeout { .. })), "{pump:?}");
    assert_eq!(next(&robot), "S");
    assert_eq!(next(&robot), "W,160,0,0");
    // Both replies were awaited within one timeout, not one each (500 ms + 500 ms).
    assert!(
        started.elapsed() < Duration::from_millis(900),
        "{:?}",
        started.elapsed()
    );
    assert_eq!(driver.health().failures_in_a_row, 1);
}

#[test]
fn an_unknown_command_reply_is_a_rejection() {
    let (mut driver, _robot) = rig(Firmware::Confused, PumpCommand::default());
    let err = driver.set_speeds(1.0, 1.0).unwrap_err();
    assert!(matches!(err, LiveError::Rejected { .. }), "{err}");
    assert!(err.to_string().contains("z,Command not found"), "{err}");
}

#[test]
fn opening_a_missing_port_names_it() {
    let err = SercomDriver::open(
        "/dev/brids-no-such-port",
        115_200,
        settings(PumpCommand::default()),
    )
    .err()
    .expect("no such port");
    assert!(
        err.to_string()
            .starts_with("serial port /dev/brids-no-such-port:"),
        "{err}"
    );
}

/// A link that opens a new pseudo-terminal pair, with a new fake robot, each time;
/// the robots are kept in `robots` (the test drops one to cut its link).
fn reopening(
    robots: std::sync::Arc<std::sync::Mutex<Vec<Option<FakeRobot>>>>,
) -> brids_live::reconnect::Opener {
    Box::new(move || {
        let (host, robot) = pty_robot(Firmware::Normal);
        robots.lock().unwrap().push(Some(robot));
        let driver = SercomDriver::new(host, settings(PumpCommand::default()));
        Ok(Box::new(driver) as Box<dyn RobotDriver + Send>)
    })
}

#[test]
fn a_dropped_link_is_reopened_and_resynchronised_before_any_motion_command() {
    use brids_live::reconnect::Reconnecting;
    let robots = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut driver = Reconnecting::open("robot 1", reopening(robots.clone())).unwrap();
    driver.set_speeds(100.0, 100.0).unwrap();
    let first = robots.lock().unwrap()[0].take().unwrap();
    // A link just opened is resynchronised as a reopened one is (stop, version, pump
    // off), then the command: right gain 0.5, 100 · 0.5 = 50.
    let lines: Vec<String> = (0..4).map(|_| next(&first)).collect();
    assert_eq!(lines, ["S", "V", "W,160,0,0", "D,100,50"]);
    // The robot goes away: its end of the link closes.
    drop(first);
    assert!(driver.set_speeds(100.0, 100.0).is_err());
    assert!(driver.health().failures_in_a_row > 0);
    assert_eq!(
        driver.reconnect().unwrap(),
        "Version 1.2.2 August 2008 GCtronic"
    );
    driver.set_speeds(-100.0, 200.0).unwrap();
    let second = robots.lock().unwrap()[1].take().unwrap();
    // The new link's first bytes are the resync (stop, version, the default i2c
    // pump's off line), and only then the motion command.
    let lines: Vec<String> = (0..4).map(|_| next(&second)).collect();
    assert_eq!(lines, ["S", "V", "W,160,0,0", "D,-100,100"]);
    assert_eq!(driver.health().failures_in_a_row, 0);
}

#[test]
fn a_failed_reopen_leaves_the_link_closed_until_one_succeeds() {
    use brids_live::reconnect::{Opener, Reconnecting};
    let tries = std::sync::Arc::new(std::sync::Mutex::new(0u32));
    let robots = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let (count, mut inner) = (tries.clone(), reopening(robots.clone()));
    // Opens, then fails once (the port is not back yet), then opens again.
    let opener: Opener = Box::new(move || {
        let mut n = count.lock().unwrap();
        *n += 1;
        if *n == 2 {
            return Err(LiveError::Serial {
                port: "/dev/rfcomm0".into(),
                message: "No such file or directory".into(),
            });
        }
        inner()
    });
    let mut driver = Reconnecting::open("robot 1", opener).unwrap();
    let err = driver.reconnect().unwrap_err().to_string();
    assert!(err.starts_with("serial port /dev/rfcomm0"), "{err}");
    assert!(!driver.is_open());
    let err = driver.stop().unwrap_err().to_string();
    assert!(err.starts_with("robot 1: the link is closed"), "{err}");
    assert!(driver.health().failures_in_a_row > 0);
    driver.reconnect().unwrap();
    assert!(driver.is_open());
    let second = robots.lock().unwrap()[1].take().unwrap();
    assert_eq!(next(&second), "S");
    assert_eq!(*tries.lock().unwrap(), 3);
}

/// An opener that fails its first `failures` calls (the port not there yet), then opens.
fn late_port(failures: u32) -> brids_live::reconnect::Opener {
    let robots = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let (mut calls, mut inner) = (0, reopening(robots));
    Box::new(move || {
        calls += 1;
        if calls <= failures {
            return Err(LiveError::Serial {
                port: "/dev/rfcomm0".into(),
                message: format!("not there yet (call {calls})"),
            });
        }
        inner()
    })
}

#[test]
fn a_first_open_is_retried_and_every_failed_attempt_told() {
    use brids_live::reconnect::Reconnecting;
    // Two refusals, then the port opens: the third of three attempts succeeds.
    let mut told = Vec::new();
    let mut driver = Reconnecting::open_with_retries("robot 1", late_port(2), 3, |attempt, e| {
        told.push(format!("{attempt}: {e}"))
    })
    .unwrap();
    assert!(driver.is_open());
    driver.stop().unwrap();
    assert_eq!(
        told,
        [
            "1: serial port /dev/rfcomm0: not there yet (call 1)",
            "2: serial port /dev/rfcomm0: not there yet (call 2)"
        ]
    );
    // With only two attempts it gives up, naming them, the last refusal as the source.
    let err = Reconnecting::open_with_retries("robot 1", late_port(2), 2, |_, _| {})
        .err()
        .unwrap();
    assert_eq!(
        err.to_string(),
        "robot 1: its link could not be opened in 2 attempts"
    );
    let source = std::error::Error::source(&err).unwrap().to_string();
    assert_eq!(source, "serial port /dev/rfcomm0: not there yet (call 2)");
}
