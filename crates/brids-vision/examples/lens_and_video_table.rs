//! Prints docs/VISION.md's lens and video tables: robot and beetle position errors on
//! distorted synthetic frames before and after correction, and the tracker on lossy
//! H.264 encodings of a synthetic sequence (needs ffmpeg).
//! `cargo run --release -p brids-vision --example lens_and_video_table`.

use brids_vision::calibrate::{self, grid_scene};
use brids_vision::{
    Accuracy, Background, Conditions, FrameSource, Homography, LensDistortion, Sequence,
    SequenceSpec, SynthCamera, TagSettings, Tracker, TrackerConfig, VideoSettings, VideoSource,
    score,
};
use std::process::Command;

const SEEDS: [u64; 3] = [1, 2, 3];
const FRAMES: usize = 60;

fn tracker(px_to_cm: Homography, lens: Option<LensDistortion>) -> Tracker {
    let mut cfg = TrackerConfig::new(px_to_cm, 120.0, 90.0, vec![1, 2], 0);
    cfg.distortion = lens;
    Tracker::new(cfg).unwrap()
}

fn errors(spec: &SequenceSpec, px_to_cm: Homography, lens: Option<LensDistortion>) -> Accuracy {
    let mut total = Accuracy::default();
    for seed in SEEDS {
        let mut t = tracker(px_to_cm, lens);
        total.merge(score(spec.clone(), seed, FRAMES, &mut t, true).unwrap());
    }
    total
}

fn cell(a: &Accuracy) -> String {
    let q = Accuracy::quantile;
    format!(
        "{:.3} / {:.3} | {:.3}",
        q(&a.robot_pos_cm, 0.95),
        q(&a.robot_pos_cm, 1.0),
        q(&a.beetle_pos_cm, 0.95)
    )
}

fn lens_table() {
    println!(
        "| lens k1, k2 | fitted k1, k2 | grid rms px | robot p95 / max cm, no correction | beetle p95 cm, no correction | robot, fitted lens | beetle, fitted lens | robot, exact lens | beetle, exact lens |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (k1, k2) in [(-0.05, 0.0), (-0.15, 0.02), (0.08, 0.0)] {
        let mut spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
        spec.camera = spec.camera.with_distortion(k1, k2).unwrap();
        let (scene, refs) = grid_scene(120.0, 90.0, (6, 5), 8.0, 100);
        let grid = SynthCamera::new(spec.camera, spec.conditions, 7)
            .unwrap()
            .render(&scene)
            .unwrap();
        let blind = calibrate::from_tags(&grid, &refs, TagSettings::default()).unwrap();
        let fit = calibrate::from_grid(&grid, &refs, Some(4.0), TagSettings::default()).unwrap();
        let d = fit.distortion.unwrap();
        println!(
            "| {k1}, {k2} | {:.4}, {:.4} | {:.3} | {} | {} | {} |",
            d.k1,
            d.k2,
            fit.rms_px.unwrap(),
            cell(&errors(&spec, blind.px_to_cm, None)),
            cell(&errors(&spec, fit.px_to_cm, Some(d))),
            cell(&errors(
                &spec,
                spec.camera.px_to_cm().unwrap(),
                spec.camera.distortion
            )),
        );
    }
}

fn video_table() {
    let dir = std::env::temp_dir().join(format!("brids-video-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
    let mut seq = Sequence::new(spec.clone(), 4).unwrap();
    let bg = Background::from_image(&seq.background().unwrap());
    let truth: Vec<_> = (0..90)
        .map(|k| {
            let (img, t) = seq.next_frame().unwrap();
            img.save(dir.join(format!("f_{k:05}.png"))).unwrap();
            t
        })
        .collect();
    println!(
        "| encoding | size kB | robot det. | robot pos. p95 / max cm | robot head. max ° | beetle good | beetle pos. p95 cm | beetle head. p95 ° |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let codecs: [(&str, &[&str], &str); 4] = [
        (
            "ffv1 (lossless)",
            &["-c:v", "ffv1", "-pix_fmt", "gray"],
            "mkv",
        ),
        (
            "H.264 crf 18",
            &["-c:v", "libx264", "-crf", "18", "-pix_fmt", "yuv420p"],
            "mp4",
        ),
        (
            "H.264 crf 23 (ffmpeg's default)",
            &["-c:v", "libx264", "-crf", "23", "-pix_fmt", "yuv420p"],
            "mp4",
        ),
        (
            "H.264 crf 30",
            &["-c:v", "libx264", "-crf", "30", "-pix_fmt", "yuv420p"],
            "mp4",
        ),
    ];
    for (name, args, ext) in codecs {
        let out = dir.join(format!("clip.{ext}"));
        let ok = Command::new("ffmpeg")
            .args(["-v", "error", "-y", "-nostdin", "-framerate", "30", "-i"])
            .arg(dir.join("f_%05d.png"))
            .args(args)
            .arg(&out)
            .status()
            .unwrap()
            .success();
        assert!(ok, "ffmpeg {name}");
        let kb = std::fs::metadata(&out).unwrap().len() / 1024;
        let mut v = VideoSource::open(&out, &VideoSettings::default()).unwrap();
        let mut t = tracker(spec.camera.px_to_cm().unwrap(), None);
        t.set_background(bg.clone());
        let mut a = Accuracy::default();
        for want in &truth {
            let f = v.next_frame().unwrap().unwrap();
            a.add(want, &t.track_frame(&f.image, f.t_s).unwrap());
        }
        let q = Accuracy::quantile;
        println!(
            "| {name} | {kb} | {:.3} | {:.3} / {:.3} | {:.2} | {:.3} | {:.3} | {:.1} |",
            a.robot_detection_rate(),
            q(&a.robot_pos_cm, 0.95),
            q(&a.robot_pos_cm, 1.0),
            q(&a.robot_heading_deg, 1.0),
            a.beetle_detection_rate(),
            q(&a.beetle_pos_cm, 0.95),
            q(&a.beetle_heading_deg, 0.95),
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn main() {
    lens_table();
    println!();
    video_table();
}
