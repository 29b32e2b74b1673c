//! The e-puck2 Wi-Fi protocol (the robot is a TCP server on port 1000), as pure
//! functions: the 21-byte command packet and the sensor packet that answers it.
//!
//! Command packet, as the e-puck2 firmware reads it:
//!
//! | byte  | meaning |
//! |-------|---------|
//! | 0     | `0x80`, the packet id "set actuators" |
//! | 1     | requests: bit 0 camera image, bit 1 sensors |
//! | 2     | settings: bit 0 calibrate proximity, bit 1 obstacle avoidance, bit 2 set motor steps instead of speeds |
//! | 3-4   | left speed, steps/s, little-endian `i16` |
//! | 5-6   | right speed, steps/s, little-endian `i16` |
//! | 7     | LEDs: bits 0-3 LED1/3/5/7, bit 4 body, bit 5 front |
//! | 8-19  | LED2, LED4, LED6, LED8 as red, green, blue (0-100) |
//! | 20    | sound id (0 none) |
//!
//! The robot answers with a one-byte header (`0x01` image, `0x02` sensors, `0x03`
//! nothing) and, for sensors, a 104-byte body; the fields we use are decoded below.

use crate::LiveError;

const WHAT: &str = "e-puck2 sensor packet";

/// Length of a command packet.
pub const COMMAND_LEN: usize = 21;
/// Length of a sensor packet's body (after the header byte).
pub const SENSORS_LEN: usize = 104;
/// Header byte of a sensor packet.
pub const HEADER_SENSORS: u8 = 0x02;
/// Header byte of an image packet.
pub const HEADER_IMAGE: u8 = 0x01;
/// Header byte of an empty answer.
pub const HEADER_EMPTY: u8 = 0x03;

/// What the host asks of the robot in one command packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CommandPacket {
    /// Left wheel, steps/s.
    pub left: i16,
    /// Right wheel, steps/s.
    pub right: i16,
    /// Ask for a sensor packet in return.
    pub request_sensors: bool,
    /// LED byte (byte 7), used by the pump template's LED form.
    pub leds: u8,
}

impl CommandPacket {
    /// The 21 bytes sent.
    pub fn encode(&self) -> [u8; COMMAND_LEN] {
        let mut p = [0u8; COMMAND_LEN];
        p[0] = 0x80;
        p[1] = if self.request_sensors { 0b10 } else { 0 };
        p[3..5].copy_from_slice(&self.left.to_le_bytes());
        p[5..7].copy_from_slice(&self.right.to_le_bytes());
        p[7] = self.leds;
        p
    }
}

/// The sensor fields brids uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensors {
    /// Accelerometer, raw x, y, z.
    pub accel: [i16; 3],
    /// Gyroscope, raw x, y, z.
    pub gyro: [i16; 3],
    /// The eight proximity sensors, raw.
    pub proximity: [u16; 8],
    /// Time-of-flight distance, mm.
    pub tof_mm: u16,
    /// Motor step counters, left and right.
    pub motor_steps: [i16; 2],
    /// Battery, raw ADC.
    pub battery_raw: u16,
    /// Selector position 0-15.
    pub selector: u8,
}

/// One answer from the robot.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// Sensors.
    Sensors(Sensors),
    /// A camera image started (its body is not read here).
    Image,
    /// Nothing requested.
    Empty,
}

/// How many bytes an answer with this header byte occupies, header included, or an
/// error for an unknown header (images are not requested by brids).
pub fn answer_len(header: u8) -> Result<usize, LiveError> {
    match header {
        HEADER_SENSORS => Ok(1 + SENSORS_LEN),
        HEADER_EMPTY => Ok(1),
        HEADER_IMAGE => Err(LiveError::malformed(
            WHAT,
            "image packet received but never requested",
        )),
        other => Err(LiveError::malformed(
            WHAT,
            format!("unknown header byte 0x{other:02x}"),
        )),
    }
}

