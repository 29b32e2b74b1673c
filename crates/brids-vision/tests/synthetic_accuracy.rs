//! The tracker against the synthetic camera's exact truth, from clean to noisy
//! pictures, several seeds each. Bounds are the targets (robots ≤ 0.5 cm and
//! ≤ 3°, beetle ≤ 1 cm and ≤ 15° in ≥ 95 % of the frames where it is visible).
#![cfg(feature = "apriltag")]

use brids_live::Quality;
use brids_vision::{
    Accuracy, Conditions, Object, Sequence, SequenceSpec, Tracker, TrackerConfig, score,
};

/// 960 × 720 keeps the tests quick; tags are still 3.7 px per cell.
fn spec(conditions: Conditions, tilt: f64) -> SequenceSpec {
    let mut s = SequenceSpec::new(960, 720, conditions).unwrap();
    s.camera = s.camera.with_keystone(tilt).unwrap();
    s
}

fn tracker_for(s: &SequenceSpec) -> Tracker {
    let cfg = TrackerConfig::new(
        s.camera.px_to_cm().unwrap(),
        s.arena_width_cm,
        s.arena_height_cm,
        s.robot_markers.clone(),
        0,
    );
    Tracker::new(cfg).unwrap()
}

/// `robot_rate`: the least share of robot-frames with a tag decoded.
fn check(name: &str, conditions: Conditions, tilt: f64, seed: u64, robot_rate: f64) {
    let s = spec(conditions, tilt);
    let mut tracker = tracker_for(&s);
    let a = score(s, seed, 45, &mut tracker, true).unwrap();
    let msg = format!(
        "{name} seed {seed}: robots det {:.3}, max pos {:.3} cm, max head {:.2}°; beetle det {:.3}, \
         within 1 cm {:.3}, within 15° {:.3}, flips {:.3}; swaps {}",
        a.robot_detection_rate(),
        Accuracy::quantile(&a.robot_pos_cm, 1.0),
        Accuracy::quantile(&a.robot_heading_deg, 1.0),
        a.beetle_detection_rate(),
        Accuracy::share_within(&a.beetle_pos_cm, 1.0),
        Accuracy::share_within(&a.beetle_heading_deg, 15.0),
        a.beetle_flip_share(),
        a.identity_swaps,
    );
    eprintln!("{msg}");
    assert_eq!(a.robot_frames, 90, "{msg}");
    assert!(a.robot_detection_rate() >= robot_rate, "{msg}");
    assert!(Accuracy::quantile(&a.robot_pos_cm, 1.0) <= 0.5, "{msg}");
    assert!(
        Accuracy::quantile(&a.robot_heading_deg, 1.0) <= 3.0,
        "{msg}"
    );
    assert_eq!(a.identity_swaps, 0, "{msg}");
    assert!(a.beetle_detection_rate() >= 0.95, "{msg}");
    assert!(
        Accuracy::share_within(&a.beetle_pos_cm, 1.0) >= 0.95,
        "{msg}"
    );
    assert!(
        Accuracy::share_within(&a.beetle_heading_deg, 15.0) >= 0.95,
        "{msg}"
    );
    assert!(a.beetle_flip_share() <= 0.05, "{msg}");
}

#[test]
fn clean_frames_meet_the_targets() {
    check("clean", Conditions::CLEAN, 0.0, 1, 1.0);
    check("clean", Conditions::CLEAN, 0.0, 2, 1.0);
}

#[test]
fn mild_frames_with_perspective_meet_the_targets() {
    check("mild", Conditions::MILD, 0.05, 3, 0.99);
}

#[test]
fn noisy_frames_meet_the_targets() {
    check("noisy", Conditions::NOISY, 0.0, 4, 0.99);
    // Tilted, the far tags shrink to about 3.3 px per cell and noise 6 with blur
    // 0.8 px costs a few decodes (measured 0.956); a missed tag is held as `Lost`.
    check("noisy", Conditions::NOISY, 0.04, 5, 0.93);
}

