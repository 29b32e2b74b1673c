//! The pump command: the paper's extra micro-controller (two air pumps and an odor
//! bottle) has no published protocol, so the rig says which sercom line turns it on
//! and off. Three forms:
//!
//! - `i2c_write` (the default): `W,address,register,value` to a micro-controller on the
//!   e-puck's I²C bus. Default address 160 (8-bit write address, 7-bit 0x50), register
//!   0, value 1 on and 0 off: a placeholder for the lab's own board, documented in
//!   docs/LIVE.md;
//! - `led`: `L,n,1` / `L,n,0`, for a pump switched by an LED line (LED 0-7 of the ring,
//!   8 body, 9 front) through a transistor;
//! - `line`: any two lines and the letter their reply starts with.

use crate::sercom::Command;
use serde::{Deserialize, Serialize};

/// How the pump is switched, as written in the rig's `[pump]` table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "snake_case", deny_unknown_fields)]
pub enum PumpCommand {
    /// An I²C register write.
    I2cWrite {
        /// 8-bit write address.
        address: u8,
        /// Register.
        register: u8,
        /// Byte for on.
        on_value: u8,
        /// Byte for off.
        off_value: u8,
    },
    /// An LED line.
    Led {
        /// LED number 0-9.
        led: u8,
    },
    /// Free lines.
    Line {
        /// The line that turns the pump on.
        on: String,
        /// The line that turns it off.
        off: String,
        /// The first letter of the reply to either.
        reply: char,
    },
}

impl Default for PumpCommand {
    fn default() -> Self {
        PumpCommand::I2cWrite {
            address: 160,
            register: 0,
            on_value: 1,
            off_value: 0,
        }
    }
}

impl PumpCommand {
    /// Problems with this template, each naming its field under `field`.
    pub fn problems(&self, field: &str) -> Vec<String> {
        match self {
            PumpCommand::I2cWrite { .. } => Vec::new(),
            PumpCommand::Led { led } if *led > 9 => {
                vec![format!("{field}.led = {led}: the e-puck has LEDs 0-9")]
            }
            PumpCommand::Led { .. } => Vec::new(),
            PumpCommand::Line { on, off, reply } => [("on", on), ("off", off)]
                .into_iter()
                .filter_map(|(name, line)| {
                    Command::raw(line, *reply)
                        .err()
                        .map(|e| format!("{field}.{name}: {e}"))
                })
                .collect(),
        }
    }

    /// The sercom command for on or off. A `line` template that fails
    /// [`PumpCommand::problems`] yields the error text instead.
    pub fn command(&self, on: bool) -> Result<Command, String> {
        match self {
            PumpCommand::I2cWrite {
                address,
                register,
                on_value,
                off_value,
            } => Ok(Command::I2cWrite {
                address: *address,
                register: *register,
                value: if on { *on_value } else { *off_value },
            }),
            PumpCommand::Led { led } => Ok(Command::Led {
                led: *led,
                state: u8::from(on),
            }),
            PumpCommand::Line {
                on: on_line,
                off,
                reply,
            } => Command::raw(if on { on_line } else { off }, *reply),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(p: &PumpCommand) -> (Vec<u8>, Vec<u8>) {
        (
            p.command(true).unwrap().encode(),
            p.command(false).unwrap().encode(),
        )
    }

    #[test]
    fn default_form_is_an_i2c_write_to_address_160() {
        let p = PumpCommand::default();
        assert_eq!(
            lines(&p),
            (b"W,160,0,1\r".to_vec(), b"W,160,0,0\r".to_vec())
        );
        assert_eq!(p.command(true).unwrap().reply_letter(), 'w');
    }

    #[test]
    fn led_form_switches_one_led() {
        let p: PumpCommand = toml::from_str("form = \"led\"\nled = 9").unwrap();
        assert_eq!(lines(&p), (b"L,9,1\r".to_vec(), b"L,9,0\r".to_vec()));
        let bad = PumpCommand::Led { led: 10 };
        assert_eq!(
            bad.problems("pump"),
            ["pump.led = 10: the e-puck has LEDs 0-9"]
        );
    }

    #[test]
    fn line_form_sends_its_lines_and_checks_them() {
        let p: PumpCommand =
            toml::from_str("form = \"line\"\non = \"T,1\"\noff = \"T,0\"\nreply = \"t\"").unwrap();
        assert_eq!(lines(&p), (b"T,1\r".to_vec(), b"T,0\r".to_vec()));
        assert!(p.problems("pump").is_empty());
        let bad = PumpCommand::Line {
            on: "".into(),
            off: "T,0\n".into(),
            reply: 't',
        };
        let problems = bad.problems("pump");
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert!(problems[0].starts_with("pump.on:") && problems[1].starts_with("pump.off:"));
    }

    #[test]
    fn unknown_forms_and_fields_are_refused() {
        assert!(toml::from_str::<PumpCommand>("form = \"gpio\"").is_err());
        assert!(toml::from_str::<PumpCommand>("form = \"led\"\nled = 1\npin = 2").is_err());
    }
}
