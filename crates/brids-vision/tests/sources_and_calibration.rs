//! Frame files, the tracker as a PoseSource, calibration into a rig file, tag art,
//! and the errors a person sees for bad input.
#![cfg(feature = "apriltag")]

use brids_geom::Pose;
use brids_live::pose_source::PoseSource;
use brids_live::rig::Rig;
use brids_vision::calibrate::{self, Reference};
use brids_vision::{
    Background, Camera, CameraPoseSource, Conditions, ImageSequence, Scene, SceneRobot,
    SequenceSpec, SynthCamera, TagDetector, TagFamily, TagSettings, Tracker, TrackerConfig,
    read_frame, synth_to_dir,
};
use std::path::Path;
use std::time::Duration;

fn small_sequence(dir: &Path, frames: usize) -> brids_vision::CameraFile {
    let spec = SequenceSpec::new(960, 720, Conditions::MILD).unwrap();
    synth_to_dir(dir, spec, frames, 11, 0).unwrap();
    brids_vision::CameraFile::read(&dir.join("camera.toml")).unwrap()
}

#[test]
fn every_tag_drawn_from_the_library_bits_decodes_to_its_own_id() {
    let family = TagFamily::tag36h11().unwrap();
    assert_eq!(family.name, "tag36h11");
    assert_eq!((family.codes.len(), family.bit_x.len()), (587, 36));
    assert_eq!((family.total_width, family.width_at_border), (10, 8));
    let camera = Camera::overhead(40.0, 30.0, 0.0, 640, 480).unwrap();
    let mut synth = SynthCamera::new(camera, Conditions::CLEAN, 1).unwrap();
    let mut detector = TagDetector::new(TagSettings::default()).unwrap();
    // Twelve tags at a time on a 40 × 30 cm board, ids 0..36 and the last one.
    let ids: Vec<u32> = (0..36).chain([586]).collect();
    for chunk in ids.chunks(12) {
        let robots = chunk
            .iter()
            .enumerate()
            .map(|(k, &id)| SceneRobot {
                marker_id: id,
                pose: Pose::new(
                    5.0 + 10.0 * (k % 4) as f64,
                    5.0 + 10.0 * (k / 4) as f64,
                    0.3 * k as f64,
                ),
            })
            .collect();
        let scene = Scene {
            arena_width_cm: 40.0,
            arena_height_cm: 30.0,
            robots,
            beetle: None,
            bodies: Default::default(),
        };
        let found = detector.detect(&synth.render(&scene).unwrap()).unwrap();
        let got: Vec<(u32, u32)> = found.iter().map(|d| (d.id, d.hamming)).collect();
        let mut want: Vec<(u32, u32)> = chunk.iter().map(|&id| (id, 0)).collect();
        want.sort();
        assert_eq!(got, want);
    }
    assert!(family.cells(587).is_err());
}

