//! Tracker sources behind one trait: [`PoseSource`] delivers timestamped poses of
//! markers in arena centimetres. Two sources listen on UDP: TUIO 1.1 and JSON lines.
//! A datagram that does not decode is counted and skipped, never fatal: one bad frame
//! must not stop an experiment (the safety rules stop the robots if poses go stale).
//!
//! Every pose carries its capture time on the host's clock ([`Received::captured`]):
//! from the tracker's own stamp where the protocol has one (JSON lines' `t`, through a
//! [`CaptureClock`]), else the arrival of the frame that first carried it (TUIO 1.1 has
//! only a frame number: the arrival of a new `fseq` stands in, docs/LIVE.md, "Pose
//! freshness").

use crate::capture_clock::{CaptureClock, Stamps};
use crate::{Calibration, LiveError, Pose, Quality, pose_json, tuio};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// A pose, when the host received it and when it was captured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// The pose, calibrated.
    pub pose: Pose,
    /// Arrival at the host (when the source read it).
    pub arrived: Instant,
    /// Its capture, on the host's clock, never after `arrived`: the tracker's stamp
    /// mapped by a [`CaptureClock`], a camera frame's capture, or (TUIO, a source with
    /// no stamp) the arrival of the frame that first carried it. The pose board judges
    /// staleness, and whether a pose is from before a placement, by this.
    pub captured: Instant,
}

impl Received {
    /// A pose whose capture time is its arrival (a source with no stamp of its own).
    pub fn at_arrival(pose: Pose, arrived: Instant) -> Self {
        Self {
            pose,
            arrived,
            captured: arrived,
        }
    }
}

/// Counts of what a source threw away.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SourceStats {
    /// Datagrams decoded.
    pub datagrams: u64,
    /// Datagrams that did not decode.
    pub malformed: u64,
    /// TUIO frames dropped as older than one already used.
    pub out_of_order: u64,
    /// The last decoding error, for the console and the log.
    pub last_error: Option<String>,
    /// The tracker's clock against the host's, host s minus tracker s (sources with
    /// stamps; measured from the source's opening, see [`CaptureClock`]).
    pub clock_offset_s: Option<f64>,
}

/// Where poses come from.
pub trait PoseSource {
    /// Poses received since the last call, waiting up to `wait` for the first one.
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError>;
    /// What was dropped so far.
    fn stats(&self) -> &SourceStats;
    /// A new beetle has been placed: a source that keeps state about the beetle (a
    /// camera tracker's heading and head/tail memory) forgets it. Default: nothing kept.
    fn new_beetle(&mut self) {}
}

/// Refuses a non-loopback listening address unless the rig allows it.
pub(crate) fn check_loopback(
    addr: SocketAddr,
    allow_remote: bool,
    name: &str,
) -> Result<(), LiveError> {
    if addr.ip().is_loopback() || allow_remote {
        return Ok(());
    }
    Err(LiveError::io(
        name,
        std::io::Error::new(
            ErrorKind::PermissionDenied,
            "not a loopback address; set tracker.allow_remote = true in the rig to listen on it",
        ),
    ))
}

/// A UDP socket that only listens on loopback unless told otherwise.
struct Listener {
    socket: UdpSocket,
    name: String,
}

impl Listener {
    fn bind(addr: SocketAddr, allow_remote: bool) -> Result<Self, LiveError> {
        let name = format!("UDP {addr}");
        check_loopback(addr, allow_remote, &name)?;
        let socket = UdpSocket::bind(addr).map_err(|e| LiveError::io(name.clone(), e))?;
        Ok(Self { socket, name })
    }

    /// Every datagram waiting, after waiting up to `wait` for the first.
    fn drain(&mut self, wait: Duration) -> Result<Vec<(Vec<u8>, Instant)>, LiveError> {
        let io = |e| LiveError::io(self.name.clone(), e);
        let mut out = Vec::new();
        let mut buf = vec![0u8; 65_536];
        if wait.is_zero() {
            self.socket.set_nonblocking(true).map_err(io)?;
        } else {
            self.socket.set_nonblocking(false).map_err(io)?;
            self.socket.set_read_timeout(Some(wait)).map_err(io)?;
        }
        loop {
            match self.socket.recv(&mut buf) {
                Ok(n) => out.push((buf[..n].to_vec(), Instant::now())),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    break;
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(io(e)),
            }
            // After the first datagram, take only what is already there.
            self.socket.set_nonblocking(true).map_err(io)?;
        }
        Ok(out)
    }