#[test]
fn a_hidden_beetle_is_lost_not_good_and_is_found_again() {
    let mut s = spec(Conditions::MILD, 0.0);
    s.hidden_frames = Some((10, 20));
    let mut tracker = tracker_for(&s);
    let mut seq = Sequence::new(s, 7).unwrap();
    tracker.set_background(brids_vision::Background::from_image(
        &seq.background().unwrap(),
    ));
    let mut qualities = Vec::new();
    for _ in 0..30 {
        let (img, truth) = seq.next_frame().unwrap();
        let track = tracker.track_frame(&img, truth.t_s).unwrap();
        let b = track
            .objects
            .iter()
            .find(|o| o.object == Object::Beetle)
            .unwrap();
        qualities.push(b.pose.quality);
    }
    assert!(
        qualities[..10].iter().all(|&q| q == Quality::Good),
        "{qualities:?}"
    );
    assert!(
        qualities[10..20].iter().all(|&q| q == Quality::Lost),
        "{qualities:?}"
    );
    assert!(
        qualities[20..].iter().all(|&q| q == Quality::Good),
        "{qualities:?}"
    );
}

#[test]
fn without_a_saved_background_the_beetle_is_lost_while_learning() {
    // The first `learn_frames` frames build the background; the beetle is not looked
    // for until then.
    let s = spec(Conditions::CLEAN, 0.0);
    let mut tracker = tracker_for(&s);
    let mut seq = Sequence::new(s, 8).unwrap();
    for k in 0..10 {
        let (img, truth) = seq.next_frame().unwrap();
        let track = tracker.track_frame(&img, truth.t_s).unwrap();
        assert!(
            track.objects.iter().all(|o| o.object != Object::Beetle),
            "frame {k}"
        );
        assert_eq!(track.objects.len(), 2);
    }
    assert!(tracker.background().is_some());
}

/// One 1280 × 960 frame of `scene` tracked with a saved background.
fn track_one(scene: &brids_vision::Scene, beetle_tag: Option<u32>) -> brids_vision::FrameTrack {
    let camera = brids_vision::Camera::overhead(120.0, 90.0, 5.0, 1280, 960).unwrap();
    let mut synth = brids_vision::SynthCamera::new(camera, Conditions::MILD, 9).unwrap();
    let empty = brids_vision::Scene {
        robots: Vec::new(),
        beetle: None,
        ..scene.clone()
    };
    let mut cfg = TrackerConfig::new(camera.px_to_cm().unwrap(), 120.0, 90.0, vec![1], 0);
    cfg.beetle_tag = beetle_tag;
    let mut tracker = Tracker::new(cfg).unwrap();
    tracker.set_background(brids_vision::Background::from_image(
        &synth.render(&empty).unwrap(),
    ));
    tracker
        .track_frame(&synth.render(scene).unwrap(), 0.0)
        .unwrap()
}

fn beetle_of(track: &brids_vision::FrameTrack) -> brids_vision::Tracked {
    *track
        .objects
        .iter()
        .find(|o| o.object == Object::Beetle)
        .unwrap()
}

