//! The e-puck2 Wi-Fi driver against a fake robot TCP server on loopback.

use brids_live::LiveError;
use brids_live::driver::{DriverSettings, RobotDriver, WheelCalibration};
use brids_live::epuck2_wifi::{COMMAND_LEN, HEADER_SENSORS, SENSORS_LEN};
use brids_live::pump::PumpCommand;
use brids_live::wifi_driver::WifiDriver;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

#[derive(Clone, Copy)]
enum Firmware {
    Normal,
    /// Sends half a sensor packet and then nothing.
    Truncated,
}

/// A robot that answers each 21-byte packet with a sensor packet (battery 3840).
fn spawn_robot(firmware: Firmware) -> (std::net::SocketAddr, Receiver<[u8; COMMAND_LEN]>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        let mut answer = [0u8; 1 + SENSORS_LEN];
        answer[0] = HEADER_SENSORS;
        answer[1 + 83..1 + 85].copy_from_slice(&3840u16.to_le_bytes());
        let mut packet = [0u8; COMMAND_LEN];
        while s.read_exact(&mut packet).is_ok() {
            let _ = tx.send(packet);
            let part = match firmware {
                Firmware::Normal => &answer[..],
                Firmware::Truncated => &answer[..40],
            };
            if s.write_all(part).is_err() {
                break;
            }
        }
    });
    (addr, rx)
}

fn settings(pump: PumpCommand) -> DriverSettings {
    DriverSettings {
        name: "robot 1".into(),
        reply_timeout: Duration::from_millis(300),
        calibration: WheelCalibration {
            left_gain: 2.0,
            right_gain: 1.0,
        },
        max_speed_steps_s: 1000,
        pump,
    }
}

fn next(rx: &Receiver<[u8; COMMAND_LEN]>) -> [u8; COMMAND_LEN] {
    rx.recv_timeout(Duration::from_secs(5)).unwrap()
}

#[test]
fn speeds_pump_and_stop_travel_in_the_packet() {
    let (addr, rx) = spawn_robot(Firmware::Normal);
    let mut d = WifiDriver::connect(addr, settings(PumpCommand::Led { led: 8 })).unwrap();
    // left 300 * 2 = 600 = 0x0258 → 58 02; right -1 → FF FF.
    d.set_speeds(300.0, -1.0).unwrap();
    let p = next(&rx);
    assert_eq!(p[..7], [0x80, 0x02, 0x00, 0x58, 0x02, 0xFF, 0xFF]);
    d.pump(true).unwrap();
    let p = next(&rx);
    assert_eq!((p[3], p[7]), (0x58, 0x10), "speeds kept, body LED bit 4 on");
    d.stop().unwrap();
    let p = next(&rx);
    assert_eq!(p[3..8], [0, 0, 0, 0, 0x10], "stopped, pump still on");
    d.pump(false).unwrap();
    assert_eq!(next(&rx)[7], 0);
    assert_eq!(d.battery().unwrap().raw, 3840);
    assert_eq!(d.health().acknowledged, 5);
}

#[test]
fn halt_stops_the_wheels_and_the_pump_in_one_packet() {
    let (addr, rx) = spawn_robot(Firmware::Normal);
    let mut d = WifiDriver::connect(addr, settings(PumpCommand::Led { led: 8 })).unwrap();
    d.set_speeds(300.0, -1.0).unwrap();
    d.pump(true).unwrap();
    let _ = (next(&rx), next(&rx));
    let [stop, pump] = d.halt();
    assert!(stop.is_ok() && pump.is_ok(), "{stop:?} {pump:?}");
    // One packet: both wheels 0 (bytes 3..7) and the body LED bit cleared (byte 7).
    assert_eq!(next(&rx)[3..8], [0, 0, 0, 0, 0]);
    assert!(
        rx.recv_timeout(Duration::from_millis(200)).is_err(),
        "one packet only"
    );
    assert_eq!(d.health().acknowledged, 3);
}

