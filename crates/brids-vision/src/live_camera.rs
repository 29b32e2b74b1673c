//! The camera in the live loop: a rig's `camera` tracker opened (brids-live's
//! [`CameraOpener`], which the binary hands to `brids live` under its `camera`
//! feature). The fake lab's camera is [`crate::fake_camera`]. docs/VISION.md, "The
//! camera in the live loop".

use crate::{Background, ImageSequence, TrackerConfig, VisionError, calibrate, read_frame};
use brids_live::LiveError;
use brids_live::pose_source::PoseSource;
use brids_live::rig::Rig;
use brids_live::rig_camera::{CameraFrames, CameraSetup};
use brids_live::rig_open::CameraOpener;
use std::path::Path;

/// Opens a rig's camera: frames from its `[tracker.camera]` source, tracked on a
/// thread of their own ([`crate::ThreadedCameraSource`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct RigCamera;

impl CameraOpener for RigCamera {
    fn open(&self, rig: &Rig) -> Result<Box<dyn PoseSource + Send>, LiveError> {
        open(rig).map_err(|e| LiveError::Camera(e.to_string()))
    }
}

/// The tracker's settings from a rig: its homography (required), the platform's size,
/// the robots' and the beetle's markers.
pub fn tracker_config(rig: &Rig) -> Result<TrackerConfig, VisionError> {
    let h = calibrate::rig_homography(&rig.file.tracker.calibration).ok_or_else(|| {
        VisionError::Setting {
            field: "tracker.calibration.homography",
            value: "none".into(),
            message: "the camera needs the pixel → cm homography (`brids camera calibrate`)",
        }
    })?;
    let mut config = TrackerConfig::new(
        h,
        rig.arena.width_cm(),
        rig.arena.height_cm(),
        rig.file.robot.iter().map(|r| r.marker_id).collect(),
        rig.file.beetle.marker_id,
    );
    // The lens the homography was fitted through (`brids camera calibrate --grid`).
    config.distortion = rig.file.tracker.calibration.distortion;
    Ok(config)
}

fn open(rig: &Rig) -> Result<Box<dyn PoseSource + Send>, VisionError> {
    let setup = rig.camera.as_ref().ok_or_else(|| VisionError::Setting {
        field: "tracker.camera",
        value: "none".into(),
        message: "source = \"camera\" needs a [tracker.camera] table",
    })?;
    let mut config = tracker_config(rig)?;
    // The live settings (a stronger blur where quads are decimated), at the rig's
    // decimation.
    config.tags = crate::TagSettings::live_at(setup.config.decimate);
    let saved = match &setup.background {
        Some(p) => Some(Background::from_image(&read_frame(p)?)),
        None => None,
    };
    let remote = rig.file.tracker.allow_remote;
    let source: crate::ThreadedCameraSource = match &setup.frames {
        CameraFrames::Stream(addr) => {
            let s = crate::StreamSource::connect(*addr, remote)?;
            crate::ThreadedCameraSource::spawn(s, config, saved)?
        }
        CameraFrames::Sequence(pattern) => {
            let seq = ImageSequence::open(pattern, setup.config.fps)?;
            let bg = match saved {
                Some(bg) => bg,
                None => seq.median_background(15)?,
            };
            crate::ThreadedCameraSource::spawn(seq, config, Some(bg))?
        }
        CameraFrames::Device(path) => open_device(path, setup, config, saved)?,
    };
    Ok(Box::new(source))
}

#[cfg(feature = "v4l2")]
fn open_device(
    path: &Path,
    setup: &CameraSetup,
    config: TrackerConfig,
    saved: Option<Background>,
) -> Result<crate::ThreadedCameraSource, VisionError> {
    let settings = crate::V4l2Settings {
        width_px: setup.config.width_px,
        height_px: setup.config.height_px,
        frames: u64::MAX,
        ..crate::V4l2Settings::default()
    };
    let path = path.to_path_buf();
    crate::ThreadedCameraSource::spawn_with(
        move || crate::V4l2Source::open(&path, settings),
        config,
        saved,
    )
}

#[cfg(not(feature = "v4l2"))]
fn open_device(
    path: &Path,
    _: &CameraSetup,
    _: TrackerConfig,
    _: Option<Background>,
) -> Result<crate::ThreadedCameraSource, VisionError> {
    Err(VisionError::Source {
        source_name: path.display().to_string(),
        message: "a V4L2 device needs the `v4l2` feature (cargo build --features v4l2, needs libclang-dev)".into(),
    })
}
