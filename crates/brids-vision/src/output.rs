//! Files `brids track` and `brids camera synth` write: poses as CSV (one row per
//! frame and object), ground truth as CSV, and the camera file that tells the tracker
//! the platform, the markers and the homography.

use crate::{FrameTrack, Homography, Measured, Object, Truth, VisionError};
use brids_live::Quality;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The columns of `poses.csv`.
pub const POSES_HEADER: [&str; 10] = [
    "frame",
    "t_s",
    "object",
    "marker_id",
    "x_cm",
    "y_cm",
    "heading_rad",
    "quality",
    "measured",
    "detail",
];

/// The columns of `truth.csv`.
pub const TRUTH_HEADER: [&str; 8] = [
    "frame",
    "t_s",
    "object",
    "marker_id",
    "x_cm",
    "y_cm",
    "heading_rad",
    "visible",
];

fn quality_name(q: Quality) -> &'static str {
    match q {
        Quality::Good => "good",
        Quality::Poor => "poor",
        Quality::Lost => "lost",
    }
}

fn object_name(o: Object) -> &'static str {
    match o {
        Object::Robot(_) => "robot",
        Object::Beetle => "beetle",
    }
}

/// A CSV writer that names its file in errors.
pub struct CsvOut<W: Write> {
    w: csv::Writer<W>,
    path: PathBuf,
}

impl<W: Write> CsvOut<W> {
    /// Starts a CSV with `header`.
    pub fn new(inner: W, path: &Path, header: &[&str]) -> Result<Self, VisionError> {
        let mut out = CsvOut {
            w: csv::Writer::from_writer(inner),
            path: path.to_path_buf(),
        };
        out.row(header.iter().map(|s| s.to_string()))?;
        Ok(out)
    }

    fn row(&mut self, fields: impl IntoIterator<Item = String>) -> Result<(), VisionError> {
        let path = self.path.clone();
        self.w.write_record(fields).map_err(|e| VisionError::Write {
            path,
            source: std::io::Error::other(e.to_string()),
        })
    }

    /// One row per object of a tracked frame.
    pub fn track(&mut self, frame: u64, track: &FrameTrack) -> Result<(), VisionError> {
        for o in &track.objects {
            let (measured, detail) = match o.measured {
                Measured::Tag { margin, seen: 1 } => ("tag", format!("{margin:.1}")),
                // A marker seen more than once: the margin of the detection used, and
                // how many there were.
                Measured::Tag { margin, seen } => ("tag", format!("{margin:.1} seen {seen}")),
                Measured::Blob { area_cm2 } => ("blob", format!("{area_cm2:.2}")),
                Measured::Held => ("held", String::new()),
            };
            self.row([
                frame.to_string(),
                format!("{:.4}", track.t_s),
                object_name(o.object).to_string(),
                o.pose.marker_id.to_string(),
                format!("{:.3}", o.pose.x_cm),
                format!("{:.3}", o.pose.y_cm),
                format!("{:.4}", o.pose.heading_rad),
                quality_name(o.pose.quality).to_string(),
                measured.to_string(),
                detail,
            ])?;
        }
        Ok(())
    }

    /// One row per object of a truth frame; the beetle carries `beetle_marker`.
    pub fn truth(&mut self, t: &Truth, beetle_marker: u32) -> Result<(), VisionError> {
        for r in &t.scene.robots {
            self.row([
                t.frame.to_string(),
                format!("{:.4}", t.t_s),
                "robot".into(),
                r.marker_id.to_string(),
                format!("{:.4}", r.pose.pos.x),
                format!("{:.4}", r.pose.pos.y),
                format!("{:.5}", r.pose.heading_rad),
                "true".into(),
            ])?;
        }
        if let Some(b) = t.scene.beetle {
            self.row([
                t.frame.to_string(),
                format!("{:.4}", t.t_s),
                "beetle".into(),
                beetle_marker.to_string(),
                format!("{:.4}", b.pose.pos.x),
                format!("{:.4}", b.pose.pos.y),
                format!("{:.5}", b.pose.heading_rad),
                (!b.hidden).to_string(),
            ])?;
        }
        Ok(())
    }

