//! `brids track` and `brids camera calibrate|synth` (docs/VISION.md): thin over
//! brids-vision.

use crate::output::outln;
use crate::picture::Quality;
use anyhow::Context as _;
use brids_live::Calibration;
use brids_live::pose_publish::PosePublisher;
use brids_live::rig::TrackerKind;
use brids_vision::calibrate::{self, Calibrated};
use brids_vision::{
    Background, CameraFile, FrameSource, Homography, ImageSequence, SequenceSpec, Tracker,
    TrackerConfig, VideoSettings, VideoSource, read_frame, video_path,
};
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

/// `brids track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// Frames: a folder of PNG/JPEG files, one file, a glob ("rec/*.png"), a video file
    /// (.mp4, .mkv, .avi, .mov, .webm, or any name after `video:`; decoded by ffmpeg),
    /// or a V4L2 camera under /dev (the `v4l2` feature).
    source: String,
    /// The poses, one CSV row per frame and object.
    #[arg(long)]
    out: PathBuf,
    /// Also write every frame annotated (detections drawn) into this folder.
    #[arg(long)]
    show: Option<PathBuf>,
    /// The camera file (camera.toml, as `brids camera synth` writes it).
    #[arg(long, conflicts_with = "rig")]
    camera: Option<PathBuf>,
    /// A rig file whose tracker.calibration has a homography (`brids camera calibrate`).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// The empty platform, saved; default: the median of frames spread over SOURCE.
    #[arg(long)]
    background: Option<PathBuf>,
    /// Frames per second, for the time stamps [default: 30 for image sequences, the
    /// stream's own rate for a video].
    #[arg(long)]
    fps: Option<f64>,
    #[command(flatten)]
    tags: TagFlags,
    /// A tag on the beetle (tag36h11 id): when seen it overrides the blob.
    #[arg(long)]
    beetle_tag: Option<u32>,
    /// Also send each frame's poses to another program: `json` lines in arena cm over
    /// UDP, `json-tcp` the same lines over TCP to a program listening at --to (a rig's
    /// `json_tcp` tracker: `brids live` listens, this connects, and reconnects if the
    /// connection breaks), or `tuio` 1.1 over UDP normalized through the rig's
    /// calibration (with --camera: over the platform, image rows down).
    #[arg(long, value_enum, requires = "to")]
    publish: Option<Publish>,
    /// Where to publish, ip:port (loopback unless --allow-remote).
    #[arg(long, requires = "publish")]
    to: Option<std::net::SocketAddr>,
    /// Allow publishing to a non-loopback address.
    #[arg(long, requires = "to")]
    allow_remote: bool,
    /// The camera's settings, when SOURCE is a device.
    #[cfg(feature = "v4l2")]
    #[command(flatten)]
    device: DeviceArgs,
}

/// The detector's settings (the library's own knobs), on `brids track` and `brids
/// camera detect`; unset ones keep the command's defaults.
#[derive(Debug, Clone, Args)]
pub struct TagFlags {
    /// Quad detection on the image shrunk by this factor, 1..=8 (1 for small tags)
    /// [default: 2].
    #[arg(long)]
    decimate: Option<f32>,
    /// Gaussian blur before quad detection, pixels, 0 for none [track: 0.8; detect: 0,
    /// the reference binding's default].
    #[arg(long)]
    blur_sigma: Option<f32>,
    /// Do not snap quad edges to strong gradients (on by default; improves corners).
    #[arg(long)]
    no_refine_edges: bool,
    /// Bit errors the decoder may correct, 0..=3 [default: 1].
    #[arg(long)]
    max_hamming: Option<usize>,
    /// The library's threads within one frame [default: 1].
    #[arg(long)]
    tag_threads: Option<usize>,
    /// The tag family (tag36h11 is the one the synthetic camera draws and the rig uses).
    #[arg(long, value_enum, default_value_t = Family::Tag36h11)]
    family: Family,
}

/// A tag family `brids` detects.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Family {
    /// AprilTag 36h11.
    Tag36h11,
}

impl TagFlags {
    /// `base` with the flags given.
    fn apply(&self, base: brids_vision::TagSettings) -> brids_vision::TagSettings {
        brids_vision::TagSettings {
            decimate: self.decimate.unwrap_or(base.decimate),
            sigma: self.blur_sigma.unwrap_or(base.sigma),
            refine_edges: base.refine_edges && !self.no_refine_edges,
            bits_corrected: self.max_hamming.unwrap_or(base.bits_corrected),
            threads: self.tag_threads.unwrap_or(base.threads),
        }
    }
}

