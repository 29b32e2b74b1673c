//! The camera in the live loop: a rig's `camera` tracker opened by [`RigCamera`], and
//! the fake lab's camera ([`fake_camera`]) drawing views that track back to their poses.
#![cfg(feature = "apriltag")]

use brids_geom::Pose;
use brids_live::Quality;
use brids_live::fake_lab::camera::View;
use brids_live::rig::Rig;
use brids_live::rig_open::CameraOpener;
use brids_vision::{
    Background, Conditions, FakeCameraSpec, FakeView, RigCamera, SequenceSpec, TagDetector,
    TagSettings, Tracker, TrackerConfig, fake_camera, read_frame, synth_to_dir,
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
    let spec = FakeCameraSpec {
        background: Some(&bg_path),
        ..FakeCameraSpec::overhead((120.0, 90.0), (960, 720), Conditions::MILD, 3)
    };
    let (mut cam, cal) = fake_camera(&spec).unwrap();
    // Calibrated from the grid's tags (no lens: a homography alone), not told the truth.
    assert_eq!((cam.distortion, cal.fit.used.len()), (None, 30));
    assert!(cal.max_error_cm < 0.1, "{cal:?}");
    assert!(dir.path().join("bg.grid.png").is_file() && dir.path().join("bg.grid.csv").is_file());
    let h = brids_vision::Homography(cam.px_to_cm);
    // min(960 / 130, 720 / 100) = 7.2 px/cm, 3.6 px per 0.5 cm cell: decimation 1.
    assert_eq!(cam.decimate, 1.0);
    assert!((cal.min_px_per_cell - 3.6).abs() < 1e-9, "{cal:?}");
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

/// Robots (tag ids 1–8) spread over the platform, near its corners and edges too,
/// where the lens bends most.
fn spread_robots() -> Vec<(u32, Pose)> {
    [
        (6.0, 6.0),
        (114.0, 6.0),
        (114.0, 84.0),
        (6.0, 84.0),
        (60.0, 45.0),
        (60.0, 6.0),
        (114.0, 45.0),
        (30.0, 70.0),
    ]
    .into_iter()
    .zip(1..)
    .map(|((x, y), id)| (id, Pose::new(x, y, 0.3 * f64::from(id))))
    .collect()
}

/// The largest distance, cm, between each robot and its tag's centre in `frame`
/// mapped through `map`; every robot's tag must be found.
fn tag_error_cm(
    frame: &GrayImage,
    robots: &[(u32, Pose)],
    map: &brids_vision::PixelMap,
    decimate: f32,
) -> f64 {
    let settings = TagSettings {
        decimate,
        ..TagSettings::default()
    };
    let found = TagDetector::new(settings).unwrap().detect(frame).unwrap();
    robots
        .iter()
        .map(|(id, want)| {
            let d = found.iter().find(|d| d.id == *id);
            let d = d.unwrap_or_else(|| panic!("tag {id} not found"));
            let (x, y) = map.to_cm(d.center_px.0, d.center_px.1).unwrap();
            (x - want.pos.x).hypot(y - want.pos.y)
        })
        .fold(0.0, f64::max)
}

/// The fake lab with a tilted camera behind a strong barrel lens writes a rig calibrated
/// from its own grid frame; that rig's map puts the rendered robots' tag centres on the
/// lab's true robot positions, and the same rig without its `distortion` entry does not.
#[test]
fn a_tilted_lens_camera_writes_a_calibrated_rig_that_maps_tags_to_the_truth() {
    use brids_live::fake_lab::{FakeLab, FakeLabOptions};
    let dir = tempfile::tempdir().unwrap();
    let view = FakeView {
        tilt: 0.05,
        k1: -0.15,
        k2: 0.02,
    };
    let spec = FakeCameraSpec {
        view,
        ..FakeCameraSpec::overhead((120.0, 90.0), (960, 720), Conditions::MILD, 7)
    };
    // One camera for the lab (its rig), one to draw frames here: the same spec draws and
    // calibrates the same (seeded), so both carry the same fit.
    let (for_lab, cal) = fake_camera(&spec).unwrap();
    let (mut cam, again) = fake_camera(&spec).unwrap();
    assert_eq!(cal, again);
    let lens = cal.fit.distortion.expect("a lens fitted");
    // Hand-checked bounds around the true k1 −0.15, k2 0.02 (measured −0.1502, 0.0198).
    assert!(
        (lens.k1 + 0.15).abs() < 0.01 && (lens.k2 - 0.02).abs() < 0.02,
        "{lens:?}"
    );
    assert!(
        cal.fit.used.len() >= 25 && cal.max_error_cm < 0.2,
        "{cal:?}"
    );
    eprintln!(
        "fitted k1 {:.4}, k2 {:.4}, {} grid tags, rms {:.3} px, {:.3} cm off the truth at most",
        lens.k1,
        lens.k2,
        cal.fit.used.len(),
        cal.fit.rms_px.unwrap_or(f64::NAN),
        cal.max_error_cm
    );

    let rig_in = configs().join("rig/fake-lab-operator.toml");
    let lab = FakeLab::open_with_camera(&rig_in, FakeLabOptions::default(), Some(for_lab));
    let lab = lab.unwrap();
    let rig_path = dir.path().join("rig.toml");
    lab.write_rig(&rig_path).unwrap();
    drop(lab);
    let mut rig = Rig::from_file(&rig_path).unwrap();
    assert_eq!(rig.file.tracker.calibration.distortion, Some(lens));

    let robots = spread_robots();
    let g = cam
        .renderer
        .render(&View {
            t_s: 0.0,
            captured_unix_us: 0,
            robots: robots.clone(),
            beetle: None,
        })
        .unwrap();
    let frame = GrayImage::from_raw(g.width_px, g.height_px, g.pixels).unwrap();
    let rig_map = |rig: &Rig| {
        let config = brids_vision::live_camera::tracker_config(rig).unwrap();
        *Tracker::new(config).unwrap().pixel_map()
    };
    let with_lens = tag_error_cm(&frame, &robots, &rig_map(&rig), cam.decimate);
    rig.file.tracker.calibration.distortion = None;
    let without = tag_error_cm(&frame, &robots, &rig_map(&rig), cam.decimate);
    eprintln!("robot tag centres: {with_lens:.3} cm off with the lens, {without:.3} cm without");
    assert!(with_lens <= 0.5, "{with_lens} cm with the fitted lens");
    assert!(
        without > 2.0 * 0.5 && without > 5.0 * with_lens,
        "{without} cm without"
    );
}
