//! The one error type of brids-vision.

use std::path::PathBuf;

/// Everything that can go wrong between a camera and a pose.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// The AprilTag library refused something.
    #[error("AprilTag detector: {0}")]
    Detector(String),
    /// A tag id beyond the family.
    #[error("tag {id} is not in {family} ({count} tags)")]
    UnknownTag {
        /// The id asked for.
        id: u32,
        /// The family's name.
        family: String,
        /// How many tags the family has.
        count: usize,
    },
    /// A frame file that could not be read or decoded.
    #[error("frame {path}: {message}")]
    Frame {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A text input (reference tags, camera file, rig file) that cannot be read or
    /// parsed.
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What went wrong, with the line where known.
        message: String,
    },
    /// An image source that names nothing usable.
    #[error("frame source {source_name}: {message}")]
    Source {
        /// The source as given (folder, glob, device).
        source_name: String,
        /// What went wrong.
        message: String,
    },
    /// Writing an output file.
    #[error("{path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A homography that cannot be fitted or inverted.
    #[error("homography: {0}")]
    Homography(String),
    /// A tracker or scene setting out of range.
    #[error("{field} = {value}: {message}")]
    Setting {
        /// The setting's name.
        field: &'static str,
        /// Its value as given.
        value: String,
        /// Why it is refused.
        message: &'static str,
    },
    /// Publishing poses for other programs (`brids track --publish`).
    #[error("publishing poses")]
    Publish(#[source] brids_live::LiveError),
}
