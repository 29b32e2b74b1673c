//! Publishing poses for other programs, as a tracker does: one frame of poses encoded in
//! a tracker protocol (one TUIO bundle, or JSON lines) with a calibration inverted, so a
//! listener using that calibration maps them back to arena centimetres. The fake lab's
//! tracker and `brids track --publish` both send through here ([`PublishLink`]).

use crate::rig::TrackerKind;
use crate::tuio::{self, TuioFrame, TuioObject};
use crate::{Calibration, LiveError, Pose, Quality, pose_json};
use std::io::Write;
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::time::{Duration, Instant};

/// How long connecting to a listening host may take before this frame is dropped.
const CONNECT_TIMEOUT: Duration = Duration::from_millis(50);
/// How long after a failed connection the next frame tries again.
const CONNECT_RETRY: Duration = Duration::from_millis(500);
/// How long a write to the host may block before the connection is given up (and
/// made again later): a host that stops reading must not stall the tracker.
const WRITE_TIMEOUT: Duration = Duration::from_millis(200);

/// One pose in a published frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedPose {
    /// TUIO session id (stable per marker); JSON lines do not carry it.
    pub session_id: i32,
    /// The pose, arena cm.
    pub pose: Pose,
}

/// A frame as bytes in `kind`'s protocol: one TUIO bundle (`source` names the sender,
/// `fseq` numbers the frame; TUIO carries no quality, so `Lost` poses are left out and
/// the rest are sent as seen), or JSON lines, one per pose with its time stamp and
/// quality, each ended by a newline. Positions go through `calibration` inverted.
pub fn encode_frame(
    fseq: i32,
    poses: &[PublishedPose],
    kind: TrackerKind,
    calibration: &Calibration,
    source: &str,
) -> Vec<u8> {
    let unmapped = poses.iter().map(|p| {
        let q = &p.pose;
        (p, calibration.invert(q.x_cm, q.y_cm, q.heading_rad))
    });
    match kind {
        TrackerKind::TuioUdp => {
            let objects = unmapped
                .filter(|(p, _)| p.pose.quality != Quality::Lost)
                .map(|(p, (x, y, a))| TuioObject {
                    session_id: p.session_id,
                    class_id: p.pose.marker_id as i32,
                    x: x as f32,
                    y: y as f32,
                    angle_rad: a as f32,
                })
                .collect();
            let f = TuioFrame {
                fseq: Some(fseq),
                alive: None,
                objects,
            };
            tuio::encode_frame(&f, source)
        }
        // A camera is not a pose protocol; its poses, if published, are JSON lines.
        TrackerKind::JsonUdp | TrackerKind::JsonTcp | TrackerKind::Camera => {
            let mut text = String::new();
            for (p, (x, y, a)) in unmapped {
                text.push_str(&pose_json::encode_line(&Pose {
                    x_cm: x,
                    y_cm: y,
                    heading_rad: a,
                    ..p.pose
                }));
                text.push('\n');
            }
            text.into_bytes()
        }
    }
}

/// How published frames travel to a host: datagrams to its UDP port (TUIO, JSON
/// lines), or JSON lines over one TCP connection to its listening port (the rig's
/// `json_tcp`: the host listens, the tracker connects). The connection is made at the
/// first frame and again after it breaks, at most every half second; frames sent
/// while there is none are dropped, as a host that is not up misses a real tracker's.
#[derive(Debug)]
pub enum PublishLink {
    /// Datagrams.
    Udp {
        /// Our socket.
        socket: UdpSocket,
        /// The host's.
        to: SocketAddr,
    },
    /// One TCP connection.
    Tcp {
        /// The host's listening address.
        to: SocketAddr,
        /// The connection, once made.
        stream: Option<TcpStream>,
        /// When to try connecting again.
        retry_at: Instant,
    },
}

