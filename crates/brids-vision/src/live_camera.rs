//! The camera in the live loop: a rig's `camera` tracker opened (brids-live's
//! [`CameraOpener`], which the binary hands to `brids live` under its `camera`
//! feature), and the fake lab's camera drawn by the synthetic camera (brids-live's
//! [`FrameRenderer`], for `brids fake-lab --camera`). docs/VISION.md, "The camera in
//! the live loop".

use crate::{
    Background, Camera, Conditions, ImageSequence, Scene, SynthCamera, TrackerConfig, VisionError,
    calibrate, read_frame,
};
use brids_live::LiveError;
use brids_live::fake_lab::camera::{FakeCamera, FrameRenderer, View};
use brids_live::frame_stream::GrayFrame;
use brids_live::pose_source::PoseSource;
use brids_live::rig::Rig;
use brids_live::rig_camera::{CameraFrames, CameraSetup};
use brids_live::rig_open::CameraOpener;
use std::path::Path;

/// Table visible around the platform in the fake lab's camera, cm on each side.
pub const FAKE_MARGIN_CM: f64 = 5.0;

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
    config.tags.decimate = setup.config.decimate;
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

/// The synthetic camera drawing the fake lab's views.
pub struct SynthRenderer {
    camera: SynthCamera,
    arena_width_cm: f64,
    arena_height_cm: f64,
}

impl FrameRenderer for SynthRenderer {
    fn render(&mut self, view: &View) -> Result<GrayFrame, String> {
        let poses: Vec<_> = view.robots.iter().map(|r| r.1).collect();
        let ids: Vec<u32> = view.robots.iter().map(|r| r.0).collect();
        let scene = Scene::from_poses(
            self.arena_width_cm,
            self.arena_height_cm,
            &poses,
            &ids,
            view.beetle,
        );
        let img = self.camera.render(&scene).map_err(|e| e.to_string())?;
        Ok(GrayFrame {
            width_px: img.width(),
            height_px: img.height(),
            pixels: img.into_raw(),
        })
    }
}

/// The fake lab's camera over an `arena_w × arena_h` cm platform: straight overhead
/// with [`FAKE_MARGIN_CM`] of table around it, `width_px × height_px`, `conditions`,
/// noise from `seed`. With `background` the empty platform (same light, no noise) is
/// written there as PNG and named in the rig. Quad decimation 2 where a tag cell
/// (0.5 cm) spans at least 4.5 pixels, else 1.
pub fn fake_camera(
    arena_w_cm: f64,
    arena_h_cm: f64,
    (width_px, height_px): (u32, u32),
    conditions: Conditions,
    seed: u64,
    background: Option<&Path>,
) -> Result<FakeCamera, VisionError> {
    let camera = Camera::overhead(arena_w_cm, arena_h_cm, FAKE_MARGIN_CM, width_px, height_px)?;
    let px_to_cm = camera.px_to_cm()?;
    if let Some(path) = background {
        let quiet = Conditions {
            noise_sigma: 0.0,
            ..conditions
        };
        let empty = Scene::from_poses(arena_w_cm, arena_h_cm, &[], &[], None);
        let img = SynthCamera::new(camera, quiet, 0)?.render(&empty)?;
        img.save(path).map_err(|e| VisionError::Write {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })?;
    }
    let px_per_cell = 0.5 * camera.cm_to_px.0[0][0].abs();
    Ok(FakeCamera {
        renderer: Box::new(SynthRenderer {
            camera: SynthCamera::new(camera, conditions, seed)?,
            arena_width_cm: arena_w_cm,
            arena_height_cm: arena_h_cm,
        }),
        px_to_cm: px_to_cm.0,
        background: background.map(Path::to_path_buf),
        decimate: if px_per_cell >= 4.5 { 2.0 } else { 1.0 },
        width_px,
        height_px,
    })
}