/// `brids camera detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Frames: a folder of PNG/JPEG files, one file, a glob ("rec/*.png") or a video
    /// file (decoded by ffmpeg).
    source: String,
    /// Where to write the detections; `-` (the default) is standard output.
    #[arg(long, default_value = "-")]
    out: PathBuf,
    /// `csv` (header frame,family,id,u_px,v_px,c0_u_px,...,c3_v_px,margin,hamming) or
    /// `json` (one object per detection and line).
    #[arg(long, value_enum, default_value_t = DetectFormatArg::Csv)]
    format: DetectFormatArg,
    /// Also write every frame with its detections drawn into this folder.
    #[arg(long)]
    annotate: Option<PathBuf>,
    /// Frames per second of an image sequence (frame numbers only; default 30).
    #[arg(long)]
    fps: Option<f64>,
    #[command(flatten)]
    tags: TagFlags,
}

/// `brids camera detect --format`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DetectFormatArg {
    /// CSV with a header.
    Csv,
    /// JSON lines.
    Json,
}

/// `brids track /dev/videoN`'s camera settings.
#[cfg(feature = "v4l2")]
#[derive(Debug, Args)]
pub struct DeviceArgs {
    /// Frames to capture from a camera, then stop.
    #[arg(long, default_value_t = 300)]
    frames: u64,
    /// Camera frame width, pixels (the driver may pick the nearest it has).
    #[arg(long, default_value_t = 1280)]
    width: u32,
    /// Camera frame height, pixels.
    #[arg(long, default_value_t = 960)]
    height: u32,
    /// Camera pixel format.
    #[arg(long, value_enum, default_value_t = DeviceFormat::Yuyv)]
    pixel_format: DeviceFormat,
}

/// A V4L2 pixel format `brids track` reads.
#[cfg(feature = "v4l2")]
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DeviceFormat {
    /// 8-bit grayscale.
    Grey,
    /// YUV 4:2:2 (the luma is used).
    Yuyv,
    /// Motion JPEG.
    Mjpg,
}

/// The protocol `brids track --publish` speaks.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Publish {
    /// TUIO 1.1 `/tuio/2Dobj` bundles, one per frame.
    Tuio,
    /// JSON lines, one per pose (brids-live's pose codec), over UDP.
    Json,
    /// The same JSON lines over TCP, to a program that listens.
    JsonTcp,
}

/// `brids camera ...`.
#[derive(Debug, Subcommand)]
pub enum CameraCommand {
    /// Every tag the detector finds, in pixels, with no calibration: one row per
    /// detection (frame, family, id, centre, the four corners in the library's order,
    /// decision margin, corrected bits), to check the detector and its settings first.
    Detect(DetectArgs),
    /// Fit the pixel → cm homography and write it into a rig file's
    /// tracker.calibration (everything else in the file is kept as written).
    Calibrate {
        /// The rig file to update (its arena gives the platform's size).
        #[arg(long)]
        rig: PathBuf,
        /// A frame of the platform (PNG/JPEG).
        #[arg(long)]
        frame: Option<PathBuf>,
        /// Reference tags: a CSV of `id,x_cm,y_cm` (tag centres on the platform).
        #[arg(long, requires = "frame", conflicts_with = "corners")]
        tags: Option<PathBuf>,
        /// A printed grid of tags filling the picture, a CSV of `id,x_cm,y_cm` (tag
        /// centres): fits the lens's radial distortion (k1, k2) with the homography and
        /// writes both (tracker.calibration.distortion).
        #[arg(long, requires = "frame", conflicts_with_all = ["tags", "corners"])]
        grid: Option<PathBuf>,
        /// With --grid: the tags' black-border side, cm, printed upright (their +x
        /// along the arena's +x), to fit their corners too [default: centres only].
        #[arg(long, requires = "grid")]
        tag_cm: Option<f64>,
        /// The platform's corners in pixels, `u,v;u,v;u,v;u,v`: bottom-left,
        /// bottom-right, top-right, top-left (arena (0,0), (w,0), (w,h), (0,h)).
        #[arg(long)]
        corners: Option<String>,
        /// Print the homography but do not write the rig file.
        #[arg(long)]
        dry_run: bool,
    },
    /// Write a synthetic sequence (frames/, background.png, truth.csv, camera.toml).
    Synth {
        /// The folder to write.
        #[arg(long)]
        out: PathBuf,
        /// Frames.
        #[arg(long, default_value_t = 60)]
        frames: usize,
        /// Seed of motion and noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Image width, pixels (height is 3/4 of it).
        #[arg(long, default_value_t = 1280)]
        width: u32,
        /// Picture quality.
        #[arg(long, value_enum, default_value_t = Quality::Mild)]
        conditions: Quality,
        /// Keystone tilt (0 = straight overhead; 0.05 = the top edge 5 % narrower).
        #[arg(long, default_value_t = 0.0)]
        tilt: f64,
        /// Radial lens distortion `k1[,k2]` (Brown, centred, ρ = 1 at the image
        /// corners; k1 < 0 barrel), recorded in camera.toml [default: none].
        #[arg(long, allow_hyphen_values = true)]
        distortion: Option<String>,
    },
}

