//! Video files through ffmpeg: a synthetic sequence encoded losslessly tracks exactly
//! as its PNG frames do, a lossy H.264 encoding stays within the accuracy targets, and
//! a missing decoder, a missing, foreign or truncated file each give a clear error.
//! Skipped, with the reason printed, only where ffmpeg is not installed outside CI; under
//! CI (`CI` set, as .ci/run does) a missing ffmpeg fails.
#![cfg(feature = "apriltag")]

use brids_vision::{
    Accuracy, Background, Conditions, FrameSource, ImageSequence, Sequence, SequenceSpec, Tracker,
    TrackerConfig, Truth, VideoSettings, VideoSource, track_to_csv,
};
use std::path::{Path, PathBuf};
use std::process::Command;

fn have_ffmpeg() -> bool {
    let ok = |p: &str| {
        Command::new(p)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let found = ok("ffmpeg") && ok("ffprobe");
    let ci = std::env::var_os("CI").is_some();
    assert!(
        found || !ci,
        "ffmpeg/ffprobe not installed, and CI needs them (apt-get install ffmpeg)"
    );
    if !found {
        eprintln!("skipped: ffmpeg/ffprobe not installed (apt-get install ffmpeg)");
    }
    found
}

/// `frames` synthetic frames `width_px` wide as `dir/f_00000.png`…, the background and the truth.
fn render(
    dir: &Path,
    width_px: u32,
    frames: usize,
    seed: u64,
) -> (SequenceSpec, Background, Vec<Truth>) {
    let spec = SequenceSpec::new(width_px, width_px * 3 / 4, Conditions::MILD).unwrap();
    let mut seq = Sequence::new(spec.clone(), seed).unwrap();
    let bg = seq.background().unwrap();
    bg.save(dir.join("background.png")).unwrap();
    let truth = (0..frames)
        .map(|k| {
            let (img, t) = seq.next_frame().unwrap();
            img.save(dir.join(format!("f_{k:05}.png"))).unwrap();
            t
        })
        .collect();
    (spec, Background::from_image(&bg), truth)
}

/// Encodes `dir/f_%05d.png` at `fps` into `out` with the codec arguments given.
fn encode(dir: &Path, fps: u32, codec: &[&str], out: &Path) {
    let pattern = dir.join("f_%05d.png");
    let status = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-y",
            "-nostdin",
            "-framerate",
            &fps.to_string(),
            "-i",
        ])
        .arg(&pattern)
        .args(codec)
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success(), "ffmpeg {codec:?}");
}

fn tracker(spec: &SequenceSpec, bg: &Background) -> Tracker {
    let cfg = TrackerConfig::new(spec.camera.px_to_cm().unwrap(), 120.0, 90.0, vec![1, 2], 0);
    let mut t = Tracker::new(cfg).unwrap();
    t.set_background(bg.clone());
    t
}

#[test]
fn a_lossless_video_tracks_exactly_as_its_png_frames() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (spec, bg, _) = render(dir.path(), 640, 12, 5);
    let mkv = dir.path().join("clip.mkv");
    encode(dir.path(), 25, &["-c:v", "ffv1", "-pix_fmt", "gray"], &mkv);
    let mut video = VideoSource::open(&mkv, &VideoSettings::default()).unwrap();
    let info = video.info();
    assert_eq!(
        (info.width_px, info.height_px, info.frames),
        (640, 480, Some(12))
    );
    assert!((info.fps - 25.0).abs() < 1e-12);
    let pattern = dir.path().join("f_*.png");
    let mut pngs = ImageSequence::open(pattern.to_str().unwrap(), 25.0).unwrap();
    // Frame for frame the same pixels, time stamps from the stream's rate (k / 25 s).
    for k in 0..12u64 {
        let (a, b) = (
            video.next_frame().unwrap().unwrap(),
            pngs.next_frame().unwrap().unwrap(),
        );
        assert_eq!(a.index, k);
        assert!((a.t_s - k as f64 / 25.0).abs() < 1e-12);
        assert!(a.image == b.image, "frame {k} differs");
        assert!(a.origin.contains("clip.mkv"), "{}", a.origin);
    }
    assert!(video.next_frame().unwrap().is_none());
    assert!(video.next_frame().unwrap().is_none());
    // And the whole tracking run writes the same poses.
    let (csv_png, csv_mkv) = (dir.path().join("png.csv"), dir.path().join("mkv.csv"));
    let mut pngs = ImageSequence::open(pattern.to_str().unwrap(), 25.0).unwrap();
    let mut video = VideoSource::open(&mkv, &VideoSettings::default()).unwrap();
    let a = track_to_csv(&mut pngs, &mut tracker(&spec, &bg), &csv_png, None, None).unwrap();
    let b = track_to_csv(&mut video, &mut tracker(&spec, &bg), &csv_mkv, None, None).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.frames, 12);
    assert_eq!(
        std::fs::read_to_string(&csv_png).unwrap(),
        std::fs::read_to_string(&csv_mkv).unwrap()
    );
    // The median background of a video is the median of the same frames.
    let from_video = VideoSource::median_background(&mkv, &VideoSettings::default(), 4).unwrap();
    let seq = ImageSequence::open(pattern.to_str().unwrap(), 25.0).unwrap();
    assert!(from_video == seq.median_background(4).unwrap());
}