impl PublishLink {
    /// The way to a host at `to` speaking `kind` (a camera sends frames, not poses:
    /// refused). The UDP socket is bound on `to`'s loopback, or on every interface of
    /// its family for another machine.
    pub fn open(kind: TrackerKind, to: SocketAddr) -> Result<Self, LiveError> {
        let name = format!("publishing to {to}");
        Ok(match kind {
            TrackerKind::TuioUdp | TrackerKind::JsonUdp => {
                let local = match (to.ip().is_loopback(), to.is_ipv6()) {
                    (true, false) => "127.0.0.1:0",
                    (true, true) => "[::1]:0",
                    (false, false) => "0.0.0.0:0",
                    (false, true) => "[::]:0",
                };
                let socket = UdpSocket::bind(local).map_err(|e| LiveError::io(name, e))?;
                PublishLink::Udp { socket, to }
            }
            TrackerKind::JsonTcp => PublishLink::Tcp {
                to,
                stream: None,
                retry_at: Instant::now(),
            },
            TrackerKind::Camera => {
                return Err(LiveError::io(
                    name,
                    std::io::Error::new(
                        std::io::ErrorKind::Unsupported,
                        "a camera sends frames, not poses: publish TUIO or JSON lines",
                    ),
                ));
            }
        })
    }

    /// Sends one frame's bytes: `Ok(true)` when they left, `Ok(false)` when no host
    /// took them (a UDP port refusing, no TCP connection, or one that broke now: it is
    /// made again later); an error only for any other UDP failure.
    pub fn send(&mut self, bytes: &[u8]) -> std::io::Result<bool> {
        match self {
            PublishLink::Udp { socket, to } => match socket.send_to(bytes, *to) {
                Ok(_) => Ok(true),
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(false),
                Err(e) => Err(e),
            },
            PublishLink::Tcp {
                to,
                stream,
                retry_at,
            } => {
                if stream.is_none() && Instant::now() >= *retry_at {
                    *retry_at = Instant::now() + CONNECT_RETRY;
                    *stream = TcpStream::connect_timeout(to, CONNECT_TIMEOUT)
                        .ok()
                        .filter(|s| s.set_write_timeout(Some(WRITE_TIMEOUT)).is_ok());
                }
                let sent = stream.as_mut().is_some_and(|s| s.write_all(bytes).is_ok());
                if !sent {
                    *stream = None;
                }
                Ok(sent)
            }
        }
    }

    /// The host's address.
    pub fn to(&self) -> SocketAddr {
        match self {
            PublishLink::Udp { to, .. } | PublishLink::Tcp { to, .. } => *to,
        }
    }
}

/// Sends frames of poses to one listener: TUIO or JSON lines over UDP, or JSON lines
/// over TCP ([`PublishLink`]).
#[derive(Debug)]
pub struct PosePublisher {
    link: PublishLink,
    kind: TrackerKind,
    calibration: Calibration,
    source: String,
    fseq: i32,
}

impl PosePublisher {
    /// A publisher to `to` in `kind` (`TuioUdp`, `JsonUdp` or `JsonTcp`), positions
    /// through `calibration` inverted, TUIO frames naming `source`. A non-loopback `to`
    /// needs `allow_remote`.
    pub fn open(
        kind: TrackerKind,
        to: SocketAddr,
        calibration: Calibration,
        allow_remote: bool,
        source: &str,
    ) -> Result<Self, LiveError> {
        if !to.ip().is_loopback() && !allow_remote {
            return Err(remote_refused(&format!("publishing to {to}")));
        }
        Ok(Self {
            link: PublishLink::open(kind, to)?,
            kind,
            calibration,
            source: source.to_string(),
            fseq: 0,
        })
    }

    /// Sends one frame of poses (frame numbers count up from 1); whether a host took
    /// it. A host that is not there (yet, or any more) is not an error; any other UDP
    /// send error is.
    pub fn send(&mut self, poses: &[PublishedPose]) -> Result<bool, LiveError> {
        self.fseq = self.fseq.wrapping_add(1);
        let bytes = encode_frame(self.fseq, poses, self.kind, &self.calibration, &self.source);
        self.link
            .send(&bytes)
            .map_err(|e| LiveError::io(format!("publishing to {}", self.link.to()), e))
    }