/// Runs `brids track`.
pub fn track(a: TrackArgs) -> anyhow::Result<()> {
    let (mut config, rig_calibration) = match (&a.camera, &a.rig) {
        (Some(c), _) => (config_from_camera(c)?, None),
        (None, Some(r)) => config_from_rig(r)?,
        (None, None) => {
            return Err(crate::usage(
                "give --camera FILE or --rig FILE (for the homography)".into(),
            ));
        }
    };
    config.tags = a.tags.apply(config.tags);
    config.beetle_tag = a.beetle_tag;
    let mut tracker = Tracker::new(config)?;
    let mut source = open_source(&a, &mut tracker)?;
    let mut publisher = match (a.publish, a.to) {
        (Some(p), Some(to)) => Some(publisher(
            p,
            to,
            a.allow_remote,
            tracker.config(),
            rig_calibration,
        )?),
        _ => None,
    };
    let sum = brids_vision::track_to_csv(
        source.as_mut(),
        &mut tracker,
        &a.out,
        a.show.as_deref(),
        publisher.as_mut(),
    )
    .with_context(|| format!("tracking {}", a.source))?;
    for (marker, (frames, first)) in &sum.seen_twice {
        eprintln!(
            "warning: marker {marker} was seen more than once in {frames} frame(s), first in \
             frame {first}: its pose there comes from the best-supported tag and is `poor` \
             (detail `seen N`); is a second tag printed with its id?"
        );
    }
    outln!(
        "{} frames, {} rows → {}; robots seen by tag {} times, beetle good in {} frames",
        sum.frames,
        sum.rows,
        a.out.display(),
        sum.robot_tags,
        sum.beetle_good
    )?;
    if let Some(p) = &publisher {
        outln!(
            "published {} of {} frames to {} ({})",
            sum.published,
            sum.frames,
            p.to(),
            // As given on the command line (clap's name of the value).
            a.publish
                .and_then(|p| p.to_possible_value())
                .map_or_else(String::new, |v| v.get_name().to_string())
        )?;
    }
    if sum.beetle_good == 0 && sum.frames > 0 {
        // The poses are saved; but a run with no beetle is almost always a background
        // that holds the beetle (the median of frames where it sat still).
        anyhow::bail!(
            "the beetle was not found in any of the {} frames ({} written anyway): give \
             --background EMPTY.png, a frame of the empty platform{}",
            sum.frames,
            a.out.display(),
            if a.background.is_none() {
                " (without it the background is the median of 15 frames spread over the \
                 source, which keeps a beetle that stays put)"
            } else {
                ""
            }
        );
    }
    Ok(())
}

/// The frames, and the background: `--background`, else the median of frames spread
/// over an image sequence; a camera without `--background` is learned live by the
/// tracker from its first frames.
fn open_source(a: &TrackArgs, tracker: &mut Tracker) -> anyhow::Result<Box<dyn FrameSource>> {
    let saved = match &a.background {
        Some(p) => Some(Background::from_image(&read_frame(p)?)),
        None => None,
    };
    if a.source.starts_with("/dev/") {
        if let Some(bg) = saved {
            tracker.set_background(bg);
        }
        return open_device(a);
    }
    if let Some(path) = video_path(&a.source) {
        let settings = VideoSettings {
            fps: a.fps,
            ..VideoSettings::default()
        };
        let source = VideoSource::open(path, &settings)?;
        tracker.set_background(match saved {
            Some(bg) => bg,
            None => VideoSource::median_background(path, &settings, 15)?,
        });
        return Ok(Box::new(source));
    }
    let source = ImageSequence::open(&a.source, a.fps.unwrap_or(30.0))?;
    tracker.set_background(match saved {
        Some(bg) => bg,
        None => source.median_background(15)?,
    });
    Ok(Box::new(source))
}

