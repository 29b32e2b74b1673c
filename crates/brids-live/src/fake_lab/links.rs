//! The fake lab's wires: a pseudo-terminal per sercom robot and a loopback TCP server
//! per e-puck2, each polled without blocking by the fake lab's loop. (The tracker's
//! way to the host is [`crate::pose_publish::PublishLink`], as `brids track`'s.)

use super::lab::Lab;
use crate::LiveError;
use crate::epuck2_wifi::COMMAND_LEN;
use crate::sercom::LineSplitter;
use serialport::{SerialPort, TTYPort};
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::Duration;

/// How long a write to the host may block before the link gives up on it.
const WRITE_TIMEOUT: Duration = Duration::from_millis(200);

/// A sercom robot on a pseudo-terminal: the host opens `path`.
pub struct PtyRobot {
    /// The robot's index in the rig.
    pub robot: usize,
    /// The terminal the host opens (the pair's far end).
    pub path: String,
    master: TTYPort,
    /// Kept open so the terminal outlives a host that closes and reopens it.
    _slave: TTYPort,
    splitter: LineSplitter,
}

impl PtyRobot {
    /// A new pseudo-terminal pair for robot `robot`.
    pub fn open(robot: usize) -> Result<Self, LiveError> {
        let fail = |e: serialport::Error| LiveError::Serial {
            port: "a new pseudo-terminal".into(),
            message: e.to_string(),
        };
        let (mut master, slave) = TTYPort::pair().map_err(fail)?;
        master.set_timeout(Duration::ZERO).map_err(fail)?;
        let path = slave.name().ok_or_else(|| LiveError::Serial {
            port: "a new pseudo-terminal".into(),
            message: "the terminal has no path".into(),
        })?;
        Ok(Self {
            robot,
            path,
            master,
            _slave: slave,
            splitter: LineSplitter::new(),
        })
    }

    /// Answers every complete line received; returns how many.
    pub fn serve(&mut self, lab: &mut Lab) -> usize {
        let mut buf = [0u8; 512];
        let mut lines = Vec::new();
        loop {
            match self.master.read(&mut buf) {
                Ok(0) => break,
                // A line the splitter refuses (binary, over-long) is dropped, as the
                // firmware's parser would skip it.
                Ok(n) => lines.extend(self.splitter.push(&buf[..n]).unwrap_or_default()),
                Err(_) => break,
            }
        }
        let mut out = Vec::new();
        for line in &lines {
            out.extend_from_slice(lab.sercom_line(self.robot, line).as_bytes());
        }
        if !out.is_empty() {
            let _ = self.master.set_timeout(WRITE_TIMEOUT);
            // A host that is not reading loses the answer, as over a radio link.
            let _ = self.master.write_all(&out);
            let _ = self.master.set_timeout(Duration::ZERO);
        }
        lines.len()
    }
}

/// An e-puck2's TCP server on loopback (one host connection at a time; a new one
/// replaces the old, as the firmware does).
pub struct WifiRobot {
    /// The robot's index in the rig.
    pub robot: usize,
    /// Where the host connects.
    pub addr: SocketAddr,
    listener: TcpListener,
    conn: Option<(TcpStream, Vec<u8>)>,
}

impl WifiRobot {
    /// Listens on a free loopback port for robot `robot`.
    pub fn open(robot: usize) -> Result<Self, LiveError> {
        let name = || format!("robot {robot}'s e-puck2 server");
        let listener = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.set_nonblocking(true).map(|()| l))
            .map_err(|e| LiveError::io(name(), e))?;
        let addr = listener
            .local_addr()
            .map_err(|e| LiveError::io(name(), e))?;
        Ok(Self {
            robot,
            addr,
            listener,
            conn: None,
        })
    }

    /// Accepts a connection and answers every whole packet received; returns how many.
    pub fn serve(&mut self, lab: &mut Lab) -> usize {
        if let Ok((s, _)) = self.listener.accept()
            && s.set_nonblocking(true).is_ok()
        {
            self.conn = Some((s, Vec::new()));
        }
        let Some((stream, pending)) = self.conn.as_mut() else {
            return 0;
        };
        let mut buf = [0u8; 1024];
        let mut alive = loop {
            match stream.read(&mut buf) {
                Ok(0) => break false,
                Ok(n) => pending.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => break e.kind() == ErrorKind::WouldBlock,
            }
        };
        let mut served = 0;
        while alive && pending.len() >= COMMAND_LEN {
            let packet: Vec<u8> = pending.drain(..COMMAND_LEN).collect();
            match lab.wifi_packet(self.robot, &packet) {
                Ok(answer) => {
                    served += 1;
                    alive = stream.set_nonblocking(false).is_ok()
                        && stream.set_write_timeout(Some(WRITE_TIMEOUT)).is_ok()
                        && stream.write_all(&answer).is_ok()
                        && stream.set_nonblocking(true).is_ok();
                }
                Err(_) => alive = false,
            }
        }
        if !alive {
            self.conn = None;
        }
        served
    }
}
