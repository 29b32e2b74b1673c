//! Opening what a rig file names: its tracker source and one driver per robot, in rig
//! order. Errors name the robot or the tracker, so an operator knows which cable or
//! address to check.

use crate::LiveError;
use crate::driver::{DriverSettings, RobotDriver};
use crate::pose_source::{JsonUdpSource, PoseSource, TuioUdpSource};
use crate::pose_tcp::JsonTcpSource;
use crate::reconnect::{Opener, Reconnecting};
use crate::rig::{DriverKind, Rig, RobotConfig, TrackerKind};
use crate::sercom_driver::SercomDriver;
use crate::wifi_driver::WifiDriver;
use std::net::SocketAddr;
use std::time::Duration;

/// Opens a rig's camera tracker (`tracker.source = "camera"`): frames from
/// `rig.camera`, tracked in this process. brids-live cannot track frames itself (the
/// tracker, brids-vision, depends on it); the binary supplies brids-vision's opener
/// when built with its `camera` feature.
pub trait CameraOpener {
    /// The camera as a pose source, its frames already flowing or about to.
    fn open(&self, rig: &Rig) -> Result<Box<dyn PoseSource + Send>, LiveError>;
}

/// What `open_pose_source_with` says when a rig names a camera and no opener is given.
pub const NO_CAMERA_SUPPORT: &str =
    "this build has no camera support: rebuild with --features camera";

/// The rig's tracker source, listening (a network tracker; a camera needs
/// [`open_pose_source_with`]).
pub fn open_pose_source(rig: &Rig) -> Result<Box<dyn PoseSource + Send>, LiveError> {
    open_pose_source_with(rig, None)
}

/// The rig's tracker source: a network tracker listening, or the camera opened by
/// `camera` (without one, a camera rig is an error saying how to get camera support).
pub fn open_pose_source_with(
    rig: &Rig,
    camera: Option<&dyn CameraOpener>,
) -> Result<Box<dyn PoseSource + Send>, LiveError> {
    let t = &rig.file.tracker;
    let (addr, cal, remote) = (rig.tracker_listen, t.calibration, t.allow_remote);
    // A JSON tracker's own clock runs at the rig's time scale.
    let (rate, stamps) = (rig.file.time_scale, t.stamps);
    Ok(match t.source {
        TrackerKind::TuioUdp => Box::new(TuioUdpSource::bind(addr, cal, remote)?),
        TrackerKind::JsonUdp => {
            Box::new(JsonUdpSource::bind(addr, cal, remote)?.with_clock(rate, stamps))
        }
        TrackerKind::JsonTcp => {
            Box::new(JsonTcpSource::bind(addr, cal, remote)?.with_clock(rate, stamps))
        }
        TrackerKind::Camera => match camera {
            Some(c) => c.open(rig)?,
            None => {
                return Err(LiveError::InvalidRig {
                    origin: "tracker.source = \"camera\"".into(),
                    problems: vec![NO_CAMERA_SUPPORT.into()],
                });
            }
        },
    })
}

/// The settings the rig gives robot `r`'s driver.
pub fn driver_settings(rig: &Rig, r: &RobotConfig) -> DriverSettings {
    DriverSettings {
        name: format!("robot {}", r.id),
        reply_timeout: Duration::from_millis(rig.file.timeouts.reply_ms),
        calibration: r.wheels,
        max_speed_steps_s: rig.file.safety.max_speed_steps_s,
        pump: rig.file.pump.clone(),
    }
}

/// One connected driver per robot, in rig order, each able to reopen its link
/// ([`Reconnecting`]), each opened in up to `timeouts.open_attempts` tries; a robot
/// that failed them all is the error ([`LiveError::OpenFailed`]).
pub fn open_drivers(rig: &Rig) -> Result<Vec<Box<dyn RobotDriver + Send>>, LiveError> {
    open_drivers_telling(rig, &mut |_: &OpenAttempt<'_>| {})
}

/// One failed attempt to open a robot's link at the start.
#[derive(Debug)]
pub struct OpenAttempt<'a> {
    /// The robot ("robot 2").
    pub robot: &'a str,
    /// This attempt, 1-based.
    pub attempt: u32,
    /// Attempts in all (`timeouts.open_attempts`).
    pub of: u32,
    /// Why it failed.
    pub error: &'a LiveError,
}

