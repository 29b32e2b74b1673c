//! The guard end to end over the real protocols: JSON-lines poses on loopback UDP in,
//! advanced sercom on a pseudo-terminal out, a fake robot at the far end. Each safety
//! trigger must make the robot receive stop and pump off.

use brids_live::driver::{DriverSettings, RobotDriver, WheelCalibration};
use brids_live::guard::Guard;
use brids_live::pose_board::PoseBoard;
use brids_live::pose_json::encode_line;
use brids_live::pose_source::JsonUdpSource;
use brids_live::pump::PumpCommand;
use brids_live::safety::{Event, Limits, State, StopReason, Tracked};
use brids_live::sercom_driver::SercomDriver;
use brids_live::{Calibration, Pose, Quality};
use serialport::TTYPort;
use std::net::UdpSocket;
use std::time::Duration;

mod support;
use support::{FakeRobot, Firmware, next, pty_robot};

const LIMITS: Limits = Limits {
    tracking_stale_s: 0.3,
    link_silent_s: 2.0,
    min_beetle_distance_cm: 8.0,
    platform_margin_cm: 2.0,
    platform_width_cm: 120.0,
    platform_height_cm: 90.0,
};

struct Bench {
    driver: SercomDriver<TTYPort>,
    robot: FakeRobot,
    source: JsonUdpSource,
    tracker: UdpSocket,
    guard: Guard,
}

fn bench() -> Bench {
    let (host, robot) = pty_robot(Firmware::Normal);
    let settings = DriverSettings {
        name: "robot 1".into(),
        reply_timeout: Duration::from_millis(500),
        calibration: WheelCalibration::default(),
        max_speed_steps_s: 800,
        pump: PumpCommand::default(),
    };
    let source =
        JsonUdpSource::bind("127.0.0.1:0".parse().unwrap(), Calibration::IDENTITY, false).unwrap();
    let tracker = UdpSocket::bind("127.0.0.1:0").unwrap();
    tracker.connect(source.local_addr().unwrap()).unwrap();
    // Robot 1 wears marker 1; the beetle wears marker 0.
    let guard = Guard::start(LIMITS, PoseBoard::new(vec![(1, 1)], 0));
    Bench {
        driver: SercomDriver::new(host, settings),
        robot,
        source,
        tracker,
        guard,
    }
}

fn pose(marker_id: u32, x_cm: f64, y_cm: f64) -> String {
    // The tracker's stamp: its capture time (the host judges staleness by it).
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    let p = Pose {
        t_s: now.unwrap().as_secs_f64(),
        marker_id,
        x_cm,
        y_cm,
        heading_rad: 0.0,
        quality: Quality::Good,
    };
    encode_line(&p)
}

impl Bench {
    /// One control period: poses (if any) sent, a speed command while moving is
    /// allowed, then the guard's tick.
    fn period(&mut self, poses: &[String]) -> State {
        if !poses.is_empty() {
            self.tracker.send(poses.join("\n").as_bytes()).unwrap();
        }
        if self.guard.may_move() {
            self.driver.set_speeds(200.0, 200.0).unwrap();
            assert_eq!(next(&self.robot), "D,200,200");
        }
        let tick = self
            .guard
            .tick(
                &mut self.source,
                &mut [&mut self.driver],
                Duration::from_millis(50),
            )
            .unwrap();
        if let Some(failures) = &tick.stop_failures {
            assert!(failures.is_empty(), "{failures:?}");
        }
        tick.state
    }

    /// The robot's next two lines are the stop and the pump off.
    fn assert_stopped(&self) {
        assert_eq!(
            (next(&self.robot), next(&self.robot)),
            ("S".to_string(), "W,160,0,0".to_string())
        );
    }
}

fn reason(state: State) -> StopReason {
    state.stop_reason().expect("stopped")
}

#[test]
fn poses_that_stop_coming_stop_the_robot_and_its_pump() {
    let mut b = bench();
    for _ in 0..3 {
        assert_eq!(
            b.period(&[pose(1, 20.0, 20.0), pose(0, 60.0, 60.0)]),
            State::Running
        );
    }
    // The tracker falls silent: within a few periods the poses are stale.
    let state = (0..100)
        .map(|_| b.period(&[]))
        .find(|s| *s != State::Running)
        .unwrap();
    assert!(
        matches!(
            reason(state),
            StopReason::StaleTracking {
                who: Tracked::Robot(1),
                ..
            }
        ),
        "{state:?}"
    );
    b.assert_stopped();
    // Stopped stays stopped, and no further command goes out.
    assert_eq!(b.period(&[pose(1, 20.0, 20.0), pose(0, 60.0, 60.0)]), state);
    assert!(
        b.robot
            .received
            .recv_timeout(Duration::from_millis(100))
            .is_err()
    );
}

#[test]
fn a_robot_too_close_to_the_beetle_stops_everything() {
    let mut b = bench();
    assert_eq!(
        b.period(&[pose(1, 40.0, 60.0), pose(0, 60.0, 60.0)]),
        State::Running
    );
    // 5 cm from the beetle's centre, under the 8 cm limit.
    let state = b.period(&[pose(1, 55.0, 60.0), pose(0, 60.0, 60.0)]);
    assert_eq!(
        reason(state),
        StopReason::TooCloseToBeetle {
            robot: 1,
            distance_cm: 5.0
        }
    );
    b.assert_stopped();
}

#[test]
fn a_robot_off_the_platform_stops_everything() {
    let mut b = bench();
    let state = b.period(&[pose(1, 125.0, 60.0), pose(0, 60.0, 60.0)]);
    assert!(
        matches!(reason(state), StopReason::OffPlatform { robot: 1, .. }),
        "{state:?}"
    );
    b.assert_stopped();
}

#[test]
fn the_operators_stop_stops_everything_at_once() {
    let mut b = bench();
    assert_eq!(
        b.period(&[pose(1, 20.0, 20.0), pose(0, 60.0, 60.0)]),
        State::Running
    );
    let tick = b.guard.event(Event::OperatorStop, &mut [&mut b.driver]);
    assert_eq!(reason(tick.state), StopReason::Operator);
    assert!(tick.stop_failures.unwrap().is_empty());
    b.assert_stopped();
}
