//! The offline jobs behind `brids track` and `brids camera synth`.

use crate::{
    Accuracy, CameraFile, CsvOut, FrameSource, Sequence, SequenceSpec, Tracker, VisionError,
    annotate,
};
use brids_live::pose_publish::PosePublisher;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// The first tag id of the calibration grid ([`grid_frame`]: what `synth_to_dir`
/// writes and the fake lab's camera is calibrated from).
pub const GRID_FIRST_ID: u32 = 100;

/// What a tracking run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrackSummary {
    /// Frames tracked.
    pub frames: u64,
    /// Rows written.
    pub rows: u64,
    /// Frames with the beetle `Good`.
    pub beetle_good: u64,
    /// Robot-frames measured from a tag.
    pub robot_tags: u64,
    /// Frames a listening program took, when publishing (UDP: every frame sent to a
    /// port that did not refuse it; TCP: frames written to a connection).
    pub published: u64,
    /// Markers seen more than once in a frame: marker id → (frames, the first frame).
    pub seen_twice: std::collections::BTreeMap<u32, (u64, u64)>,
}

fn create(path: &Path) -> Result<BufWriter<File>, VisionError> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|source| VisionError::Write {
            path: path.to_path_buf(),
            source,
        })
}

fn mkdir(dir: &Path) -> Result<(), VisionError> {
    std::fs::create_dir_all(dir).map_err(|source| VisionError::Write {
        path: dir.to_path_buf(),
        source,
    })
}

/// Tracks every frame of `source` into `out` (CSV); with `show`, writes each frame
/// annotated as `show/NAME.png`; with `publish`, sends each frame's poses through it
/// (`published_poses`).
pub fn track_to_csv(
    source: &mut dyn FrameSource,
    tracker: &mut Tracker,
    out: &Path,
    show: Option<&Path>,
    mut publish: Option<&mut PosePublisher>,
) -> Result<TrackSummary, VisionError> {
    let mut csv = CsvOut::new(create(out)?, out, &crate::output::POSES_HEADER)?;
    if let Some(dir) = show {
        mkdir(dir)?;
    }
    let mut sum = TrackSummary::default();
    while let Some(frame) = source.next_frame()? {
        let track =
            tracker
                .track_frame(&frame.image, frame.t_s)
                .map_err(|e| VisionError::Frame {
                    path: frame.origin.clone().into(),
                    message: e.to_string(),
                })?;
        csv.track(frame.index, &track)?;
        if let Some(p) = publish.as_deref_mut() {
            let took = p
                .send(&crate::published_poses(&track, tracker.config()))
                .map_err(VisionError::Publish)?;
            sum.published += u64::from(took);
        }
        sum.frames += 1;
        sum.rows += track.objects.len() as u64;
        for o in &track.objects {
            if let crate::Measured::Tag { seen: 2.., .. } = o.measured {
                let e = sum
                    .seen_twice
                    .entry(o.pose.marker_id)
                    .or_insert((0, frame.index));
                e.0 += 1;
            }
            match (o.object, o.measured, o.pose.quality) {
                (crate::Object::Beetle, _, brids_live::Quality::Good) => sum.beetle_good += 1,
                (crate::Object::Robot(_), crate::Measured::Tag { .. }, _) => sum.robot_tags += 1,
                _ => {}
            }
        }
        if let Some(dir) = show {
            // A frame file's own name; a video's frames are numbered.
            let origin = Path::new(&frame.origin);
            let stem = origin.file_stem().filter(|_| origin.is_file()).map_or_else(
                || format!("frame_{:05}", frame.index),
                |s| s.to_string_lossy().into_owned(),
            );
            let path = dir.join(format!("{stem}.png"));
            annotate(&frame.image, &track, tracker.pixel_map())
                .save(&path)
                .map_err(|e| VisionError::Write {
                    path: path.clone(),
                    source: std::io::Error::other(e.to_string()),
                })?;
        }
    }
    csv.finish()?;
    Ok(sum)
}

/// Writes a synthetic sequence into `dir`: `frames/frame_00000.png`…, `background.png` (the
/// empty platform), `truth.csv` (exact poses) and `camera.toml` (the homography); when the
/// camera has a lens, also `grid.png` and `grid.csv`, a 6 × 5 calibration grid of tags
/// (ids 100–129) for `brids camera calibrate --grid grid.csv --frame grid.png --tag-cm 4`.
pub fn synth_to_dir(
    dir: &Path,
    spec: SequenceSpec,
    frames: usize,
    seed: u64,
    beetle_marker: u32,
) -> Result<(), VisionError> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    synth_to_dir_counted(dir, spec, frames, seed, beetle_marker, &done)
}