#[test]
fn a_beetle_touching_a_robot_is_poor_and_a_beetle_tag_overrides_the_blob() {
    use brids_geom::Pose;
    // Beetle centroid 6.5 cm from the robot's centre, heading away from it: its tail
    // end (about 2.8 cm behind the centroid) reaches into the 4.5 cm robot mask.
    let mut scene = brids_vision::Scene::from_poses(
        120.0,
        90.0,
        &[Pose::new(50.0, 45.0, 0.0)],
        &[1],
        Some(Pose::new(56.5, 45.0, 0.0)),
    );
    let b = beetle_of(&track_one(&scene, None));
    assert_eq!(b.pose.quality, Quality::Poor);
    assert!(matches!(b.measured, brids_vision::Measured::Blob { .. }));
    // Far from the robot it is Good, by its blob.
    scene.beetle.as_mut().unwrap().pose = Pose::new(80.0, 60.0, 2.0);
    let b = beetle_of(&track_one(&scene, None));
    assert_eq!(b.pose.quality, Quality::Good);
    assert!(
        (b.pose.x_cm - 80.0).abs() < 0.2 && (b.pose.y_cm - 60.0).abs() < 0.2,
        "{b:?}"
    );
    // A 3 cm tag (id 30) on its elytra: the tag's pose is reported instead, centred
    // 0.15 × 6 = 0.9 cm behind the centroid along the heading 2.0 rad.
    scene.bodies.beetle_tag_cm = 3.0;
    scene.beetle.as_mut().unwrap().tag = Some(30);
    let b = beetle_of(&track_one(&scene, Some(30)));
    assert!(
        matches!(b.measured, brids_vision::Measured::Tag { .. }),
        "{b:?}"
    );
    let (tx, ty) = (80.0 - 0.9 * 2.0f64.cos(), 60.0 - 0.9 * 2.0f64.sin());
    assert!(
        (b.pose.x_cm - tx).abs() < 0.1 && (b.pose.y_cm - ty).abs() < 0.1,
        "{b:?}"
    );
    assert!((b.pose.heading_rad - 2.0).abs() < 0.05, "{b:?}");
}

/// A robot's marker printed twice (two robots carrying id 1): the pose comes from the
/// best-supported detection, is `Poor` (shown, never used to move), says it was seen
/// twice, and the other detection is kept in `duplicates`; poses.csv's detail says so.
#[test]
fn a_marker_seen_twice_is_flagged_not_silently_picked() {
    use brids_geom::Pose;
    let (a, b) = (Pose::new(30.0, 30.0, 0.0), Pose::new(90.0, 60.0, 1.0));
    let scene = brids_vision::Scene::from_poses(120.0, 90.0, &[a, b], &[1, 1], None);
    let track = track_one(&scene, None);
    let robots: Vec<_> = track
        .objects
        .iter()
        .filter(|o| o.object == Object::Robot(1))
        .collect();
    assert_eq!(robots.len(), 1, "one pose per marker");
    let r = robots[0];
    assert_eq!(r.pose.quality, Quality::Poor, "{r:?}");
    assert!(
        matches!(r.measured, brids_vision::Measured::Tag { seen: 2, .. }),
        "{r:?}"
    );
    assert_eq!(track.duplicates.len(), 1);
    // The pose is one of the two tags, the duplicate the other.
    let near = |x: f64, y: f64, p: Pose| (x - p.pos.x).hypot(y - p.pos.y) < 0.5;
    let d = track.duplicates[0];
    assert!(
        (near(r.pose.x_cm, r.pose.y_cm, a) && near(d.x_cm, d.y_cm, b))
            || (near(r.pose.x_cm, r.pose.y_cm, b) && near(d.x_cm, d.y_cm, a)),
        "{r:?} {d:?}"
    );
    let mut buf = Vec::new();
    let mut csv = brids_vision::CsvOut::new(
        &mut buf,
        std::path::Path::new("poses.csv"),
        &brids_vision::output::POSES_HEADER,
    )
    .unwrap();
    csv.track(0, &track).unwrap();
    csv.finish().unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert!(
        text.contains(",robot,1,") && text.contains(",poor,tag,"),
        "{text}"
    );
    assert!(text.lines().nth(1).unwrap().ends_with(" seen 2"), "{text}");
    // One tag of id 1 and another robot's id 7 (not a tracked marker): Good, seen once.
    let scene = brids_vision::Scene::from_poses(120.0, 90.0, &[a, b], &[1, 7], None);
    let track = track_one(&scene, None);
    let r = track
        .objects
        .iter()
        .find(|o| o.object == Object::Robot(1))
        .unwrap();
    assert_eq!(r.pose.quality, Quality::Good);
    assert!(matches!(
        r.measured,
        brids_vision::Measured::Tag { seen: 1, .. }
    ));
    assert!(track.duplicates.is_empty());
}
