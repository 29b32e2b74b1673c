//! Publishing poses for other programs, as a tracker does: one frame of poses encoded in
//! a tracker protocol (one TUIO bundle, or JSON lines) with a calibration inverted, so a
//! listener using that calibration maps them back to arena centimetres. The fake lab's
//! tracker and `brids track --publish` both send through here.

use crate::rig::TrackerKind;
use crate::tuio::{self, TuioFrame, TuioObject};
use crate::{Calibration, LiveError, Pose, Quality, pose_json};
use std::net::{SocketAddr, UdpSocket};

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

/// Sends frames of poses over UDP to one listener (TUIO or JSON lines).
#[derive(Debug)]
pub struct PosePublisher {
    socket: UdpSocket,
    to: SocketAddr,
    kind: TrackerKind,
    calibration: Calibration,
    source: String,
    fseq: i32,
}

impl PosePublisher {
    /// A publisher to `to` in `kind` (`TuioUdp` or `JsonUdp`; TCP is refused), positions
    /// through `calibration` inverted, TUIO frames naming `source`. A non-loopback `to`
    /// needs `allow_remote`.
    pub fn open(
        kind: TrackerKind,
        to: SocketAddr,
        calibration: Calibration,
        allow_remote: bool,
        source: &str,
    ) -> Result<Self, LiveError> {
        let name = format!("publishing to UDP {to}");
        if matches!(kind, TrackerKind::JsonTcp | TrackerKind::Camera) {
            return Err(LiveError::io(
                name,
                std::io::Error::new(
                    std::io::ErrorKind::Unsupported,
                    "poses are published over UDP only (TUIO or JSON lines)",
                ),
            ));
        }
        if !to.ip().is_loopback() && !allow_remote {
            return Err(remote_refused(&name));
        }
        let local = match (to.ip().is_loopback(), to.is_ipv6()) {
            (true, false) => "127.0.0.1:0",
            (true, true) => "[::1]:0",
            (false, false) => "0.0.0.0:0",
            (false, true) => "[::]:0",
        };
        let socket = UdpSocket::bind(local).map_err(|e| LiveError::io(name.clone(), e))?;
        Ok(Self {
            socket,
            to,
            kind,
            calibration,
            source: source.to_string(),
            fseq: 0,
        })
    }

    /// Sends one frame of poses (frame numbers count up from 1). A listener that is not
    /// there yet is not an error (UDP); any other send error is.
    pub fn send(&mut self, poses: &[PublishedPose]) -> Result<(), LiveError> {
        self.fseq = self.fseq.wrapping_add(1);
        let bytes = encode_frame(self.fseq, poses, self.kind, &self.calibration, &self.source);
        match self.socket.send_to(&bytes, self.to) {
            Ok(_) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(LiveError::io(format!("publishing to UDP {}", self.to), e)),
        }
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
    fn a_remote_address_needs_allow_remote_and_tcp_is_refused() {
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
            TrackerKind::JsonTcp,
            local,
            Calibration::IDENTITY,
            false,
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("UDP only"), "{e}");
    }
}
