//! A [`RobotDriver`] speaking advanced sercom over a serial port (Bluetooth RFCOMM
//! `/dev/rfcomm*` or USB), one command at a time: write the line, then read until the
//! reply that starts with the command's letter or the deadline.

use crate::LiveError;
use crate::driver::{DriverSettings, Health, RobotDriver};
use crate::sercom::{Battery, Command, LineSplitter, Reply, parse_reply};
use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// How long one `read` may block before the deadline is checked again.
const POLL: Duration = Duration::from_millis(10);

/// At most this many reads of pending input are dropped by a resync (a robot that
/// never stops talking cannot hold it up).
const DRAIN_READS: usize = 64;

/// The driver, over any byte link whose reads time out (a serial port, a pty).
pub struct SercomDriver<L> {
    link: L,
    settings: DriverSettings,
    splitter: LineSplitter,
    /// Complete lines read but not yet looked at (a read can bring several).
    queue: VecDeque<String>,
    health: Health,
    /// Lines received that answered nothing we asked (kept count of, for the log).
    pub stray_lines: u64,
}

impl SercomDriver<Box<dyn serialport::SerialPort>> {
    /// Opens a serial port (8N1, no flow control) at `baud`.
    pub fn open(port: &str, baud: u32, settings: DriverSettings) -> Result<Self, LiveError> {
        let link = serialport::new(port, baud)
            .timeout(POLL)
            .open()
            .map_err(|e| LiveError::Serial {
                port: port.to_string(),
                message: e.to_string(),
            })?;
        Ok(Self::new(link, settings))
    }
}

impl<L: Read + Write> SercomDriver<L> {
    /// A driver over an open link; its reads should time out within a few ms.
    pub fn new(link: L, settings: DriverSettings) -> Self {
        Self {
            link,
            settings,
            splitter: LineSplitter::new(),
            queue: VecDeque::new(),
            health: Health::default(),
            stray_lines: 0,
        }
    }

    /// Sends one command and waits for its reply; records the outcome in the health.
    pub fn send(&mut self, command: &Command) -> Result<Reply, LiveError> {
        let result = self.exchange(command);
        match &result {
            Ok(_) => self.health.ok(Instant::now()),
            Err(_) => self.health.failed(),
        }
        result
    }

    fn exchange(&mut self, command: &Command) -> Result<Reply, LiveError> {
        self.write(&command.encode())?;
        let deadline = Instant::now() + self.settings.reply_timeout;
        self.await_reply(command, deadline)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), LiveError> {
        let name = &self.settings.name;
        self.link
            .write_all(bytes)
            .and_then(|()| self.link.flush())
            .map_err(|e| LiveError::io(name.clone(), e))
    }

    /// Reads until `command`'s reply or `deadline`, skipping stray lines.
    fn await_reply(&mut self, command: &Command, deadline: Instant) -> Result<Reply, LiveError> {
        let name = self.settings.name.clone();
        let letter = command.reply_letter();
        let bytes = command.encode();
        let sent = String::from_utf8_lossy(&bytes[..bytes.len() - 1]).into_owned();
        loop {
            if self.queue.is_empty() {
                let lines = self.read_lines(deadline)?;
                self.queue.extend(lines);
            }
            while let Some(line) = self.queue.pop_front() {
                match parse_reply(&line) {
                    Ok(Reply::Unknown(_)) => {
                        return Err(LiveError::Rejected {
                            command: sent,
                            reply: line,
                        });
                    }
                    Ok(reply) if line.starts_with(letter) => return Ok(reply),
                    // An answer to an earlier, timed-out command, or a second line
                    // of a version reply: skip it.
                    _ => self.stray_lines += 1,
                }
            }
            if Instant::now() >= deadline {
                return Err(LiveError::Timeout {
                    what: format!("{name}: reply to {sent:?}"),
                    timeout_ms: self.settings.reply_timeout.as_millis() as u64,
                });
            }
        }
    }

