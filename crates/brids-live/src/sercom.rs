//! The e-puck "advanced sercom" ASCII protocol (e-puck1 and e-puck2 firmware), as pure
//! functions: commands to bytes, bytes to reply lines, reply lines to values.
//!
//! As implemented by the robot's firmware: a command is one line, an upper-case letter
//! then comma-separated decimal arguments, ended by `\r` (the robot also accepts `\n`
//! and skips empty lines). The robot answers each command with one line starting with
//! the same letter in lower case, ended by `\r\n`: `D,l,r` → `d`, `S` → `s`,
//! `L,n,s` → `l`, `W,a,r,v` → `w`, `b` → `b,RAW` or `b,RAW (P%)`, `V` → `v,TEXT`
//! (some firmware follows with a `HW version: X` line). An unknown command gets
//! `z,Command not found`. Battery is the one command sent in lower case: upper-case
//! `B` sets the body LED.

use crate::LiveError;

const WHAT: &str = "sercom reply";

/// The longest reply line we accept; a robot streaming garbage must not grow memory.
pub const MAX_LINE_BYTES: usize = 256;

/// One advanced-sercom command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// `D,l,r`: wheel speeds in motor steps per second (the firmware's range is ±1000
    /// on e-puck1, ±1200 on e-puck2; the driver clamps to the rig's limit first).
    SetSpeed {
        /// Left wheel, steps/s.
        left: i16,
        /// Right wheel, steps/s.
        right: i16,
    },
    /// `S`: both wheels stop (and the firmware turns the front LED off).
    Stop,
    /// `V`: firmware version text.
    Version,
    /// `b`: battery level.
    Battery,
    /// `L,n,s`: LED `n` (0-7 ring, 8 body, 9 front) off (0), on (1) or toggled (2).
    Led {
        /// LED number.
        led: u8,
        /// 0, 1 or 2.
        state: u8,
    },
    /// `W,a,r,v`: write byte `v` to register `r` of the I²C device at 8-bit address `a`.
    I2cWrite {
        /// The device's 8-bit (write) address.
        address: u8,
        /// The register.
        register: u8,
        /// The byte written.
        value: u8,
    },
    /// Any other line (a pump template's `line` form), already checked by
    /// [`Command::raw`], and the letter its reply starts with.
    Raw {
        /// The line, without terminator.
        line: String,
        /// The reply's first letter.
        reply: char,
    },
}

impl Command {
    /// A raw line: printable ASCII, starting with a letter, at most [`MAX_LINE_BYTES`]
    /// long, with no line ending of its own; `reply` is a lower-case ASCII letter.
    pub fn raw(line: &str, reply: char) -> Result<Command, String> {
        if line.is_empty() || line.len() > MAX_LINE_BYTES {
            return Err(format!(
                "{line:?}: must be 1 to {MAX_LINE_BYTES} characters"
            ));
        }
        if !line.starts_with(|c: char| c.is_ascii_alphabetic()) {
            return Err(format!("{line:?}: must start with a command letter"));
        }
        if !line.bytes().all(|b| b.is_ascii_graphic() || b == b' ') {
            return Err(format!("{line:?}: only printable ASCII, no line endings"));
        }
        if !reply.is_ascii_lowercase() {
            return Err(format!("reply {reply:?}: must be a lower-case letter"));
        }
        Ok(Command::Raw {
            line: line.to_string(),
            reply,
        })
    }

    /// The line sent, with its `\r` terminator.
    pub fn encode(&self) -> Vec<u8> {
        let body = match self {
            Command::SetSpeed { left, right } => format!("D,{left},{right}"),
            Command::Stop => "S".to_string(),
            Command::Version => "V".to_string(),
            Command::Battery => "b".to_string(),
            Command::Led { led, state } => format!("L,{led},{state}"),
            Command::I2cWrite {
                address,
                register,
                value,
            } => format!("W,{address},{register},{value}"),
            Command::Raw { line, .. } => line.clone(),
        };
        let mut bytes = body.into_bytes();
        bytes.push(b'\r');
        bytes
    }

    /// The letter that starts the robot's reply to this command.
    pub fn reply_letter(&self) -> char {
        match self {
            Command::SetSpeed { .. } => 'd',
            Command::Stop => 's',
            Command::Version => 'v',
            Command::Battery => 'b',
            Command::Led { .. } => 'l',
            Command::I2cWrite { .. } => 'w',
            Command::Raw { reply, .. } => *reply,
        }
    }
}