#[test]
fn a_truncated_sensor_packet_times_out_naming_the_bytes() {
    let (addr, _rx) = spawn_robot(Firmware::Truncated);
    let mut d = WifiDriver::connect(addr, settings(PumpCommand::Led { led: 8 })).unwrap();
    let err = d.stop().unwrap_err();
    assert!(
        matches!(
            err,
            LiveError::Timeout {
                timeout_ms: 300,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("39 of 104 bytes"), "{err}");
    assert_eq!(d.health().failures_in_a_row, 1);
}

#[test]
fn a_pump_that_wifi_cannot_switch_is_refused() {
    let (addr, _rx) = spawn_robot(Firmware::Normal);
    let mut d = WifiDriver::connect(addr, settings(PumpCommand::default())).unwrap();
    let err = d.pump(true).unwrap_err().to_string();
    assert!(
        err.contains("over Wi-Fi the pump must be the") && err.contains("led"),
        "{err}"
    );
}

#[test]
fn connecting_to_nothing_is_an_error_naming_the_address() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    drop(listener);
    let err = WifiDriver::connect(addr, settings(PumpCommand::Led { led: 8 }))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains(&addr.to_string()), "{err}");
}

#[test]
fn a_robot_that_drops_the_connection_is_reconnected_and_first_sent_a_stop() {
    use brids_live::reconnect::Reconnecting;
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = channel();
    // Connection 1 answers four packets (the first open's resync, one command), then
    // closes; connection 2 answers all.
    let server = std::thread::spawn(move || {
        let mut answer = [0u8; 1 + SENSORS_LEN];
        answer[0] = HEADER_SENSORS;
        for connection in 0..2 {
            let (mut s, _) = listener.accept().unwrap();
            let mut packet = [0u8; COMMAND_LEN];
            let mut answered = 0;
            while s.read_exact(&mut packet).is_ok() {
                let _ = tx.send((connection, packet));
                answered += 1;
                if s.write_all(&answer).is_err() || (connection == 0 && answered == 4) {
                    break;
                }
            }
        }
    });
    let opener: brids_live::reconnect::Opener = Box::new(move || {
        let d = WifiDriver::connect(addr, settings(PumpCommand::Led { led: 8 }))?;
        Ok(Box::new(d) as Box<dyn RobotDriver + Send>)
    });
    let mut driver = Reconnecting::open("robot 1", opener).unwrap();
    driver.pump(true).unwrap();
    let first: Vec<(u32, u8)> = (0..4)
        .map(|_| rx.recv_timeout(Duration::from_secs(5)).unwrap())
        .map(|(c, p)| (c, p[7]))
        .collect();
    // The first open's resync (pump LED off in each), then the pump on: LED 8 is bit 4
    // of byte 7, 0x10.
    assert_eq!(first, [(0, 0), (0, 0), (0, 0), (0, 0x10)]);
    // The robot has closed the connection: the next command fails.
    assert!(driver.set_speeds(100.0, 100.0).is_err());
    driver.reconnect().unwrap();
    driver.set_speeds(100.0, 100.0).unwrap();
    let on_new: Vec<[u8; COMMAND_LEN]> = (0..4)
        .map(|_| rx.recv_timeout(Duration::from_secs(5)).unwrap())
        .map(|(c, p)| {
            assert_eq!(c, 1);
            p
        })
        .collect();
    let speeds = |p: &[u8; COMMAND_LEN]| {
        (
            i16::from_le_bytes([p[3], p[4]]),
            i16::from_le_bytes([p[5], p[6]]),
        )
    };
    // Resync: stop (speeds 0, pump LED off), the sensor packet that stands for the
    // version, pump off; then the speeds (left gain 2: 200, 100).
    assert_eq!(
        on_new.iter().map(|p| (speeds(p), p[7])).collect::<Vec<_>>(),
        [((0, 0), 0), ((0, 0), 0), ((0, 0), 0), ((200, 100), 0)]
    );
    drop(driver);
    server.join().unwrap();
}
