//! The camera in the live loop: a rig's `camera` tracker opened by [`RigCamera`], and
//! the fake lab's camera ([`fake_camera`]) drawing views that track back to their poses.

use brids_geom::Pose;
use brids_live::Quality;
use brids_live::fake_lab::camera::View;
use brids_live::rig::Rig;
use brids_live::rig_open::CameraOpener;
use brids_vision::{
    Background, Conditions, RigCamera, SequenceSpec, Tracker, TrackerConfig, fake_camera,
    read_frame, synth_to_dir,
};
use image::GrayImage;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// configs/rig/camera-usb.toml with its arena made absolute, `frames`, the homography
/// and the background replaced.
fn camera_rig(frames: &str, homography: [[f64; 3]; 3], background: Option<&Path>) -> Rig {
    let text = std::fs::read_to_string(configs().join("rig/camera-usb.toml")).unwrap();
    let arena = configs().join("arena_v1.toml").display().to_string();
    let h = format!("homography = {homography:?}");
    let i = text.find("homography = ").unwrap();
    let j = i + text[i..].find("]] }").unwrap() + 2;
    let text = format!("{}{h}{}", &text[..i], &text[j..])
        .replace("\"../arena_v1.toml\"", &format!("{arena:?}"))
        .replace("frames = \"/dev/video0\"", &format!("frames = {frames:?}"))
        // 960 × 720 frames: 3.7 px per tag cell, too few for decimation 2.
        .replace("decimate = 2.0", "decimate = 1.0")
        .replace(
            "# background = \"empty-platform.png\"",
            &background.map_or(String::new(), |b| format!("background = {b:?}")),
        );
    Rig::from_str(&text, "camera.toml", &configs().join("rig")).unwrap()
}

#[test]
fn a_rig_camera_tracks_an_image_sequence_through_the_opener() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SequenceSpec::new(960, 720, Conditions::MILD).unwrap();
    synth_to_dir(dir.path(), spec, 12, 5, 0).unwrap();
    let cam = brids_vision::CameraFile::read(&dir.path().join("camera.toml")).unwrap();
    let frames = dir.path().join("frames").display().to_string();
    // The saved empty platform (a median of these few frames would hold the beetle,
    // which barely moves in 12 frames).
    let rig = camera_rig(
        &frames,
        cam.homography,
        Some(&dir.path().join("background.png")),
    );
    let mut source = RigCamera.open(&rig).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while seen.len() < 3 && Instant::now() < deadline {
        for r in source.poll(Duration::from_millis(100)).unwrap() {
            if r.pose.quality == Quality::Good {
                seen.insert(r.pose.marker_id);
            }
        }
    }
    // Robots 1 and 2 by their tags, the beetle (no tag) as marker 0.
    assert_eq!(seen.into_iter().collect::<Vec<_>>(), [0, 1, 2]);
    assert_eq!(source.stats().malformed, 0, "{:?}", source.stats());
}

#[test]
fn opening_errors_name_the_stream_and_the_missing_homography() {
    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = free.local_addr().unwrap();
    drop(free);
    let h = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 1.0]];
    let rig = camera_rig(&format!("tcp://{addr}"), h, None);
    let err = RigCamera.open(&rig).err().unwrap().to_string();
    assert!(
        err.starts_with(&format!(
            "camera: frame source tcp://{addr}: cannot connect"
        )),
        "{err}"
    );
    let mut rig = rig;
    rig.file.tracker.calibration.homography = None;
    let err = RigCamera.open(&rig).err().unwrap().to_string();
    assert!(err.contains("tracker.calibration.homography"), "{err}");
}

#[test]
fn the_fake_labs_camera_draws_views_that_track_back_to_their_poses() {
    let dir = tempfile::tempdir().unwrap();
    let bg_path = dir.path().join("bg.png");
    let mut cam =
        fake_camera(120.0, 90.0, (960, 720), Conditions::MILD, 3, Some(&bg_path)).unwrap();
    let h = brids_vision::Homography(cam.px_to_cm);
    // 960 / 130 = 7.38 px/cm, 3.7 px per 0.5 cm cell: decimation 1.
    assert_eq!(cam.decimate, 1.0);
    let robots = [
        (1, Pose::new(30.0, 20.0, 0.4)),
        (2, Pose::new(90.0, 65.0, -2.0)),
    ];
    let beetle = Pose::new(60.0, 45.0, 1.0);
    let view = View {
        t_s: 2.0,
        captured_unix_us: 0,
        robots: robots.to_vec(),
        beetle: Some(beetle),
    };
    let g = cam.renderer.render(&view).unwrap();
    assert_eq!((g.width_px, g.height_px), (960, 720));
    let frame = GrayImage::from_raw(g.width_px, g.height_px, g.pixels).unwrap();
    let mut config = TrackerConfig::new(h, 120.0, 90.0, vec![1, 2], 0);
    config.tags.decimate = cam.decimate;
    let mut tracker = Tracker::new(config).unwrap();
    tracker.set_background(Background::from_image(&read_frame(&bg_path).unwrap()));
    let track = tracker.track_frame(&frame, view.t_s).unwrap();
    let poses = track.poses();
    let beetle_truth = [(0, beetle)];
    for &(id, want) in robots.iter().chain(&beetle_truth) {
        let p = poses.iter().find(|p| p.marker_id == id).unwrap();
        let err_cm = (p.x_cm - want.pos.x).hypot(p.y_cm - want.pos.y);
        // Robots within 0.5 cm (the tag centre), the beetle within 1 cm (its blob).
        let bound = if id == 0 { 1.0 } else { 0.5 };
        assert!(err_cm < bound, "marker {id}: {err_cm} cm off");
        let dh = brids_geom::wrap_angle(p.heading_rad - want.heading_rad).abs();
        assert!(dh < 0.26, "marker {id}: heading {dh} rad off");
    }
}