/// The battery reply: the raw ADC value and, on firmware that reports it, a percentage.
/// Old e-puck1 boards send only 1 (battery fine) or 0 (below 3.4 V) as `raw`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Battery {
    /// The value after `b,`.
    pub raw: u32,
    /// The percentage in parentheses, if present.
    pub percent: Option<u8>,
}

/// A reply line, understood.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reply {
    /// A bare acknowledgement (`d`, `s`, `l`, `w`, or any lower-case letter): the letter.
    Ack(char),
    /// `v,TEXT`.
    Version(String),
    /// `b,...`.
    Battery(Battery),
    /// Another lower-case letter with a payload (`a,1,2,3`, `c,7`): kept whole.
    Other(String),
    /// `z,...`: the robot did not know the command.
    Unknown(String),
}

/// Parses one reply line (without its line ending).
pub fn parse_reply(line: &str) -> Result<Reply, LiveError> {
    let mut chars = line.chars();
    let letter = chars
        .next()
        .ok_or_else(|| LiveError::malformed(WHAT, "empty line"))?;
    let rest = chars.as_str();
    let payload = match rest.strip_prefix(',') {
        Some(p) => Some(p),
        None if rest.is_empty() => None,
        None => {
            return Err(LiveError::malformed(
                WHAT,
                format!("{line:?}: expected ',' after the letter"),
            ));
        }
    };
    match (letter, payload) {
        ('z', text) => Ok(Reply::Unknown(text.unwrap_or("").to_string())),
        ('v' | 'b', None) => Err(LiveError::malformed(
            WHAT,
            format!("{line:?}: '{letter}' needs a value after a comma"),
        )),
        (c, None) if c.is_ascii_lowercase() => Ok(Reply::Ack(letter)),
        ('v', Some(text)) => Ok(Reply::Version(text.trim().to_string())),
        ('b', Some(text)) => parse_battery(text).map(Reply::Battery),
        (c, Some(_)) if c.is_ascii_lowercase() => Ok(Reply::Other(line.to_string())),
        _ => Err(LiveError::malformed(
            WHAT,
            format!("unexpected reply {line:?}"),
        )),
    }
}

/// `RAW` or `RAW (P%)`.
fn parse_battery(text: &str) -> Result<Battery, LiveError> {
    let bad = |why: &str| LiveError::malformed(WHAT, format!("battery {text:?}: {why}"));
    let (raw_text, percent_text) = match text.split_once(' ') {
        Some((raw, rest)) => (raw, Some(rest.trim())),
        None => (text, None),
    };
    let raw = raw_text
        .trim()
        .parse::<u32>()
        .map_err(|_| bad("the value is not a whole number"))?;
    let percent = match percent_text {
        None => None,
        Some(p) => {
            let inner = p
                .strip_prefix('(')
                .and_then(|p| p.strip_suffix("%)"))
                .ok_or_else(|| bad("expected '(P%)' after the value"))?;
            let value = inner
                .parse::<u8>()
                .ok()
                .filter(|v| *v <= 100)
                .ok_or_else(|| bad("the percentage is not 0-100"))?;
            Some(value)
        }
    };
    Ok(Battery { raw, percent })
}

/// Splits a byte stream into reply lines. Accepts `\r\n`, `\n` or `\r` endings and
/// drops empty lines; refuses lines longer than [`MAX_LINE_BYTES`] and bytes that are
/// not ASCII text.
#[derive(Debug, Default)]
pub struct LineSplitter {
    pending: Vec<u8>,
}

impl LineSplitter {
    /// An empty splitter.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds bytes; returns the complete lines they finish, in order. On error the
    /// partial line is discarded so the stream can resynchronise at the next ending.
    pub fn push(&mut self, bytes: &[u8]) -> Result<Vec<String>, LiveError> {
        let mut lines = Vec::new();
        for &b in bytes {
            if b == b'\r' || b == b'\n' {
                if !self.pending.is_empty() {
                    lines.push(self.take_line()?);
                }
                continue;
            }
            if self.pending.len() >= MAX_LINE_BYTES {
                self.pending.clear();
                return Err(LiveError::malformed(
                    WHAT,
                    format!("line longer than {MAX_LINE_BYTES} bytes"),
                ));
            }
            self.pending.push(b);
        }
        Ok(lines)
    }

    /// Bytes received after the last line ending (a truncated reply so far).
    pub fn pending(&self) -> &[u8] {
        &self.pending
    }

