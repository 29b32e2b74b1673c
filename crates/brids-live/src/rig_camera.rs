//! The rig's `[tracker.camera]` table: an overhead camera tracked in the host's own
//! process (brids-vision, under the binary's `camera` feature). brids-live only reads
//! and validates the table; opening the camera is a [`crate::rig_open::CameraOpener`]
//! the binary supplies (docs/LIVE.md, "The camera tracker"; docs/VISION.md).

use serde::{Deserialize, Serialize};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// The prefix of a frame stream address in `frames` (`tcp://127.0.0.1:40000`).
pub const STREAM_PREFIX: &str = "tcp://";

fn default_fps() -> f64 {
    30.0
}

fn default_decimate() -> f32 {
    2.0
}

fn default_width() -> u32 {
    1280
}

fn default_height() -> u32 {
    960
}

/// The `[tracker.camera]` table as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Where frames come from: a V4L2 device (`/dev/video0`, the binary's `v4l2`
    /// feature), a frame stream (`tcp://ip:port`, docs/VISION.md "Frame stream"; the
    /// fake lab's `--camera`), or else an image sequence (a folder or a glob of
    /// PNG/JPEG files, relative to the rig file's folder).
    pub frames: String,
    /// Frames per second: an image sequence's time stamps, and the rate asked of a
    /// device (default 30). A frame stream carries its own time stamps.
    #[serde(default = "default_fps")]
    pub fps: f64,
    /// The empty platform as a PNG/JPEG, relative to the rig file's folder (default
    /// none: the tracker learns it from its first frames, the beetle `Lost` until then;
    /// an image sequence uses the median of its frames).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub background: Option<PathBuf>,
    /// AprilTag quad detection on the image shrunk by this factor, 1 to 8 (default 2;
    /// 1 for small tags, e.g. below about 5 pixels per tag cell).
    #[serde(default = "default_decimate")]
    pub decimate: f32,
    /// Frame width asked of a device, pixels (default 1280; the driver may pick the
    /// nearest it has). Ignored by other frame sources.
    #[serde(default = "default_width")]
    pub width_px: u32,
    /// Frame height asked of a device, pixels (default 960).
    #[serde(default = "default_height")]
    pub height_px: u32,
}

/// Where a camera's frames come from, parsed from [`CameraConfig::frames`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CameraFrames {
    /// A V4L2 device.
    Device(PathBuf),
    /// A frame stream: the host connects to this address.
    Stream(SocketAddr),
    /// A folder or glob of image files (made absolute against the rig's folder).
    Sequence(String),
}

/// A validated camera table: the frames parsed, paths made absolute.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSetup {
    /// The table as written.
    pub config: CameraConfig,
    /// Where the frames come from.
    pub frames: CameraFrames,
    /// The background image, absolute.
    pub background: Option<PathBuf>,
}

impl CameraConfig {
    /// Every problem with this table, each naming its field (`tracker.camera.*`);
    /// relative paths are resolved against `base` (the rig's folder).
    pub fn problems(&self, allow_remote: bool, base: &Path) -> Vec<String> {
        let mut p = Vec::new();
        if let Err(why) = self.parse_frames(allow_remote, base) {
            p.push(format!("tracker.camera.frames = {:?}: {why}", self.frames));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            p.push(format!(
                "tracker.camera.fps = {}: must be above 0 and at most 1000",
                self.fps
            ));
        }
        if !(self.decimate.is_finite() && (1.0..=8.0).contains(&self.decimate)) {
            p.push(format!(
                "tracker.camera.decimate = {}: must be 1 to 8",
                self.decimate
            ));
        }
        for (name, v) in [("width_px", self.width_px), ("height_px", self.height_px)] {
            if !(1..=8192).contains(&v) {
                p.push(format!("tracker.camera.{name} = {v}: must be 1 to 8192"));
            }
        }
        if let Some(bg) = &self.background
            && !base.join(bg).is_file()
        {
            p.push(format!(
                "tracker.camera.background = {bg:?}: no such file (relative to {})",
                base.display()
            ));
        }
        p
    }

    /// The frames, parsed; a stream address must be on loopback unless
    /// `allow_remote`.
    pub fn parse_frames(&self, allow_remote: bool, base: &Path) -> Result<CameraFrames, String> {
        let f = self.frames.trim();
        if f.is_empty() {
            return Err("empty: give a device, a tcp:// frame stream, or a folder or glob".into());
        }
        if let Some(addr) = f.strip_prefix(STREAM_PREFIX) {
            let a: SocketAddr = addr
                .parse()
                .map_err(|_| format!("not {STREAM_PREFIX}ip:port"))?;
            if !a.ip().is_loopback() && !allow_remote {
                return Err(
                    "not a loopback address; set tracker.allow_remote = true to connect to it"
                        .into(),
                );
            }
            return Ok(CameraFrames::Stream(a));
        }
        if f.starts_with("/dev/") {
            return Ok(CameraFrames::Device(PathBuf::from(f)));
        }
        Ok(CameraFrames::Sequence(base.join(f).display().to_string()))
    }

    /// The validated setup (call after [`CameraConfig::problems`] found none).
    pub fn setup(&self, allow_remote: bool, base: &Path) -> Result<CameraSetup, String> {
        Ok(CameraSetup {
            config: self.clone(),
            frames: self.parse_frames(allow_remote, base)?,
            background: self.background.as_ref().map(|b| base.join(b)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(frames: &str) -> CameraConfig {
        CameraConfig {
            frames: frames.into(),
            fps: 30.0,
            background: None,
            decimate: 2.0,
            width_px: 1280,
            height_px: 960,
        }
    }

    #[test]
    fn frames_name_a_device_a_stream_or_a_sequence() {
        let base = Path::new("/rigs");
        let parse = |f: &str, remote| table(f).parse_frames(remote, base);
        assert_eq!(
            parse("/dev/video2", false),
            Ok(CameraFrames::Device("/dev/video2".into()))
        );
        assert_eq!(
            parse("tcp://127.0.0.1:4000", false),
            Ok(CameraFrames::Stream("127.0.0.1:4000".parse().unwrap()))
        );
        assert_eq!(
            parse("rec/*.png", false),
            Ok(CameraFrames::Sequence("/rigs/rec/*.png".into()))
        );
        assert!(
            parse("tcp://10.0.0.5:4000", false)
                .unwrap_err()
                .contains("loopback")
        );
        assert!(parse("tcp://10.0.0.5:4000", true).is_ok());
        assert!(
            parse("tcp://camera:4000", false)
                .unwrap_err()
                .contains("ip:port")
        );
        assert!(parse("  ", false).unwrap_err().contains("empty"));
    }

    #[test]
    fn every_bad_field_is_listed_at_once() {
        let mut t = table("tcp://nowhere");
        t.fps = 0.0;
        t.decimate = 0.5;
        t.width_px = 0;
        t.background = Some("no-such-background.png".into());
        let p = t.problems(false, Path::new("/nonexistent"));
        let fields: Vec<&str> = p
            .iter()
            .map(|s| s.split(' ').next().unwrap_or_default())
            .collect();
        assert_eq!(
            fields,
            [
                "tracker.camera.frames",
                "tracker.camera.fps",
                "tracker.camera.decimate",
                "tracker.camera.width_px",
                "tracker.camera.background"
            ],
            "{p:?}"
        );
        assert!(
            table("/dev/video0")
                .problems(false, Path::new("/"))
                .is_empty()
        );
    }
}
