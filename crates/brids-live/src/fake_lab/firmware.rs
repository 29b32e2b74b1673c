//! The robot's side of the protocols, as pure functions: what a fake e-puck makes of a
//! sercom line or an e-puck2 command packet, and what it answers (the host's side is
//! [`crate::sercom`] and [`crate::epuck2_wifi`]).

use crate::LiveError;
use crate::epuck2_wifi::{COMMAND_LEN, CommandPacket, HEADER_EMPTY, HEADER_SENSORS, SENSORS_LEN};
use crate::pump::PumpCommand;
use crate::wifi_driver::led_bit;

/// The version line a fake e-puck answers `V` with (after `v,`).
pub const VERSION: &str = "Version 1.2.2 August 2008 GCtronic (brids fake lab)";
/// The battery a fake e-puck reports: raw ADC and percent.
pub const BATTERY: (u16, u8) = (3802, 87);

/// What one sercom line asks the robot to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// `D,l,r`: wheel speeds, motor steps/s.
    Speeds {
        /// Left wheel, steps/s.
        left: i16,
        /// Right wheel, steps/s.
        right: i16,
    },
    /// `S`: both wheels stop.
    Stop,
    /// The rig's pump line for on (`true`) or off.
    Pump(bool),
    /// Nothing that moves the world (a query, an LED, an unknown line).
    Nothing,
}

/// A fake e-puck's advanced-sercom firmware, knowing the rig's pump lines.
#[derive(Debug, Clone)]
pub struct SercomFirmware {
    pump_on: String,
    pump_off: String,
    pump_reply: char,
}

fn line_of(bytes: Vec<u8>) -> String {
    String::from_utf8_lossy(&bytes).trim_end().to_string()
}

impl SercomFirmware {
    /// The firmware for a rig whose pump is switched by `pump` (a template that fails
    /// validation is an error naming it).
    pub fn new(pump: &PumpCommand) -> Result<Self, LiveError> {
        let bad = |e: String| LiveError::malformed("pump template", e);
        let on = pump.command(true).map_err(bad)?;
        let off = pump.command(false).map_err(bad)?;
        Ok(Self {
            pump_reply: on.reply_letter(),
            pump_on: line_of(on.encode()),
            pump_off: line_of(off.encode()),
        })
    }

    /// What the line (without its line ending) asks, and the reply (with `\r\n`).
    pub fn answer(&self, line: &str) -> (Action, String) {
        let line = line.trim();
        if line == self.pump_on || line == self.pump_off {
            let on = line == self.pump_on;
            return (Action::Pump(on), format!("{}\r\n", self.pump_reply));
        }
        let unknown = (Action::Nothing, "z,Command not found\r\n".to_string());
        let mut parts = line.split(',');
        let letter = parts.next().unwrap_or("");
        let args: Vec<&str> = parts.collect();
        match (letter, args.as_slice()) {
            ("D", [l, r]) => match (l.trim().parse::<i16>(), r.trim().parse::<i16>()) {
                (Ok(left), Ok(right)) => (Action::Speeds { left, right }, "d\r\n".into()),
                _ => unknown,
            },
            ("S", []) => (Action::Stop, "s\r\n".into()),
            ("V", []) => (Action::Nothing, format!("v,{VERSION}\r\nHW version: 3\r\n")),
            ("b", []) => (
                Action::Nothing,
                format!("b,{} ({}%)\r\n", BATTERY.0, BATTERY.1),
            ),
            ("L", [_, _]) => (Action::Nothing, "l\r\n".into()),
            ("W", [_, _, _]) => (Action::Nothing, "w\r\n".into()),
            _ => unknown,
        }
    }
}

/// Reads a 21-byte e-puck2 command packet (byte 0 must be `0x80`).
pub fn decode_command_packet(p: &[u8]) -> Result<CommandPacket, LiveError> {
    const WHAT: &str = "e-puck2 command packet";
    if p.len() != COMMAND_LEN {
        return Err(LiveError::malformed(
            WHAT,
            format!("{} bytes, not {COMMAND_LEN}", p.len()),
        ));
    }
    if p[0] != 0x80 {
        return Err(LiveError::malformed(
            WHAT,
            format!("packet id 0x{:02x}, not 0x80", p[0]),
        ));
    }
    Ok(CommandPacket {
        left: i16::from_le_bytes([p[3], p[4]]),
        right: i16::from_le_bytes([p[5], p[6]]),
        request_sensors: p[1] & 0b10 != 0,
        leds: p[7],
    })
}

