//! brids-vision: poses from an overhead camera (docs/VISION.md).
// Without the detector (feature `apriltag`, libapriltag) the crate is empty.
#![cfg(feature = "apriltag")]
#![deny(unsafe_code)]

mod error;
pub mod family;

pub use error::VisionError;
pub use family::TagFamily;
pub mod distortion;
pub mod homography;
pub use distortion::{LensDistortion, PixelMap};
pub use homography::Homography;
pub mod camera;
pub mod scene;
pub mod synth;
pub use camera::Camera;
pub use scene::{Bodies, Scene, SceneBeetle, SceneRobot};
pub use synth::{Conditions, SynthCamera};
pub mod tags;
pub use tags::{TagDetection, TagDetector, TagSettings};
pub mod robots;
pub use robots::{TagPose, tag_pose};
pub mod background;
pub mod blob;
pub use background::Background;
pub use blob::{Blob, BlobFinder, ForegroundRule, Search};
pub mod beetle;
pub use beetle::{BeetleEstimate, BeetleSettings, BeetleState};
pub mod tracker;
pub use tracker::{FrameTrack, Measured, Object, Tracked, Tracker, TrackerConfig};
pub mod sequence;
pub use sequence::{Sequence, SequenceSpec, Truth};
pub mod eval;
pub use eval::Accuracy;
pub mod live_source;
pub mod source;
pub use live_source::{CameraPoseSource, ThreadedCameraSource};
pub mod live_camera;
pub mod stream_source;
pub use live_camera::RigCamera;
pub mod fake_camera;
pub use fake_camera::{FakeCalibration, FakeCameraSpec, FakeView, SynthRenderer, fake_camera};
pub use source::{Frame, FrameSource, ImageSequence, read_frame};
pub use stream_source::StreamSource;
pub mod video;
pub use video::{VideoInfo, VideoSettings, VideoSource, video_path};
pub mod calibrate;
pub mod lens_fit;
pub use calibrate::{Calibrated, Reference};
pub mod annotate;
pub mod detections;
pub mod output;
pub use annotate::{annotate, annotate_tags};
pub use output::{CameraFile, CsvOut};
pub mod offline;
pub mod publish;
#[cfg(feature = "v4l2")]
pub mod v4l2;
pub use offline::{TrackSummary, score, synth_to_dir, synth_to_dir_counted, track_to_csv};
pub use publish::published_poses;
#[cfg(feature = "v4l2")]
pub use v4l2::{PixelFormat, V4l2Settings, V4l2Source};
