//! Frame sources: an image sequence (a folder, or a glob, of PNG/JPEG files, in name
//! order) read one frame at a time. Errors name the file.

use crate::{Background, VisionError};
use image::GrayImage;
use std::path::{Path, PathBuf};

/// One frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// 0, 1, 2, ...
    pub index: u64,
    /// Time stamp, s (index / frame rate for a sequence).
    pub t_s: f64,
    /// The picture, grayscale.
    pub image: GrayImage,
    /// Where it came from (a file name), for messages and output.
    pub origin: String,
}

/// Where frames come from.
pub trait FrameSource {
    /// The next frame, or `None` at the end.
    fn next_frame(&mut self) -> Result<Option<Frame>, VisionError>;
    /// The source as given, for messages.
    fn name(&self) -> &str;
}

/// Reads a PNG or JPEG file as grayscale.
pub fn read_frame(path: &Path) -> Result<GrayImage, VisionError> {
    let err = |message: String| VisionError::Frame {
        path: path.to_path_buf(),
        message,
    };
    let reader = image::ImageReader::open(path)
        .map_err(|e| err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?;
    let img = reader.decode().map_err(|e| err(e.to_string()))?;
    Ok(img.to_luma8())
}

/// Frame files in name order.
#[derive(Debug, Clone)]
pub struct ImageSequence {
    name: String,
    paths: Vec<PathBuf>,
    next: usize,
    fps: f64,
}

/// Whether `p` names a frame file by its extension.
fn is_frame_file(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
}

impl ImageSequence {
    /// A folder (every `.png`, `.jpg`, `.jpeg` in it) or a glob pattern, at `fps`
    /// frames per second for the time stamps.
    pub fn open(source: &str, fps: f64) -> Result<ImageSequence, VisionError> {
        let fail = |message: String| VisionError::Source {
            source_name: source.to_string(),
            message,
        };
        if !(fps.is_finite() && fps > 0.0) {
            return Err(fail(format!("frame rate {fps} must be positive")));
        }
        let path = Path::new(source);
        let mut paths: Vec<PathBuf> = if path.is_dir() {
            std::fs::read_dir(path)
                .map_err(|e| fail(e.to_string()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && is_frame_file(p))
                .collect()
        } else if path.is_file() {
            vec![path.to_path_buf()]
        } else {
            let pattern =
                glob::glob(source).map_err(|e| fail(format!("not a folder, file or glob: {e}")))?;
            pattern
                .filter_map(Result::ok)
                .filter(|p| p.is_file())
                .collect()
        };
        paths.sort();
        if paths.is_empty() {
            return Err(fail(
                "no PNG or JPEG frames found (no such folder or file, or nothing matches)".into(),
            ));
        }
        Ok(ImageSequence {
            name: source.to_string(),
            paths,
            next: 0,
            fps,
        })
    }

    /// How many frames.
    pub fn len(&self) -> usize {
        self.paths.len()
    }

    /// Never true (an empty sequence is refused by `open`).
    pub fn is_empty(&self) -> bool {
        self.paths.is_empty()
    }

    /// The background as the median of up to `n` frames spread evenly over the whole
    /// sequence (offline: the beetle has usually left each spot in most of them).
    pub fn median_background(&self, n: usize) -> Result<Background, VisionError> {
        let n = n.clamp(1, self.paths.len());
        let frames = (0..n)
            .map(|k| read_frame(&self.paths[k * self.paths.len() / n]))
            .collect::<Result<Vec<_>, _>>()?;
        Background::median_of(&frames)
    }
}

impl FrameSource for ImageSequence {
    fn next_frame(&mut self) -> Result<Option<Frame>, VisionError> {
        let Some(path) = self.paths.get(self.next) else {
            return Ok(None);
        };
        // Past this file even if it fails to read: a bad frame is skipped, not retried.
        let index = self.next as u64;
        self.next += 1;
        let image = read_frame(path)?;
        Ok(Some(Frame {
            index,
            t_s: index as f64 / self.fps,
            image,
            origin: path.display().to_string(),
        }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}
