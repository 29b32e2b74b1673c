//! A [`RobotDriver`] for the e-puck2 over Wi-Fi: the robot is a TCP server (port
//! 1000); every command is one 21-byte packet asking for sensors, and the robot's
//! sensor packet is the acknowledgement. The packet carries the whole actuator state,
//! so the driver keeps it (speeds, LEDs) and changes one part per command.
//!
//! The protocol has no version query ([`RobotDriver::version`] names the protocol
//! instead), and the pump can only be an LED line: LED 0, 2, 4 or 6 (the ring's
//! single-colour LEDs, bits 0-3), 8 (body, bit 4) or 9 (front, bit 5).

use crate::LiveError;
use crate::driver::{DriverSettings, Health, RobotDriver};
use crate::epuck2_wifi::{Answer, CommandPacket, Sensors, answer_len, decode_answer};
use crate::pump::PumpCommand;
use crate::sercom::Battery;
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

const POLL: Duration = Duration::from_millis(10);

/// The LED byte's bit for an LED number, if the Wi-Fi packet can switch it alone.
pub fn led_bit(led: u8) -> Option<u8> {
    match led {
        0 | 2 | 4 | 6 => Some(1 << (led / 2)),
        8 => Some(1 << 4),
        9 => Some(1 << 5),
        _ => None,
    }
}

/// Why a pump template cannot be used over Wi-Fi, if it cannot.
pub fn pump_problem(pump: &PumpCommand) -> Option<String> {
    match pump {
        PumpCommand::Led { led } if led_bit(*led).is_some() => None,
        PumpCommand::Led { led } => Some(format!(
            "LED {led} cannot be switched on its own over Wi-Fi (use 0, 2, 4, 6, 8 or 9)"
        )),
        _ => Some("over Wi-Fi the pump must be the \"led\" form".into()),
    }
}

/// The driver, over any byte stream whose reads time out.
pub struct WifiDriver<S> {
    stream: S,
    settings: DriverSettings,
    packet: CommandPacket,
    health: Health,
    /// The last sensors received.
    pub sensors: Option<Sensors>,
}

impl WifiDriver<TcpStream> {
    /// Connects to the robot's TCP server; reads poll every few ms, a write fails after
    /// the reply timeout.
    pub fn connect(address: SocketAddr, settings: DriverSettings) -> Result<Self, LiveError> {
        let name = format!("{} ({address})", settings.name);
        let stream = TcpStream::connect_timeout(&address, settings.reply_timeout)
            .and_then(|s| s.set_read_timeout(Some(POLL)).map(|()| s))
            // A robot whose receive window stays full (out of range, hung) must not
            // hold a write, and with it the link's thread, past its reply timeout.
            .and_then(|s| {
                s.set_write_timeout(Some(settings.reply_timeout))
                    .map(|()| s)
            })
            .and_then(|s| s.set_nodelay(true).map(|()| s))
            .map_err(|e| LiveError::io(name, e))?;
        Ok(Self::new(stream, settings))
    }
}

impl<S: Read + Write> WifiDriver<S> {
    /// A driver over an open stream; its reads should time out within a few ms.
    pub fn new(stream: S, settings: DriverSettings) -> Self {
        let packet = CommandPacket {
            request_sensors: true,
            ..CommandPacket::default()
        };
        Self {
            stream,
            settings,
            packet,
            health: Health::default(),
            sensors: None,
        }
    }

    /// Sends the current packet and waits for the sensor answer.
    fn exchange(&mut self) -> Result<Sensors, LiveError> {
        let result = self.send_and_read();
        match &result {
            Ok(_) => self.health.ok(Instant::now()),
            Err(_) => self.health.failed(),
        }
        if let Ok(s) = &result {
            self.sensors = Some(s.clone());
        }
        result
    }