/// Decodes one whole answer (header byte and body).
pub fn decode_answer(bytes: &[u8]) -> Result<Answer, LiveError> {
    let (&header, body) = bytes
        .split_first()
        .ok_or_else(|| LiveError::malformed(WHAT, "empty answer"))?;
    let expected = answer_len(header)?;
    if bytes.len() != expected {
        return Err(LiveError::malformed(
            WHAT,
            format!(
                "header 0x{header:02x} needs {expected} bytes, got {}",
                bytes.len()
            ),
        ));
    }
    match header {
        HEADER_SENSORS => Ok(Answer::Sensors(decode_sensors(body))),
        _ => Ok(Answer::Empty),
    }
}

/// The body is known to be `SENSORS_LEN` long.
fn decode_sensors(b: &[u8]) -> Sensors {
    let i16_at = |i: usize| i16::from_le_bytes([b[i], b[i + 1]]);
    let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
    Sensors {
        accel: [i16_at(0), i16_at(2), i16_at(4)],
        gyro: [i16_at(18), i16_at(20), i16_at(22)],
        proximity: std::array::from_fn(|k| u16_at(37 + 2 * k)),
        tof_mm: u16_at(69),
        motor_steps: [i16_at(79), i16_at(81)],
        battery_raw: u16_at(83),
        selector: b[89] & 0x0f,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_packet_has_speeds_little_endian() {
        let p = CommandPacket {
            left: 300,
            right: -2,
            request_sensors: true,
            leds: 0b1_0000,
        };
        // 300 = 0x012C → 2C 01; -2 = 0xFFFE → FE FF.
        let mut expected = [0u8; 21];
        expected[..8].copy_from_slice(&[0x80, 0x02, 0x00, 0x2C, 0x01, 0xFE, 0xFF, 0x10]);
        assert_eq!(p.encode(), expected);
        assert_eq!(
            CommandPacket::default().encode()[..7],
            [0x80, 0, 0, 0, 0, 0, 0]
        );
    }

    fn sensor_bytes() -> Vec<u8> {
        let mut b = vec![0u8; 1 + SENSORS_LEN];
        b[0] = HEADER_SENSORS;
        let body = &mut b[1..];
        body[0..2].copy_from_slice(&[0x10, 0x00]); // accel x = 16
        body[4..6].copy_from_slice(&[0xFF, 0xFF]); // accel z = -1
        body[22..24].copy_from_slice(&[0x00, 0x80]); // gyro z = -32768
        body[37..39].copy_from_slice(&[0xE8, 0x03]); // prox 0 = 1000
        body[51..53].copy_from_slice(&[0x01, 0x00]); // prox 7 = 1
        body[69..71].copy_from_slice(&[0x64, 0x00]); // tof = 100 mm
        body[81..83].copy_from_slice(&[0x9C, 0xFF]); // right steps = -100
        body[83..85].copy_from_slice(&[0x00, 0x0F]); // battery = 3840
        body[89] = 0xF7; // selector: low nibble 7
        b
    }

    #[test]
    fn sensor_packet_decodes_the_fields_at_their_offsets() {
        let Answer::Sensors(s) = decode_answer(&sensor_bytes()).unwrap() else {
            panic!("not sensors")
        };
        assert_eq!(s.accel, [16, 0, -1]);
        assert_eq!(s.gyro, [0, 0, -32768]);
        assert_eq!(s.proximity, [1000, 0, 0, 0, 0, 0, 0, 1]);
        assert_eq!(s.tof_mm, 100);
        assert_eq!(s.motor_steps, [0, -100]);
        assert_eq!(s.battery_raw, 3840);
        assert_eq!(s.selector, 7);
        assert_eq!(decode_answer(&[HEADER_EMPTY]).unwrap(), Answer::Empty);
    }

    #[test]
    fn truncated_and_unknown_packets_are_errors() {
        let full = sensor_bytes();
        for cut in [0, 1, 50, SENSORS_LEN] {
            let err = decode_answer(&full[..cut]).unwrap_err().to_string();
            assert!(err.starts_with("e-puck2 sensor packet:"), "{cut}: {err}");
        }
        let err = decode_answer(&[0x02; 106]).unwrap_err().to_string();
        assert!(err.contains("needs 105 bytes, got 106"), "{err}");
        assert!(
            decode_answer(&[0x07])
                .unwrap_err()
                .to_string()
                .contains("0x07")
        );
        assert!(
            decode_answer(&[HEADER_IMAGE])
                .unwrap_err()
                .to_string()
                .contains("never requested")
        );
    }
}