    fn local_addr(&self) -> Result<SocketAddr, LiveError> {
        self.socket
            .local_addr()
            .map_err(|e| LiveError::io(self.name.clone(), e))
    }
}

/// TUIO 1.1 `/tuio/2Dobj` over UDP (reacTIVision's default port is 3333). Positions
/// are normalized; the calibration turns them into centimetres. TUIO carries no time
/// stamp, so `t_s` is seconds since the source was opened and the capture time is the
/// arrival of the frame's `fseq` (a redundant frame, `fseq` −1, repeats the last new
/// frame and keeps its capture time).
pub struct TuioUdpSource {
    listener: Listener,
    calibration: Calibration,
    opened: Instant,
    last_fseq: Option<i32>,
    /// When the last new frame arrived: the capture time of redundant frames.
    last_new: Option<Instant>,
    stats: SourceStats,
}

impl TuioUdpSource {
    /// Listens on `addr`; a non-loopback address needs `allow_remote`.
    pub fn bind(
        addr: SocketAddr,
        calibration: Calibration,
        allow_remote: bool,
    ) -> Result<Self, LiveError> {
        Ok(Self {
            listener: Listener::bind(addr, allow_remote)?,
            calibration,
            opened: Instant::now(),
            last_fseq: None,
            last_new: None,
            stats: SourceStats::default(),
        })
    }

    /// The address actually bound (port 0 picks a free one).
    pub fn local_addr(&self) -> Result<SocketAddr, LiveError> {
        self.listener.local_addr()
    }

    /// A frame older than the last one used (UDP reorders) is dropped; a jump back by
    /// more than 100 frames is a tracker restart and is accepted; -1 marks a redundant
    /// frame in TUIO and is always accepted.
    fn fresh(&mut self, fseq: Option<i32>) -> bool {
        match (fseq, self.last_fseq) {
            (Some(f), Some(last)) if f != -1 && f <= last && last - f < 100 => false,
            (Some(f), _) if f != -1 => {
                self.last_fseq = Some(f);
                true
            }
            _ => true,
        }
    }
}

impl PoseSource for TuioUdpSource {
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError> {
        let mut out = Vec::new();
        for (bytes, arrived) in self.listener.drain(wait)? {
            let frame = match tuio::decode_datagram(&bytes) {
                Ok(f) => f,
                Err(e) => {
                    self.stats.malformed += 1;
                    self.stats.last_error = Some(e.to_string());
                    continue;
                }
            };
            self.stats.datagrams += 1;
            if !self.fresh(frame.fseq) {
                self.stats.out_of_order += 1;
                continue;
            }
            let captured = match frame.fseq {
                Some(-1) => self.last_new.unwrap_or(arrived),
                _ => *self.last_new.insert(arrived),
            };
            let t_s = captured.duration_since(self.opened).as_secs_f64();
            for o in frame.objects.iter().filter(|o| o.class_id >= 0) {
                let (x_cm, y_cm, heading_rad) =
                    self.calibration
                        .apply(f64::from(o.x), f64::from(o.y), f64::from(o.angle_rad));
                let pose = Pose {
                    t_s,
                    marker_id: o.class_id as u32,
                    x_cm,
                    y_cm,
                    heading_rad,
                    quality: Quality::Good,
                };
                out.push(Received {
                    pose,
                    arrived,
                    captured,
                });
            }
        }
        Ok(out)
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }
}

/// JSON-lines poses over UDP (schema in [`pose_json`]); the calibration applies on
/// top of the tracker's centimetres (identity when the tracker is calibrated itself).
pub struct JsonUdpSource {
    listener: Listener,
    calibration: Calibration,
    clock: CaptureClock,
    stats: SourceStats,
}