#[cfg(feature = "v4l2")]
fn open_device(a: &TrackArgs) -> anyhow::Result<Box<dyn FrameSource>> {
    use brids_vision::{PixelFormat, V4l2Settings, V4l2Source};
    let d = &a.device;
    let settings = V4l2Settings {
        width_px: d.width,
        height_px: d.height,
        format: match d.pixel_format {
            DeviceFormat::Grey => PixelFormat::Grey,
            DeviceFormat::Yuyv => PixelFormat::Yuyv,
            DeviceFormat::Mjpg => PixelFormat::Mjpg,
        },
        frames: d.frames,
        ..V4l2Settings::default()
    };
    Ok(Box::new(V4l2Source::open(Path::new(&a.source), settings)?))
}

#[cfg(not(feature = "v4l2"))]
fn open_device(a: &TrackArgs) -> anyhow::Result<Box<dyn FrameSource>> {
    Err(crate::usage(format!(
        "{} is a device: camera capture is the `v4l2` feature (cargo build --features v4l2, needs libclang-dev)",
        a.source
    )))
}

/// JSON lines in arena cm; TUIO through the rig's calibration, or normalized over the
/// platform (image rows down) without a rig.
fn publisher(
    p: Publish,
    to: std::net::SocketAddr,
    allow_remote: bool,
    config: &TrackerConfig,
    rig_calibration: Option<Calibration>,
) -> anyhow::Result<PosePublisher> {
    let (kind, calibration) = match p {
        Publish::Json => (TrackerKind::JsonUdp, Calibration::IDENTITY),
        Publish::JsonTcp => (TrackerKind::JsonTcp, Calibration::IDENTITY),
        Publish::Tuio => (
            TrackerKind::TuioUdp,
            rig_calibration.unwrap_or(Calibration {
                scale_x: config.arena_width_cm,
                scale_y: config.arena_height_cm,
                flip_y: true,
                ..Calibration::IDENTITY
            }),
        ),
    };
    Ok(PosePublisher::open(
        kind,
        to,
        calibration,
        allow_remote,
        "brids-track",
    )?)
}

fn config_from_camera(path: &Path) -> anyhow::Result<TrackerConfig> {
    let c = CameraFile::read(path)?;
    let mut config = TrackerConfig::new(
        c.px_to_cm(),
        c.arena_width_cm,
        c.arena_height_cm,
        c.robot_markers.clone(),
        c.beetle_marker,
    );
    config.distortion = c.distortion;
    Ok(config)
}

/// The tracker's settings from a rig, and the rig's tracker calibration (for TUIO).
fn config_from_rig(path: &Path) -> anyhow::Result<(TrackerConfig, Option<Calibration>)> {
    let (path, rig) = crate::configs::open_rig(path)?;
    let path = path.as_path();
    let config = brids_vision::live_camera::tracker_config(&rig).map_err(|e| {
        crate::usage(format!(
            "{}: {e}; run `brids camera calibrate --rig {}` first",
            path.display(),
            path.display()
        ))
    })?;
    Ok((config, Some(rig.file.tracker.calibration)))
}