#[test]
fn a_lossy_h264_video_stays_within_the_targets() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (spec, bg, truth) = render(dir.path(), 960, 20, 6);
    let mp4 = dir.path().join("clip.mp4");
    let h264 = [
        "-c:v", "libx264", "-crf", "23", "-preset", "fast", "-pix_fmt", "yuv420p",
    ];
    encode(dir.path(), 30, &h264, &mp4);
    let mut video = VideoSource::open(&mp4, &VideoSettings::default()).unwrap();
    let mut t = tracker(&spec, &bg);
    let mut acc = Accuracy::default();
    for want in &truth {
        let f = video.next_frame().unwrap().unwrap();
        acc.add(want, &t.track_frame(&f.image, f.t_s).unwrap());
    }
    assert!(video.next_frame().unwrap().is_none());
    let q = Accuracy::quantile;
    eprintln!(
        "H.264 crf 23, 960 × 720: robots det {:.3}, pos max {:.3} cm, head max {:.2}°; beetle \
         good {:.3}, pos p95 {:.3} cm, head p95 {:.1}°",
        acc.robot_detection_rate(),
        q(&acc.robot_pos_cm, 1.0),
        q(&acc.robot_heading_deg, 1.0),
        acc.beetle_detection_rate(),
        q(&acc.beetle_pos_cm, 0.95),
        q(&acc.beetle_heading_deg, 0.95),
    );
    assert!(acc.robot_detection_rate() >= 0.95);
    assert!(q(&acc.robot_pos_cm, 1.0) <= 0.5 && q(&acc.robot_heading_deg, 1.0) <= 3.0);
    assert!(acc.beetle_detection_rate() >= 0.95);
    assert!(Accuracy::share_within(&acc.beetle_pos_cm, 1.0) >= 0.95);
    assert!(Accuracy::share_within(&acc.beetle_heading_deg, 15.0) >= 0.95);
}

fn err_of(path: &Path, settings: &VideoSettings) -> String {
    VideoSource::open(path, settings).unwrap_err().to_string()
}

/// A stand-in `ffmpeg` (a shell script) that writes `bytes` zero bytes and exits 0.
fn fake_ffmpeg(dir: &Path, bytes: usize) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join("fake-ffmpeg");
    std::fs::write(&p, format!("#!/bin/sh\nhead -c {bytes} /dev/zero\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

#[test]
fn missing_decoder_missing_foreign_and_truncated_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let no_ffmpeg = VideoSettings {
        ffprobe: "/nonexistent/brids-ffprobe".into(),
        ..VideoSettings::default()
    };
    let text = dir.path().join("notes.mp4");
    std::fs::write(&text, "not a video").unwrap();
    let e = err_of(&text, &no_ffmpeg);
    assert!(
        e.contains("install ffmpeg (apt-get install ffmpeg) or extract frames to PNG"),
        "{e}"
    );
    let e = err_of(&dir.path().join("nope.mkv"), &VideoSettings::default());
    assert!(
        e.contains("nope.mkv") && e.contains("no such video file"),
        "{e}"
    );
    if !have_ffmpeg() {
        return;
    }
    let e = err_of(&text, &VideoSettings::default());
    assert!(e.contains("notes.mp4") && e.contains("not a video"), "{e}");
    // A real 64 × 48 clip of 10 frames, then cut short.
    let clip = dir.path().join("clip.mkv");
    let status = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-nostdin",
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=64x48:rate=10",
        ])
        .args(["-frames:v", "10", "-c:v", "ffv1", "-pix_fmt", "gray"])
        .arg(&clip)
        .status()
        .unwrap();
    assert!(status.success());
    // ffmpeg's output stops half-way into the third frame: two frames, then an error.
    let half = VideoSettings {
        ffmpeg: fake_ffmpeg(dir.path(), 64 * 48 * 5 / 2),
        ..VideoSettings::default()
    };
    let mut v = VideoSource::open(&clip, &half).unwrap();
    assert!(v.next_frame().unwrap().is_some() && v.next_frame().unwrap().is_some());
    let e = v.next_frame().unwrap_err().to_string();
    assert!(
        e.contains("clip.mkv") && e.contains("truncated final frame: 1536 of 3072 bytes"),
        "{e}"
    );
    assert!(v.next_frame().unwrap().is_none());
    // Fewer whole frames than the file lists: an error after them.
    let short = VideoSettings {
        ffmpeg: fake_ffmpeg(dir.path(), 64 * 48 * 3),
        ..VideoSettings::default()
    };
    let mut v = VideoSource::open(&clip, &short).unwrap();
    for _ in 0..3 {
        assert!(v.next_frame().unwrap().is_some());
    }
    let e = v.next_frame().unwrap_err().to_string();
    assert!(e.contains("ended after 3 frames of the 10"), "{e}");
    // The file itself cut in half: the frames before the cut, then an error naming it.
    let bytes = std::fs::read(&clip).unwrap();
    let cut = dir.path().join("cut.mkv");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let mut v = VideoSource::open(&cut, &VideoSettings::default()).unwrap();
    let mut frames = 0;
    let e = loop {
        match v.next_frame() {
            Ok(Some(_)) => frames += 1,
            Ok(None) => panic!("a cut file ended cleanly after {frames} frames"),
            Err(e) => break e.to_string(),
        }
    };
    assert!(frames < 10 && e.contains("cut.mkv"), "{frames}: {e}");
}

#[test]
fn dropping_a_source_mid_stream_stops_ffmpeg() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("long.mkv");
    let status = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-nostdin",
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=320x240:rate=30",
        ])
        .args(["-frames:v", "300", "-c:v", "ffv1", "-pix_fmt", "gray"])
        .arg(&clip)
        .status()
        .unwrap();
    assert!(status.success());
    let mut v = VideoSource::open(&clip, &VideoSettings::default()).unwrap();
    assert!(v.next_frame().unwrap().is_some());
    let pid = v.child_id();
    assert!(Path::new(&format!("/proc/{pid}")).exists());
    drop(v);
    // Killed and reaped: no process (not even a zombie) is left under that id.
    assert!(!Path::new(&format!("/proc/{pid}")).exists());
}