#[test]
fn a_synthetic_folder_is_tracked_through_the_pose_source_and_bad_frames_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let cam = small_sequence(dir.path(), 4);
    let frames = dir.path().join("frames");
    // A truncated PNG among the frames: counted, skipped, named.
    let good = std::fs::read(frames.join("frame_00001.png")).unwrap();
    std::fs::write(frames.join("frame_00002.png"), &good[..good.len() / 3]).unwrap();
    let seq = ImageSequence::open(frames.to_str().unwrap(), 30.0).unwrap();
    assert_eq!(seq.len(), 4);
    let cfg = TrackerConfig::new(cam.px_to_cm(), 120.0, 90.0, cam.robot_markers.clone(), 0);
    let mut tracker = Tracker::new(cfg).unwrap();
    tracker.set_background(Background::from_image(
        &read_frame(&dir.path().join("background.png")).unwrap(),
    ));
    let mut source = CameraPoseSource::new(seq, tracker);
    let mut per_poll = Vec::new();
    for _ in 0..6 {
        per_poll.push(
            source
                .poll(Duration::ZERO)
                .unwrap()
                .iter()
                .map(|r| r.pose.marker_id)
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(per_poll[0], [1, 2, 0]);
    assert_eq!(per_poll[1], [1, 2, 0]);
    assert!(per_poll[2].is_empty());
    assert_eq!(per_poll[3], [1, 2, 0]);
    assert!(per_poll[4].is_empty() && per_poll[5].is_empty());
    assert!(source.ended());
    assert_eq!((source.stats().datagrams, source.stats().malformed), (3, 1));
    let err = source.stats().last_error.clone().unwrap();
    assert!(err.contains("frame_00002.png"), "{err}");
}

#[test]
fn missing_truncated_and_foreign_files_give_errors_that_name_them() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.png");
    let e = read_frame(&missing).unwrap_err().to_string();
    assert!(e.contains("nope.png"), "{e}");
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    let e = read_frame(&text).unwrap_err().to_string();
    assert!(e.contains("notes.png"), "{e}");
    let e = ImageSequence::open(dir.path().join("empty*.png").to_str().unwrap(), 30.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no PNG or JPEG frames"), "{e}");
    let e = ImageSequence::open("/dev/video99", 30.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("/dev/video99"), "{e}");
    // A frame of another size than the background.
    let cfg = TrackerConfig::new(brids_vision::Homography::IDENTITY, 10.0, 10.0, vec![1], 0);
    let mut tracker = Tracker::new(cfg).unwrap();
    tracker.set_background(Background::from_image(&image::GrayImage::new(20, 20)));
    let e = tracker
        .track_frame(&image::GrayImage::new(30, 20), 0.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("30×20"), "{e}");
}

#[test]
fn reference_tags_calibrate_the_camera_and_the_rig_keeps_its_comments() {
    // Four reference tags near the platform's corners, seen through a tilted camera.
    let camera = Camera::overhead(120.0, 90.0, 5.0, 960, 720)
        .unwrap()
        .with_keystone(0.06)
        .unwrap();
    let refs = [
        (20, 6.0, 6.0),
        (21, 114.0, 6.0),
        (22, 114.0, 84.0),
        (23, 6.0, 84.0),
        (24, 60.0, 45.0),
    ];
    let robots = refs
        .iter()
        .map(|&(id, x, y)| SceneRobot {
            marker_id: id,
            pose: Pose::new(x, y, 0.0),
        })
        .collect();
    let scene = Scene {
        arena_width_cm: 120.0,
        arena_height_cm: 90.0,
        robots,
        beetle: None,
        bodies: Default::default(),
    };
    let frame = SynthCamera::new(camera, Conditions::MILD, 3)
        .unwrap()
        .render(&scene)
        .unwrap();
    let references: Vec<Reference> = refs
        .iter()
        .map(|&(id, x_cm, y_cm)| Reference { id, x_cm, y_cm })
        .collect();
    let cal = calibrate::from_tags(&frame, &references, TagSettings::default()).unwrap();
    assert_eq!(cal.used, [20, 21, 22, 23, 24]);
    assert!(cal.rms_cm < 0.05, "{}", cal.rms_cm);
    // Against the true camera at a point no tag marks: (100, 20) cm.
    let (u, v) = camera.cm_to_px.apply(100.0, 20.0).unwrap();
    let (x, y) = cal.px_to_cm.apply(u, v).unwrap();
    assert!(
        (x - 100.0).abs() < 0.1 && (y - 20.0).abs() < 0.1,
        "({x}, {y})"
    );
    // Too few references: a clear error listing what was seen.
    let e = calibrate::from_tags(&frame, &references[..3], TagSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("only 3 of the 3"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    std::fs::copy(
        configs.join("arena_v1.toml"),
        dir.path().join("arena_v1.toml"),
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("rig")).unwrap();
    let rig_path = dir.path().join("rig/epuck2-wifi.toml");
    std::fs::copy(configs.join("rig/epuck2-wifi.toml"), &rig_path).unwrap();
    calibrate::write_into_rig(&rig_path, &cal.px_to_cm, None).unwrap();
    let text = std::fs::read_to_string(&rig_path).unwrap();
    assert!(text.contains("# The tracker already speaks arena centimetres."));
    let rig = Rig::from_file(&rig_path).unwrap();
    assert_eq!(
        calibrate::rig_homography(&rig.file.tracker.calibration),
        Some(cal.px_to_cm)
    );
    assert_eq!(rig.file.tracker.calibration.scale_x, 1.0);
}

#[test]
fn the_threaded_source_is_send_delivers_every_frame_and_stops_when_dropped() {
    fn boxed_send(s: brids_vision::ThreadedCameraSource) -> Box<dyn PoseSource + Send> {
        Box::new(s)
    }
    let dir = tempfile::tempdir().unwrap();
    let cam = small_sequence(dir.path(), 5);
    let frames = dir.path().join("frames");
    let bg = Background::from_image(&read_frame(&dir.path().join("background.png")).unwrap());
    let cfg = TrackerConfig::new(cam.px_to_cm(), 120.0, 90.0, cam.robot_markers.clone(), 0);
    let open = || ImageSequence::open(frames.to_str().unwrap(), 30.0).unwrap();
    let threaded =
        brids_vision::ThreadedCameraSource::spawn(open(), cfg.clone(), Some(bg.clone())).unwrap();
    let mut source = boxed_send(threaded);
    let mut poses = Vec::new();
    for _ in 0..50 {
        poses.extend(source.poll(Duration::from_secs(5)).unwrap());
        if source.stats().datagrams == 5 {
            break;
        }
    }
    // Five frames × three objects, in frame order.
    assert_eq!(poses.len(), 15);
    assert!(poses.windows(2).all(|w| w[0].pose.t_s <= w[1].pose.t_s));
    assert_eq!(source.stats().malformed, 0);
    // Dropped with frames still queued: the thread stops and is joined.
    let early = brids_vision::ThreadedCameraSource::spawn(open(), cfg.clone(), Some(bg)).unwrap();
    drop(early);
    // A tracker that cannot be built is an error at once.
    let mut bad = cfg;
    bad.tags.decimate = 0.5;
    let e = brids_vision::ThreadedCameraSource::spawn(open(), bad, None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("decimate"), "{e}");
}

/// A frame source that counts its reads.
struct Counted<S>(S, std::sync::Arc<std::sync::atomic::AtomicUsize>);

impl<S: brids_vision::FrameSource> brids_vision::FrameSource for Counted<S> {
    fn next_frame(&mut self) -> Result<Option<brids_vision::Frame>, brids_vision::VisionError> {
        self.1.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        self.0.next_frame()
    }
    fn name(&self) -> &str {
        self.0.name()
    }
}

#[test]
fn the_threaded_source_tracks_ahead_of_a_host_that_polls_once_a_period() {
    // A 10 Hz host takes three frames a period from a 30 frames/s camera: the tracking
    // thread must not wait for its polls before then, or frames back up in the camera.
    // Five frames, no poll at all: the thread reads all five and the end (six reads);
    // a queue of two would stop it at three (two queued, one held).
    let dir = tempfile::tempdir().unwrap();
    let cam = small_sequence(dir.path(), 5);
    let frames = dir.path().join("frames");
    let cfg = TrackerConfig::new(cam.px_to_cm(), 120.0, 90.0, cam.robot_markers.clone(), 0);
    let reads = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let seq = ImageSequence::open(frames.to_str().unwrap(), 30.0).unwrap();
    let bg = Background::from_image(&read_frame(&dir.path().join("background.png")).unwrap());
    let counted = Counted(seq, reads.clone());
    let mut source = brids_vision::ThreadedCameraSource::spawn(counted, cfg, Some(bg)).unwrap();
    let read = || reads.load(std::sync::atomic::Ordering::SeqCst);
    for _ in 0..600 {
        if read() == 6 {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(read(), 6);
    // Then one poll hands over every frame's poses: 5 frames × (two robots + the
    // beetle).
    assert_eq!(source.poll(Duration::from_secs(5)).unwrap().len(), 15);
}

/// Frames handed over one at a time through a channel, so a test decides when each
/// reaches the tracker.
struct Handed(std::sync::mpsc::Receiver<brids_vision::Frame>);

impl brids_vision::FrameSource for Handed {
    fn next_frame(&mut self) -> Result<Option<brids_vision::Frame>, brids_vision::VisionError> {
        // Bounded: a test that fails early still ends (the thread reads None).
        Ok(self.0.recv_timeout(Duration::from_secs(10)).ok())
    }
    fn name(&self) -> &str {
        "handed"
    }
}

#[test]
fn a_new_beetle_is_tracked_afresh_by_both_camera_sources() {
    let dir = tempfile::tempdir().unwrap();
    let cam = small_sequence(dir.path(), 3);
    let image = |name: &str| read_frame(&dir.path().join(name)).unwrap();
    let empty = image("background.png");
    let with_beetle: Vec<_> = (0..3)
        .map(|k| image(&format!("frames/frame_{k:05}.png")))
        .collect();
    let cfg = TrackerConfig::new(cam.px_to_cm(), 120.0, 90.0, cam.robot_markers.clone(), 0);
    let bg = Background::from_image(&empty);
    let (tx, rx) = std::sync::mpsc::channel();
    let threaded =
        brids_vision::ThreadedCameraSource::spawn(Handed(rx), cfg.clone(), Some(bg.clone()));
    let mut source: Box<dyn PoseSource + Send> = Box::new(threaded.unwrap());
    let mut index = 0;
    // The beetle's pose (marker 0) in the next frame handed over, if any.
    let mut beetle_in = |source: &mut Box<dyn PoseSource + Send>, img: &image::GrayImage| {
        let frame = brids_vision::Frame {
            index,
            t_s: index as f64 / 30.0,
            image: img.clone(),
            origin: format!("frame {index}"),
        };
        index += 1;
        tx.send(frame).unwrap();
        let got = source.poll(Duration::from_secs(10)).unwrap();
        assert!(
            !got.is_empty() || img == &empty,
            "no poses from frame {index}"
        );
        got.into_iter()
            .find(|r| r.pose.marker_id == 0)
            .map(|r| r.pose)
    };
    for img in &with_beetle {
        assert!(beetle_in(&mut source, img).is_some());
    }
    // The platform empties: the beetle is held where it was last seen, as lost.
    let held = beetle_in(&mut source, &empty).expect("held");
    assert_eq!(held.quality, brids_live::Quality::Lost);
    // A new beetle is placed: nothing of the last one is kept, so nothing is reported
    // until the new one is seen.
    source.new_beetle();
    assert_eq!(beetle_in(&mut source, &empty), None);
    assert!(beetle_in(&mut source, &with_beetle[0]).is_some());
    // No more frames: the thread reads the end and the source is dropped at once.
    drop(tx);
    drop(source);

    // The same through the tracker in the host's own thread: three frames with the
    // beetle, then two of the empty platform, a new beetle placed between them.
    let seq = dir.path().join("seq");
    std::fs::create_dir(&seq).unwrap();
    for (k, img) in with_beetle.iter().chain([&empty, &empty]).enumerate() {
        img.save(seq.join(format!("f_{k}.png"))).unwrap();
    }
    let mut tracker = Tracker::new(cfg).unwrap();
    tracker.set_background(bg);
    let frames = ImageSequence::open(seq.to_str().unwrap(), 30.0).unwrap();
    let mut same = CameraPoseSource::new(frames, tracker);
    let beetle = |s: &mut CameraPoseSource<ImageSequence>| {
        let got = s.poll(Duration::ZERO).unwrap();
        got.into_iter()
            .find(|r| r.pose.marker_id == 0)
            .map(|r| r.pose)
    };
    for _ in 0..3 {
        assert!(beetle(&mut same).is_some());
    }
    let held = beetle(&mut same).expect("held");
    assert_eq!(held.quality, brids_live::Quality::Lost);
    same.new_beetle();
    assert_eq!(beetle(&mut same), None);
}

#[test]
fn the_live_settings_find_both_robots_and_the_beetle_in_mild_1280x960_frames() {
    // TagSettings::live (1.2 px blur before the quad search): 10 mild frames, two
    // robots and a beetle, a saved background; every robot within 0.1 cm of the truth
    // (the measured p95 is 0.012 cm: docs/BENCHMARKS.md, "Camera to command").
    let spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
    let mut cfg = TrackerConfig::new(
        spec.camera.px_to_cm().unwrap(),
        120.0,
        90.0,
        spec.robot_markers.clone(),
        0,
    );
    cfg.tags = TagSettings::live();
    let mut tracker = Tracker::new(cfg).unwrap();
    let acc = brids_vision::score(spec, 7, 10, &mut tracker, true).unwrap();
    assert_eq!((acc.robot_frames, acc.robot_detected), (20, 20));
    assert!(
        acc.robot_pos_cm.iter().all(|&e| e < 0.1),
        "{:?}",
        acc.robot_pos_cm
    );
    assert_eq!((acc.beetle_visible, acc.beetle_good), (10, 10));
}
