//! JSON-lines poses over TCP: the host listens (loopback unless the rig allows
//! otherwise) and a tracker connects and streams one [`crate::pose_json`] object per
//! line. Several trackers may connect; a dropped connection is simply forgotten. A bad
//! line is counted and skipped like a bad datagram.

use crate::capture_clock::{CaptureClock, Stamps};
use crate::pose_source::{PoseSource, Received, SourceStats, check_loopback};
use crate::{Calibration, LiveError, pose_json};
use std::io::{ErrorKind, Read};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

/// A connection's unfinished line may not grow past this; the connection is dropped.
const MAX_PENDING_BYTES: usize = 65_536;

/// One accepted connection and the bytes of its unfinished line (shared with the
/// table's control server, `table.rs`).
pub(crate) struct Connection {
    pub(crate) stream: TcpStream,
    pub(crate) pending: Vec<u8>,
}

/// Accepts every connection waiting on a non-blocking `listener`, each made
/// non-blocking and pushed onto `connections`; `name` names the listener in errors.
pub(crate) fn accept_waiting(
    listener: &TcpListener,
    name: &str,
    connections: &mut Vec<Connection>,
) -> Result<(), LiveError> {
    loop {
        match listener.accept() {
            Ok((stream, _)) => {
                stream
                    .set_nonblocking(true)
                    .map_err(|e| LiveError::io(name.to_string(), e))?;
                connections.push(Connection {
                    stream,
                    pending: Vec::new(),
                });
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(LiveError::io(name.to_string(), e)),
        }
    }
}

/// The listening source.
pub struct JsonTcpSource {
    listener: TcpListener,
    name: String,
    calibration: Calibration,
    connections: Vec<Connection>,
    /// One clock for every connection: trackers connecting together must stamp by one
    /// clock (docs/LIVE.md, "Pose freshness").
    clock: CaptureClock,
    stats: SourceStats,
}

impl JsonTcpSource {
    /// Listens on `addr`; a non-loopback address needs `allow_remote`.
    pub fn bind(
        addr: SocketAddr,
        calibration: Calibration,
        allow_remote: bool,
    ) -> Result<Self, LiveError> {
        let name = format!("TCP {addr}");
        check_loopback(addr, allow_remote, &name)?;
        let listener = TcpListener::bind(addr)
            .and_then(|l| l.set_nonblocking(true).map(|()| l))
            .map_err(|e| LiveError::io(name.clone(), e))?;
        Ok(Self {
            listener,
            name,
            calibration,
            connections: Vec::new(),
            clock: CaptureClock::new(1.0),
            stats: SourceStats::default(),
        })
    }

    /// What the tracker's `t` counts (the rig's `tracker.stamps`); its own clock runs
    /// `rate` seconds per wall second (the rig's `time_scale`). Default: its own clock
    /// at 1.
    pub fn with_clock(mut self, rate: f64, stamps: Stamps) -> Self {
        self.clock = CaptureClock::with_stamps(rate, stamps);
        self
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> Result<SocketAddr, LiveError> {
        self.listener
            .local_addr()
            .map_err(|e| LiveError::io(self.name.clone(), e))
    }

    fn accept(&mut self) -> Result<(), LiveError> {
        accept_waiting(&self.listener, &self.name, &mut self.connections)
    }

    /// Reads what every connection has; returns complete lines, dropping closed or
    /// misbehaving connections.
    fn read_lines(&mut self) -> Vec<String> {
        let mut lines = Vec::new();
        let mut buf = [0u8; 4096];
        let stats = &mut self.stats;
        self.connections.retain_mut(|c| loop {
            match c.stream.read(&mut buf) {
                Ok(0) => return false,
                Ok(n) => c.pending.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return true,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(_) => return false,
            }
            while let Some(end) = c.pending.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = c.pending.drain(..=end).collect();
                lines.push(String::from_utf8_lossy(&line).trim().to_string());
            }
            if c.pending.len() > MAX_PENDING_BYTES {
                stats.malformed += 1;
                stats.last_error = Some(format!("pose JSON: a line longer than {MAX_PENDING_BYTES} bytes; connection dropped"));
                return false;
            }
        });
        lines
    }
}

impl PoseSource for JsonTcpSource {
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError> {
        let deadline = Instant::now() + wait;
        loop {
            self.accept()?;
            let arrived = Instant::now();
            let mut out = Vec::new();
            for line in self.read_lines().into_iter().filter(|l| !l.is_empty()) {
                match pose_json::decode_line(&line) {
                    Ok(pose) => {
                        self.stats.datagrams += 1;
                        let captured = self.clock.captured(pose.t_s, arrived);
                        self.stats.clock_offset_s = self.clock.offset_s();
                        out.push(Received {
                            pose: self.calibration.apply_to(pose),
                            arrived,
                            captured,
                        });
                    }
                    Err(e) => {
                        self.stats.malformed += 1;
                        self.stats.last_error = Some(e.to_string());
                    }
                }
            }
            let now = Instant::now();
            if !out.is_empty() || now >= deadline {
                return Ok(out);
            }
            std::thread::sleep((deadline - now).min(Duration::from_millis(5)));
        }
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Quality;
    use std::io::Write;

    fn collect(source: &mut JsonTcpSource, n: usize) -> Vec<Received> {
        let mut got = Vec::new();
        for _ in 0..50 {
            got.extend(source.poll(Duration::from_millis(100)).unwrap());
            if got.len() >= n {
                break;
            }
        }
        got
    }

    #[test]
    fn lines_split_across_writes_and_bad_lines_are_counted() {
        let mut source =
            JsonTcpSource::bind("127.0.0.1:0".parse().unwrap(), Calibration::IDENTITY, false)
                .unwrap();
        let mut tracker = TcpStream::connect(source.local_addr().unwrap()).unwrap();
        tracker
            .write_all(b"{\"t\":1,\"id\":4,\"x_cm\":10,\"y_cm\"")
            .unwrap();
        tracker.flush().unwrap();
        assert!(source.poll(Duration::from_millis(20)).unwrap().is_empty());
        tracker
            .write_all(b":20,\"heading_rad\":0,\"quality\":\"good\"}\nnot json\n{\"t\":2,\"id\":0,\"x_cm\":1,\"y_cm\":2,\"heading_rad\":0,\"quality\":\"lost\"}\n")
            .unwrap();
        let got = collect(&mut source, 2);
        let ids: Vec<_> = got
            .iter()
            .map(|r| (r.pose.marker_id, r.pose.y_cm, r.pose.quality))
            .collect();
        assert_eq!(ids, [(4, 20.0, Quality::Good), (0, 2.0, Quality::Lost)]);
        assert_eq!(source.stats().malformed, 1);
    }

    #[test]
    fn a_closed_connection_is_forgotten_and_a_new_one_accepted() {
        let mut source =
            JsonTcpSource::bind("127.0.0.1:0".parse().unwrap(), Calibration::IDENTITY, false)
                .unwrap();
        let addr = source.local_addr().unwrap();
        let line =
            b"{\"t\":1,\"id\":4,\"x_cm\":10,\"y_cm\":20,\"heading_rad\":0,\"quality\":\"good\"}\n";
        {
            let mut first = TcpStream::connect(addr).unwrap();
            first.write_all(line).unwrap();
        }
        assert_eq!(collect(&mut source, 1).len(), 1);
        let mut second = TcpStream::connect(addr).unwrap();
        second.write_all(line).unwrap();
        assert_eq!(collect(&mut source, 1).len(), 1);
        let any: SocketAddr = "0.0.0.0:0".parse().unwrap();
        assert!(JsonTcpSource::bind(any, Calibration::IDENTITY, false).is_err());
    }
}
