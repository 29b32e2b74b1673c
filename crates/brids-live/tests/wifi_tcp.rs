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