/// As [`synth_to_dir`], counting each frame written in `done` (for a progress bar).
pub fn synth_to_dir_counted(
    dir: &Path,
    spec: SequenceSpec,
    frames: usize,
    seed: u64,
    beetle_marker: u32,
    done: &std::sync::atomic::AtomicUsize,
) -> Result<(), VisionError> {
    mkdir(dir)?;
    let camera = CameraFile {
        arena_width_cm: spec.arena_width_cm,
        arena_height_cm: spec.arena_height_cm,
        robot_markers: spec.robot_markers.clone(),
        beetle_marker,
        homography: spec.camera.px_to_cm()?.0,
        distortion: spec.camera.distortion,
    };
    let write_text = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| VisionError::Write { path, source })
    };
    write_text("camera.toml", camera.to_toml()?)?;
    if spec.camera.distortion.is_some() {
        write_grid(dir, &spec, seed)?;
    }
    let mut seq = Sequence::new(spec, seed)?;
    let save = |img: &image::GrayImage, name: &str| save_png(img, &dir.join(name));
    save(&seq.background()?, "background.png")?;
    mkdir(&dir.join("frames"))?;
    let truth_path = dir.join("truth.csv");
    let mut truth = CsvOut::new(
        create(&truth_path)?,
        &truth_path,
        &crate::output::TRUTH_HEADER,
    )?;
    for k in 0..frames {
        let (img, t) = seq.next_frame()?;
        save(&img, &format!("frames/frame_{k:05}.png"))?;
        truth.truth(&t, beetle_marker)?;
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    truth.finish()
}

/// `grid.png` and `grid.csv` ([`grid_frame`] through `spec`'s camera) in `dir`.
fn write_grid(dir: &Path, spec: &SequenceSpec, seed: u64) -> Result<(), VisionError> {
    let platform = (spec.arena_width_cm, spec.arena_height_cm);
    let (img, refs) = grid_frame(spec.camera, spec.conditions, seed, platform)?;
    save_grid(&img, &refs, &dir.join("grid.png"))
}

/// The calibration frame: a 6 × 5 grid of upright tags from [`GRID_FIRST_ID`], 8 cm in
/// from the edges of a `w_cm × h_cm` platform, drawn by `camera` with `conditions` and
/// noise from `seed`; and the tags' centres.
pub fn grid_frame(
    camera: crate::Camera,
    conditions: crate::Conditions,
    seed: u64,
    (w_cm, h_cm): (f64, f64),
) -> Result<(image::GrayImage, Vec<crate::calibrate::Reference>), VisionError> {
    let (scene, refs) = crate::calibrate::grid_scene(w_cm, h_cm, (6, 5), 8.0, GRID_FIRST_ID);
    let img = crate::SynthCamera::new(camera, conditions, seed)?.render(&scene)?;
    Ok((img, refs))
}

/// A grid frame saved as `png` and its tags' centres beside it (the same name with
/// `.csv`), as `brids camera calibrate --grid` reads them.
pub(crate) fn save_grid(
    img: &image::GrayImage,
    refs: &[crate::calibrate::Reference],
    png: &Path,
) -> Result<(), VisionError> {
    save_png(img, png)?;
    let path = png.with_extension("csv");
    std::fs::write(&path, crate::calibrate::references_csv(refs))
        .map_err(|source| VisionError::Write { path, source })
}

/// `img` saved as PNG at `path`.
pub(crate) fn save_png(img: &image::GrayImage, path: &Path) -> Result<(), VisionError> {
    img.save(path).map_err(|e| VisionError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })
}

/// Runs a tracker over a fresh synthetic sequence and scores it against the truth.
pub fn score(
    spec: SequenceSpec,
    seed: u64,
    frames: usize,
    tracker: &mut Tracker,
    saved_background: bool,
) -> Result<Accuracy, VisionError> {
    let mut seq = Sequence::new(spec, seed)?;
    if saved_background {
        tracker.set_background(crate::Background::from_image(&seq.background()?));
    }
    let mut acc = Accuracy::default();
    for _ in 0..frames {
        let (img, truth) = seq.next_frame()?;
        let track = tracker.track_frame(&img, truth.t_s)?;
        acc.add(&truth, &track);
    }
    Ok(acc)
}