    fn take_line(&mut self) -> Result<String, LiveError> {
        let bytes = std::mem::take(&mut self.pending);
        if bytes.iter().any(|b| !(b.is_ascii_graphic() || *b == b' ')) {
            return Err(LiveError::malformed(
                WHAT,
                format!("line is not ASCII text: {bytes:02x?}"),
            ));
        }
        // ASCII checked above, so this cannot fail.
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_encode_as_the_firmware_reads_them() {
        let cases: [(Command, &[u8]); 7] = [
            (
                Command::SetSpeed {
                    left: 500,
                    right: -250,
                },
                b"D,500,-250\r",
            ),
            (Command::SetSpeed { left: 0, right: 0 }, b"D,0,0\r"),
            (Command::Stop, b"S\r"),
            (Command::Version, b"V\r"),
            // Lower case: upper-case B is the body LED.
            (Command::Battery, b"b\r"),
            (Command::Led { led: 8, state: 1 }, b"L,8,1\r"),
            (
                Command::I2cWrite {
                    address: 144,
                    register: 0,
                    value: 1,
                },
                b"W,144,0,1\r",
            ),
        ];
        for (command, bytes) in cases {
            assert_eq!(command.encode(), bytes, "{command:?}");
        }
    }

    #[test]
    fn raw_lines_are_checked() {
        let c = Command::raw("W,160,3,1", 'w').unwrap();
        assert_eq!(c.encode(), b"W,160,3,1\r");
        assert_eq!(c.reply_letter(), 'w');
        for (line, reply) in [
            ("", 'w'),
            ("1,2", 'w'),
            ("W,1\r", 'w'),
            ("W,1", 'W'),
            ("Wé", 'w'),
        ] {
            assert!(Command::raw(line, reply).is_err(), "{line:?} {reply:?}");
        }
    }

    #[test]
    fn replies_parse_to_values() {
        assert_eq!(parse_reply("c,7").unwrap(), Reply::Other("c,7".into()));
        assert_eq!(parse_reply("d").unwrap(), Reply::Ack('d'));
        assert_eq!(parse_reply("s").unwrap(), Reply::Ack('s'));
        assert_eq!(
            parse_reply("v,Version 1.2.2 August 2008 GCtronic").unwrap(),
            Reply::Version("Version 1.2.2 August 2008 GCtronic".into())
        );
        assert_eq!(
            parse_reply("b,3802 (87%)").unwrap(),
            Reply::Battery(Battery {
                raw: 3802,
                percent: Some(87)
            })
        );
        assert_eq!(
            parse_reply("b,1").unwrap(),
            Reply::Battery(Battery {
                raw: 1,
                percent: None
            })
        );
        assert_eq!(
            parse_reply("z,Command not found").unwrap(),
            Reply::Unknown("Command not found".into())
        );
    }

    #[test]
    fn malformed_replies_are_errors_naming_the_line() {
        for bad in [
            "",
            "dx",
            "b,",
            "b,abc",
            "b,12 (101%)",
            "b,12 (5",
            "Q",
            "v",
            "HW version: 3",
            "1,2",
        ] {
            let err = parse_reply(bad).unwrap_err().to_string();
            assert!(err.starts_with("sercom reply:"), "{bad:?}: {err}");
        }
        let err = parse_reply("b,12 87%").unwrap_err().to_string();
        assert!(err.contains("(P%)"), "{err}");
    }

    #[test]
    fn splitter_joins_fragments_and_holds_truncated_lines() {
        let mut s = LineSplitter::new();
        assert!(s.push(b"v,Vers").unwrap().is_empty());
        assert_eq!(s.pending(), b"v,Vers");
        let lines = s.push(b"ion 2\r\nHW version: 3\r\nd\r\n\r\nb,1").unwrap();
        assert_eq!(lines, ["v,Version 2", "HW version: 3", "d"]);
        // The truncated battery line waits for its ending.
        assert_eq!(s.pending(), b"b,1");
        assert_eq!(s.push(b"\n").unwrap(), ["b,1"]);
    }

    #[test]
    fn splitter_refuses_binary_and_endless_lines_then_recovers() {
        let mut s = LineSplitter::new();
        let err = s.push(b"d\xff\r\n").unwrap_err().to_string();
        assert!(err.contains("not ASCII"), "{err}");
        assert_eq!(s.push(b"s\r\n").unwrap(), ["s"]);
        let long = vec![b'a'; MAX_LINE_BYTES + 1];
        assert!(s.push(&long).is_err());
        assert_eq!(s.push(b"\r\nd\r\n").unwrap(), ["d"]);
    }
}