    /// The listener's address.
    pub fn to(&self) -> SocketAddr {
        self.link.to()
    }
}

fn remote_refused(name: &str) -> LiveError {
    LiveError::io(
        name,
        std::io::Error::new(
            std::io::ErrorKind::PermissionDenied,
            "not a loopback address; give --allow-remote to publish to another machine",
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(marker_id: u32, quality: Quality) -> PublishedPose {
        PublishedPose {
            session_id: marker_id as i32 + 1,
            pose: Pose {
                t_s: 1.5,
                marker_id,
                x_cm: 30.0,
                y_cm: 45.0,
                heading_rad: 0.25,
                quality,
            },
        }
    }

    #[test]
    fn tuio_leaves_lost_poses_out_and_json_keeps_their_quality() {
        // Normalized over a 120 × 90 cm platform: 30/120 = 0.25, 45/90 = 0.5.
        let cal = Calibration {
            scale_x: 120.0,
            scale_y: 90.0,
            ..Calibration::IDENTITY
        };
        let poses = [pose(1, Quality::Good), pose(2, Quality::Lost)];
        let f = tuio::decode_datagram(&encode_frame(7, &poses, TrackerKind::TuioUdp, &cal, "t"))
            .unwrap();
        assert_eq!(f.fseq, Some(7));
        assert_eq!(f.objects.len(), 1);
        let o = f.objects[0];
        assert_eq!((o.session_id, o.class_id, o.x, o.y), (2, 1, 0.25, 0.5));
        let bytes = encode_frame(7, &poses, TrackerKind::JsonUdp, &Calibration::IDENTITY, "t");
        let lines = pose_json::decode_lines(&String::from_utf8(bytes).unwrap()).unwrap();
        assert_eq!(lines, [poses[0].pose, poses[1].pose]);
    }

    #[test]
    fn a_remote_address_needs_allow_remote_and_a_camera_is_refused() {
        let remote: SocketAddr = "192.0.2.1:3333".parse().unwrap();
        let e = PosePublisher::open(
            TrackerKind::JsonUdp,
            remote,
            Calibration::IDENTITY,
            false,
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("--allow-remote"), "{e}");
        let local: SocketAddr = "127.0.0.1:3333".parse().unwrap();
        let e = PosePublisher::open(
            TrackerKind::Camera,
            local,
            Calibration::IDENTITY,
            false,
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("not poses"), "{e}");
    }

    #[test]
    fn json_lines_over_tcp_wait_for_a_host_and_come_back_after_it_goes() {
        use std::io::{BufRead, BufReader};
        use std::net::TcpListener;
        // A port with nobody listening: frames are dropped, not an error.
        let probe = TcpListener::bind("127.0.0.1:0").unwrap();
        let to = probe.local_addr().unwrap();
        drop(probe);
        let mut out =
            PosePublisher::open(TrackerKind::JsonTcp, to, Calibration::IDENTITY, false, "t")
                .unwrap();
        let frame = [pose(1, Quality::Good)];
        assert!(!out.send(&frame).unwrap(), "nobody listens yet");
        // The host comes up: after the retry delay (500 ms) the next frame connects
        // and arrives as one JSON line.
        let host = TcpListener::bind(to).unwrap();
        std::thread::sleep(CONNECT_RETRY + Duration::from_millis(50));
        assert!(out.send(&frame).unwrap());
        let (conn, _) = host.accept().unwrap();
        conn.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let mut lines = BufReader::new(conn);
        let mut line = String::new();
        lines.read_line(&mut line).unwrap();
        assert_eq!(pose_json::decode_lines(&line).unwrap(), [frame[0].pose]);
        // The host goes away: sends fail quietly (the first may still be buffered by
        // the kernel), and the link drops the connection to make it again later.
        drop(lines);
        drop(host);
        let sent: Vec<bool> = (0..5).map(|_| out.send(&frame).unwrap()).collect();
        assert!(sent.contains(&false), "{sent:?}");
    }
}