    /// Whatever complete lines arrive in one read (possibly none).
    fn read_lines(&mut self, deadline: Instant) -> Result<Vec<String>, LiveError> {
        let mut buf = [0u8; 128];
        match self.link.read(&mut buf) {
            Ok(0) if Instant::now() >= deadline => Ok(Vec::new()),
            Ok(0) => {
                // A closed pty or socket reads 0 at once: do not spin.
                std::thread::sleep(POLL);
                Ok(Vec::new())
            }
            Ok(n) => match self.splitter.push(&buf[..n]) {
                Ok(lines) => Ok(lines),
                Err(_) => {
                    self.stray_lines += 1;
                    Ok(Vec::new())
                }
            },
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                Ok(Vec::new())
            }
            Err(e) => Err(LiveError::io(self.settings.name.clone(), e)),
        }
    }
}

impl<L: Read + Write> RobotDriver for SercomDriver<L> {
    fn set_speeds(&mut self, left_steps_s: f64, right_steps_s: f64) -> Result<(), LiveError> {
        let (left, right) = self.settings.calibration.apply(
            left_steps_s,
            right_steps_s,
            self.settings.max_speed_steps_s,
        );
        self.send(&Command::SetSpeed { left, right }).map(drop)
    }

    fn pump(&mut self, on: bool) -> Result<(), LiveError> {
        let command = self.pump_command(on)?;
        self.send(&command).map(drop)
    }

    fn stop(&mut self) -> Result<(), LiveError> {
        self.send(&Command::Stop).map(drop)
    }

    /// `S` and the pump-off line in one write, then both replies within one
    /// `reply_ms`: a silent robot gets its pump off at once, not a timeout later.
    fn halt(&mut self) -> [Result<(), LiveError>; 2] {
        let pump = match self.pump_command(false) {
            Ok(c) => c,
            Err(e) => return [self.stop(), Err(e)],
        };
        let mut burst = Command::Stop.encode();
        burst.extend_from_slice(&pump.encode());
        if let Err(e) = self.write(&burst) {
            self.health.failed();
            let again = LiveError::io(
                self.settings.name.clone(),
                std::io::Error::other(e.to_string()),
            );
            return [Err(e), Err(again)];
        }
        let deadline = Instant::now() + self.settings.reply_timeout;
        let results = [Command::Stop, pump].map(|c| self.await_reply(&c, deadline).map(drop));
        match results.iter().all(Result::is_ok) {
            true => self.health.ok(Instant::now()),
            false => self.health.failed(),
        }
        results
    }

    fn version(&mut self) -> Result<String, LiveError> {
        match self.send(&Command::Version)? {
            Reply::Version(text) => Ok(text),
            other => Err(unexpected("V", other)),
        }
    }

    fn battery(&mut self) -> Result<Battery, LiveError> {
        match self.send(&Command::Battery)? {
            Reply::Battery(b) => Ok(b),
            other => Err(unexpected("b", other)),
        }
    }

    fn health(&self) -> Health {
        self.health
    }

    /// Drops partial lines, queued lines and whatever arrives within a few polls.
    fn drop_input(&mut self) {
        self.splitter = LineSplitter::new();
        self.queue.clear();
        let mut buf = [0u8; 128];
        for _ in 0..DRAIN_READS {
            match self.link.read(&mut buf) {
                Ok(n) if n > 0 => {}
                _ => break,
            }
        }
    }
}

impl<L> SercomDriver<L> {
    /// The rig's pump line for on or off.
    fn pump_command(&self, on: bool) -> Result<Command, LiveError> {
        self.settings
            .pump
            .command(on)
            .map_err(|e| LiveError::Rejected {
                command: format!("pump {}", if on { "on" } else { "off" }),
                reply: e,
            })
    }
}

fn unexpected(command: &str, reply: Reply) -> LiveError {
    LiveError::Rejected {
        command: command.to_string(),
        reply: format!("{reply:?}"),
    }
}