impl JsonUdpSource {
    /// Listens on `addr`; a non-loopback address needs `allow_remote`.
    pub fn bind(
        addr: SocketAddr,
        calibration: Calibration,
        allow_remote: bool,
    ) -> Result<Self, LiveError> {
        Ok(Self {
            listener: Listener::bind(addr, allow_remote)?,
            calibration,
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
        self.listener.local_addr()
    }
}

impl PoseSource for JsonUdpSource {
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError> {
        let mut out = Vec::new();
        for (bytes, arrived) in self.listener.drain(wait)? {
            let decoded = std::str::from_utf8(&bytes)
                .map_err(|e| LiveError::Malformed {
                    what: "pose JSON",
                    message: e.to_string(),
                })
                .and_then(pose_json::decode_lines);
            match decoded {
                Ok(poses) => {
                    self.stats.datagrams += 1;
                    for pose in poses {
                        let captured = self.clock.captured(pose.t_s, arrived);
                        out.push(Received {
                            pose: self.calibration.apply_to(pose),
                            arrived,
                            captured,
                        });
                    }
                    self.stats.clock_offset_s = self.clock.offset_s();
                }
                Err(e) => {
                    self.stats.malformed += 1;
                    self.stats.last_error = Some(e.to_string());
                }
            }
        }
        Ok(out)
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tuio::tests::{SET_MESSAGE, frame_bytes};

    const WAIT: Duration = Duration::from_secs(5);

    fn loopback() -> SocketAddr {
        "127.0.0.1:0".parse().unwrap()
    }

    fn sender() -> UdpSocket {
        UdpSocket::bind(loopback()).unwrap()
    }

    /// Polls until `n` poses came (datagrams may arrive in separate polls).
    fn collect(source: &mut dyn PoseSource, n: usize) -> Vec<Received> {
        let mut got = Vec::new();
        for _ in 0..20 {
            got.extend(source.poll(WAIT).unwrap());
            if got.len() >= n {
                break;
            }
        }
        got
    }

    #[test]
    fn tuio_over_udp_gives_calibrated_poses_and_skips_bad_datagrams() {
        let calibration = Calibration {
            scale_x: 200.0,
            scale_y: 100.0,
            offset_x_cm: 0.0,
            offset_y_cm: 0.0,
            flip_y: true,
            homography: None,
            distortion: None,
        };
        let mut source = TuioUdpSource::bind(loopback(), calibration, false).unwrap();
        let to = source.local_addr().unwrap();
        let tx = sender();
        tx.send_to(b"garbage", to).unwrap();
        tx.send_to(SET_MESSAGE, to).unwrap();
        let got = collect(&mut source, 1);
        assert_eq!(got.len(), 1);
        let p = got[0].pose;
        // x 0.5 * 200 = 100; y (1 - 0.25) * 100 = 75; angle 1.0 flipped to -1.0.
        assert_eq!(
            (p.marker_id, p.x_cm, p.y_cm, p.heading_rad),
            (3, 100.0, 75.0, -1.0)
        );
        assert_eq!(p.quality, Quality::Good);
        assert_eq!(source.stats().malformed, 1);
        assert!(
            source
                .stats()
                .last_error
                .as_deref()
                .unwrap()
                .starts_with("TUIO:")
        );
    }

    #[test]
    fn tuio_frames_older_than_the_last_are_dropped() {
        let mut source = TuioUdpSource::bind(loopback(), Calibration::IDENTITY, false).unwrap();
        let to = source.local_addr().unwrap();
        let tx = sender();
        tx.send_to(&frame_bytes(&[(1, 7, 0.1, 0.1, 0.0)], 10), to)
            .unwrap();
        assert_eq!(collect(&mut source, 1).len(), 1);
        // Frame 9 after frame 10: reordered, dropped. Frame 11: used.
        tx.send_to(&frame_bytes(&[(1, 7, 0.2, 0.1, 0.0)], 9), to)
            .unwrap();
        tx.send_to(&frame_bytes(&[(1, 7, 0.3, 0.1, 0.0)], 11), to)
            .unwrap();
        let got = collect(&mut source, 1);
        assert_eq!(got.len(), 1);
        assert!((got[0].pose.x_cm - 0.3).abs() < 1e-6);
        assert_eq!(source.stats().out_of_order, 1);
    }

    #[test]
    fn a_tuio_pose_is_captured_when_its_frame_number_first_arrived() {
        let mut source = TuioUdpSource::bind(loopback(), Calibration::IDENTITY, false).unwrap();
        let to = source.local_addr().unwrap();
        let tx = sender();
        tx.send_to(&frame_bytes(&[(1, 7, 0.1, 0.1, 0.0)], 10), to)
            .unwrap();
        let first = collect(&mut source, 1)[0];
        assert_eq!(first.captured, first.arrived);
        std::thread::sleep(Duration::from_millis(30));
        // A redundant frame (fseq −1) repeats frame 10: captured when 10 arrived.
        tx.send_to(&frame_bytes(&[(1, 7, 0.1, 0.1, 0.0)], -1), to)
            .unwrap();
        let again = collect(&mut source, 1)[0];
        assert_eq!(again.captured, first.captured);
        assert!(again.arrived >= first.arrived + Duration::from_millis(30));
    }

    #[test]
    fn json_unix_stamps_give_the_capture_time_on_the_hosts_clock() {
        let mut source = JsonUdpSource::bind(loopback(), Calibration::IDENTITY, false)
            .unwrap()
            .with_clock(20.0, Stamps::Unix);
        let to = source.local_addr().unwrap();
        // Captured 0.4 s ago by the host's own wall clock.
        let t = crate::frame_stream::unix_us_now() as f64 / 1e6 - 0.4;
        let line = format!(
            "{{\"t\":{t},\"id\":1,\"x_cm\":1,\"y_cm\":2,\"heading_rad\":0,\"quality\":\"good\"}}\n"
        );
        sender().send_to(line.as_bytes(), to).unwrap();
        let got = collect(&mut source, 1)[0];
        let age = got.arrived.duration_since(got.captured).as_secs_f64();
        // 0.4 s plus the delivery (well under 0.1 s on loopback), never scaled by 20.
        assert!((0.4..0.5).contains(&age), "{age}");
        let delay = source.stats().clock_offset_s.unwrap();
        assert!((0.4..0.5).contains(&delay), "{delay}");
    }

    #[test]
    fn json_lines_over_udp_give_poses() {
        let mut source = JsonUdpSource::bind(loopback(), Calibration::IDENTITY, false).unwrap();
        let to = source.local_addr().unwrap();
        let tx = sender();
        let two = "{\"t\":1.5,\"id\":1,\"x_cm\":10,\"y_cm\":20,\"heading_rad\":0.5,\"quality\":\"good\"}\n\
                   {\"t\":1.5,\"id\":0,\"x_cm\":50,\"y_cm\":60,\"heading_rad\":0,\"quality\":\"poor\"}\n";
        tx.send_to(b"{\"t\":1", to).unwrap();
        tx.send_to(two.as_bytes(), to).unwrap();
        let got = collect(&mut source, 2);
        let ids: Vec<_> = got
            .iter()
            .map(|r| (r.pose.marker_id, r.pose.quality))
            .collect();
        assert_eq!(ids, [(1, Quality::Good), (0, Quality::Poor)]);
        assert_eq!(got[0].pose.t_s, 1.5);
        assert_eq!(source.stats().malformed, 1);
    }

    #[test]
    fn a_non_loopback_listener_needs_the_rig_to_allow_it() {
        let any: SocketAddr = "0.0.0.0:0".parse().unwrap();
        let err = JsonUdpSource::bind(any, Calibration::IDENTITY, false)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("allow_remote"), "{err}");
        assert!(TuioUdpSource::bind(any, Calibration::IDENTITY, false).is_err());
    }

    #[test]
    fn polling_without_waiting_returns_at_once_when_nothing_came() {
        let mut source = JsonUdpSource::bind(loopback(), Calibration::IDENTITY, false).unwrap();
        assert!(source.poll(Duration::ZERO).unwrap().is_empty());
    }
}