    fn send_and_read(&mut self) -> Result<Sensors, LiveError> {
        let name = self.settings.name.clone();
        self.stream
            .write_all(&self.packet.encode())
            .and_then(|()| self.stream.flush())
            .map_err(|e| LiveError::io(name.clone(), e))?;
        let deadline = Instant::now() + self.settings.reply_timeout;
        let mut answer = vec![0u8; 1];
        self.read_exact_by(&mut answer, deadline)?;
        let len = answer_len(answer[0])?;
        answer.resize(len, 0);
        self.read_exact_by(&mut answer[1..], deadline)?;
        match decode_answer(&answer)? {
            Answer::Sensors(s) => Ok(s),
            other => Err(LiveError::Rejected {
                command: "sensor request".into(),
                reply: format!("{other:?}"),
            }),
        }
    }

    /// Sets or clears the pump's LED bit in the next packet (not sent).
    fn set_pump_bit(&mut self, on: bool) -> Result<(), LiveError> {
        let bit = match &self.settings.pump {
            PumpCommand::Led { led } => led_bit(*led),
            _ => None,
        };
        let Some(bit) = bit else {
            return Err(LiveError::Rejected {
                command: format!("pump {}", if on { "on" } else { "off" }),
                reply: pump_problem(&self.settings.pump).unwrap_or_default(),
            });
        };
        if on {
            self.packet.leds |= bit;
        } else {
            self.packet.leds &= !bit;
        }
        Ok(())
    }

    fn read_exact_by(&mut self, buf: &mut [u8], deadline: Instant) -> Result<(), LiveError> {
        let mut got = 0;
        while got < buf.len() {
            match self.stream.read(&mut buf[got..]) {
                Ok(0) => {
                    let e = std::io::Error::new(
                        ErrorKind::UnexpectedEof,
                        "the robot closed the connection",
                    );
                    return Err(LiveError::io(self.settings.name.clone(), e));
                }
                Ok(n) => got += n,
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Err(LiveError::io(self.settings.name.clone(), e)),
            }
            if got < buf.len() && Instant::now() >= deadline {
                return Err(LiveError::Timeout {
                    what: format!(
                        "{}: sensor packet ({got} of {} bytes)",
                        self.settings.name,
                        buf.len()
                    ),
                    timeout_ms: self.settings.reply_timeout.as_millis() as u64,
                });
            }
        }
        Ok(())
    }
}

impl<S: Read + Write> RobotDriver for WifiDriver<S> {
    fn set_speeds(&mut self, left_steps_s: f64, right_steps_s: f64) -> Result<(), LiveError> {
        let (l, r) = self.settings.calibration.apply(
            left_steps_s,
            right_steps_s,
            self.settings.max_speed_steps_s,
        );
        (self.packet.left, self.packet.right) = (l, r);
        self.exchange().map(drop)
    }

    fn pump(&mut self, on: bool) -> Result<(), LiveError> {
        self.set_pump_bit(on)?;
        self.exchange().map(drop)
    }

    fn stop(&mut self) -> Result<(), LiveError> {
        (self.packet.left, self.packet.right) = (0, 0);
        self.exchange().map(drop)
    }

    /// Wheels 0 and the pump's LED bit cleared in one packet: one send, one answer.
    fn halt(&mut self) -> [Result<(), LiveError>; 2] {
        (self.packet.left, self.packet.right) = (0, 0);
        if let Err(e) = self.set_pump_bit(false) {
            return [self.exchange().map(drop), Err(e)];
        }
        match self.exchange() {
            Ok(_) => [Ok(()), Ok(())],
            Err(e) => {
                let again = LiveError::io(
                    self.settings.name.clone(),
                    std::io::Error::other(format!("pump off in the same packet: {e}")),
                );
                [Err(e), Err(again)]
            }
        }
    }

    fn version(&mut self) -> Result<String, LiveError> {
        self.exchange()?;
        Ok("e-puck2 Wi-Fi protocol (no version query)".into())
    }

    fn battery(&mut self) -> Result<Battery, LiveError> {
        let s = self.exchange()?;
        Ok(Battery {
            raw: u32::from(s.battery_raw),
            percent: None,
        })
    }

    fn health(&self) -> Health {
        self.health
    }

    /// Drops whatever bytes are waiting (a late sensor packet), at most a few reads.
    fn drop_input(&mut self) {
        let mut buf = [0u8; 128];
        for _ in 0..64 {
            match self.stream.read(&mut buf) {
                Ok(n) if n > 0 => {}
                _ => break,
            }
        }
    }
}