/// [`open_drivers`], telling `failed` of every failed attempt (for a message: the host
/// waits up to a few seconds between them).
pub fn open_drivers_telling(
    rig: &Rig,
    failed: &mut dyn FnMut(&OpenAttempt<'_>),
) -> Result<Vec<Box<dyn RobotDriver + Send>>, LiveError> {
    let of = rig.file.timeouts.open_attempts;
    rig.file
        .robot
        .iter()
        .map(|r| {
            let robot = format!("robot {}", r.id);
            let tell = |attempt: u32, error: &LiveError| {
                failed(&OpenAttempt {
                    robot: &robot,
                    attempt,
                    of,
                    error,
                })
            };
            let driver = Reconnecting::open_with_retries(robot.clone(), opener(rig, r)?, of, tell)?;
            Ok(Box::new(driver) as Box<dyn RobotDriver + Send>)
        })
        .collect()
}

/// How robot `r`'s link is opened: its serial port or its TCP address.
fn opener(rig: &Rig, r: &RobotConfig) -> Result<Opener, LiveError> {
    let settings = driver_settings(rig, r);
    // A validated rig has a port for sercom and a parsable address for Wi-Fi.
    let missing = |what: &str| LiveError::InvalidRig {
        origin: format!("robot {}", r.id),
        problems: vec![format!("no {what}")],
    };
    Ok(match r.driver {
        DriverKind::Sercom => {
            let port = r.port.clone().ok_or_else(|| missing("port"))?;
            let baud = r.baud;
            Box::new(move || {
                let d = SercomDriver::open(&port, baud, settings.clone())?;
                Ok(Box::new(d) as Box<dyn RobotDriver + Send>)
            })
        }
        DriverKind::Epuck2Wifi => {
            let addr: SocketAddr = r
                .address
                .as_deref()
                .and_then(|a| a.parse().ok())
                .ok_or_else(|| missing("address"))?;
            Box::new(move || {
                let d = WifiDriver::connect(addr, settings.clone())?;
                Ok(Box::new(d) as Box<dyn RobotDriver + Send>)
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn rig(name: &str, edit: impl Fn(String) -> String) -> Rig {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rig");
        let text = edit(std::fs::read_to_string(dir.join(name)).unwrap());
        Rig::from_str(&text, name, &dir).unwrap()
    }

    #[test]
    fn each_tracker_kind_opens_on_a_free_loopback_port() {
        for (file, from, source) in [
            ("epuck1-bluetooth.toml", "127.0.0.1:3333", "tuio_udp"),
            ("epuck2-wifi.toml", "127.0.0.1:5005", "json_udp"),
            ("epuck2-wifi.toml", "127.0.0.1:5005", "json_tcp"),
        ] {
            let r = rig(file, |t| {
                t.replace(from, "127.0.0.1:0")
                    .replace("source = \"json_udp\"", &format!("source = \"{source}\""))
            });
            let mut s = open_pose_source(&r).unwrap();
            assert!(s.poll(Duration::ZERO).unwrap().is_empty(), "{source}");
        }
    }

    /// An error and its sources, as the binary prints them.
    fn chain(e: LiveError) -> String {
        let mut text = e.to_string();
        let mut source = std::error::Error::source(&e);
        while let Some(s) = source {
            text.push_str(&format!(": {s}"));
            source = s.source();
        }
        text
    }

    #[test]
    fn a_camera_rig_needs_an_opener_and_uses_the_one_given() {
        let camera = |t: String| {
            t.replace("source = \"json_udp\"", "source = \"camera\"")
                .replace("listen = \"127.0.0.1:5005\"", "")
                .replace(
                    "calibration = {",
                    "camera = { frames = \"tcp://127.0.0.1:9\" }\ncalibration = { homography = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], ",
                )
        };
        let r = rig("epuck2-wifi.toml", camera);
        let err = open_pose_source(&r).err().unwrap().to_string();
        assert!(err.contains(NO_CAMERA_SUPPORT), "{err}");
        struct Fake;
        impl CameraOpener for Fake {
            fn open(&self, rig: &Rig) -> Result<Box<dyn PoseSource + Send>, LiveError> {
                // Stands in for a camera: proves the opener saw the rig's camera table.
                let c = rig.camera.as_ref().unwrap();
                assert_eq!(
                    c.frames,
                    crate::rig_camera::CameraFrames::Stream("127.0.0.1:9".parse().unwrap())
                );
                Ok(Box::new(Still(crate::pose_source::SourceStats::default())))
            }
        }
        struct Still(crate::pose_source::SourceStats);
        impl PoseSource for Still {
            fn poll(
                &mut self,
                _: Duration,
            ) -> Result<Vec<crate::pose_source::Received>, LiveError> {
                Ok(Vec::new())
            }
            fn stats(&self) -> &crate::pose_source::SourceStats {
                &self.0
            }
        }
        let mut s = open_pose_source_with(&r, Some(&Fake)).unwrap();
        assert!(s.poll(Duration::ZERO).unwrap().is_empty());
    }

    #[test]
    fn driver_errors_name_the_robot_port_or_address() {
        let r = rig("epuck1-bluetooth.toml", |t| {
            t.replace("/dev/rfcomm0", "/dev/brids-missing-0")
        });
        // Three attempts (the rig's default), the last one's error as the source.
        let err = chain(open_drivers(&r).err().unwrap());
        assert!(
            err.starts_with(
                "robot 1: its link could not be opened in 3 attempts: serial port /dev/brids-missing-0:"
            ),
            "{err}"
        );
        let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = free.local_addr().unwrap().to_string();
        drop(free);
        let r = rig("epuck2-wifi.toml", |t| {
            t.replace("192.168.1.21:1000", &addr)
        });
        let err = chain(open_drivers(&r).err().unwrap());
        assert!(
            err.starts_with(&format!(
                "robot 1: its link could not be opened in 3 attempts: robot 1 ({addr}):"
            )),
            "{err}"
        );
        let s = driver_settings(&r, &r.file.robot[0]);
        // reply_ms = 100; max_speed_steps_s = 800.
        assert_eq!(
            (s.reply_timeout, s.max_speed_steps_s),
            (Duration::from_millis(100), 800)
        );
    }
}
