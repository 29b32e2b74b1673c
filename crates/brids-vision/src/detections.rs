//! `brids camera detect`: every tag the library finds in every frame, in pixels, with
//! no calibration, so a user can check the detector (and its settings) before
//! calibrating anything. One row per detection, as CSV or JSON lines.

use crate::{FrameSource, TagDetection, TagDetector, VisionError, annotate_tags};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The columns of a detections CSV. Pixel coordinates are the library's own: the
/// corners in its order (for a tag seen upright: bottom-left, bottom-right, top-right,
/// top-left), the origin at the top-left pixel.
pub const DETECTIONS_HEADER: [&str; 15] = [
    "frame", "family", "id", "u_px", "v_px", "c0_u_px", "c0_v_px", "c1_u_px", "c1_v_px", "c2_u_px",
    "c2_v_px", "c3_u_px", "c3_v_px", "margin", "hamming",
];

/// The tag family brids detects.
pub const FAMILY: &str = "tag36h11";

/// How detections are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetectFormat {
    /// CSV with [`DETECTIONS_HEADER`].
    Csv,
    /// One JSON object per detection and line, the same fields (corners as `[[u, v], ...]`).
    Json,
}

/// What a detection run did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DetectSummary {
    /// Frames read.
    pub frames: u64,
    /// Detections written.
    pub detections: u64,
}

/// A frame's name in the output: its file's name for an image, else its index.
fn frame_name(index: u64, origin: &str) -> String {
    let p = Path::new(origin);
    match p.file_name().filter(|_| p.is_file()) {
        Some(name) => name.to_string_lossy().into_owned(),
        None => index.to_string(),
    }
}

fn csv_row(frame: &str, d: &TagDetection) -> Vec<String> {
    let mut row = vec![frame.to_string(), FAMILY.to_string(), d.id.to_string()];
    row.push(format!("{:.3}", d.center_px.0));
    row.push(format!("{:.3}", d.center_px.1));
    for (u, v) in d.corners_px {
        row.push(format!("{u:.3}"));
        row.push(format!("{v:.3}"));
    }
    row.push(format!("{:.2}", d.decision_margin));
    row.push(d.hamming.to_string());
    row
}

fn json_line(frame: &str, d: &TagDetection) -> String {
    let corners: Vec<String> = d
        .corners_px
        .iter()
        .map(|(u, v)| format!("[{u:.3},{v:.3}]"))
        .collect();
    format!(
        "{{\"frame\":{},\"family\":\"{FAMILY}\",\"id\":{},\"u_px\":{:.3},\"v_px\":{:.3},\
         \"corners_px\":[{}],\"margin\":{:.2},\"hamming\":{}}}\n",
        json_string(frame),
        d.id,
        d.center_px.0,
        d.center_px.1,
        corners.join(","),
        d.decision_margin,
        d.hamming
    )
}

/// `s` as a JSON string literal (a frame's file name may hold quotes or backslashes).
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Where rows go.
enum Sink<'a> {
    Csv(Box<csv::Writer<&'a mut dyn Write>>),
    Json(&'a mut dyn Write),
}

impl Sink<'_> {
    fn row(&mut self, frame: &str, d: &TagDetection) -> std::io::Result<()> {
        match self {
            Sink::Csv(w) => w
                .write_record(csv_row(frame, d))
                .map_err(std::io::Error::other),
            Sink::Json(w) => w.write_all(json_line(frame, d).as_bytes()),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::Csv(w) => w.flush(),
            Sink::Json(w) => w.flush(),
        }
    }
}

/// Detects the tags of every frame of `source` and writes them to `out` (named `path`
/// in errors) as `format`; with `annotate`, also each frame with its detections drawn
/// as `annotate/NAME.png`.
pub fn detect_frames(
    source: &mut dyn FrameSource,
    detector: &mut TagDetector,
    out: &mut dyn Write,
    path: &Path,
    format: DetectFormat,
    annotate: Option<&Path>,
) -> Result<DetectSummary, VisionError> {
    let write_err = |source: std::io::Error| VisionError::Write {
        path: path.to_path_buf(),
        source,
    };
    let mut sink = match format {
        DetectFormat::Csv => {
            let mut w = csv::Writer::from_writer(out);
            w.write_record(DETECTIONS_HEADER)
                .map_err(|e| write_err(std::io::Error::other(e)))?;
            Sink::Csv(Box::new(w))
        }
        DetectFormat::Json => Sink::Json(out),
    };
    if let Some(dir) = annotate {
        std::fs::create_dir_all(dir).map_err(|source| VisionError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let mut sum = DetectSummary::default();
    while let Some(frame) = source.next_frame()? {
        let found = detector.detect(&frame.image)?;
        let name = frame_name(frame.index, &frame.origin);
        for d in &found {
            sink.row(&name, d).map_err(write_err)?;
        }
        if let Some(dir) = annotate {
            let stem = Path::new(&name)
                .file_stem()
                .map_or_else(|| name.clone(), |s| s.to_string_lossy().into_owned());
            let png: PathBuf = dir.join(format!("{stem}.png"));
            annotate_tags(&frame.image, &found)
                .save(&png)
                .map_err(|e| VisionError::Write {
                    path: png.clone(),
                    source: std::io::Error::other(e.to_string()),
                })?;
        }
        sum.frames += 1;
        sum.detections += found.len() as u64;
    }
    sink.flush().map_err(write_err)?;
    Ok(sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_has_every_column_in_order() {
        let d = TagDetection {
            id: 7,
            hamming: 1,
            decision_margin: 55.25,
            center_px: (10.5, 20.25),
            corners_px: [(1.0, 2.0), (3.0, 4.0), (5.0, 6.0), (7.0, 8.0)],
        };
        let row = csv_row("a.png", &d);
        assert_eq!(row.len(), DETECTIONS_HEADER.len());
        assert_eq!(
            row.join(","),
            "a.png,tag36h11,7,10.500,20.250,1.000,2.000,3.000,4.000,5.000,6.000,7.000,8.000,55.25,1"
        );
        assert_eq!(
            json_line("3", &d),
            "{\"frame\":\"3\",\"family\":\"tag36h11\",\"id\":7,\"u_px\":10.500,\"v_px\":20.250,\
             \"corners_px\":[[1.000,2.000],[3.000,4.000],[5.000,6.000],[7.000,8.000]],\
             \"margin\":55.25,\"hamming\":1}\n"
        );
        assert_eq!(json_string("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000a\"");
    }
}