/// Runs `brids camera ...`.
pub fn camera(cmd: CameraCommand) -> anyhow::Result<()> {
    match cmd {
        CameraCommand::Detect(a) => detect(a),
        CameraCommand::Calibrate {
            rig,
            frame,
            tags,
            grid,
            tag_cm,
            corners,
            dry_run,
        } => {
            let (rig, r) = crate::configs::open_rig(&rig)?;
            if !dry_run && brids_env::shipped::built_in(&rig).is_some() {
                return Err(crate::usage(format!(
                    "{} is built into brids and cannot be written: `brids init` writes it \
                     to configs/rig/, then calibrate that copy (or give --dry-run)",
                    rig.display()
                )));
            }
            let cal = match (grid, tags, corners, frame) {
                (Some(g), _, _, Some(f)) => {
                    let refs = calibrate::read_references(&g)?;
                    calibrate::from_grid(&read_frame(&f)?, &refs, tag_cm, Default::default())
                        .with_context(|| format!("calibrating the lens from {}", f.display()))?
                }
                (None, Some(t), _, Some(f)) => {
                    let refs = calibrate::read_references(&t)?;
                    calibrate::from_tags(&read_frame(&f)?, &refs, Default::default())
                        .with_context(|| format!("calibrating from {}", f.display()))?
                }
                (None, None, Some(c), _) => calibrate::from_corners(
                    calibrate::parse_corners(&c)?,
                    r.arena.width_cm(),
                    r.arena.height_cm(),
                )?,
                _ => {
                    return Err(crate::usage(
                        "give --frame F --tags T, --frame F --grid G, or --corners \"u,v;u,v;u,v;u,v\"".into(),
                    ));
                }
            };
            print_calibration(&cal)?;
            if !dry_run {
                calibrate::write_into_rig(&rig, &cal.px_to_cm, cal.distortion.as_ref())?;
                brids_live::rig::Rig::from_file(&rig)
                    .context("the updated rig file no longer loads")?;
                let what = if cal.distortion.is_some() {
                    "homography and distortion"
                } else {
                    "homography; any old distortion removed"
                };
                outln!(
                    "written into {} (tracker.calibration: {what})",
                    rig.display()
                )?;
            }
            Ok(())
        }
        CameraCommand::Synth {
            out,
            frames,
            seed,
            width,
            conditions,
            tilt,
            distortion,
        } => {
            let c = conditions.conditions();
            let mut spec = SequenceSpec::new(width, width * 3 / 4, c)?;
            spec.camera = spec.camera.with_keystone(tilt)?;
            if let Some(text) = distortion {
                let (k1, k2) = crate::picture::parse_k("--distortion", &text)?;
                spec.camera = spec.camera.with_distortion(k1, k2)?;
            }
            let bar = crate::progress::Bar::start_counting(frames, "frames");
            let done = bar.counter();
            let result = brids_vision::synth_to_dir_counted(&out, spec, frames, seed, 0, &done);
            bar.finish();
            result?;
            outln!(
                "{frames} frames in frames/, background.png, truth.csv, camera.toml → {}",
                out.display()
            )?;
            Ok(())
        }
    }
}

fn print_calibration(cal: &Calibrated) -> anyhow::Result<()> {
    let Homography(h) = cal.px_to_cm;
    outln!("pixel → cm homography (rms residual {:.3} cm):", cal.rms_cm)?;
    for row in h {
        outln!("  [{:.9e}, {:.9e}, {:.9e}]", row[0], row[1], row[2])?;
    }
    if let (Some(d), Some(px)) = (cal.distortion, cal.rms_px) {
        outln!(
            "lens: k1 {:.6}, k2 {:.6} around ({:.1}, {:.1}) px, radius {:.1} px (rms residual {px:.3} px)",
            d.k1,
            d.k2,
            d.cx_px,
            d.cy_px,
            d.radius_px
        )?;
    }
    if !cal.used.is_empty() {
        outln!("reference tags used: {:?}", cal.used)?;
    }
    Ok(())
}

/// Runs `brids camera detect`.
pub fn detect(a: DetectArgs) -> anyhow::Result<()> {
    use brids_vision::detections::{DetectFormat, detect_frames};
    let offline = brids_vision::TagSettings {
        sigma: 0.0,
        ..brids_vision::TagSettings::default()
    };
    let mut detector = brids_vision::TagDetector::new(a.tags.apply(offline))?;
    let mut source: Box<dyn FrameSource> = match video_path(&a.source) {
        Some(path) => {
            let settings = VideoSettings {
                fps: a.fps,
                ..VideoSettings::default()
            };
            Box::new(VideoSource::open(path, &settings)?)
        }
        None => Box::new(ImageSequence::open(&a.source, a.fps.unwrap_or(30.0))?),
    };
    let format = match a.format {
        DetectFormatArg::Csv => DetectFormat::Csv,
        DetectFormatArg::Json => DetectFormat::Json,
    };
    let to_stdout = a.out.as_os_str() == "-";
    let mut out: Box<dyn std::io::Write> = if to_stdout {
        Box::new(std::io::stdout().lock())
    } else {
        let f = std::fs::File::create(&a.out)
            .with_context(|| format!("creating {}", a.out.display()))?;
        Box::new(std::io::BufWriter::new(f))
    };
    let sum = detect_frames(
        source.as_mut(),
        &mut detector,
        &mut out,
        &a.out,
        format,
        a.annotate.as_deref(),
    )?;
    drop(out);
    eprintln!(
        "{} detections in {} frames{}",
        sum.detections,
        sum.frames,
        if to_stdout {
            String::new()
        } else {
            format!(" → {}", a.out.display())
        }
    );
    Ok(())
}