/// Whether the LED byte of a packet has the rig's pump LED on (an LED-form pump; any
/// other form never switches over Wi-Fi).
pub fn wifi_pump_on(pump: &PumpCommand, leds: u8) -> bool {
    match pump {
        PumpCommand::Led { led } => led_bit(*led).is_some_and(|bit| leds & bit != 0),
        _ => false,
    }
}

/// The answer to a packet: a sensor packet (motor step counters, battery, selector 0;
/// everything else 0) when asked for, else the empty answer.
pub fn encode_answer(request_sensors: bool, motor_steps: [i16; 2], battery_raw: u16) -> Vec<u8> {
    if !request_sensors {
        return vec![HEADER_EMPTY];
    }
    let mut b = vec![0u8; 1 + SENSORS_LEN];
    b[0] = HEADER_SENSORS;
    let body = &mut b[1..];
    body[79..81].copy_from_slice(&motor_steps[0].to_le_bytes());
    body[81..83].copy_from_slice(&motor_steps[1].to_le_bytes());
    body[83..85].copy_from_slice(&battery_raw.to_le_bytes());
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::epuck2_wifi::{Answer, decode_answer};
    use crate::sercom::{Battery, Reply, parse_reply};

    #[test]
    fn sercom_lines_are_understood_and_answered() {
        let f = SercomFirmware::new(&PumpCommand::default()).unwrap();
        assert_eq!(
            f.answer("D,500,-250"),
            (
                Action::Speeds {
                    left: 500,
                    right: -250
                },
                "d\r\n".into()
            )
        );
        assert_eq!(f.answer("S\r"), (Action::Stop, "s\r\n".into()));
        // The default pump is the I²C write W,160,0,1 / W,160,0,0.
        assert_eq!(f.answer("W,160,0,1"), (Action::Pump(true), "w\r\n".into()));
        assert_eq!(f.answer("W,160,0,0"), (Action::Pump(false), "w\r\n".into()));
        assert_eq!(f.answer("W,161,0,1"), (Action::Nothing, "w\r\n".into()));
        for bad in ["D,500", "D,x,1", "D,40000,0", "Q", "", "S,1"] {
            assert_eq!(f.answer(bad).1, "z,Command not found\r\n", "{bad:?}");
        }
        // The host's own reply parser reads the answers.
        let (_, b) = f.answer("b");
        assert_eq!(
            parse_reply(b.trim_end()).unwrap(),
            Reply::Battery(Battery {
                raw: 3802,
                percent: Some(87)
            })
        );
        let (_, v) = f.answer("V");
        assert!(v.starts_with("v,Version 1.2.2") && v.ends_with("HW version: 3\r\n"));
    }

    #[test]
    fn led_and_line_pumps_are_recognised() {
        let led = SercomFirmware::new(&PumpCommand::Led { led: 8 }).unwrap();
        assert_eq!(led.answer("L,8,1"), (Action::Pump(true), "l\r\n".into()));
        assert_eq!(led.answer("L,7,1"), (Action::Nothing, "l\r\n".into()));
        let line = PumpCommand::Line {
            on: "T,1".into(),
            off: "T,0".into(),
            reply: 't',
        };
        let f = SercomFirmware::new(&line).unwrap();
        assert_eq!(f.answer("T,0"), (Action::Pump(false), "t\r\n".into()));
        let bad = PumpCommand::Line {
            on: "".into(),
            off: "T,0".into(),
            reply: 't',
        };
        assert!(SercomFirmware::new(&bad).is_err());
    }

    #[test]
    fn wifi_packets_round_trip_with_the_hosts_codec() {
        let p = CommandPacket {
            left: 300,
            right: -2,
            request_sensors: true,
            leds: 0b1_0000,
        };
        assert_eq!(decode_command_packet(&p.encode()).unwrap(), p);
        // LED 8 (body) is bit 4.
        assert!(wifi_pump_on(&PumpCommand::Led { led: 8 }, 0b1_0000));
        assert!(!wifi_pump_on(&PumpCommand::Led { led: 0 }, 0b1_0000));
        assert!(!wifi_pump_on(&PumpCommand::default(), 0xff));
        let mut wrong = p.encode();
        wrong[0] = 0x81;
        assert!(
            decode_command_packet(&wrong)
                .unwrap_err()
                .to_string()
                .contains("0x81")
        );
        assert!(
            decode_command_packet(&wrong[..20])
                .unwrap_err()
                .to_string()
                .contains("20 bytes")
        );
        let Answer::Sensors(s) = decode_answer(&encode_answer(true, [5, -7], 3840)).unwrap() else {
            panic!("not sensors")
        };
        assert_eq!((s.motor_steps, s.battery_raw), ([5, -7], 3840));
        assert_eq!(
            decode_answer(&encode_answer(false, [0, 0], 0)).unwrap(),
            Answer::Empty
        );
    }
}