    /// Flushes.
    pub fn finish(mut self) -> Result<(), VisionError> {
        let path = self.path.clone();
        self.w
            .flush()
            .map_err(|source| VisionError::Write { path, source })
    }
}

/// `camera.toml`: what the tracker must know when no rig file is at hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// Platform width, cm.
    pub arena_width_cm: f64,
    /// Platform height, cm.
    pub arena_height_cm: f64,
    /// The robots' tag ids.
    pub robot_markers: Vec<u32>,
    /// The id the beetle is reported under.
    pub beetle_marker: u32,
    /// Pixel → cm, row-major (of undistorted pixels when `distortion` is given).
    pub homography: [[f64; 3]; 3],
    /// The lens's radial distortion (`brids camera synth --distortion`; default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion: Option<crate::LensDistortion>,
}

impl CameraFile {
    /// Reads and checks a camera file.
    pub fn read(path: &Path) -> Result<CameraFile, VisionError> {
        let fail = |message: String| VisionError::Input {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
        let file: CameraFile = toml::from_str(&text).map_err(|e| fail(e.to_string()))?;
        let problems = file.problems();
        if !problems.is_empty() {
            return Err(fail(problems.join("; ")));
        }
        Ok(file)
    }

    /// Every problem of the file's content at once, each naming its field: platform
    /// sides finite and > 0; each marker id once (a robot's id twice, or the beetle's
    /// among the robots', would make two objects one); an invertible homography.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in [
            ("arena_width_cm", self.arena_width_cm),
            ("arena_height_cm", self.arena_height_cm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                out.push(format!("{name} = {v}: must be a length > 0"));
            }
        }
        for (k, id) in self.robot_markers.iter().enumerate() {
            if let Some(first) = self.robot_markers[..k].iter().position(|o| o == id) {
                out.push(format!(
                    "robot_markers[{k}] = {id}: already robot_markers[{first}] (each robot needs its own tag)"
                ));
            }
        }
        if let Some(k) = self
            .robot_markers
            .iter()
            .position(|&id| id == self.beetle_marker)
        {
            out.push(format!(
                "beetle_marker = {}: also robot_markers[{k}]",
                self.beetle_marker
            ));
        }
        if let Err(e) = crate::PixelMap::new(Homography(self.homography), self.distortion) {
            out.push(format!("homography: {e}"));
        }
        out
    }

    /// The homography.
    pub fn px_to_cm(&self) -> Homography {
        Homography(self.homography)
    }

    /// The file's text.
    pub fn to_toml(&self) -> Result<String, VisionError> {
        toml::to_string(self).map_err(|e| VisionError::Homography(e.to_string()))
    }
}

#[cfg(test)]
mod camera_file_tests {
    use super::*;

    fn write(dir: &Path, markers: &str, beetle: u32, width: f64) -> std::path::PathBuf {
        let p = dir.join("camera.toml");
        std::fs::write(
            &p,
            format!(
                "arena_width_cm = {width}\narena_height_cm = 60.0\nrobot_markers = {markers}\n\
                 beetle_marker = {beetle}\nhomography = [[0.1, 0.0, 0.0], [0.0, -0.1, 60.0], [0.0, 0.0, 1.0]]\n"
            ),
        )
        .unwrap();
        p
    }

    #[test]
    fn a_good_file_reads() {
        let dir = tempfile::tempdir().unwrap();
        let f = CameraFile::read(&write(dir.path(), "[1, 2]", 99, 80.0)).unwrap();
        assert_eq!(f.robot_markers, [1, 2]);
    }

    #[test]
    fn every_problem_is_named_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "[0, 0, 0]", 0, -5.0);
        let err = CameraFile::read(&p).unwrap_err().to_string();
        for want in [
            "arena_width_cm = -5: must be a length > 0",
            "robot_markers[1] = 0: already robot_markers[0]",
            "robot_markers[2] = 0: already robot_markers[0]",
            "beetle_marker = 0: also robot_markers[0]",
        ] {
            assert!(err.contains(want), "missing `{want}` in: {err}");
        }
        assert!(err.contains("camera.toml"), "names the file: {err}");
    }
}
